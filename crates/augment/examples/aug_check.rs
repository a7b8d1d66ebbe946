//! Development check: record a task's scripted seed in memory and run A_EP on it with the paper
//! preset, as `dexfly augment` does with a bundled seed, without building the CLI (no libtorch).
//! `cargo run --release -p dexfly-augment --example aug_check -- <task> <scenarios> [new-objects K] [max_tries]`
//! With `AUG_SOURCE=<file.mcap>` the source is read from that file instead (as the CLI does).
//! With `new K`, every one of the K objects most similar to the seed's is tried once in the seed's
//! environment and pose (the replay-only baseline). Prints one line per attempt, then the figures.
use dexfly_augment::{AugmentConfig, Augmentor, SourceDemo, curriculum};
use dexfly_core::Task;
use dexfly_sim::catalog::Catalog;
use dexfly_sim::world::SimConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let task: Task = args.get(1).map_or(Ok(Task::Pour), |s| s.parse())?;
    let scenarios: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(24);
    let new_k: Option<usize> = (args.get(3).map(String::as_str) == Some("new"))
        .then(|| args.get(4).and_then(|s| s.parse().ok()))
        .flatten();
    let max_tries: Option<u32> = args.get(5).and_then(|s| s.parse().ok());
    let cat = Catalog::bundled()?;
    let t0 = std::time::Instant::now();
    let seed = dexfly_sim::seed::record_seed(&cat, task, 0, SimConfig::default())?;
    println!(
        "seed: success {} length {} ({:.1} s)",
        seed.meta.success,
        seed.steps.len(),
        t0.elapsed().as_secs_f64()
    );
    let src = match std::env::var("AUG_SOURCE") {
        Ok(path) => SourceDemo::from_file(path)?,
        Err(_) => SourceDemo::from_trajectory(seed)?,
    };
    let object = src.scenario().object_id.clone();
    let mut cfg = AugmentConfig::paper();
    cfg.scenarios = scenarios;
    if let Some(k) = new_k {
        cfg.factors.objects = curriculum::new_objects(&cat, task, &object, k)?;
        cfg.factors.envs = curriculum::first_envs(&cat, 1);
        cfg.factors.poses = curriculum::near_poses(&cat, task, 1);
        cfg.scenarios = cfg.factors.objects.len();
        cfg.max_tries = 1;
        cfg.successes_per_scenario = 1;
    }
    if let Some(n) = max_tries {
        cfg.max_tries = n;
        cfg.successes_per_scenario = cfg.successes_per_scenario.min(n);
    }
    let aug = Augmentor::new(&cat, task, vec![src], cfg)?;
    let out = std::env::temp_dir().join(format!("aug-check-{task}-{}", std::process::id()));
    let outcome = aug.run_detailed(&out, &|_| {})?;
    for a in &outcome.attempts {
        println!(
            "scenario {:2} try {} {} env {:2} pose {:2} ok {} steps {}",
            a.scenario_index, a.try_index, a.object_id, a.env_id.0, a.pose_id.0, a.success, a.steps
        );
    }
    let r = &outcome.report;
    println!(
        "{task}: {}/{} = {:.3}, scenarios failed {}/{}, wall {:.0} s",
        r.successes,
        r.attempts,
        r.generation_success_rate,
        r.scenarios_failed,
        r.scenarios,
        r.wall_s
    );
    for c in &r.per_category {
        println!("  {} {}/{}", c.category, c.successes, c.attempts);
    }
    std::fs::remove_dir_all(&out)?;
    Ok(())
}
