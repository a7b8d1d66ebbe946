//! The robot hand's geometry and kinematics (an Inspire-style hand): palm and finger sizes, the
//! ranges of its twelve joints, the six actuators that drive them (thumb yaw, thumb bend coupled
//! to the thumb's pitch, intermediate and distal joints, and one per finger for proximal +
//! distal), and the fingertip positions an actuator command puts the fingers at. The simulator
//! builds its hand from these numbers (`dexfly-sim`'s rig) and teleoperation retargets human
//! hands onto the same kinematics (`dexfly-teleop`), so the two cannot disagree.
//!
//! Palm frame: x = finger direction, z = palm normal (the side the fingers close toward),
//! y = z × x, origin at the palm plate's centre. The fingers sit index → little from +y to −y
//! (`FINGER_Y`), the thumb on the palm's centre line behind them.

use nalgebra::{Rotation3, Vector3};

use crate::layout::{HAND_ACTUATORS, HAND_JOINTS};

/// Palm plate half-extents (m).
pub const PALM_HALF: [f32; 3] = [0.05, 0.045, 0.012];
/// Lateral position (palm y, m) of each finger's base, in `FINGER_NAMES` order.
pub const FINGER_Y: [f32; 4] = [0.033, 0.011, -0.011, -0.033];
/// Proximal and distal segment lengths (m).
pub const FINGER_LEN: [f32; 2] = [0.045, 0.04];
pub const FINGER_RADIUS: f32 = 0.0085;
pub const FINGER_NAMES: [&str; 4] = ["index", "middle", "ring", "little"];
/// Thumb knuckle position in the palm frame (m).
pub const THUMB_BASE: [f32; 3] = [-0.025, 0.0, 0.012];
/// Pitch, intermediate and distal segment lengths (m).
pub const THUMB_LEN: [f32; 3] = [0.024, 0.02, 0.018];
pub const THUMB_RADIUS: f32 = 0.009;
/// Names of the thumb links after the yaw knuckle, base → tip.
pub const THUMB_SEGMENT_NAMES: [&str; 3] = ["thumb_pitch", "thumb_intermediate", "thumb_distal"];
/// The thumb's joints come first among the hand joints (yaw, pitch, intermediate, distal).
pub const THUMB_JOINTS: usize = 4;

/// Joint-space range each hand joint covers as its actuator goes 0 (open) → 1 (closed).
/// Order = `layout::HAND_JOINT_NAMES`.
pub const HAND_RANGE: [(f32, f32); HAND_JOINTS] = [
    (0.0, 0.5),   // thumb_yaw
    (-1.57, 0.3), // thumb_pitch: open = folded back along the palm, clear of the table
    (0.0, 0.9),   // thumb_intermediate
    (0.0, 0.7),   // thumb_distal
    (0.0, 1.6),   // index_proximal
    (0.0, 1.4),   // index_distal
    (0.0, 1.6),
    (0.0, 1.4),
    (0.0, 1.6),
    (0.0, 1.4),
    (0.0, 1.6),
    (0.0, 1.4),
];
/// Which actuator drives each hand joint.
pub const HAND_ACTUATOR_OF: [usize; HAND_JOINTS] = [0, 1, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5];

/// Fingertips in the order [`fingertips`] returns them.
pub const TIP_NAMES: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];

/// Hand joint targets for actuator commands (0 = open ..= 1 = closed, clamped; a non-finite
/// command counts as open).
pub fn joint_targets(hand: &[f32; HAND_ACTUATORS]) -> [f32; HAND_JOINTS] {
    let mut targets = [0.0; HAND_JOINTS];
    for (k, t) in targets.iter_mut().enumerate() {
        let c = hand[HAND_ACTUATOR_OF[k]];
        let c = if c.is_finite() {
            c.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (open, closed) = HAND_RANGE[k];
        *t = open + (closed - open) * c;
    }
    targets
}

/// Fingertip positions (the ends of the distal segments' axes, m) in the palm frame for hand
/// joint angles `q` (`HAND_JOINT_NAMES` order): thumb, index, middle, ring, little.
///
/// The same chain the simulator builds: each finger hinges about −y at the palm's front edge
/// (`x = PALM_HALF[0]`, `y = FINGER_Y`) and bends toward +z; the thumb's knuckle at `THUMB_BASE`
/// turns about the palm normal (yaw), and its three segments start along +z and bend toward +x
/// about the knuckle's y.
pub fn fingertips_at(q: &[f32; HAND_JOINTS]) -> [Vector3<f32>; 5] {
    let mut tips = [Vector3::zeros(); 5];
    // Thumb: yaw about z, then pitch + intermediate + distal about the yawed y.
    let yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), q[0]);
    let mut phi = 0.0;
    let mut local = Vector3::zeros();
    for (s, len) in THUMB_LEN.iter().enumerate() {
        phi += q[1 + s];
        local += Vector3::new(phi.sin(), 0.0, phi.cos()) * *len;
    }
    tips[0] = Vector3::from(THUMB_BASE) + yaw * local;
    for f in 0..4 {
        let (a, b) = (q[4 + 2 * f], q[5 + 2 * f]);
        let base = Vector3::new(PALM_HALF[0], FINGER_Y[f], 0.0);
        tips[1 + f] = base
            + Vector3::new(a.cos(), 0.0, a.sin()) * FINGER_LEN[0]
            + Vector3::new((a + b).cos(), 0.0, (a + b).sin()) * FINGER_LEN[1];
    }
    tips
}

/// Fingertip positions in the palm frame for an actuator command (through [`joint_targets`]).
pub fn fingertips(hand: &[f32; HAND_ACTUATORS]) -> [Vector3<f32>; 5] {
    fingertips_at(&joint_targets(hand))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_hand_points_the_fingers_forward_and_folds_the_thumb_back() {
        let tips = fingertips(&[0.0; 6]);
        // Fingers straight along +x from the palm's edge.
        let reach = PALM_HALF[0] + FINGER_LEN[0] + FINGER_LEN[1];
        for (f, tip) in tips[1..].iter().enumerate() {
            assert!((tip.x - reach).abs() < 1e-6, "{tip:?}");
            assert!((tip.y - FINGER_Y[f]).abs() < 1e-6);
            assert!(tip.z.abs() < 1e-6);
        }
        // Thumb pitch −1.57: folded back toward −x, barely off the palm.
        assert!(tips[0].x < THUMB_BASE[0] - 0.05, "{:?}", tips[0]);
    }

    #[test]
    fn closing_a_finger_brings_its_tip_toward_the_palm_normal_and_back() {
        let mut prev = fingertips(&[0.0; 6])[1];
        for k in 1..=10 {
            let c = k as f32 / 10.0;
            let tip = fingertips(&[0.0, 0.0, c, 0.0, 0.0, 0.0])[1];
            assert!(tip.x < prev.x, "x must shrink as the index closes ({c})");
            prev = tip;
        }
        // Fully closed the index curls past vertical (1.6 + 1.4 rad) and comes back over the palm.
        assert!(
            prev.z > 0.03 && prev.x < PALM_HALF[0] + FINGER_LEN[0],
            "{prev:?}"
        );
    }

    #[test]
    fn commands_are_clamped_and_nan_is_open() {
        assert_eq!(joint_targets(&[2.0; 6]), joint_targets(&[1.0; 6]));
        assert_eq!(joint_targets(&[f32::NAN; 6]), joint_targets(&[0.0; 6]));
    }
}
