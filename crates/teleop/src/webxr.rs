//! WebXR hand tracking's conventions (the WebXR Hand Input spec, as Quest Browser and Vision Pro
//! Safari expose `XRHand`): 25 joints per hand in a fixed order, each joint's frame with −z along
//! the bone toward the fingertip and +y out of the back of the hand; reference spaces are y-up
//! with −z forward. And the two fixed transforms that put such a hand on the robot: the axes of
//! the simulator's world, and the palm frame in the wrist joint's frame.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};

/// Joints per hand.
pub const JOINTS: usize = 25;

/// `XRHand`'s joint order.
pub const JOINT_NAMES: [&str; JOINTS] = [
    "wrist",
    "thumb-metacarpal",
    "thumb-phalanx-proximal",
    "thumb-phalanx-distal",
    "thumb-tip",
    "index-finger-metacarpal",
    "index-finger-phalanx-proximal",
    "index-finger-phalanx-intermediate",
    "index-finger-phalanx-distal",
    "index-finger-tip",
    "middle-finger-metacarpal",
    "middle-finger-phalanx-proximal",
    "middle-finger-phalanx-intermediate",
    "middle-finger-phalanx-distal",
    "middle-finger-tip",
    "ring-finger-metacarpal",
    "ring-finger-phalanx-proximal",
    "ring-finger-phalanx-intermediate",
    "ring-finger-phalanx-distal",
    "ring-finger-tip",
    "pinky-finger-metacarpal",
    "pinky-finger-phalanx-proximal",
    "pinky-finger-phalanx-intermediate",
    "pinky-finger-phalanx-distal",
    "pinky-finger-tip",
];

pub const WRIST: usize = 0;
/// Thumb, index, middle, ring and pinky tips (the order of `dexfly_core::hand::TIP_NAMES`).
pub const TIPS: [usize; 5] = [4, 9, 14, 19, 24];
pub const MIDDLE_TIP: usize = 14;
/// The wrist and the middle finger's joints, base to tip: the hand's length along its bones.
pub const MIDDLE_CHAIN: [usize; 6] = [WRIST, 10, 11, 12, 13, MIDDLE_TIP];

/// How far the robot's palm centre sits from the human wrist joint along the hand (m): the palm
/// plate's centre is where a human palm's is, about a metacarpal's half-length past the wrist.
pub const PALM_FROM_WRIST_M: f32 = 0.05;

/// WebXR's axes (x right, y up, −z forward) to the simulator's world (x forward, y left, z up).
pub fn webxr_to_world() -> Rotation3<f32> {
    Rotation3::from_matrix_unchecked(Matrix3::new(
        0.0, 0.0, -1.0, //
        -1.0, 0.0, 0.0, //
        0.0, 1.0, 0.0,
    ))
}

/// The robot's palm frame in a WebXR wrist joint's frame: the fingers (palm x) along the wrist's
/// −z, the palm normal (palm z, the side fingers close toward) along −y, out of the palm; the
/// origin [`PALM_FROM_WRIST_M`] toward the fingers. A hand held palm down with the fingers
/// forward then commands the palm-down pose every top grasp uses.
pub fn wrist_to_palm() -> Isometry3<f32> {
    // Columns: the palm's x, y, z axes in wrist coordinates.
    let r = Rotation3::from_matrix_unchecked(Matrix3::new(
        0.0, 1.0, 0.0, //
        0.0, 0.0, -1.0, //
        -1.0, 0.0, 0.0,
    ));
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, -PALM_FROM_WRIST_M),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn both_transforms_are_rotations() {
        for r in [
            webxr_to_world(),
            wrist_to_palm().rotation.to_rotation_matrix(),
        ] {
            let m = r.matrix();
            assert!((m.determinant() - 1.0).abs() < 1e-6);
            assert!((m * m.transpose() - Matrix3::identity()).norm() < 1e-6);
        }
    }

    #[test]
    fn a_hand_palm_down_fingers_forward_is_the_palm_down_pose() {
        // WebXR wrist at identity: fingers along −z (forward), back of the hand up.
        let palm = webxr_to_world() * wrist_to_palm().rotation.to_rotation_matrix();
        // Fingers along world +x, palm normal down.
        assert!((palm * Vector3::x() - Vector3::x()).norm() < 1e-6);
        assert!((palm * Vector3::z() + Vector3::z()).norm() < 1e-6);
        assert_eq!(JOINT_NAMES[TIPS[2]], "middle-finger-tip");
        assert_eq!(JOINT_NAMES[TIPS[4]], "pinky-finger-tip");
    }
}
