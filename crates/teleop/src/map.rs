//! From a recording to robot commands at the control rate: each control step samples the
//! recording (interpolating between frames), puts each wrist into the simulator's world (the
//! recording's axes, then its `origin` or the anchoring on the robot's start palm), maps it to
//! a palm target ([`crate::webxr::wrist_to_palm`]) and retargets the fingers.

use dexfly_core::{Action, ArmAction, ArmId, Pose, SegmentFrame, Subtask};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

use crate::recording::{Convention, HandPose, Recording};
use crate::retarget::{RetargetConfig, Retargeter, Solve};
use crate::webxr::{webxr_to_world, wrist_to_palm};

/// What the retargeting made of a recording.
#[derive(Debug, Clone)]
pub struct Retargeted {
    /// One per control step, arms in the order asked for.
    pub actions: Vec<Action>,
    /// The operator's markers as subtasks (steps), per arm; empty when the recording has none.
    pub subtasks: Vec<Subtask>,
    pub stats: RetargetStats,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RetargetStats {
    pub frames: usize,
    pub duration_s: f64,
    pub steps: usize,
    pub solves: usize,
    /// Mean and worst weighted RMS vector residual (m).
    pub mean_residual_m: f32,
    pub max_residual_m: f32,
    /// Mean Levenberg–Marquardt iterations per solve.
    pub mean_iterations: f32,
}

/// The frame in which a subtask named `name` is replayed when A_EP edits it: approaching and
/// grasping move with the object, moving to the bowl with the target, the rest relative to
/// where the arm was.
pub fn frame_of(name: &str) -> SegmentFrame {
    match name {
        "approach" | "grasp" | "squeeze" | "receive" | "hold" => SegmentFrame::Object,
        "move" => SegmentFrame::Target,
        _ => SegmentFrame::World,
    }
}

/// Subtasks from an operator's markers `(arm, name, step)` (in time order): each runs from its
/// marker to that arm's next one (the last to `steps`), in [`frame_of`] its name; empty ones
/// are dropped. The recording's markers and a live session's both go through here.
pub fn subtasks_from_marks(
    arms: &[ArmId],
    marks: &[(ArmId, String, u32)],
    steps: u32,
) -> Vec<Subtask> {
    let mut subtasks = Vec::new();
    for arm in arms {
        let mine: Vec<_> = marks.iter().filter(|m| m.0 == *arm).collect();
        for (i, (_, name, start)) in mine.iter().enumerate() {
            let end = mine.get(i + 1).map_or(steps, |n| n.2).min(steps);
            if end > *start {
                subtasks.push(Subtask {
                    arm: *arm,
                    name: name.clone(),
                    start: *start,
                    end,
                    frame: frame_of(name),
                });
            }
        }
    }
    subtasks
}

fn axes(c: Convention) -> UnitQuaternion<f32> {
    match c {
        Convention::Webxr => UnitQuaternion::from_rotation_matrix(&webxr_to_world()),
        Convention::ZUp => UnitQuaternion::identity(),
    }
}

/// Hands → palm targets and hand commands, one instant at a time: what [`retarget`] does for
/// each control step of a recording and a live session for each WebXR sample. Each wrist is put
/// into the world (the convention's axes, then `origin`, or else the anchoring: the first
/// instant's palms, their mean for two hands, land on the start palms' mean), mapped to a palm
/// target, and the fingers are retargeted by one warm-started [`Retargeter`] per arm.
#[derive(Debug, Clone)]
pub struct HandStream {
    axes: UnitQuaternion<f32>,
    origin: Option<Isometry3<f32>>,
    starts: Vec<(ArmId, Isometry3<f32>)>,
    cfg: RetargetConfig,
    solvers: Vec<Retargeter>,
    /// The anchoring shift, fixed at the first instant a hand is seen (zero with an origin).
    shift: Option<Vector3<f32>>,
}

impl HandStream {
    pub fn new(
        starts: &[(ArmId, Isometry3<f32>)],
        convention: Convention,
        origin: Option<Isometry3<f32>>,
        cfg: &RetargetConfig,
    ) -> HandStream {
        HandStream {
            axes: axes(convention),
            origin,
            starts: starts.to_vec(),
            cfg: *cfg,
            solvers: starts
                .iter()
                .map(|(arm, _)| Retargeter::new(*cfg, *arm))
                .collect(),
            shift: origin.map(|_| Vector3::zeros()),
        }
    }

    /// Anchor again at the next instant and forget the solvers' history (a new episode).
    pub fn restart(&mut self) {
        self.solvers = self
            .starts
            .iter()
            .map(|(arm, _)| Retargeter::new(self.cfg, *arm))
            .collect();
        self.shift = self.origin.map(|_| Vector3::zeros());
    }

    fn to_world(&self, w: &Isometry3<f32>) -> Isometry3<f32> {
        let w = Isometry3::from_parts(
            Translation3::from(self.axes * w.translation.vector),
            self.axes * w.rotation,
        );
        self.origin.map_or(w, |o| o * w)
    }

    /// One instant: `hands` per arm in `starts` order (`None`: not tracked). Returns per arm
    /// the palm target and the fingers' solve, or `None` where the hand is not tracked.
    pub fn step(&mut self, hands: &[Option<HandPose>]) -> Vec<Option<(Isometry3<f32>, Solve)>> {
        let wp = wrist_to_palm();
        if self.shift.is_none() && hands.iter().any(Option::is_some) {
            let mut have = Vector3::zeros();
            let mut want = Vector3::zeros();
            let mut n = 0.0;
            for ((_, start), h) in self.starts.iter().zip(hands) {
                if let Some(h) = h {
                    have += (self.to_world(&h.wrist) * wp).translation.vector;
                    want += start.translation.vector;
                    n += 1.0;
                }
            }
            self.shift = Some((want - have) / n);
        }
        let shift = self.shift.unwrap_or_else(Vector3::zeros);
        let mut out = Vec::with_capacity(self.starts.len());
        for (k, h) in hands.iter().enumerate().take(self.starts.len()) {
            out.push(h.as_ref().map(|h| {
                let mut palm = self.to_world(&h.wrist) * wp;
                palm.translation.vector += shift;
                (palm, self.solvers[k].solve(h))
            }));
        }
        out
    }
}

/// Retarget `rec` for the arms in `starts` (each with its palm's pose in the world at the
/// episode's start), sampled at `control_hz` from the recording's first frame to its last.
/// Call [`Recording::require_hands`] first; an arm whose hand is never tracked keeps its start.
pub fn retarget(
    rec: &Recording,
    starts: &[(ArmId, Isometry3<f32>)],
    control_hz: f32,
    cfg: &RetargetConfig,
) -> Retargeted {
    let t0 = rec.start_s();
    let duration = rec.duration_s();
    let steps = (duration * f64::from(control_hz)).floor() as usize + 1;
    let mut stream = HandStream::new(starts, rec.convention, rec.origin, cfg);
    let mut actions = Vec::with_capacity(steps);
    let (mut sum_r, mut max_r, mut sum_it, mut solves) = (0.0f32, 0.0f32, 0u64, 0usize);
    for k in 0..steps {
        let t = t0 + k as f64 / f64::from(control_hz);
        let hands: Vec<Option<HandPose>> =
            starts.iter().map(|(arm, _)| rec.hand_at(*arm, t)).collect();
        let mapped = stream.step(&hands);
        let mut arms = Vec::with_capacity(starts.len());
        for ((_, start), m) in starts.iter().zip(mapped) {
            let Some((palm, s)) = m else {
                arms.push(ArmAction {
                    ee_target: Pose::from_isometry(start).normalized(),
                    hand: [0.0; 6],
                });
                continue;
            };
            sum_r += s.residual_m;
            max_r = max_r.max(s.residual_m);
            sum_it += u64::from(s.iterations);
            solves += 1;
            arms.push(ArmAction {
                ee_target: Pose::from_isometry(&palm).normalized(),
                hand: s.command,
            });
        }
        actions.push(Action { arms });
    }
    let step_of =
        |t: f64| (((t - t0) * f64::from(control_hz)).round().max(0.0) as u32).min(steps as u32);
    let marks: Vec<_> = rec
        .markers
        .iter()
        .map(|m| (m.arm, m.name.clone(), step_of(m.t)))
        .collect();
    let arms: Vec<ArmId> = starts.iter().map(|(a, _)| *a).collect();
    let subtasks = subtasks_from_marks(&arms, &marks, steps as u32);
    let n = solves.max(1) as f32;
    Retargeted {
        actions,
        subtasks,
        stats: RetargetStats {
            frames: rec.frames.len(),
            duration_s: duration,
            steps,
            solves,
            mean_residual_m: sum_r / n,
            max_residual_m: max_r,
            mean_iterations: sum_it as f32 / n,
        },
    }
}
