//! The flywheel's stages, one file each, as functions of the run in progress (`context::Ctx`)
//! with typed inputs and outputs. Every output is what the stage's marker holds
//! (`stages/<key>.json`), so the report reads it back from the run directory alone.
//!
//! | stage | input | output |
//! |---|---|---|
//! | `warmup` (`source`) | the seed (or a baseline's generator) | [`DataOut`]: `D_1`'s files |
//! | `dataset_stats` | `D_i`'s files, the stages that made them | [`DatasetOut`] |
//! | `train_base` | [`DatasetOut`] | [`BaseOut`] → a `BasePolicy` |
//! | `train_residual` | the base, iteration i's new objects | [`ResidualOut`] → a `ResidualPolicy` |
//! | `eval_objects` | base ± residual on `T_O(i)` | [`EvalObjectsOut`] |
//! | `eval_oep` | the iteration's policy on `T_OEP` | [`EvalOepOut`] |
//! | `rollout` | the iteration's policy on the new objects | [`DataOut`]: `D_O^i` |
//! | `augment` | `D_i ∪ D_O^i` | [`DataOut`]: `D_i+1` |

pub(crate) mod augment;
pub(crate) mod dataset;
pub(crate) mod eval;
pub(crate) mod rollout;
pub(crate) mod source;
pub(crate) mod train;

pub use dataset::{DatasetOut, ScenarioTally, dataset_scenarios};
pub use eval::{EvalObjectsOut, EvalOepOut, reevaluate};
pub use rollout::{ROLLOUTS_FILE, replay_rollout};
pub use train::{BaseOut, ResidualOut};

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::metrics::FileEntry;

pub use dexfly_augment::{Fill, Stopped};

/// Output of a data-generating stage (A_EP, rollouts, a baseline's generator).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DataOut {
    pub dir: String,
    pub attempts: usize,
    pub successes: usize,
    pub scenarios: usize,
    pub scenarios_ok: usize,
    pub files: Vec<FileEntry>,
    pub wall_s: f64,
    /// Per object: (attempts, successes).
    pub per_object: BTreeMap<String, (usize, usize)>,
    pub warnings: Vec<String>,
    /// An A_EP stage with a target: target, reached, attempts, cap, and why it stopped
    /// (`target`, `cap` or `space`). Absent for rollouts and in runs made before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill: Option<Fill>,
}

impl DataOut {
    pub fn success_rate(&self) -> Option<f64> {
        (self.attempts > 0).then(|| self.successes as f64 / self.attempts as f64)
    }
}
