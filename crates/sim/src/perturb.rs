//! The physical perturbation of one evaluation episode: the manipulated object (grasp's object,
//! pour's cup, lift's box, handover's object) starts a few millimetres and degrees away from its
//! scenario pose and has its friction and mass scaled, all drawn from one recorded seed. It makes
//! the runs of an evaluation set different worlds instead of replays of one; everything else
//! (A_EP, rollouts, training) plays the catalog's nominal world ([`Perturbation::NONE`]).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use dexfly_core::Pose;

/// Start position offset along world x and y: uniform in ±5 mm each.
pub const POS_JITTER_M: f32 = 0.005;
/// Start yaw offset about world z: uniform in ±3° (0.05236 rad).
pub const YAW_JITTER_RAD: f32 = 3.0 * std::f32::consts::PI / 180.0;
/// Friction coefficient factor: uniform in [0.85, 1.15] (the table's friction is unchanged).
pub const FRICTION_SCALE: (f32, f32) = (0.85, 1.15);
/// Mass factor (of the catalog's mass or density): uniform in [0.85, 1.15].
pub const MASS_SCALE: (f32, f32) = (0.85, 1.15);

/// One draw of the perturbation, with the seed it came from (so a record can be re-drawn and
/// checked). Offsets are in the world frame; the yaw turns the object about its own origin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Perturbation {
    pub seed: u64,
    pub dx_m: f32,
    pub dy_m: f32,
    pub dyaw_rad: f32,
    pub friction_scale: f32,
    pub mass_scale: f32,
}

impl Perturbation {
    /// The nominal world: no offset, catalog friction and mass.
    pub const NONE: Perturbation = Perturbation {
        seed: 0,
        dx_m: 0.0,
        dy_m: 0.0,
        dyaw_rad: 0.0,
        friction_scale: 1.0,
        mass_scale: 1.0,
    };

    /// Draws every value uniformly in its stated range from `seed`.
    pub fn draw(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Perturbation {
            seed,
            dx_m: rng.random_range(-POS_JITTER_M..=POS_JITTER_M),
            dy_m: rng.random_range(-POS_JITTER_M..=POS_JITTER_M),
            dyaw_rad: rng.random_range(-YAW_JITTER_RAD..=YAW_JITTER_RAD),
            friction_scale: rng.random_range(FRICTION_SCALE.0..=FRICTION_SCALE.1),
            mass_scale: rng.random_range(MASS_SCALE.0..=MASS_SCALE.1),
        }
    }

    pub fn is_none(&self) -> bool {
        self.dx_m == 0.0
            && self.dy_m == 0.0
            && self.dyaw_rad == 0.0
            && self.friction_scale == 1.0
            && self.mass_scale == 1.0
    }

    /// `pose` shifted by (dx, dy) and turned by dyaw about world z (height unchanged, so an
    /// object resting on the table still rests on it).
    pub fn apply_to_pose(&self, pose: &Pose) -> Pose {
        if self.is_none() {
            return *pose;
        }
        let (s, c) = (0.5 * self.dyaw_rad).sin_cos();
        // q_yaw ⊗ q, both (x, y, z, w); q_yaw = (0, 0, s, c).
        let [x, y, z, w] = pose.quat;
        let quat = [c * x - s * y, c * y + s * x, c * z + s * w, c * w - s * z];
        Pose {
            pos: [
                pose.pos[0] + self.dx_m,
                pose.pos[1] + self.dy_m,
                pose.pos[2],
            ],
            quat,
        }
    }
}

impl Default for Perturbation {
    fn default() -> Self {
        Perturbation::NONE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_stay_in_their_ranges_and_follow_the_seed() {
        let mut seen_dx = Vec::new();
        for seed in 0..200 {
            let p = Perturbation::draw(seed);
            assert_eq!(p, Perturbation::draw(seed));
            assert_eq!(p.seed, seed);
            assert!(p.dx_m.abs() <= POS_JITTER_M && p.dy_m.abs() <= POS_JITTER_M);
            assert!(p.dyaw_rad.abs() <= YAW_JITTER_RAD);
            assert!((FRICTION_SCALE.0..=FRICTION_SCALE.1).contains(&p.friction_scale));
            assert!((MASS_SCALE.0..=MASS_SCALE.1).contains(&p.mass_scale));
            assert!(!p.is_none());
            seen_dx.push(p.dx_m);
        }
        // The draws spread over the range, not a constant.
        let max = seen_dx.iter().copied().fold(f32::MIN, f32::max);
        let min = seen_dx.iter().copied().fold(f32::MAX, f32::min);
        assert!(
            max > 0.8 * POS_JITTER_M && min < -0.8 * POS_JITTER_M,
            "{min} {max}"
        );
        assert_ne!(Perturbation::draw(1), Perturbation::draw(2));
    }

    #[test]
    fn pose_offset_turns_about_world_z() {
        let pose = Pose {
            pos: [0.5, 0.1, 0.8],
            quat: [0.0, 0.0, 0.0, 1.0],
        };
        assert_eq!(Perturbation::NONE.apply_to_pose(&pose), pose);
        let p = Perturbation {
            dx_m: 0.004,
            dy_m: -0.002,
            dyaw_rad: 0.05,
            ..Perturbation::NONE
        };
        let q = p.apply_to_pose(&pose);
        assert!((q.pos[0] - 0.504).abs() < 1e-6 && (q.pos[1] - 0.098).abs() < 1e-6);
        assert_eq!(q.pos[2], 0.8);
        // A pure yaw of 0.05 rad: (0, 0, sin 0.025, cos 0.025).
        assert!((q.quat[2] - 0.025f32.sin()).abs() < 1e-6);
        assert!((q.quat[3] - 0.025f32.cos()).abs() < 1e-6);
    }

    #[test]
    fn a_perturbed_world_moves_and_reweighs_the_object_and_none_is_the_nominal_world() {
        use crate::catalog::Catalog;
        use crate::world::{SimConfig, SimWorld};
        use dexfly_core::{EnvId, PoseId, Task};
        let cat = Catalog::bundled().unwrap();
        for task in [Task::Grasp, Task::Pour] {
            let obj = cat.seed_object(task).id.clone();
            let sc = crate::tasks::scenario(&cat, task, &obj, EnvId(0), PoseId(0)).unwrap();
            let cfg = SimConfig::default();
            let nominal = SimWorld::new(&cat, &sc, 3, cfg).unwrap();
            let none = SimWorld::new_perturbed(&cat, &sc, 3, cfg, &Perturbation::NONE).unwrap();
            assert_eq!(nominal.observe(), none.observe());
            let p = Perturbation {
                dx_m: 0.005,
                dy_m: -0.004,
                mass_scale: 1.15,
                friction_scale: 0.85,
                ..Perturbation::draw(9)
            };
            let w = SimWorld::new_perturbed(&cat, &sc, 3, cfg, &p).unwrap();
            assert_eq!(w.perturbation, p);
            assert_eq!(w.scenario, sc, "the scenario stays the nominal one");
            let (a, b) = (nominal.object_pose(0), w.object_pose(0));
            let d = b.translation - a.translation;
            // The object settled for 0.25 s on the table: the offset survives within 1 mm.
            assert!(
                (d.x - 0.005).abs() < 1e-3 && (d.y + 0.004).abs() < 1e-3,
                "{d:?}"
            );
            let (ma, mb) = (
                nominal.pw.bodies[nominal.objects[0].body].mass(),
                w.pw.bodies[w.objects[0].body].mass(),
            );
            assert!((mb / ma - 1.15).abs() < 1e-3, "{ma} {mb}");
            let fa = nominal.pw.colliders[nominal.objects[0].colliders[0]].friction();
            let fb = w.pw.colliders[w.objects[0].colliders[0]].friction();
            assert!((fb / fa - 0.85).abs() < 1e-5, "{fa} {fb}");
        }
    }
}
