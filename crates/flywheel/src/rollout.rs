//! Evaluation by rollouts: a base policy, alone or with a residual on top, plays seeded episodes in
//! one [`Environment`] through the policy crate's episode runner (`dexfly train eval`'s
//! measurement). `dexfly_policy::evaluate` needs a residual; this also measures the base alone.

use dexfly_policy::{
    BaseActor, BaseOnly, Combined, Environment, EpisodeSpec, ResidualPolicy, RunnerConfig,
    mean_rnr, run_episodes,
};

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
/// given) in `env`, one after the other. Actions must have `env.action_dim()` values; a policy
/// error aborts, a simulator error ends its episode as a failure.
pub fn rollout(
    env: &mut (dyn Environment + Send),
    base: &dyn BaseActor,
    residual: Option<&ResidualPolicy>,
    cfg: &RolloutConfig,
) -> Result<RolloutReport> {
    if cfg.episodes == 0 || cfg.max_steps == 0 {
        return Err(Error::Invalid(
            "a rollout needs at least one episode and one step".into(),
        ));
    }
    let specs: Vec<EpisodeSpec> = (0..cfg.episodes as u64)
        .map(|i| {
            let seed = cfg.seed.wrapping_add(i);
            // Chunk noise gets its own stream so it does not repeat the simulator's seed.
            EpisodeSpec {
                env_seed: seed,
                chunk_seed: seed ^ 0x9e37_79b9_7f4a_7c15,
            }
        })
        .collect();
    let rc = RunnerConfig {
        max_steps: cfg.max_steps,
        n_action_steps: cfg.n_action_steps,
        plan_after_time_limit: false,
        threads: 1,
    };
    let mut envs = [env];
    let played = match residual {
        Some(r) => run_episodes(&mut envs, &specs, Some(base), &mut Combined(r), &rc)?,
        None => run_episodes(&mut envs, &specs, Some(base), &mut BaseOnly, &rc)?,
    };
    let per_episode: Vec<EpisodeStats> = played
        .iter()
        .map(|e| EpisodeStats {
            seed: e.spec.env_seed,
            success: e.success,
            steps: e.steps,
            ret: e.ret,
            rnr: if residual.is_some() {
                e.mean_rnr()
            } else {
                0.0
            },
        })
        .collect();
    let n = per_episode.len() as f64;
    let successes = per_episode.iter().filter(|e| e.success).count();
    let total_steps: usize = per_episode.iter().map(|e| e.steps).sum();
    Ok(RolloutReport {
        episodes: per_episode.len(),
        successes,
        success_rate: successes as f64 / n,
        mean_steps: total_steps as f64 / n,
        mean_return: per_episode.iter().map(|e| e.ret).sum::<f64>() / n,
        mean_rnr: residual.map(|_| mean_rnr(&played)),
        all_actions_finite: played.iter().all(|e| e.all_actions_finite),
        per_episode,
    })
}
