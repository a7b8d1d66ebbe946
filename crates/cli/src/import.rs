//! `dexfly import`: a LeRobot v3.0 dataset or a robomimic HDF5 file (ours or another tool's) as
//! a dataset directory of MCAP trajectories, or one of its episodes as a seed file. The headers
//! are checked against the task's layout first; progress on stderr.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args as ClapArgs;
use dexfly_core::{EnvId, ObjectId, PoseId, Task};
use dexfly_export::ImportOptions;
use dexfly_formats::InspectOptions;
use dexfly_sim::world::SimConfig;
use serde_json::json;

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// A LeRobot v3.0 directory (meta/info.json), a robomimic .hdf5/.h5 file, or the directory
    /// `dexfly export --format hdf5` wrote its dataset.hdf5 to.
    #[arg(long)]
    input: PathBuf,
    /// The dataset directory to write (`trajectories/<id>.mcap`); must not exist yet (an empty
    /// directory is fine).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Import only this episode (0-based) as a seed file, with --seed-out (instead of --out).
    #[arg(long)]
    episode: Option<usize>,
    /// Where --episode's seed MCAP goes.
    #[arg(long)]
    seed_out: Option<PathBuf>,
    /// The task to check the dataset against (default: the one it records, else the one whose
    /// layout fits; lift and handover share a layout).
    #[arg(long)]
    task: Option<Task>,
    /// The object of episodes without dexfly metadata (default: the task's seed object).
    #[arg(long)]
    object: Option<String>,
    /// The environment of episodes without dexfly metadata.
    #[arg(long, default_value_t = 0)]
    env: u32,
    /// The spatial configuration of episodes without dexfly metadata.
    #[arg(long, default_value_t = 0)]
    pose: u32,
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let t0 = Instant::now();
    // Checked here, before any file is read: one of the two forms, whole.
    let (out, one) = match (&args.out, args.episode, &args.seed_out) {
        (Some(out), None, None) => (out, None),
        (None, Some(index), Some(seed_out)) => (seed_out, Some(index)),
        (None, None, None) => bail!("give --out DIR, or --episode N with --seed-out FILE.mcap"),
        (Some(_), _, _) => {
            bail!("--out imports every episode, --episode with --seed-out one: give one of them")
        }
        (None, _, _) => bail!("--episode N and --seed-out FILE.mcap go together"),
    };
    let input = &args.input;
    let inspected = dexfly_formats::inspect(input, &InspectOptions { task: args.task })
        .with_context(|| format!("importing {}", input.display()))?;
    let task = inspected.task;
    let options = options(&args, task)?;
    if !inspected.ignored.is_empty() {
        // The reasons are in --json's `ignored`.
        let names: Vec<&str> = inspected
            .ignored
            .iter()
            .map(|s| s.split_once(": ").map_or(s.as_str(), |(name, _)| name))
            .collect();
        eprintln!("not imported: {}", names.join(", "));
    }
    if let Some(index) = one {
        return seed(&args, &options, index, out, t0);
    }
    let bar = crate::bench::bar(inspected.episodes as u64, "importing episodes");
    let report = dexfly_export::import(input, out, &options, &|done, _| {
        bar.set_position(done as u64)
    })
    .with_context(|| format!("importing {}", input.display()))?;
    bar.finish_and_clear();
    let figures = json!({
        "format": report.format,
        "task": report.task.as_str(),
        "input": input.display().to_string(),
        "out": report.out.display().to_string(),
        "episodes": report.episodes,
        "frames": report.frames,
        "dexfly_meta": report.dexfly_meta,
        "files": report.files,
        "ignored": report.ignored,
        "wall_s": report.wall_s,
    });
    crate::emit(args.json, &figures, || {
        format!(
            "imported {} {} episodes, {} frames ({}{}) in {:.2} s -> {}",
            report.episodes,
            report.task,
            report.frames,
            report.format,
            if report.dexfly_meta {
                ", metadata restored"
            } else {
                ", defaults for the metadata"
            },
            report.wall_s,
            report.out.display()
        )
    });
    Ok(())
}

/// The defaults for episodes without our metadata, checked against the catalog.
fn options(args: &Args, task: Task) -> Result<ImportOptions> {
    let cat = crate::catalog()?;
    let object_id = match &args.object {
        Some(o) => {
            let id = ObjectId::parse(o)?;
            let spec = cat.object(&id)?;
            if !spec.tasks.contains(&task) {
                bail!("--object {id} is not one of the catalog's {task} objects");
            }
            id
        }
        None => cat.seed_object(task).id.clone(),
    };
    cat.env(EnvId(args.env))
        .with_context(|| format!("--env {}", args.env))?;
    cat.pose(task, PoseId(args.pose))
        .with_context(|| format!("--pose {}", args.pose))?;
    let sim = SimConfig::default();
    Ok(ImportOptions {
        task: Some(task),
        object_id: Some(object_id),
        env_id: EnvId(args.env),
        pose_id: PoseId(args.pose),
        control_hz: sim.control_hz,
        physics_hz: sim.physics_hz,
        ..ImportOptions::default()
    })
}

fn seed(args: &Args, options: &ImportOptions, index: usize, out: &Path, t0: Instant) -> Result<()> {
    let input = &args.input;
    let traj = dexfly_export::import_episode(input, index, options)
        .with_context(|| format!("importing episode {index} of {}", input.display()))?;
    let written = dexfly_dataset::write_trajectory(out, &traj)
        .with_context(|| format!("writing {}", out.display()))?;
    let figures = json!({
        "task": traj.meta.task.as_str(),
        "input": input.display().to_string(),
        "episode": index,
        "out": out.display().to_string(),
        "steps": traj.steps.len(),
        "success": traj.meta.success,
        "object": traj.meta.scenario.object_id.as_str(),
        "size_bytes": written.size_bytes,
        "sha256": written.sha256,
        "wall_s": t0.elapsed().as_secs_f64(),
    });
    crate::emit(args.json, &figures, || {
        format!(
            "imported episode {index} as a {} seed: {} steps, {}, {} bytes -> {}",
            traj.meta.task,
            traj.steps.len(),
            if traj.meta.success {
                "success"
            } else {
                "failure"
            },
            written.size_bytes,
            out.display()
        )
    });
    Ok(())
}
