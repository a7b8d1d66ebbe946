//! Tasks end to end: every scripted seed succeeds, replays bit for bit, and each success test
//! fails when the physical condition is not met (object not held, not lifted, not poured, not
//! released).

use dexfly_core::{Action, EnvId, PoseId, Task};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::{ActionReplay, EpisodeLimits, replay, restore_frames, run_episode};
use dexfly_sim::seed::record_seed;
use dexfly_sim::tasks::FailureKind;
use dexfly_sim::world::{SimConfig, SimWorld};
use rapier3d::math::Vector;

fn catalog() -> Catalog {
    Catalog::bundled().expect("bundled catalog loads")
}

/// The task's seed scenario (seed object, environment 0, pose 0) in a fresh world.
fn seed_world(cat: &Catalog, task: Task) -> SimWorld {
    let object = cat.seed_object(task).id.clone();
    let sc = dexfly_sim::tasks::scenario(cat, task, &object, EnvId(0), PoseId(0)).unwrap();
    SimWorld::new(cat, &sc, 0, SimConfig::default()).unwrap()
}

/// Every end effector held where it is, every hand open.
fn hold_open(w: &SimWorld) -> Action {
    let obs = w.observe();
    Action {
        arms: obs
            .arms
            .iter()
            .map(|a| dexfly_core::ArmAction {
                ee_target: a.ee,
                hand: [0.0; 6],
            })
            .collect(),
    }
}

/// Throws the first object up at 3 m/s under `hold`: no step of the next ten may succeed.
fn assert_thrown_up_is_no_success(w: &mut SimWorld, hold: &Action, what: &str) {
    let body = w.objects[0].body;
    w.pw.bodies[body].set_linvel(Vector::new(0.0, 0.0, 3.0), true);
    for _ in 0..10 {
        let (_, ok) = w.step(hold).unwrap();
        assert!(!ok, "{what}");
    }
}

fn run_actions(cat: &Catalog, task: Task, actions: Vec<Action>) -> bool {
    episode_of(cat, task, actions).success
}

fn episode_of(cat: &Catalog, task: Task, actions: Vec<Action>) -> dexfly_sim::episode::Episode {
    let mut w = seed_world(cat, task);
    let limits = EpisodeLimits {
        max_steps: task.max_steps(),
        stop_on_success: true,
        record_frames: false,
    };
    run_episode(&mut w, &mut ActionReplay { actions }, limits).unwrap()
}

/// The seed's actions up to the start of its subtask `cut`, then its last command held for as
/// long as the seed took in all and 3 s more.
fn cut_before(cat: &Catalog, task: Task, cut: &str) -> Vec<Action> {
    let traj = record_seed(cat, task, 0, SimConfig::default()).unwrap();
    let start = traj
        .meta
        .subtasks
        .iter()
        .find(|s| s.name == cut)
        .unwrap_or_else(|| panic!("the {task} seed has no subtask {cut}"))
        .start;
    let mut actions: Vec<Action> = traj.steps[..start as usize]
        .iter()
        .map(|s| s.action.clone())
        .collect();
    let last = actions.last().cloned().unwrap();
    actions.resize(traj.steps.len() + 60, last);
    actions
}

#[test]
fn a_failed_episode_says_why_in_the_success_tests_terms() {
    let cat = catalog();
    // A success has no reason.
    for task in Task::ALL {
        let traj = record_seed(&cat, task, 0, SimConfig::default()).unwrap();
        let ep = episode_of(
            &cat,
            task,
            traj.steps.iter().map(|s| s.action.clone()).collect(),
        );
        assert!(
            ep.success && ep.failure.is_none(),
            "{task}: {:?}",
            ep.failure
        );
    }
    // The reason in words, after checking the condition missed is `kind`.
    let reason = |task, kind: FailureKind, actions| {
        let ep = episode_of(&cat, task, actions);
        assert!(!ep.success, "{task} succeeded");
        let f = ep.failure.expect("a failure has a reason");
        assert_eq!(f.kind, kind, "{task}: {}", f.reason);
        f.reason
    };
    let lifted = |r: &str| -> f32 {
        assert!(r.ends_with("of 0.20 m while held"), "{r}");
        r.strip_prefix("object lifted ")
            .and_then(|t| t.split(' ').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{r}"))
    };
    // Grasp with the arm kept at home: never touched.
    let w = seed_world(&cat, Task::Grasp);
    let r = reason(Task::Grasp, FailureKind::NeverHeld, vec![hold_open(&w); 30]);
    assert!(
        r.starts_with("the hand never held the object (at most 0 hand link(s)"),
        "{r}"
    );
    // The seed's motion with the hand open: palm and fingers touch it (the test's "held" is
    // two links in contact), but it does not come up.
    let traj = record_seed(&cat, Task::Grasp, 0, SimConfig::default()).unwrap();
    let mut open: Vec<Action> = traj.steps.iter().map(|s| s.action.clone()).collect();
    for a in &mut open {
        a.arms[0].hand = [0.0; 6];
    }
    let r = reason(Task::Grasp, FailureKind::LiftShort, open);
    assert!(lifted(&r) < 0.05, "{r}");
    // Grasp stopped before its lift: held, short of the height.
    let r = reason(
        Task::Grasp,
        FailureKind::LiftShort,
        cut_before(&cat, Task::Grasp, "lift"),
    );
    assert!(lifted(&r) < 0.20, "{r}");
    // Pour without the tilt: the nearest ball, in cm from the bowl's centre.
    let r = reason(
        Task::Pour,
        FailureKind::BallMissed,
        cut_before(&cat, Task::Pour, "pour"),
    );
    assert!(
        r.starts_with("no ball in the bowl: the nearest came "),
        "{r}"
    );
    // Handover without the release: the giving hand kept hold.
    let r = reason(
        Task::Handover,
        FailureKind::NotReleased,
        cut_before(&cat, Task::Handover, "release"),
    );
    assert!(r.starts_with("the giving hand never let go"), "{r}");
    // Lift with nothing done: the palms never met the box.
    let w = seed_world(&cat, Task::Lift);
    let r = reason(Task::Lift, FailureKind::PalmsApart, vec![hold_open(&w); 30]);
    assert!(
        r.starts_with("the two palms never touched the box together"),
        "{r}"
    );
}

#[test]
fn every_seed_succeeds_and_replays_bit_for_bit() {
    let cat = catalog();
    for task in Task::ALL {
        let traj = record_seed(&cat, task, 0, SimConfig::default()).unwrap();
        assert!(traj.meta.success, "{task} seed failed");
        assert_eq!(traj.meta.length as usize, traj.steps.len());
        assert!(traj.steps.last().unwrap().success);
        assert!(!traj.meta.subtasks.is_empty());
        let a = replay(&cat, &traj, SimConfig::default()).unwrap();
        let b = replay(&cat, &traj, SimConfig::default()).unwrap();
        assert!(a.success, "{task} replay failed");
        assert_eq!(
            a.steps,
            traj.steps.len() as u32,
            "{task} replay took another number of steps"
        );
        assert_eq!(
            a.final_frames, b.final_frames,
            "{task} replay is not deterministic"
        );
    }
}

#[test]
fn grasp_fails_when_the_hand_stays_open() {
    let cat = catalog();
    let traj = record_seed(&cat, Task::Grasp, 0, SimConfig::default()).unwrap();
    let mut actions: Vec<Action> = traj.steps.iter().map(|s| s.action.clone()).collect();
    for a in &mut actions {
        a.arms[0].hand = [0.0; 6];
    }
    assert!(!run_actions(&cat, Task::Grasp, actions));
}

#[test]
fn an_object_thrown_or_teleported_up_is_not_a_grasp() {
    let cat = catalog();
    let mut w = seed_world(&cat, Task::Grasp);
    let hold = hold_open(&w);
    // Teleport 0.3 m up, then throw upward: the object is above the threshold but not held.
    let body = w.objects[0].body;
    let mut p = *w.pw.bodies[body].position();
    p.translation.z += 0.3;
    w.pw.bodies[body].set_position(p, true);
    let (_, ok) = w.step(&hold).unwrap();
    assert!(!ok, "teleported object counted as grasped");
    assert_thrown_up_is_no_success(&mut w, &hold, "thrown object counted as grasped");
}

#[test]
fn lift_fails_when_the_box_rises_without_both_palms() {
    let cat = catalog();
    let mut w = seed_world(&cat, Task::Lift);
    let hold = hold_open(&w);
    assert_thrown_up_is_no_success(&mut w, &hold, "a box thrown up counted as lifted");
}

#[test]
fn pour_fails_without_the_tilt_and_handover_fails_without_the_release() {
    let cat = catalog();
    for (task, cut) in [(Task::Pour, "pour"), (Task::Handover, "release")] {
        let actions = cut_before(&cat, task, cut);
        assert!(
            !run_actions(&cat, task, actions),
            "{task} succeeded without its {cut}"
        );
    }
}

#[test]
fn bad_actions_are_rejected_not_panicked_on() {
    let cat = catalog();
    let mut w = seed_world(&cat, Task::Grasp);
    assert!(w.step(&Action { arms: vec![] }).is_err());
    let mut a = dexfly_core::ArmAction {
        ee_target: w.observe().arms[0].ee,
        hand: [0.0; 6],
    };
    a.ee_target.pos[0] = f32::NAN;
    assert!(w.step(&Action { arms: vec![a] }).is_err());
}

#[test]
fn scenarios_reject_objects_of_other_tasks() {
    let cat = catalog();
    let bowl = cat.seed_bowl().id.clone();
    assert!(dexfly_sim::tasks::scenario(&cat, Task::Grasp, &bowl, EnvId(0), PoseId(0)).is_err());
    let obj = cat.seed_object(Task::Grasp).id.clone();
    assert!(dexfly_sim::tasks::scenario(&cat, Task::Grasp, &obj, EnvId(99), PoseId(0)).is_err());
    assert!(dexfly_sim::tasks::scenario(&cat, Task::Grasp, &obj, EnvId(0), PoseId(999)).is_err());
}

#[test]
fn no_step_of_a_seed_earns_more_than_the_tasks_max_step_reward() {
    // The residual's success bonus is `max_step_reward / (1 − γ)`; a bound that a real episode
    // beats would leave finishing worth less than dawdling.
    let cat = catalog();
    for task in Task::ALL {
        let traj = record_seed(&cat, task, 0, SimConfig::default()).unwrap();
        let bound = dexfly_sim::tasks::max_step_reward(task);
        let best = traj.steps.iter().map(|s| s.reward).fold(f32::MIN, f32::max);
        assert!(best > 0.0, "{task}: the seed never earns a positive reward");
        assert!(
            best <= bound,
            "{task}: a seed step earned {best}, above the bound {bound}"
        );
    }
}

/// The MJCF of each task's world (what the MuJoCo side-by-side times) has the world's hinges,
/// actuators, free bodies and a geom per collider part; every body closes; the start keyframe
/// holds the rigs' joint positions; robot links may touch objects but not each other; and
/// driving the world with a wrong number of targets is an error.
#[test]
fn mjcf_of_each_task_has_the_worlds_joints_geoms_and_contact_pairs() {
    use dexfly_sim::mjcf;
    use dexfly_sim::robot::ARM_DOF;
    let cat = catalog();
    let attr = |tag: &str, name: &str| -> u32 {
        let at = tag.find(&format!(" {name}=\"")).expect(name) + name.len() + 3;
        tag[at..tag[at..].find('"').unwrap() + at].parse().unwrap()
    };
    for task in Task::ALL {
        let mut w = seed_world(&cat, task);
        let m = mjcf::to_mjcf(&w).unwrap();
        let x = &m.xml;
        assert_eq!(m.hinges, w.rigs.len() * ARM_DOF, "{task}");
        assert_eq!(m.actuators.len(), m.hinges);
        assert_eq!(m.free_bodies, w.objects.len() + w.balls.len());
        assert_eq!(m.qpos0.len(), m.hinges + 7 * m.free_bodies);
        let q: Vec<f32> = w
            .rigs
            .iter()
            .flat_map(|r| r.joint_positions(&w.pw))
            .collect();
        assert_eq!(&m.qpos0[..m.hinges], &q[..], "{task}");
        assert_eq!(x.matches("<body ").count(), x.matches("</body>").count());
        assert_eq!(x.matches("<geom ").count(), m.geoms);
        assert_eq!(x.matches("<joint ").count(), m.hinges);
        assert_eq!(x.matches("<freejoint/>").count(), m.free_bodies);
        assert!(
            m.geoms >= w.pw.colliders.len(),
            "{task}: a geom per collider"
        );
        assert!(!x.contains("NaN") && !x.contains("inf") && !x.contains("@AFFINITY"));
        let geoms: Vec<&str> = x.lines().filter(|l| l.starts_with("<geom ")).collect();
        let robot = geoms
            .iter()
            .find(|g| g.contains("name=\"right.link2"))
            .unwrap();
        let object = geoms
            .iter()
            .find(|g| g.contains(&format!("name=\"{}.c0", w.objects[0].name)))
            .unwrap();
        let touch = |a: &str, b: &str| {
            attr(a, "contype") & attr(b, "conaffinity") != 0
                || attr(b, "contype") & attr(a, "conaffinity") != 0
        };
        assert!(touch(robot, object) && !touch(robot, robot), "{task}");
        assert!(mjcf::drive(&mut w, &[0.0; 3]).is_err());
    }
}

/// A trajectory stripped of its 3D view (as an import from LeRobot or robomimic is) gets it back
/// from simulating its actions again: the same frame names, scene and per-step poses. One whose
/// recorded states the simulation does not reproduce is left as it is.
#[test]
fn a_stripped_trajectory_gets_its_frames_back_only_when_the_states_match() {
    let cat = catalog();
    let full = record_seed(&cat, Task::Pour, 0, SimConfig::default()).unwrap();
    assert!(!full.meta.frame_names.is_empty());
    let strip = |t: &dexfly_core::Trajectory| {
        let mut t = t.clone();
        t.meta.frame_names.clear();
        t.meta.scene.clear();
        for s in &mut t.steps {
            s.frames.clear();
        }
        t
    };
    let mut t = strip(&full);
    assert!(restore_frames(&cat, &mut t, SimConfig::default()).unwrap());
    assert_eq!(t, full);
    // Already has them: nothing to do.
    assert!(!restore_frames(&cat, &mut t, SimConfig::default()).unwrap());
    // Recorded states another simulation made: refused, unchanged.
    let mut other = strip(&full);
    other.steps[3].obs.arms[0].joint_pos[0] += 1e-3;
    let before = other.clone();
    assert!(!restore_frames(&cat, &mut other, SimConfig::default()).unwrap());
    assert_eq!(other, before);
}
