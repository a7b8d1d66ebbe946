//! The DDIM noise scheduler of the base policy, matching diffusers' `DDIMScheduler` as diffusion
//! policy configures it: "squaredcos_cap_v2" betas, epsilon prediction, `clip_sample` to [-1, 1],
//! `set_alpha_to_one`, "leading" timestep spacing, eta = 0 (deterministic given the start noise),
//! except that epsilon is recomputed from the clipped sample (`use_clipped_model_output`).

use tch::{Kind, Tensor};

use crate::base::Prediction;
use crate::{Error, Result};

#[derive(Debug, Clone)]
pub struct DdimScheduler {
    pub train_timesteps: usize,
    /// ᾱ_t for t in 0..train_timesteps.
    pub alphas_cumprod: Vec<f64>,
    /// Inference timesteps, descending (e.g. 45, 42, …, 0 for 50 / 16).
    pub timesteps: Vec<usize>,
    step_ratio: usize,
}

impl DdimScheduler {
    pub fn new(train_timesteps: usize, inference_steps: usize) -> Result<Self> {
        if train_timesteps == 0 || inference_steps == 0 || inference_steps > train_timesteps {
            return Err(Error::Config(format!(
                "DDIM needs 0 < inference steps ({inference_steps}) <= train timesteps ({train_timesteps})"
            )));
        }
        // Nichol & Dhariwal's cosine schedule; the 0.999 cap keeps the last beta below 1.
        let alpha_bar = |t: f64| {
            ((t + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        let n = train_timesteps as f64;
        let mut alphas_cumprod = Vec::with_capacity(train_timesteps);
        let mut prod = 1.0;
        for i in 0..train_timesteps {
            let beta = (1.0 - alpha_bar((i + 1) as f64 / n) / alpha_bar(i as f64 / n)).min(0.999);
            prod *= 1.0 - beta;
            alphas_cumprod.push(prod);
        }
        let step_ratio = train_timesteps / inference_steps;
        let timesteps = (0..inference_steps).rev().map(|i| i * step_ratio).collect();
        Ok(DdimScheduler {
            train_timesteps,
            alphas_cumprod,
            timesteps,
            step_ratio,
        })
    }

    /// Forward process `x_t = sqrt(ᾱ_t)·x0 + sqrt(1-ᾱ_t)·noise` for per-sample timesteps `t`
    /// (int64 `[B]`); `x0` and `noise` are `[B, …]`.
    pub fn add_noise(&self, x0: &Tensor, noise: &Tensor, t: &Tensor) -> Tensor {
        let ac = Tensor::from_slice(&self.alphas_cumprod)
            .to_kind(Kind::Float)
            .to_device(x0.device());
        let a = ac.index_select(0, t);
        let mut shape = vec![-1i64];
        shape.extend(std::iter::repeat_n(1, x0.dim().saturating_sub(1)));
        let sa = a.sqrt().reshape(shape.as_slice());
        let sb = (1.0f64 - a).sqrt().reshape(shape.as_slice());
        x0 * sa + noise * sb
    }

    /// One DDIM (eta = 0) update from timestep `t` given the predicted noise.
    pub fn step(&self, eps: &Tensor, t: usize, x: &Tensor) -> Tensor {
        let a_t = self.alphas_cumprod[t.min(self.train_timesteps - 1)];
        let x0 = (x - eps * (1.0 - a_t).sqrt()) * (1.0 / a_t.sqrt());
        self.step_from_sample(&x0, t, x)
    }

    /// One DDIM (eta = 0) update from timestep `t` given the predicted clean sample.
    pub fn step_from_sample(&self, x0: &Tensor, t: usize, x: &Tensor) -> Tensor {
        let a_t = self.alphas_cumprod[t.min(self.train_timesteps - 1)];
        let a_prev = match t.checked_sub(self.step_ratio) {
            Some(p) => self.alphas_cumprod[p],
            None => 1.0, // set_alpha_to_one: the last step lands on the clean sample
        };
        let x0 = x0.clamp(-1.0, 1.0);
        // Recompute epsilon from the clipped x0 (diffusers' `use_clipped_model_output = true`):
        // reusing the raw one let a poor prediction push later steps off the data manifold, and
        // ~1-2 % of chunks of a briefly trained model ended pinned to the corners of the box.
        let eps = (x - &x0 * a_t.sqrt()) * (1.0 / (1.0 - a_t).sqrt());
        x0 * a_prev.sqrt() + eps * (1.0 - a_prev).sqrt()
    }

    /// Runs the reverse process from `x` (pure noise) with `model(x_t, t)`, whose output is
    /// the noise or the clean sample as `prediction` says.
    pub fn sample(
        &self,
        mut x: Tensor,
        prediction: Prediction,
        mut model: impl FnMut(&Tensor, usize) -> Tensor,
    ) -> Tensor {
        for &t in &self.timesteps {
            let out = model(&x, t);
            x = match prediction {
                Prediction::Epsilon => self.step(&out, t, &x),
                Prediction::Sample => self.step_from_sample(&out, t, &x),
            };
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_shape() {
        let s = DdimScheduler::new(50, 16).unwrap();
        assert_eq!(s.timesteps.len(), 16);
        assert_eq!(s.timesteps[0], 45);
        assert_eq!(*s.timesteps.last().unwrap(), 0);
        assert!(s.alphas_cumprod.windows(2).all(|w| w[1] < w[0]));
        assert!(s.alphas_cumprod[0] > 0.99 && s.alphas_cumprod[49] < 1e-3);
        assert!(DdimScheduler::new(10, 16).is_err());
    }

    /// A 50-step scheduler, a known clean sample and seeded noise to start sampling from.
    fn oracle_problem() -> (DdimScheduler, Tensor, Tensor) {
        let s = DdimScheduler::new(50, 16).unwrap();
        let x0 = Tensor::from_slice(&[0.3f32, -0.7, 0.95, 0.0, -1.0, 0.5]).reshape([2, 3, 1]);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let start = crate::net::normal_tensor(&mut rng, &[2, 3, 1], tch::Device::Cpu);
        (s, x0, start)
    }

    #[test]
    fn oracle_epsilon_recovers_clean_sample() {
        let (s, x0, start) = oracle_problem();
        let ac = s.alphas_cumprod.clone();
        let out = s.sample(start, Prediction::Epsilon, |x, t| {
            // The exact noise that separates x_t from the known clean sample.
            (x - &x0 * ac[t].sqrt()) * (1.0 / (1.0 - ac[t]).sqrt())
        });
        let err = (&out - &x0).abs().max().double_value(&[]);
        assert!(err < 1e-4, "max error {err}");
    }

    #[test]
    fn oracle_sample_prediction_recovers_clean_sample() {
        let (s, x0, start) = oracle_problem();
        let out = s.sample(start, Prediction::Sample, |_, _| x0.shallow_clone());
        let err = (&out - &x0).abs().max().double_value(&[]);
        assert!(err < 1e-5, "max error {err}");
    }

    #[test]
    fn add_noise_matches_formula() {
        let s = DdimScheduler::new(50, 16).unwrap();
        let x0 = Tensor::ones([2, 4], (Kind::Float, tch::Device::Cpu));
        let noise = Tensor::zeros([2, 4], (Kind::Float, tch::Device::Cpu));
        let t = Tensor::from_slice(&[0i64, 49]);
        let xt = s.add_noise(&x0, &noise, &t);
        let v = crate::net::to_vec(&xt).unwrap();
        assert!((v[0] as f64 - s.alphas_cumprod[0].sqrt()).abs() < 1e-6);
        assert!((v[4] as f64 - s.alphas_cumprod[49].sqrt()).abs() < 1e-6);
    }
}
