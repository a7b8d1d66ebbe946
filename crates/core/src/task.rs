//! The four tasks of the paper and the two robots that perform them.

use serde::{Deserialize, Serialize};
use std::{fmt, str::FromStr};

use crate::Error;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// Single arm: lift the object more than 0.20 m above its start.
    Grasp,
    /// Single arm: pour balls from a cup into a bowl.
    Pour,
    /// Dual arm: lift a box more than 0.15 m with both hands.
    Lift,
    /// Dual arm: right hand gives the object to the left hand.
    Handover,
}

impl Task {
    pub const ALL: [Task; 4] = [Task::Grasp, Task::Pour, Task::Lift, Task::Handover];

    pub fn as_str(self) -> &'static str {
        match self {
            Task::Grasp => "grasp",
            Task::Pour => "pour",
            Task::Lift => "lift",
            Task::Handover => "handover",
        }
    }

    pub fn robot(self) -> RobotKind {
        match self {
            Task::Grasp | Task::Pour => RobotKind::PandaInspire,
            Task::Lift | Task::Handover => RobotKind::DualArm,
        }
    }

    /// Control steps after which an episode without success counts as a failure (paper appendix).
    pub fn max_steps(self) -> u32 {
        match self {
            Task::Handover => 800,
            _ => 600,
        }
    }

    /// Number of objects in the observation (pour observes the cup and the bowl).
    pub fn num_objects(self) -> usize {
        match self {
            Task::Pour => 2,
            _ => 1,
        }
    }
}

impl fmt::Display for Task {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Task {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        Task::ALL
            .into_iter()
            .find(|t| t.as_str() == s)
            .ok_or_else(|| Error::UnknownTask(s.to_owned()))
    }
}

/// Which arm. The single-arm robot's only arm is `Right`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmId {
    Right,
    Left,
}

impl ArmId {
    pub fn as_str(self) -> &'static str {
        match self {
            ArmId::Right => "right",
            ArmId::Left => "left",
        }
    }
    pub fn index(self) -> usize {
        match self {
            ArmId::Right => 0,
            ArmId::Left => 1,
        }
    }
}

impl fmt::Display for ArmId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ArmId {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "right" => Ok(ArmId::Right),
            "left" => Ok(ArmId::Left),
            _ => Err(Error::UnknownArm(s.to_owned())),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotKind {
    /// Franka Panda kinematics (7 DoF) with an Inspire-style 6-actuator, 12-joint hand.
    PandaInspire,
    /// Two 7-DoF arms (RM75-like) on a fixed torso, each with a 6-actuator hand.
    DualArm,
}

impl RobotKind {
    pub fn as_str(self) -> &'static str {
        match self {
            RobotKind::PandaInspire => "panda_inspire",
            RobotKind::DualArm => "dual_arm",
        }
    }
    pub fn arms(self) -> &'static [ArmId] {
        match self {
            RobotKind::PandaInspire => &[ArmId::Right],
            RobotKind::DualArm => &[ArmId::Right, ArmId::Left],
        }
    }
}

impl fmt::Display for RobotKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for RobotKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "panda_inspire" => Ok(RobotKind::PandaInspire),
            "dual_arm" => Ok(RobotKind::DualArm),
            _ => Err(Error::UnknownRobot(s.to_owned())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_round_trips_through_str() {
        for t in Task::ALL {
            assert_eq!(t.as_str().parse::<Task>().unwrap(), t);
        }
        assert_eq!(
            "stack".parse::<Task>(),
            Err(Error::UnknownTask("stack".into()))
        );
    }
}
