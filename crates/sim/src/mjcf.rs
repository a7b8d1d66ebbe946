//! The world as MJCF, for timing MuJoCo on the very model rapier steps (`dexfly bench sim
//! --against mujoco`). Written from the built [`SimWorld`] itself, not from a second description
//! of the robot: every body at its pose, every collider's shape, density, friction and collision
//! groups, every multibody joint's frames and limits, every joint motor as a position actuator
//! with its stiffness, damping and torque cap, and the world's timestep and gravity.
//!
//! What maps exactly: kinematic tree, joint axes, frames and ranges; shapes (capsule, box,
//! sphere, cylinder, convex hull as a mesh, compounds as several geoms); density (MuJoCo derives
//! mass and inertia from the geoms as rapier does from the colliders); gravity compensation of
//! the robot links (`gravcomp`); which collider pairs may touch (one contype bit per distinct
//! rapier group pair, and its conaffinity the bits it may touch: rapier's AND test is
//! symmetric, so MuJoCo's OR test gives the same pairs). What does not: rapier averages two
//! colliders' friction where MuJoCo takes the larger; the motor's velocity feed-forward (the
//! bench feeds zero on both sides); the solvers themselves (rapier's TGS-soft with substeps,
//! MuJoCo's Newton solver with soft constraints); lift's palm squeeze force, applied by the
//! task code, not the model (the bench steps physics only, on both sides).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use rapier3d::math::{Pose as RPose, Vector};
use rapier3d::prelude::*;

use dexfly_core::Trajectory;

use crate::catalog::Catalog;
use crate::robot::ARM_DOF;
use crate::world::{SimConfig, SimWorld};
use crate::{Error, Result};

/// A world as MJCF, and what the bench needs to drive it.
#[derive(Debug, Clone, PartialEq)]
pub struct Mjcf {
    pub xml: String,
    /// Actuator names in `ctrl` order: every rig's joints in layout order.
    pub actuators: Vec<String>,
    /// The world's joint coordinates in MuJoCo's `qpos` order (the `start` keyframe).
    pub qpos0: Vec<f32>,
    /// Hinge joints written (the robot's degrees of freedom).
    pub hinges: usize,
    /// Free bodies written (objects, balls).
    pub free_bodies: usize,
    /// Geoms written (one per collider, one per part of a compound).
    pub geoms: usize,
}

fn v3(v: Vector) -> String {
    format!("{} {} {}", v.x, v.y, v.z)
}

/// `pos` and `quat` (MuJoCo's w x y z) attributes of a pose.
fn pose_attrs(p: &RPose) -> String {
    let q = p.rotation;
    format!(
        r#"pos="{}" quat="{} {} {} {}""#,
        v3(p.translation),
        q.w,
        q.x,
        q.y,
        q.z
    )
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('"', "&quot;")
}

/// The contype / conaffinity bits of each distinct rapier interaction group.
#[derive(Default)]
struct ContactClasses {
    classes: Vec<InteractionGroups>,
}

impl ContactClasses {
    fn bit(&mut self, g: InteractionGroups) -> Result<usize> {
        if let Some(k) = self.classes.iter().position(|c| *c == g) {
            return Ok(k);
        }
        if self.classes.len() == 31 {
            return Err(Error::Mjcf(
                "more than 31 distinct collision groups do not fit MuJoCo's contype bits".into(),
            ));
        }
        self.classes.push(g);
        Ok(self.classes.len() - 1)
    }

    /// conaffinity of class `k`: the classes rapier lets it touch.
    fn affinity(&self, k: usize) -> u32 {
        let a = self.classes[k];
        self.classes
            .iter()
            .enumerate()
            .filter(|(_, b)| a.test(**b))
            .fold(0, |m, (j, _)| m | (1 << j))
    }
}

struct Writer<'a> {
    w: &'a SimWorld,
    body: String,
    assets: String,
    meshes: usize,
    geoms: usize,
    /// The collision classes seen so far; each geom's conaffinity is written as a placeholder
    /// and filled in once every class is known.
    classes: ContactClasses,
}

const AFFINITY_MARK: &str = "@AFFINITY";

impl Writer<'_> {
    /// One geom per shape (compounds give several), in the body's frame.
    fn shape(&mut self, shape: &dyn Shape, at: &RPose, attrs: &str, name: &str) -> Result<()> {
        let w = &mut self.body;
        if let Some(c) = shape.as_compound() {
            for (k, (p, s)) in c.shapes().iter().enumerate() {
                let at = *at * *p;
                self.shape(s.as_ref(), &at, attrs, &format!("{name}.{k}"))?;
            }
            return Ok(());
        }
        self.geoms += 1;
        if let Some(b) = shape.as_cuboid() {
            let _ = writeln!(
                w,
                r#"<geom name="{name}" type="box" size="{}" {} {attrs}/>"#,
                v3(b.half_extents),
                pose_attrs(at)
            );
        } else if let Some(b) = shape.as_ball() {
            let _ = writeln!(
                w,
                r#"<geom name="{name}" type="sphere" size="{}" {} {attrs}/>"#,
                b.radius,
                pose_attrs(at)
            );
        } else if let Some(c) = shape.as_capsule() {
            let (a, b) = (*at * c.segment.a, *at * c.segment.b);
            let _ = writeln!(
                w,
                r#"<geom name="{name}" type="capsule" fromto="{} {}" size="{}" {attrs}/>"#,
                v3(a),
                v3(b),
                c.radius
            );
        } else if let Some(c) = shape.as_cylinder() {
            // rapier's cylinders stand on Y, MuJoCo's on Z.
            let at = *at
                * RPose::from_rotation(rapier3d::math::Rotation::from_rotation_arc(
                    Vector::Z,
                    Vector::Y,
                ));
            let _ = writeln!(
                w,
                r#"<geom name="{name}" type="cylinder" size="{} {}" {} {attrs}/>"#,
                c.radius,
                c.half_height,
                pose_attrs(&at)
            );
        } else if let Some(p) = shape.as_convex_polyhedron() {
            let mesh = format!("mesh{}", self.meshes);
            self.meshes += 1;
            let verts: Vec<String> = p.points().iter().map(|v| v3(*v)).collect();
            let _ = writeln!(
                self.assets,
                r#"<mesh name="{mesh}" vertex="{}"/>"#,
                verts.join(" ")
            );
            let _ = writeln!(
                self.body,
                r#"<geom name="{name}" type="mesh" mesh="{mesh}" {} {attrs}/>"#,
                pose_attrs(at)
            );
        } else {
            return Err(Error::Mjcf(format!(
                "collider {name}: shape {:?} has no MJCF counterpart here",
                shape.shape_type()
            )));
        }
        Ok(())
    }

    /// The colliders of body `h`, in its frame.
    fn colliders(&mut self, h: RigidBodyHandle, name: &str) -> Result<()> {
        let handles = self.w.pw.bodies[h].colliders().to_vec();
        for (k, ch) in handles.into_iter().enumerate() {
            let c = &self.w.pw.colliders[ch];
            if c.is_sensor() {
                continue;
            }
            let bit = self.classes.bit(c.collision_groups())?;
            let attrs = format!(
                r#"density="{}" friction="{} 0.005 0.0001" contype="{}" conaffinity="{AFFINITY_MARK}{bit}@""#,
                c.density(),
                c.friction(),
                1u32 << bit
            );
            let at = c.position_wrt_parent().copied().unwrap_or(RPose::IDENTITY);
            self.shape(c.shape(), &at, &attrs, &format!("{name}.c{k}"))?;
        }
        Ok(())
    }
}

/// Writes `w` as MJCF (see the module docs for what maps and what does not).
pub fn to_mjcf(w: &SimWorld) -> Result<Mjcf> {
    let mut wr = Writer {
        w,
        body: String::new(),
        assets: String::new(),
        meshes: 0,
        geoms: 0,
        classes: ContactClasses::default(),
    };
    let mut actuators = Vec::new();
    let mut actuator_xml = String::new();
    let mut qpos0 = Vec::new();
    let mut hinges = 0;
    let mut in_tree = std::collections::HashSet::new();
    for rig in &w.rigs {
        let (mb, _) =
            w.pw.multibody_joints
                .get(rig.joints[0])
                .ok_or_else(|| Error::Mjcf("a rig's multibody is missing".into()))?;
        // Children of each link, in layout order.
        let mut children: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        let mut layout = BTreeMap::new();
        for (k, &id) in rig.link_ids.iter().enumerate() {
            let link = mb
                .link(id)
                .ok_or_else(|| Error::Mjcf("a rig link is missing".into()))?;
            let parent = link.parent_id().unwrap_or(mb.root().link_id());
            children.entry(parent).or_default().push(id);
            layout.insert(id, k);
        }
        let root = mb.root();
        let base = root.rigid_body_handle();
        in_tree.insert(base);
        let base_name = format!("{}.base", rig.arm.as_str());
        let _ = writeln!(
            wr.body,
            r#"<body name="{base_name}" {}>"#,
            pose_attrs(w.pw.bodies[base].position())
        );
        wr.colliders(base, &base_name)?;
        // Depth-first from the root, as MuJoCo numbers qpos.
        let mut stack: Vec<(usize, bool)> = children
            .get(&root.link_id())
            .into_iter()
            .flatten()
            .rev()
            .map(|&c| (c, false))
            .collect();
        while let Some((id, closing)) = stack.pop() {
            if closing {
                wr.body.push_str("</body>\n");
                continue;
            }
            let link = mb.link(id).expect("listed above");
            let k = layout[&id];
            let body = link.rigid_body_handle();
            in_tree.insert(body);
            let name = esc(&rig.frame_names[k]);
            let j = &link.joint.data;
            let rest = j.local_frame1 * j.local_frame2.inverse();
            let axis = j.local_frame2.rotation * Vector::X;
            let lim = j.limits[3];
            let gravcomp = if w.pw.bodies[body].gravity_scale() == 0.0 {
                r#" gravcomp="1""#
            } else {
                ""
            };
            let _ = writeln!(
                wr.body,
                r#"<body name="{name}" {}{gravcomp}>"#,
                pose_attrs(&rest)
            );
            let _ = writeln!(
                wr.body,
                r#"<joint name="{name}" type="hinge" pos="{}" axis="{}" range="{} {}" limited="true"/>"#,
                v3(j.local_frame2.translation),
                v3(axis),
                lim.min,
                lim.max
            );
            hinges += 1;
            qpos0.push(link.joint.coords()[3]);
            wr.colliders(body, &name)?;
            let m = j.motors[3];
            let _ = writeln!(
                actuator_xml,
                r#"<position name="{name}" joint="{name}" kp="{}" kv="{}" forcerange="{} {}" forcelimited="true"/>"#,
                m.stiffness, m.damping, -m.max_force, m.max_force
            );
            actuators.push(rig.frame_names[k].clone());
            stack.push((id, true));
            for &c in children.get(&id).into_iter().flatten().rev() {
                stack.push((c, false));
            }
        }
        wr.body.push_str("</body>\n");
    }
    // Everything else: fixed bodies as they are, dynamic ones free.
    let mut free_bodies = 0;
    let mut others: Vec<(RigidBodyHandle, String)> = Vec::new();
    others.push((
        w.pw.colliders[w.table]
            .parent()
            .ok_or_else(|| Error::Mjcf("the table has no body".into()))?,
        "table".into(),
    ));
    for o in w.objects.iter().chain(&w.balls) {
        others.push((o.body, o.name.clone()));
    }
    for (h, name) in others {
        if !in_tree.insert(h) {
            continue;
        }
        let b = &w.pw.bodies[h];
        let name = esc(&name);
        let _ = writeln!(
            wr.body,
            r#"<body name="{name}" {}>"#,
            pose_attrs(b.position())
        );
        if b.is_dynamic() {
            wr.body.push_str("<freejoint/>\n");
            free_bodies += 1;
            let p = b.position();
            let q = p.rotation;
            qpos0.extend([
                p.translation.x,
                p.translation.y,
                p.translation.z,
                q.w,
                q.x,
                q.y,
                q.z,
            ]);
        }
        wr.colliders(h, &name)?;
        wr.body.push_str("</body>\n");
    }
    // Now every class is known: fill in each geom's conaffinity.
    let mut body = std::mem::take(&mut wr.body);
    for k in 0..wr.classes.classes.len() {
        body = body.replace(
            &format!("{AFFINITY_MARK}{k}@"),
            &wr.classes.affinity(k).to_string(),
        );
    }
    let ip = &w.pw.integration_parameters;
    let g = w.pw.gravity;
    let qpos: Vec<String> = qpos0.iter().map(|q| q.to_string()).collect();
    let xml = format!(
        r#"<mujoco model="dexfly-{task}">
<!-- Written by dexfly-sim from the rapier world of scenario {scenario} (dexfly_sim::mjcf). -->
<compiler angle="radian" autolimits="true"/>
<option timestep="{dt}" gravity="{g}" integrator="implicitfast"/>
<asset>
{assets}</asset>
<worldbody>
{body}</worldbody>
<actuator>
{actuator_xml}</actuator>
<keyframe><key name="start" qpos="{qpos}"/></keyframe>
</mujoco>
"#,
        task = w.task.as_str(),
        scenario = esc(&format!(
            "{} e{} p{}",
            w.scenario.object_id, w.scenario.env_id.0, w.scenario.pose_id.0
        )),
        dt = ip.dt,
        g = v3(g),
        assets = wr.assets,
        qpos = qpos.join(" "),
    );
    Ok(Mjcf {
        xml,
        actuators,
        qpos0,
        hinges,
        free_bodies,
        geoms: wr.geoms,
    })
}

/// The joint targets a trajectory's actions command, control step by control step (every rig's
/// joints in layout order, as [`Mjcf::actuators`]), from a replay of all of its actions in its
/// scenario (no stop at success: both simulators then step the same length).
pub fn target_trace(catalog: &Catalog, traj: &Trajectory, cfg: SimConfig) -> Result<Vec<Vec<f32>>> {
    let mut world = SimWorld::new(catalog, &traj.meta.scenario, traj.meta.sim_seed, cfg)?;
    let mut out = Vec::with_capacity(traj.steps.len());
    for s in &traj.steps {
        world.step(&s.action)?;
        out.push(world.rigs.iter().flat_map(|r| r.targets).collect());
    }
    Ok(out)
}

/// One control period of physics alone: every rig holds its slice of `ctrl` (as
/// [`target_trace`] lists them), then the period's physics steps; none of the task's own code
/// runs (no inverse kinematics, rewards or palm squeeze), as on the MuJoCo side.
pub fn drive(world: &mut SimWorld, ctrl: &[f32]) -> Result<()> {
    if ctrl.len() != world.rigs.len() * ARM_DOF {
        return Err(Error::Mjcf(format!(
            "{} joint targets for {} rigs of {ARM_DOF} joints",
            ctrl.len(),
            world.rigs.len()
        )));
    }
    for (rig, t) in world.rigs.iter_mut().zip(ctrl.chunks_exact(ARM_DOF)) {
        let t: [f32; ARM_DOF] = t.try_into().expect("chunks of ARM_DOF");
        rig.hold(&mut world.pw, &t);
    }
    for _ in 0..world.cfg.physics_per_control() {
        world.pw.step();
    }
    Ok(())
}

/// Contact points the solver sees now (what MuJoCo's `ncon` counts).
pub fn contact_points(world: &SimWorld) -> usize {
    world
        .pw
        .contact_pairs()
        .flat_map(|p| p.manifolds())
        .map(|m| m.data.solver_contacts.len())
        .sum()
}
