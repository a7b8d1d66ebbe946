//! The one place where every observation and action dimension is named. Exports (LeRobot
//! feature names, HDF5 attributes), the dashboard and the policies all read these names.

use crate::{ArmId, RobotKind, Task};

/// Arm joints per arm (7-DoF arms on both robots).
pub const ARM_JOINTS: usize = 7;
/// Hand joints per hand: thumb yaw, thumb pitch, thumb intermediate, thumb distal, and
/// proximal + distal for each of the four fingers.
pub const HAND_JOINTS: usize = 12;
/// Hand actuators per hand: thumb yaw, thumb bend, index, middle, ring, little.
pub const HAND_ACTUATORS: usize = 6;
/// Object state: position (3), quaternion xyzw (4), linear velocity (3), angular velocity (3).
pub const OBJECT_STATE: usize = 13;
/// Per-arm proprioception: joint positions, joint velocities (arm + hand), end-effector pose.
pub const ARM_PROPRIO: usize = 2 * (ARM_JOINTS + HAND_JOINTS) + 7;
/// Per-arm action: end-effector target position (3) + quaternion xyzw (4) + hand actuators.
pub const ARM_ACTION: usize = 7 + HAND_ACTUATORS;

pub const PANDA_JOINTS: [&str; ARM_JOINTS] = [
    "joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7",
];

/// Franka Panda joint limits (rad), from Franka's published specification.
pub const PANDA_LIMITS: [(f32, f32); ARM_JOINTS] = [
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
];

pub const HAND_JOINT_NAMES: [&str; HAND_JOINTS] = [
    "thumb_yaw",
    "thumb_pitch",
    "thumb_intermediate",
    "thumb_distal",
    "index_proximal",
    "index_distal",
    "middle_proximal",
    "middle_distal",
    "ring_proximal",
    "ring_distal",
    "little_proximal",
    "little_distal",
];

pub const HAND_ACTUATOR_NAMES: [&str; HAND_ACTUATORS] = [
    "thumb_yaw",
    "thumb_bend",
    "index",
    "middle",
    "ring",
    "little",
];

const POSE_NAMES: [&str; 7] = ["x", "y", "z", "qx", "qy", "qz", "qw"];
const OBJECT_NAMES: [&str; OBJECT_STATE] = [
    "x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz", "wx", "wy", "wz",
];

/// Offsets of one arm's blocks inside the flat observation and action vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArmLayout {
    pub arm: ArmId,
    pub proprio_offset: usize,
    pub action_offset: usize,
}

/// Flat vector layout of a task: `obs = [objects..., arm0 proprio, arm1 proprio]`,
/// `action = [arm0 action, arm1 action]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    pub task: Task,
    pub num_objects: usize,
    pub arms: Vec<ArmLayout>,
}

impl Layout {
    pub fn of(task: Task) -> Layout {
        let num_objects = task.num_objects();
        let arms = task
            .robot()
            .arms()
            .iter()
            .enumerate()
            .map(|(i, &arm)| ArmLayout {
                arm,
                proprio_offset: num_objects * OBJECT_STATE + i * ARM_PROPRIO,
                action_offset: i * ARM_ACTION,
            })
            .collect();
        Layout {
            task,
            num_objects,
            arms,
        }
    }

    pub fn obs_dim(&self) -> usize {
        self.num_objects * OBJECT_STATE + self.arms.len() * ARM_PROPRIO
    }

    pub fn action_dim(&self) -> usize {
        self.arms.len() * ARM_ACTION
    }

    pub fn object_names(&self) -> Vec<&'static str> {
        match self.task {
            Task::Pour => vec!["cup", "bowl"],
            _ => vec!["object"],
        }
    }

    /// Names of arm joints (without the arm prefix), per robot.
    pub fn arm_joint_names(robot: RobotKind) -> [&'static str; ARM_JOINTS] {
        match robot {
            RobotKind::PandaInspire | RobotKind::DualArm => PANDA_JOINTS,
        }
    }

    /// `obs` dimension names, e.g. `object.x`, `right.joint1.pos`, `right.thumb_yaw.vel`,
    /// `right.ee.qw`.
    pub fn obs_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.obs_dim());
        for obj in self.object_names() {
            names.extend(OBJECT_NAMES.iter().map(|c| format!("{obj}.{c}")));
        }
        let joints = Self::arm_joint_names(self.task.robot());
        for a in &self.arms {
            let arm = a.arm.as_str();
            for kind in ["pos", "vel"] {
                for j in joints.iter().chain(HAND_JOINT_NAMES.iter()) {
                    names.push(format!("{arm}.{j}.{kind}"));
                }
            }
            names.extend(POSE_NAMES.iter().map(|c| format!("{arm}.ee.{c}")));
        }
        names
    }

    /// `action` dimension names, e.g. `right.ee_target.x`, `left.hand.index`.
    pub fn action_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.action_dim());
        for a in &self.arms {
            let arm = a.arm.as_str();
            names.extend(POSE_NAMES.iter().map(|c| format!("{arm}.ee_target.{c}")));
            names.extend(
                HAND_ACTUATOR_NAMES
                    .iter()
                    .map(|h| format!("{arm}.hand.{h}")),
            );
        }
        names
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_match_dimensions_for_every_task() {
        for t in Task::ALL {
            let l = Layout::of(t);
            assert_eq!(l.obs_names().len(), l.obs_dim(), "{t}");
            assert_eq!(l.action_names().len(), l.action_dim(), "{t}");
            let mut n = l.obs_names();
            n.sort();
            n.dedup();
            assert_eq!(n.len(), l.obs_dim(), "duplicate names in {t}");
        }
        assert_eq!(Layout::of(Task::Grasp).obs_dim(), 13 + 45);
        assert_eq!(Layout::of(Task::Pour).obs_dim(), 26 + 45);
        assert_eq!(Layout::of(Task::Lift).action_dim(), 26);
    }
}
