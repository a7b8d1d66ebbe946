//! The flywheel pipeline (paper Sections 4–5): warm-up A_EP → D_1, then per iteration train the
//! base on D_i, the residual on the frozen base over new objects, evaluate on T_O(i) and T_OEP,
//! roll the combined policy out on new objects (D_O^i) and A_EP them into D_i+1; baselines and
//! ablations as run kinds; a run directory with a manifest, resumable stage markers and a report.
//!
//! # API (what the CLI and the service worker call)
//! - [`FlywheelConfig::preset`]`(task, kind, preset)` → a config; [`pipeline::run`]`(catalog,
//!   &cfg, seed_file, out, &hooks)` → [`RunReport`]. [`Hooks`] carries a progress callback
//!   ([`Progress`]: stage, iteration, done, total) and a cancellation check; a re-run on the
//!   same `out` skips every stage whose marker exists.
//! - [`pipeline::reevaluate`]: a finished run's policies on `T_O(i)` or `T_OEP` again.
//! - Glue underneath: [`SimEnv`] (the simulator as a policy `Environment`),
//!   [`load_demonstrations`], [`rollout`] and [`player::play`].

pub mod baseline;
pub mod env;
pub mod evalset;
pub mod metrics;
pub mod pipeline;
pub mod plan;
pub mod player;
pub mod report;
pub mod rollout;
pub mod rundir;
mod seeds;

pub use evalset::{SetId, SetResult, eval_figures};
pub use pipeline::{DatasetOut, Hooks, Manifest, Progress, Stage, reevaluate, run, run_datasets};
pub use plan::{AepObjects, FlywheelConfig, Plan, Preset, RunKind};
pub use report::{IterationReport, RunReport};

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
    #[error(transparent)]
    Augment(#[from] dexfly_augment::Error),
    #[error("invalid input: {0}")]
    Invalid(String),
    #[error("canceled")]
    Canceled,
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
