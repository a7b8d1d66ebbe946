//! The simulator every stage of the flywheel runs in: a rapier3d world with the robots, the
//! object and environment catalogs, the four tasks with their success tests and rewards, and the
//! scripted seed demonstrations.

pub mod catalog;
pub mod custom;
pub mod episode;
pub mod live;
pub mod mjcf;
pub mod objects;
pub mod perturb;
pub mod robot;
pub mod seed;
pub mod tasks;
pub mod teleop;
pub mod world;

/// Errors of the simulation layer.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("catalog: {0}")]
    Catalog(String),
    #[error("unknown object `{0}`")]
    UnknownObject(String),
    #[error("unknown environment {0}")]
    UnknownEnv(u32),
    #[error("unknown pose {0} for task {1}")]
    UnknownPose(u32, dexfly_core::Task),
    #[error("object `{0}` cannot be used for task {1}")]
    ObjectNotForTask(String, dexfly_core::Task),
    #[error("action does not fit the robot: {0}")]
    BadAction(String),
    #[error("object: {0}")]
    Object(String),
    #[error("MJCF: {0}")]
    Mjcf(String),
    /// The recording's own error says what is wrong with it (frame, hand, field).
    #[error(transparent)]
    Recording(#[from] dexfly_teleop::RecordingError),
    #[error(
        "the {arm} palm target at t = {t:.2} s is {distance_m:.2} m from the arm's shoulder; the \
         arm spans at most {reach_m:.2} m (check the recording's origin and units)"
    )]
    OutOfReach {
        arm: &'static str,
        t: f32,
        distance_m: f32,
        reach_m: f32,
    },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
