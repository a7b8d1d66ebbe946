//! A_EP integration tests: the segment transform's geometric properties on the bundled seeds
//! (no simulation), and small real runs: determinism across thread counts, the identity edit
//! succeeding, the output directory, and bad input.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use dexfly_augment::transform::edit_actions;
use dexfly_augment::{
    ActionNoise, AttemptRecord, AugmentConfig, AugmentOverrides as Overrides, AugmentReport,
    Augmentor, Error, Factors, Manifest, PoseJitter, SourceDemo, SourceSelection,
};
use dexfly_core::{Action, EnvId, ObjectId, Pose, PoseId, Scenario, SegmentFrame, Source, Task};
use dexfly_sim::catalog::Catalog;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

fn seed_path(task: Task) -> PathBuf {
    Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"))
        .join("../../assets/seeds")
        .join(format!("{task}.mcap"))
}

fn source(task: Task) -> &'static SourceDemo {
    static SOURCES: OnceLock<Vec<SourceDemo>> = OnceLock::new();
    let all = SOURCES.get_or_init(|| {
        Task::ALL
            .iter()
            .map(|&t| SourceDemo::from_file(seed_path(t)).expect("bundled seed"))
            .collect()
    });
    &all[Task::ALL.iter().position(|&t| t == task).unwrap_or(0)]
}

fn catalog() -> &'static Catalog {
    static CAT: OnceLock<Catalog> = OnceLock::new();
    CAT.get_or_init(|| Catalog::bundled().expect("bundled catalog"))
}

fn moved(sc: &Scenario, by: Isometry3<f32>) -> Scenario {
    let mut s = sc.clone();
    let iso = s.object_pose.to_isometry();
    s.object_pose = Pose::from_isometry(&(by * iso));
    s
}

/// A rotation about world z through `centre`.
fn yaw_about(centre: Vector3<f32>, yaw: f32) -> Isometry3<f32> {
    Translation3::from(centre)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * Translation3::from(-centre)
}

/// (arm index, step) pairs that are outside the blend window of the arm's first segment, i.e.
/// where a rigid move of the object must move the targets rigidly too.
fn rigid_steps(src: &SourceDemo, blend: u32) -> Vec<(usize, usize)> {
    let arms = src.trajectory.meta.robot.arms();
    let mut out = Vec::new();
    for (a, &arm) in arms.iter().enumerate() {
        let segs: Vec<_> = src.segments.iter().filter(|s| s.arm == arm).collect();
        // Arms whose first segment is world-relative (handover's waiting receiver) start from
        // their unchanged start pose: only object-relative arms move rigidly.
        if segs.first().map(|s| s.frame) != Some(SegmentFrame::Object) {
            continue;
        }
        for (k, s) in segs.iter().enumerate() {
            if s.frame == SegmentFrame::Target {
                // Pour's bowl does not move with the cup.
                break;
            }
            let from = if k == 0 { s.start + blend } else { s.start };
            out.extend((from..s.end).map(|t| (a, t as usize)));
        }
    }
    out
}

fn source_actions(src: &SourceDemo) -> Vec<Action> {
    src.trajectory
        .steps
        .iter()
        .map(|s| s.action.clone())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn identity_edit_reproduces_the_source(task_i in 0usize..4, blend in 0u32..20) {
        let src = source(Task::ALL[task_i]);
        let edited = edit_actions(src, src.scenario(), &src.start_palms(), blend).unwrap();
        // Bit for bit: equal frames take the copy path.
        prop_assert_eq!(edited, source_actions(src));
    }

    #[test]
    fn nearly_identity_edit_stays_within_float_eps(task_i in 0usize..4, eps in -1e-6f32..1e-6) {
        let src = source(Task::ALL[task_i]);
        let by = Isometry3::translation(eps, 0.0, 0.0);
        let edited = edit_actions(src, &moved(src.scenario(), by), &src.start_palms(), 10).unwrap();
        for (e, s) in edited.iter().zip(source_actions(src)) {
            for (ea, sa) in e.arms.iter().zip(&s.arms) {
                let (dt, da) = ea.ee_target.distance(&sa.ee_target);
                prop_assert!(dt < 1e-5 && da < 1e-3, "{dt} {da}");
            }
        }
    }

    #[test]
    fn translating_the_object_translates_object_segment_targets(
        task_i in 0usize..4,
        dx in -0.15f32..0.15, dy in -0.15f32..0.15, dz in -0.05f32..0.05,
        blend in 0u32..15,
    ) {
        let src = source(Task::ALL[task_i]);
        let d = Vector3::new(dx, dy, dz);
        let new = moved(src.scenario(), Isometry3::translation(dx, dy, dz));
        let edited = edit_actions(src, &new, &src.start_palms(), blend).unwrap();
        let orig = source_actions(src);
        for (a, t) in rigid_steps(src, blend) {
            let (e, s) = (&edited[t].arms[a], &orig[t].arms[a]);
            let moved_pos = s.ee_target.position() + d;
            prop_assert!((e.ee_target.position() - moved_pos).norm() < 1e-5, "step {t} arm {a}");
            prop_assert!(e.ee_target.distance(&s.ee_target).1 < 1e-3);
        }
        for (e, s) in edited.iter().zip(&orig) {
            for (ea, sa) in e.arms.iter().zip(&s.arms) {
                prop_assert_eq!(ea.hand, sa.hand);
            }
        }
        prop_assert_eq!(edited.len(), orig.len());
    }

    #[test]
    fn turning_the_object_turns_targets_about_it(
        task_i in 0usize..4, yaw in -0.6f32..0.6, blend in 0u32..15,
    ) {
        let src = source(Task::ALL[task_i]);
        let c = src.scenario().object_pose.position();
        let rot = yaw_about(c, yaw);
        let new = moved(src.scenario(), rot);
        let edited = edit_actions(src, &new, &src.start_palms(), blend).unwrap();
        let orig = source_actions(src);
        for (a, t) in rigid_steps(src, blend) {
            let expect = Pose::from_isometry(&(rot * orig[t].arms[a].ee_target.to_isometry()));
            let (dt, da) = edited[t].arms[a].ee_target.distance(&expect);
            prop_assert!(dt < 1e-5 && da < 2e-3, "step {t} arm {a}: {dt} m {da} rad");
        }
    }
}

#[test]
fn blending_starts_from_the_new_start_pose_and_reaches_the_transformed_segment() {
    let src = source(Task::Grasp);
    let by = Isometry3::translation(0.1, -0.05, 0.0);
    let new = moved(src.scenario(), by);
    let k = 10;
    let edited = edit_actions(src, &new, &src.start_palms(), k).unwrap();
    let orig = source_actions(src);
    let start = src.start_palms()[0].position();
    // First step: still near the (unchanged) start palm, not jumped 11 cm.
    let first = edited[0].arms[0].ee_target.position();
    assert!((first - start).norm() < 0.03, "{}", (first - start).norm());
    // Step by step the arm never jumps.
    for w in edited.windows(2).take(k as usize + 1) {
        let (a, b) = (w[0].arms[0].ee_target, w[1].arms[0].ee_target);
        assert!(a.distance(&b).0 < 0.03);
    }
    let at_k = edited[k as usize - 1].arms[0].ee_target;
    let expect = Pose::from_isometry(&(by * orig[k as usize - 1].arms[0].ee_target.to_isometry()));
    assert!(at_k.distance(&expect).0 < 1e-5);
}

fn tiny_config(threads: usize) -> AugmentConfig {
    AugmentConfig {
        seed: 11,
        scenarios: 2,
        factors: Factors {
            objects: Vec::new(),
            envs: vec![EnvId(0), EnvId(3)],
            poses: vec![PoseId(1), PoseId(5)],
        },
        max_tries: 2,
        successes_per_scenario: 2,
        threads,
        ..AugmentConfig::smoke()
    }
}

fn without_timing(mut r: AugmentReport) -> AugmentReport {
    r.wall_s = 0.0;
    r.seconds_per_success = r.seconds_per_success.map(|_| 0.0);
    r
}

fn without_wall(a: &[AttemptRecord]) -> Vec<AttemptRecord> {
    a.iter()
        .map(|r| AttemptRecord {
            wall_s: 0.0,
            ..r.clone()
        })
        .collect()
}

#[test]
fn tiny_runs_are_identical_on_one_and_two_threads_and_write_a_valid_dataset() {
    let cat = catalog();
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let dir = tempfile::tempdir().unwrap();
        let aug = Augmentor::new(
            cat,
            Task::Grasp,
            vec![source(Task::Grasp).clone()],
            tiny_config(threads),
        )
        .unwrap();
        let out = aug.run_detailed(dir.path(), &|_| {}).unwrap();
        runs.push((dir, out));
    }
    let (a, b) = (&runs[0].1, &runs[1].1);
    assert_eq!(
        without_timing(a.report.clone()),
        without_timing(b.report.clone())
    );
    assert_eq!(without_wall(&a.attempts), without_wall(&b.attempts));
    assert_eq!(a.files, b.files);

    // A failed attempt says why; a success does not.
    for att in &a.attempts {
        assert_eq!(att.failure.is_some(), !att.success, "{att:?}");
    }
    let r = &a.report;
    assert_eq!(r.scenarios, 2);
    assert!(r.attempts >= 2 && r.attempts <= 4, "{r:?}");
    assert!(r.successes >= 1, "{r:?}");
    assert_eq!(r.trajectories, r.successes);
    assert_eq!(r.scenarios_ok + r.scenarios_failed, 2);

    // The directory: only kept trajectories, every attempt logged, a manifest that matches.
    let dir = runs[0].0.path();
    let lines = std::fs::read_to_string(dir.join("attempts.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), r.attempts);
    let manifest: Manifest =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest.files.len(), r.trajectories);
    assert!(!dir.join(".staging").exists());
    let listed = std::fs::read_dir(dir.join("trajectories")).unwrap().count();
    assert_eq!(listed, r.trajectories);
    let src = source(Task::Grasp);
    for f in &manifest.files {
        let path = dir.join(&f.path);
        dexfly_dataset::verify_file(&path, &f.sha256).unwrap();
        let t = dexfly_dataset::read_trajectory(&path).unwrap();
        assert_eq!(t.meta.source, Source::Augmented);
        assert_eq!(t.meta.parent.as_deref(), Some(src.id.as_str()));
        assert_eq!(t.meta.config_hash, manifest.config_hash);
        assert_eq!(t.meta.sim_seed, f.sim_seed);
        assert!(t.meta.success);
        assert_eq!(f.id.len(), 16);
        assert!(t.meta.subtasks.iter().all(|s| s.end <= t.meta.length));
    }
    // A finished directory is not overwritten.
    let again = Augmentor::new(cat, Task::Grasp, vec![src.clone()], tiny_config(1)).unwrap();
    assert!(matches!(
        again.run(dir, &|_| {}),
        Err(Error::OutputExists(_))
    ));
}

/// A tiny run whose attempts 10 cm of action noise wrecks.
fn wrecked_config() -> AugmentConfig {
    AugmentConfig {
        noise: ActionNoise {
            pos_sigma_m: 0.10,
            rot_sigma_rad: 0.5,
        },
        max_tries: 2,
        successes_per_scenario: 1,
        ..tiny_config(1)
    }
}

/// Attempts wrecked by 10 cm of action noise fail, each with the success test's reason in
/// `attempts.jsonl` ("object lifted 0.03 m of 0.20 m while held", "the hand never held …").
#[test]
fn failed_attempts_record_the_success_tests_reason() {
    let cat = catalog();
    let dir = tempfile::tempdir().unwrap();
    let cfg = wrecked_config();
    let aug = Augmentor::new(cat, Task::Grasp, vec![source(Task::Grasp).clone()], cfg).unwrap();
    let out = aug.run_detailed(dir.path(), &|_| {}).unwrap();
    let failed: Vec<&AttemptRecord> = out.attempts.iter().filter(|a| !a.success).collect();
    assert!(
        !failed.is_empty(),
        "10 cm of noise should break a grasp: {:?}",
        out.attempts
    );
    let lines = std::fs::read_to_string(dir.path().join("attempts.jsonl")).unwrap();
    for (a, line) in out.attempts.iter().zip(lines.lines()) {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(v["failure"].as_str(), a.failure.as_deref(), "{line}");
        if let Some(f) = &a.failure {
            assert!(
                f.starts_with("object lifted ")
                    || f.starts_with("the hand never held")
                    || f.starts_with("passed at step "),
                "{f}"
            );
            assert!(a.failure_kind.is_some(), "{line}");
        }
    }
}

/// A failed attempt simulated again from its record alone (the run's manifest and `.sources/`)
/// is the same episode: reason, kind and steps equal the record's, and the trajectory equals the
/// one `keep_failed` wrote during the run. The kept file does not change the config hash or the
/// successes' files.
#[test]
fn a_failed_attempt_replays_from_its_record_as_the_run_simulated_it() {
    let cat = catalog();
    let cfg = wrecked_config();
    let run = |keep_failed| {
        let dir = tempfile::tempdir().unwrap();
        let cfg = AugmentConfig {
            keep_failed,
            ..cfg.clone()
        };
        let aug = Augmentor::new(cat, Task::Grasp, vec![source(Task::Grasp).clone()], cfg).unwrap();
        let out = aug.run_detailed(dir.path(), &|_| {}).unwrap();
        (dir, out)
    };
    let (plain_dir, plain) = run(false);
    let (kept_dir, kept) = run(true);
    assert_eq!(plain.report.config_hash, kept.report.config_hash);
    assert_eq!(plain.files, kept.files, "keep_failed changed the successes");
    let failed: Vec<&AttemptRecord> = plain.attempts.iter().filter(|a| !a.success).collect();
    assert!(!failed.is_empty(), "{:?}", plain.attempts);
    for (a, k) in plain.attempts.iter().zip(&kept.attempts) {
        assert_eq!(a.failure, k.failure);
        assert!(a.failed_file.is_none());
        assert_eq!(k.failed_file.is_some(), !k.success, "{k:?}");
    }
    for a in failed {
        let again = dexfly_augment::replay_attempt(cat, plain_dir.path(), a).unwrap();
        assert!(!again.success);
        let f = again.failure.expect("a reason");
        assert_eq!(Some(&f.reason), a.failure.as_ref());
        assert_eq!(Some(f.kind), a.failure_kind);
        assert_eq!(again.steps, a.steps);
        assert_eq!(again.trajectory.steps.len() as u32, a.steps);
        let k = kept
            .attempts
            .iter()
            .find(|k| (k.scenario_index, k.try_index) == (a.scenario_index, a.try_index))
            .unwrap();
        let file = kept_dir.path().join(k.failed_file.as_ref().unwrap());
        let written = dexfly_dataset::read_trajectory(&file).unwrap();
        assert_eq!(
            written, again.trajectory,
            "the re-simulation differs from the kept file"
        );
    }
    // A record of a source the run never had is an error, not a panic.
    let mut bad = plain.attempts[0].clone();
    bad.source = "0000000000000000".into();
    assert!(dexfly_augment::replay_attempt(cat, plain_dir.path(), &bad).is_err());
}

/// A target of 3 from one scenario of one success: the fixed budget (cap = 1 × 2 tries) stops
/// at 1 trajectory; with an attempt cap the run draws fresh scenarios (never the excluded one)
/// until the 3 are in, the same on one and two threads.
#[test]
fn a_top_up_reaches_a_target_the_fixed_budget_misses_and_skips_held_out_configs() {
    use dexfly_augment::{ScenarioSpec, Stopped};
    let cat = catalog();
    let src = source(Task::Grasp);
    let held = ScenarioSpec {
        object: src.scenario().object_id.clone(),
        env: EnvId(3),
        pose: PoseId(1),
    };
    let cfg = |threads: usize, cap: Option<usize>| AugmentConfig {
        scenarios: 1,
        successes_per_scenario: 1,
        target: Some(3),
        max_attempts: cap,
        exclude: vec![held.clone()],
        ..tiny_config(threads)
    };
    let run = |c: AugmentConfig| {
        let dir = tempfile::tempdir().unwrap();
        let aug = Augmentor::new(cat, Task::Grasp, vec![src.clone()], c).unwrap();
        let out = aug.run_detailed(dir.path(), &|_| {}).unwrap();
        (dir, out)
    };
    let (_d, fixed) = run(cfg(2, None));
    let f = fixed.report.fill.clone().expect("a target is reported");
    assert_eq!((f.target, f.cap, f.rounds), (3, 2, 1), "{f:?}");
    assert!(f.reached < 3 && f.stopped == Stopped::Cap, "{f:?}");
    let (dir, topped) = run(cfg(2, Some(8)));
    let f = topped.report.fill.clone().unwrap();
    assert_eq!((f.reached, f.stopped), (3, Stopped::Target), "{f:?}");
    assert!(f.attempts <= 8 && f.rounds > 1 && f.scenarios > 1, "{f:?}");
    assert_eq!(topped.report.trajectories, 3);
    assert_eq!(topped.files.len(), 3);
    assert!(
        topped
            .attempts
            .iter()
            .all(|a| (a.env_id, a.pose_id) != (held.env, held.pose))
    );
    // Every round's attempts are in the record; the scenarios are distinct.
    let lines = std::fs::read_to_string(dir.path().join("attempts.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), f.attempts);
    let mut scen: Vec<_> = topped
        .attempts
        .iter()
        .map(|a| (a.scenario_index, a.env_id, a.pose_id))
        .collect();
    scen.dedup();
    let configs: std::collections::BTreeSet<_> = scen.iter().map(|s| (s.1, s.2)).collect();
    assert_eq!(
        configs.len(),
        scen.len(),
        "a top-up draws fresh scenarios only"
    );
    let (_d1, one) = run(cfg(1, Some(8)));
    assert_eq!(without_timing(one.report), without_timing(topped.report));
    assert_eq!(without_wall(&one.attempts), without_wall(&topped.attempts));
    // A cap below the fixed budget is refused.
    let low = AugmentConfig {
        max_attempts: Some(1),
        ..cfg(1, None)
    };
    assert!(matches!(
        Augmentor::new(cat, Task::Grasp, vec![src.clone()], low),
        Err(Error::BadConfig(_))
    ));
}

#[test]
fn the_identity_edit_of_the_grasp_seed_succeeds() {
    let src = source(Task::Grasp);
    let sc = src.scenario();
    let cfg = AugmentConfig {
        scenarios: 1,
        factors: Factors {
            objects: vec![sc.object_id.clone()],
            envs: vec![sc.env_id],
            poses: vec![sc.pose_id],
        },
        max_tries: 1,
        successes_per_scenario: 1,
        // The identity edit: no per-try noise or jitter.
        noise: ActionNoise::default(),
        jitter: PoseJitter::default(),
        ..AugmentConfig::smoke()
    };
    let aug = Augmentor::new(catalog(), Task::Grasp, vec![src.clone()], cfg).unwrap();
    assert_eq!(aug.scenarios()[0], *sc);
    let dir = tempfile::tempdir().unwrap();
    let out = aug.run_detailed(dir.path(), &|_| {}).unwrap();
    assert_eq!(out.report.successes, 1, "{:?}", out.report);
    let traj = dexfly_dataset::read_trajectory(dir.path().join(&out.files[0].path)).unwrap();
    let actions: Vec<_> = traj.steps.iter().map(|s| s.action.clone()).collect();
    // Same actions as the seed over the seed's length (the seed stopped on success there too).
    assert_eq!(actions[..], source_actions(src)[..actions.len()]);
}

#[test]
fn bad_input_is_refused() {
    let cat = catalog();
    let grasp = source(Task::Grasp).clone();
    let pour = source(Task::Pour).clone();
    let err = |task, sources, cfg| Augmentor::new(cat, task, sources, cfg).unwrap_err();
    assert!(matches!(
        err(
            Task::Grasp,
            vec![grasp.clone(), pour],
            AugmentConfig::smoke()
        ),
        Error::SourceTask { .. }
    ));
    assert!(matches!(
        err(Task::Grasp, vec![], AugmentConfig::smoke()),
        Error::NoSources
    ));
    let zero = AugmentConfig {
        scenarios: 0,
        ..AugmentConfig::smoke()
    };
    assert!(matches!(
        err(Task::Grasp, vec![grasp.clone()], zero),
        Error::NoScenarios
    ));
    let unknown = AugmentConfig {
        factors: Factors {
            objects: vec![ObjectId::parse("no_such_thing").unwrap()],
            ..Factors::default()
        },
        ..AugmentConfig::smoke()
    };
    assert!(matches!(
        err(Task::Grasp, vec![grasp.clone()], unknown),
        Error::Sim(dexfly_sim::Error::UnknownObject(_))
    ));
    let too_many = AugmentConfig {
        scenarios: 1000,
        ..AugmentConfig::smoke()
    };
    assert!(matches!(
        err(Task::Grasp, vec![grasp.clone()], too_many),
        Error::TooManyScenarios { .. }
    ));
    let mut failed = grasp.trajectory.clone();
    failed.meta.success = false;
    assert!(matches!(
        SourceDemo::from_trajectory(failed),
        Err(Error::SourceFailed(_))
    ));
}

#[test]
fn default_factors_cover_the_seed_object_all_envs_and_ten_poses() {
    let cat = catalog();
    let cfg = AugmentConfig {
        scenarios: 24,
        ..AugmentConfig::paper()
    };
    let aug = Augmentor::new(cat, Task::Lift, vec![source(Task::Lift).clone()], cfg).unwrap();
    let f = &aug.config().factors;
    assert_eq!(f.objects, [cat.seed_object(Task::Lift).id.clone()]);
    assert_eq!(f.envs.len(), cat.environments().len());
    assert_eq!(f.poses.len(), 10);
    assert!(aug.sampling().complete);
    assert_eq!(aug.scenarios().len(), 24);
}

#[test]
fn action_noise_is_seeded_and_leaves_hands_alone() {
    use dexfly_augment::transform::add_noise;
    use rand::SeedableRng;
    let src = source(Task::Lift);
    let noise = dexfly_augment::ActionNoise {
        pos_sigma_m: 0.002,
        rot_sigma_rad: 0.01,
    };
    let run = |seed| {
        let mut a = source_actions(src);
        add_noise(
            &mut a,
            noise,
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        );
        a
    };
    let (a, b, c) = (run(1), run(1), run(2));
    assert_eq!(a, b);
    assert_ne!(a, c);
    let orig = source_actions(src);
    let mut sq = 0.0;
    let mut n = 0;
    for (x, o) in a.iter().zip(&orig) {
        for (xa, oa) in x.arms.iter().zip(&o.arms) {
            assert_eq!(xa.hand, oa.hand);
            let d = xa.ee_target.position() - oa.ee_target.position();
            sq += d.norm_squared();
            n += 3;
            let q = xa.ee_target.quat;
            assert!((q.iter().map(|v| v * v).sum::<f32>() - 1.0).abs() < 1e-5);
        }
    }
    let sigma = (sq / n as f32).sqrt();
    assert!((sigma - 0.002).abs() < 0.0005, "{sigma}");
}

#[test]
fn a_canceled_run_stops_and_publishes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let aug = Augmentor::new(
        catalog(),
        Task::Grasp,
        vec![source(Task::Grasp).clone()],
        tiny_config(1),
    )
    .unwrap();
    // Cancel after the first attempt has started: the check runs before every attempt.
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let err = aug
        .run_cancellable(dir.path(), &|_| {}, &|| {
            calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed) >= 1
        })
        .unwrap_err();
    assert!(matches!(err, dexfly_augment::Error::Canceled), "{err}");
    assert!(!dir.path().join("manifest.json").exists());
    let published = dir.path().join("trajectories");
    let n = std::fs::read_dir(&published).map_or(0, |d| {
        d.filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "mcap"))
        })
        .count()
    });
    assert_eq!(n, 0, "nothing published under {}", published.display());
}

#[test]
fn overrides_change_only_what_they_name_and_refuse_bad_values() {
    let cat = catalog();
    let cube = ObjectId::parse("cube").unwrap();
    // None of them: the preset as it is (the noise and jitter included, as `dexfly augment` without
    // flags had it; augment jobs used to zero them).
    let same = AugmentConfig::paper()
        .with_overrides(&Overrides::default(), cat, Task::Grasp, &cube)
        .unwrap();
    assert_eq!(same, AugmentConfig::paper());
    let ov = Overrides {
        seed: Some(7),
        scenarios: Some(3),
        new_objects: Some(2),
        envs: Some(2),
        poses: Some(4),
        max_tries: Some(3),
        noise_pos_m: Some(0.0),
        jitter_yaw_rad: Some(0.2),
        select: Some(dexfly_spec::SourceSelect::Random),
        iteration: Some(2),
        ..Overrides::default()
    };
    let c = AugmentConfig::paper()
        .with_overrides(&ov, cat, Task::Grasp, &cube)
        .unwrap();
    assert_eq!((c.seed, c.scenarios, c.iteration), (7, 3, 2));
    assert_eq!(c.factors.objects.len(), 2);
    assert!(
        !c.factors.objects.contains(&cube),
        "new objects exclude the seed's"
    );
    assert_eq!((c.factors.envs.len(), c.factors.poses.len()), (2, 4));
    assert_eq!(
        (c.max_tries, c.successes_per_scenario),
        (3, 3),
        "successes capped at tries"
    );
    assert_eq!(c.noise.pos_sigma_m, 0.0);
    assert_eq!(
        c.noise.rot_sigma_rad,
        AugmentConfig::paper().noise.rot_sigma_rad
    );
    assert_eq!(c.jitter.yaw_rad, 0.2);
    assert_eq!(c.source_selection, SourceSelection::Random);
    for (bad, what) in [
        (
            Overrides {
                scenarios: Some(0),
                ..Overrides::default()
            },
            "scenarios",
        ),
        (
            Overrides {
                objects: Some(vec!["Not An Id".into()]),
                ..Overrides::default()
            },
            "objects",
        ),
    ] {
        let e = AugmentConfig::paper()
            .with_overrides(&bad, cat, Task::Grasp, &cube)
            .unwrap_err();
        assert!(e.to_string().contains(what), "{e}");
    }
}
