//! The base policy `π_base` of each flywheel iteration: a state-input diffusion policy (Chi et
//! al.) trained by imitation on `D_i`. It predicts a chunk of H actions from one observation and
//! is executed with receding horizon ([`ChunkExecutor`]); the residual policy sits on top of it.

mod config;
mod data;
mod executor;
mod policy;
mod train;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::{Tensor, nn};

use crate::Result;
pub use crate::bench::{bench_batched_inference_ms, bench_figures};
pub use crate::net::DenoiserKind;
use crate::net::sorted_vars;
use crate::normalize::Normalizers;
pub use config::{BaseConfig, Prediction, TrainProgress, TrainReport};
pub use data::{BaseDataset, Episode};
pub use executor::ChunkExecutor;
pub use policy::BasePolicy;
pub(crate) use train::Trainer;

/// The frozen base policy as the residual trainer sees it.
pub trait BaseActor {
    /// A chunk of actions (raw units) for `obs`; the same seed gives the same chunk.
    fn act_chunk(&self, obs: &[f32], seed: u64) -> Result<Vec<Vec<f32>>>;
    /// One chunk per `(obs, seed)` row, as [`BaseActor::act_chunk`] gives it for that row alone
    /// (an implementation may batch, but a row's chunk must not depend on the other rows). The
    /// episode runner plans every environment that needs a chunk at a step in one call.
    fn act_chunks(&self, obs: &[&[f32]], seeds: &[u64]) -> Result<Vec<Vec<Vec<f32>>>> {
        obs.iter()
            .zip(seeds)
            .map(|(o, s)| self.act_chunk(o, *s))
            .collect()
    }
    /// The normalizers that define the [-1, 1] action space the residual is scaled in.
    fn normalizers(&self) -> Option<&Normalizers> {
        None
    }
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
