//! Franka Panda kinematics: the public modified-DH table and joint limits, where the arm bases
//! are mounted, the posture the arms start in, and the small frame helpers the rig and the IK
//! build poses with.

use dexfly_core::layout::{ARM_JOINTS, PANDA_LIMITS};
use dexfly_core::{ArmId, RobotKind};
use rapier3d::math::{Pose as RPose, Rotation, Vector};

/// Modified-DH parameters `(a_{i-1}, d_i, alpha_{i-1})` of the Franka Panda (public values).
const PANDA_DH: [(f32, f32, f32); ARM_JOINTS] = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -std::f32::consts::FRAC_PI_2),
    (0.0, 0.316, std::f32::consts::FRAC_PI_2),
    (0.0825, 0.0, std::f32::consts::FRAC_PI_2),
    (-0.0825, 0.384, -std::f32::consts::FRAC_PI_2),
    (0.0, 0.0, std::f32::consts::FRAC_PI_2),
    (0.088, 0.0, std::f32::consts::FRAC_PI_2),
];
/// Flange offset along z7 (m).
pub(super) const FLANGE_D: f32 = 0.107;

/// The shoulder (joint 2's origin) of the arm mounted at `mount`: joint 1's height above the
/// base.
pub fn shoulder(mount: &RPose) -> Vector {
    mount.transform_point(Vector::new(0.0, 0.0, PANDA_DH[0].1))
}

/// An upper bound on how far a palm centre gets from the shoulder (m): every link length from
/// joint 2 on, the flange and the palm's offset laid end to end.
pub fn palm_reach_m() -> f32 {
    let links: f32 = PANDA_DH[1..]
        .iter()
        .map(|(a, d, _)| a.abs() + d.abs())
        .sum();
    links + FLANGE_D + 0.03 + super::hand::PALM_HALF[2]
}

/// Origin of joint `i` in the frame of link `i - 1` (the modified-DH translation).
fn dh_origin(i: usize) -> Vector {
    let (a, d, alpha) = PANDA_DH[i];
    Vector::new(a, -d * alpha.sin(), d * alpha.cos())
}

/// Frame of joint `i` in the frame of link `i - 1`; the joint turns about its local z.
pub(super) fn joint_frame(i: usize) -> RPose {
    RPose::from_parts(dh_origin(i), rot_x(PANDA_DH[i].2))
}

/// Link `i` from its joint to the next joint's origin (or the flange, for the last link), in
/// the link's frame: the axis its collider covers.
pub(super) fn link_segment(i: usize) -> Vector {
    if i + 1 < ARM_JOINTS {
        dh_origin(i + 1)
    } else {
        Vector::new(0.0, 0.0, FLANGE_D)
    }
}

/// Arm joint limits (rad). Both robots use Panda kinematics here, so both use its limits.
pub(super) fn joint_limits(_robot: RobotKind) -> [(f32, f32); ARM_JOINTS] {
    PANDA_LIMITS
}

/// Mount poses of the arm bases per robot.
pub fn arm_mounts(robot: RobotKind) -> Vec<(ArmId, RPose)> {
    match robot {
        RobotKind::PandaInspire => {
            vec![(ArmId::Right, frame([0.0, 0.0, 0.75], Rotation::IDENTITY))]
        }
        // Two arms on a torso: shoulders at ±0.3 m, bases upright.
        RobotKind::DualArm => vec![
            (ArmId::Right, frame([0.0, -0.30, 0.75], Rotation::IDENTITY)),
            (ArmId::Left, frame([0.0, 0.30, 0.75], Rotation::IDENTITY)),
        ],
    }
}

/// Joint configuration the arms start in (rad): elbow up, flange pointing forward and down.
pub fn home_configuration(robot: RobotKind, arm: ArmId) -> [f32; ARM_JOINTS] {
    match (robot, arm) {
        (RobotKind::PandaInspire, _) => [0.0, -0.3, 0.0, -2.3, 0.0, 2.0, 0.785],
        (RobotKind::DualArm, ArmId::Right) => [0.4, -0.3, 0.0, -2.3, 0.0, 2.0, 0.785],
        (RobotKind::DualArm, ArmId::Left) => [-0.4, -0.3, 0.0, -2.3, 0.0, 2.0, 0.785],
    }
}

/// Position (m) and angle (rad) error between two poses.
pub fn pose_error(a: &RPose, b: &RPose) -> (f32, f32) {
    let dp = (a.translation - b.translation).length();
    let da = (a.rotation.inverse() * b.rotation)
        .normalize()
        .to_axis_angle()
        .1
        .abs();
    let da = if da > std::f32::consts::PI {
        2.0 * std::f32::consts::PI - da
    } else {
        da
    };
    (dp, da)
}

pub(super) fn rot_x(a: f32) -> Rotation {
    Rotation::from_axis_angle(Vector::X, a)
}
pub(super) fn rot_y(a: f32) -> Rotation {
    Rotation::from_axis_angle(Vector::Y, a)
}
pub(super) fn rot_z(a: f32) -> Rotation {
    Rotation::from_axis_angle(Vector::Z, a)
}
pub(super) fn frame(t: [f32; 3], r: Rotation) -> RPose {
    RPose::from_parts(Vector::new(t[0], t[1], t[2]), r)
}
