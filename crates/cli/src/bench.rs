//! `dexfly bench`: wall-clock figures for BENCHMARKS.md. Single-threaded by construction (one
//! world at a time), so the numbers are per core.

use std::time::Instant;

use anyhow::Result;
use clap::ValueEnum;
use dexfly_core::Task;
use dexfly_sim::episode::replay;
use dexfly_sim::world::SimConfig;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum What {
    /// Physics and control steps per second, and seconds per successful seed replay, per task.
    Sim,
    /// Trajectory file read + decode speed.
    Dataset,
    /// Camera frames per second per core, per task scene (224², the task's default camera).
    Render,
    All,
}

pub fn bar(len: u64, msg: &'static str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    b.set_message(msg);
    b
}

pub fn run(what: What, json: bool) -> Result<()> {
    let mut out = serde_json::Map::new();
    if matches!(what, What::Sim | What::All) {
        out.insert("sim".into(), bench_sim(json)?);
    }
    if matches!(what, What::Dataset | What::All) {
        out.insert("dataset".into(), bench_dataset(json)?);
    }
    if matches!(what, What::Render | What::All) {
        out.insert("render".into(), bench_render(json)?);
    }
    if json {
        println!("{}", serde_json::Value::Object(out));
    }
    Ok(())
}

fn bench_sim(json: bool) -> Result<serde_json::Value> {
    let cat = Catalog::bundled()?;
    let cfg = SimConfig::default();
    let mut per_task = serde_json::Map::new();
    let b = bar(Task::ALL.len() as u64, "bench sim");
    for task in Task::ALL {
        let seed = dexfly_sim::seed::record_seed(&cat, task, 0, cfg)?;
        // Best of 3 replays: the figure is the machine's speed, not its noise.
        let mut best = f64::INFINITY;
        let mut rep = None;
        for _ in 0..3 {
            let t0 = Instant::now();
            let r = replay(&cat, &seed, cfg)?;
            best = best.min(t0.elapsed().as_secs_f64());
            rep = Some(r);
        }
        let r = rep.expect("three replays ran");
        let fig = json!({
            "success": r.success,
            "control_steps": r.steps,
            "physics_steps": r.physics_steps,
            "physics_steps_per_s": r.physics_steps as f64 / best,
            "control_steps_per_s": r.steps as f64 / best,
            "wall_s_per_successful_replay": if r.success { best } else { f64::NAN },
        });
        if !json {
            println!(
                "{:<9} physics {:>7.0} steps/s  control {:>6.1} steps/s  replay {:.2} s ({} steps, {})",
                task.as_str(),
                fig["physics_steps_per_s"].as_f64().unwrap_or(0.0),
                fig["control_steps_per_s"].as_f64().unwrap_or(0.0),
                best,
                r.steps,
                if r.success { "success" } else { "FAILED" }
            );
        }
        per_task.insert(task.as_str().into(), fig);
        b.inc(1);
    }
    b.finish_and_clear();
    Ok(serde_json::Value::Object(per_task))
}

fn bench_dataset(json: bool) -> Result<serde_json::Value> {
    let cat = Catalog::bundled()?;
    let traj = dexfly_sim::seed::record_seed(&cat, Task::Grasp, 0, SimConfig::default())?;
    let dir = std::env::temp_dir().join(format!("dexfly-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("grasp.mcap");
    let t0 = Instant::now();
    let written = dexfly_dataset::write_trajectory(&path, &traj)?;
    let write_s = t0.elapsed().as_secs_f64();
    let bytes = std::fs::read(&path)?;
    let reps = 20;
    let t0 = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(dexfly_dataset::read_bytes(&bytes)?);
    }
    let read_s = t0.elapsed().as_secs_f64() / reps as f64;
    std::fs::remove_dir_all(&dir).ok();
    let mb = written.size_bytes as f64 / 1e6;
    let fig = json!({
        "file_bytes": written.size_bytes,
        "steps": traj.steps.len(),
        "write_s": write_s,
        "read_mb_per_s": mb / read_s,
        "read_steps_per_s": traj.steps.len() as f64 / read_s,
    });
    if !json {
        println!(
            "dataset: {} steps, {} bytes; read+decode {:.1} MB/s, {:.0} steps/s",
            traj.steps.len(),
            written.size_bytes,
            mb / read_s,
            traj.steps.len() as f64 / read_s
        );
    }
    Ok(fig)
}

use dexfly_sim::catalog::Catalog;

/// Frames/s on one thread for each task's seed scene, over every step of the seed (so the arm
/// moves through the image), best of 3 passes.
fn bench_render(json: bool) -> Result<serde_json::Value> {
    use dexfly_render::{CameraCatalog, RenderOptions, Scene, render};
    let cat = Catalog::bundled()?;
    let cams = CameraCatalog::bundled();
    let mut per_task = serde_json::Map::new();
    let b = bar(Task::ALL.len() as u64, "bench render");
    for task in Task::ALL {
        let seed = dexfly_sim::seed::record_seed(&cat, task, 0, SimConfig::default())?;
        let scene = Scene::new(&seed.meta.scene, &seed.meta.frame_names)?;
        let look = cat.env(seed.meta.scenario.env_id)?.look;
        let name = cams.names(task)[0];
        let size = cams.image_size;
        let cam = cams.camera(task, name, seed.meta.scenario.env_id, size)?;
        let opts = RenderOptions::default();
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t0 = Instant::now();
            for s in &seed.steps {
                std::hint::black_box(render(&scene, &s.frames, &look, &cam, &opts)?);
            }
            best = best.min(t0.elapsed().as_secs_f64());
        }
        let fps = seed.steps.len() as f64 / best;
        if !json {
            println!(
                "{:<9} camera {name:<6} {size}x{size}  {fps:>6.0} frames/s per core ({} triangles)",
                task.as_str(),
                scene.triangles()
            );
        }
        per_task.insert(
            task.as_str().into(),
            json!({"camera": name, "image_size": size, "frames": seed.steps.len(),
                   "triangles": scene.triangles(), "frames_per_s_per_core": fps}),
        );
        b.inc(1);
    }
    b.finish_and_clear();
    Ok(serde_json::Value::Object(per_task))
}
