//! Evaluation of a trained residual: the base alone and base + deterministic residual play the
//! same seeds through the episode runner; success rates, returns and the residual norm ratio.

use serde::{Deserialize, Serialize};

use super::policy::ResidualPolicy;
use super::trainer::check_envs;
use crate::Result;
use crate::base::{BaseActor, mix_seed};
use crate::env::Environment;
use crate::episode::{BaseOnly, Driver, EpisodeResult, EpisodeSpec, Row, RunnerConfig};
use crate::episode::{mean_rnr, run_episodes};

/// Success of the base alone vs the combined policy over the same episode seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    pub episodes: usize,
    pub base_success_rate: f64,
    pub combined_success_rate: f64,
    pub base_mean_return: f64,
    pub combined_mean_return: f64,
    /// Residual norm ratio `‖ã − a_base‖ / (‖a_base‖ + 1e-6)` in raw action units (the α-scaled
    /// correction actually added), averaged over every step of the combined episodes.
    pub mean_rnr: f64,
}

/// The deployed combined policy as an episode driver: the base's action plus the residual's
/// deterministic correction (tanh of the mean).
#[derive(Debug, Clone, Copy)]
pub struct Combined<'a>(pub &'a ResidualPolicy);

impl Driver for Combined<'_> {
    fn act(&mut self, rows: &[Row<'_>]) -> Result<Vec<Vec<f32>>> {
        // One forward pass for the batch, every row computed on its own (`Rows::PerRow`): the
        // actions do not depend on which other episodes share the batch.
        let obs: Vec<&[f32]> = rows.iter().map(|r| r.obs).collect();
        let base = rows
            .iter()
            .map(|r| {
                r.base
                    .ok_or_else(|| crate::Error::Invalid("the combined policy needs a base".into()))
            })
            .collect::<Result<Vec<_>>>()?;
        self.0.combine_rows(&obs, &base)
    }
}

/// Success rates of the base alone and of base + residual on the same `episodes` seeds.
pub fn evaluate(
    envs: &mut [Box<dyn Environment + Send>],
    base: &dyn BaseActor,
    policy: &ResidualPolicy,
    episodes: usize,
    seed: u64,
) -> Result<EvalReport> {
    check_envs(envs, policy.obs_dim, policy.action_dim)?;
    let specs: Vec<EpisodeSpec> = (0..episodes as u64)
        .map(|i| {
            let s = mix_seed(seed, i);
            EpisodeSpec {
                env_seed: s,
                chunk_seed: mix_seed(s, 7),
            }
        })
        .collect();
    let rc = RunnerConfig {
        max_steps: policy.cfg.max_episode_steps,
        n_action_steps: policy.cfg.n_action_steps,
        plan_after_time_limit: false,
        threads: envs.len(),
    };
    let base_out = run_episodes(envs, &specs, Some(base), &mut BaseOnly, &rc)?;
    let comb_out = run_episodes(envs, &specs, Some(base), &mut Combined(policy), &rc)?;
    let n = episodes.max(1) as f64;
    let rate = |v: &[EpisodeResult]| v.iter().filter(|e| e.success).count() as f64 / n;
    let ret = |v: &[EpisodeResult]| v.iter().map(|e| e.ret).sum::<f64>() / n;
    Ok(EvalReport {
        episodes,
        base_success_rate: rate(&base_out),
        combined_success_rate: rate(&comb_out),
        base_mean_return: ret(&base_out),
        combined_mean_return: ret(&comb_out),
        mean_rnr: mean_rnr(&comb_out),
    })
}
