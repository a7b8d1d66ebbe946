//! Plays a base (+ residual) policy in simulator worlds, several side by side, through the policy
//! crate's episode runner: the policy runs on the calling thread (inference is cheap, once per
//! chunk), the worlds step on scoped threads (physics is the cost). Used by the evaluation sets
//! and, with recording on, by the rollout stage that turns successful episodes into `D_O^i`
//! trajectories; each job's world records its own steps (`JobEnv`).

use dexfly_core::{Action, Layout, Scenario, Source, Step, Trajectory};
use dexfly_policy::{
    BaseActor, BaseOnly, Combined, EnvError, Environment, EpisodeSpec, ResidualPolicy,
    RunnerConfig, StepResult, run_episodes,
};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::{Episode, Provenance, to_trajectory};
use dexfly_sim::perturb::Perturbation;
use dexfly_sim::world::{SimConfig, SimWorld};

use crate::env::clamp_hands;
use crate::{Error, Result};

/// One episode to play.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub scenario: Scenario,
    pub sim_seed: u64,
    /// Seeds the base's chunk sampling.
    pub policy_seed: u64,
    /// How the job's world departs from the scenario's nominal one (`NONE` for rollouts;
    /// evaluation episodes draw theirs, `evalset.rs`).
    pub perturbation: Perturbation,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlayOptions {
    pub max_steps: u32,
    pub n_action_steps: usize,
    pub threads: usize,
    /// Keep every step (with link frames for the 3D view) to write the episode as a trajectory.
    pub record: bool,
}

/// A played episode.
#[derive(Debug, Clone)]
pub struct Played {
    pub success: bool,
    pub steps: u32,
    /// Mean `‖ã − a_base‖ / (‖a_base‖ + 1e-6)` over the episode; `None` without a residual.
    pub rnr: Option<f64>,
    /// Why the simulator ended the episode early, if it did (counted as a failure).
    pub error: Option<String>,
    /// With `record`: the episode as a trajectory (source `rollout`; the caller stamps the rest).
    pub trajectory: Option<Trajectory>,
}

/// Plays every job, `opts.threads` at a time; results come back in job order. `cancel` is polled
/// between batches; `on_done` sees the number of finished jobs. A policy error aborts the call;
/// a simulator error ends only its episode (a failure with `error` set).
pub fn play(
    catalog: &Catalog,
    jobs: &[Job],
    base: &dyn BaseActor,
    residual: Option<&ResidualPolicy>,
    opts: PlayOptions,
    cancel: &dyn Fn() -> bool,
    on_done: &mut dyn FnMut(usize),
) -> Result<Vec<Played>> {
    let mut out = Vec::with_capacity(jobs.len());
    for batch in jobs.chunks(opts.threads.max(1)) {
        if cancel() {
            return Err(Error::Canceled);
        }
        out.extend(play_batch(catalog, batch, base, residual, opts)?);
        on_done(out.len());
    }
    Ok(out)
}

/// One job's world as an [`Environment`] that can record what it plays: the observation, the
/// (hand-clamped) command and the link frames of every step, for the trajectory file.
struct JobEnv<'a> {
    catalog: &'a Catalog,
    scenario: &'a Scenario,
    perturbation: Perturbation,
    layout: Layout,
    cfg: SimConfig,
    max_steps: u32,
    record: bool,
    world: Option<SimWorld>,
    steps: Vec<Step>,
    physics_steps: u64,
}

impl Environment for JobEnv<'_> {
    fn obs_dim(&self) -> usize {
        self.layout.obs_dim()
    }

    fn action_dim(&self) -> usize {
        self.layout.action_dim()
    }

    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        let w = SimWorld::new_perturbed(
            self.catalog,
            self.scenario,
            seed,
            self.cfg,
            &self.perturbation,
        )
        .map_err(|e| EnvError::Reset(e.to_string()))?;
        let obs = w.observe().to_vec();
        self.world = Some(w);
        Ok(obs)
    }

    fn step(&mut self, action: &[f32]) -> Result<StepResult, EnvError> {
        let mut cmd = Action::from_slice(&self.layout, action).ok_or(EnvError::ActionDim {
            expected: self.layout.action_dim(),
            got: action.len(),
        })?;
        clamp_hands(&mut cmd);
        let w = self.world.as_mut().ok_or(EnvError::NotReset)?;
        let obs = w.observe();
        let t = w.time();
        let frames = if self.record { w.frames() } else { Vec::new() };
        // The world stays after an error: a recorded episode still becomes a (failed) trajectory.
        let (reward, ok) = w.step(&cmd).map_err(|e| EnvError::Step(e.to_string()))?;
        self.physics_steps += self.cfg.physics_per_control() as u64;
        if self.record {
            self.steps.push(Step {
                t,
                obs,
                action: cmd,
                reward,
                success: ok,
                frames,
            });
        }
        Ok(StepResult {
            obs: w.observe().to_vec(),
            reward,
            success: ok,
            done: ok || w.steps >= self.max_steps,
        })
    }
}

fn play_batch(
    catalog: &Catalog,
    jobs: &[Job],
    base: &dyn BaseActor,
    residual: Option<&ResidualPolicy>,
    opts: PlayOptions,
) -> Result<Vec<Played>> {
    let cfg = SimConfig::default();
    // One layout for the batch, the first job's (a run plays one task).
    let task = jobs
        .first()
        .map_or(dexfly_core::Task::Grasp, |j| j.scenario.task);
    let mut envs: Vec<JobEnv<'_>> = jobs
        .iter()
        .map(|j| JobEnv {
            catalog,
            scenario: &j.scenario,
            perturbation: j.perturbation,
            layout: Layout::of(task),
            cfg,
            max_steps: opts.max_steps,
            record: opts.record,
            world: None,
            steps: Vec::new(),
            physics_steps: 0,
        })
        .collect();
    let specs: Vec<EpisodeSpec> = jobs
        .iter()
        .map(|j| EpisodeSpec {
            env_seed: j.sim_seed,
            chunk_seed: j.policy_seed,
        })
        .collect();
    let rc = RunnerConfig {
        max_steps: opts.max_steps as usize,
        n_action_steps: opts.n_action_steps,
        plan_after_time_limit: false,
    };
    let played = match residual {
        Some(r) => run_episodes(&mut envs, &specs, Some(base), &mut Combined(r), &rc)?,
        None => run_episodes(&mut envs, &specs, Some(base), &mut BaseOnly, &rc)?,
    };
    Ok(envs
        .into_iter()
        .zip(played)
        .map(|(mut env, e)| {
            // `Played::steps` counts the steps the world completed; a step that failed did not.
            let failed_step = matches!(&e.error, Some(err) if !matches!(err, EnvError::Reset(_)));
            let steps = (e.steps - usize::from(failed_step)) as u32;
            let mut played = Played {
                success: e.success,
                steps,
                rnr: residual.map(|_| e.rnr_sum / f64::from(steps.max(1))),
                error: e.error.map(|err| err.to_string()),
                trajectory: None,
            };
            if opts.record
                && let Some(w) = &env.world
            {
                let ep = Episode {
                    steps: std::mem::take(&mut env.steps),
                    success: played.success,
                    physics_steps: env.physics_steps,
                };
                let prov = Provenance {
                    source: Source::Rollout,
                    iteration: 0,
                    config_hash: String::new(),
                    sim_seed: 0,
                    subtasks: Vec::new(),
                    parent: None,
                };
                played.trajectory = Some(to_trajectory(w, ep, prov));
            }
            played
        })
        .collect())
}
