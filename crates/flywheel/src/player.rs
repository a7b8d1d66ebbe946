//! Plays a base (+ residual) policy in simulator worlds, many in lockstep, through the policy
//! crate's episode runner: the policy runs on the calling thread, batched over the worlds, and
//! the worlds step on a few threads in between (physics is the cost). Used by the evaluation sets
//! and, with recording on, by the rollout stage that turns successful episodes into `D_O^i`
//! trajectories; each job's world records its own steps (`JobEnv`).

use dexfly_core::{Action, Layout, Scenario, Source, Step, Trajectory};
use dexfly_policy::{
    BaseActor, BaseOnly, Combined, Driver, EnvError, Environment, EpisodeSpec, ResidualPolicy, Row,
    RunnerConfig, StepResult, Stepped, run_episodes,
};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::{Episode, Provenance, to_trajectory};
use dexfly_sim::perturb::Perturbation;
use dexfly_sim::tasks::Failure;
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
    /// Threads stepping the worlds between two policy calls.
    pub threads: usize,
    /// Worlds played in lockstep, the policy planning for all of them in one batch. Results do
    /// not depend on it (nor on `threads`).
    pub batch: usize,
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
    /// A failure's reason from the success test (`dexfly_sim::tasks::failure` at its end).
    pub failure: Option<Failure>,
    /// With `record`: the episode as a trajectory (source `rollout`; the caller stamps the rest).
    pub trajectory: Option<Trajectory>,
}

/// Plays every job, `opts.batch` worlds in lockstep (a world whose episode ends takes the next
/// job), stepped on `opts.threads` threads; results come back in job order and do not depend on
/// `batch` or `threads`. `cancel` is polled before every policy call; `on_done` sees the number
/// of finished jobs. A policy error aborts the call; a simulator error ends only its episode (a
/// failure with `error` set).
pub fn play(
    catalog: &Catalog,
    jobs: &[Job],
    base: &dyn BaseActor,
    residual: Option<&ResidualPolicy>,
    opts: PlayOptions,
    cancel: &dyn Fn() -> bool,
    on_done: &mut dyn FnMut(usize),
) -> Result<Vec<Played>> {
    if jobs.is_empty() {
        return Ok(Vec::new());
    }
    if cancel() {
        return Err(Error::Canceled);
    }
    let cfg = SimConfig::default();
    // One layout for the call, the first job's (a run plays one task).
    let layout = Layout::of(jobs[0].scenario.task);
    let mut envs: Vec<JobEnv<'_>> = (0..opts.batch.clamp(1, jobs.len()))
        .map(|_| JobEnv {
            catalog,
            jobs,
            layout: layout.clone(),
            cfg,
            max_steps: opts.max_steps,
            record: opts.record,
            current: None,
            world: None,
            steps: Vec::new(),
            physics_steps: 0,
            recorded: Vec::new(),
            failures: Vec::new(),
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
        threads: opts.threads,
    };
    let mut combined = residual.map(Combined);
    let mut base_only = BaseOnly;
    let inner: &mut dyn Driver = match &mut combined {
        Some(c) => c,
        None => &mut base_only,
    };
    let mut watch = Watch {
        inner,
        cancel,
        on_done,
        done: 0,
        canceled: false,
    };
    let played = match run_episodes(&mut envs, &specs, Some(base), &mut watch, &rc) {
        Ok(p) => p,
        Err(_) if watch.canceled => return Err(Error::Canceled),
        Err(e) => return Err(e.into()),
    };
    let mut trajectories: Vec<Option<Trajectory>> = vec![None; jobs.len()];
    let mut failures: Vec<Option<Failure>> = vec![None; jobs.len()];
    for env in &mut envs {
        env.finish();
        for (k, t) in env.recorded.drain(..) {
            trajectories[k] = Some(t);
        }
        for (k, f) in env.failures.drain(..) {
            failures[k] = f;
        }
    }
    Ok(played
        .into_iter()
        .zip(trajectories)
        .zip(failures)
        .map(|((e, trajectory), failure)| {
            // `Played::steps` counts the steps the world completed; a step that failed did not.
            let failed_step = matches!(&e.error, Some(err) if !matches!(err, EnvError::Reset(_)));
            let steps = (e.steps - usize::from(failed_step)) as u32;
            Played {
                success: e.success,
                steps,
                rnr: residual.map(|_| e.rnr_sum / f64::from(steps.max(1))),
                error: e.error.map(|err| err.to_string()),
                failure: if e.success { None } else { failure },
                trajectory: trajectory.map(|mut t| {
                    t.meta.success = e.success;
                    t
                }),
            }
        })
        .collect())
}

/// The player's driver around the policy's: polls `cancel` before every policy call and
/// reports finished episodes.
struct Watch<'a> {
    inner: &'a mut dyn Driver,
    cancel: &'a dyn Fn() -> bool,
    on_done: &'a mut dyn FnMut(usize),
    done: usize,
    canceled: bool,
}

impl Driver for Watch<'_> {
    fn act(&mut self, rows: &[Row<'_>]) -> dexfly_policy::Result<Vec<Vec<f32>>> {
        if (self.cancel)() {
            self.canceled = true;
            return Err(dexfly_policy::Error::Invalid("canceled".into()));
        }
        self.inner.act(rows)
    }

    fn after_step(&mut self, stepped: &[Stepped<'_>]) -> dexfly_policy::Result<()> {
        let ended = stepped.iter().filter(|s| s.ended).count();
        if ended > 0 {
            self.done += ended;
            (self.on_done)(self.done);
        }
        self.inner.after_step(stepped)
    }
}

/// One lockstep slot's world as an [`Environment`]: it plays the jobs the runner gives it (in
/// [`Environment::prepare`]) and can record what it plays: the observation, the (hand-clamped)
/// command and the link frames of every step, for the trajectory file.
struct JobEnv<'a> {
    catalog: &'a Catalog,
    jobs: &'a [Job],
    layout: Layout,
    cfg: SimConfig,
    max_steps: u32,
    record: bool,
    /// The job being played.
    current: Option<usize>,
    world: Option<SimWorld>,
    steps: Vec<Step>,
    physics_steps: u64,
    /// With `record`: the jobs this world has finished, as trajectories (success stamped by the
    /// caller from the runner's result).
    recorded: Vec<(usize, Trajectory)>,
    /// The jobs this world has finished, with the success test's reason where it failed.
    failures: Vec<(usize, Option<Failure>)>,
}

impl JobEnv<'_> {
    /// Closes the job being played: with `record`, its steps become a trajectory.
    fn finish(&mut self) {
        let Some(k) = self.current.take() else {
            return;
        };
        let failure = self.world.as_ref().and_then(dexfly_sim::tasks::failure);
        self.failures.push((k, failure.clone()));
        if self.record
            && let Some(w) = &self.world
        {
            let ep = Episode {
                steps: std::mem::take(&mut self.steps),
                success: false,
                failure,
                physics_steps: self.physics_steps,
            };
            let prov = Provenance {
                source: Source::Rollout,
                iteration: 0,
                config_hash: String::new(),
                sim_seed: 0,
                subtasks: Vec::new(),
                parent: None,
            };
            self.recorded.push((k, to_trajectory(w, ep, prov)));
        }
        self.steps.clear();
        self.physics_steps = 0;
        self.world = None;
    }
}

impl Environment for JobEnv<'_> {
    fn obs_dim(&self) -> usize {
        self.layout.obs_dim()
    }

    fn action_dim(&self) -> usize {
        self.layout.action_dim()
    }

    fn prepare(&mut self, episode: usize) {
        self.finish();
        self.current = Some(episode);
    }

    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        let job = self
            .current
            .and_then(|k| self.jobs.get(k))
            .ok_or_else(|| EnvError::Reset("no job assigned to this world".into()))?;
        let w = SimWorld::new_perturbed(
            self.catalog,
            &job.scenario,
            seed,
            self.cfg,
            &job.perturbation,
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
