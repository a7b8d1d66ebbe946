//! `import`: a LeRobot v3.0 dataset or robomimic HDF5 file that the server checked and stored
//! (`POST /imports`) read with `dexfly_export::import` into MCAP trajectories under this
//! attempt's folder and registered as one dataset (`as=dataset`), or one episode written as a
//! seed whose replay job is queued with it (`as=seed`). Files without this project's metadata
//! get the job's object (default: the task's seed object), environment and pose.

use std::collections::BTreeMap;

use anyhow::{Context, Result, anyhow, bail};
use dexfly_core::{EnvId, ObjectId, PoseId};
use dexfly_export::ImportOptions;
use dexfly_sim::world::SimConfig;
use dexfly_store::spec::{ImportOverrides, JobPayload, Stage};
use dexfly_store::{
    MadeReplay, NewDataset, NewScenario, NewSeed, NewTrajectory, Progress, SeedMade,
};
use serde_json::json;
use sha2::Digest;

use crate::jobs::{JobCtx, JobOutput};
use crate::rows::trajectory_row;

pub fn run(ctx: &JobCtx) -> Result<JobOutput> {
    let t0 = std::time::Instant::now();
    let payload: JobPayload =
        serde_json::from_value(ctx.job.payload.clone()).context("reading the job payload")?;
    let ov = ImportOverrides::parse(&payload.overrides).map_err(|e| anyhow!("{e}"))?;
    let task = payload.task;
    let named: Vec<String> = ov.object.iter().cloned().collect();
    let cat = crate::objects::catalog_with(ctx, &named)?;
    let object = match &ov.object {
        Some(k) => ObjectId::parse(k).map_err(|e| anyhow!("object: {e}"))?,
        None => cat.seed_object(task).id.clone(),
    };
    let spec = cat.object(&object)?;
    if !spec.tasks.contains(&task) {
        bail!("object {object} is not one of the catalog's {task} objects");
    }
    cat.env(EnvId(ov.env))
        .with_context(|| format!("env {}", ov.env))?;
    cat.pose(task, PoseId(ov.pose))
        .with_context(|| format!("pose {}", ov.pose))?;
    let sim = SimConfig::default();
    let opts = ImportOptions {
        task: Some(task),
        object_id: Some(object),
        env_id: EnvId(ov.env),
        pose_id: PoseId(ov.pose),
        control_hz: sim.control_hz,
        physics_hz: sim.physics_hz,
        ..ImportOptions::default()
    };
    let input = ctx.data_dir.join(&ov.input);
    let out_rel = ctx.out_rel();
    let out = ctx.data_dir.join(&out_rel);
    if out.exists() {
        std::fs::remove_dir_all(&out).with_context(|| format!("clearing {}", out.display()))?;
    }
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;

    if ov.target == "seed" {
        let mut traj = dexfly_export::import_episode(&input, ov.episode, &opts)?;
        // Its 3D view, as for a dataset's trajectories (below); without it the seed still works.
        let view = dexfly_sim::episode::restore_frames(&cat, &mut traj, SimConfig::default())
            .unwrap_or(false);
        let rel = format!("{out_rel}/seed.mcap");
        let written = dexfly_dataset::write_trajectory(ctx.data_dir.join(&rel), &traj)
            .context("writing the seed")?;
        return Ok(JobOutput {
            result: json!({
                "kind": "import",
                "as": "seed",
                "task": task.as_str(),
                "episode": ov.episode,
                "steps": traj.steps.len(),
                "object": traj.meta.scenario.object_id.as_str(),
                "view_restored": view,
                "wall_s": t0.elapsed().as_secs_f64(),
            }),
            seed_made: Some(SeedMade {
                seed: NewSeed::of(&traj, rel, written.size_bytes, written.sha256),
                replay: MadeReplay::Queue,
            }),
            ..JobOutput::default()
        });
    }

    let ds_rel = format!("{out_rel}/dataset");
    let report = dexfly_export::import(
        &input,
        &ctx.data_dir.join(&ds_rel),
        &opts,
        &|done, total| {
            ctx.report(Progress {
                stage: Stage::Import,
                iteration: None,
                done: done as i64,
                total: total as i64,
                detail: json!({}),
            });
        },
    )?;
    let mut trajectories: Vec<NewTrajectory> = Vec::with_capacity(report.files.len());
    let mut scenarios: BTreeMap<(String, u32, u32), NewScenario> = BTreeMap::new();
    let mut restored = 0usize;
    for (k, f) in report.files.iter().enumerate() {
        let rel = format!("{ds_rel}/{}", f.path.display());
        let path = ctx.data_dir.join(&rel);
        // Neither format carries the 3D view: simulated again, when that reproduces the
        // recorded states, the viewer and the cameras can draw the imported trajectory.
        restored += usize::from(restore_view(&cat, &path)?);
        ctx.report(Progress {
            stage: Stage::Import,
            iteration: None,
            done: (k + 1) as i64,
            total: report.files.len() as i64,
            detail: json!({ "step": "restoring the 3D view" }),
        });
        let bytes = std::fs::read(&path).with_context(|| format!("reading back {rel}"))?;
        let meta =
            dexfly_dataset::read_meta(&path).with_context(|| format!("reading back {rel}"))?;
        let sc = &meta.scenario;
        let key = (sc.object_id.to_string(), sc.env_id.0, sc.pose_id.0);
        let n = scenarios.len() as i64;
        let s = scenarios.entry(key.clone()).or_insert_with(|| NewScenario {
            scenario_index: n,
            object_id: key.0.clone(),
            env_id: i64::from(key.1),
            pose_id: i64::from(key.2),
            attempts: 0,
            successes: 0,
        });
        s.attempts += 1;
        s.successes += i64::from(meta.success);
        trajectories.push(trajectory_row(
            &meta,
            f.id.clone(),
            rel,
            (key.0.as_str(), key.1, key.2),
            bytes.len() as u64,
            &hex::encode(sha2::Sha256::digest(&bytes)),
        ));
    }
    let distinct = |f: &dyn Fn(&NewTrajectory) -> String| {
        trajectories
            .iter()
            .map(f)
            .collect::<std::collections::BTreeSet<_>>()
            .len() as i64
    };
    let successes = trajectories.iter().filter(|t| t.success).count() as i64;
    let dataset = NewDataset {
        task: task.as_str().into(),
        source: "imported".into(),
        dir: ds_rel.clone(),
        // The upload's SHA-256 (`imports/<sha256>/…`): what the dataset was made from.
        config_hash: ov.input.split('/').nth(1).unwrap_or_default().to_string(),
        objects: distinct(&|t| t.object_id.clone()),
        envs: distinct(&|t| t.env_id.to_string()),
        poses: distinct(&|t| t.pose_id.to_string()),
        configs: scenarios.len() as i64,
        attempts: trajectories.len() as i64,
        successes,
    };
    Ok(JobOutput {
        result: json!({
            "kind": "import",
            "as": "dataset",
            "task": task.as_str(),
            "format": report.format,
            "episodes": report.episodes,
            "frames": report.frames,
            "ignored": report.ignored,
            "dexfly_meta": report.dexfly_meta,
            "views_restored": restored,
            "dir": ds_rel,
            "wall_s": t0.elapsed().as_secs_f64(),
        }),
        dataset: Some((dataset, scenarios.into_values().collect(), trajectories)),
        ..JobOutput::default()
    })
}

/// The file at `path` rewritten with its 3D view when simulating it again reproduces it
/// (`dexfly_sim::episode::restore_frames`); a scenario the catalog cannot build leaves it as is.
fn restore_view(cat: &dexfly_sim::catalog::Catalog, path: &std::path::Path) -> Result<bool> {
    let mut traj = dexfly_dataset::read_trajectory(path)
        .with_context(|| format!("reading back {}", path.display()))?;
    match dexfly_sim::episode::restore_frames(cat, &mut traj, SimConfig::default()) {
        Ok(true) => {
            dexfly_dataset::write_trajectory(path, &traj)
                .with_context(|| format!("rewriting {}", path.display()))?;
            Ok(true)
        }
        Ok(false) => Ok(false),
        Err(e) => {
            tracing::info!(path = %path.display(), error = %e, "the 3D view was not restored");
            Ok(false)
        }
    }
}
