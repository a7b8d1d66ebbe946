//! The one loop that plays a policy in simulated environments. N environments step in lockstep
//! (on a few threads between two policy calls), an environment whose episode ends starting the
//! next one at once; the base plans the chunks of every environment that needs one in one batch
//! and the driver acts for every live environment in one call; every episode comes back with its
//! return, length, success and residual norm ratio (RNR), computed here only.
//! Evaluation, the flywheel's rollouts and players, and the residual trainer's data collection
//! all run through [`run_episodes`].

use crate::base::{BaseActor, ChunkExecutor};
use crate::env::{EnvError, Environment, StepResult};
use crate::{Error, Result, dim_check};

/// The seeds of one episode: the environment's reset seed and the base's chunk-sampling seed
/// (callers keep their own derivations of the two, so every stream stays what it was).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeSpec {
    pub env_seed: u64,
    pub chunk_seed: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunnerConfig {
    /// Episodes are cut after this many steps (a time limit, not a success).
    pub max_steps: usize,
    /// Base chunk actions executed before re-planning (the base's `n_action_steps`).
    pub n_action_steps: usize,
    /// Also plan the base's next action when an episode ends without success: the residual
    /// trainer bootstraps from it at a time limit. Evaluation leaves it off (no wasted chunk).
    pub plan_after_time_limit: bool,
    /// Threads that step (and reset) the environments between two policy calls; 1 or 0 steps
    /// them on the calling thread. Results do not depend on it.
    pub threads: usize,
}

/// One live environment as the policy sees it at a step.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    /// Index into the `envs` slice.
    pub env: usize,
    pub obs: &'a [f32],
    /// The base's action for `obs` (raw units); `None` when the runner plays without a base.
    pub base: Option<&'a [f32]>,
}

/// What the driver sees of one environment after a lockstep step.
#[derive(Debug, Clone, Copy)]
pub struct Stepped<'a> {
    pub env: usize,
    /// The observation the action was chosen at.
    pub obs: &'a [f32],
    pub base: Option<&'a [f32]>,
    pub action: &'a [f32],
    /// For an environment error: the previous observation, reward 0, no success, done — the
    /// episode ends as a time limit (see `error`).
    pub result: &'a StepResult,
    /// The episode is over: `result.done` or `max_steps` reached.
    pub ended: bool,
    /// The base's action for `result.obs`, when the episode goes on (or ended without success
    /// and [`RunnerConfig::plan_after_time_limit`] is set).
    pub next_base: Option<&'a [f32]>,
    pub error: Option<&'a EnvError>,
}

/// The policy side of the loop: actions for a batch of live environments, and an observer of
/// every lockstep step (the residual trainer stores transitions and runs its updates there).
pub trait Driver {
    /// One action per row, in row order, in raw action units.
    fn act(&mut self, rows: &[Row<'_>]) -> Result<Vec<Vec<f32>>>;

    /// Called after every lockstep step with the environments that stepped, in index order.
    fn after_step(&mut self, _stepped: &[Stepped<'_>]) -> Result<()> {
        Ok(())
    }
}

/// Plays the base's action unchanged.
#[derive(Debug, Clone, Copy, Default)]
pub struct BaseOnly;

impl Driver for BaseOnly {
    fn act(&mut self, rows: &[Row<'_>]) -> Result<Vec<Vec<f32>>> {
        rows.iter()
            .map(|r| {
                r.base
                    .map(<[f32]>::to_vec)
                    .ok_or_else(|| Error::Invalid("BaseOnly needs a base policy".into()))
            })
            .collect()
    }
}

/// One played episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeResult {
    pub spec: EpisodeSpec,
    pub success: bool,
    /// Actions sent to the environment, a step that failed with an environment error included
    /// (0 when the reset failed).
    pub steps: usize,
    /// Sum of the environment's rewards.
    pub ret: f64,
    /// Sum over the episode's actions of `rnr(action, base)`; 0 without a base.
    pub rnr_sum: f64,
    /// Every action the driver chose was finite.
    pub all_actions_finite: bool,
    /// Why the environment ended the episode early (a failure, counted as such).
    pub error: Option<EnvError>,
}

impl EpisodeResult {
    /// Mean RNR over the episode's actions.
    pub fn mean_rnr(&self) -> f64 {
        self.rnr_sum / self.steps.max(1) as f64
    }
}

/// Residual norm ratio of one step, `‖ã − a_base‖ / (‖a_base‖ + 1e-6)` in raw action units: the
/// correction actually added, relative to the base's action (the paper reports it in %).
pub fn rnr(action: &[f32], base: &[f32]) -> f64 {
    let diff = action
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

/// RNR averaged over every step of `episodes` (not the mean of the episodes' means).
pub fn mean_rnr(episodes: &[EpisodeResult]) -> f64 {
    let mut sum = 0.0;
    let mut steps = 0usize;
    for e in episodes {
        sum += e.rnr_sum;
        steps += e.steps;
    }
    sum / steps.max(1) as f64
}

/// An episode in progress on one environment.
struct Slot {
    /// Index into `specs`.
    episode: usize,
    obs: Vec<f32>,
    base: Option<Vec<f32>>,
    exec: ChunkExecutor,
    /// The action being stepped (what [`Stepped::action`] shows).
    action: Vec<f32>,
    result: EpisodeResult,
}

/// What an environment does in the next parallel phase.
#[derive(Debug, Clone, Copy)]
enum Work {
    /// Start episode `specs[k]`.
    Reset(usize),
    /// Step with its slot's `action`.
    Step,
}

enum Outcome {
    /// Episode `specs[k]` started (or failed to).
    Reset(usize, std::result::Result<Vec<f32>, EnvError>),
    Step(std::result::Result<StepResult, EnvError>),
}

fn fresh_result(spec: EpisodeSpec) -> EpisodeResult {
    EpisodeResult {
        spec,
        success: false,
        steps: 0,
        ret: 0.0,
        rnr_sum: 0.0,
        all_actions_finite: true,
        error: None,
    }
}

/// Plays one episode per spec on `envs`, all of them in lockstep: an environment whose episode
/// ends starts the next spec at the next step, until every spec has been played; results come
/// back in spec order. Between two policy calls the environments step (or reset) on
/// `cfg.threads` threads. With `base`, the runner plans the base's chunks of every environment
/// that needs one at a step in one [`BaseActor::act_chunks`] call (each from its own
/// [`ChunkExecutor`], seeded by `chunk_seed`), and the driver sees every live environment in one
/// [`Driver::act`] call. An episode depends only on its spec as long as the base and the driver
/// compute each row on its own (as [`crate::BasePolicy`] and [`crate::Combined`] do), so
/// results do not depend on `envs.len()` or the thread count (tested). A policy error aborts; an
/// environment error ends only its episode (`error` set); a failed reset is a failed episode of
/// 0 steps.
pub fn run_episodes<E: Environment + Send>(
    envs: &mut [E],
    specs: &[EpisodeSpec],
    base: Option<&dyn BaseActor>,
    driver: &mut dyn Driver,
    cfg: &RunnerConfig,
) -> Result<Vec<EpisodeResult>> {
    if envs.is_empty() {
        return Err(Error::Invalid("need at least one environment".into()));
    }
    if cfg.max_steps == 0 {
        return Err(Error::Invalid("episodes need at least one step".into()));
    }
    let mut results: Vec<Option<EpisodeResult>> = vec![None; specs.len()];
    let mut slots: Vec<Option<Slot>> = (0..envs.len()).map(|_| None).collect();
    let mut work: Vec<Option<Work>> = (0..envs.len()).map(|_| None).collect();
    let mut next = 0usize;
    loop {
        for (w, slot) in work.iter_mut().zip(&slots) {
            if slot.is_none() && w.is_none() && next < specs.len() {
                *w = Some(Work::Reset(next));
                next += 1;
            }
        }
        if work.iter().all(Option::is_none) {
            break;
        }
        let actions: Vec<&[f32]> = slots
            .iter()
            .map(|s| s.as_ref().map_or(&[][..], |s| s.action.as_slice()))
            .collect();
        let outcomes = run_work(envs, &mut work, &actions, specs, cfg.threads)?;

        // Resets start slots; steps end or continue them.
        let mut started = Vec::new();
        let mut stepped: Vec<(usize, StepResult, Option<EnvError>)> = Vec::new();
        for (i, o) in outcomes.into_iter().enumerate() {
            match o {
                None => {}
                Some(Outcome::Reset(k, Ok(obs))) => {
                    dim_check("reset observation", envs[i].obs_dim(), obs.len())?;
                    slots[i] = Some(Slot {
                        episode: k,
                        obs,
                        base: None,
                        exec: ChunkExecutor::new(cfg.n_action_steps, specs[k].chunk_seed),
                        action: Vec::new(),
                        result: fresh_result(specs[k]),
                    });
                    started.push(i);
                }
                Some(Outcome::Reset(k, Err(e))) => {
                    let mut r = fresh_result(specs[k]);
                    r.error = Some(e);
                    results[k] = Some(r);
                }
                Some(Outcome::Step(Ok(r))) => {
                    dim_check("step observation", envs[i].obs_dim(), r.obs.len())?;
                    stepped.push((i, r, None));
                }
                Some(Outcome::Step(Err(e))) => {
                    let obs = slots[i].as_ref().map(|s| s.obs.clone()).unwrap_or_default();
                    let r = StepResult {
                        obs,
                        reward: 0.0,
                        success: false,
                        done: true,
                    };
                    stepped.push((i, r, Some(e)));
                }
            }
        }
        let mut ended = Vec::with_capacity(stepped.len());
        // Where each environment needs the base's action: a new episode at its first
        // observation, a going one (or one the trainer bootstraps from) at the step's.
        let mut plan_at: Vec<Option<&[f32]>> = vec![None; envs.len()];
        for (i, r, _) in &stepped {
            let s = slots[*i].as_mut().ok_or_else(|| no_slot(*i))?;
            s.result.steps += 1;
            s.result.ret += f64::from(r.reward);
            let end = r.done || s.result.steps >= cfg.max_steps;
            if !end || (cfg.plan_after_time_limit && !r.success) {
                plan_at[*i] = Some(&r.obs);
            }
            ended.push(end);
        }
        let mut planned: Vec<Option<Vec<f32>>> = vec![None; envs.len()];
        if let Some(b) = base {
            let due = slots
                .iter_mut()
                .enumerate()
                .filter_map(|(i, s)| {
                    let Slot { obs, exec, .. } = s.as_mut()?;
                    let at = if started.contains(&i) {
                        Some(obs.as_slice())
                    } else {
                        plan_at[i]
                    };
                    Some((i, exec, at?))
                })
                .collect();
            for (i, a) in plan_actions(due, b)? {
                dim_check("base action", envs[i].action_dim(), a.len())?;
                planned[i] = Some(a);
            }
        }
        for &i in &started {
            if let Some(s) = slots[i].as_mut() {
                s.base = planned[i].take();
            }
        }
        if !stepped.is_empty() {
            let views: Vec<Stepped<'_>> = stepped
                .iter()
                .zip(&ended)
                .filter_map(|((i, r, e), &end)| {
                    let s = slots[*i].as_ref()?;
                    Some(Stepped {
                        env: *i,
                        obs: &s.obs,
                        base: s.base.as_deref(),
                        action: &s.action,
                        result: r,
                        ended: end,
                        next_base: planned[*i].as_deref(),
                        error: e.as_ref(),
                    })
                })
                .collect();
            driver.after_step(&views)?;
        }
        for ((i, r, e), end) in stepped.into_iter().zip(ended) {
            if end {
                if let Some(mut s) = slots[i].take() {
                    s.result.success = r.success;
                    s.result.error = e;
                    results[s.episode] = Some(s.result);
                }
            } else if let Some(s) = slots[i].as_mut() {
                s.obs = r.obs;
                s.base = planned[i].take();
            }
        }

        // The driver chooses the next action of every live environment at once.
        let live: Vec<usize> = (0..slots.len()).filter(|&i| slots[i].is_some()).collect();
        if live.is_empty() {
            continue;
        }
        let chosen = {
            let rows: Vec<Row<'_>> = live
                .iter()
                .filter_map(|&i| {
                    let s = slots[i].as_ref()?;
                    Some(Row {
                        env: i,
                        obs: &s.obs,
                        base: s.base.as_deref(),
                    })
                })
                .collect();
            driver.act(&rows)?
        };
        if chosen.len() != live.len() {
            return Err(Error::Invalid(format!(
                "the driver returned {} actions for {} environments",
                chosen.len(),
                live.len()
            )));
        }
        for (&i, a) in live.iter().zip(chosen) {
            let s = slots[i].as_mut().ok_or_else(|| no_slot(i))?;
            if let Some(b) = &s.base {
                s.result.rnr_sum += rnr(&a, b);
            }
            s.result.all_actions_finite &= a.iter().all(|x| x.is_finite());
            s.action = a;
            work[i] = Some(Work::Step);
        }
    }
    results
        .into_iter()
        .enumerate()
        .map(|(k, r)| r.ok_or_else(|| Error::Invalid(format!("episode {k} was never played"))))
        .collect()
}

fn no_slot(i: usize) -> Error {
    Error::Invalid(format!("environment {i} has no episode in progress"))
}

/// The base's next action for each `(env, executor, observation)`: executors whose chunk is
/// used up are planned together in one [`BaseActor::act_chunks`] call.
fn plan_actions(
    mut due: Vec<(usize, &mut ChunkExecutor, &[f32])>,
    base: &dyn BaseActor,
) -> Result<Vec<(usize, Vec<f32>)>> {
    let seeds: Vec<Option<u64>> = due.iter().map(|(_, exec, _)| exec.wants_chunk()).collect();
    let rows: Vec<&[f32]> = due
        .iter()
        .zip(&seeds)
        .filter(|(_, s)| s.is_some())
        .map(|((_, _, obs), _)| *obs)
        .collect();
    if !rows.is_empty() {
        let chunk_seeds: Vec<u64> = seeds.iter().flatten().copied().collect();
        let chunks = base.act_chunks(&rows, &chunk_seeds)?;
        if chunks.len() != rows.len() {
            return Err(Error::Invalid(format!(
                "the base returned {} chunks for {} observations",
                chunks.len(),
                rows.len()
            )));
        }
        let wanting = due.iter_mut().zip(&seeds).filter(|(_, s)| s.is_some());
        for (((_, exec, _), _), c) in wanting.zip(chunks) {
            exec.fill(c)?;
        }
    }
    due.into_iter()
        .map(|(i, exec, _)| Ok((i, exec.pop()?)))
        .collect()
}

/// Runs every environment's work (a reset or a step), on `threads` threads taking the next
/// environment as they finish one. A panic or a non-finite observation or reward is an error of
/// the whole call (a bug, not an episode end). A step takes `actions[i]`. Returns each
/// environment's outcome.
fn run_work<E: Environment + Send>(
    envs: &mut [E],
    work: &mut [Option<Work>],
    actions: &[&[f32]],
    specs: &[EpisodeSpec],
    threads: usize,
) -> Result<Vec<Option<Outcome>>> {
    use std::panic::{AssertUnwindSafe, catch_unwind};
    type Done = (usize, Work, std::thread::Result<Outcome>);
    let tasks: Vec<(usize, &mut E, Work)> = envs
        .iter_mut()
        .zip(work.iter_mut())
        .enumerate()
        .filter_map(|(i, (e, w))| w.take().map(|w| (i, e, w)))
        .collect();
    let run = |(i, env, w): (usize, &mut E, Work)| -> Done {
        let out = catch_unwind(AssertUnwindSafe(|| match w {
            Work::Reset(k) => {
                env.prepare(k);
                Outcome::Reset(k, env.reset(specs[k].env_seed))
            }
            Work::Step => Outcome::Step(env.step(actions[i])),
        }));
        (i, w, out)
    };
    let n = tasks.len();
    let threads = threads.clamp(1, n.max(1));
    let done: Vec<Done> = if threads == 1 {
        tasks.into_iter().map(run).collect()
    } else {
        let queue = std::sync::Mutex::new(tasks.into_iter());
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|_| {
                    s.spawn(|| {
                        let mut out = Vec::new();
                        loop {
                            let next = queue
                                .lock()
                                .unwrap_or_else(std::sync::PoisonError::into_inner)
                                .next();
                            match next {
                                Some(t) => out.push(run(t)),
                                None => break out,
                            }
                        }
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().unwrap_or_default())
                .collect()
        })
    };
    if done.len() != n {
        return Err(Error::Invalid("an environment worker thread died".into()));
    }
    let mut out: Vec<Option<Outcome>> = (0..envs.len()).map(|_| None).collect();
    for (index, w, o) in done {
        match o {
            Ok(Outcome::Step(Ok(r)))
                if !(r.reward.is_finite() && r.obs.iter().all(|x| x.is_finite())) =>
            {
                return Err(Error::Env {
                    index,
                    reason: "non-finite observation or reward".into(),
                });
            }
            Ok(o) => out[index] = Some(o),
            Err(_) => {
                let what = match w {
                    Work::Reset(_) => "reset",
                    Work::Step => "step",
                };
                return Err(Error::Env {
                    index,
                    reason: format!("{what} panicked"),
                });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::PointReach;

    /// PointReach's scripted base: aims at the object's nominal position.
    struct Scripted;

    impl BaseActor for Scripted {
        fn act_chunk(&self, obs: &[f32], _seed: u64) -> Result<Vec<Vec<f32>>> {
            Ok(PointReach::scripted_chunk(obs, 4))
        }
    }

    /// Base + a fixed offset that depends on the object kind: a stand-in residual with a
    /// non-zero RNR, batched like the real one.
    struct Offset;

    impl Driver for Offset {
        fn act(&mut self, rows: &[Row<'_>]) -> Result<Vec<Vec<f32>>> {
            Ok(rows
                .iter()
                .map(|r| {
                    let k = r.obs[6..].iter().position(|&x| x == 1.0).unwrap_or(0) as f32;
                    let b = r.base.unwrap();
                    vec![b[0] + 0.01 * k, b[1] - 0.02]
                })
                .collect())
        }
    }

    fn specs(n: u64) -> Vec<EpisodeSpec> {
        (0..n)
            .map(|i| EpisodeSpec {
                env_seed: 100 + i,
                chunk_seed: i,
            })
            .collect()
    }

    const CFG: RunnerConfig = RunnerConfig {
        max_steps: 10,
        n_action_steps: 2,
        plan_after_time_limit: false,
        threads: 1,
    };

    /// PointReach that logs which episodes it was prepared for.
    struct Logged(PointReach, Vec<usize>);

    impl Environment for Logged {
        fn obs_dim(&self) -> usize {
            self.0.obs_dim()
        }
        fn action_dim(&self) -> usize {
            self.0.action_dim()
        }
        fn prepare(&mut self, episode: usize) {
            self.1.push(episode);
        }
        fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
            self.0.reset(seed)
        }
        fn step(&mut self, action: &[f32]) -> Result<StepResult, EnvError> {
            self.0.step(action)
        }
    }

    #[test]
    fn lockstep_batches_match_one_env_at_a_time() {
        let specs = specs(7);
        let mut one = [PointReach::new()];
        let alone = run_episodes(&mut one, &specs, Some(&Scripted), &mut Offset, &CFG).unwrap();
        for (envs, threads) in [(4, 2), (3, 3), (7, 2), (9, 1)] {
            let mut many: Vec<Logged> = (0..envs)
                .map(|_| Logged(PointReach::new(), Vec::new()))
                .collect();
            let cfg = RunnerConfig { threads, ..CFG };
            let together =
                run_episodes(&mut many, &specs, Some(&Scripted), &mut Offset, &cfg).unwrap();
            assert_eq!(together, alone, "{envs} envs on {threads} threads");
            // Every spec was played exactly once, an environment taking the next when free.
            let mut prepared: Vec<usize> = many.iter().flat_map(|e| e.1.clone()).collect();
            prepared.sort_unstable();
            assert_eq!(prepared, (0..7).collect::<Vec<_>>());
            assert!(many.iter().take(envs.min(7)).all(|e| !e.1.is_empty()));
        }
        let together = alone.clone();
        assert_eq!(together.len(), 7);
        assert!(together.iter().all(|e| e.steps > 0 && e.rnr_sum > 0.0));
        assert!(together.iter().any(|e| e.steps < CFG.max_steps));
        assert!(together.iter().any(|e| e.steps == CFG.max_steps));
    }

    #[test]
    fn rnr_and_return_match_a_hand_computation() {
        let spec = EpisodeSpec {
            env_seed: 3,
            chunk_seed: 0,
        };
        let got = run_episodes(
            &mut [PointReach::new()],
            &[spec],
            Some(&Scripted),
            &mut Offset,
            &CFG,
        )
        .unwrap()
        .remove(0);
        // The same episode by hand: the scripted base aims at g = obs[2..4] every step.
        let mut env = PointReach::new();
        let mut obs = env.reset(3).unwrap();
        let (mut rnr_sum, mut ret, mut steps, mut success) = (0.0f64, 0.0f64, 0, false);
        for _ in 0..CFG.max_steps {
            let k = obs[6..].iter().position(|&x| x == 1.0).unwrap() as f32;
            let (bx, by) = (obs[2], obs[3]);
            let (ax, ay) = (bx + 0.01 * k, by - 0.02);
            let diff = (f64::from(ax - bx).powi(2) + f64::from(ay - by).powi(2)).sqrt();
            rnr_sum += diff / ((f64::from(bx).powi(2) + f64::from(by).powi(2)).sqrt() + 1e-6);
            let r = env.step(&[ax, ay]).unwrap();
            steps += 1;
            ret += f64::from(r.reward);
            obs = r.obs;
            if r.done {
                success = r.success;
                break;
            }
        }
        assert_eq!(
            (got.steps, got.success, got.ret, got.rnr_sum),
            (steps, success, ret, rnr_sum)
        );
        assert_eq!(got.mean_rnr(), rnr_sum / steps as f64);
        assert_eq!(mean_rnr(&[got.clone(), got.clone()]), got.mean_rnr());
    }

    #[test]
    fn base_only_has_zero_rnr_and_env_errors_end_only_their_episode() {
        let r = run_episodes(
            &mut [PointReach::new()],
            &specs(2),
            Some(&Scripted),
            &mut BaseOnly,
            &CFG,
        )
        .unwrap();
        assert!(r.iter().all(|e| e.rnr_sum == 0.0 && e.error.is_none()));

        struct Short;
        impl Driver for Short {
            fn act(&mut self, rows: &[Row<'_>]) -> Result<Vec<Vec<f32>>> {
                Ok(rows.iter().map(|_| vec![0.0]).collect())
            }
        }
        let r = run_episodes(&mut [PointReach::new()], &specs(2), None, &mut Short, &CFG).unwrap();
        for e in &r {
            assert_eq!((e.steps, e.success, e.ret), (1, false, 0.0));
            assert!(matches!(e.error, Some(EnvError::ActionDim { .. })));
        }
    }
}
