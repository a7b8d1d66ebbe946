//! `dexfly teleop`: seeds from hand tracking, offline. `retarget` reads a recording (the
//! `dexfly.hand-tracking/1` JSON, or a Vuer `HAND_MOVE` log), retargets it onto the robot,
//! runs it in the scenario it was recorded for and writes the seed MCAP; `fixture` writes the
//! synthetic recording of a task's scripted seed, to try the path without a headset.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use dexfly_core::{EnvId, ObjectId, PoseId, Task};
use dexfly_sim::teleop::{config_hash, scripted_recording, seed_from_recording};
use dexfly_sim::world::SimConfig;
use dexfly_spec::RecordingFormat;
use dexfly_teleop::RetargetConfig;
use serde_json::json;
use sha2::Digest;

#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Retarget a hand-tracking recording onto the robot and write the seed it makes.
    Retarget(RetargetArgs),
    /// Write the synthetic hand-tracking recording of a task's scripted seed.
    Fixture(FixtureArgs),
}

#[derive(Parser, Debug)]
pub struct RetargetArgs {
    /// The recording.
    file: PathBuf,
    #[arg(long)]
    task: Task,
    /// dexfly (`dexfly.hand-tracking/1` JSON, the service's `POST /seeds/hand-tracking` body)
    /// or vuer (Open-TeleVision's `HAND_MOVE` events, one JSON object per line).
    #[arg(long, default_value = "dexfly")]
    format: RecordingFormat,
    /// The scenario's object (default: the task's seed object).
    #[arg(long)]
    object: Option<String>,
    #[arg(long, default_value_t = 0)]
    env: u32,
    #[arg(long, default_value_t = 0)]
    pose: u32,
    /// An object prepared by `dexfly object add`, added to the catalog. Repeatable.
    #[arg(long = "object-file")]
    object_files: Vec<PathBuf>,
    /// α of the retargeting objective: robot hand size / the operator's.
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
    #[arg(long, default_value_t = 0)]
    sim_seed: u64,
    /// Write the seed even when its episode fails the task's success test.
    #[arg(long)]
    keep_failed: bool,
    #[arg(long)]
    out: PathBuf,
    #[arg(long)]
    json: bool,
}

#[derive(Parser, Debug)]
pub struct FixtureArgs {
    #[arg(long)]
    task: Task,
    /// Frames per second (a Quest streams hands at 60–90 Hz).
    #[arg(long, default_value_t = 60.0)]
    hz: f64,
    #[arg(long)]
    out: PathBuf,
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: Cmd) -> Result<()> {
    match cmd {
        Cmd::Retarget(a) => retarget(a),
        Cmd::Fixture(a) => fixture(a),
    }
}

fn retarget(a: RetargetArgs) -> Result<()> {
    if !(a.scale.is_finite() && (0.5..=2.0).contains(&a.scale)) {
        bail!(
            "--scale {} is outside 0.5–2 (robot hand size / human hand size)",
            a.scale
        );
    }
    let cat = crate::catalog()?
        .with_objects(crate::object::entries(&a.object_files)?)
        .context("adding the --object-file objects")?;
    let bytes = std::fs::read(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    let rec = dexfly_teleop::recording::parse(&bytes, a.format == RecordingFormat::Vuer)
        .with_context(|| format!("{} is refused", a.file.display()))?;
    let object = match &a.object {
        Some(o) => ObjectId::parse(o).map_err(|e| anyhow::anyhow!("--object: {e}"))?,
        None => cat.seed_object(a.task).id.clone(),
    };
    let scenario =
        dexfly_sim::tasks::scenario(&cat, a.task, &object, EnvId(a.env), PoseId(a.pose))?;
    let cfg = RetargetConfig {
        scale: a.scale,
        ..RetargetConfig::default()
    };
    let sha = hex::encode(sha2::Sha256::digest(&bytes));
    let t0 = Instant::now();
    let seed = seed_from_recording(
        &cat,
        &scenario,
        &rec,
        &cfg,
        a.sim_seed,
        SimConfig::default(),
        config_hash(&sha, &cfg),
    )?;
    let traj = &seed.trajectory;
    let success = traj.meta.success;
    let figures = json!({
        "task": a.task.as_str(),
        "object": object.as_str(),
        "env": a.env,
        "pose": a.pose,
        "success": success,
        "steps": traj.steps.len(),
        "subtasks": traj.meta.subtasks.iter().map(|s| json!({"arm": s.arm.as_str(), "name": s.name, "start": s.start, "end": s.end})).collect::<Vec<_>>(),
        "retarget": seed.stats,
        "recording_sha256": sha,
        "out": a.out.display().to_string(),
        "written": success || a.keep_failed,
        "wall_s": t0.elapsed().as_secs_f64(),
    });
    if !success && !a.keep_failed {
        crate::emit(a.json, &figures, String::new);
        bail!(
            "the retargeted {} did not pass its success test in {} steps; nothing written \
             (--keep-failed writes it anyway)",
            a.task,
            traj.steps.len()
        );
    }
    let written = dexfly_dataset::write_trajectory(&a.out, traj)
        .with_context(|| format!("writing {}", a.out.display()))?;
    crate::emit(a.json, &figures, || {
        format!(
            "teleop {} seed: {} steps, {}, {} solves (mean residual {:.1} mm), {} bytes -> {}",
            a.task,
            traj.steps.len(),
            if success {
                "success"
            } else {
                "FAILED its success test"
            },
            seed.stats.solves,
            seed.stats.mean_residual_m * 1000.0,
            written.size_bytes,
            a.out.display()
        )
    });
    Ok(())
}

fn fixture(a: FixtureArgs) -> Result<()> {
    if !(a.hz.is_finite() && (10.0..=240.0).contains(&a.hz)) {
        bail!("--hz {} is outside 10–240", a.hz);
    }
    let cat = crate::catalog()?;
    let object = cat.seed_object(a.task).id.clone();
    let scenario = dexfly_sim::tasks::scenario(&cat, a.task, &object, EnvId(0), PoseId(0))?;
    let rec = scripted_recording(&cat, &scenario, 0, SimConfig::default(), a.hz)?;
    let text = rec.to_json();
    std::fs::write(&a.out, &text).with_context(|| format!("writing {}", a.out.display()))?;
    crate::emit(
        a.json,
        &json!({"task": a.task.as_str(), "frames": rec.frames.len(), "duration_s": rec.duration_s(), "bytes": text.len(), "out": a.out.display().to_string()}),
        || {
            format!(
                "{} hand-tracking fixture: {} frames, {:.1} s, {} bytes -> {}",
                a.task,
                rec.frames.len(),
                rec.duration_s(),
                text.len(),
                a.out.display()
            )
        },
    );
    Ok(())
}
