//! AdamW written over tch tensors instead of tch's built-in optimizer, because the built-in one
//! cannot export its moment estimates: owning them lets checkpoints resume training exactly.

use std::collections::HashMap;

use tch::{Tensor, nn};

use crate::net::sorted_vars;
use crate::{Error, Result};

#[derive(Debug)]
pub(crate) struct AdamW {
    params: Vec<(String, Tensor)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    pub step: i64,
    pub lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    weight_decay: f64,
}

impl AdamW {
    pub fn new(vs: &nn::VarStore, lr: f64, betas: (f64, f64), weight_decay: f64) -> AdamW {
        let params: Vec<_> = sorted_vars(vs)
            .into_iter()
            .filter(|(_, t)| t.requires_grad())
            .collect();
        let m = params.iter().map(|(_, p)| p.zeros_like()).collect();
        let v = params.iter().map(|(_, p)| p.zeros_like()).collect();
        AdamW {
            params,
            m,
            v,
            step: 0,
            lr,
            beta1: betas.0,
            beta2: betas.1,
            eps: 1e-8,
            weight_decay,
        }
    }

    pub fn zero_grad(&mut self) {
        for (_, p) in &mut self.params {
            p.zero_grad();
        }
    }

    /// Scales gradients so that their global L2 norm is at most `max`; returns the norm before.
    pub fn clip_grad_norm(&mut self, max: f64) -> f64 {
        tch::no_grad(|| {
            let norms: Vec<Tensor> = self
                .params
                .iter()
                .map(|(_, p)| p.grad())
                .filter(|g| g.defined())
                .map(|g| g.norm())
                .collect();
            if norms.is_empty() {
                return 0.0;
            }
            let total = Tensor::stack(&norms, 0).norm().double_value(&[]);
            let coef = max / (total + 1e-6);
            if coef < 1.0 {
                for (_, p) in &self.params {
                    let mut g = p.grad();
                    if g.defined() {
                        let _ = g.g_mul_scalar_(coef);
                    }
                }
            }
            total
        })
    }

    pub fn step(&mut self) {
        self.step += 1;
        let t = self.step as i32;
        let bc1 = 1.0 - self.beta1.powi(t);
        let bc2 = 1.0 - self.beta2.powi(t);
        let (lr, b1, b2, eps, wd) = (self.lr, self.beta1, self.beta2, self.eps, self.weight_decay);
        tch::no_grad(|| {
            for (((_, p), m), v) in self.params.iter_mut().zip(&mut self.m).zip(&mut self.v) {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                if wd != 0.0 {
                    let _ = p.g_mul_scalar_(1.0 - lr * wd);
                }
                // In-place and fused where libtorch allows: the update is memory-bound, so
                // every extra pass over the parameters shows in the step time.
                let _ = m.lerp_(&g, 1.0 - b1);
                let _ = v.lerp_(&g.square(), 1.0 - b2);
                // p += m / d with d = -(sqrt(v / bc2) + eps) · bc1 / lr, i.e. the usual
                // p -= lr / bc1 · m / (sqrt(v / bc2) + eps) without an extra temporary.
                let k = -bc1 / lr;
                let mut d = v.sqrt();
                let _ = d.g_mul_scalar_(k / bc2.sqrt());
                let _ = d.g_add_scalar_(eps * k);
                let _ = p.addcdiv_(m, &d);
            }
        });
    }

    /// Moment tensors named `<prefix>.m.<var>` / `<prefix>.v.<var>`, for a safetensors file.
    pub fn state(&self, prefix: &str) -> Vec<(String, Tensor)> {
        let mut out = Vec::with_capacity(2 * self.params.len());
        for (((name, _), m), v) in self.params.iter().zip(&self.m).zip(&self.v) {
            out.push((format!("{prefix}.m.{name}"), m.shallow_clone()));
            out.push((format!("{prefix}.v.{name}"), v.shallow_clone()));
        }
        out
    }

    pub fn load_state(
        &mut self,
        prefix: &str,
        tensors: &HashMap<String, Tensor>,
        step: i64,
    ) -> Result<()> {
        for (((name, p), m), v) in self.params.iter().zip(&mut self.m).zip(&mut self.v) {
            for (slot, key) in [
                (&mut *m, format!("{prefix}.m.{name}")),
                (&mut *v, format!("{prefix}.v.{name}")),
            ] {
                let src = tensors.get(&key).ok_or_else(|| Error::Checkpoint {
                    path: key.clone(),
                    reason: "optimizer moment missing".into(),
                })?;
                if src.size() != p.size() {
                    return Err(Error::Checkpoint {
                        path: key,
                        reason: "optimizer moment has wrong shape".into(),
                    });
                }
                tch::no_grad(|| slot.f_copy_(&src.to_device(p.device())))?;
            }
        }
        self.step = step;
        Ok(())
    }
}

/// Linear warm-up to `base`, then a half cosine down to 0 at `total` (diffusers'
/// `get_cosine_schedule_with_warmup`, which diffusion policy uses).
pub(crate) fn cosine_with_warmup(base: f64, step: usize, warmup: usize, total: usize) -> f64 {
    if step < warmup {
        return base * (step + 1) as f64 / warmup as f64;
    }
    let span = total.saturating_sub(warmup).max(1) as f64;
    let progress = ((step - warmup) as f64 / span).min(1.0);
    base * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos())
}

/// EMA decay of diffusion policy's `EMAModel`: `1 - (1 + step)^-power`, clamped to [0, max].
pub(crate) fn ema_decay(step: usize, power: f64, max: f64) -> f64 {
    if step == 0 {
        return 0.0;
    }
    (1.0 - (1.0 + step as f64).powf(-power)).clamp(0.0, max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules() {
        assert!((cosine_with_warmup(1.0, 0, 10, 110) - 0.1).abs() < 1e-12);
        assert!((cosine_with_warmup(1.0, 10, 10, 110) - 1.0).abs() < 1e-12);
        assert!((cosine_with_warmup(1.0, 60, 10, 110) - 0.5).abs() < 1e-12);
        assert!(cosine_with_warmup(1.0, 110, 10, 110).abs() < 1e-12);
        assert_eq!(ema_decay(0, 0.75, 0.9999), 0.0);
        assert!((ema_decay(1000, 0.75, 0.9999) - (1.0 - 1001f64.powf(-0.75))).abs() < 1e-12);
    }

    #[test]
    fn adamw_minimises_a_quadratic() {
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let x = vs.root().zeros("x", &[3]);
        let target = Tensor::from_slice(&[1.0f32, -2.0, 0.5]);
        let mut opt = AdamW::new(&vs, 0.05, (0.9, 0.999), 0.0);
        for _ in 0..500 {
            opt.zero_grad();
            (&x - &target).square().sum(tch::Kind::Float).backward();
            opt.clip_grad_norm(10.0);
            opt.step();
        }
        let err = (&x - &target).abs().max().double_value(&[]);
        assert!(err < 1e-2, "err {err}");
    }
}
