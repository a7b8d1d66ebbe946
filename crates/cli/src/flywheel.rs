//! `dexfly flywheel`, `dexfly eval` and `dexfly baseline`: the pipeline of dexfly-flywheel from
//! the command line, with one progress bar per stage on stderr and the per-iteration figures as
//! the last stdout line under `--json`. A killed run resumes from its last finished stage when the
//! same command is run again.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use dexfly_core::Task;
use dexfly_flywheel::{
    AepObjects, FlywheelConfig, Hooks, Preset, Progress, RunKind, RunReport, SetId,
};
use dexfly_spec::{Ablation, BaselineKind};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

/// A name as the spec writes it, with `-` accepted for `_` (`--kind no-residual`).
fn snake<T: std::str::FromStr>(s: &str) -> Result<T, T::Err> {
    s.replace('-', "_").parse()
}

#[derive(Debug, Args)]
pub struct FlywheelArgs {
    #[arg(long)]
    task: Task,
    /// The seed demonstration (MCAP), e.g. assets/seeds/grasp.mcap or `dexfly seed`'s output.
    #[arg(long)]
    seed: PathBuf,
    /// smoke (seconds, tests), quick (2 iterations, about a quarter of an hour) or paper.
    #[arg(long, default_value_t = Preset::Paper)]
    preset: Preset,
    /// Iterations (default: the preset's; the curriculum keeps growing past its schedule).
    #[arg(long)]
    iterations: Option<usize>,
    /// Run directory; an existing one with the same config resumes.
    #[arg(long)]
    out: PathBuf,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    run_seed: u64,
    /// Run an ablation of the loop instead (no-residual, no-aep, no-both).
    #[arg(long, hide = true, value_parser = snake::<Ablation>)]
    kind: Option<Ablation>,
    /// Objects the A_EP of D_i+1 edits onto: `collected` (default, the paper's loop: only
    /// objects the data holds, so new ones enter through successful rollouts alone) or
    /// `introduced` (also every object introduced so far that the rollouts missed, by replaying
    /// other objects' demos onto it).
    #[arg(long)]
    aep_objects: Option<AepObjects>,
    /// Keep the trajectories of failed A_EP attempts and rollouts (`.failed/` in their
    /// folders) for replaying failures; the reasons are recorded either way.
    #[arg(long)]
    keep_failed: bool,
    /// Seed of the final T_OEP, the headline test set (default: the preset's per task; it must
    /// differ from the development set's). Both sets are held out of every training stage.
    #[arg(long)]
    oep_seed: Option<u64>,
    /// An object prepared by `dexfly object add` (its `<id>.json`) to introduce: T_O(1)
    /// begins with it, so iteration 1's policy is tested on it, its rollouts collect it (with
    /// `--aep-objects introduced`, D_2's A_EP also edits onto it) and T_OEP draws from it.
    /// Repeat for several, in order.
    #[arg(long = "object-file")]
    object_files: Vec<PathBuf>,
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A run directory (`dexfly flywheel --out`).
    #[arg(long)]
    run: PathBuf,
    /// `oep` or `o:N`.
    #[arg(long)]
    set: SetId,
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Whose policies (default: the set's iteration for o:N, the last for oep).
    #[arg(long)]
    iteration: Option<usize>,
    /// Worlds played in lockstep (default: the run's); changes no result, only the wall time.
    #[arg(long)]
    batch: Option<usize>,
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct BaselineArgs {
    /// human_demo_default, human_demo_enhanced, replay_only_default, replay_only_enhanced,
    /// no_residual, no_aep or no_both.
    #[arg(long, value_parser = snake::<BaselineKind>)]
    kind: BaselineKind,
    #[arg(long)]
    task: Task,
    /// Put it under a flywheel run's `baselines/<kind>` to have the run's report compare it.
    #[arg(long)]
    out: PathBuf,
    /// smoke (seconds, tests), quick (2 iterations, about a quarter of an hour) or paper.
    #[arg(long, default_value_t = Preset::Paper)]
    preset: Preset,
    /// Seed demonstration (default: the bundled seed of the task).
    #[arg(long)]
    seed: Option<PathBuf>,
    #[arg(long)]
    iterations: Option<usize>,
    /// Seed of the final T_OEP: give the flywheel run's, so both are scored on the same set.
    #[arg(long)]
    oep_seed: Option<u64>,
    /// Objects prepared by `dexfly object add` to introduce, as `dexfly flywheel
    /// --object-file` does: give the flywheel run's.
    #[arg(long = "object-file")]
    object_files: Vec<PathBuf>,
    #[arg(long)]
    json: bool,
}

/// One bar per (stage, iteration), replaced when the stage changes.
struct Bars {
    current: Mutex<Option<(String, ProgressBar)>>,
}

impl Bars {
    fn new() -> Self {
        Bars {
            current: Mutex::new(None),
        }
    }

    fn update(&self, p: &Progress) {
        let key = if p.iteration > 0 {
            format!("iter {} {}", p.iteration, p.stage)
        } else {
            p.stage.to_string()
        };
        let Ok(mut cur) = self.current.lock() else {
            return;
        };
        if cur.as_ref().is_none_or(|(k, _)| *k != key) {
            if let Some((_, b)) = cur.take() {
                b.finish();
            }
            if p.skipped {
                eprintln!("{key}: done earlier, skipped");
                return;
            }
            let b = ProgressBar::new(p.total.max(1));
            b.set_style(
                ProgressStyle::with_template(
                    "{prefix:>22} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            b.set_prefix(key.clone());
            *cur = Some((key, b));
        }
        if let Some((_, b)) = cur.as_ref() {
            b.set_length(p.total.max(1));
            b.set_position(p.done.min(p.total));
        }
    }

    fn finish(&self) {
        if let Ok(mut cur) = self.current.lock()
            && let Some((_, b)) = cur.take()
        {
            b.finish();
        }
    }
}

/// The `--json` figures of a run: the report's own figures plus where it is and the wall time.
/// Runs `f` with progress bars and no cancellation check: there is no signal-handling crate, so
/// a kill is the cancellation and the stage markers make the next invocation resume. (The
/// service worker passes a real cancellation check.)
fn with_bars<T>(f: impl FnOnce(&Hooks) -> Result<T>) -> Result<T> {
    let bars = Bars::new();
    let progress = |p: &Progress| bars.update(p);
    let hooks = Hooks {
        progress: &progress,
        cancel: &|| false,
    };
    let out = f(&hooks)?;
    bars.finish();
    Ok(out)
}

fn figures(rep: &RunReport, out: &Path, wall_s: f64) -> serde_json::Value {
    let mut f = rep.figures();
    f["out"] = json!(out.display().to_string());
    f["report"] = json!(out.join("report.json").display().to_string());
    f["wall_s"] = json!(wall_s);
    f
}

fn table(rep: &RunReport) -> String {
    let pm = |m: Option<f64>, s: Option<f64>| match (m, s) {
        (Some(m), Some(s)) => format!("{:5.1}±{:4.1}%", 100.0 * m, 100.0 * s),
        _ => "      —     ".into(),
    };
    let mut t = format!(
        "{} {} ({}), final T_OEP seed {}, development T_OEP seed {}:\n iter    O    E    P  configs  traj   T_O base      T_O combined  T_OEP         T_OEP 95% CI   T_OEP dev     gen SR\n",
        rep.kind, rep.task, rep.preset, rep.oep_seed, rep.oep_dev_seed
    );
    for i in &rep.iterations {
        t.push_str(&format!(
            " {:>4} {:>4} {:>4} {:>4} {:>8} {:>5}   {}  {}  {}  {:<13}  {}  {}\n",
            i.iteration,
            i.o,
            i.e,
            i.p,
            i.configs,
            i.trajectories,
            pm(i.sr_to_base, i.sr_to_base_std),
            pm(i.sr_to_combined, i.sr_to_combined_std),
            pm(i.sr_oep_mean, i.sr_oep_std),
            i.sr_oep_ci95.map_or("—".into(), |c| format!(
                "[{:.1}, {:.1}]%",
                100.0 * c.lo,
                100.0 * c.hi
            )),
            pm(i.sr_oep_dev_mean, i.sr_oep_dev_std),
            i.gen_success_rate
                .map_or("—".into(), |g| format!("{:.1}%", 100.0 * g)),
        ));
    }
    for n in &rep.schedule_notes {
        t.push_str(&format!(" schedule: {n}\n"));
    }
    t
}

fn run_kind(cfg: FlywheelConfig, seed: &Path, out: &Path, json: bool) -> Result<()> {
    // Physics runs on scoped threads beside torch: one torch thread.
    dexfly_policy::set_torch_threads(1);
    let t0 = Instant::now();
    let cat = Arc::new(crate::catalog()?);
    let rep = with_bars(|hooks| {
        dexfly_flywheel::run(cat, &cfg, seed, out, hooks)
            .with_context(|| format!("{} run in {}", cfg.kind, out.display()))
    })?;
    let wall = t0.elapsed().as_secs_f64();
    if !json {
        print!("{}", table(&rep));
    }
    crate::emit(json, &figures(&rep, out, wall), || {
        format!(
            "report: {} and {} ({wall:.0} s)",
            out.join("report.json").display(),
            out.join("report.html").display()
        )
    });
    Ok(())
}

pub fn flywheel(a: FlywheelArgs) -> Result<()> {
    if !a.seed.is_file() {
        bail!("seed file {} does not exist", a.seed.display());
    }
    let kind = a.kind.map_or(RunKind::Flywheel, RunKind::from);
    let mut cfg = FlywheelConfig::preset(a.task, kind, a.preset);
    if let Some(n) = a.iterations {
        if n == 0 {
            bail!("--iterations must be at least 1");
        }
        cfg.iterations = n;
    }
    if let Some(o) = a.aep_objects {
        cfg.aep_objects = o;
    }
    if let Some(s) = a.oep_seed {
        cfg.oep_seed = s;
    }
    cfg.augment.keep_failed = a.keep_failed;
    cfg.seed = a.run_seed;
    cfg.introduce = crate::object::entries(&a.object_files)?;
    run_kind(cfg, &a.seed, &a.out, a.json)
}

pub fn baseline(a: BaselineArgs) -> Result<()> {
    let mut cfg = FlywheelConfig::preset(a.task, a.kind.into(), a.preset);
    if let Some(n) = a.iterations {
        if n == 0 {
            bail!("--iterations must be at least 1");
        }
        cfg.iterations = n;
    }
    if let Some(s) = a.oep_seed {
        cfg.oep_seed = s;
    }
    cfg.introduce = crate::object::entries(&a.object_files)?;
    let seed = match a.seed {
        Some(s) => {
            if !s.is_file() {
                bail!("seed file {} does not exist", s.display());
            }
            s
        }
        None => {
            // The scripted seed, recorded next to the run.
            let cat = crate::catalog()?;
            let traj = dexfly_sim::seed::record_seed(
                &cat,
                a.task,
                0,
                dexfly_sim::world::SimConfig::default(),
            )?;
            std::fs::create_dir_all(&a.out)
                .with_context(|| format!("creating {}", a.out.display()))?;
            let p = a.out.join("seed-source.mcap");
            dexfly_dataset::write_trajectory(&p, &traj)
                .with_context(|| format!("writing {}", p.display()))?;
            p
        }
    };
    run_kind(cfg, &seed, &a.out, a.json)
}

pub fn eval(a: EvalArgs) -> Result<()> {
    dexfly_policy::set_torch_threads(1);
    let t0 = Instant::now();
    let set = a.set;
    if a.runs == 0 {
        bail!("--runs must be at least 1");
    }
    if !a.run.join("run.json").is_file() {
        bail!("{} is not a run directory (no run.json)", a.run.display());
    }
    let cat = Arc::new(crate::catalog()?);
    let (i, base, combined) = with_bars(|hooks| {
        Ok(dexfly_flywheel::reevaluate(
            cat,
            &a.run,
            set,
            a.runs,
            a.iteration,
            a.batch,
            hooks,
        )?)
    })?;
    let mut figures = dexfly_flywheel::eval_figures(set, i, &base, combined.as_ref());
    figures["run"] = json!(a.run.display().to_string());
    figures["wall_s"] = json!(t0.elapsed().as_secs_f64());
    crate::emit(a.json, &figures, || {
        let c = combined.as_ref().map_or(String::new(), |c| {
            format!(
                ", base + residual {:.1}% ± {:.1}%",
                100.0 * c.sr.mean,
                100.0 * c.sr.std
            )
        });
        let ci = base.ci95.map_or(String::new(), |ci| {
            format!(" [95 % CI {:.1}, {:.1}]", 100.0 * ci.lo, 100.0 * ci.hi)
        });
        format!(
            "{} with iteration {i}'s policies over {} runs: base {:.1}% ± {:.1}%{ci}{c}",
            set.name(),
            base.runs,
            100.0 * base.sr.mean,
            100.0 * base.sr.std
        )
    });
    Ok(())
}
