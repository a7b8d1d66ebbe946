//! The evaluation sets (paper appendix "Evaluation Test Set"): `T_O(i)`, the objects introduced
//! in iteration i in environment 0 at pose 0, and `T_OEP`, 40 scenario configurations mixing
//! objects, environments and poses, drawn once per task from a recorded seed (`heldout`: a final
//! and a development set, both held out of training). A set's success rate is the mean ± std
//! over independent runs (different sim and policy seeds, and a physical perturbation of each
//! configuration per run: `dexfly_sim::perturb`), with a 95 % bootstrap interval over the
//! configurations (`metrics::bootstrap_ci95`).

use std::collections::BTreeMap;

use dexfly_augment::ScenarioSpec;
use dexfly_core::{EnvId, PoseId, Scenario, Task};
use dexfly_policy::{BaseActor, ResidualPolicy};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::perturb::Perturbation;
use serde::{Deserialize, Serialize};

use crate::metrics::{Interval, MeanStd, mean_std, success_stats};
use crate::plan::{EvalConfig, Plan};
use crate::player::{Job, PlayOptions, play};
use crate::seeds::{Stream, derive};
use crate::{Error, Result};

pub use dexfly_spec::SetId;

/// `T_O(i)`: each of the iteration's new objects, environment 0, pose 0.
pub fn objects_set(plan: &Plan, i: usize) -> Vec<ScenarioSpec> {
    plan.iteration(i)
        .new_objects
        .iter()
        .map(|o| ScenarioSpec {
            object: o.clone(),
            env: EnvId(0),
            pose: PoseId(0),
        })
        .collect()
}

// `T_OEP` (its final and development sets) is drawn in `heldout`, before any training
// configuration, and held out of all of them.

/// Success rate of one policy on one set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetResult {
    pub set: SetId,
    pub configs: usize,
    pub runs: usize,
    /// Success rate of each run.
    pub per_run: Vec<f64>,
    pub sr: MeanStd,
    /// Success rate per object over all runs.
    pub per_object: BTreeMap<String, f64>,
    /// Mean residual norm ratio (combined policy only).
    pub rnr: Option<f64>,
    /// Episodes the simulator ended early (counted as failures).
    pub sim_errors: usize,
    /// 95 % bootstrap interval of the success rate over configurations; absent in results
    /// written before it existed.
    #[serde(default)]
    pub ci95: Option<Interval>,
    /// Each run's outcome per configuration (`[run][config]`, configurations in set order).
    #[serde(default)]
    pub per_run_success: Vec<Vec<bool>>,
    /// The physical perturbation each run drew per configuration (`[run][config]`, seed and
    /// values).
    #[serde(default)]
    pub perturbations: Vec<Vec<Perturbation>>,
}

/// Plays `specs` `cfg.runs` times. Run r of config k gets its sim seed, policy seed and
/// perturbation seed derived from (`run_seed`, the set, r, k): the runs are different worlds,
/// and base and combined evaluations of one set see the same ones.
pub fn evaluate_set(
    catalog: &Catalog,
    task: Task,
    set: SetId,
    specs: &[ScenarioSpec],
    base: &dyn BaseActor,
    residual: Option<&ResidualPolicy>,
    n_action_steps: usize,
    cfg: &EvalConfig,
    run_seed: u64,
    cancel: &dyn Fn() -> bool,
    on_done: &mut dyn FnMut(usize, usize),
) -> Result<SetResult> {
    if specs.is_empty() {
        return Err(Error::Invalid(format!("{} is empty", set.name())));
    }
    let scenarios: Vec<Scenario> = specs
        .iter()
        .map(|s| dexfly_sim::tasks::scenario(catalog, task, &s.object, s.env, s.pose))
        .collect::<Result<_, _>>()?;
    let mut jobs = Vec::with_capacity(specs.len() * cfg.runs);
    for r in 0..cfg.runs as u64 {
        for (k, sc) in scenarios.iter().enumerate() {
            let key = set.stream_key() << 16 | r;
            jobs.push(Job {
                scenario: sc.clone(),
                sim_seed: derive(run_seed, Stream::EvalSim, key, k as u64),
                policy_seed: derive(run_seed, Stream::EvalPolicy, key, k as u64),
                perturbation: Perturbation::draw(derive(
                    run_seed,
                    Stream::EvalPerturb,
                    key,
                    k as u64,
                )),
            });
        }
    }
    let total = jobs.len();
    let opts = PlayOptions {
        max_steps: cfg.max_steps,
        n_action_steps,
        threads: cfg.threads,
        batch: cfg.batch,
        record: false,
    };
    let played = play(catalog, &jobs, base, residual, opts, cancel, &mut |d| {
        on_done(d, total)
    })?;
    let n = specs.len();
    let per_run_success: Vec<Vec<bool>> = played
        .chunks(n)
        .map(|c| c.iter().map(|p| p.success).collect())
        .collect();
    let stats = success_stats(&per_run_success);
    let mut per_object: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for (j, p) in played.iter().enumerate() {
        let e = per_object
            .entry(specs[j % n].object.to_string())
            .or_default();
        e.0 += usize::from(p.success);
        e.1 += 1;
    }
    let rnr = residual.map(|_| {
        let v: Vec<f64> = played.iter().filter_map(|p| p.rnr).collect();
        mean_std(&v).mean
    });
    Ok(SetResult {
        set,
        configs: n,
        runs: cfg.runs,
        sr: stats.sr,
        per_run: stats.per_run,
        per_object: per_object
            .into_iter()
            .map(|(k, (s, t))| (k, s as f64 / t.max(1) as f64))
            .collect(),
        rnr,
        sim_errors: played.iter().filter(|p| p.error.is_some()).count(),
        ci95: stats.ci95,
        per_run_success,
        perturbations: jobs
            .chunks(n)
            .map(|c| c.iter().map(|j| j.perturbation).collect())
            .collect(),
    })
}

/// The figures of a (re-)evaluation as JSON (`dexfly eval --json`, an evaluate job's result):
/// set, iteration, configs, runs, base and combined success rate (mean, std, per run, 95 %
/// bootstrap interval over configurations, each run's outcome per configuration), RNR,
/// per-object success rates (of the combined policy when there is one) and each run's
/// perturbation per configuration.
pub fn eval_figures(
    set: SetId,
    iteration: usize,
    base: &SetResult,
    combined: Option<&SetResult>,
) -> serde_json::Value {
    serde_json::json!({
        "set": set.name(),
        "iteration": iteration,
        "configs": base.configs,
        "runs": base.runs,
        "sr_base_mean": base.sr.mean,
        "sr_base_std": base.sr.std,
        "sr_base_per_run": base.per_run,
        "sr_base_ci95": base.ci95.map(|c| [c.lo, c.hi]),
        "success_base_per_run": base.per_run_success,
        "sr_combined_mean": combined.map(|c| c.sr.mean),
        "sr_combined_std": combined.map(|c| c.sr.std),
        "sr_combined_per_run": combined.map(|c| c.per_run.clone()),
        "sr_combined_ci95": combined.and_then(|c| c.ci95).map(|c| [c.lo, c.hi]),
        "success_combined_per_run": combined.map(|c| c.per_run_success.clone()),
        "rnr": combined.and_then(|c| c.rnr),
        "per_object": combined.unwrap_or(base).per_object,
        // Base and combined play the same worlds: one record of their perturbations.
        "perturbations": base.perturbations,
    })
}
