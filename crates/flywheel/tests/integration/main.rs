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

mod checks;
mod pipeline;
