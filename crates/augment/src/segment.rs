//! Segmentation: which steps of each arm form one subtask and in which frame it is replayed. A
//! demo's recorded subtasks win (seeds carry them; an uploaded seed's metadata overrides);
//! without them, segments come from signals in the recorded steps.

use dexfly_core::{ArmId, SegmentFrame, Subtask, Trajectory};

/// A hand counts as closed once its mean finger target (actuators 2..6, the four fingers; the
/// thumb's two actuators differ between grasp types) rises above this.
pub const CLOSED_ABOVE: f32 = 0.5;
/// The object counts as lifted once its centre rose this far above where it was at grasp start.
pub const LIFTED_ABOVE_M: f32 = 0.01;

/// Per-arm segments, sorted by start, covering every step `[0, len)` of every arm without
/// overlap. Recorded subtasks are used when present, else [`auto_segments`].
pub fn segments_of(traj: &Trajectory) -> Vec<Subtask> {
    if traj.meta.subtasks.is_empty() {
        auto_segments(traj)
    } else {
        normalise(traj, &traj.meta.subtasks)
    }
}

/// Sort per arm, clip to the trajectory, drop overlaps (the earlier segment wins) and fill gaps
/// with `World` segments, so every step of every arm belongs to exactly one segment. A gap is
/// replayed relative to where the arm was, which is what an unlabelled stretch of motion means.
pub fn normalise(traj: &Trajectory, subtasks: &[Subtask]) -> Vec<Subtask> {
    let len = traj.steps.len() as u32;
    let mut out = Vec::new();
    for &arm in traj.meta.robot.arms() {
        let mut mine: Vec<&Subtask> = subtasks.iter().filter(|s| s.arm == arm).collect();
        mine.sort_by_key(|s| (s.start, s.end));
        let mut t = 0;
        for s in mine {
            let (start, end) = (s.start.max(t), s.end.min(len));
            if start >= end {
                continue;
            }
            if start > t {
                out.push(world(arm, "gap", t, start));
            }
            out.push(Subtask {
                start,
                end,
                ..s.clone()
            });
            t = end;
        }
        if t < len {
            out.push(world(arm, "rest", t, len));
        }
    }
    out
}

fn world(arm: ArmId, name: &str, start: u32, end: u32) -> Subtask {
    Subtask {
        arm,
        name: name.to_string(),
        start,
        end,
        frame: SegmentFrame::World,
    }
}

fn closure(hand: &[f32; 6]) -> f32 {
    hand[2..].iter().sum::<f32>() / 4.0
}

/// Segments from the recorded signals, per arm:
/// - `approach` (`Object`) until the hand starts closing: the onset of the rise that first takes
///   the finger closure above [`CLOSED_ABOVE`];
/// - `grasp` (`Object`) until the lift starts: the object rises [`LIFTED_ABOVE_M`] above its
///   height at grasp start, traced back to where this arm's target height started rising;
/// - `lift` (`World`) until the hand starts opening again (closure back below the threshold);
/// - `release` (`World`) to the end.
///
/// An arm that never closes is one `World` segment (`idle`); an object that is never lifted leaves
/// the grasp running to the end. Target-relative motion (pour's move over the bowl) cannot be
/// told from these signals: such demos need recorded subtasks.
pub fn auto_segments(traj: &Trajectory) -> Vec<Subtask> {
    let steps = &traj.steps;
    let len = steps.len();
    let mut out = Vec::new();
    for (a, &arm) in traj.meta.robot.arms().iter().enumerate() {
        let c: Vec<f32> = steps
            .iter()
            .map(|s| s.action.arms.get(a).map_or(0.0, |x| closure(&x.hand)))
            .collect();
        let Some(cross) = c.iter().position(|&v| v > CLOSED_ABOVE) else {
            out.push(world(arm, "idle", 0, len as u32));
            continue;
        };
        // Onset: one past the last step before the crossing that was still at its resting value.
        let rest = c[..=cross].iter().copied().fold(f32::INFINITY, f32::min);
        let grasp = c[..cross]
            .iter()
            .rposition(|&v| v <= rest + 1e-3)
            .map_or(0, |i| i + 1);

        let z = |t: usize| steps[t].obs.objects.first().map_or(0.0, |o| o.pose.pos[2]);
        let target_z = |t: usize| {
            steps[t]
                .action
                .arms
                .get(a)
                .map_or(0.0, |x| x.ee_target.pos[2])
        };
        let z0 = z(grasp);
        let lift = (grasp..len)
            .find(|&t| z(t) > z0 + LIFTED_ABOVE_M)
            .map(|cross| {
                // Back to the first step of the arm's upward motion that led to the crossing.
                let mut t = cross;
                while t > grasp + 1 && target_z(t - 1) > target_z(t - 2) + 1e-5 {
                    t -= 1;
                }
                if t > grasp && target_z(t) > target_z(t - 1) + 1e-5 {
                    t
                } else {
                    cross
                }
            });

        let mut push = |name: &str, start: usize, end: usize, frame| {
            if start < end {
                out.push(Subtask {
                    arm,
                    name: name.to_string(),
                    start: start as u32,
                    end: end as u32,
                    frame,
                });
            }
        };
        push("approach", 0, grasp, SegmentFrame::Object);
        let Some(lift) = lift else {
            push("grasp", grasp, len, SegmentFrame::Object);
            continue;
        };
        push("grasp", grasp, lift, SegmentFrame::Object);
        // Release: the closure falls back below the threshold after the lift; start at the first
        // step it fell from its held value.
        let release = (lift..len).find(|&t| c[t] <= CLOSED_ABOVE).map(|cross| {
            let held = c[lift..=cross]
                .iter()
                .copied()
                .fold(f32::NEG_INFINITY, f32::max);
            c[lift..cross]
                .iter()
                .rposition(|&v| v >= held - 1e-3)
                .map_or(lift, |i| lift + i + 1)
        });
        match release {
            Some(r) => {
                push("lift", lift, r, SegmentFrame::World);
                push("release", r, len, SegmentFrame::World);
            }
            None => push("lift", lift, len, SegmentFrame::World),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seed(task: &str) -> Trajectory {
        let path = format!(
            "{}/../../assets/seeds/{task}.mcap",
            std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR")
        );
        dexfly_dataset::read_trajectory(path).expect("bundled seed")
    }

    fn boundary(segs: &[Subtask], arm: ArmId, name: &str) -> u32 {
        segs.iter()
            .find(|s| s.arm == arm && s.name == name)
            .unwrap_or_else(|| panic!("no {name} segment in {segs:?}"))
            .start
    }

    #[test]
    fn auto_segmentation_matches_the_grasp_seed_labels() {
        let traj = seed("grasp");
        let auto = auto_segments(&traj);
        let rec = &traj.meta.subtasks;
        for name in ["grasp", "lift"] {
            let (a, r) = (
                boundary(&auto, ArmId::Right, name),
                boundary(rec, ArmId::Right, name),
            );
            assert!(a.abs_diff(r) <= 3, "{name}: auto {a}, recorded {r}");
        }
        let frames: Vec<_> = auto.iter().map(|s| (s.name.as_str(), s.frame)).collect();
        assert_eq!(
            frames,
            [
                ("approach", SegmentFrame::Object),
                ("grasp", SegmentFrame::Object),
                ("lift", SegmentFrame::World)
            ]
        );
        assert_eq!(auto.last().map(|s| s.end), Some(traj.steps.len() as u32));
    }

    #[test]
    fn auto_segmentation_finds_both_arms_of_the_lift_seed() {
        let traj = seed("lift");
        let auto = auto_segments(&traj);
        for arm in [ArmId::Right, ArmId::Left] {
            for name in ["grasp", "lift"] {
                let rec_name = if name == "grasp" { "squeeze" } else { name };
                let (a, r) = (
                    boundary(&auto, arm, name),
                    boundary(&traj.meta.subtasks, arm, rec_name),
                );
                assert!(a.abs_diff(r) <= 3, "{arm} {name}: auto {a}, recorded {r}");
            }
        }
    }

    #[test]
    fn normalise_fills_gaps_and_clips() {
        let traj = seed("grasp");
        let len = traj.steps.len() as u32;
        let given = vec![
            Subtask {
                arm: ArmId::Right,
                name: "grasp".into(),
                start: 10,
                end: 20,
                frame: SegmentFrame::Object,
            },
            Subtask {
                arm: ArmId::Right,
                name: "late".into(),
                start: 15,
                end: len + 50,
                frame: SegmentFrame::Object,
            },
        ];
        let n = normalise(&traj, &given);
        let spans: Vec<_> = n
            .iter()
            .map(|s| (s.name.as_str(), s.start, s.end))
            .collect();
        assert_eq!(
            spans,
            [("gap", 0, 10), ("grasp", 10, 20), ("late", 20, len)]
        );
    }
}
