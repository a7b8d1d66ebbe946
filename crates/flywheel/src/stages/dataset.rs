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
    /// How the A_EP stage that made it filled its target (absent for D_i ∪ D_O^i and in runs
    /// made before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill: Option<super::Fill>,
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
            fill: aep.and_then(|g| g.fill.clone()),
            wall_s: t0.elapsed().as_secs_f64(),
        })
    })
}

/// One scenario of a dataset with the attempts and successes of the stages that generated it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScenarioTally {
    pub object_id: String,
    pub env_id: u32,
    pub pose_id: u32,
    pub attempts: usize,
    pub successes: usize,
}

/// The scenarios of `D_i` with their real generation counts, read from the record of every
/// stage folder that holds one of its files: an A_EP folder's `attempts.jsonl` (every attempt,
/// kept or not, so a scenario that never succeeded is listed with 0 successes), a rollout
/// folder's `manifest.json` (per object, environment 0, pose 0). A folder with neither record
/// (the copy of a seed) counts each of its files as one successful attempt.
pub fn dataset_scenarios(run_dir: &std::path::Path, d: &DatasetOut) -> Result<Vec<ScenarioTally>> {
    use std::collections::BTreeMap;
    let mut order: Vec<(String, u32, u32)> = Vec::new();
    let mut tally: BTreeMap<(String, u32, u32), (usize, usize)> = BTreeMap::new();
    let mut count = |key: (String, u32, u32), attempts: usize, successes: usize| {
        if !tally.contains_key(&key) {
            order.push(key.clone());
        }
        let t = tally.entry(key).or_default();
        t.0 += attempts;
        t.1 += successes;
    };
    let mut dirs: Vec<&str> = Vec::new();
    for f in &d.files {
        let dir = f
            .path
            .split_once("/trajectories/")
            .map_or("", |(dir, _)| dir);
        if !dirs.contains(&dir) {
            dirs.push(dir);
        }
    }
    for dir in dirs {
        let root = run_dir.join(dir);
        let attempts = root.join(dexfly_augment::ATTEMPTS_FILE);
        let rollout = root.join("manifest.json");
        if attempts.is_file() {
            let text =
                std::fs::read_to_string(&attempts).map_err(crate::rundir::io_err(&attempts))?;
            for line in text.lines().filter(|l| !l.trim().is_empty()) {
                let a: dexfly_augment::AttemptRecord =
                    serde_json::from_str(line).map_err(|e| crate::corrupt(&attempts, e))?;
                let key = (a.object_id.to_string(), a.env_id.0, a.pose_id.0);
                count(key, 1, usize::from(a.success));
            }
        } else if let Ok(out) = crate::rundir::read_json::<DataOut>(&rollout) {
            for (object, (attempts, successes)) in out.per_object {
                count((object, 0, 0), attempts, successes);
            }
        } else {
            for f in d.files.iter().filter(|f| f.path.starts_with(dir)) {
                count((f.object_id.clone(), f.env_id, f.pose_id), 1, 1);
            }
        }
    }
    Ok(order
        .into_iter()
        .map(|key| {
            let (attempts, successes) = tally[&key];
            ScenarioTally {
                object_id: key.0,
                env_id: key.1,
                pose_id: key.2,
                attempts,
                successes,
            }
        })
        .collect())
}
