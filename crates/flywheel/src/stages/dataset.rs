//! `dataset_stats`: the figures of `D_i` (diversity, JointDiff, the generation success rates and
//! time of the stages that made it), recorded before anything trains on it.

use std::path::PathBuf;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::DataOut;
use crate::context::Ctx;
use crate::metrics::{Diversity, FileEntry, dataset_joint_diff, diversity};
use crate::{Result, Stage};

/// `D_i`: its files and figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetOut {
    pub iteration: usize,
    pub files: Vec<FileEntry>,
    pub diversity: Diversity,
    pub joint_diff_rad: Option<f64>,
    /// Attempts and successes of the stages that generated it, and their wall time.
    pub attempts: usize,
    pub successes: usize,
    pub gen_wall_s: f64,
    pub rollout_success_rate: Option<f64>,
    pub augment_success_rate: Option<f64>,
    pub wall_s: f64,
}

/// The statistics of `D_i` = `files`, made by the `generated` stages (the previous iteration's
/// rollouts and A_EP, or the warm-up).
pub(crate) fn dataset_stats(
    ctx: &mut Ctx,
    i: usize,
    files: Vec<FileEntry>,
    generated: &[DataOut],
) -> Result<DatasetOut> {
    let generated = generated.to_vec();
    ctx.stage(Stage::DatasetStats, i, move |ctx| {
        let t0 = Instant::now();
        let paths: Vec<PathBuf> = files.iter().map(|f| ctx.abs(&f.path)).collect();
        let joint_diff_rad = dataset_joint_diff(&ctx.seed().trajectory, &paths)?;
        let producers: Vec<&DataOut> = generated.iter().collect();
        let rollout = producers.iter().find(|g| g.dir.ends_with("rollout"));
        let aep = producers.iter().find(|g| !g.dir.ends_with("rollout"));
        Ok(DatasetOut {
            iteration: i,
            diversity: diversity(&files),
            files,
            joint_diff_rad,
            attempts: producers.iter().map(|g| g.attempts).sum(),
            successes: producers.iter().map(|g| g.successes).sum(),
            gen_wall_s: producers.iter().map(|g| g.wall_s).sum(),
            rollout_success_rate: rollout.and_then(|g| g.success_rate()),
            augment_success_rate: aep.and_then(|g| g.success_rate()),
            wall_s: t0.elapsed().as_secs_f64(),
        })
    })
}
