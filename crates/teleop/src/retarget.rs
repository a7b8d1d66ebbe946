//! Retargeting a human hand onto the robot hand: the vector formulation of dex-retargeting and
//! AnyTeleop. For the six actuator commands `c ∈ [0, 1]⁶` it minimises
//!
//! ```text
//!   Σᵢ wᵢ ‖α·vᵢ − fᵢ(c)‖²  +  β ‖c − c_prev‖²
//! ```
//!
//! where `vᵢ` are the human's wrist → fingertip vectors (five) and thumb → index and thumb →
//! middle vectors, expressed in the palm frame the wrist maps to ([`crate::webxr::wrist_to_palm`]),
//! and `fᵢ(c)` the same vectors of the robot hand at `c` (`dexfly_core::hand::fingertips`). The
//! solver is projected Levenberg–Marquardt over the six commands (forward-difference Jacobian,
//! box constraints by clamping), warm-started from the previous solution; the result then passes
//! a first-order low-pass filter. The robot hand's fingers are laid out as a human left hand's,
//! so a right hand's vectors are mirrored across the palm's x–z plane first: index maps to
//! index.

use dexfly_core::ArmId;
use dexfly_core::hand::fingertips;
use dexfly_core::layout::HAND_ACTUATORS;
use nalgebra::{SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::recording::HandPose;
use crate::webxr::{PALM_FROM_WRIST_M, TIPS, WRIST, wrist_to_palm};

/// Vectors compared: wrist → thumb, index, middle, ring, little tips; thumb → index, middle.
pub const VECTORS: usize = 7;
const RESIDUALS: usize = 3 * VECTORS + HAND_ACTUATORS;

/// The objective's constants (recorded with every seed made with them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RetargetConfig {
    /// α: robot size / human size.
    pub scale: f32,
    /// β (1/m² per unit of command²): pulls toward the previous solution.
    pub smoothing: f32,
    /// Low-pass coefficient per solve (1 = no filtering).
    pub filter: f32,
    /// Levenberg–Marquardt iterations at most per solve.
    pub iterations: u32,
    /// wᵢ, in [`VECTORS`] order. The wrist → thumb vector counts less: the robot's thumb folds
    /// back along the palm when open, a human's does not, so its pinch vectors carry the thumb.
    pub weights: [f32; VECTORS],
}

impl Default for RetargetConfig {
    fn default() -> Self {
        RetargetConfig {
            scale: 1.0,
            smoothing: 2e-4,
            filter: 0.7,
            iterations: 30,
            weights: [0.3, 1.0, 1.0, 1.0, 1.0, 1.5, 1.5],
        }
    }
}

/// One solve's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solve {
    /// The filtered command the hand is driven with.
    pub command: [f32; HAND_ACTUATORS],
    /// The optimiser's solution before filtering.
    pub raw: [f32; HAND_ACTUATORS],
    /// Weighted RMS distance between the scaled human vectors and the robot's at `raw` (m).
    pub residual_m: f32,
    pub iterations: u32,
}

/// The robot's wrist point in the palm frame: where the human wrist joint maps to.
fn robot_wrist() -> Vector3<f32> {
    Vector3::new(-PALM_FROM_WRIST_M, 0.0, 0.0)
}

/// The robot's vectors at command `c`.
pub fn robot_vectors(c: &[f32; HAND_ACTUATORS]) -> [Vector3<f32>; VECTORS] {
    let tips = fingertips(c);
    let w = robot_wrist();
    [
        tips[0] - w,
        tips[1] - w,
        tips[2] - w,
        tips[3] - w,
        tips[4] - w,
        tips[1] - tips[0],
        tips[2] - tips[0],
    ]
}

/// The human's vectors in the palm frame the wrist maps to, mirrored for a right hand.
pub fn human_vectors(hand: &HandPose, arm: ArmId) -> [Vector3<f32>; VECTORS] {
    let palm = hand.wrist.rotation * wrist_to_palm().rotation;
    let to_palm = |p: &nalgebra::Point3<f32>| {
        let mut v = palm.inverse_transform_vector(&(p - hand.joints[WRIST]));
        if arm == ArmId::Right {
            v.y = -v.y;
        }
        v
    };
    let tips: [Vector3<f32>; 5] = TIPS.map(|j| to_palm(&hand.joints[j]));
    [
        tips[0],
        tips[1],
        tips[2],
        tips[3],
        tips[4],
        tips[1] - tips[0],
        tips[2] - tips[0],
    ]
}

/// A retargeting stream for one hand: keeps the previous solution and the filter's state.
#[derive(Debug, Clone)]
pub struct Retargeter {
    pub cfg: RetargetConfig,
    arm: ArmId,
    prev: [f32; HAND_ACTUATORS],
    out: Option<[f32; HAND_ACTUATORS]>,
}

impl Retargeter {
    pub fn new(cfg: RetargetConfig, arm: ArmId) -> Retargeter {
        Retargeter {
            cfg,
            arm,
            prev: [0.0; HAND_ACTUATORS],
            out: None,
        }
    }

    fn residuals(
        &self,
        target: &[Vector3<f32>; VECTORS],
        c: &[f32; HAND_ACTUATORS],
    ) -> SVector<f32, RESIDUALS> {
        let f = robot_vectors(c);
        let mut r = SVector::<f32, RESIDUALS>::zeros();
        for i in 0..VECTORS {
            let w = self.cfg.weights[i].max(0.0).sqrt();
            let d = (target[i] - f[i]) * w;
            r[3 * i] = d.x;
            r[3 * i + 1] = d.y;
            r[3 * i + 2] = d.z;
        }
        let b = self.cfg.smoothing.max(0.0).sqrt();
        for k in 0..HAND_ACTUATORS {
            r[3 * VECTORS + k] = b * (c[k] - self.prev[k]);
        }
        r
    }

    /// Solve for `hand` (this stream's hand at the next instant).
    pub fn solve(&mut self, hand: &HandPose) -> Solve {
        let target = human_vectors(hand, self.arm).map(|v| v * self.cfg.scale);
        let mut c = self.prev;
        let mut r = self.residuals(&target, &c);
        let mut cost = r.norm_squared();
        let mut lambda = 1e-4f32;
        let mut iterations = 0;
        const H: f32 = 1e-3;
        while iterations < self.cfg.iterations {
            iterations += 1;
            let mut j = SMatrix::<f32, RESIDUALS, HAND_ACTUATORS>::zeros();
            for k in 0..HAND_ACTUATORS {
                let mut ck = c;
                // Step inward at the upper bound so the difference stays inside the box.
                let h = if ck[k] + H > 1.0 { -H } else { H };
                ck[k] += h;
                let rk = self.residuals(&target, &ck);
                j.set_column(k, &((rk - r) / h));
            }
            let jt = j.transpose();
            let g = jt * r;
            let mut improved = false;
            for _ in 0..8 {
                let mut a = jt * j;
                for k in 0..HAND_ACTUATORS {
                    a[(k, k)] += lambda * (1.0 + a[(k, k)]);
                }
                let Some(step) = a.cholesky().map(|ch| ch.solve(&(-g))) else {
                    lambda *= 10.0;
                    continue;
                };
                let mut next = c;
                for k in 0..HAND_ACTUATORS {
                    next[k] = (c[k] + step[k]).clamp(0.0, 1.0);
                }
                let rn = self.residuals(&target, &next);
                let cn = rn.norm_squared();
                if cn < cost {
                    let moved = next
                        .iter()
                        .zip(&c)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f32::max);
                    c = next;
                    r = rn;
                    cost = cn;
                    lambda = (lambda / 3.0).max(1e-7);
                    improved = moved > 1e-5;
                    break;
                }
                lambda *= 4.0;
            }
            if !improved {
                break;
            }
        }
        self.prev = c;
        let alpha = self.cfg.filter.clamp(0.0, 1.0);
        let out = match self.out {
            None => c,
            Some(o) => std::array::from_fn(|k| o[k] + alpha * (c[k] - o[k])),
        };
        self.out = Some(out);
        let wsum: f32 = self.cfg.weights.iter().map(|w| w.max(0.0)).sum();
        let fit = r.fixed_rows::<{ 3 * VECTORS }>(0).norm_squared();
        Solve {
            command: out,
            raw: c,
            residual_m: (fit / wsum.max(1e-6)).sqrt(),
            iterations,
        }
    }
}
