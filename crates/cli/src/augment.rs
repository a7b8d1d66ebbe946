//! `dexfly augment`: A_EP from the command line. Reads the source demos, resolves the scenario
//! space from the flags (default: the seed object, all environments, the first 10 poses), runs the
//! augmentor with a progress bar on stderr and prints the figures.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args as ClapArgs;
use dexfly_augment::{AugmentConfig, AugmentOverrides, Augmentor, SourceDemo};
use dexfly_core::Task;
use dexfly_spec::{Preset, SourceSelect};
use serde_json::json;

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// grasp, pour, lift or handover.
    #[arg(long)]
    task: Task,
    /// Source demo(s) (MCAP) of the task.
    #[arg(long, num_args = 1.., required = true)]
    source: Vec<PathBuf>,
    /// Scenarios to sample from objects × envs × poses (default: the preset's).
    #[arg(long)]
    scenarios: Option<usize>,
    /// Output directory (trajectories/, attempts.jsonl, manifest.json); must not hold a finished run.
    #[arg(long)]
    out: PathBuf,
    /// Objects, comma separated (default: the first source's object).
    #[arg(long, value_delimiter = ',', conflicts_with = "new_objects")]
    objects: Vec<String>,
    /// An object prepared by `dexfly object add` (its `<id>.json`), added to the catalog so
    /// `--objects` can name its id. Repeatable.
    #[arg(long = "object-file")]
    object_files: Vec<PathBuf>,
    /// The K objects most similar to the first source's object, excluding it.
    #[arg(long)]
    new_objects: Option<usize>,
    /// Use the first K environments (default: all).
    #[arg(long)]
    envs: Option<usize>,
    /// Use the first K poses, near → far (default: 10).
    #[arg(long)]
    poses: Option<usize>,
    /// smoke (2 scenarios, 2 tries, 1 success each) or paper (the paper's finite mode: 10
    /// tries, 4 successes per scenario).
    #[arg(long, default_value_t = Preset::Paper)]
    preset: Preset,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: available parallelism).
    #[arg(long)]
    threads: Option<usize>,
    /// Override the preset's tries per scenario.
    #[arg(long)]
    max_tries: Option<u32>,
    /// Override the preset's successes per scenario.
    #[arg(long)]
    successes_per_scenario: Option<u32>,
    /// Downsample the kept trajectories to this many.
    #[arg(long)]
    target: Option<usize>,
    /// Blend steps at the start of each object/target segment.
    #[arg(long)]
    blend_steps: Option<u32>,
    /// Steps the last action is held after the source's actions end.
    #[arg(long)]
    hold_steps: Option<u32>,
    /// Action noise: position σ (m) per axis (default: the preset's).
    #[arg(long)]
    noise_pos_m: Option<f32>,
    /// Action noise: rotation σ (rad) per axis.
    #[arg(long)]
    noise_rot_rad: Option<f32>,
    /// Object pose jitter: uniform ± x/y (m), per attempt (default: the preset's).
    #[arg(long)]
    jitter_xy_m: Option<f32>,
    /// Object pose jitter: uniform ± yaw (rad), per attempt.
    #[arg(long)]
    jitter_yaw_rad: Option<f32>,
    /// How an attempt picks among several sources.
    #[arg(long, default_value_t = SourceSelect::Nearest)]
    select: SourceSelect,
    /// Flywheel iteration stamped on the trajectories.
    #[arg(long, default_value_t = 1)]
    iteration: u32,
    /// Write each failed attempt's trajectory to `.failed/` in the output (for replaying
    /// failures; without it `attempts.jsonl` still records each failure's reason).
    #[arg(long)]
    keep_failed: bool,
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let cat = crate::catalog()?
        .with_objects(crate::object::entries(&args.object_files)?)
        .context("adding the --object-file objects")?;
    let sources = args
        .source
        .iter()
        .map(|p| {
            let s = SourceDemo::from_file(p).with_context(|| format!("reading {}", p.display()))?;
            if s.task() != args.task {
                bail!("{} is a {} demo, not {}", p.display(), s.task(), args.task);
            }
            Ok(s)
        })
        .collect::<Result<Vec<_>>>()?;
    let seed_object = sources[0].scenario().object_id.clone();
    let preset = AugmentConfig::preset(args.preset);
    let ov = AugmentOverrides {
        seed: Some(args.seed),
        scenarios: args.scenarios,
        objects: (!args.objects.is_empty()).then(|| args.objects.clone()),
        new_objects: args.new_objects,
        envs: args.envs,
        poses: args.poses,
        threads: args.threads,
        max_tries: args.max_tries,
        successes_per_scenario: args.successes_per_scenario,
        target: args.target,
        blend_steps: args.blend_steps,
        hold_steps: args.hold_steps,
        noise_pos_m: args.noise_pos_m,
        noise_rot_rad: args.noise_rot_rad,
        jitter_xy_m: args.jitter_xy_m,
        jitter_yaw_rad: args.jitter_yaw_rad,
        select: Some(args.select),
        iteration: Some(args.iteration),
        keep_failed: Some(args.keep_failed),
    };
    let cfg = preset.with_overrides(&ov, &cat, args.task, &seed_object)?;

    let aug = Augmentor::new(&cat, args.task, sources, cfg)?;
    for w in &aug.sampling().warnings {
        eprintln!("warning: {w}");
    }
    let bar = crate::bench::bar(aug.scenarios().len() as u64, "augmenting scenarios");
    let report = aug.run(&args.out, &|p| {
        // A top-up (with --target) adds scenarios as it goes.
        bar.set_length(p.scenarios_total as u64);
        bar.set_position(p.scenarios_done as u64);
    })?;
    bar.finish_and_clear();

    // The report's figures (less `coverage_complete`, which the sampling warnings already say)
    // and where the run went.
    let mut figures = serde_json::to_value(&report)?;
    if let Some(o) = figures.as_object_mut() {
        o.remove("coverage_complete");
        o.insert("out".into(), json!(args.out.display().to_string()));
    }
    if !args.json {
        println!("{:<24} {:<10} attempts successes", "object", "category");
        for o in &report.per_object {
            println!(
                "{:<24} {:<10} {:>8} {:>9}",
                o.object.as_str(),
                o.category,
                o.attempts,
                o.successes
            );
        }
        for w in &report.warnings {
            eprintln!("note: {w}");
        }
    }
    crate::emit(args.json, &figures, || {
        format!(
            "{}: {}{} -> {}",
            report.task,
            report.summary(),
            report
                .seconds_per_success
                .map(|s| format!(", {s:.2} s per success"))
                .unwrap_or_default(),
            args.out.display(),
        )
    });
    Ok(())
}
