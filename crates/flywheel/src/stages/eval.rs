//! Evaluation stages: the base (and base + residual) on `T_O(i)`, the iteration's policy on
//! the final and the development `T_OEP`, the residual gate between them, and the re-evaluation of a finished run's policies
//! (`dexfly eval`), which measures a set the same way `eval_objects` does.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use dexfly_augment::ScenarioSpec;
use dexfly_core::Task;
use dexfly_policy::{BasePolicy, ResidualPolicy};
use dexfly_sim::catalog::Catalog;
use serde::{Deserialize, Serialize};

use crate::context::{Ctx, Hooks, Progress};
use crate::evalset::{SetId, SetResult, evaluate_set, objects_set};
use crate::plan::EvalConfig;
use crate::rundir::RunDir;
use crate::{Error, Result, Stage};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalObjectsOut {
    pub base: SetResult,
    pub combined: Option<SetResult>,
    pub wall_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalOepOut {
    /// On the final `T_OEP`.
    pub result: SetResult,
    /// On the development `T_OEP` (absent in runs made before it existed).
    #[serde(default)]
    pub dev: Option<SetResult>,
    pub wall_s: f64,
    /// Why the base alone was evaluated although a residual was trained (`residual_gate_reason`).
    #[serde(default)]
    pub residual_gate: Option<String>,
}

/// What one measurement of a set needs besides the policies.
struct SetRun<'s> {
    catalog: &'s Catalog,
    task: Task,
    set: SetId,
    specs: &'s [ScenarioSpec],
    eval: &'s EvalConfig,
    run_seed: u64,
    cancel: &'s (dyn Fn() -> bool + Sync),
}

impl SetRun<'_> {
    /// The base alone and, with a residual, base + residual on the same worlds; `progress`
    /// sees (done, total) over both passes.
    fn base_and_combined(
        &self,
        base: &BasePolicy,
        residual: Option<&ResidualPolicy>,
        progress: &dyn Fn(u64, u64),
    ) -> Result<(SetResult, Option<SetResult>)> {
        let n = (self.specs.len() * self.eval.runs) as u64;
        let total = if residual.is_some() { 2 * n } else { n };
        let b = self.one(base, None, &mut |d, _| progress(d as u64, total))?;
        let c = residual
            .map(|res| self.one(base, Some(res), &mut |d, _| progress(n + d as u64, total)))
            .transpose()?;
        Ok((b, c))
    }

    fn one(
        &self,
        base: &BasePolicy,
        residual: Option<&ResidualPolicy>,
        on_done: &mut dyn FnMut(usize, usize),
    ) -> Result<SetResult> {
        evaluate_set(
            self.catalog,
            self.task,
            self.set,
            self.specs,
            base,
            residual,
            base.config().n_action_steps,
            self.eval,
            self.run_seed,
            self.cancel,
            on_done,
        )
    }
}

fn set_run<'s>(ctx: &'s Ctx, set: SetId, specs: &'s [ScenarioSpec]) -> SetRun<'s> {
    let hooks = ctx.hooks();
    SetRun {
        catalog: ctx.catalog(),
        task: ctx.task(),
        set,
        specs,
        eval: &ctx.cfg().eval,
        run_seed: ctx.cfg().seed,
        cancel: hooks.cancel,
    }
}

pub(crate) fn eval_objects(
    ctx: &mut Ctx,
    i: usize,
    base: &BasePolicy,
    residual: Option<&ResidualPolicy>,
) -> Result<EvalObjectsOut> {
    ctx.stage(Stage::EvalObjects, i, |ctx| {
        let t0 = Instant::now();
        let specs = objects_set(ctx.plan(), i);
        let (b, c) = set_run(ctx, SetId::Objects(i), &specs).base_and_combined(
            base,
            residual,
            &|d, total| ctx.progress(Stage::EvalObjects, i, d, total),
        )?;
        Ok(EvalObjectsOut {
            base: b,
            combined: c,
            wall_s: t0.elapsed().as_secs_f64(),
        })
    })
}

pub(crate) fn eval_oep(
    ctx: &mut Ctx,
    i: usize,
    base: &BasePolicy,
    residual: Option<&ResidualPolicy>,
    residual_gate: Option<String>,
) -> Result<EvalOepOut> {
    ctx.stage(Stage::EvalOep, i, |ctx| {
        let t0 = Instant::now();
        let specs = ctx.oep().to_vec();
        let dev_specs = ctx.oep_dev().to_vec();
        let n = (specs.len() * ctx.cfg().eval.runs) as u64;
        let total = ((specs.len() + dev_specs.len()) * ctx.cfg().eval.runs) as u64;
        let result = set_run(ctx, SetId::Oep, &specs).one(base, residual, &mut |d, _| {
            ctx.progress(Stage::EvalOep, i, d as u64, total)
        })?;
        let dev = set_run(ctx, SetId::OepDev, &dev_specs).one(base, residual, &mut |d, _| {
            ctx.progress(Stage::EvalOep, i, n + d as u64, total)
        })?;
        Ok(EvalOepOut {
            result,
            dev: Some(dev),
            wall_s: t0.elapsed().as_secs_f64(),
            residual_gate,
        })
    })
}

/// `Some(why)` when the iteration's policy (T_OEP, rollouts) is the base alone: the combined
/// policy's SR on T_O(i) is below the base's. `None` (roll out base + residual, or the base
/// when there is no residual).
pub(crate) fn residual_gate_reason(
    to: Option<&EvalObjectsOut>,
    has_residual: bool,
) -> Option<String> {
    let to = to.filter(|_| has_residual)?;
    let c = to.combined.as_ref()?;
    (c.sr.mean < to.base.sr.mean).then(|| {
        format!(
            "the residual lowered SR on T_O(i) ({:.1} % → {:.1} %): rolled out the base alone",
            100.0 * to.base.sr.mean,
            100.0 * c.sr.mean
        )
    })
}

/// Re-evaluates a finished run's policies on a set with `runs` runs (`dexfly eval`). The
/// iteration defaults to the set's own (`T_O(i)`) or the last one (`T_OEP`); `batch` (worlds in
/// lockstep) defaults to the run's and changes no result.
pub fn reevaluate(
    catalog: Arc<Catalog>,
    run_dir: &Path,
    set: SetId,
    runs: usize,
    iteration: Option<usize>,
    batch: Option<usize>,
    hooks: &Hooks,
) -> Result<(usize, SetResult, Option<SetResult>)> {
    let m = RunDir::new(run_dir).manifest()?;
    let catalog = m.config.catalog(catalog)?;
    if runs == 0 {
        return Err(Error::Invalid("runs must be at least 1".into()));
    }
    if batch == Some(0) {
        return Err(Error::Invalid("batch must be at least 1".into()));
    }
    let last = (1..=m.config.iterations)
        .rev()
        .find(|i| m.artifacts.contains_key(&format!("iter-{i}:base")))
        .ok_or_else(|| Error::Invalid(format!("{} has no trained base yet", run_dir.display())))?;
    let i = iteration.unwrap_or(match set {
        SetId::Objects(i) => i,
        SetId::Oep | SetId::OepDev => last,
    });
    let base_rel = m.artifacts.get(&format!("iter-{i}:base")).ok_or_else(|| {
        Error::Invalid(format!(
            "iteration {i} of {} has no base policy",
            run_dir.display()
        ))
    })?;
    let base = BasePolicy::load(&run_dir.join(base_rel))?;
    let residual = m
        .artifacts
        .get(&format!("iter-{i}:residual"))
        .map(|r| ResidualPolicy::load(&run_dir.join(r)))
        .transpose()?;
    let specs = match set {
        SetId::Oep => m.oep.clone(),
        SetId::OepDev => m.oep_dev.clone(),
        SetId::Objects(k) => {
            if k == 0 || k > m.plan.iterations.len() {
                return Err(Error::Invalid(format!(
                    "T_O({k}): the run has iterations 1..={}",
                    m.plan.iterations.len()
                )));
            }
            objects_set(&m.plan, k)
        }
    };
    if specs.is_empty() {
        return Err(Error::Invalid(format!(
            "{} is empty for this run",
            set.name()
        )));
    }
    let eval = EvalConfig {
        runs,
        batch: batch.unwrap_or(m.config.eval.batch),
        ..m.config.eval.clone()
    };
    let measure = SetRun {
        catalog: &catalog,
        task: m.config.task,
        set,
        specs: &specs,
        eval: &eval,
        run_seed: m.config.seed,
        cancel: hooks.cancel,
    };
    let (b, c) = measure.base_and_combined(&base, residual.as_ref(), &|done, total| {
        (hooks.progress)(&Progress {
            stage: Stage::EvalOep,
            iteration: i,
            done,
            total,
            skipped: false,
        })
    })?;
    Ok((i, b, c))
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::metrics::MeanStd;

    fn set(mean: f64) -> SetResult {
        SetResult {
            set: SetId::Objects(2),
            configs: 4,
            runs: 5,
            per_run: vec![mean; 5],
            sr: MeanStd { mean, std: 0.0 },
            per_object: BTreeMap::new(),
            rnr: None,
            sim_errors: 0,
            ci95: None,
            per_run_success: Vec::new(),
            perturbations: Vec::new(),
        }
    }

    fn to(base: f64, combined: Option<f64>) -> EvalObjectsOut {
        EvalObjectsOut {
            base: set(base),
            combined: combined.map(set),
            wall_s: 0.0,
        }
    }
    #[test]
    fn the_residual_is_kept_unless_it_lowers_the_base_on_t_o() {
        // Lower: gated, with both rates in the reason.
        let why = residual_gate_reason(Some(&to(0.255, Some(0.0))), true).unwrap();
        assert!(why.contains("25.5 %") && why.contains("0.0 %"), "{why}");
        // Equal or better: kept.
        assert_eq!(residual_gate_reason(Some(&to(0.2, Some(0.2))), true), None);
        assert_eq!(residual_gate_reason(Some(&to(0.2, Some(0.6))), true), None);
        // No residual, no T_O(i): nothing to gate.
        assert_eq!(residual_gate_reason(Some(&to(0.5, None)), false), None);
        assert_eq!(residual_gate_reason(None, true), None);
    }
}
