//! The simulator behind the policy crate's [`Environment`] trait, and the way back from stored
//! trajectories to imitation data: `D_i` on disk (MCAP files) becomes [`Episode`]s for the base
//! policy, and the residual trainer steps [`SimEnv`]s built from the same scenarios.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use dexfly_core::{Action, EnvId, Layout, ObjectId, PoseId, Scenario, Task, Trajectory};
use dexfly_policy::{EnvError, Environment, Episode, StepResult};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::world::{SimConfig, SimWorld};

use crate::{Error, Result};

/// One task's simulator as flat vectors in [`Layout`] order.
///
/// `reset(seed)` picks scenario `seed % scenarios.len()` (so seeds `0..n` cycle through the
/// scenarios, and the trainer's hashed seeds sample them) and builds a fresh world with `seed` as
/// the sim seed. A failure inside the simulator (a reset that cannot build its world, an action of
/// the wrong size or with non-finite values) is an [`EnvError`] and ends the episode: further
/// steps fail until the next reset. The episode runner counts it as a failure.
pub struct SimEnv {
    catalog: Arc<Catalog>,
    scenarios: Vec<Scenario>,
    layout: Layout,
    cfg: SimConfig,
    max_steps: u32,
    world: Option<SimWorld>,
}

impl std::fmt::Debug for SimEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimEnv")
            .field("task", &self.task())
            .field("scenarios", &self.scenarios.len())
            .field("max_steps", &self.max_steps)
            .field("world", &self.world)
            .finish_non_exhaustive()
    }
}

impl SimEnv {
    /// An environment over `scenarios`, which must be non-empty, of one task, and name objects
    /// and environments of `catalog`. Episodes are cut at the task's `max_steps()`.
    pub fn new(catalog: Arc<Catalog>, scenarios: Vec<Scenario>) -> Result<Self> {
        let first = scenarios
            .first()
            .ok_or_else(|| Error::Invalid("a SimEnv needs at least one scenario".into()))?;
        let task = first.task;
        for s in &scenarios {
            if s.task != task {
                return Err(Error::Invalid(format!(
                    "scenarios mix tasks {task} and {}",
                    s.task
                )));
            }
            catalog.object(&s.object_id)?;
            catalog.env(s.env_id)?;
        }
        let layout = Layout::of(task);
        Ok(SimEnv {
            catalog,
            scenarios,
            layout,
            cfg: SimConfig::default(),
            max_steps: task.max_steps(),
            world: None,
        })
    }

    /// One scenario per object, all in environment `env` at pose `pose` (the residual stage's
    /// "new objects, seed environment and pose").
    pub fn for_objects(
        catalog: Arc<Catalog>,
        task: Task,
        objects: &[ObjectId],
        env: EnvId,
        pose: PoseId,
    ) -> Result<Self> {
        let scenarios = objects
            .iter()
            .map(|o| dexfly_sim::tasks::scenario(&catalog, task, o, env, pose))
            .collect::<Result<Vec<_>, _>>()?;
        SimEnv::new(catalog, scenarios)
    }

    /// Cuts episodes after `n` control steps instead of the task's failure horizon (smoke runs).
    pub fn with_max_steps(mut self, n: u32) -> Self {
        self.max_steps = n.max(1);
        self
    }

    pub fn with_sim_config(mut self, cfg: SimConfig) -> Self {
        self.cfg = cfg;
        self
    }

    pub fn task(&self) -> Task {
        self.layout.task
    }

    pub fn max_steps(&self) -> u32 {
        self.max_steps
    }

    pub fn scenarios(&self) -> &[Scenario] {
        &self.scenarios
    }

    /// The scenario `reset(seed)` plays.
    pub fn scenario_for_seed(&self, seed: u64) -> &Scenario {
        &self.scenarios[(seed % self.scenarios.len() as u64) as usize]
    }

    /// The current world (`None` before the first reset or after an error ended the episode).
    pub fn world(&self) -> Option<&SimWorld> {
        self.world.as_ref()
    }
}

impl Environment for SimEnv {
    fn obs_dim(&self) -> usize {
        self.layout.obs_dim()
    }

    fn action_dim(&self) -> usize {
        self.layout.action_dim()
    }

    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        let scenario = self.scenario_for_seed(seed).clone();
        self.world = None;
        let w = SimWorld::new(&self.catalog, &scenario, seed, self.cfg)
            .map_err(|e| EnvError::Reset(e.to_string()))?;
        let obs = w.observe().to_vec();
        self.world = Some(w);
        Ok(obs)
    }

    fn step(&mut self, action: &[f32]) -> Result<StepResult, EnvError> {
        let Some(mut cmd) = Action::from_slice(&self.layout, action) else {
            self.world = None;
            return Err(EnvError::ActionDim {
                expected: self.layout.action_dim(),
                got: action.len(),
            });
        };
        clamp_hands(&mut cmd);
        let world = self.world.as_mut().ok_or(EnvError::NotReset)?;
        match world.step(&cmd) {
            Ok((reward, success)) => Ok(StepResult {
                obs: world.observe().to_vec(),
                reward,
                success,
                done: success || world.steps >= self.max_steps,
            }),
            Err(e) => {
                self.world = None;
                Err(EnvError::Step(e.to_string()))
            }
        }
    }
}

/// A policy's output (base + residual) can leave the demonstrated 0..1 range of the hand
/// actuators; the motors' targets are only defined inside it.
pub(crate) fn clamp_hands(cmd: &mut Action) {
    for arm in &mut cmd.arms {
        arm.hand.iter_mut().for_each(|h| *h = h.clamp(0.0, 1.0));
    }
}

/// A trajectory as an imitation episode: `obs[t]` and `actions[t]` flat in [`Layout`] order.
pub fn episode_from_trajectory(traj: &Trajectory) -> Episode {
    Episode {
        obs: traj.steps.iter().map(|s| s.obs.to_vec()).collect(),
        actions: traj.steps.iter().map(|s| s.action.to_vec()).collect(),
    }
}

/// Every `.mcap` file under `dir`, recursively (a dataset directory keeps its files in a
/// `trajectories/` subdirectory), in path order so a dataset always loads the same way. Hidden
/// entries (atomic writes' temp files) are skipped.
pub fn find_trajectories(dir: &Path) -> Result<Vec<PathBuf>> {
    let io = |p: &Path| {
        let path = p.display().to_string();
        move |source| Error::Io { path, source }
    };
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).map_err(io(&d))? {
            let entry = entry.map_err(io(&d))?;
            let path = entry.path();
            if entry.file_name().to_string_lossy().starts_with('.') {
                continue;
            }
            let ty = entry.file_type().map_err(io(&path))?;
            if ty.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "mcap") {
                out.push(path);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Successful demonstrations of one task, ready for `BaseDataset::from_episodes`.
#[derive(Debug, Clone)]
pub struct Demonstrations {
    pub task: Task,
    pub episodes: Vec<Episode>,
    /// The files the episodes came from, in the same order.
    pub files: Vec<PathBuf>,
    /// Files skipped because their trajectory did not succeed (imitation learns only successes).
    pub skipped_failures: usize,
}

impl Demonstrations {
    pub fn samples(&self) -> usize {
        self.episodes.iter().map(|e| e.obs.len()).sum()
    }
}

/// Reads the trajectory files in `files`: with `only` set, those of that task (others are
/// skipped); without, all must be of one task. Failed trajectories are skipped; at least one
/// successful, non-empty trajectory must remain.
pub fn load_demonstrations(files: &[PathBuf], only: Option<Task>) -> Result<Demonstrations> {
    let mut task: Option<(Task, PathBuf)> = None;
    let mut demos = Demonstrations {
        task: Task::Grasp,
        episodes: Vec::new(),
        files: Vec::new(),
        skipped_failures: 0,
    };
    for f in files {
        let traj = dexfly_dataset::read_trajectory(f).map_err(|source| Error::Dataset {
            path: f.display().to_string(),
            source,
        })?;
        let t = traj.meta.task;
        if only.is_some_and(|o| o != t) {
            continue;
        }
        match &task {
            Some((first, first_file)) if *first != t => {
                return Err(Error::Invalid(format!(
                    "{} is a {t} trajectory but {} is {first}: one task per base policy (pick one with a task filter)",
                    f.display(),
                    first_file.display()
                )));
            }
            Some(_) => {}
            None => task = Some((t, f.clone())),
        }
        if !traj.meta.success {
            demos.skipped_failures += 1;
            continue;
        }
        if traj.steps.is_empty() {
            continue;
        }
        let layout = Layout::of(t);
        let ep = episode_from_trajectory(&traj);
        let (o, a) = (ep.obs[0].len(), ep.actions[0].len());
        if o != layout.obs_dim() || a != layout.action_dim() {
            return Err(Error::Invalid(format!(
                "{}: steps have {o} obs / {a} action values, task {t} has {} / {}",
                f.display(),
                layout.obs_dim(),
                layout.action_dim()
            )));
        }
        demos.episodes.push(ep);
        demos.files.push(f.clone());
    }
    match task {
        None => Err(Error::Invalid(match only {
            Some(t) => format!("no {t} trajectory among {} files", files.len()),
            None => "no trajectory files".into(),
        })),
        Some(_) if demos.episodes.is_empty() => Err(Error::Invalid(format!(
            "none of the {} trajectories is a successful, non-empty one",
            files.len()
        ))),
        Some((t, _)) => {
            demos.task = t;
            Ok(demos)
        }
    }
}
