//! Rigid poses as stored in files: position in metres, unit quaternion in `[x, y, z, w]` order
//! (the ROS / Foxglove order). Conversions to nalgebra for the SE(3) maths of augmentation.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position in metres, world frame.
    pub pos: [f32; 3],
    /// Unit quaternion `[x, y, z, w]`.
    pub quat: [f32; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        pos: [0.0; 3],
        quat: [0.0, 0.0, 0.0, 1.0],
    };

    pub fn from_pos(pos: [f32; 3]) -> Self {
        Self {
            pos,
            quat: [0.0, 0.0, 0.0, 1.0],
        }
    }

    pub fn to_isometry(&self) -> Isometry3<f32> {
        let [x, y, z, w] = self.quat;
        let q = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        Isometry3::from_parts(Translation3::new(self.pos[0], self.pos[1], self.pos[2]), q)
    }

    pub fn from_isometry(iso: &Isometry3<f32>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.quaternion();
        Self {
            pos: [t.x, t.y, t.z],
            quat: [q.i, q.j, q.k, q.w],
        }
    }

    pub fn position(&self) -> Vector3<f32> {
        Vector3::new(self.pos[0], self.pos[1], self.pos[2])
    }

    /// `self * other` in SE(3).
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose::from_isometry(&(self.to_isometry() * other.to_isometry()))
    }

    pub fn inverse(&self) -> Pose {
        Pose::from_isometry(&self.to_isometry().inverse())
    }

    /// Interpolate: position linearly, rotation by slerp (shortest arc).
    pub fn interpolate(&self, other: &Pose, s: f32) -> Pose {
        let a = self.to_isometry();
        let b = other.to_isometry();
        let pos = a.translation.vector.lerp(&b.translation.vector, s);
        let rot = a
            .rotation
            .try_slerp(&b.rotation, s, 1e-6)
            .unwrap_or(b.rotation);
        Pose::from_isometry(&Isometry3::from_parts(Translation3::from(pos), rot))
    }

    /// Translation distance (m) and rotation angle (rad) between two poses.
    pub fn distance(&self, other: &Pose) -> (f32, f32) {
        let a = self.to_isometry();
        let b = other.to_isometry();
        (
            (a.translation.vector - b.translation.vector).norm(),
            a.rotation.angle_to(&b.rotation),
        )
    }

    /// The quaternion scaled to unit length in f32, as actions are stored: a replay then applies
    /// exactly what a live run did.
    pub fn normalized(mut self) -> Pose {
        let n = self.quat.iter().map(|x| x * x).sum::<f32>().sqrt();
        self.quat.iter_mut().for_each(|x| *x /= n);
        self
    }

    pub fn is_finite(&self) -> bool {
        self.pos
            .iter()
            .chain(self.quat.iter())
            .all(|v| v.is_finite())
    }

    pub fn to_array(&self) -> [f32; 7] {
        let [x, y, z] = self.pos;
        let [qx, qy, qz, qw] = self.quat;
        [x, y, z, qx, qy, qz, qw]
    }

    pub fn from_slice(v: &[f32]) -> Pose {
        Pose {
            pos: [v[0], v[1], v[2]],
            quat: [v[3], v[4], v[5], v[6]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_inverse_is_identity() {
        let p = Pose {
            pos: [0.3, -0.2, 0.9],
            quat: [0.0, 0.3826834, 0.0, 0.9238795],
        };
        let (dt, da) = p.compose(&p.inverse()).distance(&Pose::IDENTITY);
        assert!(dt < 1e-6 && da < 1e-3, "{dt} {da}");
    }

    #[test]
    fn interpolate_endpoints_and_midpoint() {
        let a = Pose::from_pos([0.0, 0.0, 0.0]);
        let b = Pose {
            pos: [1.0, 0.0, 0.0],
            quat: [0.0, 0.0, 1.0, 0.0],
        };
        assert!(a.interpolate(&b, 0.0).distance(&a).0 < 1e-6);
        let m = a.interpolate(&b, 0.5);
        assert!((m.pos[0] - 0.5).abs() < 1e-6);
        let angle = m.distance(&a).1;
        assert!(
            (angle - std::f32::consts::FRAC_PI_2).abs() < 1e-3,
            "{angle}"
        );
    }
}
