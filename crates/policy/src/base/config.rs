//! The base policy's hyper-parameters (architecture, diffusion, optimisation; the paper's table
//! and its CPU/GPU/smoke presets) and what a training call reports.

use serde::{Deserialize, Serialize};

use crate::ddim::DdimScheduler;
use crate::net::DenoiserKind;
use crate::{Error, Result};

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
