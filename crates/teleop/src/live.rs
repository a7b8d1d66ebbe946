//! The live session's wire protocol (`docs/teleop.md`): JSON text messages between the browser
//! and the worker, through the server's bridge. The server checks what a browser sends with
//! [`ClientMsg::parse`] before forwarding it (so a worker never sees a malformed message); the
//! worker parses the same types and answers with [`WorkerMsg`]s.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::recording::HandPose;
use crate::webxr::JOINTS;

/// The largest message a browser may send (a WebXR frame of two hands is ≈ 4 KiB).
pub const MAX_CLIENT_MSG_BYTES: usize = 16 * 1024;
/// Palm speed a rate command is clamped to, m/s.
pub const MAX_SPEED_M_S: f32 = 0.5;
/// Palm turn rate a rate command is clamped to, rad/s.
pub const MAX_TURN_RAD_S: f32 = 2.0;
/// A dropped browser may reconnect this long without losing the episode, s.
pub const RECONNECT_S: f32 = 10.0;

/// Which device produced an input (recorded with it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputSource {
    Keyboard,
    Gamepad,
    Webxr,
    /// A program (tests, scripts, a space mouse driver).
    Script,
}

/// One arm's command for the next control step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum ArmInput {
    /// Keyboard and gamepad: the palm target moves at `vel` (m/s, world frame) and turns at
    /// `ang` (rad/s, world axes); `closure` 0 (open) .. 1 (closed) sets the hand.
    Rate {
        vel: [f32; 3],
        ang: [f32; 3],
        closure: f32,
    },
    /// Absolute: the palm target (world frame, m; quaternion x, y, z, w) and the six actuator
    /// targets (0..1). WebXR's wrists land here after the page's calibration, scripts too.
    Target {
        pos: [f32; 3],
        quat: [f32; 4],
        hand: [f32; 6],
    },
    /// WebXR hand tracking: the wrist pose `[x, y, z, qx, qy, qz, qw]` and the 25 `XRHand`
    /// joint positions (`crate::webxr::JOINT_NAMES` order) in the session's reference space
    /// (WebXR axes, metres), as the page reads them each frame. The worker retargets the
    /// fingers and anchors the wrist on the start palm ([`crate::map::HandStream`]).
    Hand {
        wrist: [f32; 7],
        joints: Vec<[f32; 3]>,
    },
}

impl ArmInput {
    fn check(&self) -> Result<(), String> {
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        match self {
            ArmInput::Rate { vel, ang, closure } => {
                if !finite(vel) || !finite(ang) || !closure.is_finite() {
                    return Err("a rate input holds a number that is not finite".into());
                }
            }
            ArmInput::Target { pos, quat, hand } => {
                if !finite(pos) || !finite(quat) || !finite(hand) {
                    return Err("a target input holds a number that is not finite".into());
                }
                unit(quat)?;
            }
            ArmInput::Hand { wrist, joints } => {
                if joints.len() != JOINTS {
                    return Err(format!(
                        "a hand input has {} joints, WebXR's XRHand has {JOINTS}",
                        joints.len()
                    ));
                }
                if !finite(wrist) || joints.iter().any(|j| !finite(j)) {
                    return Err("a hand input holds a number that is not finite".into());
                }
                unit(&[wrist[3], wrist[4], wrist[5], wrist[6]])?;
                for (k, j) in joints.iter().enumerate() {
                    let d = ((j[0] - wrist[0]).powi(2)
                        + (j[1] - wrist[1]).powi(2)
                        + (j[2] - wrist[2]).powi(2))
                    .sqrt();
                    if d > MAX_JOINT_FROM_WRIST_M {
                        return Err(format!(
                            "joint {} is {d:.2} m from the wrist (over {MAX_JOINT_FROM_WRIST_M} \
                             m: positions must be in metres)",
                            crate::webxr::JOINT_NAMES[k]
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// A hand input as the retargeting's hand pose (`None` for the other modes).
    pub fn hand_pose(&self) -> Option<HandPose> {
        let ArmInput::Hand { wrist, joints } = self else {
            return None;
        };
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(
            wrist[6], wrist[3], wrist[4], wrist[5],
        ));
        let wrist = Isometry3::from_parts(Translation3::new(wrist[0], wrist[1], wrist[2]), rot);
        let mut pts = [Point3::origin(); JOINTS];
        for (p, j) in pts.iter_mut().zip(joints) {
            *p = Point3::new(j[0], j[1], j[2]);
        }
        Some(HandPose { wrist, joints: pts })
    }
}

fn unit(q: &[f32; 4]) -> Result<(), String> {
    let n = q.iter().map(|x| x * x).sum::<f32>().sqrt();
    if (0.5..=1.5).contains(&n) {
        Ok(())
    } else {
        Err(format!("a quaternion has norm {n:.3}, not ≈ 1"))
    }
}

/// The farthest a hand joint may be from its wrist, m (a hand is ≈ 0.2 m long).
pub const MAX_JOINT_FROM_WRIST_M: f32 = 0.4;

/// What the browser sends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClientMsg {
    /// The operator's input sample for the next control step, one entry per arm in the
    /// robot's arm order. `seq` increases; the worker echoes the last applied one as `ack`.
    Input {
        seq: u64,
        source: InputSource,
        arms: Vec<ArmInput>,
    },
    /// Start recording: the world is reset to the scenario's start and the episode begins.
    Record,
    /// Back to the scenario's start without recording (practice).
    Reset,
    /// A subtask begins now for `arm` (`right` / `left`; default: every arm).
    Marker {
        name: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        arm: Option<String>,
    },
    /// End the session: `save` stores the recorded episode as a seed, otherwise it is discarded.
    Stop { save: bool },
}

impl ClientMsg {
    /// Parses and checks a browser's message (size, shape, finite numbers, names).
    pub fn parse(text: &str) -> Result<ClientMsg, String> {
        if text.len() > MAX_CLIENT_MSG_BYTES {
            return Err(format!(
                "a message of {} bytes is over the {MAX_CLIENT_MSG_BYTES}-byte cap",
                text.len()
            ));
        }
        let msg: ClientMsg = serde_json::from_str(text).map_err(|e| format!("{e}"))?;
        match &msg {
            ClientMsg::Input { arms, .. } => {
                if arms.is_empty() || arms.len() > 2 {
                    return Err(format!("an input names {} arms (1 or 2)", arms.len()));
                }
                for a in arms {
                    a.check()?;
                }
            }
            ClientMsg::Marker { name, arm } => {
                let ok = !name.is_empty()
                    && name.len() <= 32
                    && name
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                if !ok {
                    return Err(format!(
                        "marker name {name:?}: 1–32 letters, digits, `_` or `-`"
                    ));
                }
                if let Some(a) = arm
                    && a != "right"
                    && a != "left"
                {
                    return Err(format!("marker arm {a:?}: right or left"));
                }
            }
            ClientMsg::Record | ClientMsg::Reset | ClientMsg::Stop { .. } => {}
        }
        Ok(msg)
    }
}

/// Why a session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The operator stopped and saved: a seed was stored.
    Saved,
    /// The operator stopped without saving.
    Discarded,
    /// No operator activity for the session's `idle_s`.
    Idle,
    /// The browser stayed away longer than [`RECONNECT_S`].
    Disconnected,
    /// The job was canceled (`DELETE /jobs/{id}`).
    Canceled,
    /// Something went wrong on the worker (the message says what).
    Failed,
}

/// What the worker sends (the server adds its own `status` messages, see `docs/teleop.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum WorkerMsg {
    /// On every (re)connection of a browser: the scene to draw and where the episode is.
    Hello(Box<Hello>),
    /// After every control step.
    State(State),
    /// The session is over.
    Ended {
        reason: EndReason,
        message: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        seed_id: Option<i64>,
    },
    /// A message the worker could not act on (the session goes on).
    Error { message: String },
}

/// The first message a browser gets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    pub session: i64,
    pub task: String,
    pub robot: String,
    /// `right`, or `right` and `left`: the order of `ClientMsg::Input::arms`.
    pub arms: Vec<String>,
    pub object_id: String,
    pub env_id: u32,
    pub pose_id: u32,
    pub control_hz: f32,
    /// Control steps a recording may take (the task's failure horizon).
    pub horizon: u32,
    pub idle_s: u32,
    /// Moving frames, in the order of `State::poses` (as the replay viewer's `frames`).
    pub frames: Vec<String>,
    /// The scene's shapes (as the replay viewer's `shapes`).
    pub shapes: serde_json::Value,
    /// The palm targets the episode starts from, per arm (`[x, y, z, qx, qy, qz, qw]`).
    pub start_palms: Vec<[f32; 7]>,
    pub state: State,
}

/// The world after a control step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Control steps since the last reset or `record`.
    pub step: u32,
    /// The last input applied (`ClientMsg::Input::seq`).
    pub ack: u64,
    pub recording: bool,
    /// The task's success test on the current world.
    pub success: bool,
    /// The recording stopped stepping: solved, or at the horizon; save or discard.
    pub held: bool,
    /// Per frame `[x, y, z, qx, qy, qz, qw]`.
    pub poses: Vec<[f32; 7]>,
    /// The palm targets being tracked, per arm.
    pub targets: Vec<[f32; 7]>,
    /// The current subtask per arm (`None` before the first marker).
    pub subtasks: Vec<Option<String>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn client_messages_parse_and_bad_ones_say_why() {
        let m = ClientMsg::parse(
            r#"{"type":"input","seq":3,"source":"keyboard","arms":[{"mode":"rate","vel":[0.1,0,0],"ang":[0,0,0],"closure":0.5}]}"#,
        )
        .unwrap();
        assert!(matches!(m, ClientMsg::Input { seq: 3, .. }));
        let t = ClientMsg::parse(
            r#"{"type":"input","seq":1,"source":"script","arms":[{"mode":"target","pos":[0.5,0,0.3],"quat":[1,0,0,0],"hand":[0,0,0,0,0,0]}]}"#,
        )
        .unwrap();
        assert!(matches!(t, ClientMsg::Input { .. }));
        assert_eq!(
            ClientMsg::parse(r#"{"type":"stop","save":true}"#).unwrap(),
            ClientMsg::Stop { save: true }
        );
        for (bad, why) in [
            (
                r#"{"type":"input","seq":1,"source":"keyboard","arms":[]}"#,
                "0 arms",
            ),
            (
                r#"{"type":"input","seq":1,"source":"script","arms":[{"mode":"target","pos":[0,0,0],"quat":[0,0,0,0],"hand":[0,0,0,0,0,0]}]}"#,
                "norm",
            ),
            (r#"{"type":"marker","name":"a b"}"#, "marker name"),
            (
                r#"{"type":"marker","name":"lift","arm":"middle"}"#,
                "marker arm",
            ),
            (r#"{"type":"fly"}"#, "unknown variant"),
            (
                r#"{"type":"input","seq":1,"source":"keyboard","arms":[{"mode":"fly"}]}"#,
                "unknown variant",
            ),
            (
                r#"{"type":"input","seq":1,"source":"keyboard","arms":[{"mode":"rate","vel":[0,0,0],"ang":[0,0,0],"closure":0,"x":1}]}"#,
                "unknown field",
            ),
        ] {
            let e = ClientMsg::parse(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        let long = format!(r#"{{"type":"marker","name":"{}"}}"#, "x".repeat(20_000));
        assert!(ClientMsg::parse(&long).unwrap_err().contains("cap"));
    }
}
