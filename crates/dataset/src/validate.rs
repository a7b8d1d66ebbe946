//! The rules a trajectory must satisfy, shared by the writer (so we never write a file we would
//! refuse) and the reader (so an upload becomes a valid `Trajectory` or a named error). Steps are
//! checked one at a time on their flat wire form, before anything is kept in memory.
//!
//! Success rule: `meta.success` must equal the success flag of the last step.

use std::collections::HashSet;

use dexfly_core::layout::{ARM_ACTION, ARM_JOINTS, ARM_PROPRIO, HAND_JOINTS, OBJECT_STATE};
use dexfly_core::{Layout, Pose, Shape, Step, TrajectoryMeta};

use crate::limits::*;
use crate::step::StepMsg;
use crate::{DatasetError, Result, WORLD_FRAME};

fn check_quat(q: &[f32], location: impl FnOnce() -> String) -> Result<()> {
    let norm = q.iter().map(|x| x * x).sum::<f32>().sqrt();
    if norm.is_nan() || (norm - 1.0).abs() > QUAT_TOLERANCE {
        return Err(DatasetError::BadQuaternion {
            location: location(),
            norm,
        });
    }
    Ok(())
}

fn check_pose(p: &Pose, what: impl Fn() -> String) -> Result<()> {
    if !p.is_finite() {
        return Err(DatasetError::NonFiniteMeta(what()));
    }
    check_quat(&p.quat, what)
}

fn positive(v: f32) -> bool {
    v.is_finite() && v > 0.0
}

/// Everything about the metadata that does not need the steps.
pub(crate) fn meta(meta: &TrajectoryMeta) -> Result<()> {
    let task = meta.task;
    if meta.format_version != dexfly_core::FORMAT_VERSION {
        return Err(DatasetError::UnsupportedVersion {
            found: meta.format_version,
            supported: dexfly_core::FORMAT_VERSION,
        });
    }
    if meta.robot != task.robot() {
        return Err(DatasetError::RobotMismatch {
            task,
            expected: task.robot(),
            found: meta.robot,
        });
    }
    if meta.scenario.task != task {
        return Err(DatasetError::MetaMismatch {
            key: "scenario.task",
            flat: meta.scenario.task.to_string(),
            meta: task.to_string(),
        });
    }
    if meta.length == 0 {
        return Err(DatasetError::Empty);
    }
    limit("meta.length", meta.length as usize, MAX_STEPS as usize)?;
    if !positive(meta.control_hz) || !positive(meta.physics_hz) {
        return Err(DatasetError::NonFiniteMeta(
            "control_hz / physics_hz (must be > 0)".into(),
        ));
    }
    check_pose(&meta.scenario.object_pose, || "scenario.object_pose".into())?;
    if let Some(p) = &meta.scenario.target_pose {
        check_pose(p, || "scenario.target_pose".into())?;
    }

    limit("subtasks", meta.subtasks.len(), MAX_SUBTASKS)?;
    let arms = task.robot().arms();
    for (index, s) in meta.subtasks.iter().enumerate() {
        if !arms.contains(&s.arm) || s.start > s.end || s.end > meta.length {
            return Err(DatasetError::BadSubtask {
                index,
                arm: s.arm.to_string(),
                start: s.start,
                end: s.end,
                length: meta.length,
            });
        }
    }

    limit("frame_names", meta.frame_names.len(), MAX_FRAMES)?;
    let mut frames = HashSet::with_capacity(meta.frame_names.len());
    for name in &meta.frame_names {
        if name.is_empty()
            || name.len() > MAX_NAME_BYTES
            || name == WORLD_FRAME
            || !frames.insert(name.as_str())
        {
            return Err(DatasetError::BadFrameName(name.clone()));
        }
    }

    limit("scene objects", meta.scene.len(), MAX_SCENE_OBJECTS)?;
    for o in &meta.scene {
        let bad = |reason| DatasetError::BadShape {
            object: o.name.clone(),
            reason,
        };
        if o.name.is_empty() || o.name.len() > MAX_NAME_BYTES {
            return Err(bad("name must be 1-128 bytes"));
        }
        if o.frame != WORLD_FRAME && !frames.contains(o.frame.as_str()) {
            return Err(DatasetError::UnknownFrame {
                object: o.name.clone(),
                frame: o.frame.clone(),
            });
        }
        check_pose(&o.local, || format!("scene object {:?} local pose", o.name))?;
        if !o.color.iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(bad("color components must be in [0, 1]"));
        }
        let ok = match &o.shape {
            Shape::Cuboid { half_extents } => half_extents.iter().all(|&v| positive(v)),
            Shape::Sphere { radius } => positive(*radius),
            Shape::Cylinder {
                radius,
                half_height,
            }
            | Shape::Capsule {
                radius,
                half_height,
            } => positive(*radius) && positive(*half_height),
            Shape::ConvexHull { points } => {
                limit("convex hull points", points.len(), MAX_HULL_POINTS)?;
                !points.is_empty() && points.iter().flatten().all(|v| v.is_finite())
            }
            Shape::Mesh {
                vertices,
                triangles,
            } => {
                limit("mesh vertices", vertices.len(), MAX_MESH_VERTICES)?;
                limit("mesh triangles", triangles.len(), MAX_MESH_TRIANGLES)?;
                let n = vertices.len() as u64;
                !triangles.is_empty()
                    && vertices.iter().flatten().all(|v| v.is_finite())
                    && triangles.iter().flatten().all(|&i| u64::from(i) < n)
            }
        };
        if !ok {
            return Err(bad(
                "dimensions must be finite and positive (hull: 1+ finite points; mesh: 1+ triangles indexing finite vertices)",
            ));
        }
    }
    Ok(())
}

fn limit(what: &'static str, found: usize, max: usize) -> Result<()> {
    if found > max {
        return Err(DatasetError::LimitExceeded {
            what,
            found: found as u64,
            max: max as u64,
        });
    }
    Ok(())
}

/// Checks steps in order. Holds what is needed across steps (previous time).
pub(crate) struct StepChecker<'a> {
    meta: &'a TrajectoryMeta,
    layout: Layout,
    prev_t: Option<f32>,
    last_success: Option<bool>,
    count: usize,
}

impl<'a> StepChecker<'a> {
    pub(crate) fn new(meta: &'a TrajectoryMeta) -> Self {
        Self {
            meta,
            layout: Layout::of(meta.task),
            prev_t: None,
            last_success: None,
            count: 0,
        }
    }

    pub(crate) fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Checks the next step (its position in the file is the number of steps checked so far).
    pub(crate) fn check(&mut self, msg: &StepMsg) -> Result<()> {
        let step = self.count;
        let task = self.meta.task;
        if step >= self.meta.length as usize {
            return Err(DatasetError::LengthMismatch {
                meta: self.meta.length,
                found: step + 1,
            });
        }
        if msg.index as usize != step {
            return Err(DatasetError::StepIndex {
                step,
                found: msg.index,
            });
        }
        let l = &self.layout;
        if msg.obs.len() != l.obs_dim() {
            return Err(DatasetError::WrongObsSize {
                step,
                task,
                expected: l.obs_dim(),
                found: msg.obs.len(),
            });
        }
        if msg.action.len() != l.action_dim() {
            return Err(DatasetError::WrongActionSize {
                step,
                task,
                expected: l.action_dim(),
                found: msg.action.len(),
            });
        }
        let frame_values = self.meta.frame_names.len() * 7;
        if !msg.frames.is_empty() && msg.frames.len() != frame_values {
            return Err(DatasetError::WrongFrameCount {
                step,
                expected: frame_values,
                found: msg.frames.len(),
            });
        }

        for (field, values) in [
            ("t", std::slice::from_ref(&msg.t)),
            ("reward", std::slice::from_ref(&msg.reward)),
            ("obs", &msg.obs),
            ("action", &msg.action),
            ("frames", &msg.frames),
        ] {
            if let Some(index) = values.iter().position(|v| !v.is_finite()) {
                return Err(DatasetError::NonFinite { step, field, index });
            }
        }
        if !(0.0..=MAX_TIME_S).contains(&msg.t) {
            return Err(DatasetError::BadTime { step, t: msg.t });
        }
        if let Some(prev) = self.prev_t
            && msg.t <= prev
        {
            return Err(DatasetError::NonMonotonicTime {
                step,
                t: msg.t,
                prev,
            });
        }

        for i in 0..l.num_objects {
            let q = &msg.obs[i * OBJECT_STATE + 3..i * OBJECT_STATE + 7];
            check_quat(q, || format!("step {step}: obs object {i} orientation"))?;
        }
        let ee = 2 * (ARM_JOINTS + HAND_JOINTS);
        for a in &l.arms {
            let base = a.proprio_offset + ee;
            debug_assert!(ee + 7 == ARM_PROPRIO);
            check_quat(&msg.obs[base + 3..base + 7], || {
                format!("step {step}: obs {} ee", a.arm)
            })?;
            let act = &msg.action[a.action_offset..a.action_offset + ARM_ACTION];
            check_quat(&act[3..7], || {
                format!("step {step}: action {} ee_target", a.arm)
            })?;
            for (k, &value) in act[7..].iter().enumerate() {
                if !(-HAND_TOLERANCE..=1.0 + HAND_TOLERANCE).contains(&value) {
                    let index = a.action_offset + 7 + k;
                    return Err(DatasetError::HandTargetOutOfRange { step, index, value });
                }
            }
        }
        for (i, f) in msg.frames.chunks_exact(7).enumerate() {
            check_quat(&f[3..7], || {
                format!("step {step}: frame {:?}", self.meta.frame_names[i])
            })?;
        }

        self.prev_t = Some(msg.t);
        self.last_success = Some(msg.success);
        self.count += 1;
        Ok(())
    }

    /// Checks that hold over the whole trajectory once every step was seen.
    pub(crate) fn finish(self) -> Result<()> {
        if self.count != self.meta.length as usize {
            return Err(DatasetError::LengthMismatch {
                meta: self.meta.length,
                found: self.count,
            });
        }
        let last_step = self.last_success.unwrap_or(false);
        if last_step != self.meta.success {
            return Err(DatasetError::SuccessMismatch {
                meta: self.meta.success,
                last_step,
            });
        }
        Ok(())
    }
}

/// Structure the flat wire form cannot show (a joint vector of the wrong length next to one of
/// the other wrong length still flattens to the right size); checked on write only.
pub(crate) fn step_structure(index: usize, step: &Step, layout: &Layout) -> Result<()> {
    let n = ARM_JOINTS + HAND_JOINTS;
    let bad = |reason| {
        Err(DatasetError::Malformed {
            step: index,
            reason,
        })
    };
    if step.obs.objects.len() != layout.num_objects {
        return bad("obs.objects has the wrong length for the task");
    }
    if step.obs.arms.len() != layout.arms.len() || step.action.arms.len() != layout.arms.len() {
        return bad("obs.arms / action.arms do not match the robot's arms");
    }
    if step
        .obs
        .arms
        .iter()
        .any(|a| a.joint_pos.len() != n || a.joint_vel.len() != n)
    {
        return bad("joint_pos / joint_vel must hold 7 arm + 12 hand joints");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic_trajectory;
    use dexfly_core::Task;

    fn first_step() -> (TrajectoryMeta, StepMsg) {
        let t = synthetic_trajectory(Task::Lift, 3);
        let msg = StepMsg::from_step(0, &t.steps[0]);
        (t.meta, msg)
    }

    #[test]
    fn quaternion_tolerance_is_inclusive_and_rejects_nan() {
        assert!(check_quat(&[0.0, 0.0, 0.0, 1.0 + QUAT_TOLERANCE * 0.9], String::new).is_ok());
        assert!(check_quat(&[0.0, 0.0, 0.0, 1.0 + QUAT_TOLERANCE * 1.1], String::new).is_err());
        assert!(check_quat(&[0.0, 0.0, 0.0, f32::NAN], String::new).is_err());
        assert!(check_quat(&[0.0; 4], String::new).is_err());
    }

    #[test]
    fn hand_targets_allow_a_small_overshoot_only() {
        let (meta, mut msg) = first_step();
        let layout = Layout::of(meta.task);
        // Second arm's last hand actuator.
        let i = layout.arms[1].action_offset + ARM_ACTION - 1;
        for (v, ok) in [
            (-0.5 * HAND_TOLERANCE, true),
            (1.0 + 0.5 * HAND_TOLERANCE, true),
            (1.1, false),
            (-0.1, false),
        ] {
            msg.action[i] = v;
            let r = StepChecker::new(&meta).check(&msg);
            assert_eq!(r.is_ok(), ok, "{v}: {r:?}");
            if let Err(e) = r {
                assert!(
                    matches!(e, DatasetError::HandTargetOutOfRange { index, .. } if index == i)
                );
            }
        }
    }

    #[test]
    fn steps_beyond_the_claimed_length_stop_early() {
        let (mut meta, msg) = first_step();
        meta.length = 1;
        let mut c = StepChecker::new(&meta);
        c.check(&msg).unwrap();
        let mut next = msg.clone();
        next.index = 1;
        next.t += 1.0;
        assert!(matches!(
            c.check(&next),
            Err(DatasetError::LengthMismatch { meta: 1, found: 2 })
        ));
    }

    #[test]
    fn success_rule_compares_the_last_step() {
        let (mut meta, mut msg) = first_step();
        meta.length = 1;
        meta.success = true;
        msg.success = false;
        let mut c = StepChecker::new(&meta);
        c.check(&msg).unwrap();
        assert!(matches!(
            c.finish(),
            Err(DatasetError::SuccessMismatch {
                meta: true,
                last_step: false
            })
        ));
    }

    #[test]
    fn degenerate_shapes_and_empty_trajectories_are_refused() {
        let mut meta = synthetic_trajectory(Task::Grasp, 2).meta;
        meta.scene[0].shape = Shape::Sphere { radius: 0.0 };
        assert!(matches!(
            super::meta(&meta),
            Err(DatasetError::BadShape { .. })
        ));
        let mut meta = synthetic_trajectory(Task::Grasp, 2).meta;
        meta.length = 0;
        assert!(matches!(super::meta(&meta), Err(DatasetError::Empty)));
        let mut meta = synthetic_trajectory(Task::Grasp, 2).meta;
        meta.frame_names.push("world".into());
        assert!(matches!(
            super::meta(&meta),
            Err(DatasetError::BadFrameName(_))
        ));
    }
}
