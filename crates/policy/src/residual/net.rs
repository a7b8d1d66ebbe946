//! The SAC networks: the tanh-squashed Gaussian actor (the deployed residual) and the twin critics
//! that only the trainer keeps.

use tch::{Kind, Tensor, nn, nn::Module};

use crate::net::{Activation, Mlp, Rows, linear};

const LOG_STD_MIN: f64 = -5.0;
const LOG_STD_MAX: f64 = 2.0;

/// Tanh-squashed Gaussian actor: obs → Δa ∈ (-1, 1)^A.
#[derive(Debug)]
pub(super) struct Actor {
    pub(super) trunk: Mlp,
    pub(super) mean: nn::Linear,
    pub(super) log_std: nn::Linear,
}

impl Actor {
    pub(super) fn new(p: nn::Path, obs_dim: usize, action_dim: usize, hidden: &[usize]) -> Actor {
        let mut sizes = vec![obs_dim];
        sizes.extend(hidden);
        let last = *sizes.last().unwrap_or(&obs_dim) as i64;
        Actor {
            trunk: Mlp::new(&p / "trunk", &sizes, Activation::Relu),
            mean: nn::linear(&p / "mean", last, action_dim as i64, Default::default()),
            log_std: nn::linear(&p / "log_std", last, action_dim as i64, Default::default()),
        }
    }

    pub(super) fn heads(&self, obs: &Tensor) -> (Tensor, Tensor) {
        let h = self.trunk.forward(obs).relu();
        let log_std = self.log_std.forward(&h).tanh();
        let log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1.0);
        (self.mean.forward(&h), log_std)
    }

    /// Reparameterised sample with host noise `eps`; returns (Δa, log π(Δa) as `[B, 1]`).
    pub(super) fn sample(&self, obs: &Tensor, eps: &Tensor) -> (Tensor, Tensor) {
        let (mean, log_std) = self.heads(obs);
        let u = &mean + log_std.exp() * eps;
        let a = u.tanh();
        let gauss = eps.square() * -0.5 - &log_std - 0.5 * (2.0 * std::f64::consts::PI).ln();
        let logp =
            (gauss - (1.0f64 - a.square() + 1e-6).log()).sum_dim_intlist(-1, true, Kind::Float);
        (a, logp)
    }

    /// `tanh(mean)`, every row computed on its own ([`Rows::PerRow`]): the deployed residual's
    /// correction for an observation does not depend on what else is in the batch.
    pub(super) fn deterministic(&self, obs: &Tensor) -> Tensor {
        let h = self.trunk.forward_rows(obs, Rows::PerRow).relu();
        linear(&self.mean, &h, Rows::PerRow).tanh()
    }
}

/// Twin Q(s, a_base, Δa). The residual's MDP has the frozen base inside its environment: its
/// state is (s, a_base) and its action is Δa. A critic of (s, ã) alone reads value off the base's
/// action (late in an episode the base lifts and closes the hand, and those states pay), and its
/// gradient then pushed every Δa toward "higher, more closed" in every state: grasp's first
/// iteration-3 residual saturated near +0.8 on all 13 dims and stalled the hand above the object.
#[derive(Debug)]
pub(super) struct Critics {
    pub(super) q1: Mlp,
    pub(super) q2: Mlp,
}

impl Critics {
    pub(super) fn new(p: nn::Path, obs_dim: usize, action_dim: usize, hidden: &[usize]) -> Critics {
        let mut sizes = vec![obs_dim + 2 * action_dim];
        sizes.extend(hidden);
        sizes.push(1);
        Critics {
            q1: Mlp::new(&p / "q1", &sizes, Activation::Relu),
            q2: Mlp::new(&p / "q2", &sizes, Activation::Relu),
        }
    }

    pub(super) fn both(&self, obs: &Tensor, base: &Tensor, da: &Tensor) -> (Tensor, Tensor) {
        let x = Tensor::cat(&[obs, base, da], 1);
        (self.q1.forward(&x), self.q2.forward(&x))
    }

    pub(super) fn min(&self, obs: &Tensor, base: &Tensor, da: &Tensor) -> Tensor {
        let (a, b) = self.both(obs, base, da);
        a.minimum(&b)
    }
}
