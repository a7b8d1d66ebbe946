//! The flywheel pipeline (paper Sections 4–5) as a stage graph: warm-up A_EP → D_1, then per
//! iteration train the base on D_i, the residual on the frozen base over new objects, evaluate on
//! T_O(i) and T_OEP, roll the combined policy out on new objects (D_O^i) and A_EP them into
//! D_i+1. Baselines and ablations are run kinds on the same graph (a data source for D_1 and the
//! stages a kind has); a run directory holds the manifest, resumable stage markers and a report
//! built from the directory alone.
//!
//! Modules, one way: `rundir` (markers, manifest) ← `context` (the run in progress) ← `stages/*`
//! (one file per stage, typed outputs) ← `report` (from the run directory) ← `pipeline` (the
//! graph).
//!
//! # API (what the CLI and the service worker call)
//! - [`FlywheelConfig::preset`]`(task, kind, preset)` → a config; [`pipeline::run`]`(catalog,
//!   &cfg, seed_file, out, &hooks)` → [`RunReport`]. [`Hooks`] carries a progress callback
//!   ([`Progress`]: stage, iteration, done, total) and a cancellation check; a re-run on the
//!   same `out` skips every stage whose marker exists.
//! - [`pipeline::reevaluate`]: a finished run's policies on `T_O(i)` or `T_OEP` again.
//! - Glue underneath: [`SimEnv`] (the simulator as a policy `Environment`),
//!   [`load_demonstrations`], [`rollout()`] and [`player::play`].

mod context;
pub mod env;
pub mod evalset;
pub mod heldout;
pub mod metrics;
pub mod pipeline;
pub mod plan;
pub mod player;
pub mod report;
pub mod rollout;
pub mod rundir;
mod seeds;
pub mod stages;
pub mod tables;

pub use evalset::{SetId, SetResult, eval_figures};
pub use heldout::HeldOut;
pub use pipeline::{DatasetOut, Hooks, Manifest, Progress, Stage, reevaluate, run, run_datasets};
pub use plan::{AepObjects, FlywheelConfig, Plan, Preset, RunKind};
pub use report::{IterationReport, RunReport};
pub use rundir::{RunDir, StageKey};
pub use stages::{ScenarioTally, dataset_scenarios};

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
    /// The request cannot be run as asked: a seed of another task, a run directory that holds
    /// another configuration, a set or iteration the run does not have. Fix the request.
    #[error("invalid input: {0}")]
    Invalid(String),
    #[error(transparent)]
    Parse(#[from] dexfly_spec::ParseError),
    /// A file the run reads back (a stage marker, a seed, a report) is not what it should be.
    #[error("{path}: {reason}")]
    Corrupt { path: String, reason: String },
    /// The run produced nothing to go on with (no successful trajectory to train on): running
    /// it again with the same configuration gives the same outcome.
    #[error("{0}")]
    NoData(String),
    #[error("canceled")]
    Canceled,
    /// A stage was about to train or collect on a configuration of a held-out test set: a bug
    /// in the run's samplers, never the request's fault.
    #[error("internal error: {stage} would train on {config}, which is held out for testing")]
    HeldOutLeak { stage: String, config: String },
}

/// How a caller should treat a failure (the worker decides with it whether a retry can help).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorClass {
    /// The request is wrong; a retry gives the same answer.
    BadInput,
    /// The machine failed (I/O: a full disk, a lost mount); a retry may succeed.
    Transient,
    /// The run itself cannot succeed as configured, or a stored file is damaged.
    Permanent,
}

impl Error {
    pub fn class(&self) -> ErrorClass {
        match self {
            Error::Invalid(_) | Error::Parse(_) => ErrorClass::BadInput,
            Error::Io { .. } => ErrorClass::Transient,
            Error::Augment(dexfly_augment::Error::Io { .. }) => ErrorClass::Transient,
            Error::Policy(dexfly_policy::Error::Io { .. }) => ErrorClass::Transient,
            Error::Sim(_)
            | Error::Policy(_)
            | Error::Dataset { .. }
            | Error::Augment(_)
            | Error::Corrupt { .. }
            | Error::NoData(_)
            | Error::HeldOutLeak { .. }
            | Error::Canceled => ErrorClass::Permanent,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn corrupt(path: &std::path::Path, reason: impl std::fmt::Display) -> Error {
    Error::Corrupt {
        path: path.display().to_string(),
        reason: reason.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_say_whether_a_retry_can_help() {
        assert_eq!(Error::Invalid("x".into()).class(), ErrorClass::BadInput);
        let parse = "o:0".parse::<SetId>().unwrap_err();
        assert_eq!(Error::from(parse).class(), ErrorClass::BadInput);
        let io = Error::Io {
            path: "/x".into(),
            source: std::io::Error::other("disk full"),
        };
        assert_eq!(io.class(), ErrorClass::Transient);
        assert_eq!(Error::NoData("none".into()).class(), ErrorClass::Permanent);
        let c = corrupt(std::path::Path::new("/r/run.json"), "trailing bytes");
        assert_eq!(c.class(), ErrorClass::Permanent);
        assert_eq!(c.to_string(), "/r/run.json: trailing bytes");
    }
}
