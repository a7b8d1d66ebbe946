//! The simulator every stage of the flywheel runs in: a rapier3d world with the robots, the
//! object and environment catalogs, the four tasks with their success tests and rewards, and the
//! scripted seed demonstrations.

pub mod catalog;
pub mod custom;
pub mod episode;
pub mod mjcf;
pub mod objects;
pub mod perturb;
pub mod robot;
pub mod seed;
pub mod tasks;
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
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
