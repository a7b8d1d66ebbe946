//! Domain types shared by every stage of the flywheel: what a task, an action, an observation,
//! a scenario and a trajectory are. No I/O lives here; files are `dexfly-dataset`'s job and
//! physics is `dexfly-sim`'s.

mod category;
pub mod hand;
pub mod hull;
mod ids;
pub mod layout;
mod look;
mod pose;
mod task;
mod trajectory;

pub use category::Category;
pub use ids::{EnvId, ObjectId, PoseId, TrajectoryId};
pub use layout::{ArmLayout, Layout};
pub use look::{Lighting, Look, Texture};
pub use pose::Pose;
pub use task::{ArmId, RobotKind, Task};
pub use trajectory::{
    Action, ArmAction, ArmProprio, FORMAT_VERSION, ObjectSource, ObjectState, Observation,
    Scenario, SceneObject, SegmentFrame, Shape, Source, Step, Subtask, Trajectory, TrajectoryMeta,
};

/// Errors from parsing domain values at the edge (CLI flags, HTTP parameters, file metadata).
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum Error {
    #[error("unknown task `{0}` (expected one of: grasp, pour, lift, handover)")]
    UnknownTask(String),
    #[error("unknown source `{0}` (expected one of: seed, augmented, rollout, baseline, teleop)")]
    UnknownSource(String),
    #[error("unknown arm `{0}` (expected right or left)")]
    UnknownArm(String),
    #[error("unknown robot `{0}`")]
    UnknownRobot(String),
    #[error(
        "unknown category `{0}` (expected one of: ball, box, can, bottle, produce, cup, bowl, irregular)"
    )]
    UnknownCategory(String),
    #[error("invalid id `{0}`: {1}")]
    InvalidId(String, &'static str),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
