//! `dexfly train base|residual|eval`: one flywheel iteration's learning stages from the command
//! line — the diffusion base on `D_i`, the SAC residual on the frozen base over new objects, and
//! rollout evaluation — with checkpoints under `OUT/ckpt` so a killed run continues.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Subcommand, ValueEnum};
use dexfly_core::{EnvId, Layout, ObjectId, PoseId, Task};
use dexfly_flywheel::{RolloutConfig, SimEnv, find_trajectories, load_demonstrations, rollout};
use dexfly_policy::{
    BaseConfig, BaseDataset, BasePolicy, Environment, ResidualConfig, ResidualPolicy,
    train_residual,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

#[derive(Subcommand, Debug)]
pub enum TrainCmd {
    /// Train the diffusion base policy by imitation on every successful trajectory under DATASET.
    Base {
        #[arg(long)]
        dataset: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_enum, default_value_t = Preset::Paper)]
        preset: Preset,
        /// Use only this task's trajectories (needed when DATASET mixes tasks).
        #[arg(long)]
        task: Option<Task>,
        /// Override the preset's number of gradient steps.
        #[arg(long)]
        steps: Option<usize>,
        /// Continue the checkpoint in OUT/ckpt.
        #[arg(long)]
        resume: bool,
        #[arg(long, env = "DEXFLY_TORCH_THREADS", default_value_t = 1)]
        torch_threads: usize,
        #[arg(long)]
        json: bool,
    },
    /// Train the SAC residual on top of a frozen base, on OBJECTS in environment 0, pose 0.
    Residual {
        /// A base model directory (`dexfly train base`'s OUT/model).
        #[arg(long)]
        base: PathBuf,
        #[arg(long)]
        task: Task,
        /// Comma-separated object ids.
        #[arg(long, value_delimiter = ',', required = true)]
        objects: Vec<String>,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_enum, default_value_t = Preset::Paper)]
        preset: Preset,
        /// Parallel simulated environments stepped in lockstep.
        #[arg(long, default_value_t = 1)]
        envs: usize,
        /// Override the preset's number of environment transitions.
        #[arg(long)]
        steps: Option<u64>,
        /// Cut episodes after this many control steps (default: the task's horizon; smoke: 150).
        #[arg(long)]
        max_steps: Option<u32>,
        #[arg(long)]
        resume: bool,
        #[arg(long)]
        json: bool,
    },
    /// Success rate of a base (and base + residual) by rollouts on OBJECTS in environment 0, pose 0.
    Eval {
        #[arg(long)]
        base: PathBuf,
        #[arg(long)]
        residual: Option<PathBuf>,
        #[arg(long)]
        task: Task,
        #[arg(long, value_delimiter = ',', required = true)]
        objects: Vec<String>,
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        #[arg(long)]
        max_steps: Option<u32>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Environment id of the evaluation scenario (a training config's, to test the base on
        /// its own data).
        #[arg(long, default_value_t = 0)]
        env: u32,
        /// Pose id of the evaluation scenario.
        #[arg(long, default_value_t = 0)]
        pose: u32,
        #[arg(long)]
        json: bool,
    },
}

/// Run sizes: `smoke` finishes in seconds; `paper` is the appendix's settings with the CPU-sized
/// run lengths documented in crates/policy/README.md; `paper-gpu` the full network and lengths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    Smoke,
    Paper,
    PaperGpu,
}

impl Preset {
    fn base(self) -> BaseConfig {
        match self {
            Preset::Smoke => BaseConfig::smoke(),
            Preset::Paper => BaseConfig::paper(),
            Preset::PaperGpu => BaseConfig::paper_gpu(),
        }
    }

    fn residual(self) -> ResidualConfig {
        match self {
            // The smoke preset's 40 evaluation episodes at up to 150 steps each, twice (base and
            // combined), would dominate a seconds-long run.
            Preset::Smoke => ResidualConfig {
                eval_episodes: 4,
                ..ResidualConfig::smoke()
            },
            Preset::Paper => ResidualConfig::paper(),
            Preset::PaperGpu => ResidualConfig::paper_gpu(),
        }
    }

    fn max_steps(self, task: Task) -> u32 {
        match self {
            Preset::Smoke => 150.min(task.max_steps()),
            _ => task.max_steps(),
        }
    }
}

pub fn run(cmd: TrainCmd) -> Result<()> {
    match cmd {
        TrainCmd::Base {
            dataset,
            out,
            preset,
            task,
            steps,
            resume,
            torch_threads,
            json,
        } => {
            dexfly_policy::set_torch_threads(torch_threads);
            let mut cfg = preset.base();
            if let Some(s) = steps {
                cfg.steps = s;
            }
            train_base(&dataset, &out, &cfg, task, resume, json)
        }
        TrainCmd::Residual {
            base,
            task,
            objects,
            out,
            preset,
            envs,
            steps,
            max_steps,
            resume,
            json,
        } => {
            // Physics runs on scoped threads beside torch: one torch thread (OpenMP spin-wait).
            dexfly_policy::set_torch_threads(1);
            let mut cfg = preset.residual();
            if let Some(s) = steps {
                cfg.total_steps = s;
            }
            let max_steps = max_steps.unwrap_or_else(|| preset.max_steps(task));
            let opts = ResidualOpts {
                task,
                objects: &objects,
                envs,
                max_steps,
                resume,
            };
            train_residual_cmd(&base, &out, &cfg, &opts, json)
        }
        TrainCmd::Eval {
            base,
            residual,
            task,
            objects,
            episodes,
            max_steps,
            seed,
            env,
            pose,
            json,
        } => {
            dexfly_policy::set_torch_threads(1);
            let max_steps = max_steps.unwrap_or(task.max_steps());
            eval(
                &base,
                residual.as_deref(),
                task,
                &objects,
                episodes,
                max_steps,
                seed,
                (EnvId(env), PoseId(pose)),
                json,
            )
        }
    }
}

fn progress_bar(len: u64, msg: &'static str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    b.set_prefix(msg);
    b
}

/// Refuses to mix a fresh run with an old checkpoint: `fit_resumable`/`train_residual` would
/// silently continue it.
fn check_checkpoint(ckpt: &Path, resume: bool) -> Result<()> {
    let has = ckpt.join("LATEST").exists();
    if has && !resume {
        bail!(
            "{} holds a checkpoint: pass --resume to continue it, or choose another --out",
            ckpt.display()
        );
    }
    if resume && !has {
        bail!("--resume: no checkpoint in {}", ckpt.display());
    }
    Ok(())
}

fn train_base(
    dataset: &Path,
    out: &Path,
    cfg: &BaseConfig,
    task: Option<Task>,
    resume: bool,
    json: bool,
) -> Result<()> {
    let t0 = Instant::now();
    if !dataset.is_dir() {
        bail!("dataset {} is not a directory", dataset.display());
    }
    let files = find_trajectories(dataset)?;
    if files.is_empty() {
        bail!("no .mcap trajectories under {}", dataset.display());
    }
    let demos = load_demonstrations(&files, task)?;
    let samples = demos.samples();
    let episodes = demos.episodes.len();
    let data = BaseDataset::from_episodes(demos.episodes)?;
    let ckpt = out.join("ckpt");
    check_checkpoint(&ckpt, resume)?;
    // About ten checkpoints per run: a kill loses at most a tenth of the work.
    let every = (cfg.steps / 10).max(cfg.log_every);
    let bar = progress_bar(cfg.steps as u64, "training base");
    let (policy, report) = BasePolicy::fit_resumable(&data, cfg, &ckpt, every, &mut |p| {
        bar.set_position(p.step as u64);
        bar.set_message(format!("loss {:.4}", p.loss));
    })
    .with_context(|| format!("training the base policy on {}", dataset.display()))?;
    bar.finish_and_clear();
    let model = out.join("model");
    policy
        .save(&model)
        .with_context(|| format!("saving {}", model.display()))?;
    let figures = json!({
        "task": demos.task.as_str(),
        "model": model.display().to_string(),
        "episodes": episodes,
        "skipped_failures": demos.skipped_failures,
        "samples": samples,
        "params": policy.param_count(),
        "obs_dim": policy.obs_dim(),
        "action_dim": policy.action_dim(),
        "steps": policy.trained_steps(),
        "final_loss": report.final_loss,
        "steps_per_s": report.steps_per_s,
        "wall_s": t0.elapsed().as_secs_f64(),
    });
    crate::emit(json, &figures, || {
        format!(
            "trained {} base: {} steps on {episodes} episodes ({samples} samples), final loss {:.4}, {:.1} steps/s -> {}",
            demos.task,
            policy.trained_steps(),
            report.final_loss,
            report.steps_per_s,
            model.display()
        )
    });
    Ok(())
}

fn load_base(dir: &Path, task: Task) -> Result<BasePolicy> {
    let base = BasePolicy::load(dir).with_context(|| format!("loading base {}", dir.display()))?;
    let l = Layout::of(task);
    if (base.obs_dim(), base.action_dim()) != (l.obs_dim(), l.action_dim()) {
        bail!(
            "base {} has obs/action dims {}/{}, task {task} needs {}/{}",
            dir.display(),
            base.obs_dim(),
            base.action_dim(),
            l.obs_dim(),
            l.action_dim()
        );
    }
    Ok(base)
}

fn sim_env(
    task: Task,
    objects: &[String],
    max_steps: u32,
    (env, pose): (EnvId, PoseId),
) -> Result<SimEnv> {
    let cat = Arc::new(crate::catalog()?);
    let ids = objects
        .iter()
        .map(|o| ObjectId::parse(o.trim()))
        .collect::<Result<Vec<_>, _>>()?;
    let env = SimEnv::for_objects(cat, task, &ids, env, pose)?;
    Ok(env.with_max_steps(max_steps))
}

struct ResidualOpts<'a> {
    task: Task,
    objects: &'a [String],
    envs: usize,
    max_steps: u32,
    resume: bool,
}

fn train_residual_cmd(
    base_dir: &Path,
    out: &Path,
    cfg: &ResidualConfig,
    opts: &ResidualOpts,
    json: bool,
) -> Result<()> {
    let t0 = Instant::now();
    let base = load_base(base_dir, opts.task)?;
    let cfg = ResidualConfig {
        n_action_steps: base.config().n_action_steps,
        success_bonus: dexfly_flywheel::plan::task_success_bonus(opts.task, cfg.gamma),
        ..cfg.clone()
    };
    if opts.envs == 0 {
        bail!("--envs must be at least 1");
    }
    let mut envs: Vec<Box<dyn Environment + Send>> = Vec::with_capacity(opts.envs);
    for _ in 0..opts.envs {
        envs.push(Box::new(sim_env(
            opts.task,
            opts.objects,
            opts.max_steps,
            (EnvId(0), PoseId(0)),
        )?));
    }
    let ckpt = out.join("ckpt");
    check_checkpoint(&ckpt, opts.resume)?;
    let bar = progress_bar(cfg.total_steps, "training residual");
    let mut last = None;
    let (policy, report) = train_residual(&mut envs, &base, &cfg, Some(&ckpt), &mut |p| {
        bar.set_position(p.counters.env_steps);
        bar.set_message(format!(
            "success {:.2} critic {:.3} explore {:.2}",
            p.recent_success_rate, p.critic_loss, p.exploration_probability
        ));
        last = Some(p.counters.clone());
    })
    .context("training the residual policy")?;
    bar.finish_and_clear();
    let model = out.join("model");
    policy
        .save(&model)
        .with_context(|| format!("saving {}", model.display()))?;
    let wall_s = t0.elapsed().as_secs_f64();
    let steps = last.as_ref().map_or(0, |c| c.env_steps);
    let figures = json!({
        "task": opts.task.as_str(),
        "objects": opts.objects,
        "model": model.display().to_string(),
        "envs": opts.envs,
        "steps": steps,
        "grad_steps": last.as_ref().map_or(0, |c| c.grad_steps),
        "episodes": last.as_ref().map_or(0, |c| c.episodes),
        "eval_episodes": report.episodes,
        "success_rate_base": report.base_success_rate,
        "success_rate_combined": report.combined_success_rate,
        "rnr": report.mean_rnr,
        "params": policy.param_count(),
        "wall_s": wall_s,
        "steps_per_s": steps as f64 / wall_s.max(1e-9),
    });
    crate::emit(json, &figures, || {
        format!(
            "trained {} residual: {steps} transitions, success base {:.2} -> combined {:.2}, RNR {:.4} -> {}",
            opts.task,
            report.base_success_rate,
            report.combined_success_rate,
            report.mean_rnr,
            model.display()
        )
    });
    Ok(())
}

fn eval(
    base_dir: &Path,
    residual_dir: Option<&Path>,
    task: Task,
    objects: &[String],
    episodes: usize,
    max_steps: u32,
    seed: u64,
    scenario: (EnvId, PoseId),
    json: bool,
) -> Result<()> {
    let t0 = Instant::now();
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let base = load_base(base_dir, task)?;
    let residual = match residual_dir {
        Some(d) => {
            let r = ResidualPolicy::load(d).with_context(|| format!("loading {}", d.display()))?;
            let n = r.normalizers();
            let l = Layout::of(task);
            if (n.obs.dim(), n.action.dim()) != (l.obs_dim(), l.action_dim()) {
                bail!(
                    "residual {} has obs/action dims {}/{}, task {task} needs {}/{}",
                    d.display(),
                    n.obs.dim(),
                    n.action.dim(),
                    l.obs_dim(),
                    l.action_dim()
                );
            }
            Some(r)
        }
        None => None,
    };
    let mut env = sim_env(task, objects, max_steps, scenario)?;
    let rc = RolloutConfig {
        episodes,
        seed,
        n_action_steps: base.config().n_action_steps,
        max_steps: max_steps as usize,
    };
    let base_report = rollout(&mut env, &base, None, &rc)?;
    let combined = residual
        .as_ref()
        .map(|r| rollout(&mut env, &base, Some(r), &rc))
        .transpose()?;
    let figures = json!({
        "task": task.as_str(),
        "objects": objects,
        "env": scenario.0.0,
        "pose": scenario.1.0,
        "episodes": episodes,
        "success_rate_base": base_report.success_rate,
        "mean_steps_base": base_report.mean_steps,
        "success_rate_combined": combined.as_ref().map(|c| c.success_rate),
        "mean_steps_combined": combined.as_ref().map(|c| c.mean_steps),
        "rnr": combined.as_ref().and_then(|c| c.mean_rnr),
        "wall_s": t0.elapsed().as_secs_f64(),
    });
    crate::emit(json, &figures, || match &combined {
        Some(c) => format!(
            "{task}: base {}/{episodes} successes, base + residual {}/{episodes}, RNR {:.4}",
            base_report.successes,
            c.successes,
            c.mean_rnr.unwrap_or(0.0)
        ),
        None => format!(
            "{task}: base {}/{episodes} successes",
            base_report.successes
        ),
    });
    Ok(())
}
