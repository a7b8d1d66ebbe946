//! SAC on top of the frozen base: the trainer steps several environments in lockstep (one thread
//! each), feeds one replay buffer and runs the updates; `train_residual` is the stage's entry
//! point (train, resume, evaluate).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor, nn};

use super::collect::Collect;
use super::config::{ResidualConfig, exploration_probability};
use super::eval::{EvalReport, evaluate};
use super::net::Critics;
use super::policy::ResidualPolicy;
use crate::base::{BaseActor, mix_seed, seeded_init};
use crate::checkpoint::latest;
use crate::env::Environment;
use crate::episode::{EpisodeSpec, RunnerConfig, run_episodes};
use crate::net::{normal_tensor, param_count, sorted_vars};
use crate::normalize::Normalizers;
use crate::optim::AdamW;
use crate::replay::ReplayBuffer;
use crate::{Error, Result, dim_check};

/// Training counters; all persisted in checkpoints.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    pub env_steps: u64,
    pub episodes: u64,
    pub grad_steps: u64,
    pub rounds: u64,
    /// Transitions since the last training round.
    pub since_train: u64,
    pub episodes_at_checkpoint: u64,
}

/// Reported every `log_every_steps` transitions and at the end.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualProgress {
    pub counters: Counters,
    pub total_steps: u64,
    /// Over the last 100 training episodes (exploration included).
    pub recent_success_rate: f64,
    pub recent_mean_return: f64,
    pub critic_loss: f64,
    pub actor_loss: f64,
    pub entropy_coef: f64,
    pub exploration_probability: f64,
    pub env_steps_per_s: f64,
}

/// SAC state: actor (inside the policy), twin critics and their targets, entropy coefficient,
/// optimisers, replay buffer, RNG and counters.
#[derive(Debug)]
pub struct ResidualTrainer {
    pub(super) policy: ResidualPolicy,
    pub(super) critic_vs: nn::VarStore,
    pub(super) critics: Critics,
    pub(super) target_vs: nn::VarStore,
    pub(super) targets: Critics,
    pub(super) alpha_vs: nn::VarStore,
    pub(super) log_alpha: Tensor,
    pub(super) actor_opt: AdamW,
    pub(super) critic_opt: AdamW,
    pub(super) alpha_opt: AdamW,
    pub(crate) buffer: ReplayBuffer,
    pub(super) rng: ChaCha8Rng,
    pub(super) counters: Counters,
    pub(super) recent: VecDeque<(bool, f32)>,
    pub(super) last_losses: (f64, f64),
    pub(super) checkpoint_root: Option<PathBuf>,
    /// The published checkpoint the replay buffer's clean segments match.
    pub(super) last_checkpoint: Option<PathBuf>,
}

pub(super) fn check_envs(
    envs: &[Box<dyn Environment + Send>],
    obs_dim: usize,
    action_dim: usize,
) -> Result<()> {
    if envs.is_empty() {
        return Err(Error::Invalid("need at least one environment".into()));
    }
    for e in envs {
        dim_check("environment obs_dim", obs_dim, e.obs_dim())?;
        dim_check("environment action_dim", action_dim, e.action_dim())?;
    }
    Ok(())
}

impl ResidualTrainer {
    /// A fresh trainer; `checkpoint_root` (if any) receives `ckpt-*` directories and `LATEST`.
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        normalizers: Normalizers,
        cfg: &ResidualConfig,
        checkpoint_root: Option<PathBuf>,
    ) -> Result<Self> {
        let policy = ResidualPolicy::new(obs_dim, action_dim, normalizers, cfg)?;
        let device = policy.vs.device();
        let critic_vs = nn::VarStore::new(device);
        let critics = Critics::new(
            critic_vs.root() / "critic",
            obs_dim,
            action_dim,
            &cfg.hidden,
        );
        seeded_init(&critic_vs, mix_seed(cfg.seed, 2));
        let mut target_vs = nn::VarStore::new(device);
        let targets = Critics::new(
            target_vs.root() / "critic",
            obs_dim,
            action_dim,
            &cfg.hidden,
        );
        target_vs.copy(&critic_vs)?;
        target_vs.freeze();
        let alpha_vs = nn::VarStore::new(device);
        let log_alpha = alpha_vs.root().var_copy(
            "log_alpha",
            &Tensor::from_slice(&[cfg.init_entropy_coef.ln() as f32]),
        );
        let betas = (0.9, 0.999);
        Ok(ResidualTrainer {
            actor_opt: AdamW::new(&policy.vs, cfg.lr, betas, 0.0),
            critic_opt: AdamW::new(&critic_vs, cfg.lr, betas, 0.0),
            alpha_opt: AdamW::new(&alpha_vs, cfg.lr, betas, 0.0),
            buffer: ReplayBuffer::new(
                obs_dim,
                action_dim,
                cfg.buffer_capacity,
                cfg.buffer_segment,
            )?,
            rng: ChaCha8Rng::seed_from_u64(mix_seed(cfg.seed, 3)),
            counters: Counters::default(),
            recent: VecDeque::new(),
            last_losses: (f64::NAN, f64::NAN),
            policy,
            critic_vs,
            critics,
            target_vs,
            targets,
            alpha_vs,
            log_alpha,
            checkpoint_root,
            last_checkpoint: None,
        })
    }

    pub fn policy(&self) -> &ResidualPolicy {
        &self.policy
    }

    pub fn into_policy(self) -> ResidualPolicy {
        self.policy
    }

    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    pub fn replay_len(&self) -> usize {
        self.buffer.len()
    }

    /// Actor + critics trainable parameters.
    pub fn param_count(&self) -> usize {
        self.policy.param_count() + param_count(&self.critic_vs)
    }

    pub fn entropy_coef(&self) -> f64 {
        self.log_alpha.exp().double_value(&[0])
    }

    /// Trains until `cfg.total_steps` transitions; see [`ResidualTrainer::run_until`].
    pub fn run(
        &mut self,
        envs: &mut [Box<dyn Environment + Send>],
        base: &dyn BaseActor,
        progress: &mut dyn FnMut(&ResidualProgress),
    ) -> Result<()> {
        let total = self.policy.cfg.total_steps;
        self.run_until(envs, base, total, progress)
    }

    /// Runs rounds (every env plays one episode, in lockstep) until at least `stop_at`
    /// transitions (capped at `total_steps`). Checkpoints are only written at round boundaries,
    /// where every env is about to reset from a seed derived from the counters: restoring a
    /// checkpoint therefore restores the whole process state, and a resumed run reproduces the
    /// uninterrupted one. The last round of training always ends with a checkpoint.
    pub fn run_until(
        &mut self,
        envs: &mut [Box<dyn Environment + Send>],
        base: &dyn BaseActor,
        stop_at: u64,
        progress: &mut dyn FnMut(&ResidualProgress),
    ) -> Result<()> {
        let (o, a) = (self.policy.obs_dim, self.policy.action_dim);
        check_envs(envs, o, a)?;
        let cfg = self.policy.cfg.clone();
        let stop_at = stop_at.min(cfg.total_steps);
        let start = Instant::now();
        let steps_at_start = self.counters.env_steps;
        let mut next_log =
            (self.counters.env_steps / cfg.log_every_steps + 1) * cfg.log_every_steps;
        let rc = RunnerConfig {
            max_steps: cfg.max_episode_steps,
            n_action_steps: cfg.n_action_steps,
            plan_after_time_limit: true,
            threads: envs.len(),
        };
        while self.counters.env_steps < stop_at {
            let round = self.counters.rounds;
            let n_envs = envs.len() as u64;
            let specs: Vec<EpisodeSpec> = (0..n_envs)
                .map(|i| {
                    let seed = mix_seed(cfg.seed, round * n_envs + i);
                    EpisodeSpec {
                        env_seed: seed,
                        chunk_seed: mix_seed(seed, 7),
                    }
                })
                .collect();
            let mut collect = Collect {
                returns: vec![0.0; envs.len()],
                combined_n: vec![Vec::new(); envs.len()],
                trainer: self,
                next_log,
                start,
                steps_at_start,
                progress,
            };
            let played = run_episodes(envs, &specs, Some(base), &mut collect, &rc)?;
            next_log = collect.next_log;
            // A world that cannot even be built is a broken scenario, not an episode outcome.
            if let Some((index, e)) = played
                .iter()
                .enumerate()
                .find_map(|(i, p)| p.error.as_ref().filter(|_| p.steps == 0).map(|e| (i, e)))
            {
                return Err(Error::Env {
                    index,
                    reason: e.to_string(),
                });
            }
            self.counters.rounds += 1;
            let finished = self.counters.env_steps >= cfg.total_steps;
            let due = self.counters.episodes - self.counters.episodes_at_checkpoint
                >= cfg.checkpoint_every_episodes;
            if let Some(root) = self.checkpoint_root.clone()
                && (finished || due)
            {
                self.save_checkpoint(&root)?;
            }
        }
        progress(&self.progress_point(start, steps_at_start));
        Ok(())
    }

    pub(super) fn progress_point(&self, start: Instant, steps_at_start: u64) -> ResidualProgress {
        let cfg = &self.policy.cfg;
        let n = self.recent.len().max(1) as f64;
        ResidualProgress {
            counters: self.counters.clone(),
            total_steps: cfg.total_steps,
            recent_success_rate: self.recent.iter().filter(|r| r.0).count() as f64 / n,
            recent_mean_return: self.recent.iter().map(|r| r.1 as f64).sum::<f64>() / n,
            critic_loss: self.last_losses.0,
            actor_loss: self.last_losses.1,
            entropy_coef: self.entropy_coef(),
            exploration_probability: exploration_probability(
                self.counters.env_steps,
                cfg.exploration_start,
                cfg.exploration_full,
            ),
            env_steps_per_s: (self.counters.env_steps - steps_at_start) as f64
                / start.elapsed().as_secs_f64().max(1e-9),
        }
    }

    /// One SAC update (critics, actor, entropy coefficient, targets); returns the losses.
    pub(crate) fn update(&mut self) -> Result<(f64, f64)> {
        let cfg = &self.policy.cfg;
        let (device, a) = (self.policy.vs.device(), self.policy.action_dim as i64);
        let bsz = cfg.batch_size as i64;
        let scale = cfg.residual_scale as f64;
        let b = self.buffer.sample(&mut self.rng, cfg.batch_size, device)?;
        let alpha = self.log_alpha.exp().detach();
        let eps_next = normal_tensor(&mut self.rng, &[bsz, a], device);
        let target = tch::no_grad(|| {
            let (da, logp) = self.policy.actor.sample(&b.next_obs, &eps_next);
            let q = self.targets.min(&b.next_obs, &b.next_base, &da) - &alpha * logp;
            &b.reward + cfg.gamma * &b.mask * q
        });
        // The stored action is ã = a_base + α·Δa (normalised); the critics take Δa back.
        let da_taken = if scale > 0.0 {
            (&b.action - &b.base) / scale
        } else {
            b.action.zeros_like()
        };
        let (q1, q2) = self.critics.both(&b.obs, &b.base, &da_taken);
        let critic_loss =
            q1.mse_loss(&target, tch::Reduction::Mean) + q2.mse_loss(&target, tch::Reduction::Mean);
        self.critic_opt.zero_grad();
        critic_loss.f_backward()?;
        self.critic_opt.clip_grad_norm(cfg.max_grad_norm);
        self.critic_opt.step();

        let eps = normal_tensor(&mut self.rng, &[bsz, a], device);
        let (da, logp) = self.policy.actor.sample(&b.obs, &eps);
        let q = self.critics.min(&b.obs, &b.base, &da);
        let sac = &alpha * &logp - &q;
        let actor_loss = if cfg.residual_penalty > 0.0 {
            let q_scale = q.abs().mean(Kind::Float).detach() + 1e-6;
            let pull = da.square().sum_dim_intlist(-1, false, Kind::Float);
            sac.mean(Kind::Float) / q_scale + cfg.residual_penalty * pull.mean(Kind::Float)
        } else {
            sac.mean(Kind::Float)
        };
        self.actor_opt.zero_grad();
        actor_loss.f_backward()?;
        self.actor_opt.clip_grad_norm(cfg.max_grad_norm);
        self.actor_opt.step();

        if cfg.autotune_entropy {
            let target_entropy = -(self.policy.action_dim as f64);
            let alpha_loss =
                (self.log_alpha.exp() * -(logp.detach() + target_entropy)).mean(Kind::Float);
            self.alpha_opt.zero_grad();
            alpha_loss.f_backward()?;
            self.alpha_opt.step();
        }

        let tau = cfg.tau;
        tch::no_grad(|| {
            for ((_, mut t), (_, s)) in sorted_vars(&self.target_vs)
                .into_iter()
                .zip(sorted_vars(&self.critic_vs))
            {
                let _ = t.lerp_(&s, tau);
            }
        });
        self.counters.grad_steps += 1;
        let cl = critic_loss.double_value(&[]);
        let al = actor_loss.double_value(&[]);
        if !(cl.is_finite() && al.is_finite()) {
            return Err(Error::Invalid(format!(
                "SAC diverged at update {}",
                self.counters.grad_steps
            )));
        }
        Ok((cl, al))
    }
}

/// Trains a residual policy on top of `base`, resuming from `checkpoint_root/LATEST` when a
/// checkpoint is there (a restarted job continues instead of starting over), then evaluates base
/// vs combined on `cfg.eval_episodes` fresh seeds.
pub fn train_residual(
    envs: &mut [Box<dyn Environment + Send>],
    base: &dyn BaseActor,
    cfg: &ResidualConfig,
    checkpoint_root: Option<&Path>,
    progress: &mut dyn FnMut(&ResidualProgress),
) -> Result<(ResidualPolicy, EvalReport)> {
    let first = envs
        .first()
        .ok_or_else(|| Error::Invalid("need at least one environment".into()))?;
    let (o, a) = (first.obs_dim(), first.action_dim());
    let mut trainer = match checkpoint_root {
        Some(root) if latest(root)?.is_some() => {
            let t = ResidualTrainer::resume(root)?;
            if t.policy.cfg != *cfg {
                return Err(Error::Config(format!(
                    "checkpoint in {} was made with a different config",
                    root.display()
                )));
            }
            t
        }
        _ => {
            let norm = base
                .normalizers()
                .cloned()
                .unwrap_or_else(|| Normalizers::identity(o, a));
            ResidualTrainer::new(o, a, norm, cfg, checkpoint_root.map(Path::to_path_buf))?
        }
    };
    trainer.run(envs, base, progress)?;
    let policy = trainer.into_policy();
    let report = evaluate(
        envs,
        base,
        &policy,
        cfg.eval_episodes,
        mix_seed(cfg.seed, 1 << 40),
    )?;
    Ok((policy, report))
}
