//! `dexfly`: the offline front-end over the same library code the worker runs. With `--json` the
//! last stdout line is one JSON object with the command's figures; bad input exits non-zero with a
//! one-line reason.

mod augment;
mod bench;
mod export;
mod flywheel;
mod import;
mod object;
mod render;
mod tables;
mod teleop;
mod train;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use dexfly_core::{EnvId, ObjectId, PoseId, Task};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::{replay, replay_in};
use dexfly_sim::world::SimConfig;
use serde_json::json;

/// DexFlyWheel: one demo in, thousands of dexterous trajectories out
#[derive(Parser, Debug)]
#[command(name = "dexfly", version)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Record the scripted stand-in for a teleoperated seed demonstration.
    Seed {
        #[arg(long)]
        task: Task,
        #[arg(long)]
        out: PathBuf,
        /// Simulation seed recorded with the trajectory.
        #[arg(long, default_value_t = 0)]
        sim_seed: u64,
        #[arg(long)]
        json: bool,
    },
    /// Re-simulate a trajectory's actions in its recorded scenario and report success.
    Replay {
        file: PathBuf,
        /// Swap the object (the scenario otherwise stays as recorded).
        #[arg(long, conflicts_with = "all_objects")]
        object: Option<String>,
        /// Replay once per catalog object of the task and report which ones still succeed.
        #[arg(long)]
        all_objects: bool,
        #[arg(long)]
        env: Option<u32>,
        #[arg(long)]
        pose: Option<u32>,
        /// An object prepared by `dexfly object add`, added to the catalog: what a trajectory
        /// on it needs to replay. Repeatable.
        #[arg(long = "object-file")]
        object_files: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Names of every observation and action dimension of a task (what exports label columns with).
    Layout {
        #[arg(long)]
        task: Task,
    },
    /// A_EP: edit source demos into new environments, poses (and objects), keep the successes.
    Augment {
        #[command(flatten)]
        args: augment::Args,
    },
    /// Train the base (diffusion) and residual (SAC) policies, or evaluate them by rollouts.
    Train {
        #[command(subcommand)]
        cmd: train::TrainCmd,
    },
    /// Export a dataset directory as LeRobot v3.0 or robomimic HDF5.
    Export {
        #[command(flatten)]
        args: export::Args,
    },
    /// Import a LeRobot v3.0 dataset or a robomimic HDF5 file as a dataset directory of
    /// trajectories (or one episode as a seed), checked against the task's layout first.
    Import {
        #[command(flatten)]
        args: import::Args,
    },
    /// The flywheel: warm-up, iterations (base, residual, rollouts, A_EP), evaluation, report.
    Flywheel {
        #[command(flatten)]
        args: flywheel::FlywheelArgs,
    },
    /// Re-evaluate a run's policies on T_OEP or T_O(N), mean ± std over runs.
    Eval {
        #[command(flatten)]
        args: flywheel::EvalArgs,
    },
    /// A baseline or ablation run (same base config, same T_OEP).
    Baseline {
        #[command(flatten)]
        args: flywheel::BaselineArgs,
    },
    /// The paper's Tables 1–4 from run directories, ours beside the paper's (Markdown + JSON).
    Tables {
        #[command(flatten)]
        args: tables::Args,
    },
    /// One camera frame (RGB PNG, optional depth) of a recorded trajectory at a step, or the
    /// trajectory with every step's camera frames embedded (`--out X.mcap`).
    Render {
        #[command(flatten)]
        args: render::Args,
    },
    /// Your own objects: `add` checks a mesh (OBJ, STL, PLY, GLB), decomposes it into convex hulls,
    /// drop-tests it and writes its catalog entry.
    Object {
        #[command(subcommand)]
        cmd: object::Cmd,
    },
    /// Seeds from hand tracking: `retarget` a recording (WebXR joints as JSON, or a Vuer log)
    /// onto the robot into a seed MCAP; `fixture` writes a synthetic recording to try it with.
    Teleop {
        #[command(subcommand)]
        cmd: teleop::Cmd,
    },
    /// Benchmarks (wall-clock figures; not tests).
    Bench {
        #[arg(value_enum)]
        what: bench::What,
        /// Time another simulator beside rapier on the same model (with `sim`).
        #[arg(long, value_enum)]
        against: Option<bench::Against>,
        #[arg(long)]
        json: bool,
    },
    /// The world of a task's seed scenario as MJCF (MuJoCo's model format), written from the
    /// rapier world itself: what `dexfly bench sim --against mujoco` times.
    Mjcf {
        #[arg(long)]
        task: Task,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Help and version print as clap does; a bad argument is one line with the reason
        // (e.g. the accepted names of a vocabulary), not clap's usage block.
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            let text = e.render().to_string();
            let reason: Vec<&str> = text
                .lines()
                .map(str::trim)
                .take_while(|l| !l.is_empty() && !l.starts_with("Usage:"))
                .collect();
            eprintln!("{}", reason.join(" "));
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

pub(crate) fn catalog() -> Result<Catalog> {
    Catalog::bundled().context("loading the bundled object and environment catalogs")
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Seed {
            task,
            out,
            sim_seed,
            json,
        } => {
            let cat = catalog()?;
            let t0 = Instant::now();
            let traj = dexfly_sim::seed::record_seed(&cat, task, sim_seed, SimConfig::default())?;
            if !traj.meta.success {
                bail!("the scripted {task} seed failed in simulation; nothing written");
            }
            let written = dexfly_dataset::write_trajectory(&out, &traj)
                .with_context(|| format!("writing {}", out.display()))?;
            let figures = json!({
                "task": task.as_str(),
                "out": out.display().to_string(),
                "success": traj.meta.success,
                "steps": traj.steps.len(),
                "size_bytes": written.size_bytes,
                "sha256": written.sha256,
                "wall_s": t0.elapsed().as_secs_f64(),
            });
            emit(json, &figures, || {
                format!(
                    "recorded {task} seed: {} steps, success, {} bytes -> {}",
                    traj.steps.len(),
                    written.size_bytes,
                    out.display()
                )
            });
            Ok(())
        }
        Cmd::Replay {
            file,
            object,
            all_objects,
            env,
            pose,
            object_files,
            json,
        } => cmd_replay(&file, object, all_objects, env, pose, &object_files, json),
        Cmd::Augment { args } => augment::run(args),
        Cmd::Train { cmd } => train::run(cmd),
        Cmd::Flywheel { args } => flywheel::flywheel(args),
        Cmd::Eval { args } => flywheel::eval(args),
        Cmd::Baseline { args } => flywheel::baseline(args),
        Cmd::Export { args } => export::run(args),
        Cmd::Import { args } => import::run(args),
        Cmd::Tables { args } => tables::run(args),
        Cmd::Render { args } => render::run(args),
        Cmd::Object { cmd } => object::run(cmd),
        Cmd::Teleop { cmd } => teleop::run(cmd),
        Cmd::Bench {
            what,
            against,
            json,
        } => bench::run(what, against, json),
        Cmd::Mjcf { task, out, json } => {
            let cat = catalog()?;
            let seed = dexfly_sim::seed::record_seed(&cat, task, 0, SimConfig::default())?;
            let world = dexfly_sim::world::SimWorld::new(
                &cat,
                &seed.meta.scenario,
                seed.meta.sim_seed,
                SimConfig::default(),
            )?;
            let scene = dexfly_sim::mjcf::to_mjcf(&world)?;
            std::fs::write(&out, &scene.xml)
                .with_context(|| format!("writing {}", out.display()))?;
            let figures = json!({
                "task": task.as_str(),
                "out": out.display().to_string(),
                "hinges": scene.hinges,
                "actuators": scene.actuators,
                "free_bodies": scene.free_bodies,
                "geoms": scene.geoms,
                "qpos0": scene.qpos0,
            });
            emit(json, &figures, || {
                format!(
                    "{task}: {} hinges, {} actuators, {} free bodies, {} geoms -> {}",
                    scene.hinges,
                    scene.actuators.len(),
                    scene.free_bodies,
                    scene.geoms,
                    out.display()
                )
            });
            Ok(())
        }
        Cmd::Layout { task } => {
            let l = dexfly_core::Layout::of(task);
            println!(
                "{}",
                json!({
                    "task": task.as_str(),
                    "robot": task.robot().as_str(),
                    "obs_dim": l.obs_dim(),
                    "action_dim": l.action_dim(),
                    "obs_names": l.obs_names(),
                    "action_names": l.action_names(),
                })
            );
            Ok(())
        }
    }
}

fn cmd_replay(
    file: &Path,
    object: Option<String>,
    all_objects: bool,
    env: Option<u32>,
    pose: Option<u32>,
    object_files: &[PathBuf],
    json: bool,
) -> Result<()> {
    let cat = catalog()?
        .with_objects(object::entries(object_files)?)
        .context("adding the --object-file objects")?;
    let traj = dexfly_dataset::read_trajectory(file)
        .with_context(|| format!("reading {}", file.display()))?;
    let task = traj.meta.task;
    let rec = &traj.meta.scenario;
    if let (Err(_), Some(s)) = (cat.object(&rec.object_id), &traj.meta.object_source) {
        bail!(
            "{} is on the uploaded object {} (version {}, mesh sha256 {}): give its catalog entry with --object-file (`dexfly object add` writes it; the service keeps it at objects/<id>/v<version>/prepared.json)",
            file.display(),
            rec.object_id,
            s.version,
            &s.mesh_sha256[..s.mesh_sha256.len().min(12)]
        );
    }
    let scenario_for = |obj: &ObjectId| {
        dexfly_sim::tasks::scenario(
            &cat,
            task,
            obj,
            env.map(EnvId).unwrap_or(rec.env_id),
            pose.map(PoseId).unwrap_or(rec.pose_id),
        )
    };
    let cfg = SimConfig::default();
    if all_objects {
        let objects: Vec<ObjectId> = cat.objects_for(task).iter().map(|o| o.id.clone()).collect();
        let bar = bench::bar(objects.len() as u64, "replaying per object");
        let mut rows = Vec::new();
        for obj in &objects {
            let sc = scenario_for(obj)?;
            let r = replay_in(&cat, &sc, traj.meta.sim_seed, &traj, cfg)?;
            let category = cat.object(obj).map(|o| o.category.as_str()).unwrap_or("");
            rows.push(json!({"object": obj.as_str(), "category": category, "success": r.success}));
            bar.inc(1);
        }
        bar.finish_and_clear();
        let ok = rows.iter().filter(|r| r["success"] == true).count();
        if !json {
            println!("{:<24} {:<12} success", "object", "category");
            for r in &rows {
                println!(
                    "{:<24} {:<12} {}",
                    r["object"].as_str().unwrap_or(""),
                    r["category"].as_str().unwrap_or(""),
                    r["success"]
                );
            }
        }
        let figures = json!({
            "task": task.as_str(),
            "objects": rows.len(),
            "successes": ok,
            "success_rate": ok as f64 / rows.len().max(1) as f64,
            "per_object": rows,
        });
        emit(json, &figures, || {
            format!(
                "{ok}/{} objects still succeed with the unchanged seed",
                objects.len()
            )
        });
        return Ok(());
    }
    let t0 = Instant::now();
    let report = if object.is_some() || env.is_some() || pose.is_some() {
        let obj = match object {
            Some(o) => ObjectId::parse(&o)?,
            None => rec.object_id.clone(),
        };
        replay_in(&cat, &scenario_for(&obj)?, traj.meta.sim_seed, &traj, cfg)?
    } else {
        replay(&cat, &traj, cfg)?
    };
    let figures = json!({
        "task": task.as_str(),
        "success": report.success,
        "recorded_success": traj.meta.success,
        "steps": report.steps,
        "recorded_steps": report.recorded_steps,
        "wall_s": t0.elapsed().as_secs_f64(),
    });
    emit(json, &figures, || {
        format!(
            "replay of {}: {} after {} of {} steps",
            file.display(),
            if report.success { "success" } else { "failure" },
            report.steps,
            report.recorded_steps
        )
    });
    Ok(())
}

/// Print the human line, or with `--json` the figures as the last stdout line.
pub(crate) fn emit(json: bool, figures: &serde_json::Value, human: impl FnOnce() -> String) {
    if json {
        println!("{figures}");
    } else {
        println!("{}", human());
    }
}
