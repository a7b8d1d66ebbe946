//! Open-TeleVision's hand stream: Vuer `HAND_MOVE` events, as its apps log them (one JSON event
//! per line, or a JSON array of events). Two layouts of `value` are read:
//! - Open-TeleVision's: `rightHand` / `leftHand` (the wrist's 4 × 4 matrix, 16 numbers,
//!   column-major) and `rightLandmarks` / `leftLandmarks` (25 × [x, y, z], or 75 numbers);
//! - Vuer's newer `right` / `left`: 25 joint matrices, 400 numbers, column-major, wrist first.
//!
//! Vuer's frame is WebXR's (y up, metres) and `ts` is milliseconds; events whose `ts` does not
//! advance are dropped (Vuer repeats frames); every other event type is ignored.

use nalgebra::{Matrix3, Matrix4, UnitQuaternion};
use serde_json::Value;

use crate::recording::{
    Convention, RawFrame, RawHand, RawRecording, Recording, RecordingError, Result, SCHEMA, Units,
};
use crate::webxr::JOINTS;

fn numbers(v: &Value) -> Option<Vec<f32>> {
    match v {
        Value::Array(a) => {
            let mut out = Vec::with_capacity(a.len() * 3);
            for x in a {
                match x {
                    Value::Number(n) => out.push(n.as_f64()? as f32),
                    Value::Array(_) => out.extend(numbers(x)?),
                    // JSON has no NaN; loggers write null for it.
                    Value::Null => out.push(f32::NAN),
                    _ => return None,
                }
            }
            Some(out)
        }
        // A typed array serialised as an object of index → number.
        Value::Object(o) => {
            let mut pairs: Vec<(usize, f32)> = o
                .iter()
                .map(|(k, v)| Some((k.parse().ok()?, v.as_f64()? as f32)))
                .collect::<Option<_>>()?;
            pairs.sort_by_key(|p| p.0);
            Some(pairs.into_iter().map(|p| p.1).collect())
        }
        _ => None,
    }
}

/// A column-major 4 × 4 matrix as `[x, y, z, qx, qy, qz, qw]` (its rotation orthonormalised).
fn pose_of(m: &[f32]) -> Vec<f32> {
    let m = Matrix4::from_column_slice(&m[..16]);
    let r: Matrix3<f32> = m.fixed_view::<3, 3>(0, 0).into();
    let q = if r.iter().all(|x| x.is_finite()) {
        UnitQuaternion::from_matrix(&r)
    } else {
        UnitQuaternion::identity()
    };
    let q = q.quaternion();
    vec![m[(0, 3)], m[(1, 3)], m[(2, 3)], q.i, q.j, q.k, q.w]
}

fn hand(value: &Value, side: &str, event: usize) -> Result<Option<RawHand>> {
    let bad = |what: String| RecordingError::Malformed(format!("event {event}: {side}: {what}"));
    let joints_of =
        |flat: Vec<f32>| -> Vec<Vec<f32>> { flat.chunks(3).map(<[f32]>::to_vec).collect() };
    if let Some(all) = value.get(side).filter(|v| !v.is_null()) {
        let flat = numbers(all).ok_or_else(|| bad("not a list of numbers".into()))?;
        if flat.len() != JOINTS * 16 {
            return Err(bad(format!(
                "{} numbers; {JOINTS} joint matrices are {}",
                flat.len(),
                JOINTS * 16
            )));
        }
        let joints = flat.chunks(16).map(|m| pose_of(m)[..3].to_vec()).collect();
        return Ok(Some(RawHand {
            wrist: pose_of(&flat[..16]),
            joints,
        }));
    }
    let (wrist_key, marks_key) = (format!("{side}Hand"), format!("{side}Landmarks"));
    let (Some(w), Some(l)) = (value.get(&wrist_key), value.get(&marks_key)) else {
        return Ok(None);
    };
    if w.is_null() || l.is_null() {
        return Ok(None);
    }
    let w = numbers(w).ok_or_else(|| bad(format!("{wrist_key} is not a list of numbers")))?;
    if w.len() != 16 {
        return Err(bad(format!("{wrist_key} has {} numbers, not 16", w.len())));
    }
    let l = numbers(l).ok_or_else(|| bad(format!("{marks_key} is not a list of numbers")))?;
    if l.len() % 3 != 0 {
        return Err(bad(format!(
            "{marks_key} has {} numbers, not 3 per joint",
            l.len()
        )));
    }
    // A hand the headset lost arrives as an all-zero matrix.
    if w.iter().all(|x| *x == 0.0) {
        return Ok(None);
    }
    Ok(Some(RawHand {
        wrist: pose_of(&w),
        joints: joints_of(l),
    }))
}

/// Convert a Vuer `HAND_MOVE` log into a recording (WebXR axes, metres) and check it.
pub fn from_vuer_log(bytes: &[u8]) -> Result<Recording> {
    let text = std::str::from_utf8(bytes)
        .map_err(|_| RecordingError::Malformed("the log is not UTF-8 text".into()))?;
    let trimmed = text.trim_start();
    let events: Vec<Value> = if trimmed.starts_with('[') {
        serde_json::from_str(trimmed).map_err(|e| RecordingError::Malformed(e.to_string()))?
    } else {
        text.lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(i, l)| {
                serde_json::from_str(l)
                    .map_err(|e| RecordingError::Malformed(format!("line {}: {e}", i + 1)))
            })
            .collect::<Result<_>>()?
    };
    let mut frames = Vec::new();
    let mut t0 = None;
    let mut last = f64::NEG_INFINITY;
    for (i, ev) in events.iter().enumerate() {
        if ev.get("etype").and_then(Value::as_str) != Some("HAND_MOVE") {
            continue;
        }
        let ts = ev
            .get("ts")
            .and_then(Value::as_f64)
            .ok_or_else(|| RecordingError::Malformed(format!("event {i}: no numeric `ts`")))?;
        let value = ev
            .get("value")
            .ok_or_else(|| RecordingError::Malformed(format!("event {i}: no `value`")))?;
        let t = (ts - *t0.get_or_insert(ts)) / 1000.0;
        if t <= last {
            continue;
        }
        last = t;
        frames.push(RawFrame {
            t,
            right: hand(value, "right", i)?,
            left: hand(value, "left", i)?,
        });
    }
    if frames.is_empty() {
        return Err(RecordingError::Malformed(
            "the log has no HAND_MOVE events".into(),
        ));
    }
    Recording::from_raw(RawRecording {
        schema: SCHEMA.into(),
        frame: Convention::Webxr,
        units: Units::M,
        origin: None,
        device: Some("vuer".into()),
        frames,
        markers: Vec::new(),
    })
}
