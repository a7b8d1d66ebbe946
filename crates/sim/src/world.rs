//! A scenario turned into a running world: table, objects and robot arms in one rapier
//! `PhysicsWorld`, stepped at a fixed control rate with several physics steps per control step.
//! Everything here is deterministic for a given scenario and seed on the same build.

use dexfly_core::layout::{ARM_JOINTS, HAND_ACTUATORS};
use dexfly_core::{
    Action, ArmProprio, ObjectState, Observation, Pose, RobotKind, Scenario, SceneObject, Shape,
    Task,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose as RPose, Rotation, Vector};
use rapier3d::prelude::*;

use crate::catalog::{Catalog, ObjectSpec};
use crate::objects::{resting_height, spawn_object, spawn_table};
use crate::perturb::Perturbation;
use crate::robot::{ARM_DOF, ArmRig, Gains, arm_mounts};
use crate::tasks::{self, TaskState};
use crate::{Error, Result};

/// Simulation rates and solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    pub physics_hz: f32,
    pub control_hz: f32,
    /// rapier substeps per physics step (`num_solver_iterations`).
    pub substeps: usize,
    pub gains: Gains,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            physics_hz: 240.0,
            control_hz: 20.0,
            substeps: 2,
            gains: Gains::default(),
        }
    }
}

impl SimConfig {
    pub fn physics_per_control(&self) -> usize {
        (self.physics_hz / self.control_hz).round().max(1.0) as usize
    }
}

/// One free object in the world.
#[derive(Debug, Clone)]
pub struct SimObject {
    pub name: String,
    pub body: RigidBodyHandle,
    pub colliders: Vec<ColliderHandle>,
    pub spec: Option<ObjectSpec>,
}

/// Force (N) a fully closed hand presses with along its palm normal while the palm touches an
/// object, in the dual-arm lift: boxes are squeezed between palms by force, not by position,
/// because arm tracking error ate a position squeeze as soon as the lift started.
pub const PALM_SQUEEZE_N: f32 = 150.0;

pub struct SimWorld {
    pub pw: PhysicsWorld,
    pub task: Task,
    pub robot: RobotKind,
    pub scenario: Scenario,
    pub cfg: SimConfig,
    pub rigs: Vec<ArmRig>,
    /// Observed objects: `[object]`, or `[cup, bowl]` for pour.
    pub objects: Vec<SimObject>,
    /// Pour: the balls inside the cup.
    pub balls: Vec<SimObject>,
    pub table: ColliderHandle,
    pub table_z: f32,
    /// Control steps taken.
    pub steps: u32,
    pub state: TaskState,
    /// How this world departs from the scenario's nominal one (`NONE` unless built by
    /// [`SimWorld::new_perturbed`]).
    pub perturbation: Perturbation,
}

fn to_rpose(p: &Pose) -> RPose {
    RPose::from_parts(
        Vector::new(p.pos[0], p.pos[1], p.pos[2]),
        Rotation::from_xyzw(p.quat[0], p.quat[1], p.quat[2], p.quat[3]).normalize(),
    )
}

pub fn from_rpose(p: &RPose) -> Pose {
    let t = p.translation;
    let q = p.rotation;
    Pose {
        pos: [t.x, t.y, t.z],
        quat: [q.x, q.y, q.z, q.w],
    }
}

pub(crate) fn rpose(p: &Pose) -> RPose {
    to_rpose(p)
}

impl std::fmt::Debug for SimWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimWorld")
            .field("task", &self.task)
            .field("scenario", &self.scenario)
            .field("steps", &self.steps)
            .finish_non_exhaustive()
    }
}

impl SimWorld {
    /// Build the world of a scenario. `sim_seed` drives the small physical randomisation (ball
    /// placement jitter in pour) so that it is recorded and reproducible.
    pub fn new(
        catalog: &Catalog,
        scenario: &Scenario,
        sim_seed: u64,
        cfg: SimConfig,
    ) -> Result<Self> {
        Self::new_perturbed(catalog, scenario, sim_seed, cfg, &Perturbation::NONE)
    }

    /// [`SimWorld::new`] with the manipulated object (`objects[0]`: pour's cup, the others'
    /// object) moved, turned and made heavier or lighter and more or less slippery by
    /// `perturbation`; pour's balls follow the cup. `scenario` stays the nominal one, and
    /// `perturbation` is kept in the world. `Perturbation::NONE` gives exactly `new`'s world.
    pub fn new_perturbed(
        catalog: &Catalog,
        scenario: &Scenario,
        sim_seed: u64,
        cfg: SimConfig,
        perturbation: &Perturbation,
    ) -> Result<Self> {
        let task = scenario.task;
        let robot = task.robot();
        let env = catalog.env(scenario.env_id)?;
        let nominal = catalog.object(&scenario.object_id)?;
        let spec = if perturbation.is_none() {
            nominal.clone()
        } else {
            nominal.scaled(perturbation.friction_scale, perturbation.mass_scale)
        };
        let object_pose = perturbation.apply_to_pose(&scenario.object_pose);
        let mut pw = PhysicsWorld::new();
        pw.gravity = Vector::new(0.0, 0.0, -9.81);
        pw.integration_parameters.dt = 1.0 / cfg.physics_hz;
        pw.integration_parameters.num_solver_iterations = cfg.substeps;
        // Lift squeezes a box between palms: friction in the bias pass removes the slow creep
        // seen there; pour keeps it off (balls stuck in the tilted cup with it on).
        pw.integration_parameters.friction_in_bias_pass = task == Task::Lift;
        if task == Task::Lift {
            pw.integration_parameters.num_internal_pgs_iterations = 2;
        }

        let table = spawn_table(&mut pw.bodies, &mut pw.colliders, env);
        let table_z = env.table_height_m;

        let homes = tasks::home_palm_poses(task, table_z);
        let rigs = arm_mounts(robot)
            .into_iter()
            .zip(homes)
            .map(|((arm, mount), home)| {
                let mut rig = ArmRig::build(&mut pw, robot, arm, mount, cfg.gains);
                rig.solve_home(&mut pw, robot, &home);
                rig
            })
            .collect();

        let mut objects = Vec::new();
        let h = spawn_object(&mut pw.bodies, &mut pw.colliders, &spec, &object_pose)?;
        let name = if task == Task::Pour { "cup" } else { "object" };
        objects.push(SimObject {
            name: name.into(),
            body: h.body,
            colliders: h.colliders,
            spec: Some(spec.clone()),
        });
        let mut balls = Vec::new();
        if task == Task::Pour {
            let bowl_spec = catalog.seed_bowl().clone();
            let bowl_pose = scenario.target_pose.unwrap_or_else(|| {
                tasks::default_target_pose(table_z + resting_height(&bowl_spec))
            });
            let h = spawn_object(&mut pw.bodies, &mut pw.colliders, &bowl_spec, &bowl_pose)?;
            objects.push(SimObject {
                name: "bowl".into(),
                body: h.body,
                colliders: h.colliders,
                spec: Some(bowl_spec),
            });
            let mut rng = ChaCha8Rng::seed_from_u64(sim_seed);
            let cup = &object_pose;
            let n_balls = 4;
            for k in 0..n_balls {
                let jitter: [f32; 2] = [
                    rng.random_range(-0.004..0.004),
                    rng.random_range(-0.004..0.004),
                ];
                let p = [
                    cup.pos[0] + jitter[0] + if k % 2 == 0 { -0.009 } else { 0.009 },
                    cup.pos[1] + jitter[1] + if k / 2 == 0 { -0.009 } else { 0.009 },
                    table_z + 0.03 + 0.032 * (k / 2) as f32,
                ];
                let body = pw.bodies.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(Vector::new(p[0], p[1], p[2]))
                        .ccd_enabled(true),
                );
                let c = pw.colliders.insert_with_parent(
                    ColliderBuilder::ball(tasks::BALL_RADIUS)
                        .density(1200.0)
                        .friction(0.4)
                        .restitution(0.1)
                        .collision_groups(InteractionGroups::new(
                            crate::objects::GROUP_OBJECT,
                            Group::ALL,
                            InteractionTestMode::And,
                        ))
                        .build(),
                    body,
                    &mut pw.bodies,
                );
                balls.push(SimObject {
                    name: format!("ball_{k}"),
                    body,
                    colliders: vec![c],
                    spec: None,
                });
            }
        }
        let mut w = SimWorld {
            pw,
            task,
            robot,
            scenario: scenario.clone(),
            cfg,
            rigs,
            objects,
            balls,
            table,
            table_z,
            steps: 0,
            state: TaskState::default(),
            perturbation: *perturbation,
        };
        // Let objects settle on the table with the arms holding still (not recorded).
        for _ in 0..(cfg.physics_hz * 0.25) as usize {
            w.pw.step();
        }
        w.state = TaskState::start(&w);
        Ok(w)
    }

    pub fn control_dt(&self) -> f32 {
        1.0 / self.cfg.control_hz
    }

    pub fn time(&self) -> f32 {
        self.steps as f32 * self.control_dt()
    }

    pub fn object_pose(&self, i: usize) -> RPose {
        *self.pw.bodies[self.objects[i].body].position()
    }

    pub fn palm_pose(&self, arm: usize) -> RPose {
        self.rigs[arm].palm_pose(&self.pw)
    }

    pub fn observe(&self) -> Observation {
        let objects = self
            .objects
            .iter()
            .map(|o| {
                let b = &self.pw.bodies[o.body];
                let v = b.linvel();
                let w = b.angvel();
                ObjectState {
                    pose: from_rpose(b.position()),
                    lin_vel: [v.x, v.y, v.z],
                    ang_vel: [w.x, w.y, w.z],
                }
            })
            .collect();
        let arms = self
            .rigs
            .iter()
            .map(|r| ArmProprio {
                joint_pos: r.joint_positions(&self.pw).to_vec(),
                joint_vel: r.joint_velocities(&self.pw).to_vec(),
                ee: from_rpose(&r.palm_pose(&self.pw)),
            })
            .collect();
        Observation { objects, arms }
    }

    /// Apply one action for one control period. Returns (reward, success) after the period.
    pub fn step(&mut self, action: &Action) -> Result<(f32, bool)> {
        if action.arms.len() != self.rigs.len() {
            return Err(Error::BadAction(format!(
                "{} arm commands for a robot with {} arms",
                action.arms.len(),
                self.rigs.len()
            )));
        }
        for a in &action.arms {
            let finite = a.ee_target.is_finite() && a.hand.iter().all(|h| h.is_finite());
            if !finite {
                return Err(Error::BadAction("non-finite value".into()));
            }
        }
        let dt = self.control_dt();
        for (rig, a) in self.rigs.iter_mut().zip(&action.arms) {
            rig.command(&mut self.pw, &to_rpose(&a.ee_target), &a.hand, dt);
        }
        let n = self.cfg.physics_per_control();
        for _ in 0..n {
            // Only the bimanual box lift squeezes by force; hands grasp by their fingers elsewhere.
            if self.task == Task::Lift {
                self.apply_palm_squeeze();
            }
            self.pw.step();
        }
        self.steps += 1;
        let (reward, success) = tasks::evaluate(self);
        Ok((reward, success))
    }

    fn apply_palm_squeeze(&mut self) {
        for r in 0..self.rigs.len() {
            let rig = &self.rigs[r];
            let wrist = rig.bodies[ARM_JOINTS - 1];
            self.pw.bodies[wrist].reset_forces(false);
            let closure = rig.hand_cmd[2..HAND_ACTUATORS].iter().sum::<f32>() / 4.0;
            if closure <= 0.05 || !self.palm_touches_object(r) {
                continue;
            }
            let palm = rig.palm_pose(&self.pw);
            let normal = palm.rotation * Vector::Z;
            self.pw.bodies[wrist].add_force(normal * (PALM_SQUEEZE_N * closure), true);
        }
    }

    /// Whether arm `r`'s palm has an active contact with any observed object.
    pub fn palm_touches_object(&self, r: usize) -> bool {
        let palm = self.rigs[r].palm_collider;
        self.objects.iter().any(|o| {
            o.colliders.iter().any(|c| {
                self.pw
                    .narrow_phase
                    .contact_pair(palm, *c)
                    .is_some_and(|p| p.has_any_active_contact())
            })
        })
    }

    /// Number of distinct links (palm counts as one) of arm `r`'s hand touching object `i`.
    pub fn hand_contacts(&self, r: usize, i: usize) -> usize {
        let rig = &self.rigs[r];
        let obj = &self.objects[i];
        let touching = |c: ColliderHandle| {
            obj.colliders.iter().any(|oc| {
                self.pw
                    .narrow_phase
                    .contact_pair(c, *oc)
                    .is_some_and(|p| p.has_any_active_contact())
            })
        };
        let mut n = usize::from(touching(rig.palm_collider));
        for b in &rig.bodies[ARM_JOINTS..] {
            if self.pw.bodies[*b].colliders().iter().any(|c| touching(*c)) {
                n += 1;
            }
        }
        n
    }

    /// Fingertip world positions of arm `r`: thumb, index, middle.
    pub fn fingertips(&self, r: usize) -> Vec<Vector> {
        self.rigs[r]
            .tip_colliders
            .iter()
            .map(|c| self.pw.colliders[*c].position().translation)
            .collect()
    }

    /// Names of recorded frames: every link of every arm, then the objects (and balls).
    pub fn frame_names(&self) -> Vec<String> {
        let mut n: Vec<String> = self
            .rigs
            .iter()
            .flat_map(|r| r.frame_names.clone())
            .collect();
        n.extend(
            self.objects
                .iter()
                .chain(&self.balls)
                .map(|o| o.name.clone()),
        );
        n
    }

    pub fn frames(&self) -> Vec<Pose> {
        let mut f: Vec<Pose> = self
            .rigs
            .iter()
            .flat_map(|r| r.link_poses(&self.pw))
            .map(|p| from_rpose(&p))
            .collect();
        f.extend(
            self.objects
                .iter()
                .chain(&self.balls)
                .map(|o| from_rpose(self.pw.bodies[o.body].position())),
        );
        f
    }

    /// Static geometry for the 3D view: every collider, attached to its body's frame.
    pub fn scene(&self) -> Vec<SceneObject> {
        let mut out = Vec::new();
        let names = self.frame_names();
        let mut bodies: Vec<RigidBodyHandle> =
            self.rigs.iter().flat_map(|r| r.bodies.clone()).collect();
        bodies.extend(self.objects.iter().chain(&self.balls).map(|o| o.body));
        for (name, body) in names.iter().zip(&bodies) {
            let color = if name.contains('.') {
                [0.75, 0.75, 0.78, 1.0]
            } else {
                self.object_color(name)
            };
            // An uploaded object is drawn as its own surface, not its convex decomposition.
            let render = self
                .objects
                .iter()
                .find(|o| &o.name == name)
                .and_then(|o| o.spec.as_ref())
                .and_then(|s| s.render_mesh.as_ref());
            if let Some(m) = render {
                out.push(SceneObject {
                    name: format!("{name}.geom{}", out.len()),
                    frame: name.clone(),
                    local: Pose::IDENTITY,
                    shape: Shape::Mesh {
                        vertices: m.vertices.clone(),
                        triangles: m.triangles.clone(),
                    },
                    color,
                });
                continue;
            }
            for c in self.pw.bodies[*body].colliders() {
                let col = &self.pw.colliders[*c];
                let local = col
                    .position_wrt_parent()
                    .copied()
                    .unwrap_or(RPose::IDENTITY);
                shapes_of(col.shape(), &local, &mut |local, shape| {
                    out.push(SceneObject {
                        name: format!("{name}.geom{}", out.len()),
                        frame: name.clone(),
                        local,
                        shape,
                        color,
                    })
                });
            }
        }
        // The wrist link carries palm and housing colliders; links are covered above. The base
        // and the table are static and attached to the world frame.
        let tc = &self.pw.colliders[self.table];
        shapes_of(tc.shape(), tc.position(), &mut |local, shape| {
            out.push(SceneObject {
                name: "table".into(),
                frame: "world".into(),
                local,
                shape,
                color: [0.55, 0.42, 0.3, 1.0],
            })
        });
        out
    }

    fn object_color(&self, name: &str) -> [f32; 4] {
        self.objects
            .iter()
            .find(|o| o.name == name)
            .and_then(|o| o.spec.as_ref())
            .map(|s| s.color)
            .unwrap_or([0.9, 0.4, 0.1, 1.0])
    }

    /// Current arm joint positions, for JointDiff and tests.
    pub fn arm_joint_positions(&self, r: usize) -> [f32; ARM_DOF] {
        self.rigs[r].joint_positions(&self.pw)
    }
}

/// Convert a rapier shape into view primitives.
fn shapes_of(
    shape: &dyn rapier3d::parry::shape::Shape,
    local: &RPose,
    out: &mut dyn FnMut(Pose, Shape),
) {
    use rapier3d::parry::shape::TypedShape;
    match shape.as_typed_shape() {
        TypedShape::Ball(b) => out(from_rpose(local), Shape::Sphere { radius: b.radius }),
        TypedShape::Cuboid(c) => {
            let h = c.half_extents;
            out(
                from_rpose(local),
                Shape::Cuboid {
                    half_extents: [h.x, h.y, h.z],
                },
            )
        }
        TypedShape::Capsule(c) => {
            let a = c.segment.a;
            let b = c.segment.b;
            let mid = (a + b) * 0.5;
            let dir = (b - a).normalize_or_zero();
            let rot = if dir == Vector::ZERO {
                Rotation::IDENTITY
            } else {
                Rotation::from_rotation_arc(Vector::Z, dir)
            };
            let p = *local * RPose::from_parts(mid, rot);
            out(
                from_rpose(&p),
                Shape::Capsule {
                    radius: c.radius,
                    half_height: (b - a).length() * 0.5,
                },
            )
        }
        TypedShape::Cylinder(c) => {
            // rapier cylinders run along y; view cylinders along z.
            let p =
                *local * RPose::from_rotation(Rotation::from_rotation_arc(Vector::Z, Vector::Y));
            out(
                from_rpose(&p),
                Shape::Cylinder {
                    radius: c.radius,
                    half_height: c.half_height,
                },
            )
        }
        TypedShape::ConvexPolyhedron(c) => {
            let points = c.points().iter().map(|p| [p.x, p.y, p.z]).collect();
            out(from_rpose(local), Shape::ConvexHull { points })
        }
        TypedShape::Compound(c) => {
            for (pose, s) in c.shapes() {
                shapes_of(s.as_ref(), &(*local * *pose), out);
            }
        }
        _ => {}
    }
}

/// A small seeded generator for anything in the simulator that needs randomness.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

#[allow(dead_code)]
fn _assert_send() {
    fn is_send<T: Send>() {}
    is_send::<SimWorld>();
}
