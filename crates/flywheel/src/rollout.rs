//! Evaluation by rollouts: a base policy, alone or with a residual on top, plays seeded episodes in
//! an [`Environment`] (the flywheel's `T_O` measurement and the residual stage's before/after).
//! `dexfly_policy::evaluate` needs a residual; this loop also measures the base alone.

use dexfly_policy::{BaseActor, ChunkExecutor, Environment, ResidualPolicy};

use crate::player::rnr;
use crate::{Error, Result};

/// What to play: episodes get seeds `seed, seed + 1, …` (a [`crate::SimEnv`] cycles its
/// scenarios with them), and each is cut after `max_steps` control steps.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutConfig {
    pub episodes: usize,
    pub seed: u64,
    /// Base chunk actions executed before re-planning (the base's `n_action_steps`).
    pub n_action_steps: usize,
    pub max_steps: usize,
}

/// One played episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeStats {
    pub seed: u64,
    pub success: bool,
    pub steps: usize,
    pub ret: f64,
    /// Mean `‖ã − a_base‖ / (‖a_base‖ + 1e-6)` over the episode's steps; 0 without a residual.
    pub rnr: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RolloutReport {
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    pub mean_steps: f64,
    pub mean_return: f64,
    /// Residual norm ratio averaged over every step (`None` for the base alone), as
    /// `dexfly_policy::evaluate` computes it.
    pub mean_rnr: Option<f64>,
    /// Every action sent to the environment was finite.
    pub all_actions_finite: bool,
    pub per_episode: Vec<EpisodeStats>,
}

/// Plays `cfg.episodes` episodes of `base` (plus `residual`'s deterministic correction when
/// given) in `env`. Actions must have `env.action_dim()` values; a policy error aborts.
pub fn rollout(
    env: &mut dyn Environment,
    base: &dyn BaseActor,
    residual: Option<&ResidualPolicy>,
    cfg: &RolloutConfig,
) -> Result<RolloutReport> {
    if cfg.episodes == 0 || cfg.max_steps == 0 {
        return Err(Error::Invalid(
            "a rollout needs at least one episode and one step".into(),
        ));
    }
    let mut per_episode = Vec::with_capacity(cfg.episodes);
    let mut all_finite = true;
    let mut rnr_sum = 0.0;
    let mut total_steps = 0usize;
    for i in 0..cfg.episodes as u64 {
        let seed = cfg.seed.wrapping_add(i);
        let mut obs = env.reset(seed);
        check_dim("reset observation", env.obs_dim(), obs.len())?;
        // Chunk noise gets its own stream so it does not repeat the simulator's seed.
        let mut exec = ChunkExecutor::new(cfg.n_action_steps, seed ^ 0x9e37_79b9_7f4a_7c15);
        let mut ep = EpisodeStats {
            seed,
            success: false,
            steps: 0,
            ret: 0.0,
            rnr: 0.0,
        };
        let mut ep_rnr = 0.0;
        while ep.steps < cfg.max_steps {
            let b = exec.next_action(base, &obs)?;
            check_dim("base action", env.action_dim(), b.len())?;
            let a = match residual {
                Some(r) => {
                    let c = r.combine(&obs, &b)?;
                    ep_rnr += rnr(&c, &b);
                    c
                }
                None => b,
            };
            all_finite &= a.iter().all(|x| x.is_finite());
            let r = env.step(&a);
            ep.steps += 1;
            ep.ret += f64::from(r.reward);
            obs = r.obs;
            if r.done {
                ep.success = r.success;
                break;
            }
        }
        if residual.is_some() {
            ep.rnr = ep_rnr / ep.steps.max(1) as f64;
        }
        rnr_sum += ep_rnr;
        total_steps += ep.steps;
        per_episode.push(ep);
    }
    let n = per_episode.len() as f64;
    let successes = per_episode.iter().filter(|e| e.success).count();
    Ok(RolloutReport {
        episodes: per_episode.len(),
        successes,
        success_rate: successes as f64 / n,
        mean_steps: total_steps as f64 / n,
        mean_return: per_episode.iter().map(|e| e.ret).sum::<f64>() / n,
        mean_rnr: residual.map(|_| rnr_sum / total_steps.max(1) as f64),
        all_actions_finite: all_finite,
        per_episode,
    })
}

fn check_dim(what: &str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(Error::Invalid(format!(
            "{what} has {got} values, expected {expected}"
        )))
    }
}
