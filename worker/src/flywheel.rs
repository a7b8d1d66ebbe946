//! `flywheel`, `baseline` and `evaluate`: the pipeline of dexfly-flywheel, driven as `dexfly
//! flywheel|baseline|eval` drive it. A run lives in `data/jobs/<id>/run/` for every attempt (not
//! per attempt like augment): the pipeline's stage markers make a retried job resume from the last
//! finished stage instead of starting over. The run's last dataset `D_i` becomes the job's dataset.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use anyhow::{Context, Result, anyhow, bail};
use dexfly_flywheel::{FlywheelConfig, Hooks, RunKind, SetId};
use dexfly_sim::catalog::{Catalog, ObjectSpec};
use dexfly_store::{
    BaselineOverrides, EvaluateOverrides, FlywheelOverrides, JobPayload, NewDataset, NewScenario,
    Progress,
};
use serde_json::json;

use crate::jobs::{JobCtx, JobOutput};
use crate::rows::trajectory_row;

/// The run directory of a flywheel or baseline job, relative to the data directory.
pub fn run_rel(job_id: i64) -> String {
    format!("jobs/{job_id}/run")
}

fn payload(ctx: &JobCtx) -> Result<JobPayload> {
    serde_json::from_value(ctx.job.payload.clone()).context("reading the job payload")
}

fn seed_path(ctx: &JobCtx) -> Result<std::path::PathBuf> {
    match ctx.seeds.as_slice() {
        [s] => Ok(ctx.data_dir.join(&s.path)),
        other => bail!(
            "a {} job starts from exactly one seed, not {}",
            ctx.job.kind,
            other.len()
        ),
    }
}

/// Progress and cancellation of the pipeline, wired to the job's.
fn with_hooks<T>(ctx: &JobCtx, f: impl FnOnce(&Hooks) -> T) -> T {
    let progress = |p: &dexfly_flywheel::Progress| {
        ctx.report(Progress {
            stage: p.stage,
            iteration: (p.iteration > 0).then_some(p.iteration as i64),
            done: p.done as i64,
            total: p.total as i64,
            // Only a stage read back from its marker says so (a resumed job).
            detail: if p.skipped {
                json!({ "skipped": true })
            } else {
                json!({})
            },
        })
    };
    let cancel = || ctx.cancel.load(Ordering::Relaxed);
    f(&Hooks {
        progress: &progress,
        cancel: &cancel,
    })
}

pub fn run_flywheel(ctx: &JobCtx) -> Result<JobOutput> {
    let p = payload(ctx)?;
    let ov = FlywheelOverrides::parse(&p.overrides).map_err(|e| anyhow!("overrides: {e}"))?;
    let kind = ov.ablation.map_or(RunKind::Flywheel, RunKind::from);
    let mut cfg = config(&p, kind, ov.iterations, ov.seed, ov.oep_seed);
    if let Some(a) = ov.aep_objects {
        cfg.aep_objects = a;
    }
    cfg.introduce = introduced(ctx, ov.objects.as_deref())?;
    if let Some(k) = ov.keep_failed {
        cfg.augment.keep_failed = k;
    }
    run_pipeline(ctx, &cfg)
}

/// The uploaded objects a flywheel or baseline job introduces. Every name must be an upload:
/// built-in objects join a run by their similarity to the seed's.
fn introduced(ctx: &JobCtx, named: Option<&[String]>) -> Result<Vec<ObjectSpec>> {
    let named = named.unwrap_or_default();
    let specs = crate::objects::uploaded(ctx, named)?;
    if let Some(n) = named
        .iter()
        .find(|n| !specs.iter().any(|s| s.id.as_str() == n.trim()))
    {
        bail!(
            "object {n:?} is not an uploaded object (GET /objects lists them); the catalog's own objects join a run by their similarity to the seed's"
        );
    }
    Ok(specs)
}

pub fn run_baseline(ctx: &JobCtx) -> Result<JobOutput> {
    let p = payload(ctx)?;
    let ov = BaselineOverrides::parse(&p.overrides).map_err(|e| anyhow!("overrides: {e}"))?;
    let mut cfg = config(&p, ov.kind.into(), ov.iterations, ov.seed, ov.oep_seed);
    cfg.introduce = introduced(ctx, ov.objects.as_deref())?;
    run_pipeline(ctx, &cfg)
}

/// The preset of `kind`, then the job's iterations, run seed and final T_OEP seed (as `dexfly
/// flywheel` does).
fn config(
    p: &JobPayload,
    kind: RunKind,
    iterations: Option<usize>,
    seed: Option<u64>,
    oep_seed: Option<u64>,
) -> FlywheelConfig {
    let mut cfg = FlywheelConfig::preset(p.task, kind, p.preset);
    if let Some(n) = iterations {
        cfg.iterations = n;
    }
    if let Some(s) = oep_seed {
        cfg.oep_seed = s;
    }
    cfg.seed = seed.unwrap_or(0);
    cfg
}

fn run_pipeline(ctx: &JobCtx, cfg: &FlywheelConfig) -> Result<JobOutput> {
    // Physics runs on scoped threads beside torch: one torch thread (as the CLI does).
    dexfly_policy::set_torch_threads(1);
    let seed = seed_path(ctx)?;
    let cat = Arc::new(Catalog::bundled().context("loading the bundled catalogs")?);
    let rel = run_rel(ctx.job.id);
    let out = ctx.data_dir.join(&rel);
    let rep = with_hooks(ctx, |hooks| {
        dexfly_flywheel::run(cat, cfg, &seed, &out, hooks)
    })
    .with_context(|| format!("{} run in {rel}", cfg.kind))?;
    let mut result = rep.figures();
    result["dir"] = json!(rel);
    result["report_json"] = json!(format!("{rel}/report.json"));
    result["report_html"] = json!(format!("{rel}/report.html"));
    let datasets = dexfly_flywheel::run_datasets(&out)?;
    let dataset = match datasets.last() {
        Some(d) => Some(dataset_rows(cfg, &rep.config_hash, &rel, &out, d)?),
        None => None,
    };
    Ok(JobOutput {
        result,
        dataset,
        seed_replay: None,
        object_prepared: None,
        seed_made: None,
        failures: crate::failures::of_run(&ctx.data_dir, &rel)?,
        failure_file: None,
    })
}

/// The run's last dataset as store rows (metadata read back from every file).
fn dataset_rows(
    cfg: &FlywheelConfig,
    config_hash: &str,
    rel: &str,
    out: &Path,
    d: &dexfly_flywheel::DatasetOut,
) -> Result<dexfly_store::DatasetArtifacts> {
    let mut trajectories = Vec::with_capacity(d.files.len());
    for f in &d.files {
        let meta = dexfly_dataset::read_meta(out.join(&f.path))
            .with_context(|| format!("reading back {rel}/{}", f.path))?;
        let name = Path::new(&f.path)
            .file_stem()
            .map_or_else(|| f.path.clone(), |s| s.to_string_lossy().into_owned());
        let scenario = (f.object_id.as_str(), f.env_id, f.pose_id);
        let path = format!("{rel}/{}", f.path);
        trajectories.push(trajectory_row(
            &meta,
            name,
            path,
            scenario,
            f.size_bytes,
            &f.sha256,
        ));
    }
    // Each scenario's real attempts and successes, from the generating stages' records (not
    // from the kept files, which are all successes).
    let scenarios: Vec<NewScenario> = dexfly_flywheel::dataset_scenarios(out, d)?
        .into_iter()
        .enumerate()
        .map(|(k, s)| NewScenario {
            scenario_index: k as i64,
            object_id: s.object_id,
            env_id: i64::from(s.env_id),
            pose_id: i64::from(s.pose_id),
            attempts: s.attempts as i64,
            successes: s.successes as i64,
        })
        .collect();
    let dataset = NewDataset {
        task: cfg.task.as_str().into(),
        source: if cfg.kind == RunKind::Flywheel {
            "flywheel".into()
        } else {
            cfg.kind.as_str().into()
        },
        dir: rel.to_string(),
        config_hash: config_hash.to_string(),
        objects: d.diversity.o as i64,
        envs: d.diversity.e as i64,
        poses: d.diversity.p as i64,
        configs: d.diversity.configs as i64,
        attempts: d.attempts as i64,
        successes: d.successes as i64,
    };
    Ok((dataset, scenarios, trajectories))
}

pub fn run_evaluate(ctx: &JobCtx) -> Result<JobOutput> {
    dexfly_policy::set_torch_threads(1);
    let p = payload(ctx)?;
    let ov = EvaluateOverrides::parse(&p.overrides).map_err(|e| anyhow!("overrides: {e}"))?;
    let set = ov.set.unwrap_or(SetId::Oep);
    let runs = ov.runs.unwrap_or(5);
    let run_dir = ctx.data_dir.join(run_rel(ov.run_job));
    if !run_dir.join("run.json").is_file() {
        bail!("job {} has no run directory (no run.json)", ov.run_job);
    }
    let cat = Arc::new(Catalog::bundled().context("loading the bundled catalogs")?);
    let (i, base, combined) = with_hooks(ctx, |hooks| {
        dexfly_flywheel::reevaluate(cat, &run_dir, set, runs, ov.iteration, None, hooks)
    })?;
    let mut result = dexfly_flywheel::eval_figures(set, i, &base, combined.as_ref());
    result["kind"] = json!("evaluate");
    result["run_job"] = json!(ov.run_job);
    Ok(JobOutput {
        result,
        dataset: None,
        seed_replay: None,
        object_prepared: None,
        seed_made: None,
        failures: Vec::new(),
        failure_file: None,
    })
}
