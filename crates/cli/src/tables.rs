//! `dexfly tables --runs DIR...`: the paper's Tables 1–4 (and the ablations) from run
//! directories, each cell beside the paper's figure, as Markdown (stdout, and `tables.md` with
//! `--out`) and JSON (`tables.json` with `--out`; the `--json` line).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use dexfly_flywheel::tables;
use serde_json::json;

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// Run directories (each holds a report.json), or folders searched for them (baseline runs
    /// under `baselines/` included). Runs of the same kind, task and preset are repeats of a cell.
    #[arg(long, num_args = 1.., required = true)]
    runs: Vec<PathBuf>,
    /// Which preset's runs to tabulate (default: the preset most runs have).
    #[arg(long)]
    preset: Option<String>,
    /// Also write tables.md and tables.json here.
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let runs = tables::find_runs(&args.runs).context("reading the run reports")?;
    let t = tables::build(&runs, args.preset.as_deref())?;
    let written = match &args.out {
        Some(out) => Some(
            tables::write(&t, out).with_context(|| format!("writing into {}", out.display()))?,
        ),
        None => None,
    };
    if args.json {
        let mut v = serde_json::to_value(&t)?;
        if let Some((md, js)) = &written {
            v["files"] = json!({ "markdown": md, "json": js });
        }
        println!("{v}");
    } else {
        print!("{}", tables::markdown(&t));
        if let Some((md, js)) = &written {
            eprintln!("wrote {} and {}", md.display(), js.display());
        }
    }
    Ok(())
}
