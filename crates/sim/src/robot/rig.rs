//! Building one arm + hand as a single rapier multibody, and reading and driving its joints.
//! `ArmRig::build` inserts bodies, colliders and joints in a fixed order (base, the seven arm
//! links, palm, thumb, fingers): handles and therefore the simulation depend on that order.

use dexfly_core::layout::{ARM_JOINTS, HAND_ACTUATORS, HAND_JOINTS};
use dexfly_core::{ArmId, RobotKind};
use rapier3d::dynamics::JointAxesMask;
use rapier3d::math::{Pose as RPose, Rotation, Vector};
use rapier3d::prelude::*;

use super::hand::{
    self, FINGER_LEN, FINGER_NAMES, FINGER_RADIUS, FINGER_Y, HAND_RANGE, PALM_HALF, THUMB_BASE,
    THUMB_LEN, THUMB_RADIUS, THUMB_SEGMENT_NAMES,
};
use super::kinematics::{self, FLANGE_D, frame, rot_x, rot_y, rot_z};
use crate::objects::{GROUP_OBJECT, GROUP_ROBOT, GROUP_TABLE};

/// Number of generalized coordinates of one arm + hand.
pub const ARM_DOF: usize = ARM_JOINTS + HAND_JOINTS;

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

/// A body of the chain being built and its world pose, which the next link hangs from.
#[derive(Clone, Copy)]
struct Link {
    body: RigidBodyHandle,
    world: RPose,
}

/// The links inserted so far, in layout order.
struct Chain {
    prefix: &'static str,
    joints: Vec<MultibodyJointHandle>,
    bodies: Vec<RigidBodyHandle>,
    frame_names: Vec<String>,
    tip_colliders: Vec<ColliderHandle>,
}

impl Chain {
    fn new(arm: ArmId) -> Chain {
        Chain {
            prefix: arm.as_str(),
            joints: Vec::with_capacity(ARM_DOF),
            bodies: Vec::with_capacity(ARM_DOF),
            frame_names: Vec::with_capacity(ARM_DOF),
            tip_colliders: Vec::new(),
        }
    }

    fn push(&mut self, joint: MultibodyJointHandle, body: RigidBodyHandle, name: &str) {
        self.joints.push(joint);
        self.bodies.push(body);
        self.frame_names.push(format!("{}.{name}", self.prefix));
    }
}

/// One hinged capsule segment of a finger or the thumb, in its parent link's frame.
struct Segment {
    joint_frame: RPose,
    /// Brings rapier's free angular axis (X) onto the hinge axis.
    axis_to_x: Rotation,
    /// From the joint to the segment's tip.
    seg: Vector,
    radius: f32,
    /// The joint's open/closed range; the limits leave 0.05 rad beyond it.
    range: (f32, f32),
    is_tip: bool,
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

/// A dynamic link body: no gravity (the robot's gravity compensation) and never asleep.
fn link_body(world: &mut PhysicsWorld, at: RPose) -> RigidBodyHandle {
    world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(at)
            .gravity_scale(0.0)
            .can_sleep(false),
    )
}

/// One finger segment: a capsule link hinged on its parent. Returns the new link, its joint and,
/// for a fingertip, its collider.
fn finger_segment(
    world: &mut PhysicsWorld,
    parent: Link,
    s: &Segment,
) -> (Link, MultibodyJointHandle, Option<ColliderHandle>) {
    let world_pose = parent.world * s.joint_frame;
    let body = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(world_pose)
            .gravity_scale(0.0)
            .can_sleep(false),
    );
    let len = s.seg.length();
    let coll = ColliderBuilder::capsule_y(len * 0.5, s.radius)
        .position(RPose::from_parts(
            s.seg * 0.5,
            Rotation::from_rotation_arc(Vector::Y, s.seg / len),
        ))
        .density(1000.0)
        .friction(1.2)
        .collision_groups(robot_groups(true))
        .build();
    let ch = world
        .colliders
        .insert_with_parent(coll, body, &mut world.bodies);
    let mut j = hinge(s.joint_frame, s.axis_to_x);
    let (a, b) = s.range;
    j.set_limits(JointAxis::AngX, [a.min(b) - 0.05, a.max(b) + 0.05]);
    let h = world
        .multibody_joints
        .insert(parent.body, body, j, true)
        .expect("a fresh finger link always joins its parent's multibody");
    let link = Link {
        body,
        world: world_pose,
    };
    (link, h, s.is_tip.then_some(ch))
}

/// The arm: a chain of 7 DH links from the base, capsule colliders from each joint to the next.
/// Returns the wrist (the last link).
fn build_arm(
    world: &mut PhysicsWorld,
    base: Link,
    arm_limits: &[(f32, f32); ARM_JOINTS],
    chain: &mut Chain,
) -> Link {
    let mut parent = base;
    let z_to_x = rot_y(-std::f32::consts::FRAC_PI_2);
    for (i, &(lo, hi)) in arm_limits.iter().enumerate() {
        let parent_frame = kinematics::joint_frame(i);
        let world_pose = parent.world * parent_frame;
        let body = link_body(world, world_pose);
        let next = kinematics::link_segment(i);
        let len = next.length();
        // Proximal links never reach the table; only the forearm and wrist collide with it.
        let coll = if len > 1e-3 {
            let dir = next / len;
            let rot = Rotation::from_rotation_arc(Vector::Y, dir);
            ColliderBuilder::capsule_y(len * 0.5, 0.045)
                .position(RPose::from_parts(next * 0.5, rot))
        } else {
            ColliderBuilder::ball(0.05)
        };
        let coll = coll
            .density(600.0)
            .collision_groups(robot_groups(i >= 4))
            .build();
        world
            .colliders
            .insert_with_parent(coll, body, &mut world.bodies);
        let mut j = hinge(parent_frame, z_to_x);
        j.set_limits(JointAxis::AngX, [lo, hi]);
        let h = world
            .multibody_joints
            .insert(parent.body, body, j, true)
            .expect("a fresh chain link always joins its parent's multibody");
        chain.push(h, body, &format!("link{}", i + 1));
        parent = Link {
            body,
            world: world_pose,
        };
    }
    parent
}

/// Palm frame in the wrist's frame: the palm plate is mounted across the flange, its normal (z)
/// along the flange axis and its fingers along the wrist's x. A top-down grasp then uses the
/// arm's canonical flange-down posture, with the wrist joints mid-range.
fn palm_offset() -> RPose {
    RPose::from_parts(
        Vector::new(0.0, 0.0, FLANGE_D + 0.03 + PALM_HALF[2]),
        Rotation::IDENTITY,
    )
}

/// The palm plate and the wrist housing, both on the wrist body. Returns the palm's collider.
fn mount_palm(world: &mut PhysicsWorld, wrist: RigidBodyHandle, palm: RPose) -> ColliderHandle {
    let palm_collider = world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(PALM_HALF[0], PALM_HALF[1], PALM_HALF[2])
            .position(palm)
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
    palm_collider
}

/// The thumb: yaw about the palm normal, then pitch/intermediate/distal about the thumb's y.
fn build_thumb(world: &mut PhysicsWorld, wrist: Link, palm: RPose, chain: &mut Chain) {
    let y_to_x = rot_z(-std::f32::consts::FRAC_PI_2).inverse(); // maps x onto +y
    let x_about_z = rot_y(-std::f32::consts::FRAC_PI_2); // maps x onto +z
    let yaw_frame = palm * frame(THUMB_BASE, Rotation::IDENTITY);
    // The yaw link is a short knuckle; give it its own small collider so it has mass.
    let world_pose = wrist.world * yaw_frame;
    let body = link_body(world, world_pose);
    world.colliders.insert_with_parent(
        ColliderBuilder::ball(0.011)
            .density(1000.0)
            .collision_groups(robot_groups(true))
            .build(),
        body,
        &mut world.bodies,
    );
    let mut j = hinge(yaw_frame, x_about_z);
    j.set_limits(
        JointAxis::AngX,
        [HAND_RANGE[0].0 - 0.05, HAND_RANGE[0].1 + 0.05],
    );
    let h = world
        .multibody_joints
        .insert(wrist.body, body, j, true)
        .expect("thumb knuckle joins");
    chain.push(h, body, "thumb_yaw");
    // Pitch, intermediate, distal: segments along the thumb's z, bending toward +x.
    let mut parent = Link {
        body,
        world: world_pose,
    };
    let mut offset = [0.0, 0.0, 0.0];
    for (s, name) in THUMB_SEGMENT_NAMES.iter().enumerate() {
        let segment = Segment {
            joint_frame: frame(offset, Rotation::IDENTITY),
            axis_to_x: y_to_x,
            seg: Vector::new(0.0, 0.0, THUMB_LEN[s]),
            radius: THUMB_RADIUS,
            range: HAND_RANGE[1 + s],
            is_tip: s == 2,
        };
        let (link, h, tip) = finger_segment(world, parent, &segment);
        chain.push(h, link.body, name);
        chain.tip_colliders.extend(tip);
        parent = link;
        offset = [0.0, 0.0, THUMB_LEN[s]];
    }
}

/// The four fingers: proximal + distal, along the palm's x, bending toward the palm normal.
/// Only the index and middle fingertips count as tips.
fn build_fingers(world: &mut PhysicsWorld, wrist: Link, palm: RPose, chain: &mut Chain) {
    let minus_y_to_x = rot_z(-std::f32::consts::FRAC_PI_2);
    for (f, fname) in FINGER_NAMES.iter().enumerate() {
        let mut parent = wrist;
        let mut joint_frame = palm * frame([PALM_HALF[0], FINGER_Y[f], 0.0], Rotation::IDENTITY);
        for (s, part) in ["proximal", "distal"].iter().enumerate() {
            let segment = Segment {
                joint_frame,
                axis_to_x: minus_y_to_x,
                seg: Vector::new(FINGER_LEN[s], 0.0, 0.0),
                radius: FINGER_RADIUS,
                range: HAND_RANGE[4 + 2 * f + s],
                is_tip: s == 1 && f < 2,
            };
            let (link, h, tip) = finger_segment(world, parent, &segment);
            chain.push(h, link.body, &format!("{fname}_{part}"));
            chain.tip_colliders.extend(tip);
            parent = link;
            joint_frame = frame([FINGER_LEN[0], 0.0, 0.0], Rotation::IDENTITY);
        }
    }
}

impl ArmRig {
    /// Build one arm + hand multibody rooted at a fixed base body at `mount`, and put it in its
    /// home configuration with the hand open.
    pub fn build(
        world: &mut PhysicsWorld,
        robot: RobotKind,
        arm: ArmId,
        mount: RPose,
        gains: Gains,
    ) -> ArmRig {
        let base = world.bodies.insert(RigidBodyBuilder::fixed().pose(mount));
        let mut chain = Chain::new(arm);
        let arm_limits = kinematics::joint_limits(robot);
        let base = Link {
            body: base,
            world: mount,
        };
        let wrist = build_arm(world, base, &arm_limits, &mut chain);
        let palm_offset = palm_offset();
        let palm_collider = mount_palm(world, wrist.body, palm_offset);
        build_thumb(world, wrist, palm_offset, &mut chain);
        build_fingers(world, wrist, palm_offset, &mut chain);

        let mut limits = [(0.0, 0.0); ARM_DOF];
        limits[..ARM_JOINTS].copy_from_slice(&arm_limits);
        limits[ARM_JOINTS..].copy_from_slice(&HAND_RANGE);
        let link_ids = chain
            .joints
            .iter()
            .map(|h| {
                world
                    .multibody_joints
                    .get(*h)
                    .expect("joint just inserted")
                    .1
            })
            .collect();
        let (mb, _) = world
            .multibody_joints
            .get_mut(chain.joints[0])
            .expect("joint just inserted");
        mb.set_self_contacts_enabled(false);
        let mut rig = ArmRig {
            arm,
            base: base.body,
            joints: chain.joints,
            bodies: chain.bodies,
            link_ids,
            limits,
            palm_offset,
            palm_collider,
            tip_colliders: chain.tip_colliders,
            targets: [0.0; ARM_DOF],
            hand_cmd: [0.0; HAND_ACTUATORS],
            gains,
            frame_names: chain.frame_names,
        };
        let mut q0 = [0.0; ARM_DOF];
        q0[..ARM_JOINTS].copy_from_slice(&kinematics::home_configuration(robot, arm));
        for k in 0..HAND_JOINTS {
            q0[ARM_JOINTS + k] = HAND_RANGE[k].0;
        }
        rig.set_configuration(world, &q0);
        rig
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

    /// Holds `targets` (layout order) with every joint's position motor and no velocity
    /// feed-forward: driving the model with joint targets alone, as the MuJoCo side-by-side
    /// drives its position actuators (`dexfly bench sim --against mujoco`).
    pub fn hold(&mut self, world: &mut PhysicsWorld, targets: &[f32; ARM_DOF]) {
        self.targets = *targets;
        self.apply_motors(world, &[0.0; ARM_DOF]);
    }

    /// Sets every joint's position motor to its target with velocity feed-forward `vel`.
    pub(super) fn apply_motors(&self, world: &mut PhysicsWorld, vel: &[f32; ARM_DOF]) {
        let g = self.gains;
        let (mb, _) = world
            .multibody_joints
            .get_mut(self.joints[0])
            .expect("rig joints exist");
        for (k, &id) in self.link_ids.iter().enumerate() {
            let (stiff, damp, cap) = if k < ARM_JOINTS {
                (g.arm_stiffness, g.arm_damping, g.arm_max_torque)
            } else {
                let (w, is_thumb) = hand::motor_weight(k - ARM_JOINTS);
                let thumb = if is_thumb { g.thumb_factor } else { 1.0 };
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
