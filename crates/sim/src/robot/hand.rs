//! The Inspire-style hand: palm and finger geometry, the ranges of its twelve joints, the six
//! actuators that drive them (thumb yaw, thumb pitch coupled to its intermediate and distal
//! joints, and one per finger for proximal + distal), and the per-joint motor weights.

use dexfly_core::layout::{HAND_ACTUATORS, HAND_JOINTS};

/// Palm geometry (palm frame: x = finger direction, z = palm normal, origin at palm centre).
pub const PALM_HALF: [f32; 3] = [0.05, 0.045, 0.012];
/// Lateral position (palm y, m) of each finger's base, in `FINGER_NAMES` order.
pub(super) const FINGER_Y: [f32; 4] = [0.033, 0.011, -0.011, -0.033];
/// Proximal and distal segment lengths (m).
pub(super) const FINGER_LEN: [f32; 2] = [0.045, 0.04];
pub(super) const FINGER_RADIUS: f32 = 0.0085;
pub(super) const FINGER_NAMES: [&str; 4] = ["index", "middle", "ring", "little"];
/// Thumb knuckle position in the palm frame (m).
pub(super) const THUMB_BASE: [f32; 3] = [-0.025, 0.0, 0.012];
/// Pitch, intermediate and distal segment lengths (m).
pub(super) const THUMB_LEN: [f32; 3] = [0.024, 0.02, 0.018];
pub(super) const THUMB_RADIUS: f32 = 0.009;
/// Names of the thumb links after the yaw knuckle, base → tip.
pub(super) const THUMB_SEGMENT_NAMES: [&str; 3] =
    ["thumb_pitch", "thumb_intermediate", "thumb_distal"];
/// The thumb's joints come first among the hand joints (yaw, pitch, intermediate, distal).
const THUMB_JOINTS: usize = 4;

/// Joint-space range each hand joint covers as its actuator goes 0 (open) → 1 (closed).
/// Order = `HAND_JOINT_NAMES`.
pub(super) const HAND_RANGE: [(f32, f32); HAND_JOINTS] = [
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
const HAND_ACTUATOR_OF: [usize; HAND_JOINTS] = [0, 1, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5];

/// Hand joint targets for actuator commands (0 = open ..= 1 = closed, clamped).
pub(super) fn joint_targets(hand: &[f32; HAND_ACTUATORS]) -> [f32; HAND_JOINTS] {
    let mut targets = [0.0; HAND_JOINTS];
    for (k, t) in targets.iter_mut().enumerate() {
        let c = hand[HAND_ACTUATOR_OF[k]].clamp(0.0, 1.0);
        let (open, closed) = HAND_RANGE[k];
        *t = open + (closed - open) * c;
    }
    targets
}

/// Motor weight of hand joint `hk` and whether it is a thumb joint (which gets the gains'
/// `thumb_factor`). Weights 1 / 0.3 / 0.2 base → tip kept fingers from rolling over edges.
pub(super) fn motor_weight(hk: usize) -> (f32, bool) {
    let w = match hk {
        0 | 1 | 4 | 6 | 8 | 10 => 1.0,
        2 => 0.3,
        _ => 0.2,
    };
    (w, hk < THUMB_JOINTS)
}
