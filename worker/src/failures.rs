//! The failure browser's side of the worker: a finished job's failed A_EP attempts and rollouts
//! read from its run's `attempts.jsonl` / `rollouts.jsonl` (registered in the finishing
//! transaction), and `replay_failure` jobs, which simulate a failure again from its record and
//! write its trajectory for the 3D viewer: an A_EP attempt with `dexfly_augment::replay_attempt`
//! (the run's manifest and `.sources/`, the scenario and seed indices), a rollout with
//! `dexfly_flywheel::stages::replay_rollout` (the iteration's policies, the derived seeds).

use std::path::Path;

use anyhow::{Context, Result, bail};
use dexfly_augment::{ATTEMPTS_FILE, AttemptRecord, MANIFEST_FILE, Manifest};
use dexfly_flywheel::stages::ROLLOUTS_FILE;
use dexfly_store::NewFailure;
use dexfly_store::spec::{JobPayload, ReplayFailureOverrides};
use serde_json::json;

use crate::jobs::{JobCtx, JobOutput};

/// The failed attempts an A_EP output folder `rel` (relative to `data_dir`) recorded.
pub fn of_augment(data_dir: &Path, rel: &str) -> Result<Vec<NewFailure>> {
    let dir = data_dir.join(rel);
    let iteration = std::fs::read(dir.join(MANIFEST_FILE))
        .ok()
        .and_then(|b| serde_json::from_slice::<Manifest>(&b).ok())
        .map(|m| i64::from(m.config.iteration));
    read(&dir.join(ATTEMPTS_FILE), rel, "augment", iteration)
}

/// Every failed A_EP attempt and rollout under a flywheel or baseline run folder `rel`.
pub fn of_run(data_dir: &Path, rel: &str) -> Result<Vec<NewFailure>> {
    let mut out = Vec::new();
    let mut stack = vec![rel.to_string()];
    while let Some(d) = stack.pop() {
        let abs = data_dir.join(&d);
        let Ok(entries) = std::fs::read_dir(&abs) else {
            continue;
        };
        let mut names: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.starts_with('.') && n != "trajectories")
            .collect();
        names.sort();
        for n in names.iter().rev() {
            let p = abs.join(n);
            if p.is_dir() && d.matches('/').count() < rel.matches('/').count() + 3 {
                stack.push(format!("{d}/{n}"));
            }
        }
        if abs.join(ATTEMPTS_FILE).is_file() {
            out.extend(of_augment(data_dir, &d)?);
        }
        if abs.join(ROLLOUTS_FILE).is_file() {
            let iteration = d
                .split('/')
                .find_map(|c| c.strip_prefix("iter-")?.parse::<i64>().ok());
            out.extend(read(&abs.join(ROLLOUTS_FILE), &d, "rollout", iteration)?);
        }
    }
    Ok(out)
}

fn read(path: &Path, rel: &str, stage: &str, iteration: Option<i64>) -> Result<Vec<NewFailure>> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let value: serde_json::Value =
            serde_json::from_str(line).with_context(|| format!("a line of {}", path.display()))?;
        let a: AttemptRecord = serde_json::from_value(value.clone())
            .with_context(|| format!("a record of {}", path.display()))?;
        if a.success {
            continue;
        }
        out.push(NewFailure {
            stage: stage.to_string(),
            iteration,
            dir: rel.to_string(),
            scenario_index: a.scenario_index as i64,
            try_index: i64::from(a.try_index),
            object_id: a.object_id.to_string(),
            env_id: i64::from(a.env_id.0),
            pose_id: i64::from(a.pose_id.0),
            sim_seed: a.sim_seed.to_string(),
            source: a.source.clone(),
            kind: a
                .failure_kind
                .map_or("unknown".to_string(), |k| k.as_str().to_string()),
            reason: a
                .failure
                .clone()
                .unwrap_or_else(|| "no reason recorded".to_string()),
            steps: i64::from(a.steps),
            file: a.failed_file.as_ref().map(|f| format!("{rel}/{f}")),
            record: value,
        });
    }
    Ok(out)
}

/// A `replay_failure` job: the failed A_EP attempt simulated again, its trajectory written to
/// this attempt's folder and set on the failure in the finishing transaction.
pub fn run(ctx: &JobCtx) -> Result<JobOutput> {
    let t0 = std::time::Instant::now();
    let payload: JobPayload =
        serde_json::from_value(ctx.job.payload.clone()).context("reading the job payload")?;
    let ov = ReplayFailureOverrides::parse(&payload.overrides).map_err(anyhow::Error::msg)?;
    let record: AttemptRecord =
        serde_json::from_value(ov.record.clone()).context("reading the failure's record")?;
    let dir = ctx.data_dir.join(&ov.dir);
    let (trajectory, failure) = match ov.stage.as_str() {
        "augment" => {
            let cat = crate::objects::catalog_with(ctx, &ov.objects)?;
            let r = dexfly_augment::replay_attempt(&cat, &dir, &record)
                .context("simulating the attempt again")?;
            (r.trajectory, r.failure)
        }
        "rollout" => {
            // `<run>/iter-<i>/rollout`: the run's policies play it again.
            let (Some(run), Some(i)) = (
                dir.parent().and_then(Path::parent),
                ov.dir
                    .split('/')
                    .find_map(|c| c.strip_prefix("iter-")?.parse::<usize>().ok()),
            ) else {
                bail!("{} is not a rollout folder of a run", ov.dir);
            };
            dexfly_policy::set_torch_threads(1);
            let cat = std::sync::Arc::new(
                dexfly_sim::catalog::Catalog::bundled().context("loading the bundled catalogs")?,
            );
            dexfly_flywheel::stages::replay_rollout(cat, run, i, &record)
                .context("playing the rollout again")?
        }
        other => bail!("a failure of stage {other:?} cannot be replayed"),
    };
    let steps = trajectory.steps.len() as u32;
    let success = trajectory.meta.success;
    let out_rel = ctx.out_rel();
    let rel = format!("{out_rel}/failure-{}.mcap", ov.failure_id);
    let path = ctx.data_dir.join(&rel);
    std::fs::create_dir_all(ctx.data_dir.join(&out_rel))
        .with_context(|| format!("creating {out_rel}"))?;
    dexfly_dataset::write_trajectory(&path, &trajectory)
        .with_context(|| format!("writing {rel}"))?;
    let reason = failure.as_ref().map(|f| f.reason.clone());
    let same = steps == record.steps && reason == record.failure;
    if !same {
        tracing::warn!(
            job = ctx.job.id,
            failure = ov.failure_id,
            "the re-simulation differs from the record (a changed catalog or build?)"
        );
    }
    Ok(JobOutput {
        result: json!({
            "kind": "replay_failure",
            "failure_id": ov.failure_id,
            "file": rel,
            "success": success,
            "steps": steps,
            "reason": reason,
            "matches_record": same,
            "wall_s": t0.elapsed().as_secs_f64(),
        }),
        failure_file: Some((ov.failure_id, rel)),
        ..JobOutput::default()
    })
}
