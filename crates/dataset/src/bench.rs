//! Read and write throughput for `dexfly bench`. Megabytes are 10^6 bytes of the file as stored
//! (compressed); steps are control steps.

use std::time::{Duration, Instant};

use serde::Serialize;

use dexfly_core::Trajectory;

use crate::{Result, read_bytes, write_bytes};

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchFigures {
    /// Size of one file, bytes.
    pub file_bytes: u64,
    /// Steps in one file.
    pub steps: u64,
    /// How many times the file was read (or written).
    pub iterations: u32,
    /// Total wall time, seconds.
    pub seconds: f64,
    pub mb_per_s: f64,
    pub steps_per_s: f64,
}

fn figures(file_bytes: usize, steps: usize, iterations: u32, elapsed: Duration) -> BenchFigures {
    let seconds = elapsed.as_secs_f64().max(1e-9);
    let n = f64::from(iterations);
    BenchFigures {
        file_bytes: file_bytes as u64,
        steps: steps as u64,
        iterations,
        seconds,
        mb_per_s: file_bytes as f64 * n / 1e6 / seconds,
        steps_per_s: steps as f64 * n / seconds,
    }
}

/// Decodes and validates `bytes` (a whole trajectory file) `iterations` times (at least once).
pub fn bench_read(bytes: &[u8], iterations: u32) -> Result<BenchFigures> {
    let iterations = iterations.max(1);
    let steps = read_bytes(bytes)?.steps.len();
    let start = Instant::now();
    for _ in 0..iterations {
        std::hint::black_box(read_bytes(std::hint::black_box(bytes))?);
    }
    Ok(figures(bytes.len(), steps, iterations, start.elapsed()))
}

/// Validates and encodes `traj` in memory `iterations` times (at least once); no disk I/O.
pub fn bench_write(traj: &Trajectory, iterations: u32) -> Result<BenchFigures> {
    let iterations = iterations.max(1);
    let len = write_bytes(traj)?.len();
    let start = Instant::now();
    for _ in 0..iterations {
        std::hint::black_box(write_bytes(std::hint::black_box(traj))?);
    }
    Ok(figures(len, traj.steps.len(), iterations, start.elapsed()))
}
