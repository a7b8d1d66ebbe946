//! Live sessions on the simulator side: an operator's rate inputs (what the keyboard sends)
//! grasp the object, absolute targets (what a script or a calibrated headset sends) run a
//! dual-arm lift, and a take replays to the same result from its stored actions.

use dexfly_core::{EnvId, PoseId, Scenario, Source, Task};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::replay;
use dexfly_sim::live::{LiveSession, hand_for_closure};
use dexfly_sim::seed::record_seed;
use dexfly_sim::world::SimConfig;
use dexfly_teleop::live::{ArmInput, InputSource};

fn scenario(cat: &Catalog, task: Task) -> Scenario {
    let object = cat.seed_object(task).id.clone();
    dexfly_sim::tasks::scenario(cat, task, &object, EnvId(0), PoseId(0)).unwrap()
}

fn rate(vel: [f32; 3], closure: f32) -> Vec<ArmInput> {
    vec![ArmInput::Rate {
        vel,
        ang: [0.0; 3],
        closure,
    }]
}

/// The keyboard plan the browser test also plays (0.1 m/s, 5 mm a step): forward 35 mm, down
/// 155 mm, close over 20 steps, up 250 mm.
pub fn keyboard_grasp_plan() -> Vec<(u32, [f32; 3], bool)> {
    vec![
        (7, [0.1, 0.0, 0.0], false),
        (31, [0.0, 0.0, -0.1], false),
        (20, [0.0, 0.0, 0.0], true),
        (60, [0.0, 0.0, 0.1], true),
    ]
}

#[test]
fn rate_inputs_grasp_and_the_take_replays() {
    let cat = Catalog::bundled().unwrap();
    let sc = scenario(&cat, Task::Grasp);
    let mut s = LiveSession::new(cat.clone(), sc, 0, SimConfig::default()).unwrap();
    // Practice moves are dropped by `record`.
    s.set_input(1, InputSource::Keyboard, rate([0.0, 0.1, 0.0], 0.0))
        .unwrap();
    for _ in 0..5 {
        s.step().unwrap();
    }
    s.record().unwrap();
    assert_eq!(s.state().step, 0);
    let mut seq = 1;
    let mut closure = 0.0f32;
    s.marker("approach", None);
    'plan: for (steps, vel, close) in keyboard_grasp_plan() {
        if close {
            s.marker(if vel[2] > 0.0 { "lift" } else { "grasp" }, None);
        }
        for _ in 0..steps {
            if close {
                closure = (closure + 0.05).min(1.0);
            }
            seq += 1;
            s.set_input(seq, InputSource::Keyboard, rate(vel, closure))
                .unwrap();
            if !s.step().unwrap() {
                break 'plan;
            }
        }
    }
    let st = s.state();
    assert!(st.success, "the keyboard plan did not grasp: {st:?}");
    assert!(st.held, "a solved take holds");
    assert!(!s.step().unwrap(), "held: no more steps");
    let n = s.recorded_steps();
    let (traj, inputs) = s.finish("test".into()).unwrap();
    assert_eq!(traj.meta.source, Source::Teleop);
    assert_eq!(traj.steps.len() as u32, n);
    assert_eq!(inputs.len(), traj.steps.len());
    assert_eq!(inputs[0].1["source"], "keyboard");
    let names: Vec<_> = traj.meta.subtasks.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["approach", "grasp", "lift"]);
    assert_eq!(
        traj.steps[n as usize - 1].action.arms[0].hand,
        hand_for_closure(1.0)
    );
    let r = replay(&cat, &traj, SimConfig::default()).unwrap();
    assert!(r.success, "the stored take must replay to success");
    assert_eq!(r.steps, n, "the replay solves it at the same step");
}

#[test]
fn targets_drive_both_arms_and_bad_inputs_are_refused() {
    let cat = Catalog::bundled().unwrap();
    let sc = scenario(&cat, Task::Lift);
    let seed = record_seed(&cat, Task::Lift, 0, SimConfig::default()).unwrap();
    let mut s = LiveSession::new(cat.clone(), sc, 0, SimConfig::default()).unwrap();
    assert_eq!(s.arms().len(), 2);
    assert!(
        s.set_input(1, InputSource::Script, rate([0.0; 3], 0.0))
            .is_err(),
        "one arm's input for two arms"
    );
    s.record().unwrap();
    for (k, step) in seed.steps.iter().enumerate() {
        let arms = step
            .action
            .arms
            .iter()
            .map(|a| ArmInput::Target {
                pos: a.ee_target.pos,
                quat: a.ee_target.quat,
                hand: a.hand,
            })
            .collect();
        s.set_input(k as u64 + 1, InputSource::Script, arms)
            .unwrap();
        s.step().unwrap();
    }
    assert!(
        s.state().success,
        "the scripted lift sent as targets succeeds"
    );
    assert_eq!(s.state().ack, seed.steps.len() as u64);
    let (traj, _) = s.finish("test".into()).unwrap();
    assert!(
        traj.meta.subtasks.is_empty(),
        "no markers: left to A_EP's segmentation"
    );
    assert!(replay(&cat, &traj, SimConfig::default()).unwrap().success);
    // A target far out of reach is pulled back inside the arm's span.
    let mut s = LiveSession::new(cat, scenario_grasp(), 0, SimConfig::default()).unwrap();
    s.set_input(
        1,
        InputSource::Script,
        vec![ArmInput::Target {
            pos: [5.0, 0.0, 0.9],
            quat: [1.0, 0.0, 0.0, 0.0],
            hand: [0.0; 6],
        }],
    )
    .unwrap();
    s.step().unwrap();
    assert!(s.state().targets[0][0] < 1.5, "{:?}", s.state().targets[0]);
    assert!(
        s.finish("x".into()).is_none(),
        "nothing recorded, nothing to store"
    );
}

fn scenario_grasp() -> Scenario {
    scenario(&Catalog::bundled().unwrap(), Task::Grasp)
}

/// A hand-tracking sample as the page sends it (`ArmInput::Hand`).
fn hand_input(h: &dexfly_teleop::recording::HandPose) -> ArmInput {
    let t = h.wrist.translation.vector;
    let q = h.wrist.rotation.coords; // x, y, z, w
    ArmInput::Hand {
        wrist: [t.x, t.y, t.z, q.x, q.y, q.z, q.w],
        joints: h.joints.iter().map(|p| [p.x, p.y, p.z]).collect(),
    }
}

#[test]
fn webxr_hand_samples_are_retargeted_live_and_grasp() {
    let cat = Catalog::bundled().unwrap();
    for task in [Task::Grasp, Task::Lift] {
        let sc = scenario(&cat, task);
        let rec = dexfly_sim::teleop::scripted_recording(&cat, &sc, 0, SimConfig::default(), 60.0)
            .unwrap();
        let mut s = LiveSession::new(cat.clone(), sc, 0, SimConfig::default()).unwrap();
        s.record().unwrap();
        let arms = s.arms().to_vec();
        let t0 = rec.start_s();
        for k in 0..task.max_steps() {
            let t = t0 + f64::from(k) / 20.0;
            if t > t0 + rec.duration_s() {
                break;
            }
            let inputs = arms
                .iter()
                .map(|a| hand_input(&rec.hand_at(*a, t).expect("both hands tracked")))
                .collect();
            s.set_input(u64::from(k) + 1, InputSource::Webxr, inputs)
                .unwrap();
            if !s.step().unwrap() {
                break;
            }
        }
        assert!(
            s.state().success,
            "{task}: the streamed hands solve it: {:?}",
            s.state()
        );
        let (traj, inputs) = s.finish("test".into()).unwrap();
        assert_eq!(inputs[0].1["source"], "webxr");
        assert_eq!(inputs[0].1["arms"][0]["mode"], "hand");
        assert!(replay(&cat, &traj, SimConfig::default()).unwrap().success);
    }
}
