//! Inverse kinematics on the palm pose: damped least squares on rapier's multibody Jacobian with
//! a null-space pull toward a mid-range posture, the start-posture search every episode begins
//! from, and the per-step command that drives the arm through it.

use dexfly_core::RobotKind;
use dexfly_core::layout::{ARM_JOINTS, HAND_ACTUATORS};
use rapier3d::math::Pose as RPose;
use rapier3d::prelude::*;

use super::kinematics::{home_configuration, pose_error};
use super::rig::{ARM_DOF, ArmRig};

/// Posture the IK's null-space term pulls toward: elbow bent, wrist mid-range.
const NOMINAL_POSTURE: [f32; ARM_JOINTS] = [0.0, -0.2, 0.0, -2.2, 0.0, 2.0, 0.0];

impl ArmRig {
    /// Solve IK for a palm pose and teleport the arm there: the start posture of every episode of
    /// a task. Several wrist-roll seeds are tried and the solution that reaches the pose with the
    /// most room to the joint limits wins (deterministic: the seeds are fixed).
    pub fn solve_home(&mut self, world: &mut PhysicsWorld, robot: RobotKind, palm: &RPose) {
        let seed = home_configuration(robot, self.arm);
        let mut best: Option<(f32, [f32; ARM_DOF])> = None;
        let seeds = [-2.3f32, -1.5, -0.75, 0.0, 0.75, 1.5, 2.3]
            .into_iter()
            .flat_map(|roll| [-1.0f32, 0.0, 1.0].into_iter().map(move |q5| (roll, q5)));
        for (roll, q5) in seeds {
            {
                let mut q = self.joint_positions(world);
                q[..ARM_JOINTS].copy_from_slice(&seed);
                q[ARM_JOINTS - 1] = roll;
                q[4] = q5;
                self.set_configuration(world, &q);
                let q = self.ik_from_current(world, palm, 600);
                self.set_configuration(world, &q);
                let (dp, da) = pose_error(&self.palm_pose(world), palm);
                let margin = (0..ARM_JOINTS)
                    .map(|k| {
                        let (lo, hi) = self.limits[k];
                        (q[k] - lo).min(hi - q[k])
                    })
                    .fold(f32::INFINITY, f32::min);
                // Reach first (cm, tenths of a rad), then room to the limits.
                let score = 100.0 * dp + 10.0 * da - margin.min(0.6);
                if best.is_none_or(|(b, _)| score < b) {
                    best = Some((score, q));
                }
            }
        }
        if let Some((_, q)) = best {
            self.set_configuration(world, &q);
        }
    }

    fn ik_from_current(&self, world: &PhysicsWorld, palm: &RPose, iters: usize) -> [f32; ARM_DOF] {
        let q = self.joint_positions(world);
        self.solve_ik(world, palm, &q, iters, 0.5)
    }

    /// Damped least squares on the palm pose, with a pull toward a mid-range posture in the
    /// arm's null space (the 7th DoF): plain DLS drifted into wrist limits and then whipped.
    /// Starts from `q_start` and returns clamped joint positions; the hand joints are copied.
    pub fn solve_ik(
        &self,
        world: &PhysicsWorld,
        palm: &RPose,
        q_start: &[f32; ARM_DOF],
        iters: usize,
        null_gain: f32,
    ) -> [f32; ARM_DOF] {
        use nalgebra::{SMatrix, SVector};
        let target = *palm * self.palm_offset.inverse();
        let (mb, _) = world
            .multibody_joints
            .get(self.joints[0])
            .expect("rig joints exist");
        let q_now = self.joint_positions(world);
        let branch = mb.kinematic_branch(self.link_ids[ARM_JOINTS - 1]);
        let mut cols = [0usize; ARM_JOINTS];
        for k in 0..ARM_JOINTS {
            cols[k] = mb
                .link(self.link_ids[k])
                .expect("rig link ids are valid")
                .assembly_id();
        }
        let mut jac = rapier3d::math::Jacobian::<f32>::zeros(0);
        let mut disp = vec![0.0; mb.ndofs()];
        let mut q = *q_start;
        let lambda2 = 0.03f32 * 0.03;
        for _ in 0..iters {
            for k in 0..ARM_JOINTS {
                disp[cols[k]] = q[k] - q_now[k];
            }
            let pose = mb.forward_kinematics_single_branch(
                &world.bodies,
                &branch,
                Some(&disp),
                Some(&mut jac),
            );
            let dl = target.translation - pose.translation;
            let da = (target.rotation * pose.rotation.inverse())
                .normalize()
                .to_scaled_axis();
            let err = SVector::<f32, 6>::new(dl.x, dl.y, dl.z, da.x, da.y, da.z);
            let mut j = SMatrix::<f32, 6, ARM_JOINTS>::zeros();
            for k in 0..ARM_JOINTS {
                j.set_column(k, &jac.column(cols[k]));
            }
            let jjt = j * j.transpose() + SMatrix::<f32, 6, 6>::identity() * lambda2;
            let Some(inv) = jjt.try_inverse() else { break };
            let pinv = j.transpose() * inv;
            let mut dq = pinv * err;
            let null = SMatrix::<f32, ARM_JOINTS, ARM_JOINTS>::identity() - pinv * j;
            let mut bias = SVector::<f32, ARM_JOINTS>::zeros();
            for k in 0..ARM_JOINTS {
                let (lo, hi) = self.limits[k];
                let mid = NOMINAL_POSTURE[k].clamp(lo, hi);
                bias[k] = null_gain * (mid - q[k]) / (hi - lo).max(1e-3);
            }
            dq += null * bias;
            for k in 0..ARM_JOINTS {
                let (lo, hi) = self.limits[k];
                q[k] = (q[k] + dq[k].clamp(-0.3, 0.3)).clamp(lo + 1e-3, hi - 1e-3);
            }
        }
        q
    }

    /// Solve IK for a palm target and set new arm joint targets; hand actuators (0..1) map to
    /// finger joint targets. The arm motors get the step's joint velocity as feed-forward.
    pub fn command(
        &mut self,
        world: &mut PhysicsWorld,
        palm_target: &RPose,
        hand: &[f32; HAND_ACTUATORS],
        control_dt: f32,
    ) {
        // Start from the previous target so tracking error does not feed back into the solution.
        let sol = self.solve_ik(world, palm_target, &self.targets, 6, 0.0);
        // Limit the joint speed so a far target does not whip the arm; scale the whole step so
        // the palm still moves along the commanded direction.
        let max_step = 2.0 * control_dt;
        let largest = (0..ARM_JOINTS)
            .map(|k| (sol[k] - self.targets[k]).abs())
            .fold(0.0, f32::max);
        let scale = if largest > max_step {
            max_step / largest
        } else {
            1.0
        };
        let mut vel = [0.0; ARM_DOF];
        for k in 0..ARM_JOINTS {
            let prev = self.targets[k];
            let t = prev + (sol[k] - prev) * scale;
            vel[k] = (t - prev) / control_dt;
            self.targets[k] = t;
        }
        self.targets[ARM_JOINTS..].copy_from_slice(&super::hand::joint_targets(hand));
        self.hand_cmd = *hand;
        self.apply_motors(world, &vel);
    }
}
