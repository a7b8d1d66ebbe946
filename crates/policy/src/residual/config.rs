//! The residual stage's hyper-parameters (paper Table "SAC Residual Policy Training") and the two
//! schedules derived from them: the success bonus and progressive exploration.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// SAC and residual-strategy hyper-parameters (paper Table "SAC Residual Policy Training").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualConfig {
    /// Hidden widths of the actor and of each critic.
    pub hidden: Vec<usize>,
    /// α in `ã = a_base + α·Δa`, in normalised action units (Δa ∈ [-1, 1]).
    pub residual_scale: f32,
    pub gamma: f64,
    pub tau: f64,
    /// Learning rate of actor, critics and entropy coefficient.
    pub lr: f64,
    pub init_entropy_coef: f64,
    pub autotune_entropy: bool,
    pub batch_size: usize,
    /// Environment transitions before the first gradient update.
    pub learning_starts: u64,
    /// Environment transitions (summed over all envs) between training rounds.
    pub train_freq: u64,
    /// Gradient updates per environment transition; a round runs `train_freq × utd` updates.
    pub utd: f64,
    pub max_grad_norm: f64,
    /// Environment transitions of the whole run (summed over all envs).
    pub total_steps: u64,
    /// Only the base acts before this many transitions…
    pub exploration_start: u64,
    /// …then the residual is applied with a probability rising linearly to 1 here.
    pub exploration_full: u64,
    pub buffer_capacity: usize,
    /// Transitions per replay segment file in checkpoints.
    pub buffer_segment: usize,
    /// A checkpoint is written at the first round boundary after this many new episodes.
    pub checkpoint_every_episodes: u64,
    /// Base chunk actions executed before re-planning (the base's `n_action_steps`).
    pub n_action_steps: usize,
    /// Episodes longer than this are cut (treated as a time limit).
    pub max_episode_steps: usize,
    pub eval_episodes: usize,
    pub log_every_steps: u64,
    pub seed: u64,
    /// Added to the reward of a transition that ends its episode in success (the training
    /// reward only; reported returns are the environment's). Success ends the episode, so
    /// without it a shaped reward that is positive while the task is nearly done (grasp: up to
    /// 21 per step with the object held just under the success height) is worth more when the
    /// policy never finishes. `r_max / (1 − γ)` makes succeeding worth at least as much as any
    /// way of staying in the episode; 0 turns it off.
    #[serde(default)]
    pub success_bonus: f64,
    /// β of the actor's pull toward the base: the actor minimises
    /// `(α·log π − Q) / mean|Q| + β·‖Δa‖²` (TD3+BC's normalisation). With few transitions the
    /// critic's gradient in Δa is mostly noise, and without the pull SAC's mean drifts to
    /// saturation (|Δa| ≈ 0.9 on every dim after 1 200 updates in grasp's iteration 3, which
    /// knocked the object off the table); with it Δa moves only where Q's slope is consistently
    /// larger than `2β·Δa` of its scale. 0 = plain SAC (the paper's); `paper()` has 0.3.
    #[serde(default)]
    pub residual_penalty: f64,
}

impl ResidualConfig {
    /// The paper's values except the run length: 1.5 M transitions are 300 k updates at batch
    /// 1024, ≈8 h on 2 CPU cores (≈0.1 s per update measured) per iteration and task. 50 k keep
    /// the schedule (progressive exploration is over at 10 k, then 40 k steps with the full
    /// residual) at ≈17 min of updates. `paper_gpu()` has the paper's 1.5 M.
    pub fn paper() -> Self {
        ResidualConfig {
            hidden: vec![256, 256, 256],
            residual_scale: 0.1,
            gamma: 0.97,
            tau: 0.01,
            lr: 1e-4,
            init_entropy_coef: 0.2,
            autotune_entropy: true,
            batch_size: 1024,
            learning_starts: 300,
            train_freq: 5,
            utd: 0.2,
            max_grad_norm: 10.0,
            total_steps: 50_000,
            exploration_start: 1_500,
            exploration_full: 10_000,
            buffer_capacity: 1_000_000,
            buffer_segment: 16_384,
            checkpoint_every_episodes: 10,
            n_action_steps: 8,
            max_episode_steps: 10_000,
            eval_episodes: 50,
            log_every_steps: 1_000,
            seed: 0,
            success_bonus: 0.0,
            // Not in the paper (its 1.5 M transitions average the critic's noise out): at
            // 6 000, plain SAC took grasp's T_O(3) from 56.4 % to 0 %, β = 0.1 to 47.3 %,
            // β = 0.3 to 58.2 % (RESULTS.md).
            residual_penalty: 0.3,
        }
    }

    pub fn paper_gpu() -> Self {
        ResidualConfig {
            total_steps: 1_500_000,
            ..Self::paper()
        }
    }

    /// Seconds on CPU, for tests and `--preset smoke` pipelines: small networks and batches, a
    /// higher learning rate, one update per transition, and exploration compressed to
    /// 100 → 500 steps. Solves the `PointReach` toy task in ≈1 200 transitions.
    pub fn smoke() -> Self {
        ResidualConfig {
            hidden: vec![64, 64],
            lr: 3e-3,
            batch_size: 128,
            learning_starts: 100,
            train_freq: 1,
            utd: 1.0,
            total_steps: 1_200,
            exploration_start: 100,
            exploration_full: 500,
            buffer_capacity: 50_000,
            buffer_segment: 4_096,
            checkpoint_every_episodes: 20,
            eval_episodes: 40,
            log_every_steps: 200,
            ..Self::paper()
        }
    }

    /// Gradient updates per training round.
    pub fn updates_per_round(&self) -> u64 {
        (self.train_freq as f64 * self.utd).round() as u64
    }

    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::Config(m.to_string()));
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad("hidden widths must be non-empty and positive");
        }
        if self.batch_size == 0 || self.train_freq == 0 || self.log_every_steps == 0 {
            return bad("batch_size, train_freq and log_every_steps must be positive");
        }
        if !(0.0..=1.0).contains(&self.tau) || !(0.0..=1.0).contains(&self.gamma) {
            return bad("tau and gamma must lie in [0, 1]");
        }
        if self.lr.is_nan()
            || self.lr <= 0.0
            || self.init_entropy_coef.is_nan()
            || self.init_entropy_coef <= 0.0
            || self.utd.is_nan()
            || self.utd < 0.0
        {
            return bad("lr and init_entropy_coef must be positive, utd non-negative");
        }
        if !(self.residual_scale.is_finite() && self.residual_scale >= 0.0) {
            return bad("residual_scale must be finite and non-negative");
        }
        if self.exploration_full < self.exploration_start {
            return bad("exploration_full must not precede exploration_start");
        }
        if self.n_action_steps == 0 || self.max_episode_steps == 0 {
            return bad("n_action_steps and max_episode_steps must be positive");
        }
        if self.buffer_capacity == 0 || self.buffer_segment == 0 {
            return bad("buffer capacity and segment must be positive");
        }
        if !(self.success_bonus.is_finite() && self.success_bonus >= 0.0) {
            return bad("success_bonus must be finite and non-negative");
        }
        if !(self.residual_penalty.is_finite() && self.residual_penalty >= 0.0) {
            return bad("residual_penalty must be finite and non-negative");
        }
        Ok(())
    }
}

/// The success bonus `r_max / (1 − γ)` for a task whose per-step reward is at most `r_max`:
/// the discounted return of earning `r_max` forever, so that ending the episode in success is
/// never worth less than any way of staying in it.
pub fn success_bonus(max_step_reward: f64, gamma: f64) -> f64 {
    if gamma < 1.0 {
        max_step_reward.max(0.0) / (1.0 - gamma)
    } else {
        0.0
    }
}

/// Probability that the residual is applied at global transition `step` (paper: 0 before
/// 1 500, linear to 1 at 10 000).
pub fn exploration_probability(step: u64, start: u64, full: u64) -> f64 {
    if step < start {
        0.0
    } else if full <= start {
        1.0
    } else {
        ((step - start) as f64 / (full - start) as f64).min(1.0)
    }
}
