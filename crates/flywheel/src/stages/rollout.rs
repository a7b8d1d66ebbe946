//! `rollout`: `D_O^i`, the iteration's policy (base + residual, or the base alone when the
//! residual gate says so) on each new object (environment 0, pose 0) in finite mode; its
//! successes are written as `rollout` trajectories.

use std::collections::BTreeMap;
use std::time::Instant;

use std::path::Path;
use std::sync::Arc;

use dexfly_augment::AttemptRecord;
use dexfly_core::{ObjectId, Scenario, Trajectory};
use dexfly_policy::{BasePolicy, ResidualPolicy};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::perturb::Perturbation;
use dexfly_sim::tasks::Failure;
use sha2::{Digest, Sha256};

use super::DataOut;
use crate::context::Ctx;
use crate::heldout::{ANCHOR_ENV, ANCHOR_POSE, anchor, key};
use crate::metrics::file_entry;
use crate::player::{Job, PlayOptions, play};
use crate::rundir::{self, RunDir, write_json};
use crate::seeds::{Stream, derive};
use crate::{Error, Result, Stage};

/// Every rollout episode of the stage as an [`AttemptRecord`] (scenario index = the object's,
/// try = the wave, source = the policy, `kept` = success), failures with their reason.
pub const ROLLOUTS_FILE: &str = "rollouts.jsonl";

/// Waves of one try per unfinished object until each has `successes_per_scenario` successes or
/// `max_tries` tries.
pub(crate) fn rollout(
    ctx: &mut Ctx,
    i: usize,
    base: &BasePolicy,
    residual: Option<&ResidualPolicy>,
    objects: &[ObjectId],
    gate: Option<String>,
) -> Result<DataOut> {
    let rel = format!("iter-{i}/rollout");
    let configs = objects.iter().map(|o| key(&anchor(o)));
    ctx.check_held_out(&format!("rollout (iteration {i})"), configs)?;
    let out = ctx.stage(Stage::Rollout, i, |ctx| {
        let t0 = Instant::now();
        let dir = ctx.dir().fresh_dir(&rel)?;
        let traj_dir = dir.join("trajectories");
        std::fs::create_dir_all(&traj_dir).map_err(rundir::io_err(&traj_dir))?;
        let scenarios = objects
            .iter()
            .map(|o| {
                dexfly_sim::tasks::scenario(ctx.catalog(), ctx.task(), o, ANCHOR_ENV, ANCHOR_POSE)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let run_seed = ctx.cfg().seed;
        let mode = ctx.cfg().rollout;
        let mut successes = vec![0u32; scenarios.len()];
        let mut per_object: BTreeMap<String, (usize, usize)> = BTreeMap::new();
        let mut files = Vec::new();
        let (mut attempts, mut total_ok) = (0usize, 0usize);
        let total = (scenarios.len() as u64) * u64::from(mode.max_tries);
        let opts = PlayOptions {
            max_steps: ctx.cfg().eval.max_steps,
            n_action_steps: base.config().n_action_steps,
            threads: ctx.cfg().eval.threads,
            batch: ctx.cfg().eval.batch,
            record: true,
        };
        let cfg_hash = ctx.config_hash().to_string();
        let keep_failed = ctx.cfg().augment.keep_failed;
        let mut records: Vec<AttemptRecord> = Vec::new();
        for t in 0..mode.max_tries {
            let open: Vec<usize> = (0..scenarios.len())
                .filter(|&k| successes[k] < mode.successes_per_scenario)
                .collect();
            if open.is_empty() {
                break;
            }
            let jobs: Vec<Job> = open
                .iter()
                .map(|&k| job(run_seed, i, k, t, scenarios[k].clone()))
                .collect();
            let hooks = ctx.hooks();
            let done0 = attempts as u64;
            let played = play(
                ctx.catalog(),
                &jobs,
                base,
                residual,
                opts,
                &|| (hooks.cancel)(),
                &mut |d| ctx.progress(Stage::Rollout, i, done0 + d as u64, total),
            )?;
            for ((k, job), p) in open.iter().zip(&jobs).zip(played) {
                attempts += 1;
                let e = per_object
                    .entry(scenarios[*k].object_id.to_string())
                    .or_default();
                e.0 += 1;
                let sc = &job.scenario;
                let mut record = AttemptRecord {
                    scenario_index: *k,
                    try_index: t,
                    object_id: sc.object_id.clone(),
                    env_id: sc.env_id,
                    pose_id: sc.pose_id,
                    object_pose: sc.object_pose,
                    target_pose: sc.target_pose,
                    sim_seed: job.sim_seed,
                    source: format!("iter-{i}/base"),
                    success: p.success,
                    failure: p.failure.as_ref().map(|f| f.reason.clone()),
                    failure_kind: p.failure.as_ref().map(|f| f.kind),
                    failed_file: None,
                    steps: p.steps,
                    trajectory_id: None,
                    kept: p.success,
                    wall_s: 0.0,
                };
                if !p.success {
                    if let (true, Some(mut traj)) = (keep_failed, p.trajectory) {
                        stamp(&mut traj, i, &cfg_hash, job.sim_seed, &record.source);
                        let rel = format!("{}/{k}-{t}.mcap", dexfly_augment::FAILED_DIR);
                        write_traj(&dir.join(&rel), &traj)?;
                        record.failed_file = Some(rel);
                    }
                    records.push(record);
                    continue;
                }
                e.1 += 1;
                successes[*k] += 1;
                total_ok += 1;
                let Some(mut traj) = p.trajectory else {
                    continue;
                };
                stamp(
                    &mut traj,
                    i,
                    &cfg_hash,
                    job.sim_seed,
                    &format!("iter-{i}/base"),
                );
                let id = trajectory_id(&traj, *k, t);
                let path = traj_dir.join(format!("{id}.mcap"));
                write_traj(&path, &traj)?;
                files.push(file_entry(&ctx.dir().root, &path)?);
                record.trajectory_id = Some(id);
                records.push(record);
            }
        }
        // Every episode played, with a failure's reason: the failure browser's rollouts.
        dexfly_infra::fs::write_jsonl(&dir.join(ROLLOUTS_FILE), &records)
            .map_err(rundir::io_err(&dir.join(ROLLOUTS_FILE)))?;
        let ok = successes
            .iter()
            .filter(|&&s| s >= mode.successes_per_scenario)
            .count();
        let out = DataOut {
            dir: rel.clone(),
            attempts,
            successes: total_ok,
            scenarios: scenarios.len(),
            scenarios_ok: ok,
            files,
            wall_s: t0.elapsed().as_secs_f64(),
            per_object,
            warnings: gate.into_iter().collect(),
            fill: None,
        };
        write_json(&dir.join("manifest.json"), &out)?;
        Ok(out)
    })?;
    ctx.artifact(format!("iter-{i}:rollout"), &rel)?;
    Ok(out)
}

/// Episode `t` (the wave) of object `k` in iteration `i`'s rollout: its seeds derive from the
/// run seed and these indices alone, so [`replay_rollout`] plays it again.
fn job(run_seed: u64, i: usize, k: usize, t: u32, scenario: Scenario) -> Job {
    let key = (i as u64) << 32 | k as u64;
    Job {
        scenario,
        sim_seed: derive(run_seed, Stream::RolloutSim, key, u64::from(t)),
        policy_seed: derive(run_seed, Stream::RolloutPolicy, key, u64::from(t)),
        perturbation: Perturbation::NONE,
    }
}

/// A rollout episode played again from its record (`rollouts.jsonl` in `iter-<i>/rollout`):
/// iteration `i`'s base policy from the run directory, with its residual unless the residual
/// gate dropped it for the rollout (the stage's warning says so), the record's scenario and the
/// seeds the stage derived. The player's results depend neither on the batch nor on the
/// threads, so it is the episode the stage played. `catalog` is the bundled one; the run's
/// introduced objects are added from its `run.json`.
pub fn replay_rollout(
    catalog: Arc<Catalog>,
    run_dir: &Path,
    i: usize,
    record: &AttemptRecord,
) -> Result<(Trajectory, Option<Failure>)> {
    let m = RunDir::new(run_dir).manifest()?;
    let catalog = m.config.catalog(catalog)?;
    let artifact = |name: &str| m.artifacts.get(&format!("iter-{i}:{name}"));
    let base_rel = artifact("base").ok_or_else(|| {
        Error::Invalid(format!(
            "iteration {i} of {} has no base policy",
            run_dir.display()
        ))
    })?;
    let base = BasePolicy::load(&run_dir.join(base_rel))?;
    let out: DataOut = rundir::read_json(&run_dir.join(format!("iter-{i}/rollout/manifest.json")))?;
    let residual = match artifact("residual") {
        Some(r) if out.warnings.is_empty() => Some(ResidualPolicy::load(&run_dir.join(r))?),
        _ => None,
    };
    let scenario = Scenario {
        task: m.config.task,
        object_id: record.object_id.clone(),
        env_id: record.env_id,
        pose_id: record.pose_id,
        object_pose: record.object_pose,
        target_pose: record.target_pose,
    };
    let job = job(
        m.config.seed,
        i,
        record.scenario_index,
        record.try_index,
        scenario,
    );
    if job.sim_seed != record.sim_seed {
        return Err(Error::Invalid(format!(
            "the record's sim seed {} is not the one iteration {i}'s rollout derives for object \
             {} try {} ({}): another run's record?",
            record.sim_seed, record.scenario_index, record.try_index, job.sim_seed
        )));
    }
    let opts = PlayOptions {
        max_steps: m.config.eval.max_steps,
        n_action_steps: base.config().n_action_steps,
        threads: 1,
        batch: 1,
        record: true,
    };
    let mut played = play(
        &catalog,
        &[job],
        &base,
        residual.as_ref(),
        opts,
        &|| false,
        &mut |_| {},
    )?;
    let p = played
        .pop()
        .ok_or_else(|| Error::Invalid("nothing was played".into()))?;
    let mut traj = p
        .trajectory
        .ok_or_else(|| Error::Invalid("the episode was not recorded".into()))?;
    stamp(
        &mut traj,
        i,
        &m.config_hash,
        record.sim_seed,
        &record.source,
    );
    Ok((traj, p.failure))
}

fn write_traj(path: &std::path::Path, traj: &Trajectory) -> Result<()> {
    dexfly_dataset::write_trajectory(path, traj).map_err(|source| Error::Dataset {
        path: path.display().to_string(),
        source,
    })?;
    Ok(())
}

fn stamp(traj: &mut Trajectory, i: usize, cfg_hash: &str, sim_seed: u64, parent: &str) {
    traj.meta.iteration = i as u32;
    traj.meta.config_hash = cfg_hash.to_string();
    traj.meta.sim_seed = sim_seed;
    traj.meta.parent = Some(parent.to_string());
}

fn trajectory_id(traj: &Trajectory, k: usize, t: u32) -> String {
    let key = serde_json::json!({
        "scenario": traj.meta.scenario,
        "sim_seed": traj.meta.sim_seed,
        "iteration": traj.meta.iteration,
        "index": k,
        "try": t,
    });
    hex::encode(&Sha256::digest(key.to_string().as_bytes())[..8])
}
