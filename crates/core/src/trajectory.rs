//! Trajectories: what a seed, an augmented demo and a policy rollout all are.

use serde::{Deserialize, Serialize};
use std::{fmt, str::FromStr};

use crate::layout::{ARM_ACTION, ARM_JOINTS, HAND_ACTUATORS, HAND_JOINTS, OBJECT_STATE};
use crate::{ArmId, layout::ARM_PROPRIO};
use crate::{EnvId, Error, Layout, ObjectId, Pose, PoseId, RobotKind, Task};

/// Version of the trajectory file layout; bump on any change of the step or metadata schema.
pub const FORMAT_VERSION: u32 = 1;

/// Where a trajectory came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// A teleoperated (or scripted stand-in) seed demonstration.
    Seed,
    /// Produced by A_EP trajectory editing and replay.
    Augmented,
    /// A success-filtered rollout of the combined policy.
    Rollout,
    /// Generated for a baseline run.
    Baseline,
    /// A seed recorded by a person: hand tracking retargeted onto the robot (`dexfly-teleop`).
    Teleop,
}

impl Source {
    pub const ALL: [Source; 5] = [
        Source::Seed,
        Source::Augmented,
        Source::Rollout,
        Source::Baseline,
        Source::Teleop,
    ];
    pub fn as_str(self) -> &'static str {
        match self {
            Source::Seed => "seed",
            Source::Augmented => "augmented",
            Source::Rollout => "rollout",
            Source::Baseline => "baseline",
            Source::Teleop => "teleop",
        }
    }
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Source {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        Source::ALL
            .into_iter()
            .find(|x| x.as_str() == s)
            .ok_or_else(|| Error::UnknownSource(s.to_owned()))
    }
}

/// One scenario configuration: which object, which environment, which spatial configuration.
/// Together with the sim seed it fully determines the initial world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    pub task: Task,
    pub object_id: ObjectId,
    pub env_id: EnvId,
    pub pose_id: PoseId,
    /// The sampled initial object pose (world frame; for pour, the cup).
    pub object_pose: Pose,
    /// Second object's initial pose where the task has one (pour: the bowl).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_pose: Option<Pose>,
}

/// Frame in which an augmentation segment is expressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentFrame {
    /// Relative to the manipulated object (approach, grasp).
    Object,
    /// Relative to the target object (pour over the bowl).
    Target,
    /// Replayed relative to the pose where the previous segment ended (lift, hold, release).
    World,
}

/// A subtask segment of one arm's action sequence, `[start, end)` in control steps.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Subtask {
    pub arm: ArmId,
    pub name: String,
    pub start: u32,
    pub end: u32,
    pub frame: SegmentFrame,
}

/// Geometry for the 3D view (Foxglove scene primitives, dashboard replay).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Shape {
    Cuboid {
        half_extents: [f32; 3],
    },
    Sphere {
        radius: f32,
    },
    /// Axis along local z.
    Cylinder {
        radius: f32,
        half_height: f32,
    },
    /// Axis along local z.
    Capsule {
        radius: f32,
        half_height: f32,
    },
    ConvexHull {
        points: Vec<[f32; 3]>,
    },
    /// A triangle mesh as uploaded (issue 25): drawn as it is, while the simulator collides
    /// with its convex decomposition. Each triangle indexes `vertices`.
    Mesh {
        vertices: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
    },
}

/// A piece of geometry attached to a named frame (a link, an object, the world).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneObject {
    pub name: String,
    /// Name of the frame it moves with (one of `TrajectoryMeta::frame_names`, or `world`).
    pub frame: String,
    /// Pose of the shape in that frame.
    pub local: Pose,
    pub shape: Shape,
    /// RGBA in 0..1.
    pub color: [f32; 4],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryMeta {
    pub format_version: u32,
    pub task: Task,
    pub robot: RobotKind,
    pub scenario: Scenario,
    pub source: Source,
    /// Flywheel iteration that produced it (0 = seed / warm-up input).
    pub iteration: u32,
    /// Hash of the generator configuration (hex), so equal configs are recognisable.
    pub config_hash: String,
    pub sim_seed: u64,
    pub success: bool,
    /// Number of control steps.
    pub length: u32,
    pub control_hz: f32,
    pub physics_hz: f32,
    pub subtasks: Vec<Subtask>,
    /// Trajectory this one was derived from (augmentation source), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<String>,
    /// Program and version that wrote it.
    pub generator: String,
    /// Names of the frames in `Step::frames` (robot links, then objects).
    pub frame_names: Vec<String>,
    /// Static geometry for the 3D view, attached to frames.
    pub scene: Vec<SceneObject>,
    /// Where the manipulated object came from when it is not one of the catalog's own: the
    /// upload and the version of its preparation (absent for built-in objects).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object_source: Option<ObjectSource>,
}

/// An uploaded object's identity (issue 25): the upload's id, the version of its preparation
/// and the SHA-256 of the mesh file (the scenario's `object_id` is its catalog key).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObjectSource {
    /// The service's object id; absent for an entry `dexfly object add` prepared from a file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upload_id: Option<i64>,
    pub version: u32,
    pub mesh_sha256: String,
}

/// State of one free object: 13 floats.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ObjectState {
    pub pose: Pose,
    pub lin_vel: [f32; 3],
    pub ang_vel: [f32; 3],
}

/// Proprioception of one arm + hand.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ArmProprio {
    /// 7 arm joints then 12 hand joints (rad).
    pub joint_pos: Vec<f32>,
    /// Same order (rad/s).
    pub joint_vel: Vec<f32>,
    /// End-effector (palm) pose, world frame.
    pub ee: Pose,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Observation {
    pub objects: Vec<ObjectState>,
    pub arms: Vec<ArmProprio>,
}

/// Command for one arm: where the end-effector should be and how closed each hand actuator is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmAction {
    pub ee_target: Pose,
    /// Hand actuator targets, 0 = open .. 1 = closed.
    pub hand: [f32; HAND_ACTUATORS],
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Action {
    /// In `RobotKind::arms()` order.
    pub arms: Vec<ArmAction>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Seconds since the start of the episode.
    pub t: f32,
    pub obs: Observation,
    pub action: Action,
    pub reward: f32,
    pub success: bool,
    /// World poses of `TrajectoryMeta::frame_names` (may be empty when not recorded).
    pub frames: Vec<Pose>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    pub meta: TrajectoryMeta,
    pub steps: Vec<Step>,
}

impl ObjectState {
    pub fn write_to(&self, out: &mut Vec<f32>) {
        out.extend_from_slice(&self.pose.to_array());
        out.extend_from_slice(&self.lin_vel);
        out.extend_from_slice(&self.ang_vel);
    }
    pub fn from_slice(v: &[f32]) -> ObjectState {
        ObjectState {
            pose: Pose::from_slice(&v[0..7]),
            lin_vel: [v[7], v[8], v[9]],
            ang_vel: [v[10], v[11], v[12]],
        }
    }
}

impl Observation {
    /// Flat vector in `Layout` order.
    pub fn to_vec(&self) -> Vec<f32> {
        let mut out =
            Vec::with_capacity(self.objects.len() * OBJECT_STATE + self.arms.len() * ARM_PROPRIO);
        for o in &self.objects {
            o.write_to(&mut out);
        }
        for a in &self.arms {
            out.extend_from_slice(&a.joint_pos);
            out.extend_from_slice(&a.joint_vel);
            out.extend_from_slice(&a.ee.to_array());
        }
        out
    }

    /// Inverse of [`Observation::to_vec`]; `None` if the length does not match the layout.
    pub fn from_slice(layout: &Layout, v: &[f32]) -> Option<Observation> {
        if v.len() != layout.obs_dim() {
            return None;
        }
        let objects = (0..layout.num_objects)
            .map(|i| ObjectState::from_slice(&v[i * OBJECT_STATE..(i + 1) * OBJECT_STATE]))
            .collect();
        let n = ARM_JOINTS + HAND_JOINTS;
        let arms = layout
            .arms
            .iter()
            .map(|a| {
                let b = &v[a.proprio_offset..a.proprio_offset + ARM_PROPRIO];
                ArmProprio {
                    joint_pos: b[..n].to_vec(),
                    joint_vel: b[n..2 * n].to_vec(),
                    ee: Pose::from_slice(&b[2 * n..]),
                }
            })
            .collect();
        Some(Observation { objects, arms })
    }
}

impl ArmAction {
    pub fn write_to(&self, out: &mut Vec<f32>) {
        out.extend_from_slice(&self.ee_target.to_array());
        out.extend_from_slice(&self.hand);
    }
    pub fn from_slice(v: &[f32]) -> ArmAction {
        let mut hand = [0.0; HAND_ACTUATORS];
        hand.copy_from_slice(&v[7..ARM_ACTION]);
        ArmAction {
            ee_target: Pose::from_slice(&v[..7]),
            hand,
        }
    }
}

impl Action {
    pub fn to_vec(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.arms.len() * ARM_ACTION);
        for a in &self.arms {
            a.write_to(&mut out);
        }
        out
    }

    /// Inverse of [`Action::to_vec`]; quaternions are re-normalised (a policy's raw output is not
    /// unit length). `None` if the length does not match the layout.
    pub fn from_slice(layout: &Layout, v: &[f32]) -> Option<Action> {
        if v.len() != layout.action_dim() {
            return None;
        }
        let arms = layout
            .arms
            .iter()
            .map(|a| {
                let mut arm =
                    ArmAction::from_slice(&v[a.action_offset..a.action_offset + ARM_ACTION]);
                let q = &mut arm.ee_target.quat;
                let n = q.iter().map(|x| x * x).sum::<f32>().sqrt();
                if n > 1e-6 {
                    q.iter_mut().for_each(|x| *x /= n);
                } else {
                    *q = [0.0, 0.0, 0.0, 1.0];
                }
                arm
            })
            .collect();
        Some(Action { arms })
    }
}

impl Trajectory {
    pub fn layout(&self) -> Layout {
        Layout::of(self.meta.task)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_vectors_round_trip() {
        for task in Task::ALL {
            let layout = Layout::of(task);
            let obs_v: Vec<f32> = (0..layout.obs_dim()).map(|i| i as f32 * 0.5).collect();
            let obs = Observation::from_slice(&layout, &obs_v).unwrap();
            assert_eq!(obs.to_vec(), obs_v);
            let mut act_v: Vec<f32> = (0..layout.action_dim()).map(|i| i as f32).collect();
            for a in &layout.arms {
                act_v[a.action_offset + 3..a.action_offset + 7]
                    .copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
            }
            let act = Action::from_slice(&layout, &act_v).unwrap();
            assert_eq!(act.to_vec(), act_v);
            assert!(Observation::from_slice(&layout, &obs_v[1..]).is_none());
        }
    }
}
