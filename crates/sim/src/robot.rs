//! Robots as rapier multibodies: each arm and its hand is ONE reduced-coordinate multibody with
//! force-based position motors (the setting that held grasps here, see DESIGN.md). Arm links
//! carry no gravity (a stand-in for the robot's gravity compensation); fingers are driven by six
//! actuators whose targets map onto twelve coupled joints.

use dexfly_core::layout::{ARM_JOINTS, HAND_ACTUATORS, HAND_JOINTS, PANDA_LIMITS};
use dexfly_core::{ArmId, RobotKind};
use rapier3d::dynamics::JointAxesMask;
use rapier3d::math::{Pose as RPose, Rotation, Vector};
use rapier3d::prelude::*;

use crate::objects::{GROUP_OBJECT, GROUP_ROBOT, GROUP_TABLE};

/// Number of generalized coordinates of one arm + hand.
pub const ARM_DOF: usize = ARM_JOINTS + HAND_JOINTS;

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
const FLANGE_D: f32 = 0.107;

/// Palm geometry (palm frame: x = finger direction, z = palm normal, origin at palm centre).
pub const PALM_HALF: [f32; 3] = [0.05, 0.045, 0.012];
const FINGER_Y: [f32; 4] = [0.033, 0.011, -0.011, -0.033];
const FINGER_LEN: [f32; 2] = [0.045, 0.04];
const FINGER_RADIUS: f32 = 0.0085;
const THUMB_BASE: [f32; 3] = [-0.025, 0.0, 0.012];
const THUMB_LEN: [f32; 3] = [0.024, 0.02, 0.018];
const THUMB_RADIUS: f32 = 0.009;

/// Joint-space range each hand joint covers as its actuator goes 0 (open) → 1 (closed).
/// Order = `HAND_JOINT_NAMES`.
const HAND_RANGE: [(f32, f32); HAND_JOINTS] = [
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

/// Motor gains. Finger weights 1 / 0.3 / 0.2 base→tip kept fingers from rolling over edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    pub arm_stiffness: f32,
    pub arm_damping: f32,
    pub arm_max_torque: f32,
    pub finger_stiffness: f32,
    pub finger_damping: f32,
    pub finger_max_torque: f32,
    pub thumb_factor: f32,
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            arm_stiffness: 2000.0,
            arm_damping: 100.0,
            arm_max_torque: 500.0,
            finger_stiffness: 2.0,
            finger_damping: 0.02,
            finger_max_torque: 0.25,
            thumb_factor: 3.0,
        }
    }
}

/// One arm + hand multibody and its bookkeeping.
#[derive(Debug, Clone)]
pub struct ArmRig {
    pub arm: ArmId,
    pub base: RigidBodyHandle,
    /// Joint handles in layout order: 7 arm joints then 12 hand joints.
    pub joints: Vec<MultibodyJointHandle>,
    /// Link bodies in the same order (link i is moved by joint i).
    pub bodies: Vec<RigidBodyHandle>,
    pub link_ids: Vec<usize>,
    pub limits: [(f32, f32); ARM_DOF],
    /// Palm frame in the last arm link's frame.
    pub palm_offset: RPose,
    pub palm_collider: ColliderHandle,
    /// Colliders of the thumb, index and middle fingertips (distal links), for rewards.
    pub tip_colliders: Vec<ColliderHandle>,
    /// Current joint targets (layout order).
    pub targets: [f32; ARM_DOF],
    /// Hand actuator targets last commanded (0..1).
    pub hand_cmd: [f32; HAND_ACTUATORS],
    gains: Gains,
    /// Frame names of recorded link poses (`right.link1` …).
    pub frame_names: Vec<String>,
}

/// Posture the IK's null-space term pulls toward: elbow bent, wrist mid-range.
const NOMINAL_POSTURE: [f32; ARM_JOINTS] = [0.0, -0.2, 0.0, -2.2, 0.0, 2.0, 0.0];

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

fn rot_x(a: f32) -> Rotation {
    Rotation::from_axis_angle(Vector::X, a)
}
fn rot_y(a: f32) -> Rotation {
    Rotation::from_axis_angle(Vector::Y, a)
}
fn rot_z(a: f32) -> Rotation {
    Rotation::from_axis_angle(Vector::Z, a)
}
fn frame(t: [f32; 3], r: Rotation) -> RPose {
    RPose::from_parts(Vector::new(t[0], t[1], t[2]), r)
}

/// A revolute joint about the local z axis of `parent_frame` (the DH convention); rapier's free
/// angular axis is X, so both frames are rotated to bring X onto the hinge axis.
fn hinge(parent_frame: RPose, axis_to_x: Rotation) -> GenericJoint {
    GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
        .local_frame1(RPose::from_parts(
            parent_frame.translation,
            parent_frame.rotation * axis_to_x,
        ))
        .local_frame2(RPose::from_rotation(axis_to_x))
        .motor_model(JointAxis::AngX, MotorModel::ForceBased)
        .contacts_enabled(false)
        .build()
}

fn robot_groups(with_table: bool) -> InteractionGroups {
    let filter = if with_table {
        GROUP_OBJECT | GROUP_TABLE
    } else {
        GROUP_OBJECT
    };
    InteractionGroups::new(GROUP_ROBOT, filter, InteractionTestMode::And)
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

/// One finger segment: a capsule link hinged on its parent.
fn finger_segment(
    world: &mut PhysicsWorld,
    parent: RigidBodyHandle,
    parent_world: RPose,
    joint_frame: RPose,
    axis_to_x: Rotation,
    seg: Vector,
    radius: f32,
    limits: (f32, f32),
    is_tip: bool,
) -> (
    RigidBodyHandle,
    MultibodyJointHandle,
    RPose,
    Option<ColliderHandle>,
) {
    let world_pose = parent_world * joint_frame;
    let body = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(world_pose)
            .gravity_scale(0.0)
            .can_sleep(false),
    );
    let len = seg.length();
    let coll = ColliderBuilder::capsule_y(len * 0.5, radius)
        .position(RPose::from_parts(
            seg * 0.5,
            Rotation::from_rotation_arc(Vector::Y, seg / len),
        ))
        .density(1000.0)
        .friction(1.2)
        .collision_groups(robot_groups(true))
        .build();
    let ch = world
        .colliders
        .insert_with_parent(coll, body, &mut world.bodies);
    let mut j = hinge(joint_frame, axis_to_x);
    j.set_limits(
        JointAxis::AngX,
        [limits.0.min(limits.1) - 0.05, limits.0.max(limits.1) + 0.05],
    );
    let h = world
        .multibody_joints
        .insert(parent, body, j, true)
        .expect("a fresh finger link always joins its parent's multibody");
    (body, h, world_pose, is_tip.then_some(ch))
}

impl ArmRig {
    /// Build one arm + hand multibody rooted at a fixed base body at `mount`.
    pub fn build(
        world: &mut PhysicsWorld,
        robot: RobotKind,
        arm: ArmId,
        mount: RPose,
        gains: Gains,
    ) -> ArmRig {
        let prefix = arm.as_str();
        let base = world.bodies.insert(RigidBodyBuilder::fixed().pose(mount));
        let mut bodies = Vec::with_capacity(ARM_DOF);
        let mut joints = Vec::with_capacity(ARM_DOF);
        let mut frame_names = Vec::with_capacity(ARM_DOF);
        // Both robots use Panda kinematics here, so both use its joint limits.
        let _ = robot;
        let arm_limits = PANDA_LIMITS;

        let link_body = |world: &mut PhysicsWorld, at: RPose| {
            world.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(at)
                    .gravity_scale(0.0)
                    .can_sleep(false),
            )
        };

        // Arm: a chain of 7 DH links; capsule colliders from each joint to the next.
        let mut parent = base;
        let mut parent_world = mount;
        let z_to_x = rot_y(-std::f32::consts::FRAC_PI_2);
        for i in 0..ARM_JOINTS {
            let (a, d, alpha) = PANDA_DH[i];
            let parent_frame = RPose::from_parts(
                Vector::new(a, -d * alpha.sin(), d * alpha.cos()),
                rot_x(alpha),
            );
            let world_pose = parent_world * parent_frame;
            let body = link_body(world, world_pose);
            // Segment to the next joint origin (or the flange for the last link).
            let next = if i + 1 < ARM_JOINTS {
                let (a2, d2, al2) = PANDA_DH[i + 1];
                Vector::new(a2, -d2 * al2.sin(), d2 * al2.cos())
            } else {
                Vector::new(0.0, 0.0, FLANGE_D)
            };
            let len = next.length();
            if len > 1e-3 {
                let dir = next / len;
                let rot = Rotation::from_rotation_arc(Vector::Y, dir);
                // Proximal links never reach the table; only the forearm and wrist collide with it.
                let coll = ColliderBuilder::capsule_y(len * 0.5, 0.045)
                    .position(RPose::from_parts(next * 0.5, rot))
                    .density(600.0)
                    .collision_groups(robot_groups(i >= 4))
                    .build();
                world
                    .colliders
                    .insert_with_parent(coll, body, &mut world.bodies);
            } else {
                let coll = ColliderBuilder::ball(0.05)
                    .density(600.0)
                    .collision_groups(robot_groups(i >= 4))
                    .build();
                world
                    .colliders
                    .insert_with_parent(coll, body, &mut world.bodies);
            }
            let mut j = hinge(parent_frame, z_to_x);
            j.set_limits(JointAxis::AngX, [arm_limits[i].0, arm_limits[i].1]);
            let h = world
                .multibody_joints
                .insert(parent, body, j, true)
                .expect("a fresh chain link always joins its parent's multibody");
            joints.push(h);
            bodies.push(body);
            frame_names.push(format!("{prefix}.link{}", i + 1));
            parent = body;
            parent_world = world_pose;
        }
        let wrist = parent;
        let wrist_world = parent_world;

        // Palm frame: the palm plate is mounted across the flange, its normal (z) along the flange
        // axis and its fingers along the wrist's x. A top-down grasp then uses the arm's
        // canonical flange-down posture, with the wrist joints mid-range.
        let palm_offset = RPose::from_parts(
            Vector::new(0.0, 0.0, FLANGE_D + 0.03 + PALM_HALF[2]),
            Rotation::IDENTITY,
        );
        let palm_collider = world.colliders.insert_with_parent(
            ColliderBuilder::cuboid(PALM_HALF[0], PALM_HALF[1], PALM_HALF[2])
                .position(palm_offset)
                .density(400.0)
                .friction(1.0)
                .collision_groups(robot_groups(true))
                .build(),
            wrist,
            &mut world.bodies,
        );
        // Wrist housing between flange and palm, kept inside the palm's outline.
        world.colliders.insert_with_parent(
            ColliderBuilder::cylinder(0.02, 0.035)
                .position(RPose::from_parts(
                    Vector::new(0.0, 0.0, FLANGE_D + 0.015),
                    rot_x(std::f32::consts::FRAC_PI_2),
                ))
                .density(400.0)
                .collision_groups(robot_groups(true))
                .build(),
            wrist,
            &mut world.bodies,
        );

        let mut tip_colliders = Vec::new();
        let mut hand_limits = [(0.0, 0.0); HAND_JOINTS];
        for (k, r) in HAND_RANGE.iter().enumerate() {
            hand_limits[k] = *r;
        }
        // Thumb: yaw about the palm normal, then pitch/intermediate/distal about the thumb's y.
        let y_to_x = rot_z(-std::f32::consts::FRAC_PI_2).inverse(); // maps x onto +y
        let x_about_z = rot_y(-std::f32::consts::FRAC_PI_2); // maps x onto +z
        let thumb_yaw_frame = palm_offset * frame(THUMB_BASE, Rotation::IDENTITY);
        let thumb_yaw_frame_wrist =
            RPose::from_parts(thumb_yaw_frame.translation, thumb_yaw_frame.rotation);
        {
            // The yaw link is a short knuckle; give it its own small collider so it has mass.
            let world_pose = wrist_world * thumb_yaw_frame_wrist;
            let body = link_body(world, world_pose);
            world.colliders.insert_with_parent(
                ColliderBuilder::ball(0.011)
                    .density(1000.0)
                    .collision_groups(robot_groups(true))
                    .build(),
                body,
                &mut world.bodies,
            );
            let mut j = hinge(thumb_yaw_frame_wrist, x_about_z);
            j.set_limits(
                JointAxis::AngX,
                [HAND_RANGE[0].0 - 0.05, HAND_RANGE[0].1 + 0.05],
            );
            let h = world
                .multibody_joints
                .insert(wrist, body, j, true)
                .expect("thumb knuckle joins");
            joints.push(h);
            bodies.push(body);
            frame_names.push(format!("{prefix}.thumb_yaw"));
            // Pitch, intermediate, distal: segments along the thumb's z, bending toward +x.
            let mut parent = body;
            let mut parent_world = world_pose;
            let mut offset = [0.0, 0.0, 0.0];
            for (s, name) in ["thumb_pitch", "thumb_intermediate", "thumb_distal"]
                .iter()
                .enumerate()
            {
                let seg = Vector::new(0.0, 0.0, THUMB_LEN[s]);
                let (b, h, wp, tip) = finger_segment(
                    world,
                    parent,
                    parent_world,
                    frame(offset, Rotation::IDENTITY),
                    y_to_x,
                    seg,
                    THUMB_RADIUS,
                    HAND_RANGE[1 + s],
                    s == 2,
                );
                frame_names.push(format!("{prefix}.{name}"));
                joints.push(h);
                bodies.push(b);
                if let Some(t) = tip {
                    tip_colliders.push(t);
                }
                parent = b;
                parent_world = wp;
                offset = [0.0, 0.0, THUMB_LEN[s]];
            }
        }
        // Fingers: proximal + distal, along the palm's x, bending toward the palm normal.
        let minus_y_to_x = rot_z(-std::f32::consts::FRAC_PI_2);
        let finger_names = ["index", "middle", "ring", "little"];
        for (f, fname) in finger_names.iter().enumerate() {
            let base_frame =
                palm_offset * frame([PALM_HALF[0], FINGER_Y[f], 0.0], Rotation::IDENTITY);
            let mut parent = wrist;
            let mut parent_world = wrist_world;
            let mut jf = base_frame;
            for s in 0..2 {
                let seg = Vector::new(FINGER_LEN[s], 0.0, 0.0);
                let part = if s == 0 { "proximal" } else { "distal" };
                let (b, h, wp, tip) = finger_segment(
                    world,
                    parent,
                    parent_world,
                    jf,
                    minus_y_to_x,
                    seg,
                    FINGER_RADIUS,
                    HAND_RANGE[4 + 2 * f + s],
                    s == 1 && f < 2,
                );
                frame_names.push(format!("{prefix}.{fname}_{part}"));
                joints.push(h);
                bodies.push(b);
                if let Some(t) = tip {
                    tip_colliders.push(t);
                }
                parent = b;
                parent_world = wp;
                jf = frame([FINGER_LEN[0], 0.0, 0.0], Rotation::IDENTITY);
            }
        }

        let mut limits = [(0.0, 0.0); ARM_DOF];
        limits[..ARM_JOINTS].copy_from_slice(&arm_limits);
        limits[ARM_JOINTS..].copy_from_slice(&hand_limits);
        let link_ids = joints
            .iter()
            .map(|h| {
                world
                    .multibody_joints
                    .get(*h)
                    .expect("joint just inserted")
                    .1
            })
            .collect();
        {
            let (mb, _) = world
                .multibody_joints
                .get_mut(joints[0])
                .expect("joint just inserted");
            mb.set_self_contacts_enabled(false);
        }
        let mut rig = ArmRig {
            arm,
            base,
            joints,
            bodies,
            link_ids,
            limits,
            palm_offset,
            palm_collider,
            tip_colliders,
            targets: [0.0; ARM_DOF],
            hand_cmd: [0.0; HAND_ACTUATORS],
            gains,
            frame_names,
        };
        let mut q0 = [0.0; ARM_DOF];
        q0[..ARM_JOINTS].copy_from_slice(&home_configuration(robot, arm));
        for k in 0..HAND_JOINTS {
            q0[ARM_JOINTS + k] = HAND_RANGE[k].0;
        }
        rig.set_configuration(world, &q0);
        rig
    }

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

    /// Teleport the arm to a joint configuration at rest and hold it (used at reset).
    pub fn set_configuration(&mut self, world: &mut PhysicsWorld, q: &[f32; ARM_DOF]) {
        let (mb, _) = world
            .multibody_joints
            .get_mut(self.joints[0])
            .expect("rig joints exist");
        let mut disp = vec![0.0; mb.ndofs()];
        for (k, &id) in self.link_ids.iter().enumerate() {
            let link = mb.link(id).expect("rig link ids are valid");
            disp[link.assembly_id()] = q[k] - link.joint.coords()[3];
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
        self.targets = *q;
        self.apply_motors(world, &[0.0; ARM_DOF]);
    }

    /// Joint positions (layout order).
    pub fn joint_positions(&self, world: &PhysicsWorld) -> [f32; ARM_DOF] {
        let (mb, _) = world
            .multibody_joints
            .get(self.joints[0])
            .expect("rig joints exist");
        let mut q = [0.0; ARM_DOF];
        for (k, &id) in self.link_ids.iter().enumerate() {
            q[k] = mb.link(id).expect("rig link ids are valid").joint.coords()[3];
        }
        q
    }

    /// Joint velocities (layout order).
    pub fn joint_velocities(&self, world: &PhysicsWorld) -> [f32; ARM_DOF] {
        let (mb, _) = world
            .multibody_joints
            .get(self.joints[0])
            .expect("rig joints exist");
        let mut v = [0.0; ARM_DOF];
        for (k, &id) in self.link_ids.iter().enumerate() {
            let link = mb.link(id).expect("rig link ids are valid");
            v[k] = mb.joint_velocity(link)[0];
        }
        v
    }

    /// World pose of the palm frame (the end-effector the actions command).
    pub fn palm_pose(&self, world: &PhysicsWorld) -> RPose {
        *world.bodies[self.bodies[ARM_JOINTS - 1]].position() * self.palm_offset
    }

    /// World poses of all links (layout order), for recording.
    pub fn link_poses(&self, world: &PhysicsWorld) -> Vec<RPose> {
        self.bodies
            .iter()
            .map(|b| *world.bodies[*b].position())
            .collect()
    }

    /// Solve IK for a palm target and set new arm joint targets; hand actuators (0..1) map to
    /// finger joint targets. `vel_ff` is the arm joint velocity feed-forward (rad/s).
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
        for k in 0..HAND_JOINTS {
            let c = hand[HAND_ACTUATOR_OF[k]].clamp(0.0, 1.0);
            let (open, closed) = HAND_RANGE[k];
            self.targets[ARM_JOINTS + k] = open + (closed - open) * c;
        }
        self.hand_cmd = *hand;
        self.apply_motors(world, &vel);
    }

    fn apply_motors(&self, world: &mut PhysicsWorld, vel: &[f32; ARM_DOF]) {
        let g = self.gains;
        let (mb, _) = world
            .multibody_joints
            .get_mut(self.joints[0])
            .expect("rig joints exist");
        for (k, &id) in self.link_ids.iter().enumerate() {
            let (stiff, damp, cap) = if k < ARM_JOINTS {
                (g.arm_stiffness, g.arm_damping, g.arm_max_torque)
            } else {
                let hk = k - ARM_JOINTS;
                // Weights base→tip: proximal 1, middle 0.3, tip 0.2.
                let w = match hk {
                    0 | 1 | 4 | 6 | 8 | 10 => 1.0,
                    2 => 0.3,
                    _ => 0.2,
                };
                let thumb = if hk < 4 { g.thumb_factor } else { 1.0 };
                (
                    g.finger_stiffness * w * thumb,
                    g.finger_damping * w * thumb,
                    g.finger_max_torque * thumb,
                )
            };
            let link = mb.link_mut(id).expect("rig link ids are valid");
            link.joint
                .data
                .set_motor(JointAxis::AngX, self.targets[k], vel[k], stiff, damp);
            link.joint.data.set_motor_max_force(JointAxis::AngX, cap);
        }
    }
}
