//! Scripted seed demonstrations: the stand-in for one VR-teleoperated demo per task. A script is
//! a list of keyframes per arm (palm pose relative to the object or to the world, hand closure,
//! duration); the controller interpolates between them (position linearly, rotation by slerp)
//! and records the subtask boundaries it passes, which augmentation later edits.

use dexfly_core::{
    Action, ArmAction, ArmId, Observation, Pose, SegmentFrame, Source, Subtask, Task, Trajectory,
};
use rapier3d::math::{Pose as RPose, Rotation, Vector};

use crate::Result;
use crate::catalog::Catalog;
use crate::episode::{Controller, EpisodeLimits, Provenance, run_episode, to_trajectory};
use crate::tasks;
use crate::world::{SimConfig, SimWorld, from_rpose, rpose};

/// One keyframe of one arm.
#[derive(Debug, Clone)]
pub struct Keyframe {
    /// Subtask this keyframe's segment belongs to.
    pub name: &'static str,
    pub frame: SegmentFrame,
    /// Palm pose: in the object's initial frame (`Object`), the target's (`Target`) or world.
    pub pose: RPose,
    pub hand: [f32; 6],
    /// Control steps to reach it from the previous keyframe.
    pub steps: u32,
    /// `World` keyframes rotate by `pose.rotation` about this point (palm frame, m).
    pub pivot: [f32; 3],
}

/// A scripted controller over keyframes, one list per arm (all lists have equal total length).
#[derive(Debug, Clone)]
pub struct Script {
    pub arms: Vec<Vec<Keyframe>>,
    /// Resolved world-frame keyframe poses, per arm.
    resolved: Vec<Vec<RPose>>,
    start: Vec<(RPose, [f32; 6])>,
}

const OPEN: [f32; 6] = [0.0; 6];
/// `World` keyframes rotate relative to the previous keyframe; most keep the orientation.
const KEEP: Rotation = Rotation::IDENTITY;

/// Top-down palm orientation: fingers along +x, palm facing down.
fn palm_down() -> Rotation {
    Rotation::from_axis_angle(Vector::X, std::f32::consts::PI)
}

/// Palm facing ±y (toward the object between two arms), fingers along +x.
fn palm_facing_y(sign: f32) -> Rotation {
    let x = Vector::X;
    let z = Vector::new(0.0, sign, 0.0);
    let y = z.cross(x);
    Rotation::from_mat3(&rapier3d::math::Matrix::from_cols(x, y, z))
}

fn kf(
    name: &'static str,
    frame: SegmentFrame,
    t: [f32; 3],
    r: Rotation,
    hand: [f32; 6],
    steps: u32,
) -> Keyframe {
    Keyframe {
        name,
        frame,
        pose: RPose::from_parts(Vector::new(t[0], t[1], t[2]), r),
        hand,
        steps,
        pivot: [0.0; 3],
    }
}

/// A `World` keyframe that rotates the palm by `r` about `pivot` (palm frame) and then
/// translates it by `t`.
fn turn(
    name: &'static str,
    t: [f32; 3],
    r: Rotation,
    pivot: [f32; 3],
    hand: [f32; 6],
    steps: u32,
) -> Keyframe {
    Keyframe {
        pivot,
        ..kf(name, SegmentFrame::World, t, r, hand, steps)
    }
}

/// The scripted demo of a task for the object in `world` (its seed object).
pub fn script_for(world: &SimWorld) -> Script {
    let spec = world.objects[0].spec.as_ref();
    let (lo, hi) = spec
        .map(|s| s.geometry.aabb())
        .unwrap_or(([-0.025; 3], [0.025; 3]));
    let half = [
        0.5 * (hi[0] - lo[0]),
        0.5 * (hi[1] - lo[1]),
        0.5 * (hi[2] - lo[2]),
    ];
    // Keyframes are relative to the body origin; containers have theirs at the bottom.
    let cz = 0.5 * (hi[2] + lo[2]);
    let closed = [0.6, 1.0, 1.0, 1.0, 1.0, 1.0];
    use SegmentFrame::{Object, World};
    let arms = match world.task {
        Task::Grasp => {
            // Palm face (0.012 below the palm centre) just above the top; object centre under
            // the middle of the palm so fingers take the far side and the thumb the near side.
            let top = cz + half[2] + 0.012 + 0.004;
            let r = palm_down();
            vec![vec![
                kf("approach", Object, [-0.015, 0.0, top + 0.10], r, OPEN, 30),
                kf("approach", Object, [-0.015, 0.0, top], r, OPEN, 20),
                kf("grasp", Object, [-0.015, 0.0, top], r, closed, 24),
                kf("lift", World, [0.0, 0.0, 0.30], KEEP, closed, 36),
                kf("lift", World, [0.0, 0.0, 0.0], KEEP, closed, 10),
            ]]
        }
        Task::Pour => {
            // Side grasp: fingers forward, palm facing +y toward the cup. With the palm across the
            // flange, pouring is a roll of the last wrist joint: the cup turns about the world y
            // axis through its centre and its top tips toward the bowl (+x).
            let r = palm_facing_y(1.0);
            let tilt = Rotation::from_axis_angle(Vector::Y, 120f32.to_radians());
            let back = half[1] + 0.012 + 0.004;
            let bowl_rim = world
                .objects
                .get(1)
                .and_then(|o| o.spec.as_ref())
                .map(|s| s.geometry.extents()[2])
                .unwrap_or(0.06);
            let carry = cz + bowl_rim + 0.05;
            vec![vec![
                kf("approach", Object, [-0.01, -back - 0.08, cz], r, OPEN, 30),
                kf("approach", Object, [-0.01, -back, cz], r, OPEN, 20),
                kf("grasp", Object, [-0.01, -back, cz], r, closed, 24),
                kf("lift", World, [0.0, 0.0, 0.10], KEEP, closed, 20),
                kf(
                    "move",
                    SegmentFrame::Target,
                    [-0.07, -back, carry],
                    r,
                    closed,
                    30,
                ),
                turn("pour", [0.0; 3], tilt, [0.0, 0.0, back], closed, 30),
                turn("pour", [0.0; 3], Rotation::IDENTITY, [0.0; 3], closed, 40),
            ]]
        }
        Task::Lift => {
            let gap = half[1] + 0.012 + 0.03;
            let rr = palm_facing_y(1.0); // right arm (y < 0) faces +y
            let rl = palm_facing_y(-1.0);
            let z = cz;
            let hold = [0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
            vec![
                vec![
                    kf("approach", Object, [-0.02, -gap - 0.06, z], rr, OPEN, 30),
                    kf("approach", Object, [-0.02, -gap, z], rr, OPEN, 20),
                    kf("squeeze", Object, [-0.02, -gap + 0.035, z], rr, hold, 14),
                    kf("lift", World, [0.0, 0.0, 0.22], KEEP, hold, 36),
                    kf("lift", World, [0.0, 0.0, 0.0], KEEP, hold, 10),
                ],
                vec![
                    kf("approach", Object, [-0.02, gap + 0.06, z], rl, OPEN, 30),
                    kf("approach", Object, [-0.02, gap, z], rl, OPEN, 20),
                    kf("squeeze", Object, [-0.02, gap - 0.035, z], rl, hold, 14),
                    kf("lift", World, [0.0, 0.0, 0.22], KEEP, hold, 36),
                    kf("lift", World, [0.0, 0.0, 0.0], KEEP, hold, 10),
                ],
            ]
        }
        Task::Handover => {
            let top = cz + half[2] + 0.012 + 0.004;
            let r = palm_down();
            let rl = palm_facing_y(-1.0);
            let side = half[1] + 0.012 + 0.004;
            // The giver lifts and carries the object to a meeting point 0.18 m to the left and
            // 0.25 m up; the receiver waits, closes from the side, then the giver opens and
            // retreats. Both are expressed relative to the object's start.
            let meet = [0.0, 0.18, 0.25];
            let at_meet = |dy: f32| [meet[0] - 0.01, meet[1] + side + dy, meet[2]];
            vec![
                vec![
                    kf("approach", Object, [-0.015, 0.0, top + 0.10], r, OPEN, 30),
                    kf("approach", Object, [-0.015, 0.0, top], r, OPEN, 20),
                    kf("grasp", Object, [-0.015, 0.0, top], r, closed, 24),
                    kf("lift", World, [0.0, 0.0, 0.25], KEEP, closed, 30),
                    kf("give", World, [0.0, 0.18, 0.0], KEEP, closed, 30),
                    kf("give", World, [0.0, 0.0, 0.0], KEEP, closed, 20),
                    kf("release", World, [0.0, 0.0, 0.0], KEEP, OPEN, 14),
                    kf("retreat", World, [-0.05, -0.2, 0.08], KEEP, OPEN, 40),
                ],
                vec![
                    kf("wait", World, [0.0, 0.0, 0.0], KEEP, OPEN, 104),
                    kf("receive", Object, at_meet(0.08), rl, OPEN, 20),
                    kf("receive", Object, at_meet(0.0), rl, OPEN, 10),
                    kf("grasp", Object, at_meet(0.0), rl, closed, 24),
                    kf("hold", Object, at_meet(0.0), rl, closed, 74),
                ],
            ]
        }
    };
    Script::new(world, arms)
}

impl Script {
    /// Resolve keyframes into world poses: `Object` frames use the object's initial pose, `Target`
    /// the target's (pour: bowl), `World` keyframes are offsets from the previous keyframe.
    pub fn new(world: &SimWorld, arms: Vec<Vec<Keyframe>>) -> Script {
        let obj = world.object_pose(0);
        let target = if world.objects.len() > 1 {
            world.object_pose(1)
        } else {
            obj
        };
        // Object frames keep the object's yaw but ignore tilt noise from settling.
        let yaw_only = |p: RPose| {
            let f = p.rotation * Vector::X;
            let yaw = f.y.atan2(f.x);
            RPose::from_parts(p.translation, Rotation::from_axis_angle(Vector::Z, yaw))
        };
        let obj = yaw_only(obj);
        let target = yaw_only(target);
        let resolved = arms
            .iter()
            .enumerate()
            .map(|(a, kfs)| {
                let start_pose = world.palm_pose(a);
                let mut prev: Option<RPose> = None;
                kfs.iter()
                    .map(|k| {
                        let p = match k.frame {
                            SegmentFrame::Object => obj * k.pose,
                            SegmentFrame::Target => RPose::from_parts(
                                target.translation + k.pose.translation,
                                k.pose.rotation,
                            ),
                            SegmentFrame::World => {
                                let base = prev.unwrap_or(start_pose);
                                let pivot = base.transform_point(Vector::from(k.pivot));
                                let r = k.pose.rotation;
                                RPose::from_parts(
                                    pivot + r * (base.translation - pivot) + k.pose.translation,
                                    r * base.rotation,
                                )
                            }
                        };
                        // Object-frame keyframes rotate the palm with the object's yaw.
                        let p = if k.frame == SegmentFrame::Object {
                            RPose::from_parts(p.translation, obj.rotation * k.pose.rotation)
                        } else {
                            p
                        };
                        prev = Some(p);
                        p
                    })
                    .collect()
            })
            .collect();
        let start = (0..arms.len())
            .map(|a| (world.palm_pose(a), OPEN))
            .collect();
        Script {
            arms,
            resolved,
            start,
        }
    }

    pub fn total_steps(&self) -> u32 {
        self.arms
            .iter()
            .map(|k| k.iter().map(|f| f.steps).sum::<u32>())
            .max()
            .unwrap_or(0)
    }

    /// Subtask boundaries in control steps, merging consecutive keyframes of the same name.
    pub fn subtasks(&self, world: &SimWorld) -> Vec<Subtask> {
        let mut out = Vec::new();
        for (a, kfs) in self.arms.iter().enumerate() {
            let arm = world.rigs[a].arm;
            let mut t = 0;
            for k in kfs {
                match out.last_mut() {
                    Some(Subtask {
                        arm: la, name, end, ..
                    }) if *la == arm && name == k.name => {
                        *end += k.steps;
                    }
                    _ => out.push(Subtask {
                        arm,
                        name: k.name.to_string(),
                        start: t,
                        end: t + k.steps,
                        frame: k.frame,
                    }),
                }
                t += k.steps;
            }
        }
        out
    }

    fn arm_action(&self, a: usize, step: u32) -> ArmAction {
        let kfs = &self.arms[a];
        let mut t0 = 0;
        let (mut prev_pose, mut prev_hand) = self.start[a];
        for (i, k) in kfs.iter().enumerate() {
            let target = self.resolved[a][i];
            if step < t0 + k.steps {
                let s = (step + 1 - t0) as f32 / k.steps as f32;
                let s = s * s * (3.0 - 2.0 * s); // smoothstep: gentle starts and stops
                let pose = from_rpose(&prev_pose).interpolate(&from_rpose(&target), s);
                let mut hand = [0.0; 6];
                for h in 0..6 {
                    hand[h] = prev_hand[h] + (k.hand[h] - prev_hand[h]) * s;
                }
                return ArmAction {
                    ee_target: quantize(pose),
                    hand,
                };
            }
            t0 += k.steps;
            prev_pose = target;
            prev_hand = k.hand;
        }
        ArmAction {
            ee_target: quantize(from_rpose(&prev_pose)),
            hand: prev_hand,
        }
    }
}

/// Actions are stored as f32 and re-applied from storage on replay; normalising the quaternion
/// here makes the live run apply exactly what a replay will.
pub(crate) fn quantize(p: Pose) -> Pose {
    from_rpose(&rpose(&p.normalized()))
}

impl Controller for Script {
    fn act(&mut self, _obs: &Observation, step: u32) -> Option<Action> {
        if step >= self.total_steps() {
            return None;
        }
        Some(Action {
            arms: (0..self.arms.len())
                .map(|a| self.arm_action(a, step))
                .collect(),
        })
    }
}

/// The arm a keyframe list belongs to, by index.
pub fn arm_of(world: &SimWorld, a: usize) -> ArmId {
    world.rigs[a].arm
}

/// Record the scripted seed of `task` in its seed scenario (seed object, environment 0, pose 0).
pub fn record_seed(
    catalog: &Catalog,
    task: Task,
    sim_seed: u64,
    cfg: SimConfig,
) -> Result<Trajectory> {
    let object = catalog.seed_object(task).id.clone();
    let scenario = tasks::scenario(
        catalog,
        task,
        &object,
        dexfly_core::EnvId(0),
        dexfly_core::PoseId(0),
    )?;
    let mut world = SimWorld::new(catalog, &scenario, sim_seed, cfg)?;
    let mut script = script_for(&world);
    let subtasks = script.subtasks(&world);
    let ep = run_episode(&mut world, &mut script, EpisodeLimits::for_task(task))?;
    let prov = Provenance {
        source: Source::Seed,
        iteration: 0,
        config_hash: String::from("scripted-seed-v1"),
        sim_seed,
        subtasks,
        parent: None,
    };
    Ok(to_trajectory(&world, ep, prov))
}
