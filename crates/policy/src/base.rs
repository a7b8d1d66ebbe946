//! The base policy `π_base` of each flywheel iteration: a state-input diffusion policy (Chi et
//! al.) trained by imitation on `D_i`. It predicts a chunk of H actions from one observation and
//! is executed with receding horizon ([`ChunkExecutor`]); the residual policy sits on top of it.

use std::collections::{HashMap, VecDeque};
use std::path::Path;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor, nn};

use crate::checkpoint::{RngState, latest, publish, read_json, write_dir_atomically, write_json};
use crate::ddim::DdimScheduler;
pub use crate::net::DenoiserKind;
use crate::net::{Denoiser, normal_tensor, param_count, sorted_vars, to_vec};
use crate::normalize::{Normalizer, Normalizers};
use crate::optim::{AdamW, cosine_with_warmup, ema_decay};
use crate::{Error, Result, check_shapes, default_device, dim_check};

const FORMAT_VERSION: u32 = 1;

/// One demonstration as flat vectors in `dexfly_core::Layout` order, `obs[t]` paired with
/// `actions[t]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    pub obs: Vec<Vec<f32>>,
    pub actions: Vec<Vec<f32>>,
}

/// Imitation data: every step of every episode is one sample `(obs_t, a_t … a_{t+H-1})`; past the
/// end of an episode the chunk is padded by repeating its last action (diffusion policy's
/// `pad_after`), which teaches the policy to hold still when the demo is done.
#[derive(Debug, Clone)]
pub struct BaseDataset {
    obs_dim: usize,
    action_dim: usize,
    episodes: Vec<Episode>,
}

impl BaseDataset {
    pub fn from_episodes(episodes: Vec<Episode>) -> Result<Self> {
        let first = episodes
            .iter()
            .find(|e| !e.obs.is_empty())
            .ok_or_else(|| Error::Invalid("dataset has no non-empty episode".into()))?;
        let obs_dim = first.obs[0].len();
        let action_dim = first.actions.first().map_or(0, |a| a.len());
        if obs_dim == 0 || action_dim == 0 {
            return Err(Error::Invalid(
                "observations and actions must be non-empty vectors".into(),
            ));
        }
        for (i, e) in episodes.iter().enumerate() {
            if e.obs.len() != e.actions.len() {
                return Err(Error::Invalid(format!(
                    "episode {i} has {} observations but {} actions",
                    e.obs.len(),
                    e.actions.len()
                )));
            }
            for o in &e.obs {
                dim_check("episode observation", obs_dim, o.len())?;
            }
            for a in &e.actions {
                dim_check("episode action", action_dim, a.len())?;
            }
            if e.obs
                .iter()
                .chain(&e.actions)
                .flatten()
                .any(|x| !x.is_finite())
            {
                return Err(Error::Invalid(format!("episode {i} has non-finite values")));
            }
        }
        let episodes = episodes.into_iter().filter(|e| !e.obs.is_empty()).collect();
        Ok(BaseDataset {
            obs_dim,
            action_dim,
            episodes,
        })
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Number of training samples (= total steps).
    pub fn len(&self) -> usize {
        self.episodes.iter().map(|e| e.obs.len()).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn episodes(&self) -> &[Episode] {
        &self.episodes
    }

    fn fingerprint(&self) -> (usize, usize, usize, f64) {
        let sum = self
            .episodes
            .iter()
            .flat_map(|e| e.obs.iter().chain(&e.actions))
            .flatten();
        (
            self.len(),
            self.obs_dim,
            self.action_dim,
            sum.map(|&x| x as f64).sum(),
        )
    }

    /// Min/max normalizers over every observation and action of the set.
    pub fn fit_normalizers(&self) -> Result<Normalizers> {
        let obs = Normalizer::fit(
            self.episodes
                .iter()
                .flat_map(|e| e.obs.iter().map(|v| v.as_slice())),
        )?;
        let action = Normalizer::fit(
            self.episodes
                .iter()
                .flat_map(|e| e.actions.iter().map(|v| v.as_slice())),
        )?;
        Ok(Normalizers { obs, action })
    }

    /// The chunk of `horizon` actions starting at step `t` of episode `e`, end-padded.
    pub fn chunk(&self, e: usize, t: usize, horizon: usize) -> Option<Vec<&[f32]>> {
        let ep = self.episodes.get(e)?;
        let last = ep.actions.len().checked_sub(1)?;
        Some(
            (t..t + horizon)
                .map(|k| ep.actions[k.min(last)].as_slice())
                .collect(),
        )
    }
}

/// What the denoiser is trained to output from a noisy chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Prediction {
    /// The added noise ε (diffusion policy's default, diffusers' "epsilon").
    #[default]
    Epsilon,
    /// The clean chunk x₀ (diffusers' "sample").
    Sample,
}

/// Hyper-parameters of the base policy: architecture, diffusion and optimisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaseConfig {
    /// Prediction horizon H (actions per chunk).
    pub horizon: usize,
    /// Actions of each chunk executed before re-planning.
    pub n_action_steps: usize,
    pub train_timesteps: usize,
    pub inference_steps: usize,
    pub denoiser: DenoiserKind,
    /// The denoiser's target; models saved before this field existed are `epsilon`.
    #[serde(default)]
    pub prediction: Prediction,
    /// Gradient steps per `train` call.
    pub steps: usize,
    pub batch_size: usize,
    pub lr: f64,
    pub weight_decay: f64,
    pub betas: (f64, f64),
    pub warmup_steps: usize,
    pub ema_power: f64,
    pub ema_max_decay: f64,
    /// Loss points reported every this many steps.
    pub log_every: usize,
    pub seed: u64,
}

impl BaseConfig {
    /// The paper's diffusion settings (Table: H = 8, 1 obs step, DDIM 50 / 16, batch 256,
    /// lr 3e-4, wd 1e-6, cosine) with a CPU-sized denoiser: an MLP of 3 × 256 (≈0.26 M params
    /// at the real tasks' sizes, ≈125 steps/s on 2 cores) for 20 000 steps instead of a 7-layer
    /// 768-wide transformer with a ViT for 200 000 steps.
    pub fn paper() -> Self {
        BaseConfig {
            horizon: 8,
            n_action_steps: 8,
            train_timesteps: 50,
            inference_steps: 16,
            denoiser: DenoiserKind::Mlp {
                width: 256,
                blocks: 2,
                time_embed: 32,
            },
            prediction: Prediction::Sample,
            steps: 20_000,
            batch_size: 256,
            lr: 3e-4,
            weight_decay: 1e-6,
            betas: (0.95, 0.999),
            warmup_steps: 500,
            ema_power: 0.75,
            ema_max_decay: 0.9999,
            log_every: 100,
            seed: 0,
        }
    }

    /// The paper's network on a GPU: transformer denoiser, 7 layers, 768 wide, 8 heads,
    /// attention dropout 0.1, 200 000 steps. State input only (no ViT image encoder).
    pub fn paper_gpu() -> Self {
        BaseConfig {
            denoiser: DenoiserKind::Transformer {
                embed: 768,
                layers: 7,
                heads: 8,
                dropout: 0.1,
            },
            steps: 200_000,
            log_every: 1000,
            ..Self::paper()
        }
    }

    /// Seconds on a laptop: for tests and `--preset smoke` pipelines.
    pub fn smoke() -> Self {
        BaseConfig {
            denoiser: DenoiserKind::Mlp {
                width: 128,
                blocks: 2,
                time_embed: 16,
            },
            steps: 200,
            batch_size: 64,
            warmup_steps: 20,
            log_every: 20,
            ..Self::paper()
        }
    }

    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::Config(m.to_string()));
        if self.horizon == 0 || self.n_action_steps == 0 || self.n_action_steps > self.horizon {
            return bad("need 0 < n_action_steps <= horizon");
        }
        if self.batch_size == 0 || self.log_every == 0 {
            return bad("batch_size and log_every must be positive");
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return bad("lr must be positive");
        }
        match &self.denoiser {
            DenoiserKind::Transformer { embed, heads, .. } if *heads == 0 || embed % heads != 0 => {
                return bad("transformer embed must be a multiple of heads");
            }
            DenoiserKind::Mlp {
                width, time_embed, ..
            } if *time_embed < 2 || *width == 0 => {
                return bad("time_embed must be at least 2 and width positive");
            }
            _ => {}
        }
        DdimScheduler::new(self.train_timesteps, self.inference_steps).map(|_| ())
    }
}

/// One point of the loss curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainProgress {
    pub step: usize,
    pub total_steps: usize,
    /// Mean denoising MSE since the previous report.
    pub loss: f32,
    pub lr: f64,
}

/// Summary of one `train` call.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    pub steps: usize,
    pub final_loss: f32,
    pub loss_curve: Vec<(usize, f32)>,
    pub seconds: f64,
    pub steps_per_s: f64,
}

/// The frozen base policy as the residual trainer sees it.
pub trait BaseActor {
    /// A chunk of actions (raw units) for `obs`; the same seed gives the same chunk.
    fn act_chunk(&self, obs: &[f32], seed: u64) -> Result<Vec<Vec<f32>>>;
    /// The normalizers that define the [-1, 1] action space the residual is scaled in.
    fn normalizers(&self) -> Option<&Normalizers> {
        None
    }
}

#[derive(Debug, Serialize, Deserialize)]
struct BaseMeta {
    format_version: u32,
    obs_dim: usize,
    action_dim: usize,
    config: BaseConfig,
    normalizers: Normalizers,
    trained_steps: usize,
}

/// Diffusion base policy: a denoiser trained on normalised chunks plus its EMA copy, which is
/// the one used for inference.
#[derive(Debug)]
pub struct BasePolicy {
    cfg: BaseConfig,
    obs_dim: usize,
    action_dim: usize,
    norm: Normalizers,
    sched: DdimScheduler,
    vs: nn::VarStore,
    net: Denoiser,
    ema_vs: nn::VarStore,
    ema_net: Denoiser,
    trained_steps: usize,
}

/// splitmix64 of `a` combined with `b`: decorrelated per-episode / per-chunk seeds.
pub(crate) fn mix_seed(a: u64, b: u64) -> u64 {
    let mut z = a ^ b
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(0x6A09_E667_F3BC_C909);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// PyTorch's default `Linear` init (uniform ±1/sqrt(fan_in) for weight and bias) and N(0, 0.02)
/// for position embeddings, drawn from a seeded host RNG: libtorch's global generator is shared
/// by every thread of the process and would make runs depend on what else is running.
pub(crate) fn seeded_init(vs: &nn::VarStore, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let vars = sorted_vars(vs);
    let by_name: std::collections::HashMap<_, _> =
        vars.iter().map(|(n, t)| (n.clone(), t.size())).collect();
    tch::no_grad(|| {
        for (name, t) in &vars {
            let size = t.size();
            let numel = t.numel();
            let values: Option<Vec<f32>> = if let Some(prefix) = name.strip_suffix("weight") {
                let _ = prefix;
                (size.len() == 2).then(|| {
                    let b = 1.0 / (size[1].max(1) as f32).sqrt();
                    (0..numel).map(|_| rng.random_range(-b..=b)).collect()
                })
            } else if let Some(prefix) = name.strip_suffix("bias") {
                match by_name.get(&format!("{prefix}weight")) {
                    Some(w) if w.len() == 2 => {
                        let b = 1.0 / (w[1].max(1) as f32).sqrt();
                        Some((0..numel).map(|_| rng.random_range(-b..=b)).collect())
                    }
                    _ => None, // layer-norm bias stays 0
                }
            } else if name.ends_with("pos") {
                Some(
                    crate::net::normal_vec(&mut rng, numel)
                        .into_iter()
                        .map(|x| 0.02 * x)
                        .collect(),
                )
            } else {
                None
            };
            if let Some(v) = values {
                let mut dst = t.shallow_clone();
                let src = Tensor::from_slice(&v)
                    .reshape(size.as_slice())
                    .to_device(t.device());
                dst.copy_(&src);
            }
        }
    });
}

fn copy_into(dst: &nn::VarStore, src: &nn::VarStore) -> Result<()> {
    for ((dn, d), (sn, s)) in sorted_vars(dst).into_iter().zip(sorted_vars(src)) {
        if dn != sn {
            return Err(Error::Invalid(format!("variable mismatch {dn} vs {sn}")));
        }
        let mut d = d;
        tch::no_grad(|| d.f_copy_(&s))?;
    }
    Ok(())
}

impl BasePolicy {
    /// An untrained policy; `normalizers` usually come from [`BaseDataset::fit_normalizers`].
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        normalizers: Normalizers,
        cfg: &BaseConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        check_shapes(obs_dim, action_dim, &normalizers)?;
        let device = default_device();
        let vs = nn::VarStore::new(device);
        let net = Denoiser::new(
            vs.root() / "denoiser",
            &cfg.denoiser,
            obs_dim,
            action_dim,
            cfg.horizon,
        );
        seeded_init(&vs, cfg.seed);
        let mut ema_vs = nn::VarStore::new(device);
        let ema_net = Denoiser::new(
            ema_vs.root() / "denoiser",
            &cfg.denoiser,
            obs_dim,
            action_dim,
            cfg.horizon,
        );
        copy_into(&ema_vs, &vs)?;
        ema_vs.freeze();
        Ok(BasePolicy {
            sched: DdimScheduler::new(cfg.train_timesteps, cfg.inference_steps)?,
            cfg: cfg.clone(),
            obs_dim,
            action_dim,
            norm: normalizers,
            vs,
            net,
            ema_vs,
            ema_net,
            trained_steps: 0,
        })
    }

    /// Fits normalizers on `data`, builds a policy and trains it for `cfg.steps` steps.
    pub fn fit(
        data: &BaseDataset,
        cfg: &BaseConfig,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<(Self, TrainReport)> {
        let mut p = BasePolicy::new(
            data.obs_dim(),
            data.action_dim(),
            data.fit_normalizers()?,
            cfg,
        )?;
        let report = p.train(data, cfg, progress)?;
        Ok((p, report))
    }

    pub fn config(&self) -> &BaseConfig {
        &self.cfg
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    pub fn trained_steps(&self) -> usize {
        self.trained_steps
    }

    /// Trainable parameters of the denoiser.
    pub fn param_count(&self) -> usize {
        param_count(&self.vs)
    }

    /// Trains for `cfg.steps` more gradient steps (AdamW, warm-up + cosine LR, EMA). `cfg` must
    /// describe the same network as the one the policy was built with; the optimisation fields
    /// (steps, lr, batch, seed, …) may differ, e.g. to fine-tune on the next iteration's data.
    pub fn train(
        &mut self,
        data: &BaseDataset,
        cfg: &BaseConfig,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<TrainReport> {
        self.check_train(data, cfg)?;
        let trainer = Trainer::new(self, data, cfg)?;
        self.train_loop(trainer, LoopState::default(), None, progress)
    }

    fn check_train(&self, data: &BaseDataset, cfg: &BaseConfig) -> Result<()> {
        cfg.validate()?;
        if cfg.denoiser != self.cfg.denoiser
            || cfg.horizon != self.cfg.horizon
            || cfg.train_timesteps != self.cfg.train_timesteps
            || cfg.prediction != self.cfg.prediction
        {
            return Err(Error::Config(
                "train config describes a different network than this policy".into(),
            ));
        }
        dim_check("dataset obs", self.obs_dim, data.obs_dim())?;
        dim_check("dataset action", self.action_dim, data.action_dim())
    }

    /// [`BasePolicy::fit`] that survives a kill: every `every_steps` steps the policy, the AdamW
    /// moments, the RNG and the loss curve go to `root/ckpt-<step>/` (atomically, `root/LATEST`
    /// names the newest). Called again with the same data and config, it continues from there
    /// and ends with the same weights as an uninterrupted run.
    pub fn fit_resumable(
        data: &BaseDataset,
        cfg: &BaseConfig,
        root: &Path,
        every_steps: usize,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<(Self, TrainReport)> {
        let every = every_steps.max(1);
        let fingerprint = data.fingerprint();
        let Some(dir) = latest(root)? else {
            let mut p = BasePolicy::new(
                data.obs_dim(),
                data.action_dim(),
                data.fit_normalizers()?,
                cfg,
            )?;
            let trainer = Trainer::new(&p, data, cfg)?;
            let state = LoopState {
                fingerprint,
                ..LoopState::default()
            };
            let report = p.train_loop(trainer, state, Some((root, every)), progress)?;
            return Ok((p, report));
        };
        let st: TrainState = read_json(&dir.join("train.json"))?;
        let bad = |reason: &str| Error::Checkpoint {
            path: dir.display().to_string(),
            reason: reason.into(),
        };
        if st.config != *cfg {
            return Err(bad("made with a different base config"));
        }
        if st.state.fingerprint != fingerprint {
            return Err(bad("made on a different dataset"));
        }
        let mut p = BasePolicy::load(&dir)?;
        p.check_train(data, cfg)?;
        let mut trainer = Trainer::new(&p, data, cfg)?;
        trainer.rng = st.rng.restore()?;
        trainer.start_step = st.start_step;
        let moments: HashMap<_, _> = Tensor::read_safetensors(dir.join("optim.safetensors"))?
            .into_iter()
            .collect();
        trainer.opt.load_state("adamw", &moments, st.optim_step)?;
        let report = p.train_loop(trainer, st.state, Some((root, every)), progress)?;
        Ok((p, report))
    }

    fn train_loop(
        &mut self,
        mut trainer: Trainer,
        mut st: LoopState,
        checkpoints: Option<(&Path, usize)>,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<TrainReport> {
        let total = trainer.cfg.steps;
        let (log_every, start, first) = (trainer.cfg.log_every, Instant::now(), st.step);
        while st.step < total {
            let (loss, lr) = trainer.step(self, st.step)?;
            st.step += 1;
            st.acc += loss as f64;
            st.n += 1;
            if st.step.is_multiple_of(log_every) || st.step == total {
                let mean = (st.acc / st.n as f64) as f32;
                st.curve.push((st.step, mean));
                progress(TrainProgress {
                    step: st.step,
                    total_steps: total,
                    loss: mean,
                    lr,
                });
                (st.acc, st.n) = (0.0, 0);
            }
            if let Some((root, every)) = checkpoints
                && (st.step.is_multiple_of(every) || st.step == total)
            {
                self.save_train_checkpoint(root, &trainer, &st)?;
            }
        }
        let seconds = start.elapsed().as_secs_f64();
        Ok(TrainReport {
            steps: total,
            final_loss: st.curve.last().map_or(f32::NAN, |c| c.1),
            loss_curve: st.curve,
            seconds,
            steps_per_s: (total - first) as f64 / seconds.max(1e-9),
        })
    }

    fn save_train_checkpoint(&self, root: &Path, trainer: &Trainer, st: &LoopState) -> Result<()> {
        let name = format!("ckpt-{:09}", st.step);
        write_dir_atomically(&root.join(&name), |tmp| {
            self.write_model(tmp)?;
            Tensor::write_safetensors(&trainer.opt.state("adamw"), tmp.join("optim.safetensors"))?;
            write_json(
                &tmp.join("train.json"),
                &TrainState {
                    format_version: FORMAT_VERSION,
                    config: trainer.cfg.clone(),
                    start_step: trainer.start_step,
                    optim_step: trainer.opt.step,
                    rng: RngState::of(&trainer.rng),
                    state: st.clone(),
                },
            )
        })?;
        publish(root, &name)
    }

    /// A chunk of H de-normalised actions for `obs`, sampled with DDIM from noise seeded by
    /// `seed` with the EMA weights.
    pub fn act(&self, obs: &[f32], seed: u64) -> Result<Vec<Vec<f32>>> {
        Ok(self.act_batch(&[obs], seed)?.remove(0))
    }

    /// [`BasePolicy::act`] for several observations in one batch (one seed for the batch).
    pub fn act_batch(&self, obs: &[&[f32]], seed: u64) -> Result<Vec<Vec<Vec<f32>>>> {
        if obs.is_empty() {
            return Ok(Vec::new());
        }
        let device = self.vs.device();
        let mut flat = Vec::with_capacity(obs.len() * self.obs_dim);
        for o in obs {
            if o.iter().any(|x| !x.is_finite()) {
                return Err(Error::Invalid("observation has non-finite values".into()));
            }
            flat.extend(self.norm.obs.normalize(o)?);
        }
        let b = obs.len() as i64;
        let (h, a) = (self.cfg.horizon as i64, self.action_dim as i64);
        let cond = Tensor::from_slice(&flat)
            .reshape([b, self.obs_dim as i64])
            .to_device(device);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let x = normal_tensor(&mut rng, &[b, h, a], device);
        let out = tch::no_grad(|| {
            self.sched.sample(x, self.cfg.prediction, |x, t| {
                let tt = Tensor::full([b], t as i64, (Kind::Int64, device));
                self.ema_net.forward(x, &tt, &cond, false)
            })
        });
        let v = to_vec(&out)?;
        v.chunks(self.action_dim)
            .map(|row| self.norm.action.denormalize(row))
            .collect::<Result<Vec<_>>>()
            .map(|rows| rows.chunks(self.cfg.horizon).map(|c| c.to_vec()).collect())
    }

    /// Writes `dir/base.json` (config, normalizers, sizes), `dir/ema.safetensors` (inference
    /// weights) and `dir/model.safetensors` (training weights), replacing `dir` atomically.
    pub fn save(&self, dir: &Path) -> Result<()> {
        write_dir_atomically(dir, |tmp| self.write_model(tmp))
    }

    fn write_model(&self, dir: &Path) -> Result<()> {
        self.ema_vs.save(dir.join("ema.safetensors"))?;
        self.vs.save(dir.join("model.safetensors"))?;
        write_json(
            &dir.join("base.json"),
            &BaseMeta {
                format_version: FORMAT_VERSION,
                obs_dim: self.obs_dim,
                action_dim: self.action_dim,
                config: self.cfg.clone(),
                normalizers: self.norm.clone(),
                trained_steps: self.trained_steps,
            },
        )
    }

    pub fn load(dir: &Path) -> Result<Self> {
        let meta: BaseMeta = read_json(&dir.join("base.json"))?;
        if meta.format_version != FORMAT_VERSION {
            return Err(Error::Checkpoint {
                path: dir.display().to_string(),
                reason: format!(
                    "format version {} (expected {FORMAT_VERSION})",
                    meta.format_version
                ),
            });
        }
        let mut p = BasePolicy::new(
            meta.obs_dim,
            meta.action_dim,
            meta.normalizers,
            &meta.config,
        )?;
        p.vs.load(dir.join("model.safetensors"))?;
        p.ema_vs.load(dir.join("ema.safetensors"))?;
        p.trained_steps = meta.trained_steps;
        Ok(p)
    }

    pub fn normalizers(&self) -> &Normalizers {
        &self.norm
    }
}

impl BaseActor for BasePolicy {
    fn act_chunk(&self, obs: &[f32], seed: u64) -> Result<Vec<Vec<f32>>> {
        self.act(obs, seed)
    }

    fn normalizers(&self) -> Option<&Normalizers> {
        Some(&self.norm)
    }
}

/// Progress of one training call that a checkpoint must carry besides weights and optimiser.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct LoopState {
    step: usize,
    acc: f64,
    n: usize,
    curve: Vec<(usize, f32)>,
    /// (samples, obs dim, action dim, sum of all values): refuses resuming on other data.
    fingerprint: (usize, usize, usize, f64),
}

#[derive(Debug, Serialize, Deserialize)]
struct TrainState {
    format_version: u32,
    config: BaseConfig,
    start_step: usize,
    optim_step: i64,
    rng: RngState,
    state: LoopState,
}

/// Per-`train`-call state: the optimiser, the normalised data and the sampling RNG.
struct Trainer {
    opt: AdamW,
    ema_pairs: Vec<(Tensor, Tensor)>,
    obs: Vec<Vec<f32>>,
    act: Vec<Vec<f32>>,
    index: Vec<(u32, u32)>,
    rng: ChaCha8Rng,
    cfg: BaseConfig,
    device: Device,
    start_step: usize,
}

impl Trainer {
    fn new(p: &BasePolicy, data: &BaseDataset, cfg: &BaseConfig) -> Result<Trainer> {
        let mut obs = Vec::new();
        let mut act = Vec::new();
        let mut index = Vec::new();
        for (e, ep) in data.episodes().iter().enumerate() {
            let mut o = Vec::with_capacity(ep.obs.len() * p.obs_dim);
            let mut a = Vec::with_capacity(ep.actions.len() * p.action_dim);
            for (t, (ob, ac)) in ep.obs.iter().zip(&ep.actions).enumerate() {
                o.extend(p.norm.obs.normalize(ob)?);
                a.extend(p.norm.action.normalize(ac)?);
                index.push((e as u32, t as u32));
            }
            obs.push(o);
            act.push(a);
        }
        if index.is_empty() {
            return Err(Error::Invalid("empty dataset".into()));
        }
        let ema_pairs = sorted_vars(&p.ema_vs)
            .into_iter()
            .zip(sorted_vars(&p.vs))
            .map(|((_, e), (_, w))| (e, w))
            .collect();
        Ok(Trainer {
            opt: AdamW::new(&p.vs, cfg.lr, cfg.betas, cfg.weight_decay),
            ema_pairs,
            obs,
            act,
            index,
            rng: ChaCha8Rng::seed_from_u64(mix_seed(cfg.seed, p.trained_steps as u64)),
            cfg: cfg.clone(),
            device: p.vs.device(),
            start_step: p.trained_steps,
        })
    }

    fn step(&mut self, p: &mut BasePolicy, step: usize) -> Result<(f32, f64)> {
        let (b, h, o, a) = (
            self.cfg.batch_size,
            self.cfg.horizon,
            p.obs_dim,
            p.action_dim,
        );
        let mut ob = Vec::with_capacity(b * o);
        let mut ac = Vec::with_capacity(b * h * a);
        for _ in 0..b {
            let (e, t) = self.index[self.rng.random_range(0..self.index.len())];
            let (e, t) = (e as usize, t as usize);
            ob.extend_from_slice(&self.obs[e][t * o..(t + 1) * o]);
            let steps = self.act[e].len() / a;
            for k in t..t + h {
                let k = k.min(steps - 1);
                ac.extend_from_slice(&self.act[e][k * a..(k + 1) * a]);
            }
        }
        let (bi, hi, ai) = (b as i64, h as i64, a as i64);
        let cond = Tensor::from_slice(&ob)
            .reshape([bi, o as i64])
            .to_device(self.device);
        let x0 = Tensor::from_slice(&ac)
            .reshape([bi, hi, ai])
            .to_device(self.device);
        let noise = normal_tensor(&mut self.rng, &[bi, hi, ai], self.device);
        let ts: Vec<i64> = (0..b)
            .map(|_| self.rng.random_range(0..self.cfg.train_timesteps as i64))
            .collect();
        let t = Tensor::from_slice(&ts).to_device(self.device);
        let xt = p.sched.add_noise(&x0, &noise, &t);
        let pred = p.net.forward(&xt, &t, &cond, true);
        let target = match self.cfg.prediction {
            Prediction::Epsilon => &noise,
            Prediction::Sample => &x0,
        };
        let loss = pred.mse_loss(target, tch::Reduction::Mean);
        let lr = cosine_with_warmup(self.cfg.lr, step, self.cfg.warmup_steps, self.cfg.steps);
        self.opt.lr = lr;
        self.opt.zero_grad();
        loss.f_backward()?;
        self.opt.step();
        p.trained_steps += 1;
        let decay = ema_decay(
            p.trained_steps - self.start_step,
            self.cfg.ema_power,
            self.cfg.ema_max_decay,
        );
        tch::no_grad(|| {
            for (e, w) in &mut self.ema_pairs {
                let _ = e.lerp_(w, 1.0 - decay);
            }
        });
        let l = loss.double_value(&[]) as f32;
        if !l.is_finite() {
            return Err(Error::Invalid(format!(
                "training diverged at step {step} (loss {l})"
            )));
        }
        Ok((l, lr))
    }
}

/// Receding-horizon execution: plan a chunk, execute its first `n_action_steps` actions, re-plan.
#[derive(Debug, Clone)]
pub struct ChunkExecutor {
    n_action_steps: usize,
    seed: u64,
    planned: u64,
    queue: VecDeque<Vec<f32>>,
}

impl ChunkExecutor {
    pub fn new(n_action_steps: usize, seed: u64) -> Self {
        ChunkExecutor {
            n_action_steps: n_action_steps.max(1),
            seed,
            planned: 0,
            queue: VecDeque::new(),
        }
    }

    /// Drops the current chunk (new episode); chunk seeds restart from `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.seed = seed;
        self.planned = 0;
        self.queue.clear();
    }

    /// The action for this step, planning a new chunk at `obs` when the current one is used up.
    pub fn next_action(&mut self, base: &dyn BaseActor, obs: &[f32]) -> Result<Vec<f32>> {
        if self.queue.is_empty() {
            let chunk = base.act_chunk(obs, mix_seed(self.seed, self.planned))?;
            self.planned += 1;
            if chunk.is_empty() {
                return Err(Error::Invalid("base policy returned an empty chunk".into()));
            }
            if chunk.iter().flatten().any(|x| !x.is_finite()) {
                return Err(Error::Invalid(
                    "base policy returned non-finite actions".into(),
                ));
            }
            self.queue
                .extend(chunk.into_iter().take(self.n_action_steps));
        }
        self.queue
            .pop_front()
            .ok_or_else(|| Error::Invalid("empty action queue".into()))
    }
}

/// Training throughput (steps/s) and single-observation inference latency (ms per 16-step DDIM
/// chunk) of the `paper()` base policy at the real tasks' sizes (obs 100, action 24), on this
/// machine with the current torch thread setting.
pub fn bench_figures() -> Result<(f64, f64)> {
    let (obs_dim, action_dim) = (100, 24);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let episodes = (0..4)
        .map(|_| Episode {
            obs: (0..200)
                .map(|_| (0..obs_dim).map(|_| rng.random_range(-1.0..1.0)).collect())
                .collect(),
            actions: (0..200)
                .map(|_| {
                    (0..action_dim)
                        .map(|_| rng.random_range(-1.0..1.0))
                        .collect()
                })
                .collect(),
        })
        .collect();
    let data = BaseDataset::from_episodes(episodes)?;
    let cfg = BaseConfig::paper();
    let mut policy = BasePolicy::new(obs_dim, action_dim, data.fit_normalizers()?, &cfg)?;
    let mut trainer = Trainer::new(&policy, &data, &cfg)?;
    for s in 0..10 {
        trainer.step(&mut policy, s)?;
    }
    let n = 100;
    let t0 = Instant::now();
    for s in 0..n {
        trainer.step(&mut policy, 10 + s)?;
    }
    let steps_per_s = n as f64 / t0.elapsed().as_secs_f64();
    let obs: Vec<f32> = vec![0.1; obs_dim];
    for s in 0..3 {
        policy.act(&obs, s)?;
    }
    let m = 50;
    let t0 = Instant::now();
    for s in 0..m {
        policy.act(&obs, s)?;
    }
    let infer_ms = t0.elapsed().as_secs_f64() * 1e3 / m as f64;
    Ok((steps_per_s, infer_ms))
}
