//! The trajectory edit at the heart of A_EP: each arm segment's end-effector targets are carried
//! into the new scenario by T_new(t) = F_new · F_src⁻¹ · T_src(t), with F the frame the segment is
//! expressed in, and object/target segments blend in from where the previous segment left the arm.
//! Hand targets and timing are kept, so bimanual arms stay in step.

use dexfly_core::{Action, Pose, Scenario, SegmentFrame, Subtask};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::ActionNoise;
use crate::source::SourceDemo;
use crate::{Error, Result};

/// The source's actions edited for `new`, one per source step.
///
/// Per arm, segments are processed in order with F:
/// - `Object`: the object's initial pose (`scenario.object_pose`, source vs new);
/// - `Target`: the target's pose (`scenario.target_pose`);
/// - `World`: the arm's (already edited) target at the end of its previous segment, source vs
///   new, so a world-frame move (lift, tilt, retreat) is replayed from wherever the previous
///   segment ended, continuously. Before the first segment that pose is the arm's start palm
///   pose (`new_start`; the source's is its first observation).
///
/// The first `blend_steps` steps of each `Object`/`Target` segment are replaced by a blend: the
/// offset between the previous edited target and the transformed segment (extrapolated one step
/// back) decays to zero, position linearly and rotation by slerp, reaching the transformed
/// segment exactly at the last blend step. Where source and new frames are equal the edit is the
/// identity and the source's targets are copied bit for bit.
pub fn edit_actions(
    src: &SourceDemo,
    new: &Scenario,
    new_start: &[Pose],
    blend_steps: u32,
) -> Result<Vec<Action>> {
    let traj = &src.trajectory;
    let arms = traj.meta.robot.arms();
    if new_start.len() != arms.len() {
        return Err(Error::BadConfig(format!(
            "{} start palm poses for a robot with {} arms",
            new_start.len(),
            arms.len()
        )));
    }
    let src_sc = &traj.meta.scenario;
    let src_start = src.start_palms();
    let mut out: Vec<Action> = traj.steps.iter().map(|s| s.action.clone()).collect();
    for (a, &arm) in arms.iter().enumerate() {
        let mut prev_src = src_start[a];
        let mut prev_new = new_start[a];
        for seg in src.segments.iter().filter(|s| s.arm == arm) {
            let (f_src, f_new) = frames(seg, src_sc, new, prev_src, prev_new)?;
            let t = f_new.to_isometry() * f_src.to_isometry().inverse();
            let exact = f_src == f_new;
            let blend = if seg.frame == SegmentFrame::World {
                0
            } else {
                blend_steps
            };
            // Where the transformed segment would have had the arm one step before it starts.
            let virtual_prev = t * prev_src.to_isometry();
            let prev_iso = prev_new.to_isometry();
            let dpos = prev_iso.translation.vector - virtual_prev.translation.vector;
            let drot = prev_iso.rotation * virtual_prev.rotation.inverse();
            let continuous = exact && prev_src == prev_new;
            for step in seg.start..seg.end {
                let i = step - seg.start;
                let src_pose = traj.steps[step as usize].action.arms[a].ee_target;
                let in_blend = i < blend && !continuous;
                let edited = if exact && !in_blend {
                    src_pose
                } else {
                    let mut p = t * src_pose.to_isometry();
                    if in_blend {
                        let s = (i + 1) as f32 / blend as f32;
                        let rot = slerp_to_identity(&drot, s);
                        p = Isometry3::from_parts(
                            Translation3::from(p.translation.vector + dpos * (1.0 - s)),
                            rot * p.rotation,
                        );
                    }
                    normalised(Pose::from_isometry(&p))
                };
                out[step as usize].arms[a].ee_target = edited;
            }
            if seg.end > seg.start {
                let last = (seg.end - 1) as usize;
                prev_src = traj.steps[last].action.arms[a].ee_target;
                prev_new = out[last].arms[a].ee_target;
            }
        }
    }
    Ok(out)
}

/// (F_src, F_new) of a segment.
fn frames(
    seg: &Subtask,
    src: &Scenario,
    new: &Scenario,
    prev_src: Pose,
    prev_new: Pose,
) -> Result<(Pose, Pose)> {
    Ok(match seg.frame {
        SegmentFrame::Object => (src.object_pose, new.object_pose),
        SegmentFrame::Target => {
            let missing = |which| Error::MissingTarget {
                arm: seg.arm,
                name: seg.name.clone(),
                which,
            };
            (
                src.target_pose.ok_or_else(|| missing("source"))?,
                new.target_pose.ok_or_else(|| missing("new"))?,
            )
        }
        SegmentFrame::World => (prev_src, prev_new),
    })
}

fn slerp_to_identity(q: &UnitQuaternion<f32>, s: f32) -> UnitQuaternion<f32> {
    let id = UnitQuaternion::identity();
    // Only an exactly half-turn offset has no unique arc; then jump halfway through.
    q.try_slerp(&id, s, 1e-6)
        .unwrap_or(if s < 0.5 { *q } else { id })
}

/// Unit quaternion in f32, so the stored action is exactly the one the simulator applies (it
/// re-normalises whatever it is given; a unit input stays put to within rounding).
pub fn normalised(mut p: Pose) -> Pose {
    let n = p.quat.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n > 1e-6 && n.is_finite() {
        p.quat.iter_mut().for_each(|x| *x /= n);
    } else {
        p.quat = [0.0, 0.0, 0.0, 1.0];
    }
    p
}

/// Hold the last action for `steps` more steps, capped at `max_len` steps in all.
pub fn hold_last(actions: &mut Vec<Action>, steps: u32, max_len: usize) {
    if let Some(last) = actions.last().cloned() {
        let n = (actions.len() + steps as usize)
            .min(max_len)
            .max(actions.len());
        actions.resize(n, last);
    }
}

/// One standard normal draw (Box–Muller; the crate set has no `rand_distr`).
fn normal(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random::<f32>();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Gaussian noise on every end-effector target: per-axis position noise and a small random
/// rotation (rotation vector with per-axis σ) applied in the world frame. Hands are untouched.
pub fn add_noise(actions: &mut [Action], noise: ActionNoise, rng: &mut ChaCha8Rng) {
    if noise.is_zero() {
        return;
    }
    for action in actions {
        for arm in &mut action.arms {
            let iso = arm.ee_target.to_isometry();
            let dp = Vector3::new(normal(rng), normal(rng), normal(rng)) * noise.pos_sigma_m;
            let dr = Vector3::new(normal(rng), normal(rng), normal(rng)) * noise.rot_sigma_rad;
            let p = Isometry3::from_parts(
                Translation3::from(iso.translation.vector + dp),
                UnitQuaternion::from_scaled_axis(dr) * iso.rotation,
            );
            arm.ee_target = normalised(Pose::from_isometry(&p));
        }
    }
}

/// The source's segments for a trajectory of `len` steps: same boundaries (blending replaces
/// steps, it never inserts), each arm's last segment stretched over any held steps.
pub fn reindexed_subtasks(segments: &[Subtask], len: u32) -> Vec<Subtask> {
    let mut out: Vec<Subtask> = segments.to_vec();
    let mut arms: Vec<_> = out.iter().map(|s| s.arm).collect();
    arms.dedup();
    for arm in arms {
        if let Some(last) = out.iter_mut().rev().find(|s| s.arm == arm) {
            last.end = last.end.max(len);
        }
    }
    out.retain(|s| s.start < len);
    for s in &mut out {
        s.end = s.end.min(len);
    }
    out
}
