//! SAC on top of the frozen base: the trainer steps several environments in lockstep (one thread
//! each), feeds one replay buffer and runs the updates; `train_residual` is the stage's entry
//! point (train, resume, evaluate).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor, nn};

use super::config::{ResidualConfig, exploration_probability};
use super::eval::{EvalReport, evaluate};
use super::net::Critics;
use super::policy::ResidualPolicy;
use crate::base::{BaseActor, ChunkExecutor, mix_seed, seeded_init};
use crate::checkpoint::latest;
use crate::env::{Environment, StepResult};
use crate::net::{normal_tensor, param_count, rows_tensor, sorted_vars, to_vec};
use crate::normalize::Normalizers;
use crate::optim::AdamW;
use crate::replay::{ReplayBuffer, Transition};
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

struct EnvSlot {
    obs: Vec<f32>,
    obs_n: Vec<f32>,
    base_n: Vec<f32>,
    base_raw: Vec<f32>,
    exec: ChunkExecutor,
    ret: f32,
    steps: usize,
    active: bool,
}

/// Steps every env that has an action, in parallel threads when more than one does.
pub(super) fn step_envs(
    envs: &mut [Box<dyn Environment + Send>],
    actions: &[Option<Vec<f32>>],
) -> Result<Vec<Option<StepResult>>> {
    let busy = actions.iter().filter(|a| a.is_some()).count();
    let results: Vec<Option<std::thread::Result<StepResult>>> = if busy <= 1 {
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
            Some(Ok(r)) => {
                if r.reward.is_finite() && r.obs.iter().all(|x| x.is_finite()) {
                    Ok(Some(r))
                } else {
                    Err(Error::Env {
                        index,
                        reason: "non-finite observation or reward".into(),
                    })
                }
            }
            Some(Err(_)) => Err(Error::Env {
                index,
                reason: "step panicked".into(),
            }),
        })
        .collect()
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
        let device = self.policy.vs.device();
        let start = Instant::now();
        let steps_at_start = self.counters.env_steps;
        let mut next_log =
            (self.counters.env_steps / cfg.log_every_steps + 1) * cfg.log_every_steps;
        while self.counters.env_steps < stop_at {
            let round = self.counters.rounds;
            let n_envs = envs.len() as u64;
            let mut slots = Vec::with_capacity(envs.len());
            for (i, env) in envs.iter_mut().enumerate() {
                let seed = mix_seed(cfg.seed, round * n_envs + i as u64);
                let obs = env.reset(seed);
                dim_check("reset observation", o, obs.len())?;
                let mut exec = ChunkExecutor::new(cfg.n_action_steps, mix_seed(seed, 7));
                let base_raw = exec.next_action(base, &obs)?;
                dim_check("base action", a, base_raw.len())?;
                slots.push(EnvSlot {
                    obs_n: self.policy.normalize_obs(&obs)?,
                    obs,
                    base_n: self.policy.norm.action.normalize(&base_raw)?,
                    base_raw,
                    exec,
                    ret: 0.0,
                    steps: 0,
                    active: true,
                });
            }
            while slots.iter().any(|s| s.active) {
                let eps = exploration_probability(
                    self.counters.env_steps,
                    cfg.exploration_start,
                    cfg.exploration_full,
                );
                let active: Vec<usize> = (0..slots.len()).filter(|&i| slots[i].active).collect();
                let mut residuals: Vec<Vec<f32>> = vec![vec![0.0; a]; slots.len()];
                if eps > 0.0 {
                    let rows: Vec<&[f32]> =
                        active.iter().map(|&i| slots[i].obs_n.as_slice()).collect();
                    let obs_t = rows_tensor(&rows, o, device);
                    let noise =
                        normal_tensor(&mut self.rng, &[rows.len() as i64, a as i64], device);
                    let da = to_vec(&tch::no_grad(|| self.policy.actor.sample(&obs_t, &noise).0))?;
                    for (k, &i) in active.iter().enumerate() {
                        if self.rng.random::<f64>() < eps {
                            residuals[i] = da[k * a..(k + 1) * a].to_vec();
                        }
                    }
                }
                let mut actions: Vec<Option<Vec<f32>>> = vec![None; slots.len()];
                let mut combined_n: Vec<Vec<f32>> = vec![Vec::new(); slots.len()];
                for &i in &active {
                    let c: Vec<f32> = slots[i]
                        .base_n
                        .iter()
                        .zip(&residuals[i])
                        .map(|(b, d)| b + cfg.residual_scale * d)
                        .collect();
                    actions[i] = Some(self.policy.norm.action.denormalize(&c)?);
                    combined_n[i] = c;
                }
                let results = step_envs(envs, &actions)?;
                for (i, r) in results.into_iter().enumerate() {
                    let Some(r) = r else { continue };
                    dim_check("step observation", o, r.obs.len())?;
                    let slot = &mut slots[i];
                    slot.steps += 1;
                    slot.ret += r.reward;
                    let done = r.done || slot.steps >= cfg.max_episode_steps;
                    let terminal = done && r.success;
                    let next_obs_n = self.policy.normalize_obs(&r.obs)?;
                    // A terminal's next base action is never used (mask 0): skip planning it.
                    let next_raw = if terminal {
                        slot.base_raw.clone()
                    } else {
                        slot.exec.next_action(base, &r.obs)?
                    };
                    dim_check("base action", a, next_raw.len())?;
                    let next_base_n = self.policy.norm.action.normalize(&next_raw)?;
                    self.buffer.push(&Transition {
                        obs: &slot.obs_n,
                        base: &slot.base_n,
                        action: &combined_n[i],
                        reward: if terminal {
                            r.reward + cfg.success_bonus as f32
                        } else {
                            r.reward
                        },
                        mask: if terminal { 0.0 } else { 1.0 },
                        next_obs: &next_obs_n,
                        next_base: &next_base_n,
                    })?;
                    self.counters.env_steps += 1;
                    self.counters.since_train += 1;
                    slot.obs = r.obs;
                    slot.obs_n = next_obs_n;
                    slot.base_raw = next_raw;
                    slot.base_n = next_base_n;
                    if done {
                        slot.active = false;
                        self.counters.episodes += 1;
                        self.recent.push_back((r.success, slot.ret));
                        if self.recent.len() > 100 {
                            self.recent.pop_front();
                        }
                    }
                }
                while self.counters.since_train >= cfg.train_freq {
                    self.counters.since_train -= cfg.train_freq;
                    if self.counters.env_steps >= cfg.learning_starts {
                        for _ in 0..cfg.updates_per_round() {
                            self.last_losses = self.update()?;
                        }
                    }
                }
                if self.counters.env_steps >= next_log {
                    next_log += cfg.log_every_steps;
                    progress(&self.progress_point(start, steps_at_start));
                }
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

    fn progress_point(&self, start: Instant, steps_at_start: u64) -> ResidualProgress {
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
