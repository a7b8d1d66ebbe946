//! Plays a base (+ residual) policy in simulator worlds, several side by side: the policy runs on
//! the calling thread (inference is cheap, once per chunk), the worlds step on scoped threads
//! (physics is the cost). Used by the evaluation sets and, with recording on, by the rollout
//! stage that turns successful episodes into `D_O^i` trajectories.

use dexfly_core::{Action, Layout, Scenario, Source, Step, Trajectory};
use dexfly_policy::{BaseActor, ChunkExecutor, ResidualPolicy};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::{Episode, Provenance, to_trajectory};
use dexfly_sim::world::{SimConfig, SimWorld};

use crate::{Error, Result};

/// One episode to play.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub scenario: Scenario,
    pub sim_seed: u64,
    /// Seeds the base's chunk sampling.
    pub policy_seed: u64,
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

struct Slot {
    world: Option<SimWorld>,
    exec: ChunkExecutor,
    steps: Vec<Step>,
    done: bool,
    played: Played,
    rnr_sum: f64,
    physics_steps: u64,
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

fn play_batch(
    catalog: &Catalog,
    jobs: &[Job],
    base: &dyn BaseActor,
    residual: Option<&ResidualPolicy>,
    opts: PlayOptions,
) -> Result<Vec<Played>> {
    let cfg = SimConfig::default();
    let mut slots: Vec<Slot> = jobs
        .iter()
        .map(|j| {
            let (world, error) = match SimWorld::new(catalog, &j.scenario, j.sim_seed, cfg) {
                Ok(w) => (Some(w), None),
                Err(e) => (None, Some(format!("reset failed: {e}"))),
            };
            Slot {
                done: world.is_none(),
                world,
                exec: ChunkExecutor::new(opts.n_action_steps, j.policy_seed),
                steps: Vec::new(),
                played: Played {
                    success: false,
                    steps: 0,
                    rnr: None,
                    error,
                    trajectory: None,
                },
                rnr_sum: 0.0,
                physics_steps: 0,
            }
        })
        .collect();
    let layout = Layout::of(
        jobs.first()
            .map_or(dexfly_core::Task::Grasp, |j| j.scenario.task),
    );
    loop {
        // Policy on this thread.
        let mut actions: Vec<Option<(Action, dexfly_core::Observation)>> = Vec::new();
        for s in &mut slots {
            let Some(w) = s.world.as_ref().filter(|_| !s.done) else {
                actions.push(None);
                continue;
            };
            let obs = w.observe();
            let flat = obs.to_vec();
            let b = s.exec.next_action(base, &flat)?;
            let a = match residual {
                Some(r) => {
                    let c = r.combine(&flat, &b)?;
                    s.rnr_sum += rnr(&c, &b);
                    c
                }
                None => b,
            };
            match Action::from_slice(&layout, &a) {
                Some(mut cmd) => {
                    // As SimEnv: the hand targets are only defined in 0..1.
                    for arm in &mut cmd.arms {
                        arm.hand.iter_mut().for_each(|h| *h = h.clamp(0.0, 1.0));
                    }
                    actions.push(Some((cmd, obs)));
                }
                None => {
                    s.done = true;
                    s.played.error = Some(format!("policy action has {} values", a.len()));
                    actions.push(None);
                }
            }
        }
        if actions.iter().all(Option::is_none) {
            break;
        }
        // Physics on scoped threads.
        let record = opts.record;
        let per = cfg.physics_per_control() as u64;
        std::thread::scope(|sc| {
            for (s, a) in slots.iter_mut().zip(actions) {
                let Some((action, obs)) = a else { continue };
                sc.spawn(move || {
                    let Some(w) = s.world.as_mut() else { return };
                    let t = w.time();
                    let frames = if record { w.frames() } else { Vec::new() };
                    match w.step(&action) {
                        Ok((reward, ok)) => {
                            s.physics_steps += per;
                            s.played.steps += 1;
                            if record {
                                s.steps.push(Step {
                                    t,
                                    obs,
                                    action,
                                    reward,
                                    success: ok,
                                    frames,
                                });
                            }
                            if ok || w.steps >= opts.max_steps {
                                s.done = true;
                                s.played.success = ok;
                            }
                        }
                        Err(e) => {
                            s.done = true;
                            s.played.error = Some(format!("step failed: {e}"));
                        }
                    }
                });
            }
        });
    }
    Ok(slots
        .into_iter()
        .map(|mut s| {
            if residual.is_some() {
                s.played.rnr = Some(s.rnr_sum / f64::from(s.played.steps.max(1)));
            }
            if opts.record
                && let Some(w) = &s.world
            {
                let ep = Episode {
                    steps: std::mem::take(&mut s.steps),
                    success: s.played.success,
                    physics_steps: s.physics_steps,
                };
                let prov = Provenance {
                    source: Source::Rollout,
                    iteration: 0,
                    config_hash: String::new(),
                    sim_seed: 0,
                    subtasks: Vec::new(),
                    parent: None,
                };
                s.played.trajectory = Some(to_trajectory(w, ep, prov));
            }
            s.played
        })
        .collect())
}

/// Residual norm ratio of one step: ‖ã − a_base‖ / (‖a_base‖ + 1e-6).
pub(crate) fn rnr(combined: &[f32], base: &[f32]) -> f64 {
    let diff = combined
        .iter()
        .zip(base)
        .map(|(x, y)| f64::from(x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let norm = base
        .iter()
        .map(|x| f64::from(*x).powi(2))
        .sum::<f64>()
        .sqrt();
    diff / (norm + 1e-6)
}
