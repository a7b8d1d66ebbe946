//! The one loop that plays a policy in simulated environments. N environments step in lockstep
//! (each on its own scoped thread when more than one is live); the policy is asked once per step
//! for the whole batch of live environments (where batched inference will go); every episode
//! comes back with its return, length, success and residual norm ratio (RNR), computed here only.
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

struct Slot {
    obs: Vec<f32>,
    base: Option<Vec<f32>>,
    exec: ChunkExecutor,
    live: bool,
    result: EpisodeResult,
}

/// Plays one episode per spec, `envs.len()` at a time (spec `k` of a batch on `envs[k]`);
/// results come back in spec order. With `base`, each environment's [`ChunkExecutor`] (seeded
/// by `chunk_seed`) plans the base action the driver sees. A policy error aborts; an environment
/// error ends only its episode (`error` set); a failed reset is a failed episode of 0 steps.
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
    let mut run = Run { base, driver, cfg };
    let mut out = Vec::with_capacity(specs.len());
    for batch in specs.chunks(envs.len()) {
        out.extend(run.batch(&mut envs[..batch.len()], batch)?);
    }
    Ok(out)
}

/// What plays every batch of one [`run_episodes`] call.
struct Run<'a> {
    base: Option<&'a dyn BaseActor>,
    driver: &'a mut dyn Driver,
    cfg: &'a RunnerConfig,
}

fn plan(
    exec: &mut ChunkExecutor,
    base: &dyn BaseActor,
    obs: &[f32],
    action_dim: usize,
) -> Result<Vec<f32>> {
    let b = exec.next_action(base, obs)?;
    dim_check("base action", action_dim, b.len())?;
    Ok(b)
}

impl Run<'_> {
    fn batch<E: Environment + Send>(
        &mut self,
        envs: &mut [E],
        specs: &[EpisodeSpec],
    ) -> Result<Vec<EpisodeResult>> {
        let (base, cfg) = (self.base, self.cfg);
        let driver = &mut *self.driver;
        let mut slots = Vec::with_capacity(specs.len());
        for (env, spec) in envs.iter_mut().zip(specs) {
            let mut exec = ChunkExecutor::new(cfg.n_action_steps, spec.chunk_seed);
            let mut result = EpisodeResult {
                spec: *spec,
                success: false,
                steps: 0,
                ret: 0.0,
                rnr_sum: 0.0,
                all_actions_finite: true,
                error: None,
            };
            let (obs, base_action) = match env.reset(spec.env_seed) {
                Ok(obs) => {
                    dim_check("reset observation", env.obs_dim(), obs.len())?;
                    let b = base
                        .map(|b| plan(&mut exec, b, &obs, env.action_dim()))
                        .transpose()?;
                    (obs, b)
                }
                Err(e) => {
                    result.error = Some(e);
                    (Vec::new(), None)
                }
            };
            slots.push(Slot {
                live: result.error.is_none(),
                obs,
                base: base_action,
                exec,
                result,
            });
        }
        loop {
            let live: Vec<usize> = (0..slots.len()).filter(|&i| slots[i].live).collect();
            if live.is_empty() {
                break;
            }
            let rows: Vec<Row<'_>> = live
                .iter()
                .map(|&i| Row {
                    env: i,
                    obs: &slots[i].obs,
                    base: slots[i].base.as_deref(),
                })
                .collect();
            let chosen = driver.act(&rows)?;
            if chosen.len() != rows.len() {
                return Err(Error::Invalid(format!(
                    "the driver returned {} actions for {} environments",
                    chosen.len(),
                    rows.len()
                )));
            }
            let mut actions: Vec<Option<Vec<f32>>> = vec![None; slots.len()];
            for (&i, a) in live.iter().zip(chosen) {
                let s = &mut slots[i];
                if let Some(b) = &s.base {
                    s.result.rnr_sum += rnr(&a, b);
                }
                s.result.all_actions_finite &= a.iter().all(|x| x.is_finite());
                actions[i] = Some(a);
            }
            let stepped = step_envs(envs, &actions)?;
            let mut results: Vec<(usize, StepResult, Option<EnvError>)> = Vec::new();
            for (i, r) in stepped.into_iter().enumerate() {
                let Some(r) = r else { continue };
                match r {
                    Ok(r) => {
                        dim_check("step observation", envs[i].obs_dim(), r.obs.len())?;
                        results.push((i, r, None));
                    }
                    Err(e) => {
                        let r = StepResult {
                            obs: slots[i].obs.clone(),
                            reward: 0.0,
                            success: false,
                            done: true,
                        };
                        results.push((i, r, Some(e)));
                    }
                }
            }
            let mut ended = Vec::with_capacity(results.len());
            let mut next_base = Vec::with_capacity(results.len());
            for (i, r, _) in &results {
                let s = &mut slots[*i];
                s.result.steps += 1;
                s.result.ret += f64::from(r.reward);
                let end = r.done || s.result.steps >= cfg.max_steps;
                let wanted = !end || (cfg.plan_after_time_limit && !r.success);
                next_base.push(match base {
                    Some(b) if wanted => Some(plan(&mut s.exec, b, &r.obs, envs[*i].action_dim())?),
                    _ => None,
                });
                ended.push(end);
            }
            let views: Vec<Stepped<'_>> = results
                .iter()
                .zip(&ended)
                .zip(&next_base)
                .map(|(((i, r, e), &end), nb)| Stepped {
                    env: *i,
                    obs: &slots[*i].obs,
                    base: slots[*i].base.as_deref(),
                    action: actions[*i].as_deref().unwrap_or(&[]),
                    result: r,
                    ended: end,
                    next_base: nb.as_deref(),
                    error: e.as_ref(),
                })
                .collect();
            driver.after_step(&views)?;
            drop(views);
            for (((i, r, e), end), nb) in results.into_iter().zip(ended).zip(next_base) {
                let s = &mut slots[i];
                if end {
                    s.live = false;
                    s.result.success = r.success;
                    s.result.error = e;
                }
                s.obs = r.obs;
                s.base = nb;
            }
        }
        Ok(slots.into_iter().map(|s| s.result).collect())
    }
}

/// Steps every env that has an action, in parallel threads when more than one does. A panic or
/// a non-finite observation or reward is an error of the whole call (a bug, not an episode end).
fn step_envs<E: Environment + Send>(
    envs: &mut [E],
    actions: &[Option<Vec<f32>>],
) -> Result<Vec<Option<Result<StepResult, EnvError>>>> {
    type Joined = std::thread::Result<Result<StepResult, EnvError>>;
    let busy = actions.iter().filter(|a| a.is_some()).count();
    let results: Vec<Option<Joined>> = if busy <= 1 {
        envs.iter_mut()
            .zip(actions)
            .map(|(e, a)| a.as_ref().map(|a| Ok(e.step(a))))
            .collect()
    } else {
        std::thread::scope(|s| {
            let handles: Vec<_> = envs
                .iter_mut()
                .zip(actions)
                .map(|(e, a)| a.as_ref().map(|a| s.spawn(move || e.step(a))))
                .collect();
            handles.into_iter().map(|h| h.map(|h| h.join())).collect()
        })
    };
    results
        .into_iter()
        .enumerate()
        .map(|(index, r)| match r {
            None => Ok(None),
            Some(Ok(Ok(r))) => {
                if r.reward.is_finite() && r.obs.iter().all(|x| x.is_finite()) {
                    Ok(Some(Ok(r)))
                } else {
                    Err(Error::Env {
                        index,
                        reason: "non-finite observation or reward".into(),
                    })
                }
            }
            Some(Ok(Err(e))) => Ok(Some(Err(e))),
            Some(Err(_)) => Err(Error::Env {
                index,
                reason: "step panicked".into(),
            }),
        })
        .collect()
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
    };

    #[test]
    fn lockstep_batches_match_one_env_at_a_time() {
        let specs = specs(7);
        let mut four: Vec<PointReach> = (0..4).map(|_| PointReach::new()).collect();
        let together = run_episodes(&mut four, &specs, Some(&Scripted), &mut Offset, &CFG).unwrap();
        let mut one = [PointReach::new()];
        let alone = run_episodes(&mut one, &specs, Some(&Scripted), &mut Offset, &CFG).unwrap();
        assert_eq!(together, alone);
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
