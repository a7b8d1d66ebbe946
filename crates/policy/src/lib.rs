//! The learning half of the flywheel: a diffusion base policy trained by imitation on `D_i`, a
//! SAC residual policy trained on top of the frozen base, the normalizers both share, and
//! checkpoints that let a killed training job resume. Simulation stays behind [`Environment`], and
//! every policy-in-simulator loop is the one episode runner ([`run_episodes`]).

pub mod base;
mod bench;
mod checkpoint;
pub mod ddim;
pub mod env;
pub mod episode;
mod net;
pub mod normalize;
mod optim;
mod replay;
pub mod residual;

pub use base::{
    BaseActor, BaseConfig, BaseDataset, BasePolicy, ChunkExecutor, DenoiserKind, Episode,
    Prediction, TrainProgress, TrainReport, bench_batched_inference_ms, bench_figures,
};
pub use ddim::DdimScheduler;
pub use env::{EnvError, Environment, PointReach, StepResult};
pub use episode::{
    BaseOnly, Driver, EpisodeResult, EpisodeSpec, Row, RunnerConfig, Stepped, mean_rnr, rnr,
    run_episodes,
};
pub use normalize::{Normalizer, Normalizers};
pub use residual::{
    Combined, Counters, EvalReport, ResidualConfig, ResidualPolicy, ResidualProgress,
    ResidualTrainer, evaluate, exploration_probability, success_bonus as residual_success_bonus,
    train_residual,
};

/// Errors of the policy crate: bad shapes and values at the API edge, I/O and libtorch failures.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    Dim {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("invalid input: {0}")]
    Invalid(String),
    #[error("invalid config: {0}")]
    Config(String),
    #[error("checkpoint {path}: {reason}")]
    Checkpoint { path: String, reason: String },
    #[error("environment {index} failed: {reason}")]
    Env { index: usize, reason: String },
    #[error("io error at {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("json error at {path}: {source}")]
    Json {
        path: String,
        source: serde_json::Error,
    },
    #[error(transparent)]
    Torch(#[from] tch::TchError),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn dim_check(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(Error::Dim {
            what,
            expected,
            got,
        })
    }
}

/// The shape checks every policy constructor makes: positive dimensions and valid normalizers
/// of those dimensions.
pub(crate) fn check_shapes(
    obs_dim: usize,
    action_dim: usize,
    normalizers: &Normalizers,
) -> Result<()> {
    if obs_dim == 0 || action_dim == 0 {
        return Err(Error::Invalid(
            "obs_dim and action_dim must be positive".into(),
        ));
    }
    normalizers.obs.validate()?;
    normalizers.action.validate()?;
    dim_check("obs normalizer", obs_dim, normalizers.obs.dim())?;
    dim_check("action normalizer", action_dim, normalizers.action.dim())
}

pub(crate) fn io_err(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Caps libtorch's intra-op threads. Call once per process before training; the flywheel runs
/// physics on the other cores, so more torch threads only steal them.
pub fn set_torch_threads(n: usize) {
    tch::set_num_threads(n.clamp(1, i32::MAX as usize) as i32);
}

/// libtorch's intra-op threads set to `n` until dropped, then back to what they were: for a
/// stage that runs alone on the machine (the base's training: no physics threads beside it).
/// Results do not depend on the thread count (`tests/threads.rs`), only the wall time does.
#[derive(Debug)]
#[must_use = "the threads go back when this is dropped"]
pub struct TorchThreads(i32);

impl TorchThreads {
    pub fn scoped(n: usize) -> Self {
        let before = tch::get_num_threads();
        set_torch_threads(n);
        TorchThreads(before)
    }
}

impl Drop for TorchThreads {
    fn drop(&mut self) {
        tch::set_num_threads(self.0.max(1));
    }
}

/// The device models are placed on: CUDA when libtorch sees a GPU, else CPU.
pub fn default_device() -> tch::Device {
    tch::Device::cuda_if_available()
}
