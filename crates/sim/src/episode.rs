//! Episodes: run a controller (scripted seed, recorded actions, a policy) in a world, record
//! the steps, and build a trajectory with its metadata; replay a recorded trajectory.

use dexfly_core::{
    Action, FORMAT_VERSION, Observation, Scenario, Source, Step, Subtask, Trajectory,
    TrajectoryMeta,
};

use crate::Result;
use crate::catalog::Catalog;
use crate::world::{SimConfig, SimWorld};

/// Anything that picks the next action: a script, a recorded action list, a policy.
pub trait Controller {
    /// The action for control step `step`, or `None` when the controller has nothing more to do.
    fn act(&mut self, obs: &Observation, step: u32) -> Option<Action>;
}

/// Replays a fixed list of actions.
#[derive(Debug, Clone)]
pub struct ActionReplay {
    pub actions: Vec<Action>,
}

impl Controller for ActionReplay {
    fn act(&mut self, _obs: &Observation, step: u32) -> Option<Action> {
        self.actions.get(step as usize).cloned()
    }
}

/// How an episode ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeLimits {
    /// Control steps after which the episode is a failure (paper: 600, 800 for handover).
    pub max_steps: u32,
    /// Stop as soon as the success test passes.
    pub stop_on_success: bool,
    /// Record link and object poses for the 3D view.
    pub record_frames: bool,
}

impl EpisodeLimits {
    pub fn for_task(task: dexfly_core::Task) -> Self {
        EpisodeLimits {
            max_steps: task.max_steps(),
            stop_on_success: true,
            record_frames: true,
        }
    }
}

#[derive(Debug, Clone)]
pub struct Episode {
    pub steps: Vec<Step>,
    pub success: bool,
    /// Why it is not a success: the condition missed and the reason in words (`tasks::failure`
    /// at its end).
    pub failure: Option<crate::tasks::Failure>,
    /// Physics steps simulated (for speed figures).
    pub physics_steps: u64,
}

/// Run `controller` in `world` until success, the step limit, or the controller stops.
pub fn run_episode(
    world: &mut SimWorld,
    controller: &mut dyn Controller,
    limits: EpisodeLimits,
) -> Result<Episode> {
    let mut steps = Vec::new();
    let mut success = false;
    let per = world.cfg.physics_per_control() as u64;
    let mut physics_steps = 0;
    while world.steps < limits.max_steps {
        let obs = world.observe();
        let t = world.time();
        let Some(action) = controller.act(&obs, world.steps) else {
            break;
        };
        let frames = if limits.record_frames {
            world.frames()
        } else {
            Vec::new()
        };
        let (reward, ok) = world.step(&action)?;
        physics_steps += per;
        steps.push(Step {
            t,
            obs,
            action,
            reward,
            success: ok,
            frames,
        });
        success = ok;
        if ok && limits.stop_on_success {
            break;
        }
    }
    let failure = if success {
        None
    } else {
        crate::tasks::failure(world)
    };
    Ok(Episode {
        steps,
        success,
        failure,
        physics_steps,
    })
}

/// Everything needed to stamp a trajectory's metadata besides what the world knows.
#[derive(Debug, Clone)]
pub struct Provenance {
    pub source: Source,
    pub iteration: u32,
    pub config_hash: String,
    pub sim_seed: u64,
    pub subtasks: Vec<Subtask>,
    pub parent: Option<String>,
}

pub fn to_trajectory(world: &SimWorld, episode: Episode, prov: Provenance) -> Trajectory {
    // A script may plan past the step where the success test passed; keep the boundaries that
    // were actually executed.
    let len = episode.steps.len() as u32;
    let subtasks = prov
        .subtasks
        .into_iter()
        .filter(|s| s.start < len)
        .map(|s| Subtask {
            end: s.end.min(len),
            ..s
        })
        .collect();
    let meta = TrajectoryMeta {
        format_version: FORMAT_VERSION,
        task: world.task,
        robot: world.robot,
        scenario: world.scenario.clone(),
        source: prov.source,
        iteration: prov.iteration,
        config_hash: prov.config_hash,
        sim_seed: prov.sim_seed,
        success: episode.success,
        length: episode.steps.len() as u32,
        control_hz: world.cfg.control_hz,
        physics_hz: world.cfg.physics_hz,
        subtasks,
        parent: prov.parent,
        generator: concat!("dexfly-sim ", env!("CARGO_PKG_VERSION")).to_string(),
        frame_names: world.frame_names(),
        scene: world.scene(),
        object_source: world
            .objects
            .first()
            .and_then(|o| o.spec.as_ref())
            .and_then(|s| s.source.clone()),
    };
    Trajectory {
        meta,
        steps: episode.steps,
    }
}

/// Result of re-simulating a recorded trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayReport {
    pub success: bool,
    pub steps: u32,
    pub recorded_steps: u32,
    /// Final world poses (links and objects), for bit-exact determinism checks.
    pub final_frames: Vec<dexfly_core::Pose>,
    pub physics_steps: u64,
}

/// Re-simulate the recorded actions of a trajectory in its recorded scenario and seed.
pub fn replay(catalog: &Catalog, traj: &Trajectory, cfg: SimConfig) -> Result<ReplayReport> {
    replay_in(catalog, &traj.meta.scenario, traj.meta.sim_seed, traj, cfg)
}

/// Restores the 3D view of a trajectory whose file lacks it (one imported from LeRobot or
/// robomimic, which carry no link frames): its actions simulated again in its scenario with its
/// sim seed give the scene, the frame names and every step's frame poses. They are taken only
/// when that simulation reproduces every recorded observation exactly (the same build and
/// catalog made it); otherwise nothing changes. Returns whether it restored them.
pub fn restore_frames(catalog: &Catalog, traj: &mut Trajectory, cfg: SimConfig) -> Result<bool> {
    let n = traj.steps.len();
    if n == 0 || !traj.meta.frame_names.is_empty() {
        return Ok(false);
    }
    let mut world = SimWorld::new(catalog, &traj.meta.scenario, traj.meta.sim_seed, cfg)?;
    let mut ctl = ActionReplay {
        actions: traj.steps.iter().map(|s| s.action.clone()).collect(),
    };
    let limits = EpisodeLimits {
        max_steps: n as u32,
        stop_on_success: false,
        record_frames: true,
    };
    let ep = run_episode(&mut world, &mut ctl, limits)?;
    let same = ep.steps.len() == n
        && ep
            .steps
            .iter()
            .zip(&traj.steps)
            .all(|(a, b)| a.obs.to_vec() == b.obs.to_vec());
    if !same {
        return Ok(false);
    }
    traj.meta.frame_names = world.frame_names();
    traj.meta.scene = world.scene();
    for (s, e) in traj.steps.iter_mut().zip(ep.steps) {
        s.frames = e.frames;
    }
    Ok(true)
}

/// Re-simulate a trajectory's actions in another scenario (e.g. with the object swapped).
pub fn replay_in(
    catalog: &Catalog,
    scenario: &Scenario,
    sim_seed: u64,
    traj: &Trajectory,
    cfg: SimConfig,
) -> Result<ReplayReport> {
    let mut world = SimWorld::new(catalog, scenario, sim_seed, cfg)?;
    let mut ctl = ActionReplay {
        actions: traj.steps.iter().map(|s| s.action.clone()).collect(),
    };
    let limits = EpisodeLimits {
        max_steps: scenario.task.max_steps(),
        stop_on_success: true,
        record_frames: false,
    };
    let ep = run_episode(&mut world, &mut ctl, limits)?;
    Ok(ReplayReport {
        success: ep.success,
        steps: ep.steps.len() as u32,
        recorded_steps: traj.steps.len() as u32,
        final_frames: world.frames(),
        physics_steps: ep.physics_steps,
    })
}
