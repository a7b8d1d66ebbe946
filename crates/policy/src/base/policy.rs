//! `BasePolicy`: the denoiser and its EMA copy, DDIM sampling of action chunks, and the model's
//! on-disk form (`base.json`, `ema.safetensors`, `model.safetensors`).

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor, nn};

use super::config::BaseConfig;
use super::{BaseActor, seeded_init};
use crate::checkpoint::{read_json, write_dir_atomically, write_json};
use crate::ddim::DdimScheduler;
use crate::net::{Denoiser, Rows, normal_vec, param_count, sorted_vars, to_vec};
use crate::normalize::Normalizers;
use crate::{Error, Result, check_shapes, default_device};

pub(super) const FORMAT_VERSION: u32 = 1;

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
    pub(super) cfg: BaseConfig,
    pub(super) obs_dim: usize,
    pub(super) action_dim: usize,
    pub(super) norm: Normalizers,
    pub(super) sched: DdimScheduler,
    pub(super) vs: nn::VarStore,
    pub(super) net: Denoiser,
    pub(super) ema_vs: nn::VarStore,
    pub(super) ema_net: Denoiser,
    pub(super) trained_steps: usize,
}

pub(super) fn copy_into(dst: &nn::VarStore, src: &nn::VarStore) -> Result<()> {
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
    /// An untrained policy; `normalizers` usually come from
    /// [`BaseDataset::fit_normalizers`](crate::BaseDataset::fit_normalizers).
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        normalizers: Normalizers,
        cfg: &BaseConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        check_shapes(obs_dim, action_dim, &normalizers)?;
        let device = default_device();
        let denoiser = |vs: &nn::VarStore| {
            Denoiser::new(
                vs.root() / "denoiser",
                &cfg.denoiser,
                obs_dim,
                action_dim,
                cfg.horizon,
            )
        };
        let vs = nn::VarStore::new(device);
        let net = denoiser(&vs);
        seeded_init(&vs, cfg.seed);
        let mut ema_vs = nn::VarStore::new(device);
        let ema_net = denoiser(&ema_vs);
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
    /// A chunk of H de-normalised actions for `obs`, sampled with DDIM from noise seeded by
    /// `seed` with the EMA weights.
    pub fn act(&self, obs: &[f32], seed: u64) -> Result<Vec<Vec<f32>>> {
        Ok(self.act_rows(&[obs], &[seed])?.remove(0))
    }

    /// [`BasePolicy::act`] for several observations in one batch, each row from the noise of its
    /// own seed. The denoiser computes every row on its own (`net::Rows::PerRow`), so a row's
    /// chunk is bit-identical to the one [`BasePolicy::act`] gives it alone, whatever the batch.
    pub fn act_rows(&self, obs: &[&[f32]], seeds: &[u64]) -> Result<Vec<Vec<Vec<f32>>>> {
        if obs.len() != seeds.len() {
            return Err(Error::Invalid(format!(
                "{} observations for {} seeds",
                obs.len(),
                seeds.len()
            )));
        }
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
        let mut noise = Vec::with_capacity((b * h * a) as usize);
        for &seed in seeds {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            noise.extend(normal_vec(&mut rng, (h * a) as usize));
        }
        let x = Tensor::from_slice(&noise)
            .reshape([b, h, a])
            .to_device(device);
        let out = tch::no_grad(|| {
            self.sched.sample(x, self.cfg.prediction, |x, t| {
                let tt = Tensor::full([b], t as i64, (Kind::Int64, device));
                self.ema_net
                    .forward_rows(x, &tt, &cond, false, Rows::PerRow)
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

    pub(super) fn write_model(&self, dir: &Path) -> Result<()> {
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

    fn act_chunks(&self, obs: &[&[f32]], seeds: &[u64]) -> Result<Vec<Vec<Vec<f32>>>> {
        self.act_rows(obs, seeds)
    }

    fn normalizers(&self) -> Option<&Normalizers> {
        Some(&self.norm)
    }
}
