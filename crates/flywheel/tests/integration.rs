//! SimEnv against the real tasks, the seed files as imitation episodes, and a smoke base policy
//! trained on the grasp seed rolled out in the seed's scenario. One binary (link time).

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use dexfly_core::{EnvId, Layout, PoseId, Task};
use dexfly_flywheel::{
    RolloutConfig, SimEnv, episode_from_trajectory, find_trajectories, load_demonstrations, rollout,
};
use dexfly_policy::{BaseConfig, BaseDataset, BasePolicy, Environment};
use dexfly_sim::catalog::Catalog;

const TASKS: [Task; 4] = [Task::Grasp, Task::Pour, Task::Lift, Task::Handover];

fn catalog() -> Arc<Catalog> {
    static CAT: OnceLock<Arc<Catalog>> = OnceLock::new();
    CAT.get_or_init(|| Arc::new(Catalog::bundled().expect("bundled catalog")))
        .clone()
}

fn seeds_dir() -> PathBuf {
    PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"))
        .join("../../assets/seeds")
}

fn seed_env(task: Task) -> SimEnv {
    let cat = catalog();
    let obj = cat.seed_object(task).id.clone();
    SimEnv::for_objects(cat, task, &[obj], EnvId(0), PoseId(0)).expect("seed scenario")
}

/// A constant action that holds the start palm pose(s) with open hands.
fn hold_action(env: &SimEnv) -> Vec<f32> {
    let w = env.world().expect("reset first");
    let obs = w.observe();
    let mut a = Vec::new();
    for arm in &obs.arms {
        a.extend_from_slice(&arm.ee.to_array());
        a.extend_from_slice(&[0.0; 6]);
    }
    a
}

#[test]
fn sim_env_shapes_and_determinism_for_every_task() {
    dexfly_policy::set_torch_threads(1);
    for task in TASKS {
        let layout = Layout::of(task);
        let run = || {
            let mut env = seed_env(task).with_max_steps(50);
            assert_eq!(env.obs_dim(), layout.obs_dim());
            assert_eq!(env.action_dim(), layout.action_dim());
            let obs = env.reset(3).expect("reset");
            assert_eq!(obs.len(), layout.obs_dim(), "{task}");
            let a = hold_action(&env);
            assert_eq!(a.len(), layout.action_dim(), "{task}");
            let mut last = obs;
            for _ in 0..5 {
                let r = env.step(&a).unwrap_or_else(|e| panic!("{task}: {e}"));
                assert_eq!(r.obs.len(), layout.obs_dim());
                assert!(r.reward.is_finite() && !r.done, "{task}");
                last = r.obs;
            }
            last
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b, "{task}: same seed, same obs after 5 steps");
    }
}

#[test]
fn max_steps_ends_the_episode() {
    let mut env = seed_env(Task::Grasp).with_max_steps(3);
    env.reset(0).unwrap();
    let a = hold_action(&env);
    let done: Vec<bool> = (0..3).map(|_| env.step(&a).unwrap().done).collect();
    assert_eq!(done, [false, false, true]);
}

#[test]
fn wrong_size_or_non_finite_action_is_an_error_that_ends_the_episode() {
    use dexfly_policy::EnvError;
    let mut env = seed_env(Task::Grasp);
    env.reset(0).unwrap();
    assert_eq!(
        env.step(&[0.0; 5]),
        Err(EnvError::ActionDim {
            expected: 13,
            got: 5
        })
    );
    // Also an error after the failure, until the next reset.
    assert_eq!(env.step(&[0.0; 13]), Err(EnvError::NotReset));

    env.reset(0).unwrap();
    let mut a = hold_action(&env);
    a[0] = f32::NAN;
    assert!(env.step(&a).is_err());
    // A reset recovers.
    env.reset(0).unwrap();
    let a = hold_action(&env);
    assert!(!env.step(&a).unwrap().done);
}

#[test]
fn reset_seed_cycles_scenarios() {
    let cat = catalog();
    let objs: Vec<_> = cat
        .objects_for(Task::Grasp)
        .iter()
        .take(2)
        .map(|o| o.id.clone())
        .collect();
    let env = SimEnv::for_objects(cat, Task::Grasp, &objs, EnvId(0), PoseId(0)).unwrap();
    assert_eq!(env.scenario_for_seed(0).object_id, objs[0]);
    assert_eq!(env.scenario_for_seed(1).object_id, objs[1]);
    assert_eq!(env.scenario_for_seed(2).object_id, objs[0]);
    assert!(
        SimEnv::for_objects(
            catalog(),
            Task::Grasp,
            &[dexfly_core::ObjectId::parse("no_such_object").unwrap()],
            EnvId(0),
            PoseId(0)
        )
        .is_err()
    );
}

#[test]
fn seed_files_become_episodes() {
    let files = find_trajectories(&seeds_dir()).unwrap();
    assert_eq!(files.len(), 4);
    let grasp = seeds_dir().join("grasp.mcap");
    let traj = dexfly_dataset::read_trajectory(&grasp).unwrap();
    let ep = episode_from_trajectory(&traj);
    let l = Layout::of(Task::Grasp);
    assert_eq!(ep.obs.len(), traj.steps.len());
    assert_eq!(ep.actions.len(), traj.steps.len());
    assert!(ep.obs.iter().all(|o| o.len() == l.obs_dim()));
    assert!(ep.actions.iter().all(|a| a.len() == l.action_dim()));

    // Mixed tasks need a filter; with one, only that task's seed is loaded.
    assert!(load_demonstrations(&files, None).is_err());
    let d = load_demonstrations(&files, Some(Task::Grasp)).unwrap();
    assert_eq!((d.task, d.episodes.len()), (Task::Grasp, 1));
    assert_eq!(d.episodes[0], ep);
    assert!(load_demonstrations(&[], None).is_err());
}

#[test]
fn smoke_base_on_grasp_seed_rolls_out() {
    dexfly_policy::set_torch_threads(1);
    let files = vec![seeds_dir().join("grasp.mcap")];
    let demos = load_demonstrations(&files, None).unwrap();
    let data = BaseDataset::from_episodes(demos.episodes).unwrap();
    let cfg = BaseConfig::smoke();
    let (base, report) = BasePolicy::fit(&data, &cfg, &mut |_| {}).unwrap();
    assert!(report.final_loss.is_finite());
    assert_eq!(base.trained_steps(), cfg.steps);

    let mut env = seed_env(Task::Grasp).with_max_steps(40);
    let rc = RolloutConfig {
        episodes: 2,
        seed: 0,
        n_action_steps: cfg.n_action_steps,
        max_steps: 40,
    };
    let r = rollout(&mut env, &base, None, &rc).unwrap();
    assert_eq!(r.episodes, 2);
    assert!(r.all_actions_finite);
    assert!(r.mean_rnr.is_none());
    assert!(r.per_episode.iter().all(|e| e.steps >= 1 && e.steps <= 40));
    // Same seeds, same rollout.
    let again = rollout(&mut env, &base, None, &rc).unwrap();
    assert_eq!(r, again);
}

// ---- The pipeline ---------------------------------------------------------------------------

mod pipeline {
    use std::cell::Cell;
    use std::collections::BTreeSet;
    use std::path::Path;
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicBool, Ordering};

    use dexfly_core::{EnvId, PoseId, Source, Task};
    use dexfly_flywheel::player::{Job, PlayOptions, play};
    use dexfly_flywheel::stages::Stopped;
    use dexfly_flywheel::{
        FlywheelConfig, Hooks, Manifest, Preset, Progress, RunKind, RunReport, Stage,
    };
    use dexfly_policy::BaseActor;

    use super::{catalog, seeds_dir};

    fn check_report(root: &Path, rep: &RunReport, cfg: &FlywheelConfig) {
        assert!(rep.complete, "{:?}", rep.stages_done);
        let n = if cfg.kind.is_loop() {
            cfg.iterations
        } else {
            1
        };
        assert_eq!(rep.iterations.len(), n);
        assert_eq!(
            (rep.oep.len(), rep.oep_dev.len()),
            (cfg.eval.oep_size, cfg.eval.oep_size)
        );
        assert_eq!(
            (rep.oep_seed, rep.oep_dev_seed),
            (cfg.oep_seed, cfg.oep_dev_seed)
        );
        // Held out by construction: no test-set triple in what any stage trained or collected
        // on, recounted here from the trajectory files themselves and every A_EP attempt.
        assert_eq!(
            (rep.oep_seen_in_training, rep.oep_dev_seen_in_training),
            (0, 0)
        );
        let held: BTreeSet<(String, u32, u32)> = rep
            .oep
            .iter()
            .chain(&rep.oep_dev)
            .map(|s| (s.object.to_string(), s.env.0, s.pose.0))
            .collect();
        assert_eq!(
            held.len(),
            2 * cfg.eval.oep_size,
            "the two sets are disjoint"
        );
        for line in attempt_lines(root) {
            let a: dexfly_augment::AttemptRecord = serde_json::from_str(&line).unwrap();
            let c = (a.object_id.to_string(), a.env_id.0, a.pose_id.0);
            assert!(!held.contains(&c), "A_EP attempted the held-out {c:?}");
        }
        for it in &rep.iterations {
            // O, E, P and configs of D_i recounted from the files' own metadata.
            let mut scen = BTreeSet::new();
            for f in &it.dataset {
                let p = root.join(&f.path);
                dexfly_dataset::verify_file(&p, &f.sha256).unwrap();
                let t = dexfly_dataset::read_trajectory(&p).unwrap();
                assert!(t.meta.success);
                assert_eq!(t.meta.task, cfg.task);
                let sc = &t.meta.scenario;
                scen.insert((sc.object_id.to_string(), sc.env_id.0, sc.pose_id.0));
            }
            assert!(
                scen.is_disjoint(&held),
                "D_{} holds a test-set triple",
                it.iteration
            );
            let count = |k: usize| {
                scen.iter()
                    .map(|c| [c.0.clone(), c.1.to_string(), c.2.to_string()][k].clone())
                    .collect::<BTreeSet<_>>()
                    .len()
            };
            assert_eq!(
                (it.o, it.e, it.p, it.configs),
                (count(0), count(1), count(2), scen.len()),
                "iteration {}",
                it.iteration
            );
            let oep = it.oep.as_ref().expect("T_OEP evaluated");
            let dev = it
                .oep_dev
                .as_ref()
                .expect("the development T_OEP evaluated");
            assert_eq!(oep.set, dexfly_flywheel::SetId::Oep);
            assert_eq!(dev.set, dexfly_flywheel::SetId::OepDev);
            assert_eq!(
                (oep.per_run.len(), dev.per_run.len()),
                (cfg.eval.runs, cfg.eval.runs)
            );
            assert_eq!(
                it.sr_oep_mean,
                Some(oep.sr.mean),
                "the headline is the final set"
            );
            assert_eq!(it.sr_oep_dev_mean, Some(dev.sr.mean));
            if cfg.kind.is_loop() && !it.new_objects.is_empty() {
                let to = it.to_base.as_ref().expect("T_O(i) evaluated");
                assert_eq!(to.configs, it.new_objects.len());
            }
            if it.iteration == 1 {
                assert!(it.sr_to_combined.is_none(), "iteration 1 is IL only");
            }
            // An A_EP-made D_i says how it filled its target, and the files agree.
            if let Some(f) = &it.fill {
                assert_eq!(f.reached, it.dataset.len(), "iteration {}", it.iteration);
                assert!(f.attempts <= f.cap && f.reached <= f.target, "{f:?}");
                assert_eq!(f.stopped == Stopped::Target, f.reached == f.target, "{f:?}");
            }
        }
        check_scenario_tallies(root);
        assert!(root.join("run.json").is_file() && root.join("report.json").is_file());
        let html = std::fs::read_to_string(root.join("report.html")).unwrap();
        assert!(html.contains("<svg") && html.contains("Table 1") && !html.contains("http://cdn"));
        let m: Manifest =
            serde_json::from_slice(&std::fs::read(root.join("run.json")).unwrap()).unwrap();
        assert_eq!(m.config, *cfg);
        // serde_json's default float parsing is not bit-exact: compare what is not a float.
        let back: RunReport =
            serde_json::from_slice(&std::fs::read(root.join("report.json")).unwrap()).unwrap();
        assert_eq!((&back.oep, &back.stages_done), (&rep.oep, &rep.stages_done));
        for (a, b) in back.iterations.iter().zip(&rep.iterations) {
            assert_eq!((a.o, a.e, a.p, a.configs), (b.o, b.e, b.p, b.configs));
            assert_eq!(a.dataset, b.dataset);
        }
    }

    /// Every dataset's scenario rows (what the service registers and the dashboard shows) count
    /// the generating stages' attempts, failures included, not the kept files.
    fn attempt_lines(root: &Path) -> Vec<String> {
        let mut out = Vec::new();
        let mut dirs = vec![root.to_path_buf()];
        while let Some(d) = dirs.pop() {
            for e in std::fs::read_dir(&d).unwrap().flatten() {
                let p = e.path();
                if p.is_dir() {
                    dirs.push(p);
                } else if p.file_name().is_some_and(|n| n == "attempts.jsonl") {
                    let text = std::fs::read_to_string(&p).unwrap();
                    out.extend(text.lines().map(str::to_owned));
                }
            }
        }
        out
    }

    fn check_scenario_tallies(root: &Path) {
        let dir = dexfly_flywheel::RunDir::new(root);
        let mut producers = std::collections::BTreeMap::new();
        for name in dir.done_stages() {
            let p = root.join("stages").join(format!("{name}.json"));
            if let Ok(out) = serde_json::from_slice::<dexfly_flywheel::stages::DataOut>(
                &std::fs::read(&p).unwrap(),
            ) {
                producers.insert(out.dir.clone(), out);
            }
        }
        for d in dexfly_flywheel::run_datasets(root).unwrap() {
            let tallies = dexfly_flywheel::dataset_scenarios(root, &d).unwrap();
            let mut dirs: Vec<&str> = d
                .files
                .iter()
                .map(|f| f.path.split_once("/trajectories/").unwrap().0)
                .collect();
            dirs.sort_unstable();
            dirs.dedup();
            let expected = dirs.iter().fold((0, 0), |(a, s), dir| {
                let g = &producers[*dir];
                (a + g.attempts, s + g.successes)
            });
            let got = tallies
                .iter()
                .fold((0, 0), |(a, s), t| (a + t.attempts, s + t.successes));
            assert_eq!(got, expected, "D_{}: {tallies:?}", d.iteration);
            for f in &d.files {
                assert!(
                    tallies
                        .iter()
                        .any(|t| (t.object_id.as_str(), t.env_id, t.pose_id)
                            == (f.object_id.as_str(), f.env_id, f.pose_id)),
                    "D_{}: the scenario of {} is not listed",
                    d.iteration,
                    f.path
                );
            }
            assert!(tallies.iter().all(|t| t.successes <= t.attempts));
        }
    }

    /// Runs `cfg` into `out` and cancels it as soon as `stage` of `iteration` starts.
    fn run_until(cfg: &FlywheelConfig, seed: &Path, out: &Path, stage: Stage, iteration: usize) {
        let stop = AtomicBool::new(false);
        let progress = |p: &Progress| {
            if p.stage == stage && p.iteration == iteration {
                stop.store(true, Ordering::Relaxed);
            }
        };
        let cancel = || stop.load(Ordering::Relaxed);
        let hooks = Hooks {
            progress: &progress,
            cancel: &cancel,
        };
        let err = dexfly_flywheel::run(catalog(), cfg, seed, out, &hooks).unwrap_err();
        assert!(matches!(err, dexfly_flywheel::Error::Canceled), "{err}");
    }

    /// The smoke preset end to end, killed once (cancel) after the warm-up and resumed, then run
    /// a third time with every stage read back from its marker.
    #[test]
    fn smoke_flywheel_runs_resumes_and_reports() {
        dexfly_policy::set_torch_threads(1);
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let seed = seeds_dir().join("grasp.mcap");
        let cfg = FlywheelConfig::preset(Task::Grasp, RunKind::Flywheel, Preset::Smoke);

        // 1: stop as soon as base training of iteration 1 starts.
        run_until(&cfg, &seed, &out, Stage::TrainBase, 1);
        let stages = out.join("stages");
        assert!(stages.join("warmup.json").is_file());
        assert!(!stages.join("iter-1-train_base.json").exists());

        // 2: resume; the warm-up is read back, not redone.
        let seen: Mutex<Vec<Progress>> = Mutex::new(Vec::new());
        let progress = |p: &Progress| seen.lock().unwrap().push(*p);
        let hooks = Hooks {
            progress: &progress,
            cancel: &|| false,
        };
        let rep = dexfly_flywheel::run(catalog(), &cfg, &seed, &out, &hooks).unwrap();
        let seen = std::mem::take(&mut *seen.lock().unwrap());
        assert!(seen.iter().any(|p| p.stage == Stage::Warmup && p.skipped));
        assert!(
            seen.iter()
                .any(|p| p.stage == Stage::TrainBase && !p.skipped)
        );
        check_report(&out, &rep, &cfg);
        // The iteration-1 rollouts wrote rollout-source trajectories (possibly none in a smoke
        // run: the policy is barely trained), listed in their manifest.
        let rollout = out.join("iter-1/rollout/manifest.json");
        assert!(rollout.is_file());

        // 3: everything is done: nothing runs, the report is the same.
        let ran = AtomicBool::new(false);
        let progress = |p: &Progress| {
            if !p.skipped {
                ran.store(true, Ordering::Relaxed);
            }
        };
        let hooks = Hooks {
            progress: &progress,
            cancel: &|| false,
        };
        let again = dexfly_flywheel::run(catalog(), &cfg, &seed, &out, &hooks).unwrap();
        assert!(!ran.load(Ordering::Relaxed), "a finished stage ran again");
        assert_eq!(again.iterations, rep.iterations);

        // Another config on the same directory is refused.
        let other = FlywheelConfig {
            seed: 9,
            ..cfg.clone()
        };
        assert!(dexfly_flywheel::run(catalog(), &other, &seed, &out, &Hooks::none()).is_err());

        // Re-evaluation of the finished run.
        let (i, base, comb) = dexfly_flywheel::reevaluate(
            catalog(),
            &out,
            dexfly_flywheel::SetId::Oep,
            1,
            None,
            &Hooks::none(),
        )
        .unwrap();
        assert_eq!(i, cfg.iterations);
        assert_eq!(base.per_run.len(), 1);
        assert!(comb.is_some(), "iteration 2 has a residual");

        // A baseline under baselines/ shows up in the run's comparison rows.
        let bcfg = FlywheelConfig::preset(Task::Grasp, RunKind::HumanDemoDefault, Preset::Smoke);
        let bout = out.join("baselines/human_demo_default");
        let brep = dexfly_flywheel::run(catalog(), &bcfg, &seed, &bout, &Hooks::none()).unwrap();
        check_report(&bout, &brep, &bcfg);
        assert_eq!(brep.iterations[0].o, 1);
        assert_eq!(brep.iterations[0].configs, 1, "one fixed scenario");
        let rep = dexfly_flywheel::run(catalog(), &cfg, &seed, &out, &Hooks::none()).unwrap();
        assert_eq!(rep.comparisons.len(), 1);
        assert_eq!(rep.comparisons[0].kind, RunKind::HumanDemoDefault);
        assert_eq!(rep.comparisons[0].objects, Some(1), "the seed object only");
        assert_eq!(rep.comparisons[0].label, "Human Demo (Default)");
        assert!(rep.comparisons[0].same_oep);
        // A comparison run evaluated on another T_OEP is listed but marked as not comparable.
        let mut other = brep.clone();
        other.oep.pop();
        let odir = out.join("baselines/other_oep");
        std::fs::create_dir_all(&odir).unwrap();
        std::fs::write(
            odir.join("report.json"),
            serde_json::to_vec(&other).unwrap(),
        )
        .unwrap();
        let marked = dexfly_flywheel::run(catalog(), &cfg, &seed, &out, &Hooks::none()).unwrap();
        assert_eq!(marked.comparisons.len(), 2);
        let bad: Vec<_> = marked.comparisons.iter().filter(|c| !c.same_oep).collect();
        assert_eq!(bad.len(), 1);
        assert_eq!(
            bad[0].label,
            "Human Demo (Default) (another T_OEP: not comparable)"
        );
        std::fs::remove_dir_all(&odir).unwrap();
        // A comparison run that has not finished says so in its row.
        let partial = RunReport {
            complete: false,
            ..brep.clone()
        };
        assert_eq!(
            partial.headline().label,
            "Human Demo (Default) (incomplete: iteration 1 of 1)"
        );
        let html = std::fs::read_to_string(out.join("report.html")).unwrap();
        assert!(
            html.contains("<th>Objects</th>"),
            "the comparison tables count objects"
        );
        assert!(
            html.contains("final T_OEP") && html.contains("T_OEP configurations (development)")
        );

        // The residual's training configurations count: a test set that held iteration 2's
        // first new object in environment 0 at pose 0 (only the residual trained there; the
        // rollouts were of iteration 1's objects) would be reported as seen.
        let res = &rep.iterations[1].new_objects[0];
        assert!(!rep.iterations[0].new_objects.contains(res));
        let mut m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
        m["oep"][0] = serde_json::json!({"object": res, "env": 0, "pose": 0});
        std::fs::write(out.join("run.json"), serde_json::to_vec(&m).unwrap()).unwrap();
        let planted = dexfly_flywheel::report::build(&dexfly_flywheel::RunDir::new(&out)).unwrap();
        assert_eq!(planted.oep_seen_in_training, 1);
    }

    /// `aep_objects` decides which objects D_2's A_EP tries: `collected` only the objects
    /// `D_1 ∪ D_O^1` holds, `introduced` also iteration 1's new objects that the rollouts missed.
    /// Every stage before that A_EP is the same in both runs.
    #[test]
    fn aep_objects_decides_whether_objects_the_rollouts_missed_are_tried() {
        use dexfly_flywheel::AepObjects;

        dexfly_policy::set_torch_threads(1);
        let tmp = tempfile::tempdir().unwrap();
        let seed = seeds_dir().join("grasp.mcap");
        let preset = FlywheelConfig::preset(Task::Grasp, RunKind::Flywheel, Preset::Smoke);
        assert_eq!(preset.aep_objects, AepObjects::Collected);
        let seed_object = catalog().seed_object(Task::Grasp).id.clone();
        let plan = dexfly_flywheel::Plan::new(&catalog(), &preset, &seed_object).unwrap();
        let d2_objects: BTreeSet<String> = plan.objects[..plan.iteration(2).target.objects]
            .iter()
            .map(|o| o.to_string())
            .collect();
        let mut runs = Vec::new();
        for mode in [AepObjects::Collected, AepObjects::Introduced] {
            let cfg = FlywheelConfig {
                aep_objects: mode,
                ..preset.clone()
            };
            let out = tmp.path().join(mode.as_str());
            // Stop once D_2 exists (before iteration 2 trains).
            run_until(&cfg, &seed, &out, Stage::TrainBase, 2);
            let rollout: serde_json::Value = serde_json::from_slice(
                &std::fs::read(out.join("iter-1/rollout/manifest.json")).unwrap(),
            )
            .unwrap();
            let mut held: BTreeSet<String> = BTreeSet::new();
            held.insert(plan.seed_object.to_string());
            for (o, v) in rollout["per_object"].as_object().unwrap() {
                if v[1].as_u64().unwrap() > 0 {
                    held.insert(o.clone());
                }
            }
            let tried: BTreeSet<String> =
                std::fs::read_to_string(out.join("iter-1/aep/attempts.jsonl"))
                    .unwrap()
                    .lines()
                    .map(|l| {
                        let v: serde_json::Value = serde_json::from_str(l).unwrap();
                        v["object_id"].as_str().unwrap().to_string()
                    })
                    .collect();
            runs.push((rollout, held, tried));
        }
        let (c_rollout, c_held, c_tried) = &runs[0];
        let (i_rollout, _, i_tried) = &runs[1];
        assert_eq!(c_rollout["per_object"], i_rollout["per_object"]);
        assert!(c_tried.is_subset(c_held), "{c_tried:?} ⊄ {c_held:?}");
        assert_eq!(i_tried, &d2_objects, "introduced tries every object of D_2");
        // The barely trained smoke base misses iteration 1's new object, so the two differ.
        assert!(
            c_held.len() < d2_objects.len(),
            "{c_held:?} vs {d2_objects:?}"
        );
    }

    /// A test-set triple planted into D_1 (as if a sampler had forgotten the exclusion) is
    /// caught: the report counts it, and the resumed run stops with the internal error before
    /// the base trains on it.
    #[test]
    fn a_planted_test_set_triple_in_the_training_data_is_detected() {
        dexfly_policy::set_torch_threads(1);
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let seed = seeds_dir().join("grasp.mcap");
        let cfg = FlywheelConfig::preset(Task::Grasp, RunKind::Flywheel, Preset::Smoke);
        run_until(&cfg, &seed, &out, Stage::TrainBase, 1);
        let clean = dexfly_flywheel::report::build(&dexfly_flywheel::RunDir::new(&out)).unwrap();
        assert_eq!(clean.oep_seen_in_training, 0);
        let marker = out.join("stages/iter-1-dataset_stats.json");
        let mut ds: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&marker).unwrap()).unwrap();
        let planted = &clean.oep[0];
        let f = &mut ds["files"][0];
        f["object_id"] = planted.object.as_str().into();
        f["env_id"] = planted.env.0.into();
        f["pose_id"] = planted.pose.0.into();
        std::fs::write(&marker, serde_json::to_vec(&ds).unwrap()).unwrap();
        let leaky = dexfly_flywheel::report::build(&dexfly_flywheel::RunDir::new(&out)).unwrap();
        assert_eq!(leaky.oep_seen_in_training, 1);
        let err = dexfly_flywheel::run(catalog(), &cfg, &seed, &out, &Hooks::none()).unwrap_err();
        assert!(
            matches!(err, dexfly_flywheel::Error::HeldOutLeak { .. }),
            "{err}"
        );
        assert!(err.to_string().contains("train_base"), "{err}");
        assert!(!out.join("stages/iter-1-train_base.json").exists());
    }

    /// Replays the seed's actions chunk by chunk (a "policy" that succeeds), to check that a
    /// recorded rollout becomes a valid rollout-source trajectory file.
    struct SeedReplay {
        actions: Vec<Vec<f32>>,
        next: Cell<usize>,
    }

    impl BaseActor for SeedReplay {
        fn act_chunk(&self, _obs: &[f32], _seed: u64) -> dexfly_policy::Result<Vec<Vec<f32>>> {
            let k = self.next.get();
            self.next.set(k + 8);
            let last = self.actions.len() - 1;
            Ok((k..k + 8)
                .map(|t| self.actions[t.min(last)].clone())
                .collect())
        }
    }

    #[test]
    fn recorded_rollouts_are_valid_trajectory_files() {
        let cat = catalog();
        let traj = dexfly_dataset::read_trajectory(seeds_dir().join("grasp.mcap")).unwrap();
        let actor = SeedReplay {
            actions: traj.steps.iter().map(|s| s.action.to_vec()).collect(),
            next: Cell::new(0),
        };
        let obj = cat.seed_object(Task::Grasp).id.clone();
        let sc = dexfly_sim::tasks::scenario(&cat, Task::Grasp, &obj, EnvId(0), PoseId(0)).unwrap();
        let jobs = [Job {
            scenario: sc,
            sim_seed: traj.meta.sim_seed,
            policy_seed: 0,
        }];
        let opts = PlayOptions {
            max_steps: Task::Grasp.max_steps(),
            n_action_steps: 8,
            threads: 1,
            record: true,
        };
        let played = play(&cat, &jobs, &actor, None, opts, &|| false, &mut |_| {}).unwrap();
        assert!(played[0].success, "{:?}", played[0].error);
        let t = played[0].trajectory.clone().unwrap();
        assert_eq!(t.meta.source, Source::Rollout);
        assert!(t.meta.success && t.steps.len() as u32 == played[0].steps);
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("r.mcap");
        let w = dexfly_dataset::write_trajectory(&p, &t).unwrap();
        dexfly_dataset::verify_file(&p, &w.sha256).unwrap();
        assert_eq!(
            dexfly_dataset::read_trajectory(&p).unwrap().steps.len(),
            t.steps.len()
        );
    }
}
