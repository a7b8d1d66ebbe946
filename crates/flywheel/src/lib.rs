//! The glue of the flywheel loop: the simulator seen as a policy [`dexfly_policy::Environment`],
//! stored trajectories turned into imitation [`dexfly_policy::Episode`]s, and rollouts that
//! measure a base (+ residual) policy's success rate in simulation.

pub mod env;
pub mod rollout;

pub use env::{
    Demonstrations, SimEnv, episode_from_trajectory, find_trajectories, load_demonstrations,
};
pub use rollout::{EpisodeStats, RolloutConfig, RolloutReport, rollout};

/// Errors of the flywheel glue, each naming what was wrong with the input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Sim(#[from] dexfly_sim::Error),
    #[error(transparent)]
    Policy(#[from] dexfly_policy::Error),
    #[error("{path}: {source}")]
    Dataset {
        path: String,
        source: dexfly_dataset::DatasetError,
    },
    #[error("io error at {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("invalid input: {0}")]
    Invalid(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
