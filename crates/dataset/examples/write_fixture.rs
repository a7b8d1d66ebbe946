//! Writes a deterministic synthetic grasp trajectory (default 50 steps) and prints, as one JSON
//! line, what an independent reader must find in it (used by tests/python/test_mcap_interop.py).
//! Usage: `write_fixture OUT.mcap [STEPS]`.

use std::process::ExitCode;

use dexfly_core::Task;
use dexfly_dataset::{STEP_TOPIC, synthetic_trajectory, write_trajectory};

/// The step whose values the interop test decodes and compares (or the last, if fewer).
const PROBE_STEP: usize = 7;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: write_fixture OUT.mcap [STEPS]");
        return ExitCode::from(2);
    };
    let steps = match args.next().map(|s| s.parse::<u32>()) {
        None => 50,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("write_fixture: STEPS must be a positive integer");
            return ExitCode::from(2);
        }
    };
    let traj = synthetic_trajectory(Task::Grasp, steps);
    let probe = PROBE_STEP.min(traj.steps.len() - 1);
    let written = match write_trajectory(&path, &traj) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("write_fixture: {e}");
            return ExitCode::FAILURE;
        }
    };
    let step = &traj.steps[probe];
    let expected = serde_json::json!({
        "path": written.path,
        "size_bytes": written.size_bytes,
        "sha256": written.sha256,
        "task": traj.meta.task,
        "steps": traj.steps.len(),
        "step_topic": STEP_TOPIC,
        "frame_names": traj.meta.frame_names,
        "scene_objects": traj.meta.scene.len(),
        "probe": {
            "index": probe,
            "t": step.t,
            "log_time_ns": (f64::from(step.t) * 1e9).round() as u64,
            "obs": step.obs.to_vec(),
            "action": step.action.to_vec(),
            "reward": step.reward,
            "success": step.success,
            "first_frame": step.frames[0].to_array(),
        },
    });
    println!("{expected}");
    ExitCode::SUCCESS
}
