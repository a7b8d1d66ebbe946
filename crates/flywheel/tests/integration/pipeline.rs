//! The pipeline end to end on the smoke preset: runs, resumes, reports, held-out checks,
//! evaluation worlds, recorded rollouts.

use std::cell::Cell;
use std::collections::BTreeSet;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use dexfly_core::{EnvId, PoseId, Source, Task};
use dexfly_flywheel::player::{Job, PlayOptions, play};
use dexfly_flywheel::{FlywheelConfig, Hooks, Preset, Progress, RunKind, RunReport, Stage};
use dexfly_policy::BaseActor;

use crate::checks::{check_report, check_runs_recorded, run_until};
use crate::{catalog, seeds_dir};

/// A temp dir, the run directory in it, the grasp seed and the smoke flywheel configuration.
fn smoke_grasp() -> (
    tempfile::TempDir,
    std::path::PathBuf,
    std::path::PathBuf,
    FlywheelConfig,
) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    (
        tmp,
        out,
        seeds_dir().join("grasp.mcap"),
        FlywheelConfig::preset(Task::Grasp, RunKind::Flywheel, Preset::Smoke),
    )
}

/// The smoke preset end to end, killed once (cancel) after the warm-up and resumed, then run
/// a third time with every stage read back from its marker.
#[test]
fn smoke_flywheel_runs_resumes_and_reports() {
    dexfly_policy::set_torch_threads(1);
    let (_tmp, out, seed, cfg) = smoke_grasp();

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

    // Re-evaluation of the finished run, in lockstep batches of another size: the same worlds
    // and seeds as the run's own first evaluation run, so the same outcomes.
    let (i, base, comb) = dexfly_flywheel::reevaluate(
        catalog(),
        &out,
        dexfly_flywheel::SetId::Oep,
        1,
        None,
        Some(1),
        &Hooks::none(),
    )
    .unwrap();
    assert_eq!(i, cfg.iterations);
    assert_eq!(base.per_run.len(), 1);
    assert!(comb.is_some(), "iteration 2 has a residual");
    let last = rep.iterations.last().unwrap();
    let own = last.oep.as_ref().unwrap();
    let played = match (&comb, &last.residual_gate) {
        (Some(c), None) => c,
        _ => &base,
    };
    assert_eq!(played.per_run_success[0], own.per_run_success[0]);
    assert_eq!(played.configs, own.configs);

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
    assert!(html.contains("final T_OEP") && html.contains("T_OEP configurations (development)"));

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
    let (_tmp, out, seed, cfg) = smoke_grasp();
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

/// The next 8 recorded actions from `next` on (the last one held past the end), advancing it.
fn next_chunk(actions: &[Vec<f32>], next: &Cell<usize>) -> Vec<Vec<f32>> {
    let k = next.get();
    next.set(k + 8);
    let last = actions.len() - 1;
    (k..k + 8).map(|t| actions[t.min(last)].clone()).collect()
}

impl BaseActor for SeedReplay {
    fn act_chunk(&self, _obs: &[f32], _seed: u64) -> dexfly_policy::Result<Vec<Vec<f32>>> {
        Ok(next_chunk(&self.actions, &self.next))
    }
}

/// The seed's actions replayed open loop, one episode after another (`threads: 1`): a new
/// episode is recognised by the arms' start state, which every world of env 0 shares.
struct EpisodeReplay {
    actions: Vec<Vec<f32>>,
    start_arms: Vec<f32>,
    arms_from: usize,
    next: Cell<usize>,
}

impl BaseActor for EpisodeReplay {
    fn act_chunk(&self, obs: &[f32], _seed: u64) -> dexfly_policy::Result<Vec<Vec<f32>>> {
        if obs[self.arms_from..] == self.start_arms[..] {
            self.next.set(0);
        }
        Ok(next_chunk(&self.actions, &self.next))
    }
}

/// Issue 17: the runs of an evaluation are different worlds. The seed replayed open loop on
/// the seed object moved 3 cm succeeds in some perturbed worlds and not in others, so the
/// runs' success lists differ; without the perturbation every run would replay one world
/// (the replay ignores its sampling seed and the sim seed only jitters pour's balls).
#[test]
fn evaluation_runs_are_different_worlds_on_grasp() {
    use dexfly_flywheel::evalset::{SetId, evaluate_set};
    use dexfly_flywheel::plan::EvalConfig;

    let cat = catalog();
    let traj = dexfly_dataset::read_trajectory(seeds_dir().join("grasp.mcap")).unwrap();
    let first = traj.steps[0].obs.to_vec();
    let arms_from = first.len() - traj.steps[0].obs.arms.len() * dexfly_core::layout::ARM_PROPRIO;
    let actor = EpisodeReplay {
        actions: traj.steps.iter().map(|s| s.action.to_vec()).collect(),
        start_arms: first[arms_from..].to_vec(),
        arms_from,
        next: Cell::new(0),
    };
    let obj = cat.seed_object(Task::Grasp).id.clone();
    let spec = dexfly_augment::ScenarioSpec {
        object: obj,
        env: EnvId(0),
        pose: PoseId(0),
    };
    // Poses 3–5 move the cube 3 cm: the open-loop replay is near the edge of what works
    // there (pose 0 always succeeds), so a few millimetres and a little friction decide.
    let specs: Vec<_> = [3u32, 4, 5]
        .into_iter()
        .map(|k| dexfly_augment::ScenarioSpec {
            pose: PoseId(k),
            ..spec.clone()
        })
        .collect();
    let cfg = EvalConfig {
        oep_size: specs.len(),
        runs: 4,
        max_steps: Task::Grasp.max_steps(),
        threads: 1,
        batch: 1,
    };
    let eval = |seed| {
        evaluate_set(
            &cat,
            Task::Grasp,
            SetId::Oep,
            &specs,
            &actor,
            None,
            8,
            &cfg,
            seed,
            &|| false,
            &mut |_, _| {},
        )
        .unwrap()
    };
    let r = eval(0);
    check_runs_recorded(&r);
    eprintln!("per-run success: {:?}", r.per_run_success);
    let all: Vec<bool> = r.per_run_success.concat();
    assert!(all.contains(&true) && all.contains(&false), "{all:?}");
    assert!(
        r.per_run_success.windows(2).any(|w| w[0] != w[1]),
        "{:?}",
        r.per_run_success
    );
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
        perturbation: dexfly_sim::perturb::Perturbation::NONE,
    }];
    let opts = PlayOptions {
        max_steps: Task::Grasp.max_steps(),
        n_action_steps: 8,
        threads: 1,
        batch: 1,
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

/// Issue 22: lockstep play does not depend on its batch size or thread count. An untrained base
/// (normalised on the seed's own data, so its actions stay in the seed's range) and an
/// untrained residual play 5 perturbed grasp jobs one at a time (batch 1, 1 thread) and 3 in
/// lockstep on 2 threads: every recorded trajectory is the same, action for action.
#[test]
fn lockstep_play_does_not_depend_on_batch_or_threads() {
    use dexfly_policy::{
        BaseConfig, BaseDataset, BasePolicy, Normalizers, ResidualConfig, ResidualPolicy,
    };
    dexfly_policy::set_torch_threads(1);
    let cat = catalog();
    let traj = dexfly_dataset::read_trajectory(seeds_dir().join("grasp.mcap")).unwrap();
    let data =
        BaseDataset::from_episodes(vec![dexfly_flywheel::env::episode_from_trajectory(&traj)])
            .unwrap();
    let norm: Normalizers = data.fit_normalizers().unwrap();
    let layout = dexfly_core::Layout::of(Task::Grasp);
    let (o, a) = (layout.obs_dim(), layout.action_dim());
    let base = BasePolicy::new(o, a, norm.clone(), &BaseConfig::smoke()).unwrap();
    let residual = ResidualPolicy::new(o, a, norm, &ResidualConfig::smoke()).unwrap();
    let obj = cat.seed_object(Task::Grasp).id.clone();
    let jobs: Vec<Job> = (0..5u32)
        .map(|k| Job {
            scenario: dexfly_sim::tasks::scenario(&cat, Task::Grasp, &obj, EnvId(k), PoseId(k))
                .unwrap(),
            sim_seed: u64::from(k),
            policy_seed: 100 + u64::from(k),
            perturbation: dexfly_sim::perturb::Perturbation::draw(u64::from(k)),
        })
        .collect();
    let opts = |batch, threads| PlayOptions {
        max_steps: 30,
        n_action_steps: 8,
        threads,
        batch,
        record: true,
    };
    let mut done = Vec::new();
    let alone = play(
        &cat,
        &jobs,
        &base,
        Some(&residual),
        opts(1, 1),
        &|| false,
        &mut |d| done.push(d),
    )
    .unwrap();
    assert_eq!(done, vec![1, 2, 3, 4, 5]);
    let together = play(
        &cat,
        &jobs,
        &base,
        Some(&residual),
        opts(3, 2),
        &|| false,
        &mut |_| {},
    )
    .unwrap();
    let actions = |p: &dexfly_flywheel::player::Played| -> Vec<Vec<f32>> {
        let t = p.trajectory.as_ref().unwrap();
        t.steps.iter().map(|s| s.action.to_vec()).collect()
    };
    for (k, (x, y)) in alone.iter().zip(&together).enumerate() {
        assert_eq!(
            (x.success, x.steps, x.rnr),
            (y.success, y.steps, y.rnr),
            "job {k}"
        );
        assert!(x.steps > 0 && x.error.is_none(), "job {k}: {:?}", x.error);
        assert_eq!(actions(x), actions(y), "job {k}");
        let (tx, ty) = (
            x.trajectory.as_ref().unwrap(),
            y.trajectory.as_ref().unwrap(),
        );
        assert_eq!(tx.meta.scenario, jobs[k].scenario);
        assert_eq!(tx.steps.last().unwrap().obs, ty.steps.last().unwrap().obs);
    }
    assert_ne!(actions(&alone[0]), actions(&alone[1]));
    // Canceled before the first policy call of the batch: nothing is played.
    let err = play(&cat, &jobs, &base, None, opts(3, 2), &|| true, &mut |_| {});
    assert!(matches!(err, Err(dexfly_flywheel::Error::Canceled)));
}
