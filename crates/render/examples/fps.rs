//! Frames per second of the renderer on the bundled seeds, one core (`threads: 1`), 224 × 224,
//! measured the way `dexfly bench render` does: each task's policy camera in the seed's own
//! environment, every step of the seed in order, best of 3 passes.
//!
//! `cargo run --release -p dexfly-render --example fps [-- [passes] [--all]]`; `--all` adds
//! every camera of each task (the wrist cameras move every step) in environments 0 and 1
//! (1: a textured background).

use std::path::PathBuf;
use std::time::Instant;

use dexfly_core::{EnvId, Look, Task, Trajectory};
use dexfly_render::{CameraCatalog, RenderOptions, Scene, render};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let all = args.iter().any(|a| a == "--all");
    let passes: usize = args
        .iter()
        .find(|a| *a != "--all")
        .map_or(3, |a| a.parse().expect("passes: a number"));
    let envs: serde_json::Value =
        serde_json::from_str(include_str!("../../../assets/environments.json")).unwrap();
    let look_of = |id: EnvId| -> Look {
        let e = envs["environments"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["id"].as_u64() == Some(u64::from(id.0)))
            .expect("environment in the catalog");
        serde_json::from_value(e["look"].clone()).unwrap()
    };
    let cams = CameraCatalog::bundled();
    let size = cams.image_size;
    for task in Task::ALL {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/seeds")
            .join(format!("{}.mcap", task.as_str()));
        let traj = dexfly_dataset::read_trajectory(path).unwrap();
        let scene = Scene::new(&traj.meta.scene, &traj.meta.frame_names).unwrap();
        let env = traj.meta.scenario.env_id;
        let mut runs = vec![(cams.names(task)[0], env)];
        if all {
            runs = [EnvId(0), EnvId(1)]
                .into_iter()
                .flat_map(|e| cams.names(task).into_iter().map(move |n| (n, e)))
                .collect();
        }
        for (name, env) in runs {
            let fps = measure(&traj, &scene, &look_of(env), &cams, name, env, size, passes);
            println!(
                "{:<9} camera {name:<10} env {:>2} {size}x{size}  {fps:>6.0} frames/s per core  ({:.2} ms/frame, {} steps, {} triangles)",
                task.as_str(),
                env.0,
                1e3 / fps,
                traj.steps.len(),
                scene.triangles(),
            );
        }
    }
}

/// Frames per second over every step of `traj`, best of `passes`.
fn measure(
    traj: &Trajectory,
    scene: &Scene,
    look: &Look,
    cams: &CameraCatalog,
    name: &str,
    env: EnvId,
    size: u32,
    passes: usize,
) -> f64 {
    let cam = cams.camera(traj.meta.task, name, env, size).unwrap();
    let opts = RenderOptions::default();
    let mut best = f64::INFINITY;
    for _ in 0..passes {
        let t0 = Instant::now();
        for s in &traj.steps {
            std::hint::black_box(render(scene, &s.frames, look, &cam, &opts).unwrap());
        }
        best = best.min(t0.elapsed().as_secs_f64());
    }
    traj.steps.len() as f64 / best
}
