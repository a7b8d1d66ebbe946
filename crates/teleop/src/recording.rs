//! Hand-tracking recordings: what a capture rig (a WebXR page, Open-TeleVision's Vuer logs, a
//! glove) measured of a person's hands, checked at the edge and turned into typed frames. The
//! document (`dexfly.hand-tracking/1`, JSON):
//!
//! ```json
//! { "schema": "dexfly.hand-tracking/1",
//!   "frame": "webxr",            // or "z-up": the simulator's axes (x forward, y left, z up)
//!   "units": "m",                // "cm" or "mm" also
//!   "origin": [0, 0, 0, 0, 0, 0, 1],   // optional: the recording frame's pose in the world
//!   "device": "Quest 3",         // optional, recorded with the seed
//!   "frames": [ { "t": 0.0,
//!                 "right": { "wrist": [x, y, z, qx, qy, qz, qw],
//!                            "joints": [[x, y, z], ... 25 in XRHand order] },
//!                 "left": { ... } } ],
//!   "markers": [ { "t": 1.2, "arm": "right", "name": "grasp" } ] }
//! ```
//!
//! Times are seconds, strictly increasing; `joints[0]` is the wrist. Without `origin`, the first
//! frame's palm is put on the robot's start palm (the motion is kept, the start place is not):
//! what a teleoperator standing anywhere expects. A hand may drop out for up to
//! [`MAX_GAP_S`]; it is interpolated across.

use std::fmt;

use dexfly_core::ArmId;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::webxr::{JOINTS, MIDDLE_CHAIN, WRIST};

/// The schema string a recording must carry.
pub const SCHEMA: &str = "dexfly.hand-tracking/1";
pub const MIN_DURATION_S: f64 = 1.0;
pub const MAX_DURATION_S: f64 = 600.0;
pub const MAX_FRAMES: usize = 100_000;
/// The longest stretch a hand may go untracked (interpolated across).
pub const MAX_GAP_S: f64 = 0.5;
/// A human hand's length along the middle finger's bones, wrist to fingertip (m): adult hands
/// are 0.16–0.21 m long; measured along the bones, a closed hand is as long as an open one.
pub const HAND_SPAN_M: (f32, f32) = (0.10, 0.30);
/// How far `joints[0]` may sit from the wrist pose (m).
const WRIST_JOINT_TOLERANCE_M: f32 = 0.03;

/// The axes a recording is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Convention {
    /// WebXR reference space: x right, y up, −z forward.
    #[default]
    Webxr,
    /// The simulator's world axes: x forward, y left, z up.
    ZUp,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    #[default]
    M,
    Cm,
    Mm,
}

impl Units {
    pub fn to_m(self) -> f32 {
        match self {
            Units::M => 1.0,
            Units::Cm => 0.01,
            Units::Mm => 0.001,
        }
    }
}

impl fmt::Display for Units {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Units::M => "m",
            Units::Cm => "cm",
            Units::Mm => "mm",
        })
    }
}

/// One hand at one instant, in the recording's frame, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandPose {
    pub wrist: Isometry3<f32>,
    pub joints: [Point3<f32>; JOINTS],
}

impl HandPose {
    /// Positions linearly, the wrist's rotation by slerp.
    pub fn interpolate(&self, other: &HandPose, s: f32) -> HandPose {
        let rot = self
            .wrist
            .rotation
            .try_slerp(&other.wrist.rotation, s, 1e-6)
            .unwrap_or(other.wrist.rotation);
        let pos = self
            .wrist
            .translation
            .vector
            .lerp(&other.wrist.translation.vector, s);
        let mut joints = self.joints;
        for (j, o) in joints.iter_mut().zip(&other.joints) {
            *j = Point3::from(j.coords.lerp(&o.coords, s));
        }
        HandPose {
            wrist: Isometry3::from_parts(Translation3::from(pos), rot),
            joints,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Seconds.
    pub t: f64,
    pub right: Option<HandPose>,
    pub left: Option<HandPose>,
}

impl Frame {
    pub fn hand(&self, arm: ArmId) -> Option<&HandPose> {
        match arm {
            ArmId::Right => self.right.as_ref(),
            ArmId::Left => self.left.as_ref(),
        }
    }
}

/// A subtask boundary the operator set: from `t` on, `arm` does `name`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Marker {
    pub t: f64,
    #[serde(with = "arm_name")]
    pub arm: ArmId,
    pub name: String,
}

/// A checked recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub convention: Convention,
    /// The recording frame's pose in the simulator's world (after the axis change), if stated.
    pub origin: Option<Isometry3<f32>>,
    pub device: Option<String>,
    pub frames: Vec<Frame>,
    /// Sorted by time.
    pub markers: Vec<Marker>,
}

/// Why a recording was refused. Each names the frame, hand or field at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    #[error("not a hand-tracking recording: {0}")]
    Malformed(String),
    #[error("schema `{0}` is not `{SCHEMA}`")]
    Schema(String),
    #[error("the recording has no frames")]
    Empty,
    #[error("the recording lasts {0:.2} s; at least {MIN_DURATION_S} s is needed")]
    TooShort(f64),
    #[error(
        "the recording lasts {0:.0} s or has more than {MAX_FRAMES} frames; at most {MAX_DURATION_S} s"
    )]
    TooLong(f64),
    #[error("frame {frame} (t = {t:.3} s): {what}")]
    Frame { frame: usize, t: f64, what: String },
    #[error(
        "hands measure {span_m:.3} m along the middle finger's bones, wrist to fingertip, in the \
         stated units ({units}); a human hand measures {:.2}–{:.2} m{hint}",
        HAND_SPAN_M.0,
        HAND_SPAN_M.1
    )]
    Units {
        span_m: f32,
        units: Units,
        hint: String,
    },
    #[error("the {0} hand is {1}; this task needs it tracked from the first frame to the last")]
    MissingHand(&'static str, String),
    #[error(
        "the {hand} hand is not tracked from {from:.2} s to {to:.2} s; at most {MAX_GAP_S} s is \
         bridged"
    )]
    Gap {
        hand: &'static str,
        from: f64,
        to: f64,
    },
    #[error("marker {index}: {what}")]
    Marker { index: usize, what: String },
}

impl RecordingError {
    /// A stable word for the kind of refusal (the API's error codes build on it).
    pub fn kind(&self) -> &'static str {
        match self {
            RecordingError::Malformed(_) => "malformed",
            RecordingError::Schema(_) => "schema",
            RecordingError::Empty | RecordingError::TooShort(_) => "too_short",
            RecordingError::TooLong(_) => "too_long",
            RecordingError::Frame { .. } => "invalid_frame",
            RecordingError::Units { .. } => "wrong_units",
            RecordingError::MissingHand(..) | RecordingError::Gap { .. } => "missing_hand",
            RecordingError::Marker { .. } => "invalid_marker",
        }
    }
}

pub type Result<T, E = RecordingError> = std::result::Result<T, E>;

/// The document as written (also what [`Recording::to_json`] writes).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRecording {
    pub schema: String,
    #[serde(default)]
    pub frame: Convention,
    #[serde(default)]
    pub units: Units,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<Vec<f32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
    pub frames: Vec<RawFrame>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub markers: Vec<Marker>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFrame {
    pub t: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right: Option<RawHand>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left: Option<RawHand>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHand {
    pub wrist: Vec<f32>,
    pub joints: Vec<Vec<f32>>,
}

mod arm_name {
    use dexfly_core::ArmId;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(arm: &ArmId, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(arm.as_str())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<ArmId, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// An isometry from `[x, y, z, qx, qy, qz, qw]`; the quaternion must be within 10 % of unit
/// length and is normalised.
fn isometry(v: &[f32], scale: f32) -> std::result::Result<Isometry3<f32>, String> {
    if v.len() != 7 {
        return Err(format!(
            "a pose has 7 numbers [x, y, z, qx, qy, qz, qw], not {}",
            v.len()
        ));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(format!("pose component {i} is not a finite number"));
    }
    let q = Quaternion::new(v[6], v[3], v[4], v[5]);
    let n = q.norm();
    if !(0.9..=1.1).contains(&n) {
        return Err(format!("its quaternion has length {n:.3}, not 1"));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(v[0] * scale, v[1] * scale, v[2] * scale),
        UnitQuaternion::from_quaternion(q),
    ))
}

fn hand_pose(h: &RawHand, scale: f32) -> std::result::Result<HandPose, String> {
    let wrist = isometry(&h.wrist, scale).map_err(|e| format!("wrist: {e}"))?;
    if h.joints.len() != JOINTS {
        return Err(format!(
            "{} joints, expected {JOINTS} in XRHand order (wrist, thumb-metacarpal, …, \
             pinky-finger-tip)",
            h.joints.len()
        ));
    }
    let mut joints = [Point3::origin(); JOINTS];
    for (k, (j, p)) in h.joints.iter().zip(joints.iter_mut()).enumerate() {
        let name = crate::webxr::JOINT_NAMES[k];
        let [x, y, z] = j[..] else {
            return Err(format!("joint {k} ({name}) has {} numbers, not 3", j.len()));
        };
        if !(x.is_finite() && y.is_finite() && z.is_finite()) {
            return Err(format!("joint {k} ({name}) is not finite"));
        }
        *p = Point3::new(x * scale, y * scale, z * scale);
    }
    let off = (joints[WRIST] - Point3::from(wrist.translation.vector)).norm();
    if off > WRIST_JOINT_TOLERANCE_M {
        return Err(format!(
            "joint 0 (the wrist) is {off:.3} m from the wrist pose; they must agree within \
             {WRIST_JOINT_TOLERANCE_M} m (same frame, same units)"
        ));
    }
    Ok(HandPose { wrist, joints })
}

/// Parse and check a recording: a `dexfly.hand-tracking/1` document, or with `vuer_log` a Vuer
/// `HAND_MOVE` log ([`crate::vuer`]).
pub fn parse(bytes: &[u8], vuer_log: bool) -> Result<Recording> {
    if vuer_log {
        crate::vuer::from_vuer_log(bytes)
    } else {
        Recording::from_json(bytes)
    }
}

impl Recording {
    /// Parse and check a `dexfly.hand-tracking/1` document.
    pub fn from_json(bytes: &[u8]) -> Result<Recording> {
        let raw: RawRecording =
            serde_json::from_slice(bytes).map_err(|e| RecordingError::Malformed(e.to_string()))?;
        Recording::from_raw(raw)
    }

    pub(crate) fn from_raw(raw: RawRecording) -> Result<Recording> {
        if raw.schema != SCHEMA {
            return Err(RecordingError::Schema(raw.schema));
        }
        if raw.frames.is_empty() {
            return Err(RecordingError::Empty);
        }
        let scale = raw.units.to_m();
        let origin = raw
            .origin
            .as_deref()
            .map(|o| isometry(o, scale))
            .transpose()
            .map_err(|e| RecordingError::Malformed(format!("origin: {e}")))?;
        let first_t = raw.frames[0].t;
        let last_t = raw.frames[raw.frames.len() - 1].t;
        let span = last_t - first_t;
        if raw.frames.len() > MAX_FRAMES || span > MAX_DURATION_S {
            return Err(RecordingError::TooLong(span));
        }
        let mut frames = Vec::with_capacity(raw.frames.len());
        let mut prev = f64::NEG_INFINITY;
        for (i, f) in raw.frames.iter().enumerate() {
            let bad = |what: String| RecordingError::Frame {
                frame: i,
                t: f.t,
                what,
            };
            if !f.t.is_finite() {
                return Err(bad("its time is not a finite number".into()));
            }
            if f.t <= prev {
                return Err(bad(format!(
                    "times must increase; the frame before is at {prev:.3} s"
                )));
            }
            prev = f.t;
            let side = |h: &Option<RawHand>, name: &str| {
                h.as_ref()
                    .map(|h| hand_pose(h, scale).map_err(|e| bad(format!("{name} hand: {e}"))))
                    .transpose()
            };
            frames.push(Frame {
                t: f.t,
                right: side(&f.right, "right")?,
                left: side(&f.left, "left")?,
            });
        }
        if span < MIN_DURATION_S {
            return Err(RecordingError::TooShort(span));
        }
        check_units(&frames, raw.units)?;
        let mut markers = raw.markers;
        for (index, m) in markers.iter().enumerate() {
            let bad = |what: String| RecordingError::Marker { index, what };
            if !m.t.is_finite() || m.t < first_t || m.t > last_t {
                return Err(bad(format!(
                    "its time {} s is outside the recording ({first_t:.3}–{last_t:.3} s)",
                    m.t
                )));
            }
            let ok = !m.name.is_empty()
                && m.name.len() <= 32
                && m.name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
            if !ok {
                return Err(bad(format!(
                    "name `{}` must be 1–32 characters of a–z, 0–9 and _",
                    m.name
                )));
            }
        }
        markers.sort_by(|a, b| a.t.total_cmp(&b.t));
        Ok(Recording {
            convention: raw.frame,
            origin,
            device: raw.device,
            frames,
            markers,
        })
    }

    /// The document form (units metres), for fixtures and converters.
    pub fn to_json(&self) -> String {
        let hand = |h: &Option<HandPose>| {
            h.as_ref().map(|h| {
                let t = h.wrist.translation.vector;
                let q = h.wrist.rotation.quaternion();
                RawHand {
                    wrist: vec![t.x, t.y, t.z, q.i, q.j, q.k, q.w],
                    joints: h.joints.iter().map(|p| vec![p.x, p.y, p.z]).collect(),
                }
            })
        };
        let raw = RawRecording {
            schema: SCHEMA.into(),
            frame: self.convention,
            units: Units::M,
            origin: self.origin.map(|o| {
                let t = o.translation.vector;
                let q = o.rotation.quaternion();
                vec![t.x, t.y, t.z, q.i, q.j, q.k, q.w]
            }),
            device: self.device.clone(),
            frames: self
                .frames
                .iter()
                .map(|f| RawFrame {
                    t: f.t,
                    right: hand(&f.right),
                    left: hand(&f.left),
                })
                .collect(),
            markers: self.markers.clone(),
        };
        serde_json::to_string(&raw).expect("a recording always serializes")
    }

    pub fn start_s(&self) -> f64 {
        self.frames[0].t
    }

    pub fn duration_s(&self) -> f64 {
        self.frames[self.frames.len() - 1].t - self.frames[0].t
    }

    /// Checks that every hand `arms` drive is tracked in the first and the last frame and never
    /// drops out for longer than [`MAX_GAP_S`] (right hand → right arm, left → left).
    pub fn require_hands(&self, arms: &[ArmId]) -> Result<()> {
        for &arm in arms {
            let name = arm.as_str();
            let first = &self.frames[0];
            let last = &self.frames[self.frames.len() - 1];
            if self.frames.iter().all(|f| f.hand(arm).is_none()) {
                return Err(RecordingError::MissingHand(name, "never tracked".into()));
            }
            for (f, which) in [(first, "first"), (last, "last")] {
                if f.hand(arm).is_none() {
                    return Err(RecordingError::MissingHand(
                        name,
                        format!("not tracked in the {which} frame (t = {:.3} s)", f.t),
                    ));
                }
            }
            let mut seen = first.t;
            for f in &self.frames {
                if f.hand(arm).is_some() {
                    if f.t - seen > MAX_GAP_S {
                        return Err(RecordingError::Gap {
                            hand: name,
                            from: seen,
                            to: f.t,
                        });
                    }
                    seen = f.t;
                }
            }
        }
        Ok(())
    }

    /// `arm`'s hand at time `t` (seconds, clamped to the recording), interpolated between the
    /// nearest frames that track it. `None` when the hand is never tracked.
    pub fn hand_at(&self, arm: ArmId, t: f64) -> Option<HandPose> {
        let i = self.frames.partition_point(|f| f.t <= t);
        let before = self.frames[..i]
            .iter()
            .rev()
            .find_map(|f| Some((f.t, *f.hand(arm)?)));
        let after = self.frames[i..]
            .iter()
            .find_map(|f| Some((f.t, *f.hand(arm)?)));
        match (before, after) {
            (Some((ta, a)), Some((tb, b))) => {
                let s = ((t - ta) / (tb - ta)).clamp(0.0, 1.0) as f32;
                Some(a.interpolate(&b, s))
            }
            (Some((_, a)), None) => Some(a),
            (None, Some((_, b))) => Some(b),
            (None, None) => None,
        }
    }
}

/// The median length of the middle finger's bone chain (wrist, metacarpal, the three phalanges,
/// tip) must be a human hand's, open or closed; when it is off by a unit factor, say which
/// units would fit.
fn check_units(frames: &[Frame], units: Units) -> Result<()> {
    let mut spans: Vec<f32> = frames
        .iter()
        .flat_map(|f| [f.right.as_ref(), f.left.as_ref()])
        .flatten()
        .map(|h| {
            MIDDLE_CHAIN
                .windows(2)
                .map(|w| (h.joints[w[1]] - h.joints[w[0]]).norm())
                .sum::<f32>()
        })
        .collect();
    if spans.is_empty() {
        return Ok(());
    }
    spans.sort_by(f32::total_cmp);
    let span_m = spans[spans.len() / 2];
    let (lo, hi) = HAND_SPAN_M;
    if (lo..=hi).contains(&span_m) {
        return Ok(());
    }
    let raw = span_m / units.to_m();
    let hint = [Units::M, Units::Cm, Units::Mm]
        .into_iter()
        .find(|u| *u != units && (lo..=hi).contains(&(raw * u.to_m())))
        .map(|u| format!(": the numbers fit `units: \"{u}\"`"))
        .unwrap_or_default();
    Err(RecordingError::Units {
        span_m,
        units,
        hint,
    })
}
