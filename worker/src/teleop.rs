//! `retarget_seed`: an uploaded hand-tracking recording retargeted onto the robot and run in the
//! scenario it was recorded for (`dexfly teleop retarget`, in a worker); the seed MCAP goes to
//! the attempt's folder and its row, with the episode's outcome as its replay, is registered
//! when the job finishes. A recording the robot cannot follow (a hand missing, out of reach)
//! fails the job with the reason; one that runs but misses the success test is still a seed,
//! with `replay_success` false, as an uploaded MCAP that fails its replay is.

use anyhow::{Context, Result, anyhow, bail};
use dexfly_core::{EnvId, ObjectId, PoseId};
use dexfly_sim::teleop::{config_hash, seed_from_recording};
use dexfly_sim::world::SimConfig;
use dexfly_store::spec::{JobPayload, RecordingFormat, RetargetSeedOverrides, Stage};
use dexfly_store::{MadeReplay, NewSeed, Progress, SeedMade};
use dexfly_teleop::RetargetConfig;
use serde_json::json;
use sha2::Digest;

use crate::jobs::{JobCtx, JobOutput};

pub fn run(ctx: &JobCtx) -> Result<JobOutput> {
    let payload: JobPayload =
        serde_json::from_value(ctx.job.payload.clone()).context("reading the job payload")?;
    let o = RetargetSeedOverrides::parse(&payload.overrides).map_err(|e| anyhow!("{e}"))?;
    let task = payload.task;
    ctx.report(Progress {
        stage: Stage::Retarget,
        iteration: None,
        done: 0,
        total: 1,
        detail: json!({ "recording": o.sha256 }),
    });
    let bytes = std::fs::read(ctx.data_dir.join(&o.recording))
        .with_context(|| format!("reading the recording {}", o.recording))?;
    let sha = hex::encode(sha2::Sha256::digest(&bytes));
    if sha != o.sha256 {
        bail!(
            "the stored recording's SHA-256 is {sha}, not {}: it changed on disk",
            o.sha256
        );
    }
    let rec = dexfly_teleop::recording::parse(&bytes, o.format == RecordingFormat::Vuer)
        .context("the stored recording")?;
    let named: Vec<String> = o.object.iter().cloned().collect();
    let cat = crate::objects::catalog_with(ctx, &named)?;
    let object = match &o.object {
        Some(k) => ObjectId::parse(k).map_err(|e| anyhow!("object: {e}"))?,
        None => cat.seed_object(task).id.clone(),
    };
    let scenario = dexfly_sim::tasks::scenario(&cat, task, &object, EnvId(o.env), PoseId(o.pose))?;
    let cfg = RetargetConfig {
        scale: o.scale,
        ..RetargetConfig::default()
    };
    let t0 = std::time::Instant::now();
    let made = seed_from_recording(
        &cat,
        &scenario,
        &rec,
        &cfg,
        0,
        SimConfig::default(),
        config_hash(&sha, &cfg),
    )?;
    let traj = &made.trajectory;
    let out_rel = ctx.out_rel();
    let rel = format!("{out_rel}/seed.mcap");
    let out = ctx.data_dir.join(&out_rel);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let written = dexfly_dataset::write_trajectory(ctx.data_dir.join(&rel), traj)
        .context("writing the seed")?;
    let steps = traj.steps.len() as i64;
    let meta = &traj.meta;
    Ok(JobOutput {
        result: json!({
            "kind": "retarget_seed",
            "task": task.as_str(),
            "object": object.as_str(),
            "env": o.env,
            "pose": o.pose,
            "success": meta.success,
            "steps": steps,
            "subtasks": meta.subtasks.len(),
            "retarget": made.stats,
            "recording_sha256": sha,
            "wall_s": t0.elapsed().as_secs_f64(),
        }),
        seed_made: Some(SeedMade {
            seed: NewSeed::of(traj, rel, written.size_bytes, written.sha256),
            replay: MadeReplay::Ran {
                success: meta.success,
                steps,
            },
        }),
        ..JobOutput::default()
    })
}
