//! The four tasks: where their objects start, their success tests (paper appendix "Success Rate
//! Calculation Method") and their rewards (appendix "Reward Design"). Success is decided only by
//! simulator state: positions, orientations and contacts.

use dexfly_core::{EnvId, ObjectId, Pose, PoseId, Scenario, Task};
use rapier3d::math::{Rotation, Vector};

use crate::catalog::Catalog;
use crate::objects::resting_height;
use crate::world::SimWorld;
use crate::{Error, Result};

pub const BALL_RADIUS: f32 = 0.015;
/// Grasp: lift more than 0.20 m.
pub const GRASP_LIFT_M: f32 = 0.20;
/// Lift and handover: more than 0.15 m.
pub const DUAL_LIFT_M: f32 = 0.15;
/// Pour: a ball within 0.02 m horizontally of the bowl centre (and inside the bowl).
pub const POUR_BALL_RADIUS_M: f32 = 0.02;
/// Handover: right hand farther than this from the object (released) …
pub const HANDOVER_RELEASE_M: f32 = 0.15;
/// … left hand nearer than this (holding) …
pub const HANDOVER_HOLD_M: f32 = 0.10;
/// … for this many consecutive control steps.
pub const HANDOVER_CONSECUTIVE: u32 = 10;

/// Where the seed object of each task stands on the table (x, y in the robot frame).
pub fn base_xy(task: Task) -> [f32; 2] {
    match task {
        Task::Grasp => [0.55, 0.0],
        Task::Pour => [0.45, -0.10],
        Task::Lift => [0.52, 0.0],
        Task::Handover => [0.45, -0.18],
    }
}

/// Start palm poses per arm: the same for every scenario of a task (the robot's home), above the
/// task's work area, oriented for its grasp.
pub fn home_palm_poses(task: Task, table_z: f32) -> Vec<rapier3d::math::Pose> {
    use rapier3d::math::Pose as RPose;
    let down = Rotation::from_axis_angle(Vector::X, std::f32::consts::PI);
    let facing = |sign: f32| {
        let z = Vector::new(0.0, sign, 0.0);
        Rotation::from_mat3(&rapier3d::math::Matrix::from_cols(
            Vector::X,
            z.cross(Vector::X),
            z,
        ))
    };
    let at = |x: f32, y: f32, dz: f32, r: Rotation| {
        RPose::from_parts(Vector::new(x, y, table_z + dz), r)
    };
    let [x, y] = base_xy(task);
    match task {
        Task::Grasp => vec![at(x - 0.05, y, 0.22, down)],
        Task::Pour => vec![at(x - 0.01, y - 0.16, 0.12, facing(1.0))],
        Task::Lift => vec![
            at(x - 0.05, -0.25, 0.15, facing(1.0)),
            at(x - 0.05, 0.25, 0.15, facing(-1.0)),
        ],
        Task::Handover => vec![
            at(x - 0.05, y, 0.22, down),
            at(0.42, 0.30, 0.25, facing(-1.0)),
        ],
    }
}

/// Pour's bowl position (table plane): ahead of the cup and to its left, 26 cm from the cup's
/// base position. The open fingers of the side grasp reach 13 cm ahead of the cup (+x); with the
/// bowl straight ahead at 17 cm (the first layout) the lower fingers closed on the bowl's wall
/// instead of the cup, and poses 6 cm toward the bowl put the cup inside its wall. Here the first
/// 10 poses (≤ 6 cm) keep ≥ 7 cm between cup and bowl and the hand never reaches the bowl.
pub const BOWL_XY: [f32; 2] = [0.66, 0.06];

pub fn default_target_pose(z: f32) -> Pose {
    Pose::from_pos([BOWL_XY[0], BOWL_XY[1], z])
}

/// Build the scenario (task, object, environment, spatial configuration) with its sampled
/// object pose: the object rests on the table at the task's base position moved by the pose
/// offset.
pub fn scenario(
    catalog: &Catalog,
    task: Task,
    object_id: &ObjectId,
    env_id: EnvId,
    pose_id: PoseId,
) -> Result<Scenario> {
    let spec = catalog.object(object_id)?;
    if !spec.tasks.contains(&task) {
        return Err(Error::ObjectNotForTask(object_id.to_string(), task));
    }
    let env = catalog.env(env_id)?;
    let z = env.table_height_m + resting_height(spec);
    let [x, y] = base_xy(task);
    let base = Pose::from_pos([x, y, z]);
    let offset = catalog.pose(task, pose_id)?;
    let object_pose = offset.apply(&base);
    let target_pose = (task == Task::Pour).then(|| {
        let bowl = resting_height(catalog.seed_bowl());
        default_target_pose(env.table_height_m + bowl)
    });
    Ok(Scenario {
        task,
        object_id: object_id.clone(),
        env_id,
        pose_id,
        object_pose,
        target_pose,
    })
}

/// The largest reward [`evaluate`] can give in one control step (every shaping term at its
/// maximum, penalties at zero). Grasp: 1 (fingertips) + 100 · 0.2 (lift at the target height);
/// pour: 5 (ball inside) + 10 · (0.5 + 50 · 0.08) + 50 · (1 + 10); lift: 1 + 1 + 4 + 10;
/// handover: 1 + 10 + 5 + 5.
pub fn max_step_reward(task: Task) -> f32 {
    match task {
        Task::Grasp => 1.0 + 100.0 * 0.2,
        Task::Pour => 5.0 + 10.0 * (0.5 + 50.0 * 0.08) + 50.0 * (1.0 + 10.0),
        Task::Lift => 1.0 + 1.0 + 4.0 + 10.0,
        Task::Handover => 1.0 + 10.0 + 5.0 + 5.0,
    }
}

/// Per-episode bookkeeping the success tests and rewards need.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TaskState {
    /// Initial height of the manipulated object's centre.
    pub z_start: f32,
    /// Consecutive control steps the handover condition has held.
    pub handover_streak: u32,
    /// Largest tilt (deg) of the lifted box seen so far (lift penalty).
    pub max_tilt_deg: f32,
    pub success: bool,
    /// What the episode got closest to, for a failure's reason (`failure_reason`); bookkeeping
    /// only, never read by the success test or the reward.
    pub progress: Progress,
}

/// The best an episode came to on each condition of its task's success test.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Progress {
    /// Highest lift (m above the start) while the success test's holding condition held
    /// (grasp: two hand links in contact; lift: both palms; handover: the receiving hand), and
    /// at all.
    pub best_lift_held_m: f32,
    pub best_lift_m: f32,
    /// The most hand links (palm included) in contact with the object at once (grasp: the
    /// right hand; handover: the receiving left hand).
    pub max_contacts: usize,
    /// Lift: a step with both palms on the object.
    pub both_palms: bool,
    /// Pour: the smallest horizontal distance of a ball to the bowl's centre (m).
    pub best_ball_m: f32,
    /// Handover: the largest distance of the giving palm from the object while it was up.
    pub best_release_m: f32,
    /// Handover: the longest run of steps the handover condition held.
    pub best_streak: u32,
    /// The first step (0-based, as in the trajectory) the success test passed (an episode may
    /// lose it again).
    pub first_success_step: Option<u32>,
}

impl TaskState {
    pub fn start(w: &SimWorld) -> TaskState {
        TaskState {
            z_start: w.object_pose(0).translation.z,
            progress: Progress {
                best_ball_m: f32::INFINITY,
                ..Default::default()
            },
            ..Default::default()
        }
    }
}

fn tilt_deg(rot: Rotation) -> f32 {
    let up = rot * Vector::Z;
    up.z.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Success test and reward after a control step; updates the episode's `TaskState`.
pub fn evaluate(w: &mut SimWorld) -> (f32, bool) {
    let obj = w.object_pose(0);
    let p = obj.translation;
    let dz = p.z - w.state.z_start;
    let (reward, success_now) = match w.task {
        Task::Grasp => {
            // Held = at least two hand links (palm included) in contact; a thrown or pushed
            // object is not held.
            let contacts = w.hand_contacts(0, 0);
            let held = contacts >= 2;
            let success = dz > GRASP_LIFT_M && held;
            let pr = &mut w.state.progress;
            pr.max_contacts = pr.max_contacts.max(contacts);
            if held {
                pr.best_lift_held_m = pr.best_lift_held_m.max(dz);
            }
            let d: f32 = w.fingertips(0).iter().map(|t| (*t - p).length()).sum();
            let z_target = w.state.z_start + GRASP_LIFT_M;
            let r = (-5.0 * (d - 0.05).max(0.0)).exp()
                + 100.0 * (0.2 - (z_target - p.z).abs()).max(-0.01);
            (r, success)
        }
        Task::Pour => {
            let bowl = w.object_pose(1).translation;
            let bowl_spec = w.objects[1].spec.as_ref();
            let (rim, _) = bowl_spec
                .map(container_height_radius)
                .unwrap_or((0.06, 0.08));
            let mut d_min = f32::INFINITY;
            let mut inside = false;
            for b in &w.balls {
                let bp = w.pw.bodies[b.body].translation();
                let dh = ((bp.x - bowl.x).powi(2) + (bp.y - bowl.y).powi(2)).sqrt();
                d_min = d_min.min(dh);
                let in_height = bp.z < w.table_z + rim + BALL_RADIUS && bp.z > w.table_z;
                if dh < POUR_BALL_RADIUS_M && in_height {
                    inside = true;
                }
            }
            let pr = &mut w.state.progress;
            pr.best_ball_m = pr.best_ball_m.min(d_min);
            let tips = w.fingertips(0);
            let d_thumb = tips.first().map(|t| (*t - p).length()).unwrap_or(1.0);
            let d_finger = tips.get(1).map(|t| (*t - p).length()).unwrap_or(1.0);
            let r_grasp_dist = 0.5 * ((-8.0 * d_thumb).exp() + (-8.0 * d_finger).exp()) / 2.0;
            let h = dz;
            let r_lift = 50.0 * (0.08 - (h - 0.08).abs()).max(-0.01);
            let cup_up = obj.rotation * Vector::Z;
            let r_tilt = 0.5 * (1.0 - cup_up.dot(Vector::Z));
            let r_ball_bowl = 10.0 * (-5.0 * (d_min - 0.02).max(0.0)).exp();
            let r = 5.0 * f32::from(u8::from(inside))
                + 10.0 * (r_grasp_dist + r_lift)
                + 50.0 * (r_tilt + r_ball_bowl);
            (r, inside)
        }
        Task::Lift => {
            let tilt = tilt_deg(obj.rotation);
            w.state.max_tilt_deg = w.state.max_tilt_deg.max(tilt);
            let both = w.palm_touches_object(0) && w.palm_touches_object(1);
            let success = dz > DUAL_LIFT_M && both;
            let pr = &mut w.state.progress;
            pr.both_palms |= both;
            if both {
                pr.best_lift_held_m = pr.best_lift_held_m.max(dz);
            }
            let avg = |r: usize| {
                let t = w.fingertips(r);
                t.iter().map(|t| (*t - p).length()).sum::<f32>() / t.len().max(1) as f32
            };
            let (d_right, d_left) = (avg(0), avg(1));
            let r_left = (-8.0 * (d_left - 0.08).max(0.0)).exp();
            let r_right = (-8.0 * (d_right - 0.08).max(0.0)).exp();
            let r_sync = 4.0 * (-5.0 * (d_left + d_right - 0.2).max(0.0)).exp();
            let r_lift = 10.0 * (dz / DUAL_LIFT_M).clamp(0.0, 1.0);
            let th = w.state.max_tilt_deg;
            let p_theta = if th > 30.0 {
                ((th - 30.0) / 5.0).min(5.0)
            } else {
                0.0
            };
            (r_left + r_right + r_sync + r_lift - p_theta, success)
        }
        Task::Handover => {
            let d_right = (w.palm_pose(0).translation - p).length();
            let d_left = (w.palm_pose(1).translation - p).length();
            let left_contacts = w.hand_contacts(1, 0);
            let left_holds = d_left < HANDOVER_HOLD_M && left_contacts >= 2;
            let cond = dz > DUAL_LIFT_M && d_right > HANDOVER_RELEASE_M && left_holds;
            w.state.handover_streak = if cond { w.state.handover_streak + 1 } else { 0 };
            let streak = w.state.handover_streak;
            let pr = &mut w.state.progress;
            pr.max_contacts = pr.max_contacts.max(left_contacts);
            if left_holds {
                pr.best_lift_held_m = pr.best_lift_held_m.max(dz);
            }
            if dz > DUAL_LIFT_M {
                pr.best_release_m = pr.best_release_m.max(d_right);
            }
            pr.best_streak = pr.best_streak.max(streak);
            // Not in the paper's appendix: grasp-style shaping, first for the giving (right)
            // hand, then for the receiving (left) hand once the object is up.
            let r = (-5.0 * (d_right - 0.05).max(0.0)).exp()
                + 10.0 * (dz / DUAL_LIFT_M).clamp(0.0, 1.0)
                + if dz > 0.5 * DUAL_LIFT_M {
                    5.0 * (-5.0 * (d_left - 0.05).max(0.0)).exp()
                } else {
                    0.0
                }
                + if left_holds { 5.0 } else { 0.0 };
            (r, w.state.handover_streak >= HANDOVER_CONSECUTIVE)
        }
    };
    w.state.success = success_now;
    let pr = &mut w.state.progress;
    pr.best_lift_m = pr.best_lift_m.max(dz);
    if success_now && pr.first_success_step.is_none() {
        // `evaluate` runs after the world counted this step.
        pr.first_success_step = Some(w.steps.saturating_sub(1));
    }
    (reward, success_now)
}

/// Which condition of the success test a failed episode missed: a short name to count failures
/// by (the failure browser's table and chart), beside the reason in words.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// The test passed at some step and not at the end.
    LostAfterSuccess,
    /// Grasp, handover: too few hand links touched the object (handover: the receiving hand).
    NeverHeld,
    /// Grasp, lift: held, but not lifted far enough.
    LiftShort,
    /// Pour: no ball came close enough to the bowl's centre.
    BallMissed,
    /// Lift: the two palms were never on the box together.
    PalmsApart,
    /// Handover: the object was not lifted to where a handover starts.
    NotLifted,
    /// Handover: the giving hand never let go.
    NotReleased,
    /// Handover: the receiving hand's hold did not last the steps needed.
    HoldShort,
}

impl FailureKind {
    /// Every kind, in declaration order.
    pub const ALL: [FailureKind; 8] = [
        FailureKind::LostAfterSuccess,
        FailureKind::NeverHeld,
        FailureKind::LiftShort,
        FailureKind::BallMissed,
        FailureKind::PalmsApart,
        FailureKind::NotLifted,
        FailureKind::NotReleased,
        FailureKind::HoldShort,
    ];

    /// The serde name (`lift_short`).
    pub fn as_str(self) -> &'static str {
        match self {
            FailureKind::LostAfterSuccess => "lost_after_success",
            FailureKind::NeverHeld => "never_held",
            FailureKind::LiftShort => "lift_short",
            FailureKind::BallMissed => "ball_missed",
            FailureKind::PalmsApart => "palms_apart",
            FailureKind::NotLifted => "not_lifted",
            FailureKind::NotReleased => "not_released",
            FailureKind::HoldShort => "hold_short",
        }
    }
}

impl std::fmt::Display for FailureKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why an episode is not a success: the condition it missed and the reason in words.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Failure {
    pub kind: FailureKind,
    pub reason: String,
}

/// Why an episode that ends now is not a success, in the success test's own terms and numbers
/// ("object lifted 0.12 m of 0.20 m while held"); `None` when the test passes now.
pub fn failure_reason(w: &SimWorld) -> Option<String> {
    failure(w).map(|f| f.reason)
}

/// [`failure_reason`] with the condition's [`FailureKind`].
pub fn failure(w: &SimWorld) -> Option<Failure> {
    if w.state.success {
        return None;
    }
    let pr = &w.state.progress;
    let cm = |m: f32| 100.0 * m;
    let fail = |kind, reason| Some(Failure { kind, reason });
    if let Some(k) = pr.first_success_step {
        let dz = w.object_pose(0).translation.z - w.state.z_start;
        return fail(
            FailureKind::LostAfterSuccess,
            format!(
                "passed at step {k} but not at the end (step {}): the object ended {dz:.2} m \
                 above its start",
                w.steps
            ),
        );
    }
    use FailureKind as K;
    let (kind, reason) = match w.task {
        Task::Grasp if pr.max_contacts < 2 => (
            K::NeverHeld,
            format!(
                "the hand never held the object (at most {} hand link(s) touched it, 2 needed; \
             it rose {:.1} cm)",
                pr.max_contacts,
                cm(pr.best_lift_m)
            ),
        ),
        Task::Grasp => (
            K::LiftShort,
            format!(
                "object lifted {:.2} m of {GRASP_LIFT_M:.2} m while held",
                pr.best_lift_held_m
            ),
        ),
        Task::Pour if pr.best_ball_m.is_finite() => (
            K::BallMissed,
            format!(
                "no ball in the bowl: the nearest came {:.1} cm from its centre ({:.0} cm needed; \
             the cup rose {:.1} cm)",
                cm(pr.best_ball_m),
                cm(POUR_BALL_RADIUS_M),
                cm(pr.best_lift_m)
            ),
        ),
        Task::Pour => (
            K::BallMissed,
            "no ball in the bowl (no balls simulated)".to_string(),
        ),
        Task::Lift if !pr.both_palms => (
            K::PalmsApart,
            format!(
                "the two palms never touched the box together (it rose {:.1} cm)",
                cm(pr.best_lift_m)
            ),
        ),
        Task::Lift => {
            let tilt = if w.state.max_tilt_deg > 30.0 {
                format!(", tilted up to {:.0}°", w.state.max_tilt_deg)
            } else {
                String::new()
            };
            (
                K::LiftShort,
                format!(
                    "box lifted {:.2} m of {DUAL_LIFT_M:.2} m with both palms on it{tilt}",
                    pr.best_lift_held_m
                ),
            )
        }
        Task::Handover if pr.best_lift_m <= DUAL_LIFT_M => (
            K::NotLifted,
            format!(
                "the object rose {:.2} m of the {DUAL_LIFT_M:.2} m a handover starts from",
                pr.best_lift_m
            ),
        ),
        Task::Handover if pr.max_contacts < 2 => (
            K::NeverHeld,
            format!(
                "the receiving hand never held the object (at most {} of its links touched it, \
             2 needed)",
                pr.max_contacts
            ),
        ),
        Task::Handover if pr.best_release_m <= HANDOVER_RELEASE_M => (
            K::NotReleased,
            format!(
                "the giving hand never let go: its palm stayed within {:.1} cm of the object \
             ({:.0} cm needed)",
                cm(pr.best_release_m),
                cm(HANDOVER_RELEASE_M)
            ),
        ),
        Task::Handover => (
            K::HoldShort,
            format!(
                "the handover held for {} of {HANDOVER_CONSECUTIVE} consecutive steps",
                pr.best_streak
            ),
        ),
    };
    fail(kind, reason)
}

/// (height, outer radius) of a container, used for the "inside the bowl" test.
fn container_height_radius(spec: &crate::catalog::ObjectSpec) -> (f32, f32) {
    let e = spec.geometry.extents();
    (e[2], 0.5 * e[0].max(e[1]))
}
