//! Read/write throughput of trajectory files on a synthetic trajectory (default: 500 grasp
//! steps). `cargo run --release -p dexfly-dataset --example bench_read -- [STEPS] [TASK]`
//! prints one JSON line with the figures.

use std::process::ExitCode;

use dexfly_core::Task;
use dexfly_dataset::{bench_read, bench_write, synthetic_trajectory, write_bytes};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let steps: u32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(500);
    let task: Task = args
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or(Task::Grasp);
    let traj = synthetic_trajectory(task, steps);
    let run = || -> dexfly_dataset::Result<serde_json::Value> {
        let bytes = write_bytes(&traj)?;
        // About two seconds each on a laptop-class core.
        let read = bench_read(&bytes, 200)?;
        let write = bench_write(&traj, 100)?;
        Ok(serde_json::json!({ "task": task, "steps": steps, "read": read, "write": write }))
    };
    match run() {
        Ok(v) => {
            println!("{v}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("bench_read: {e}");
            ExitCode::FAILURE
        }
    }
}
