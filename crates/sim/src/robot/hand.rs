//! The Inspire-style hand: its geometry, joint ranges and actuator coupling live in
//! `dexfly_core::hand` (shared with teleoperation's retargeting); this adds the per-joint motor
//! weights the rig drives them with.

pub use dexfly_core::hand::PALM_HALF;
pub(super) use dexfly_core::hand::{
    FINGER_LEN, FINGER_NAMES, FINGER_RADIUS, FINGER_Y, HAND_RANGE, THUMB_BASE, THUMB_JOINTS,
    THUMB_LEN, THUMB_RADIUS, THUMB_SEGMENT_NAMES, joint_targets,
};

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
