//! The residual trainer's data collection as an episode driver: the exploring combined policy
//! (one batched actor sample per step, a coin per env for progressive exploration) on the way
//! in, replay transitions, SAC updates and progress reports on the way out of every step.

use std::time::Instant;

use rand::Rng;

use super::config::exploration_probability;
use super::trainer::{ResidualProgress, ResidualTrainer};
use crate::Result;
use crate::episode::{Driver, Row, Stepped};
use crate::net::{normal_tensor, rows_tensor, to_vec};
use crate::replay::Transition;

/// One round of collection (every env plays one episode) on `trainer`.
pub(super) struct Collect<'t, 'p> {
    pub(super) trainer: &'t mut ResidualTrainer,
    /// Each env's return this round, accumulated in f32 as the recent-episode window keeps it.
    pub(super) returns: Vec<f32>,
    /// Each env's action of this step in the base's normalised space (what the replay stores).
    pub(super) combined_n: Vec<Vec<f32>>,
    pub(super) next_log: u64,
    pub(super) start: Instant,
    pub(super) steps_at_start: u64,
    pub(super) progress: &'p mut dyn FnMut(&ResidualProgress),
}

impl Driver for Collect<'_, '_> {
    fn act(&mut self, rows: &[Row<'_>]) -> Result<Vec<Vec<f32>>> {
        let t = &mut *self.trainer;
        let cfg = &t.policy.cfg;
        let (o, a) = (t.policy.obs_dim, t.policy.action_dim);
        let eps = exploration_probability(
            t.counters.env_steps,
            cfg.exploration_start,
            cfg.exploration_full,
        );
        let mut residuals: Vec<Vec<f32>> = vec![vec![0.0; a]; rows.len()];
        if eps > 0.0 {
            let obs_n = rows
                .iter()
                .map(|r| t.policy.normalize_obs(r.obs))
                .collect::<Result<Vec<_>>>()?;
            let rows_n: Vec<&[f32]> = obs_n.iter().map(Vec::as_slice).collect();
            let device = t.policy.vs.device();
            let obs_t = rows_tensor(&rows_n, o, device);
            let noise = normal_tensor(&mut t.rng, &[rows_n.len() as i64, a as i64], device);
            let da = to_vec(&tch::no_grad(|| t.policy.actor.sample(&obs_t, &noise).0))?;
            for (k, residual) in residuals.iter_mut().enumerate() {
                if t.rng.random::<f64>() < eps {
                    *residual = da[k * a..(k + 1) * a].to_vec();
                }
            }
        }
        let mut actions = Vec::with_capacity(rows.len());
        for (r, d) in rows.iter().zip(&residuals) {
            let base = r.base.ok_or_else(|| {
                crate::Error::Invalid("residual training needs a base policy".into())
            })?;
            let c: Vec<f32> = t
                .policy
                .norm
                .action
                .normalize(base)?
                .iter()
                .zip(d)
                .map(|(b, d)| b + cfg.residual_scale * d)
                .collect();
            actions.push(t.policy.norm.action.denormalize(&c)?);
            self.combined_n[r.env] = c;
        }
        Ok(actions)
    }

    fn after_step(&mut self, stepped: &[Stepped<'_>]) -> Result<()> {
        let t = &mut *self.trainer;
        let cfg = t.policy.cfg.clone();
        for s in stepped {
            let r = s.result;
            self.returns[s.env] += r.reward;
            let terminal = s.ended && r.success;
            let base = s.base.unwrap_or(&[]);
            // A terminal's next base action is never used (mask 0), so the runner did not plan it.
            let next_raw = if terminal {
                base
            } else {
                s.next_base.unwrap_or(&[])
            };
            t.buffer.push(&Transition {
                obs: &t.policy.normalize_obs(s.obs)?,
                base: &t.policy.norm.action.normalize(base)?,
                action: &self.combined_n[s.env],
                reward: if terminal {
                    r.reward + cfg.success_bonus as f32
                } else {
                    r.reward
                },
                mask: if terminal { 0.0 } else { 1.0 },
                next_obs: &t.policy.normalize_obs(&r.obs)?,
                next_base: &t.policy.norm.action.normalize(next_raw)?,
            })?;
            t.counters.env_steps += 1;
            t.counters.since_train += 1;
            if s.ended {
                t.counters.episodes += 1;
                t.recent.push_back((r.success, self.returns[s.env]));
                if t.recent.len() > 100 {
                    t.recent.pop_front();
                }
            }
        }
        while t.counters.since_train >= cfg.train_freq {
            t.counters.since_train -= cfg.train_freq;
            if t.counters.env_steps >= cfg.learning_starts {
                for _ in 0..cfg.updates_per_round() {
                    t.last_losses = t.update()?;
                }
            }
        }
        if t.counters.env_steps >= self.next_log {
            self.next_log += cfg.log_every_steps;
            (self.progress)(&t.progress_point(self.start, self.steps_at_start));
        }
        Ok(())
    }
}
