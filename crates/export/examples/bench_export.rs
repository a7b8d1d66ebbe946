//! Export throughput without building the whole CLI (libtorch, rapier): the same library call as
//! `dexfly export`. `cargo run --release -p dexfly-export --example bench_export -- DATASET
//! lerobot|hdf5 OUT [THREADS]` prints the `ExportReport` as one JSON line.

use std::path::Path;
use std::process::ExitCode;

use dexfly_export::{ExportOptions, Format, export};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [dataset, format, out, rest @ ..] = args.as_slice() else {
        eprintln!("usage: bench_export DATASET lerobot|hdf5 OUT [THREADS]");
        return ExitCode::FAILURE;
    };
    let format: Format = match format.parse() {
        Ok(f) => f,
        Err(e) => {
            eprintln!("bench_export: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut options = ExportOptions::default();
    if let Some(t) = rest.first().and_then(|t| t.parse().ok()) {
        options.threads = t;
    }
    match export(
        Path::new(dataset),
        format,
        Path::new(out),
        &options,
        &|_, _| {},
    ) {
        Ok(report) => {
            println!("{}", serde_json::to_string(&report).unwrap_or_default());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("bench_export: {e}");
            ExitCode::FAILURE
        }
    }
}
