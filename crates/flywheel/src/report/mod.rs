//! The run's report: `report.json` (per-iteration figures in the paper's Table 1 shape, the
//! evaluation sets — the final `T_OEP`, the headline, and the development one — config and
//! seeds, how each A_EP stage filled its target, every trajectory file) and a self-contained `report.html`
//! with the tables and hand-written inline SVG plots. Baseline runs placed under
//! `<run>/baselines/<kind>/` are picked up as the comparison rows (Tables 2–4).

mod html;

pub use html::html;

use dexfly_augment::ScenarioSpec;
use serde::{Deserialize, Serialize};

use crate::evalset::SetResult;
use crate::heldout::{Config, anchor, seen_in};
use crate::metrics::{FileEntry, Interval};
use crate::plan::{FlywheelConfig, RunKind};
use crate::rundir::{self, RunDir, StageKey, config_hash, read_json};
use crate::stages::{BaseOut, DataOut, DatasetOut, EvalObjectsOut, EvalOepOut, Fill, ResidualOut};
use crate::{Result, Stage};

/// One row of Table 1 plus the paper's appendix figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationReport {
    pub iteration: usize,
    pub o: usize,
    pub e: usize,
    pub p: usize,
    pub configs: usize,
    pub trajectories: usize,
    /// SR of the base on `T_O(i)` (mean over runs); `None` when the iteration has no new objects.
    pub sr_to_base: Option<f64>,
    pub sr_to_base_std: Option<f64>,
    /// SR of base + residual on `T_O(i)`; `None` without a residual (iteration 1, ablations).
    pub sr_to_combined: Option<f64>,
    pub sr_to_combined_std: Option<f64>,
    /// SR of the combined policy (the base where there is no residual) on the final `T_OEP`.
    pub sr_oep_mean: Option<f64>,
    pub sr_oep_std: Option<f64>,
    /// 95 % bootstrap intervals over configurations of the three rates above (`None` where the
    /// rate is, and in reports written before they existed).
    #[serde(default)]
    pub sr_to_base_ci95: Option<Interval>,
    #[serde(default)]
    pub sr_to_combined_ci95: Option<Interval>,
    #[serde(default)]
    pub sr_oep_ci95: Option<Interval>,
    /// The same policy on the development `T_OEP`.
    #[serde(default)]
    pub sr_oep_dev_mean: Option<f64>,
    #[serde(default)]
    pub sr_oep_dev_std: Option<f64>,
    /// Successes / attempts of the stages that generated D_i (rollouts and A_EP).
    pub gen_success_rate: Option<f64>,
    pub rollout_success_rate: Option<f64>,
    pub augment_success_rate: Option<f64>,
    /// Generation wall time per trajectory of D_i (s).
    pub seconds_per_trajectory: Option<f64>,
    pub joint_diff_rad: Option<f64>,
    pub rnr: Option<f64>,
    /// Set when a residual was trained but lowered the base's SR on `T_O(i)`: the iteration's
    /// policy (`T_OEP`, rollouts) is then the base alone, and this says why.
    #[serde(default)]
    pub residual_gate: Option<String>,
    pub new_objects: Vec<String>,
    pub to_base: Option<SetResult>,
    pub to_combined: Option<SetResult>,
    /// On the final `T_OEP`.
    pub oep: Option<SetResult>,
    /// On the development `T_OEP`.
    #[serde(default)]
    pub oep_dev: Option<SetResult>,
    /// How the A_EP stage that made D_i filled its target: target, reached, attempts, cap,
    /// `stopped` (`target`, `cap` or `space`).
    #[serde(default)]
    pub fill: Option<Fill>,
    pub base_model: Option<String>,
    pub residual_model: Option<String>,
    pub base_train: Option<BaseOut>,
    pub residual_train: Option<ResidualOut>,
    /// Files of D_i, relative to the run directory.
    pub dataset: Vec<FileEntry>,
    /// Wall seconds of this iteration's stages (training, evaluation, generation of D_i).
    pub wall_s: f64,
}

/// One finished stage's wall time, and its share of the run's (the report's "where the time
/// goes" bars).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageTime {
    pub stage: Stage,
    /// The iteration the stage belongs to; 0 for the warm-up (a baseline's generator).
    pub iteration: usize,
    pub wall_s: f64,
    /// `wall_s` over the sum of every finished stage's (the run's `wall_s`).
    pub share: f64,
}

/// Another run's headline, for the comparison tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparisonRow {
    pub kind: RunKind,
    pub label: String,
    pub sr_oep_mean: Option<f64>,
    pub sr_oep_std: Option<f64>,
    /// 95 % bootstrap interval over `T_OEP`'s configurations.
    #[serde(default)]
    pub sr_oep_ci95: Option<Interval>,
    /// Success rate of each run on `T_OEP`.
    #[serde(default)]
    pub sr_oep_per_run: Vec<f64>,
    /// On the development `T_OEP`.
    #[serde(default)]
    pub sr_oep_dev_mean: Option<f64>,
    #[serde(default)]
    pub sr_oep_dev_std: Option<f64>,
    pub gen_success_rate: Option<f64>,
    pub trajectories: usize,
    pub configs: usize,
    /// Distinct objects in the run's final dataset (the paper's "objects successfully
    /// manipulated during data generation"); absent in reports written before it was added.
    #[serde(default)]
    pub objects: Option<usize>,
    /// Whether the run was evaluated on the same `T_OEP` (and task) as the run it is compared
    /// with; a row on another test set is listed, labelled, but is not a comparison.
    #[serde(default = "yes")]
    pub same_oep: bool,
    pub wall_s: f64,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    pub generator: String,
    pub kind: RunKind,
    pub task: dexfly_core::Task,
    pub preset: String,
    pub complete: bool,
    pub config: FlywheelConfig,
    pub config_hash: String,
    pub run_seed: u64,
    pub seed_sha256: String,
    pub seed_object: String,
    /// Seed of the final `T_OEP`, the headline set.
    pub oep_seed: u64,
    /// The final `T_OEP`.
    pub oep: Vec<ScenarioSpec>,
    /// Seed of the development `T_OEP`.
    #[serde(default)]
    pub oep_dev_seed: u64,
    /// The development `T_OEP` (disjoint from the final one).
    #[serde(default)]
    pub oep_dev: Vec<ScenarioSpec>,
    /// Final `T_OEP` configurations among every stage's configurations (D_i's files, every
    /// generating stage's scenarios and files, the residual's and the rollouts'): 0 by
    /// construction, since the run fails before training on one.
    pub oep_seen_in_training: usize,
    /// Where the preset's schedule could not follow the paper's Table 1 row of the task with
    /// this catalog (the plan's `schedule_notes`); empty when it follows it.
    #[serde(default)]
    pub schedule_notes: Vec<String>,
    /// The same count for the development `T_OEP`.
    #[serde(default)]
    pub oep_dev_seen_in_training: usize,
    pub iterations: Vec<IterationReport>,
    pub comparisons: Vec<ComparisonRow>,
    /// Sum of the stages' wall times (a resumed run counts each stage once).
    pub wall_s: f64,
    /// Every finished stage's wall time and share: the warm-up, then iteration by iteration.
    #[serde(default)]
    pub stage_times: Vec<StageTime>,
    pub stages_done: Vec<String>,
}

impl RunReport {
    /// The run's figures as JSON (`dexfly flywheel --json`, a service job's result): per
    /// iteration o, e, p, configs, trajectories, the success rates, the generation success rate,
    /// seconds per trajectory, JointDiff and RNR; each rate's 95 % bootstrap interval over
    /// configurations (`[lo, hi]`), per-run rates and each run's outcome per configuration; the
    /// comparison rows; the schedule notes; stage wall time.
    pub fn figures(&self) -> serde_json::Value {
        use serde_json::json;
        let opt = |v: Option<f64>| v.map_or(serde_json::Value::Null, |x| json!(x));
        let ci = |v: Option<Interval>| v.map_or(serde_json::Value::Null, |c| json!([c.lo, c.hi]));
        let runs = |s: Option<&SetResult>, f: &dyn Fn(&SetResult) -> serde_json::Value| {
            s.map_or(serde_json::Value::Null, f)
        };
        let iterations: Vec<_> = self
            .iterations
            .iter()
            .map(|i| {
                json!({
                    "iteration": i.iteration,
                    "o": i.o,
                    "e": i.e,
                    "p": i.p,
                    "configs": i.configs,
                    "trajectories": i.trajectories,
                    "sr_to_base": opt(i.sr_to_base),
                    "sr_to_combined": opt(i.sr_to_combined),
                    "sr_oep_mean": opt(i.sr_oep_mean),
                    "sr_oep_std": opt(i.sr_oep_std),
                    "sr_to_base_ci95": ci(i.sr_to_base_ci95),
                    "sr_to_combined_ci95": ci(i.sr_to_combined_ci95),
                    "sr_oep_ci95": ci(i.sr_oep_ci95),
                    "sr_to_base_per_run": runs(i.to_base.as_ref(), &|s| json!(s.per_run)),
                    "sr_to_combined_per_run": runs(i.to_combined.as_ref(), &|s| json!(s.per_run)),
                    "sr_oep_per_run": runs(i.oep.as_ref(), &|s| json!(s.per_run)),
                    "oep_success_per_run": runs(i.oep.as_ref(), &|s| json!(s.per_run_success)),
                    "sr_oep_dev_mean": opt(i.sr_oep_dev_mean),
                    "sr_oep_dev_std": opt(i.sr_oep_dev_std),
                    "fill": i.fill,
                    "gen_success_rate": opt(i.gen_success_rate),
                    "seconds_per_trajectory": opt(i.seconds_per_trajectory),
                    "joint_diff_rad": opt(i.joint_diff_rad),
                    "rnr": opt(i.rnr),
                    "residual_gate": i.residual_gate,
                })
            })
            .collect();
        json!({
            "kind": self.kind.as_str(),
            "task": self.task.as_str(),
            "preset": self.preset,
            "complete": self.complete,
            // The headline (sr_oep_*) is the final set; sr_oep_dev_* the development set.
            "oep_seed": self.oep_seed,
            "oep_configs": self.oep.len(),
            "oep_dev_seed": self.oep_dev_seed,
            "oep_dev_configs": self.oep_dev.len(),
            "oep_seen_in_training": self.oep_seen_in_training,
            "oep_dev_seen_in_training": self.oep_dev_seen_in_training,
            "iterations": iterations,
            "comparisons": self.comparisons.iter().map(|c| json!({
                "kind": c.kind.as_str(),
                "sr_oep_mean": opt(c.sr_oep_mean),
                "sr_oep_std": opt(c.sr_oep_std),
                "sr_oep_ci95": ci(c.sr_oep_ci95),
                "sr_oep_per_run": c.sr_oep_per_run,
                "sr_oep_dev_mean": opt(c.sr_oep_dev_mean),
                "sr_oep_dev_std": opt(c.sr_oep_dev_std),
                "same_oep": c.same_oep,
            })).collect::<Vec<_>>(),
            "schedule_notes": self.schedule_notes,
            "stage_wall_s": self.wall_s,
            "stage_times": self.stage_times,
        })
    }

    /// The headline row for another run's comparison table.
    pub fn headline(&self) -> ComparisonRow {
        let last = self.iterations.last();
        ComparisonRow {
            kind: self.kind,
            // A run still going (or stopped) shows its latest iteration: say so.
            label: if self.complete {
                self.kind.label().to_string()
            } else {
                format!(
                    "{} (incomplete: iteration {} of {})",
                    self.kind.label(),
                    last.map_or(0, |i| i.iteration),
                    self.config.reported_iterations()
                )
            },
            sr_oep_mean: last.and_then(|i| i.sr_oep_mean),
            sr_oep_std: last.and_then(|i| i.sr_oep_std),
            sr_oep_ci95: last.and_then(|i| i.sr_oep_ci95),
            sr_oep_per_run: last
                .and_then(|i| i.oep.as_ref())
                .map_or_else(Vec::new, |o| o.per_run.clone()),
            sr_oep_dev_mean: last.and_then(|i| i.sr_oep_dev_mean),
            sr_oep_dev_std: last.and_then(|i| i.sr_oep_dev_std),
            gen_success_rate: last.and_then(|i| i.gen_success_rate),
            trajectories: last.map_or(0, |i| i.trajectories),
            configs: last.map_or(0, |i| i.configs),
            objects: last.map(|i| i.o),
            same_oep: true,
            wall_s: self.wall_s,
        }
    }
}

/// The report of the run in `dir`, from its manifest and stage markers alone (a run in progress
/// gets the iterations finished so far).
pub fn build(dir: &RunDir) -> Result<RunReport> {
    let m = dir.manifest()?;
    let cfg = &m.config;
    let marker = |stage: Stage, i: usize| StageKey::new(stage, i);
    let mut iterations = Vec::new();
    let n_iter = cfg.reported_iterations();
    let stage_times = stage_times(dir, n_iter);
    let wall = stage_times.iter().map(|s| s.wall_s).sum();
    let training_configs = stage_configs(dir, n_iter)?;
    for i in 1..=n_iter {
        let Some(ds) = dir.read_marker::<DatasetOut>(marker(Stage::DatasetStats, i)) else {
            break;
        };
        let base: Option<BaseOut> = dir.read_marker(marker(Stage::TrainBase, i));
        let res: Option<ResidualOut> = dir.read_marker(marker(Stage::TrainResidual, i));
        let to: Option<EvalObjectsOut> = dir.read_marker(marker(Stage::EvalObjects, i));
        let oep: Option<EvalOepOut> = dir.read_marker(marker(Stage::EvalOep, i));
        let d = &ds.diversity;
        let to_combined = to.as_ref().and_then(|t| t.combined.clone());
        let oep_res = oep.as_ref().map(|o| o.result.clone());
        let oep_dev = oep.as_ref().and_then(|o| o.dev.clone());
        let rnr = to_combined
            .as_ref()
            .and_then(|c| c.rnr)
            .or_else(|| oep_res.as_ref().and_then(|o| o.rnr));
        let mut it_wall = ds.gen_wall_s + ds.wall_s;
        it_wall += base.as_ref().map_or(0.0, |b| b.wall_s);
        it_wall += res.as_ref().map_or(0.0, |b| b.wall_s);
        it_wall += to.as_ref().map_or(0.0, |b| b.wall_s);
        it_wall += oep.as_ref().map_or(0.0, |b| b.wall_s);
        iterations.push(IterationReport {
            iteration: i,
            o: d.o,
            e: d.e,
            p: d.p,
            configs: d.configs,
            trajectories: d.trajectories,
            sr_to_base: to.as_ref().map(|t| t.base.sr.mean),
            sr_to_base_std: to.as_ref().map(|t| t.base.sr.std),
            sr_to_combined: to_combined.as_ref().map(|c| c.sr.mean),
            sr_to_combined_std: to_combined.as_ref().map(|c| c.sr.std),
            sr_oep_mean: oep_res.as_ref().map(|o| o.sr.mean),
            sr_oep_std: oep_res.as_ref().map(|o| o.sr.std),
            sr_to_base_ci95: to.as_ref().and_then(|t| t.base.ci95),
            sr_to_combined_ci95: to_combined.as_ref().and_then(|c| c.ci95),
            sr_oep_ci95: oep_res.as_ref().and_then(|o| o.ci95),
            sr_oep_dev_mean: oep_dev.as_ref().map(|o| o.sr.mean),
            sr_oep_dev_std: oep_dev.as_ref().map(|o| o.sr.std),
            gen_success_rate: (ds.attempts > 0).then(|| ds.successes as f64 / ds.attempts as f64),
            rollout_success_rate: ds.rollout_success_rate,
            augment_success_rate: ds.augment_success_rate,
            seconds_per_trajectory: (d.trajectories > 0)
                .then(|| ds.gen_wall_s / d.trajectories as f64),
            joint_diff_rad: ds.joint_diff_rad,
            rnr,
            residual_gate: oep.as_ref().and_then(|o| o.residual_gate.clone()),
            new_objects: m
                .plan
                .iteration(i)
                .new_objects
                .iter()
                .map(|o| o.to_string())
                .collect(),
            to_base: to.as_ref().map(|t| t.base.clone()),
            to_combined,
            oep: oep_res,
            oep_dev,
            fill: ds.fill.clone(),
            base_model: base.as_ref().map(|b| b.model.clone()),
            residual_model: res.as_ref().map(|b| b.model.clone()),
            base_train: base,
            residual_train: res,
            dataset: ds.files,
            wall_s: it_wall,
        });
    }
    let oep_seen_in_training = seen_in(&m.oep, &training_configs);
    let oep_dev_seen_in_training = seen_in(&m.oep_dev, &training_configs);
    let complete = iterations.len() == n_iter && iterations.iter().all(|i| i.oep.is_some());
    Ok(RunReport {
        generator: concat!("dexfly-flywheel ", env!("CARGO_PKG_VERSION")).to_string(),
        kind: cfg.kind,
        task: cfg.task,
        preset: cfg.preset.as_str().to_string(),
        complete,
        config: cfg.clone(),
        config_hash: config_hash(cfg),
        run_seed: cfg.seed,
        seed_sha256: m.seed_sha256.clone(),
        seed_object: m.plan.seed_object.to_string(),
        oep_seed: cfg.oep_seed,
        oep: m.oep.clone(),
        oep_dev_seed: cfg.oep_dev_seed,
        oep_dev: m.oep_dev.clone(),
        oep_seen_in_training,
        schedule_notes: m.plan.schedule_notes.clone(),
        oep_dev_seen_in_training,
        iterations,
        comparisons: comparisons(&dir.root, cfg.task, &m.oep)?,
        wall_s: wall,
        stage_times,
        stages_done: dir.done_stages(),
    })
}

/// Wall time of every finished stage of the run in `dir`: the warm-up, then per
/// iteration its statistics, training, evaluations, rollouts and A_EP.
fn stage_times(dir: &RunDir, n_iter: usize) -> Vec<StageTime> {
    let mut out = Vec::new();
    let mut push = |stage: Stage, iteration: usize, wall_s: Option<f64>| {
        if let Some(wall_s) = wall_s {
            out.push(StageTime {
                stage,
                iteration,
                wall_s,
                share: 0.0,
            });
        }
    };
    let key = StageKey::new;
    let data = |s: Stage, i: usize| dir.read_marker::<DataOut>(key(s, i)).map(|d| d.wall_s);
    push(Stage::Warmup, 0, data(Stage::Warmup, 0));
    for i in 1..=n_iter {
        let k = |s: Stage| key(s, i);
        push(
            Stage::DatasetStats,
            i,
            dir.read_marker::<DatasetOut>(k(Stage::DatasetStats))
                .map(|d| d.wall_s),
        );
        push(
            Stage::TrainBase,
            i,
            dir.read_marker::<BaseOut>(k(Stage::TrainBase))
                .map(|d| d.wall_s),
        );
        push(
            Stage::TrainResidual,
            i,
            dir.read_marker::<ResidualOut>(k(Stage::TrainResidual))
                .map(|d| d.wall_s),
        );
        push(
            Stage::EvalObjects,
            i,
            dir.read_marker::<EvalObjectsOut>(k(Stage::EvalObjects))
                .map(|d| d.wall_s),
        );
        push(
            Stage::EvalOep,
            i,
            dir.read_marker::<EvalOepOut>(k(Stage::EvalOep))
                .map(|d| d.wall_s),
        );
        push(Stage::Rollout, i, data(Stage::Rollout, i));
        push(Stage::Augment, i, data(Stage::Augment, i));
    }
    let total: f64 = out.iter().map(|s| s.wall_s).sum();
    if total > 0.0 {
        for s in &mut out {
            s.share = s.wall_s / total;
        }
    }
    out
}

/// Every configuration a stage of the run trained or collected on, from its markers and
/// records: D_i's files, the files and attempted scenarios of every generating stage (warm-up,
/// A_EP, rollouts; A_EP's from its `attempts.jsonl`, failures included), the rollouts' and the
/// residual's objects in their environment and pose.
fn stage_configs(dir: &RunDir, n_iter: usize) -> Result<std::collections::BTreeSet<Config>> {
    let mut seen = std::collections::BTreeSet::new();
    let mut generated: Vec<DataOut> = Vec::new();
    generated.extend(dir.read_marker::<DataOut>(StageKey::new(Stage::Warmup, 0)));
    for i in 1..=n_iter {
        if let Some(ds) = dir.read_marker::<DatasetOut>(StageKey::new(Stage::DatasetStats, i)) {
            seen.extend(
                ds.files
                    .iter()
                    .map(|f| (f.object_id.clone(), f.env_id, f.pose_id)),
            );
        }
        for s in [Stage::Augment, Stage::Rollout] {
            generated.extend(dir.read_marker::<DataOut>(StageKey::new(s, i)));
        }
        if let Some(r) = dir.read_marker::<ResidualOut>(StageKey::new(Stage::TrainResidual, i)) {
            for o in &r.objects {
                let o = dexfly_core::ObjectId::parse(o).map_err(|e| {
                    crate::corrupt(&dir.marker(StageKey::new(Stage::TrainResidual, i)), e)
                })?;
                seen.insert(crate::heldout::key(&anchor(&o)));
            }
        }
    }
    for g in &generated {
        seen.extend(
            g.files
                .iter()
                .map(|f| (f.object_id.clone(), f.env_id, f.pose_id)),
        );
        let attempts = dir.path(&g.dir).join(dexfly_augment::ATTEMPTS_FILE);
        if attempts.is_file() {
            let text = std::fs::read_to_string(&attempts).map_err(rundir::io_err(&attempts))?;
            for line in text.lines().filter(|l| !l.trim().is_empty()) {
                let a: dexfly_augment::AttemptRecord =
                    serde_json::from_str(line).map_err(|e| crate::corrupt(&attempts, e))?;
                seen.insert((a.object_id.to_string(), a.env_id.0, a.pose_id.0));
            }
        } else if g.dir.ends_with("rollout") {
            // A rollout: its objects in the anchor environment and pose.
            for o in g.per_object.keys() {
                if let Ok(o) = dexfly_core::ObjectId::parse(o) {
                    seen.insert(crate::heldout::key(&anchor(&o)));
                }
            }
        }
    }
    Ok(seen)
}

/// Reports of runs under `<root>/baselines/*/`. A run of another task, or one evaluated on
/// another `T_OEP` (another `--iterations` or OEP seed draws another set), is kept but marked.
fn comparisons(
    root: &std::path::Path,
    task: dexfly_core::Task,
    oep: &[ScenarioSpec],
) -> Result<Vec<ComparisonRow>> {
    let dir = root.join("baselines");
    let mut rows = Vec::new();
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Ok(rows);
    };
    for e in entries.flatten() {
        let p = e.path().join(rundir::REPORT_JSON);
        if p.is_file() {
            let rep: RunReport = read_json(&p)
                .map_err(|err| crate::corrupt(&p, format_args!("baseline report: {err}")))?;
            let mut row = rep.headline();
            if rep.task != task || rep.oep != oep {
                row.same_oep = false;
                row.label = format!("{} (another T_OEP: not comparable)", row.label);
            }
            rows.push(row);
        }
    }
    rows.sort_by_key(|r| r.kind);
    Ok(rows)
}
