//! Evaluation of a trained residual: the base alone and base + deterministic residual play the
//! same seeds; success rates, returns and the residual norm ratio.

use serde::{Deserialize, Serialize};

use super::policy::ResidualPolicy;
use super::trainer::{check_envs, step_envs};
use crate::base::{BaseActor, ChunkExecutor, mix_seed};
use crate::env::Environment;
use crate::{Result, dim_check};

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

struct EpisodeOutcome {
    success: bool,
    ret: f64,
    rnr_sum: f64,
    steps: usize,
}

/// Plays `seeds.len()` episodes (a batch of at most `envs.len()`) in lockstep, with the base
/// alone or with the deterministic residual on top.
fn rollout(
    envs: &mut [Box<dyn Environment + Send>],
    base: &dyn BaseActor,
    residual: Option<&ResidualPolicy>,
    policy: &ResidualPolicy,
    seeds: &[u64],
) -> Result<Vec<EpisodeOutcome>> {
    let cfg = &policy.cfg;
    let mut obs = Vec::new();
    let mut execs = Vec::new();
    let mut outcome: Vec<EpisodeOutcome> = Vec::new();
    let mut active = Vec::new();
    for (env, &seed) in envs.iter_mut().zip(seeds) {
        let o = env.reset(seed);
        dim_check("reset observation", policy.obs_dim, o.len())?;
        obs.push(o);
        execs.push(ChunkExecutor::new(cfg.n_action_steps, mix_seed(seed, 7)));
        outcome.push(EpisodeOutcome {
            success: false,
            ret: 0.0,
            rnr_sum: 0.0,
            steps: 0,
        });
        active.push(true);
    }
    while active.iter().any(|&x| x) {
        let mut actions: Vec<Option<Vec<f32>>> = vec![None; envs.len()];
        for i in 0..obs.len() {
            if !active[i] {
                continue;
            }
            let b = execs[i].next_action(base, &obs[i])?;
            let act = match residual {
                Some(r) => {
                    let c = r.combine(&obs[i], &b)?;
                    let diff: f64 = c
                        .iter()
                        .zip(&b)
                        .map(|(x, y)| ((x - y) as f64).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    let norm: f64 = b.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
                    outcome[i].rnr_sum += diff / (norm + 1e-6);
                    c
                }
                None => b,
            };
            actions[i] = Some(act);
        }
        for (i, r) in step_envs(envs, &actions)?.into_iter().enumerate() {
            let Some(r) = r else { continue };
            let out = &mut outcome[i];
            out.steps += 1;
            out.ret += r.reward as f64;
            if r.done || out.steps >= cfg.max_episode_steps {
                active[i] = false;
                out.success = r.success;
            }
            obs[i] = r.obs;
        }
    }
    Ok(outcome)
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
    let seeds: Vec<u64> = (0..episodes as u64).map(|i| mix_seed(seed, i)).collect();
    let mut base_out = Vec::new();
    let mut comb_out = Vec::new();
    for batch in seeds.chunks(envs.len()) {
        base_out.extend(rollout(envs, base, None, policy, batch)?);
        comb_out.extend(rollout(envs, base, Some(policy), policy, batch)?);
    }
    let n = episodes.max(1) as f64;
    let rate = |v: &[EpisodeOutcome]| v.iter().filter(|e| e.success).count() as f64 / n;
    let ret = |v: &[EpisodeOutcome]| v.iter().map(|e| e.ret).sum::<f64>() / n;
    let steps: usize = comb_out.iter().map(|e| e.steps).sum();
    Ok(EvalReport {
        episodes,
        base_success_rate: rate(&base_out),
        combined_success_rate: rate(&comb_out),
        base_mean_return: ret(&base_out),
        combined_mean_return: ret(&comb_out),
        mean_rnr: comb_out.iter().map(|e| e.rnr_sum).sum::<f64>() / steps.max(1) as f64,
    })
}
