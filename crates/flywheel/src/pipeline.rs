//! The flywheel as a stage graph over a run directory (paper Figure 2). `D_1` comes from the run
//! kind's data source (A_EP of the seed for the flywheel and its ablations, a baseline's
//! generator otherwise); then per iteration: statistics of `D_i`, the base trained on it, the
//! residual on the frozen base over the iteration's new objects (loop kinds with a residual, from
//! iteration 2), `T_O(i)` (loop kinds), `T_OEP`; and, until the last iteration, the rollouts
//! `D_O^i` and A_EP into `D_i+1` (or `D_i ∪ D_O^i` without A_EP). Every stage is one file in
//! `stages/`; each writes a marker when complete and a re-run skips marked stages, so a killed
//! run resumes where it stopped. The report is rebuilt from the run directory after every
//! iteration.

use std::path::Path;
use std::sync::Arc;

use dexfly_sim::catalog::Catalog;

use crate::context::Ctx;
use crate::plan::FlywheelConfig;
use crate::report::{self, RunReport};
use crate::rundir::{self, RunDir, StageKey, read_json};
use crate::stages::source::DataSource;
use crate::stages::{augment, dataset, eval, rollout, train};
use crate::{Error, Result};

pub use crate::context::{Hooks, Progress};
pub use crate::rundir::Manifest;
pub use crate::stages::{
    BaseOut, DataOut, DatasetOut, EvalObjectsOut, EvalOepOut, ResidualOut, reevaluate,
};
pub use dexfly_spec::Stage;

/// Which stages a run kind's iterations have.
#[derive(Debug, Clone, Copy)]
struct Shape {
    iterations: usize,
    residual: bool,
    eval_objects: bool,
    aep: bool,
}

impl Shape {
    fn of(cfg: &FlywheelConfig) -> Self {
        let kind = cfg.kind;
        Shape {
            // A baseline is one dataset and one trained base.
            iterations: if kind.is_loop() { cfg.iterations } else { 1 },
            residual: kind.uses_residual(),
            eval_objects: kind.is_loop(),
            aep: kind.uses_aep(),
        }
    }
}

/// Runs (or resumes) `cfg` with `seed_file` as the seed demonstration, writing everything under
/// `out`, and returns the report (also written as `out/report.json` and `out/report.html`).
/// An existing run directory must hold the same configuration and seed.
pub fn run(
    catalog: Arc<Catalog>,
    cfg: &FlywheelConfig,
    seed_file: &Path,
    out: &Path,
    hooks: &Hooks,
) -> Result<RunReport> {
    let mut ctx = Ctx::open(catalog, cfg, seed_file, out, hooks)?;
    iterate(&mut ctx)?;
    finish(ctx)
}

fn iterate(ctx: &mut Ctx) -> Result<()> {
    let kind = ctx.cfg().kind;
    let shape = Shape::of(ctx.cfg());
    let d1 = DataSource::of(kind).first_dataset(ctx)?;
    let mut files = d1.files.clone();
    let mut generated = vec![d1];
    for i in 1..=shape.iterations {
        if files.is_empty() {
            return Err(Error::NoData(if kind.is_loop() {
                format!("D_{i} holds no successful trajectory: nothing to train the base on")
            } else {
                format!("the {kind} baseline generated no successful trajectory")
            }));
        }
        let ds = dataset::dataset_stats(ctx, i, files.clone(), &generated)?;
        let base = train::train_base(ctx, i, &ds)?;
        let new_objects = ctx.plan().iteration(i).new_objects.clone();
        let residual = if shape.residual && i >= 2 && !new_objects.is_empty() {
            Some(train::train_residual(ctx, i, &base, &new_objects)?)
        } else {
            None
        };
        let to = if shape.eval_objects && !new_objects.is_empty() {
            Some(eval::eval_objects(ctx, i, &base, residual.as_ref())?)
        } else {
            None
        };
        // The iteration's policy is base + residual unless the residual lowered the base's SR
        // on T_O(i), the objects it was trained on (`residual_gate_reason`): a residual trained
        // on a short budget can hurt, and D_O^i is only as diverse as the policy collecting it
        // is successful. T_OEP stays unseen by this choice.
        let gate = eval::residual_gate_reason(to.as_ref(), residual.is_some());
        let policy_residual = residual.as_ref().filter(|_| gate.is_none());
        eval::eval_oep(ctx, i, &base, policy_residual, gate.clone())?;
        // A partial report after every iteration: a long run can be read while it goes.
        write_report(ctx.dir())?;
        if i == shape.iterations {
            break;
        }
        // D_O^i, then D_i+1.
        let d_o = rollout::rollout(ctx, i, &base, policy_residual, &new_objects, gate)?;
        generated = vec![d_o.clone()];
        files = if shape.aep {
            let aep = augment::next_dataset(ctx, i, &ds.files, &d_o, &new_objects)?;
            generated.push(aep.clone());
            aep.files
        } else {
            // Without A_EP: D_i+1 = D_i ∪ D_O^i.
            ds.files.iter().chain(&d_o.files).cloned().collect()
        };
    }
    Ok(())
}

fn finish(mut ctx: Ctx) -> Result<RunReport> {
    let stages = ctx.dir().done_stages().len();
    // Always rebuilt (below); the marker only records that a report was made.
    ctx.stage(Stage::Report, 0, |_| Ok(stages))?;
    let rep = write_report(ctx.dir())?;
    ctx.sync_stages()?;
    Ok(rep)
}

/// Builds the report from the run directory and writes `report.json` and `report.html`.
fn write_report(dir: &RunDir) -> Result<RunReport> {
    let rep = report::build(dir)?;
    rundir::write_json(&dir.path(rundir::REPORT_JSON), &rep)?;
    rundir::write_atomic(
        &dir.path(rundir::REPORT_HTML),
        report::html(&rep).as_bytes(),
    )?;
    Ok(rep)
}

/// The datasets `D_1, D_2, …` of a run directory whose statistics stage has finished, in order
/// (what the service registers as the run's datasets).
pub fn run_datasets(run_dir: &Path) -> Result<Vec<DatasetOut>> {
    let dir = RunDir::new(run_dir);
    let mut out = Vec::new();
    for i in 1.. {
        let marker = dir.marker(StageKey::new(Stage::DatasetStats, i));
        if !marker.is_file() {
            break;
        }
        out.push(read_json(&marker)?);
    }
    Ok(out)
}
