//! A synthetic human hand: the 25 WebXR joints of a hand posed by six "intent" values with the
//! robot hand's meaning (thumb yaw, thumb bend, index … little closure, 0 = open, 1 = closed).
//! Tests and fixtures make hand-tracking recordings with it; nothing in a real recording's path
//! uses it. Its fingers are the robot's chain in human proportions (three phalanges, the last two
//! sharing the robot distal joint's bend); its thumb follows the robot thumb's chain (yaw, then
//! three segments bending together), so an open synthetic thumb lies back along the palm as the
//! robot's does, which a real thumb does not.

use dexfly_core::ArmId;
use dexfly_core::hand::{FINGER_Y, PALM_HALF, THUMB_BASE, joint_targets};
use dexfly_core::layout::HAND_ACTUATORS;
use nalgebra::{Isometry3, Point3, Rotation3, Vector3};

use crate::recording::HandPose;
use crate::webxr::{JOINTS, PALM_FROM_WRIST_M, wrist_to_palm};

/// Segment lengths of a human hand (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanHand {
    /// Proximal, intermediate, distal phalanx of index … little.
    pub phalanges: [[f32; 3]; 4],
    /// Metacarpal, proximal and distal segment of the thumb.
    pub thumb: [f32; 3],
}

impl HumanHand {
    /// An adult hand (about 0.19 m wrist to middle fingertip).
    pub fn adult() -> HumanHand {
        HumanHand {
            phalanges: [
                [0.046, 0.026, 0.019],
                [0.050, 0.029, 0.020],
                [0.047, 0.028, 0.020],
                [0.038, 0.021, 0.018],
            ],
            thumb: [0.032, 0.027, 0.024],
        }
    }

    /// The joints in the palm frame (robot palm axes, origin at the palm centre), for a hand laid
    /// out as the robot's (a left hand's).
    fn joints_palm(&self, intent: &[f32; HAND_ACTUATORS]) -> [Vector3<f32>; JOINTS] {
        let q = joint_targets(intent);
        let mut j = [Vector3::zeros(); JOINTS];
        j[0] = Vector3::new(-PALM_FROM_WRIST_M, 0.0, 0.0);
        // Thumb: metacarpal joint at the robot's knuckle, yaw about the palm normal.
        let yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), q[0]);
        let base = Vector3::from(THUMB_BASE);
        j[1] = base;
        let (mut phi, mut local) = (0.0, Vector3::zeros());
        for s in 0..3 {
            phi += q[1 + s];
            local += Vector3::new(phi.sin(), 0.0, phi.cos()) * self.thumb[s];
            j[2 + s] = base + yaw * local;
        }
        // Fingers: metacarpal joint near the wrist, the knuckle at the palm's front edge.
        for f in 0..4 {
            let k = 5 + 5 * f;
            let (a, b) = (q[4 + 2 * f], q[5 + 2 * f]);
            let knuckle = Vector3::new(PALM_HALF[0], FINGER_Y[f], 0.0);
            j[k] = Vector3::new(-0.03, 0.4 * FINGER_Y[f], 0.0);
            j[k + 1] = knuckle;
            // The robot's distal bend split between the two human interphalangeal joints.
            let angles = [a, a + 0.6 * b, a + b];
            let mut p = knuckle;
            for (s, ang) in angles.iter().enumerate() {
                p += Vector3::new(ang.cos(), 0.0, ang.sin()) * self.phalanges[f][s];
                j[k + 2 + s] = p;
            }
        }
        j
    }

    /// The hand at `wrist` (the WebXR wrist joint's pose in the recording frame) posed by
    /// `intent`; `arm` says which human hand (a right hand is the mirror image).
    pub fn pose(
        &self,
        wrist: Isometry3<f32>,
        intent: &[f32; HAND_ACTUATORS],
        arm: ArmId,
    ) -> HandPose {
        let wp = wrist_to_palm();
        let mut joints = [Point3::origin(); JOINTS];
        for (out, p) in joints.iter_mut().zip(self.joints_palm(intent)) {
            let mut p = p;
            if arm == ArmId::Right {
                p.y = -p.y;
            }
            *out = wrist * (wp * Point3::from(p));
        }
        // The wrist joint itself sits at the wrist pose.
        joints[0] = Point3::from(wrist.translation.vector);
        HandPose { wrist, joints }
    }
}
