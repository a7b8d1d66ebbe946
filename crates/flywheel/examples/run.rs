//! `cargo run --release -p dexfly-flywheel --example run -- TASK PRESET SEED.mcap OUT [ITERATIONS]`:
//! the pipeline without the CLI's other dependencies (the export crate's arrow/parquet take
//! minutes to build in release). Prints one progress line per stage change and the report's
//! per-iteration figures as JSON at the end. `dexfly flywheel` is the user-facing command.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use dexfly_flywheel::{FlywheelConfig, Hooks, Progress, RunKind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 4 {
        return Err("usage: run TASK PRESET SEED.mcap OUT [ITERATIONS] [KIND]".into());
    }
    dexfly_policy::set_torch_threads(1);
    let task = a[0].parse()?;
    let preset = a[1].parse()?;
    let kind: RunKind = a.get(5).map_or(Ok(RunKind::Flywheel), |k| k.parse())?;
    let mut cfg = FlywheelConfig::preset(task, kind, preset);
    if let Some(n) = a.get(4) {
        cfg.iterations = n.parse()?;
    }
    // DEXFLY_AEP_OBJECTS=collected runs the paper's loop (see `AepObjects`).
    if let Ok(o) = std::env::var("DEXFLY_AEP_OBJECTS") {
        cfg.aep_objects = o.parse()?;
    }
    let t0 = Instant::now();
    let last: Mutex<String> = Mutex::new(String::new());
    let progress = |p: &Progress| {
        let key = format!("iter {} {}", p.iteration, p.stage);
        let mut l = last.lock().unwrap();
        if *l != key {
            eprintln!(
                "[{:7.1} s] {key}{}",
                t0.elapsed().as_secs_f64(),
                if p.skipped { " (done earlier)" } else { "" }
            );
            *l = key;
        }
    };
    let hooks = Hooks {
        progress: &progress,
        cancel: &|| false,
    };
    let cat = Arc::new(dexfly_sim::catalog::Catalog::bundled()?);
    let rep = dexfly_flywheel::run(
        cat,
        &cfg,
        &PathBuf::from(&a[2]),
        &PathBuf::from(&a[3]),
        &hooks,
    )?;
    for it in &rep.iterations {
        println!(
            "{}",
            serde_json::json!({
                "iteration": it.iteration, "o": it.o, "e": it.e, "p": it.p,
                "configs": it.configs, "trajectories": it.trajectories,
                "sr_to_base": it.sr_to_base, "sr_to_combined": it.sr_to_combined,
                "sr_oep_mean": it.sr_oep_mean, "sr_oep_std": it.sr_oep_std,
                "gen_success_rate": it.gen_success_rate,
                "seconds_per_trajectory": it.seconds_per_trajectory,
                "joint_diff_rad": it.joint_diff_rad, "rnr": it.rnr, "wall_s": it.wall_s,
            })
        );
    }
    println!(
        "{}",
        serde_json::json!({"wall_s": t0.elapsed().as_secs_f64(), "stage_wall_s": rep.wall_s})
    );
    Ok(())
}
