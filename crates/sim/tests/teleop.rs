//! Teleoperated seeds: the hand kinematics retargeting uses is the rig's, and synthetic
//! hand-tracking recordings of the scripted seeds become seeds that succeed.

use dexfly_core::hand::{FINGER_LEN, THUMB_LEN, fingertips, joint_targets};
use dexfly_core::layout::ARM_JOINTS;
use dexfly_core::{EnvId, PoseId, Scenario, Source, Task};
use dexfly_sim::Error;
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::replay;
use dexfly_sim::robot::ARM_DOF;
use dexfly_sim::seed::record_seed;
use dexfly_sim::teleop::{config_hash, scripted_recording, seed_from_recording};
use dexfly_sim::world::{SimConfig, SimWorld, from_rpose};
use dexfly_teleop::{Recording, RecordingError, RetargetConfig};
use nalgebra::{Isometry3, Point3, Translation3};

fn scenario(cat: &Catalog, task: Task) -> Scenario {
    let object = cat.seed_object(task).id.clone();
    dexfly_sim::tasks::scenario(cat, task, &object, EnvId(0), PoseId(0)).unwrap()
}

#[test]
fn fingertip_kinematics_are_the_rigs() {
    let cat = Catalog::bundled().unwrap();
    let mut world =
        SimWorld::new(&cat, &scenario(&cat, Task::Grasp), 0, SimConfig::default()).unwrap();
    for cmd in [
        [0.0; 6],
        [1.0; 6],
        [0.3, 0.6, 0.2, 0.5, 0.8, 1.0],
        [0.9, 0.1, 1.0, 0.0, 0.4, 0.7],
    ] {
        let rig = &mut world.rigs[0];
        let mut q = [0.0; ARM_DOF];
        q[..ARM_JOINTS].copy_from_slice(&rig.joint_positions(&world.pw)[..ARM_JOINTS]);
        q[ARM_JOINTS..].copy_from_slice(&joint_targets(&cmd));
        rig.set_configuration(&mut world.pw, &q);
        let palm = from_rpose(&rig.palm_pose(&world.pw)).to_isometry();
        let links = rig.link_poses(&world.pw);
        // Distal links: thumb (hand joint 3), then each finger's (5, 7, 9, 11).
        let ends = [
            (3, [0.0, 0.0, THUMB_LEN[2]]),
            (5, [FINGER_LEN[1], 0.0, 0.0]),
            (7, [FINGER_LEN[1], 0.0, 0.0]),
            (9, [FINGER_LEN[1], 0.0, 0.0]),
            (11, [FINGER_LEN[1], 0.0, 0.0]),
        ];
        let fk = fingertips(&cmd);
        for (tip, (k, seg)) in ends.iter().enumerate() {
            let body = from_rpose(&links[ARM_JOINTS + k]).to_isometry();
            let sim = body * Point3::from(*seg);
            let want = palm * Point3::from(fk[tip]);
            assert!(
                (sim - want).norm() < 1e-4,
                "tip {tip} at {cmd:?}: rig {sim:?}, kinematics {want:?}"
            );
        }
    }
}

/// A recording of the scripted seed at a headset's 60 Hz, through its JSON form.
fn recorded(cat: &Catalog, task: Task) -> Recording {
    let rec = scripted_recording(cat, &scenario(cat, task), 0, SimConfig::default(), 60.0).unwrap();
    Recording::from_json(rec.to_json().as_bytes()).unwrap()
}

fn teleop_seed(
    cat: &Catalog,
    task: Task,
    rec: &Recording,
) -> dexfly_sim::Result<dexfly_sim::teleop::TeleopSeed> {
    let cfg = RetargetConfig::default();
    seed_from_recording(
        cat,
        &scenario(cat, task),
        rec,
        &cfg,
        0,
        SimConfig::default(),
        config_hash("ab".repeat(32).as_str(), &cfg),
    )
}

#[test]
fn a_recorded_hand_becomes_a_grasp_seed_that_succeeds_and_replays() {
    let cat = Catalog::bundled().unwrap();
    let rec = recorded(&cat, Task::Grasp);
    let out = teleop_seed(&cat, Task::Grasp, &rec).unwrap();
    let traj = &out.trajectory;
    assert!(
        traj.meta.success,
        "the retargeted grasp failed ({} steps)",
        traj.steps.len()
    );
    assert_eq!(traj.meta.source, Source::Teleop);
    assert!(traj.meta.config_hash.contains("recording=abababab"));
    let names: Vec<_> = traj.meta.subtasks.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["approach", "grasp", "lift"]);
    // The palm follows the script's path; the hand closes as the script's does, not exactly.
    let script = record_seed(&cat, Task::Grasp, 0, SimConfig::default()).unwrap();
    for (a, b) in traj.steps.iter().zip(&script.steps).step_by(10) {
        let (x, y) = (&a.action.arms[0], &b.action.arms[0]);
        let (dt, da) = x.ee_target.distance(&y.ee_target);
        assert!(
            dt < 0.01 && da < 0.02,
            "palm {dt} m / {da} rad off the script"
        );
        for h in 2..6 {
            assert!(
                (x.hand[h] - y.hand[h]).abs() < 0.3,
                "{:?} vs {:?}",
                x.hand,
                y.hand
            );
        }
    }
    assert!(out.stats.mean_residual_m < 0.02, "{:?}", out.stats);
    let r = replay(&cat, traj, SimConfig::default()).unwrap();
    assert!(r.success && r.steps == traj.steps.len() as u32, "{r:?}");
}

#[test]
fn every_tasks_recording_becomes_a_seed_that_succeeds() {
    let cat = Catalog::bundled().unwrap();
    for task in [Task::Pour, Task::Lift, Task::Handover] {
        let rec = recorded(&cat, task);
        let out = teleop_seed(&cat, task, &rec).unwrap();
        let traj = &out.trajectory;
        assert!(traj.meta.success, "{task}: {:?}", out.stats);
        assert_eq!(traj.steps[0].action.arms.len(), task.robot().arms().len());
        // Pour and handover need the operator's markers (A_EP cannot find a move to the bowl or
        // a hand-over from signals): the recording's are kept.
        assert!(!traj.meta.subtasks.is_empty(), "{task}");
    }
}

#[test]
fn recordings_the_robot_cannot_follow_are_refused() {
    let cat = Catalog::bundled().unwrap();
    // Stated to be 2 m to the side of the world: beyond the arm.
    let mut far = recorded(&cat, Task::Grasp);
    far.origin = Some(Isometry3::from_parts(
        Translation3::new(0.0, 2.0, -1.0),
        nalgebra::UnitQuaternion::identity(),
    ));
    match teleop_seed(&cat, Task::Grasp, &far) {
        Err(e @ Error::OutOfReach { .. }) => {
            assert!(
                e.to_string().contains("right palm target at t = 0.00 s"),
                "{e}"
            )
        }
        other => panic!("expected out of reach, got {:?}", other.map(|s| s.stats)),
    }
    // Lift needs both hands.
    let mut one = recorded(&cat, Task::Lift);
    for f in &mut one.frames {
        f.left = None;
    }
    match teleop_seed(&cat, Task::Lift, &one) {
        Err(Error::Recording(e @ RecordingError::MissingHand(..))) => {
            assert!(e.to_string().contains("left hand is never tracked"), "{e}")
        }
        other => panic!("expected a missing hand, got {:?}", other.map(|s| s.stats)),
    }
}
