//! Retargeting on synthetic hands, the recording format's checks, and the Vuer converter.

use dexfly_core::ArmId;
use dexfly_teleop::human::HumanHand;
use dexfly_teleop::recording::{Convention, Frame, Marker, Recording, RecordingError};
use dexfly_teleop::retarget::{RetargetConfig, Retargeter, human_vectors};
use dexfly_teleop::vuer::from_vuer_log;
use dexfly_teleop::webxr::JOINTS;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde_json::{Value, json};

fn wrist(t: f64) -> Isometry3<f32> {
    // Standing 1.2 m up, the hand 0.4 m ahead, drifting sideways; a little roll.
    let t = t as f32;
    Isometry3::from_parts(
        Translation3::new(0.05 * t, 1.2, -0.4 - 0.02 * t),
        UnitQuaternion::from_euler_angles(0.0, 0.1 * t, 0.05),
    )
}

/// A recording at `hz` for `secs` seconds, both hands posed by `intent(t)`.
fn recording(secs: f64, hz: f64, intent: impl Fn(f64) -> [f32; 6]) -> Recording {
    let hand = HumanHand::adult();
    let n = (secs * hz).round() as usize + 1;
    let frames = (0..n)
        .map(|i| {
            let t = i as f64 / hz;
            Frame {
                t,
                right: Some(hand.pose(wrist(t), &intent(t), ArmId::Right)),
                left: Some(hand.pose(
                    wrist(t) * Translation3::new(-0.3, 0.0, 0.0),
                    &intent(t),
                    ArmId::Left,
                )),
            }
        })
        .collect();
    Recording {
        convention: Convention::Webxr,
        origin: None,
        device: Some("synthetic".into()),
        frames,
        markers: vec![Marker {
            t: 0.5,
            arm: ArmId::Right,
            name: "grasp".into(),
        }],
    }
}

fn solve_once(intent: [f32; 6], arm: ArmId) -> [f32; 6] {
    let hand = HumanHand::adult().pose(wrist(0.0), &intent, arm);
    let cfg = RetargetConfig {
        filter: 1.0,
        smoothing: 0.0,
        ..RetargetConfig::default()
    };
    Retargeter::new(cfg, arm).solve(&hand).raw
}

#[test]
fn retargeted_fingers_follow_human_flexion_monotonically() {
    for finger in 2..6 {
        let mut prev = -1.0f32;
        let mut got = Vec::new();
        // One stream, as in a session: warm-started and smoothed.
        let mut stream = Retargeter::new(RetargetConfig::default(), ArmId::Right);
        for k in 0..=20 {
            let mut intent = [0.0, 0.3, 0.0, 0.0, 0.0, 0.0];
            intent[finger] = k as f32 / 20.0;
            let one = solve_once(intent, ArmId::Right)[finger];
            assert!(
                one >= prev - 1e-3,
                "actuator {finger} fell from {prev} to {one} as flexion rose to {}",
                intent[finger]
            );
            prev = one;
            got.push(one);
            let s = stream.solve(&HumanHand::adult().pose(wrist(0.0), &intent, ArmId::Right));
            assert!(s.command.iter().all(|c| (0.0..=1.0).contains(c)));
        }
        // The human hand is a little larger than the robot's: close, not equal.
        assert!(
            got[0] < 0.1,
            "open finger {finger} retargeted to {}",
            got[0]
        );
        assert!(
            got[20] > 0.8,
            "closed finger {finger} retargeted to {}",
            got[20]
        );
        for (k, c) in got.iter().enumerate() {
            let want = k as f32 / 20.0;
            assert!((c - want).abs() < 0.2, "finger {finger} at {want}: {c}");
        }
    }
}

#[test]
fn thumb_bend_follows_and_fingers_stay_put() {
    let mut prev = -1.0;
    for k in 0..=10 {
        let b = k as f32 / 10.0;
        let c = solve_once([0.3, b, 0.5, 0.5, 0.5, 0.5], ArmId::Left);
        assert!(c[1] >= prev - 0.02, "thumb bend fell to {} at {b}", c[1]);
        prev = c[1];
        for (f, v) in c.iter().enumerate().skip(2) {
            assert!(
                (v - 0.5).abs() < 0.2,
                "finger {f} moved to {v} with the thumb at {b}"
            );
        }
    }
    assert!(prev > 0.7, "a fully bent thumb retargeted to {prev}");
}

#[test]
fn commands_stay_within_limits_for_any_hand() {
    // Hands no robot can match: joints scattered up to 10 cm, fingers bent backwards.
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 40) as f32 / (1u64 << 24) as f32 - 0.5
    };
    let mut stream = Retargeter::new(RetargetConfig::default(), ArmId::Right);
    for _ in 0..200 {
        let mut h = HumanHand::adult().pose(wrist(0.0), &[0.5; 6], ArmId::Right);
        for j in &mut h.joints[1..] {
            j.coords += Vector3::new(next(), next(), next()) * 0.2;
        }
        let s = stream.solve(&h);
        for c in s.command.iter().chain(&s.raw) {
            assert!((0.0..=1.0).contains(c) && c.is_finite(), "{s:?}");
        }
    }
}

#[test]
fn right_and_left_hands_and_any_wrist_orientation_give_the_same_command() {
    let intent = [0.4, 0.7, 0.2, 0.5, 0.8, 1.0];
    let r = solve_once(intent, ArmId::Right);
    let l = solve_once(intent, ArmId::Left);
    for k in 0..6 {
        assert!((r[k] - l[k]).abs() < 1e-3, "{r:?} vs {l:?}");
    }
    // Vectors are taken in the palm's frame: turning the whole hand changes nothing.
    let hand = HumanHand::adult();
    let turned = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 0.9),
        UnitQuaternion::from_euler_angles(1.0, -0.4, 2.5),
    );
    let a = human_vectors(&hand.pose(wrist(0.0), &intent, ArmId::Right), ArmId::Right);
    let b = human_vectors(&hand.pose(turned, &intent, ArmId::Right), ArmId::Right);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).norm() < 1e-5);
    }
}

#[test]
fn a_recording_round_trips_through_its_json() {
    let rec = recording(2.0, 30.0, |t| [0.0, 0.0, t as f32 / 2.0, 0.0, 0.0, 0.0]);
    let back = Recording::from_json(rec.to_json().as_bytes()).expect("valid");
    assert_eq!(back.frames.len(), rec.frames.len());
    assert_eq!(back.markers, rec.markers);
    back.require_hands(&[ArmId::Right, ArmId::Left])
        .expect("both hands");
    for (a, b) in back.frames.iter().zip(&rec.frames) {
        let (a, b) = (a.right.unwrap(), b.right.unwrap());
        assert!((a.joints[9] - b.joints[9]).norm() < 1e-6);
    }
    // A hand closed throughout is as long along its bones as an open one: not a units error.
    let fist = recording(2.0, 10.0, |_| [1.0; 6]);
    Recording::from_json(fist.to_json().as_bytes()).expect("a closed hand is still a hand");
    // Interpolation half-way between two frames.
    let mid = back.hand_at(ArmId::Right, 1.0 / 60.0).unwrap();
    let (f0, f1) = (back.frames[0].right.unwrap(), back.frames[1].right.unwrap());
    let want = (f0.joints[9].coords + f1.joints[9].coords) * 0.5;
    assert!((mid.joints[9].coords - want).norm() < 1e-6);
}

/// The JSON document of a valid two-second recording, to break.
fn doc() -> Value {
    serde_json::from_str(&recording(2.0, 10.0, |_| [0.2; 6]).to_json()).unwrap()
}

fn refusal(v: &Value) -> RecordingError {
    Recording::from_json(v.to_string().as_bytes()).expect_err("must be refused")
}

#[test]
fn bad_recordings_are_refused_naming_the_problem() {
    type Edit = fn(&mut Value);
    let cases: Vec<(&str, Edit, &str, &str)> = vec![
        ("not json", |v| *v = json!("x"), "malformed", "invalid type"),
        (
            "schema",
            |v| v["schema"] = json!("other/2"),
            "schema",
            "other/2",
        ),
        (
            "no frames",
            |v| v["frames"] = json!([]),
            "too_short",
            "no frames",
        ),
        (
            "too short",
            |v| {
                let f = v["frames"].as_array().unwrap()[..5].to_vec();
                v["frames"] = json!(f);
            },
            "too_short",
            "0.40 s",
        ),
        (
            "NaN (JSON null)",
            |v| v["frames"][3]["right"]["joints"][7][1] = Value::Null,
            "malformed",
            "null",
        ),
        (
            "a joint missing",
            |v| {
                v["frames"][4]["left"]["joints"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            },
            "invalid_frame",
            "24 joints, expected 25",
        ),
        (
            "a joint of two numbers",
            |v| v["frames"][4]["left"]["joints"][9] = json!([0.1, 0.2]),
            "invalid_frame",
            "index-finger-tip",
        ),
        (
            "time going back",
            |v| v["frames"][6]["t"] = json!(0.1),
            "invalid_frame",
            "times must increase",
        ),
        (
            "zero quaternion",
            |v| v["frames"][2]["right"]["wrist"] = json!([0, 1.2, -0.4, 0, 0, 0, 0]),
            "invalid_frame",
            "length 0.000",
        ),
        (
            "wrist joint elsewhere",
            |v| v["frames"][2]["right"]["wrist"][0] = json!(1.0),
            "invalid_frame",
            "joint 0 (the wrist)",
        ),
        (
            "millimetres stated as metres",
            scale_1000,
            "wrong_units",
            "`units: \"mm\"`",
        ),
        (
            "metres stated as centimetres",
            |v| v["units"] = json!("cm"),
            "wrong_units",
            "`units: \"m\"`",
        ),
        (
            "a marker after the end",
            |v| v["markers"][0]["t"] = json!(9.0),
            "invalid_marker",
            "outside the recording",
        ),
        (
            "a marker with spaces",
            |v| v["markers"][0]["name"] = json!("pick up"),
            "invalid_marker",
            "pick up",
        ),
        (
            "an unknown field",
            |v| v["fps"] = json!(60),
            "malformed",
            "fps",
        ),
    ];
    for (what, edit, kind, word) in cases {
        let mut v = doc();
        edit(&mut v);
        let e = refusal(&v);
        assert_eq!(e.kind(), kind, "{what}: {e}");
        assert!(e.to_string().contains(word), "{what}: `{e}` lacks `{word}`");
    }
}

fn scale_1000(v: &mut Value) {
    for f in v["frames"].as_array_mut().unwrap() {
        for side in ["right", "left"] {
            let h = &mut f[side];
            for k in 0..3 {
                h["wrist"][k] = json!(h["wrist"][k].as_f64().unwrap() * 1000.0);
            }
            for j in h["joints"].as_array_mut().unwrap() {
                for c in j.as_array_mut().unwrap() {
                    *c = json!(c.as_f64().unwrap() * 1000.0);
                }
            }
        }
    }
}

#[test]
fn hands_a_task_needs_must_be_tracked_throughout() {
    let mut v = doc();
    for f in v["frames"].as_array_mut().unwrap() {
        f.as_object_mut().unwrap().remove("left");
    }
    let rec = Recording::from_json(v.to_string().as_bytes()).unwrap();
    rec.require_hands(&[ArmId::Right])
        .expect("one-armed tasks use the right hand");
    let e = rec.require_hands(&[ArmId::Right, ArmId::Left]).unwrap_err();
    assert_eq!(e.kind(), "missing_hand");
    assert!(e.to_string().contains("left hand is never tracked"), "{e}");

    // Lost for 0.7 s in the middle (frames at 10 Hz): refused; for 0.3 s: bridged.
    let mut v = doc();
    for k in 5..12 {
        v["frames"][k].as_object_mut().unwrap().remove("right");
    }
    let rec = Recording::from_json(v.to_string().as_bytes()).unwrap();
    let e = rec.require_hands(&[ArmId::Right]).unwrap_err();
    assert!(e.to_string().contains("0.40 s to 1.20 s"), "{e}");
    let mut v = doc();
    for k in 5..8 {
        v["frames"][k].as_object_mut().unwrap().remove("right");
    }
    let rec = Recording::from_json(v.to_string().as_bytes()).unwrap();
    rec.require_hands(&[ArmId::Right])
        .expect("a 0.4 s gap is bridged");
    assert!(rec.hand_at(ArmId::Right, 0.6).is_some());
}

/// A column-major 4 × 4 matrix of `iso`.
fn matrix(iso: &Isometry3<f32>) -> Vec<f32> {
    iso.to_homogeneous().as_slice().to_vec()
}

#[test]
fn vuer_logs_in_both_layouts_convert_to_the_same_frames() {
    let rec = recording(1.5, 30.0, |t| [0.1, 0.5, t as f32 / 1.5, 0.3, 0.3, 0.3]);
    let mut television = String::new();
    let mut newer = Vec::new();
    for (i, f) in rec.frames.iter().enumerate() {
        let ts = 1_700_000_000_000.0 + f.t * 1000.0;
        let (r, l) = (f.right.unwrap(), f.left.unwrap());
        let marks = |h: &dexfly_teleop::recording::HandPose| {
            h.joints
                .iter()
                .map(|p| vec![p.x, p.y, p.z])
                .collect::<Vec<_>>()
        };
        let ev = json!({"etype": "HAND_MOVE", "ts": ts, "value": {
            "rightHand": matrix(&r.wrist), "leftHand": matrix(&l.wrist),
            "rightLandmarks": marks(&r), "leftLandmarks": marks(&l),
            "rightState": {"pinching": false}, "leftState": {"pinching": false}}});
        television.push_str(&ev.to_string());
        television.push('\n');
        if i == 3 {
            // Vuer repeats a frame now and then, and logs other events between.
            television.push_str(&ev.to_string());
            television.push('\n');
            television.push_str("{\"etype\": \"CAMERA_MOVE\", \"ts\": 1, \"value\": {}}\n");
        }
        // The newer layout: every joint as a matrix (orientation irrelevant here).
        let joints = |h: &dexfly_teleop::recording::HandPose| -> Vec<f32> {
            let mut out = matrix(&h.wrist);
            for p in &h.joints[1..] {
                out.extend(matrix(&Isometry3::translation(p.x, p.y, p.z)));
            }
            out
        };
        newer.push(json!({"etype": "HAND_MOVE", "ts": ts,
            "value": {"right": joints(&r), "left": joints(&l)}}));
    }
    let a = from_vuer_log(television.as_bytes()).expect("Open-TeleVision layout");
    let b = from_vuer_log(serde_json::to_string(&newer).unwrap().as_bytes()).expect("newer");
    for got in [&a, &b] {
        assert_eq!(got.frames.len(), rec.frames.len());
        for (x, y) in got.frames.iter().zip(&rec.frames) {
            assert!((x.t - y.t).abs() < 1e-6);
            let (x, y) = (x.right.unwrap(), y.right.unwrap());
            assert!((x.wrist.rotation.angle_to(&y.wrist.rotation)) < 1e-4);
            for j in 0..JOINTS {
                assert!((x.joints[j] - y.joints[j]).norm() < 1e-5);
            }
        }
    }
    let e = from_vuer_log(b"{\"etype\": \"CAMERA_MOVE\", \"ts\": 1, \"value\": {}}\n").unwrap_err();
    assert!(e.to_string().contains("no HAND_MOVE events"), "{e}");
    let bad = television.replacen("\"rightHand\":[", "\"rightHand\":[1,", 1);
    let e = from_vuer_log(bad.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("17 numbers, not 16"), "{e}");
}
