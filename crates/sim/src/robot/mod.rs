//! Robots as rapier multibodies: each arm and its hand is ONE reduced-coordinate multibody with
//! force-based position motors (the setting that held grasps here, see DESIGN.md). Arm links
//! carry no gravity (a stand-in for the robot's gravity compensation); fingers are driven by six
//! actuators whose targets map onto twelve coupled joints.
//!
//! - `kinematics`: Panda DH table and joint limits, arm mounts, home postures.
//! - `hand`: the Inspire-style hand's geometry, joint ranges and actuator coupling.
//! - `rig`: [`ArmRig::build`], reading the joints and setting their motors.
//! - `ik`: damped-least-squares IK, the start-posture search and [`ArmRig::command`].

mod hand;
mod ik;
mod kinematics;
mod rig;

pub use hand::PALM_HALF;
pub use kinematics::{arm_mounts, home_configuration, palm_reach_m, pose_error, shoulder};
pub use rig::{ARM_DOF, ArmRig, Gains};
