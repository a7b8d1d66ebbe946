//! The residual policy `π_res` of each flywheel iteration: SAC on top of the frozen base policy,
//! executing `ã = a_base + α·Δa` with progressive exploration (Yuan et al., policy decorator).
//! The trainer steps several environments in lockstep (one thread each), feeds one replay
//! buffer, and checkpoints at episode-round boundaries so that a killed job resumes exactly.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor, nn, nn::Module};

pub use crate::base::BaseActor;
use crate::base::{ChunkExecutor, mix_seed, seeded_init};
use crate::checkpoint::{RngState, latest, publish, read_json, write_dir_atomically, write_json};
use crate::env::{Environment, StepResult};
use crate::net::{Activation, Mlp, normal_tensor, param_count, rows_tensor, sorted_vars, to_vec};
use crate::normalize::Normalizers;
use crate::optim::AdamW;
use crate::replay::{ReplayBuffer, ReplayMeta, Transition};
use crate::{Error, Result, check_shapes, default_device, dim_check};

const FORMAT_VERSION: u32 = 1;
/// Trainer checkpoints: 2 since the critics see (obs, a_base, Δa) instead of (obs, ã).
const TRAINER_FORMAT_VERSION: u32 = 2;
const LOG_STD_MIN: f64 = -5.0;
const LOG_STD_MAX: f64 = 2.0;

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

/// Tanh-squashed Gaussian actor: obs → Δa ∈ (-1, 1)^A.
#[derive(Debug)]
struct Actor {
    trunk: Mlp,
    mean: nn::Linear,
    log_std: nn::Linear,
}

impl Actor {
    fn new(p: nn::Path, obs_dim: usize, action_dim: usize, hidden: &[usize]) -> Actor {
        let mut sizes = vec![obs_dim];
        sizes.extend(hidden);
        let last = *sizes.last().unwrap_or(&obs_dim) as i64;
        Actor {
            trunk: Mlp::new(&p / "trunk", &sizes, Activation::Relu),
            mean: nn::linear(&p / "mean", last, action_dim as i64, Default::default()),
            log_std: nn::linear(&p / "log_std", last, action_dim as i64, Default::default()),
        }
    }

    fn heads(&self, obs: &Tensor) -> (Tensor, Tensor) {
        let h = self.trunk.forward(obs).relu();
        let log_std = self.log_std.forward(&h).tanh();
        let log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1.0);
        (self.mean.forward(&h), log_std)
    }

    /// Reparameterised sample with host noise `eps`; returns (Δa, log π(Δa) as `[B, 1]`).
    fn sample(&self, obs: &Tensor, eps: &Tensor) -> (Tensor, Tensor) {
        let (mean, log_std) = self.heads(obs);
        let u = &mean + log_std.exp() * eps;
        let a = u.tanh();
        let gauss = eps.square() * -0.5 - &log_std - 0.5 * (2.0 * std::f64::consts::PI).ln();
        let logp =
            (gauss - (1.0f64 - a.square() + 1e-6).log()).sum_dim_intlist(-1, true, Kind::Float);
        (a, logp)
    }

    fn deterministic(&self, obs: &Tensor) -> Tensor {
        self.heads(obs).0.tanh()
    }
}

/// Twin Q(s, a_base, Δa). The residual's MDP has the frozen base inside its environment: its
/// state is (s, a_base) and its action is Δa. A critic of (s, ã) alone reads value off the base's
/// action (late in an episode the base lifts and closes the hand, and those states pay), and its
/// gradient then pushed every Δa toward "higher, more closed" in every state: grasp's first
/// iteration-3 residual saturated near +0.8 on all 13 dims and stalled the hand above the object.
#[derive(Debug)]
struct Critics {
    q1: Mlp,
    q2: Mlp,
}

impl Critics {
    fn new(p: nn::Path, obs_dim: usize, action_dim: usize, hidden: &[usize]) -> Critics {
        let mut sizes = vec![obs_dim + 2 * action_dim];
        sizes.extend(hidden);
        sizes.push(1);
        Critics {
            q1: Mlp::new(&p / "q1", &sizes, Activation::Relu),
            q2: Mlp::new(&p / "q2", &sizes, Activation::Relu),
        }
    }

    fn both(&self, obs: &Tensor, base: &Tensor, da: &Tensor) -> (Tensor, Tensor) {
        let x = Tensor::cat(&[obs, base, da], 1);
        (self.q1.forward(&x), self.q2.forward(&x))
    }

    fn min(&self, obs: &Tensor, base: &Tensor, da: &Tensor) -> Tensor {
        let (a, b) = self.both(obs, base, da);
        a.minimum(&b)
    }
}

#[derive(Debug, Serialize, Deserialize)]
struct ResidualMeta {
    format_version: u32,
    obs_dim: usize,
    action_dim: usize,
    config: ResidualConfig,
    normalizers: Normalizers,
}

/// The trained residual actor plus what is needed to apply it: normalizers and scale.
#[derive(Debug)]
pub struct ResidualPolicy {
    cfg: ResidualConfig,
    obs_dim: usize,
    action_dim: usize,
    norm: Normalizers,
    vs: nn::VarStore,
    actor: Actor,
}

impl ResidualPolicy {
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        normalizers: Normalizers,
        cfg: &ResidualConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        check_shapes(obs_dim, action_dim, &normalizers)?;
        let vs = nn::VarStore::new(default_device());
        let mut actor = Actor::new(vs.root() / "actor", obs_dim, action_dim, &cfg.hidden);
        seeded_init(&vs, mix_seed(cfg.seed, 1));
        // Δa starts at exactly 0: the untrained combined policy is the base.
        tch::no_grad(|| {
            let _ = actor.mean.ws.zero_();
            if let Some(b) = actor.mean.bs.as_mut() {
                let _ = b.zero_();
            }
        });
        Ok(ResidualPolicy {
            cfg: cfg.clone(),
            obs_dim,
            action_dim,
            norm: normalizers,
            vs,
            actor,
        })
    }

    pub fn config(&self) -> &ResidualConfig {
        &self.cfg
    }

    pub fn normalizers(&self) -> &Normalizers {
        &self.norm
    }

    pub fn param_count(&self) -> usize {
        param_count(&self.vs)
    }

    fn normalize_obs(&self, obs: &[f32]) -> Result<Vec<f32>> {
        if obs.iter().any(|x| !x.is_finite()) {
            return Err(Error::Invalid("observation has non-finite values".into()));
        }
        self.norm.obs.normalize(obs)
    }

    /// Deterministic correction Δa ∈ (-1, 1)^A (tanh of the Gaussian mean) for `obs`.
    pub fn residual(&self, obs: &[f32]) -> Result<Vec<f32>> {
        let o = self.normalize_obs(obs)?;
        let x = rows_tensor(&[&o], self.obs_dim, self.vs.device());
        to_vec(&tch::no_grad(|| self.actor.deterministic(&x)))
    }

    /// `ã` in raw units: `denorm(norm(a_base) + α·Δa)`, i.e. `a_base + α·scale·Δa`.
    pub fn combine(&self, obs: &[f32], base_action: &[f32]) -> Result<Vec<f32>> {
        let da = self.residual(obs)?;
        self.apply(base_action, &da)
    }

    fn apply(&self, base_action: &[f32], da: &[f32]) -> Result<Vec<f32>> {
        dim_check("base action", self.action_dim, base_action.len())?;
        let mut n = self.norm.action.normalize(base_action)?;
        for (x, d) in n.iter_mut().zip(da) {
            *x += self.cfg.residual_scale * d;
        }
        self.norm.action.denormalize(&n)
    }

    /// `dir/residual.json` + `dir/actor.safetensors`, replacing `dir` atomically.
    pub fn save(&self, dir: &Path) -> Result<()> {
        write_dir_atomically(dir, |tmp| {
            self.vs.save(tmp.join("actor.safetensors"))?;
            write_json(&tmp.join("residual.json"), &self.meta())
        })
    }

    fn meta(&self) -> ResidualMeta {
        ResidualMeta {
            format_version: FORMAT_VERSION,
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            config: self.cfg.clone(),
            normalizers: self.norm.clone(),
        }
    }

    pub fn load(dir: &Path) -> Result<Self> {
        let meta: ResidualMeta = read_json(&dir.join("residual.json"))?;
        check_version(dir, meta.format_version)?;
        let mut p = ResidualPolicy::new(
            meta.obs_dim,
            meta.action_dim,
            meta.normalizers,
            &meta.config,
        )?;
        p.vs.load(dir.join("actor.safetensors"))?;
        Ok(p)
    }

    /// Actor weights by name, for comparing runs.
    pub fn weights(&self) -> Result<Vec<(String, Vec<f32>)>> {
        sorted_vars(&self.vs)
            .into_iter()
            .map(|(n, t)| Ok((n, to_vec(&t)?)))
            .collect()
    }
}

fn check_version(dir: &Path, v: u32) -> Result<()> {
    if v == FORMAT_VERSION {
        Ok(())
    } else {
        Err(Error::Checkpoint {
            path: dir.display().to_string(),
            reason: format!("format version {v} (expected {FORMAT_VERSION})"),
        })
    }
}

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

#[derive(Debug, Serialize, Deserialize)]
struct TrainerMeta {
    format_version: u32,
    obs_dim: usize,
    action_dim: usize,
    config: ResidualConfig,
    normalizers: Normalizers,
    counters: Counters,
    rng: RngState,
    replay: ReplayMeta,
    optim_steps: [i64; 3],
    recent: Vec<(bool, f32)>,
    last_losses: (f64, f64),
}

/// SAC state: actor (inside the policy), twin critics and their targets, entropy coefficient,
/// optimisers, replay buffer, RNG and counters.
#[derive(Debug)]
pub struct ResidualTrainer {
    policy: ResidualPolicy,
    critic_vs: nn::VarStore,
    critics: Critics,
    target_vs: nn::VarStore,
    targets: Critics,
    alpha_vs: nn::VarStore,
    log_alpha: Tensor,
    actor_opt: AdamW,
    critic_opt: AdamW,
    alpha_opt: AdamW,
    buffer: ReplayBuffer,
    rng: ChaCha8Rng,
    counters: Counters,
    recent: VecDeque<(bool, f32)>,
    last_losses: (f64, f64),
    checkpoint_root: Option<PathBuf>,
    /// The published checkpoint the replay buffer's clean segments match.
    last_checkpoint: Option<PathBuf>,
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
fn step_envs(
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

fn check_envs(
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

    /// Restores the checkpoint `root/LATEST` names; later checkpoints go to `root` too.
    pub fn resume(root: &Path) -> Result<Self> {
        let dir = latest(root)?.ok_or_else(|| Error::Checkpoint {
            path: root.display().to_string(),
            reason: "no LATEST checkpoint".into(),
        })?;
        let meta: TrainerMeta = read_json(&dir.join("trainer.json"))?;
        if meta.format_version != TRAINER_FORMAT_VERSION {
            return Err(Error::Checkpoint {
                path: dir.display().to_string(),
                reason: format!(
                    "trainer format version {} (expected {TRAINER_FORMAT_VERSION}); \
                     start the residual again without --resume",
                    meta.format_version
                ),
            });
        }
        let mut t = ResidualTrainer::new(
            meta.obs_dim,
            meta.action_dim,
            meta.normalizers,
            &meta.config,
            Some(root.to_path_buf()),
        )?;
        t.policy.vs.load(dir.join("actor.safetensors"))?;
        t.critic_vs.load(dir.join("critic.safetensors"))?;
        t.target_vs.load(dir.join("target.safetensors"))?;
        t.alpha_vs.load(dir.join("alpha.safetensors"))?;
        let moments: std::collections::HashMap<_, _> =
            Tensor::read_safetensors(dir.join("optim.safetensors"))?
                .into_iter()
                .collect();
        t.actor_opt
            .load_state("actor", &moments, meta.optim_steps[0])?;
        t.critic_opt
            .load_state("critic", &moments, meta.optim_steps[1])?;
        t.alpha_opt
            .load_state("alpha", &moments, meta.optim_steps[2])?;
        if (meta.replay.obs_dim, meta.replay.action_dim) != (meta.obs_dim, meta.action_dim) {
            return Err(Error::Checkpoint {
                path: dir.display().to_string(),
                reason: "replay buffer dimensions differ from the model's".into(),
            });
        }
        t.buffer = ReplayBuffer::load(&dir, &meta.replay)?;
        t.rng = meta.rng.restore()?;
        t.counters = meta.counters;
        t.recent = meta.recent.into_iter().collect();
        t.last_losses = meta.last_losses;
        t.last_checkpoint = Some(dir);
        Ok(t)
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

    /// Writes `root/ckpt-<env_steps>/` atomically and points `root/LATEST` at it.
    pub fn save_checkpoint(&mut self, root: &Path) -> Result<PathBuf> {
        let name = format!("ckpt-{:012}", self.counters.env_steps);
        let target = root.join(&name);
        let prev = self.last_checkpoint.clone().filter(|p| p.exists());
        let mut moments = self.actor_opt.state("actor");
        moments.extend(self.critic_opt.state("critic"));
        moments.extend(self.alpha_opt.state("alpha"));
        write_dir_atomically(&target, |tmp| {
            self.policy.vs.save(tmp.join("actor.safetensors"))?;
            self.critic_vs.save(tmp.join("critic.safetensors"))?;
            self.target_vs.save(tmp.join("target.safetensors"))?;
            self.alpha_vs.save(tmp.join("alpha.safetensors"))?;
            Tensor::write_safetensors(&moments, tmp.join("optim.safetensors"))?;
            let replay = self.buffer.save(tmp, prev.as_deref())?;
            let meta = TrainerMeta {
                format_version: TRAINER_FORMAT_VERSION,
                obs_dim: self.policy.obs_dim,
                action_dim: self.policy.action_dim,
                config: self.policy.cfg.clone(),
                normalizers: self.policy.norm.clone(),
                counters: self.counters.clone(),
                rng: RngState::of(&self.rng),
                replay,
                optim_steps: [
                    self.actor_opt.step,
                    self.critic_opt.step,
                    self.alpha_opt.step,
                ],
                recent: self.recent.iter().copied().collect(),
                last_losses: self.last_losses,
            };
            write_json(&tmp.join("trainer.json"), &meta)
        })?;
        publish(root, &name)?;
        self.buffer.mark_clean();
        self.last_checkpoint = Some(target.clone());
        self.counters.episodes_at_checkpoint = self.counters.episodes;
        Ok(target)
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
    fn update(&mut self) -> Result<(f64, f64)> {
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

/// Milliseconds per SAC update (critics + actor + entropy + targets) of the `paper()` config at
/// the given sizes, measured on a buffer of random transitions.
pub fn bench_residual_update_ms(obs_dim: usize, action_dim: usize) -> Result<f64> {
    let cfg = ResidualConfig::paper();
    let mut t = ResidualTrainer::new(
        obs_dim,
        action_dim,
        Normalizers::identity(obs_dim, action_dim),
        &cfg,
        None,
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut v = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-1.0..1.0)).collect() };
    for _ in 0..4 * cfg.batch_size {
        let (o, b, act, no, nb) = (
            v(obs_dim),
            v(action_dim),
            v(action_dim),
            v(obs_dim),
            v(action_dim),
        );
        t.buffer.push(&Transition {
            obs: &o,
            base: &b,
            action: &act,
            reward: 0.0,
            mask: 1.0,
            next_obs: &no,
            next_base: &nb,
        })?;
    }
    t.update()?;
    let n = 10;
    let start = Instant::now();
    for _ in 0..n {
        t.update()?;
    }
    Ok(start.elapsed().as_secs_f64() * 1e3 / n as f64)
}
