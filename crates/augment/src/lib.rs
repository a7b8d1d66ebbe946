//! A_EP, the warm-up stage's augmentor (MimicGen-style): cut a source demo into per-arm subtask
//! segments, move each segment into a new scenario (object, environment, spatial configuration),
//! simulate the edited actions and keep the successes, in finite mode. Its output is D_1 (from the
//! seed) and, inside the flywheel, the environment/pose expansion of every D_O^i.
//!
//! # API
//! - [`SourceDemo`]: a validated source trajectory with its content id and segments
//!   ([`segment::segments_of`]: recorded subtasks, or [`segment::auto_segments`]).
//! - [`transform::edit_actions`]: the trajectory edit (SE(3) segment transform + blending).
//! - [`ScenarioSampler`] and [`curriculum`]: which (object, env, pose) scenarios to generate.
//! - [`finite::collect`]: finite-mode collection over scenarios on worker threads.
//! - [`Augmentor`]`::run(out, progress) -> `[`AugmentReport`]: all of it, writing
//!   `trajectories/<id>.mcap`, `attempts.jsonl` and `manifest.json` under `out`.
//!
//! See `crates/augment/README.md` for the rules (frames, blending, determinism, outputs).

pub mod augmentor;
pub mod config;
pub mod curriculum;
pub mod finite;
mod output;
pub mod sampler;
pub mod seeds;
pub mod segment;
pub mod source;
pub mod transform;

pub use augmentor::{
    AttemptRecord, AugmentOutcome, AugmentReport, Augmentor, CategoryTally, ObjectTally, Progress,
    ReplayedAttempt, replay_attempt,
};
pub use config::{ActionNoise, AugmentConfig, Factors, PoseJitter, SourceSelection};
pub use dexfly_spec::AugmentOverrides;
pub use finite::{Fill, FiniteMode, Stopped};
pub use output::{
    ATTEMPTS_FILE, FAILED_DIR, MANIFEST_FILE, Manifest, ManifestFile, SOURCES_DIR, TRAJECTORIES_DIR,
};
pub use sampler::{Sampling, ScenarioSampler, ScenarioSpec};
pub use source::SourceDemo;

use std::path::PathBuf;

/// Errors of augmentation: bad input (sources, factors, counts), simulation and file errors.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("no source demonstration given")]
    NoSources,
    #[error("source {source_id} is a {found} trajectory, not {expected}")]
    SourceTask {
        source_id: String,
        expected: dexfly_core::Task,
        found: dexfly_core::Task,
    },
    #[error("source {0} is not a successful trajectory; only successes can be augmented")]
    SourceFailed(String),
    #[error("source {0}: {1}")]
    BadSource(String, String),
    #[error("the number of scenarios must be at least 1")]
    NoScenarios,
    #[error("{requested} scenarios asked for, but objects × envs × poses holds only {available}")]
    TooManyScenarios { requested: usize, available: usize },
    #[error("empty factor list: {0}")]
    EmptyFactor(&'static str),
    #[error("bad configuration: {0}")]
    BadConfig(String),
    /// The caller's cancellation check returned true; nothing was published.
    #[error("canceled")]
    Canceled,
    #[error(
        "segment {name:?} of arm {arm} uses the target frame, but the {which} scenario has no target pose"
    )]
    MissingTarget {
        arm: dexfly_core::ArmId,
        name: String,
        which: &'static str,
    },
    #[error(transparent)]
    Sim(#[from] dexfly_sim::Error),
    #[error(transparent)]
    Dataset(#[from] dexfly_dataset::DatasetError),
    #[error("cannot {action} {}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{0} already holds an augmentation (manifest.json); choose an empty directory")]
    OutputExists(PathBuf),
    #[error("a worker thread panicked: {0}")]
    Worker(String),
}

impl Error {
    pub(crate) fn io(
        action: &'static str,
        path: impl Into<PathBuf>,
        source: std::io::Error,
    ) -> Self {
        Error::Io {
            action,
            path: path.into(),
            source,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
