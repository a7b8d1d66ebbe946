//! The paper's Tables 1–4 from run directories (`dexfly tables --runs DIR...`, the service's
//! `tables` job): every `report.json` found is one whole run; runs of the same kind, task and
//! preset are repeats of one cell, which shows the mean over them, the std across them (or,
//! for a single run, the std over its evaluation runs, marked so) and how many runs stand behind
//! it, beside the paper's figure (`assets/paper/tables.json`).
//!
//! Reports are read loosely (only the fields the tables use, each optional), so reports written
//! by older or newer code still load; a report that does not parse is an error naming its file.

pub(crate) mod markdown;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dexfly_core::Task;
use serde::{Deserialize, Serialize};

pub use markdown::markdown;

use crate::metrics::Interval;
use crate::plan::RunKind;
use crate::{Error, Result};

/// The paper's figures, as data.
const PAPER: &str = include_str!("../../../../assets/paper/tables.json");

/// The fields of `report.json` the tables read.
#[derive(Debug, Clone, Deserialize)]
struct ReportView {
    kind: RunKind,
    task: Task,
    preset: String,
    #[serde(default)]
    complete: bool,
    #[serde(default)]
    run_seed: u64,
    #[serde(default)]
    oep_seed: u64,
    #[serde(default)]
    oep_seen_in_training: Option<usize>,
    #[serde(default)]
    wall_s: f64,
    #[serde(default)]
    iterations: Vec<IterView>,
}

#[derive(Debug, Clone, Deserialize)]
struct IterView {
    iteration: usize,
    o: usize,
    e: usize,
    p: usize,
    configs: usize,
    trajectories: usize,
    sr_to_base: Option<f64>,
    sr_to_combined: Option<f64>,
    sr_oep_mean: Option<f64>,
    sr_oep_std: Option<f64>,
    /// 95 % bootstrap interval over configurations (reports since issue 17).
    #[serde(default)]
    sr_oep_ci95: Option<Interval>,
    gen_success_rate: Option<f64>,
    seconds_per_trajectory: Option<f64>,
}

/// One run directory's report, as the tables use it.
#[derive(Debug, Clone)]
pub struct RunEntry {
    pub path: PathBuf,
    report: ReportView,
}

/// Finds the runs under `roots`: each root is a run directory (it holds `report.json`) or a
/// directory searched for them (up to four levels down, baseline runs under `baselines/`
/// included; a stage marker `stages/report.json` is not a report).
pub fn find_runs(roots: &[PathBuf]) -> Result<Vec<RunEntry>> {
    let mut files = Vec::new();
    for root in roots {
        if !root.is_dir() {
            return Err(Error::Invalid(format!(
                "{} is not a directory (a run directory or a folder of them)",
                root.display()
            )));
        }
        let before = files.len();
        collect(root, 0, &mut files);
        if files.len() == before {
            return Err(Error::NoData(format!(
                "no report.json under {} (is it a run directory?)",
                root.display()
            )));
        }
    }
    files.sort();
    files.dedup();
    files
        .into_iter()
        .map(|f| {
            let text = std::fs::read_to_string(&f).map_err(|e| io_err(&f, e))?;
            let report: ReportView = serde_json::from_str(&text)
                .map_err(|e| crate::corrupt(&f, format!("not a run report: {e}")))?;
            let path = f.parent().unwrap_or(Path::new(".")).to_owned();
            Ok(RunEntry { path, report })
        })
        .collect()
}

fn collect(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) {
    let report = dir.join("report.json");
    if report.is_file() && dir.file_name().is_none_or(|n| n != "stages") {
        out.push(report);
    }
    if depth >= 4 {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut subdirs: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    subdirs.sort();
    for d in subdirs {
        let skip = d
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n == "stages" || n == "trajectories" || n.starts_with('.'));
        if !skip {
            collect(&d, depth + 1, out);
        }
    }
}

/// A figure over whole runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    pub mean: f64,
    /// Across whole runs when `runs ≥ 2`; for one run, over its evaluation runs (`std_over`).
    pub std: Option<f64>,
    /// `runs` (whole runs) or `evaluation_runs` (one run's 5 evaluation runs).
    pub std_over: &'static str,
    /// Whole runs behind the cell.
    pub runs: usize,
    pub per_run: Vec<f64>,
    /// One run's 95 % bootstrap interval over configurations (SR on `T_OEP`, when recorded).
    pub ci95: Option<Interval>,
}

impl Cell {
    /// `values` one per run; `inner_std` the single run's own std, used when there is one run.
    fn over(values: &[f64], inner_std: Option<f64>) -> Option<Cell> {
        if values.is_empty() {
            return None;
        }
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let (std, std_over) = if n >= 2 {
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            (Some(var.sqrt()), "runs")
        } else {
            (inner_std, "evaluation_runs")
        };
        Some(Cell {
            mean,
            std,
            std_over,
            runs: n,
            per_run: values.to_vec(),
            ci95: None,
        })
    }

    /// With the single run's bootstrap interval (only a one-run cell has one).
    fn with_ci(mut self, ci: Option<Interval>) -> Cell {
        if self.runs == 1 {
            self.ci95 = ci;
        }
        self
    }
}

/// The paper's figure of a cell: mean and std (fractions for rates).
pub type Paper = Option<(f64, f64)>;

/// One row of Table 1.
#[derive(Debug, Clone, Serialize)]
pub struct Table1Row {
    pub task: Task,
    pub iteration: usize,
    pub o: Option<Cell>,
    pub e: Option<Cell>,
    pub p: Option<Cell>,
    pub configs: Option<Cell>,
    pub trajectories: Option<Cell>,
    pub sr_to_base: Option<Cell>,
    pub sr_to_combined: Option<Cell>,
    pub sr_oep: Option<Cell>,
    pub paper: serde_json::Value,
}

/// A method × task cell of Tables 2–4 and the ablations.
#[derive(Debug, Clone, Serialize)]
pub struct MethodCell {
    pub kind: RunKind,
    pub task: Task,
    pub sr_oep: Option<Cell>,
    pub gen_success_rate: Option<Cell>,
    pub seconds_per_trajectory: Option<Cell>,
    /// Distinct objects in the final dataset.
    pub objects: Option<Cell>,
    pub wall_s: Option<Cell>,
    pub paper_sr_oep: Paper,
    pub paper_gen_success_rate: Option<f64>,
    /// The `T_OEP` seeds of its runs (cells compare only on the same set).
    pub oep_seeds: Vec<u64>,
}

/// Every table, as `tables.json` holds them.
#[derive(Debug, Clone, Serialize)]
pub struct Tables {
    pub generator: String,
    pub preset: String,
    pub runs: Vec<RunListing>,
    pub table1: Vec<Table1Row>,
    /// Table 2 (SR on `T_OEP`), Table 3 (generation SR), Table 4 (time) and the ablations, one
    /// cell per (kind, task) present.
    pub methods: Vec<MethodCell>,
    pub paper: serde_json::Value,
    /// Lines a reader must know (runs skipped, sets that differ, leaks).
    pub notes: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RunListing {
    pub path: String,
    pub kind: RunKind,
    pub task: Task,
    pub preset: String,
    pub run_seed: u64,
    pub oep_seed: u64,
    pub complete: bool,
    pub wall_s: f64,
    pub oep_seen_in_training: Option<usize>,
}

/// Builds the tables from `runs` of one preset (`preset`; `None`: the preset most runs have).
pub fn build(runs: &[RunEntry], preset: Option<&str>) -> Result<Tables> {
    let paper: serde_json::Value = serde_json::from_str(PAPER)
        .map_err(|e| crate::corrupt(Path::new("assets/paper/tables.json"), e))?;
    let mut notes = Vec::new();
    let preset = match preset {
        Some(p) => p.to_owned(),
        None => {
            let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
            for r in runs {
                *counts.entry(r.report.preset.as_str()).or_default() += 1;
            }
            counts
                .into_iter()
                .max_by_key(|&(p, n)| (n, p == "paper"))
                .map(|(p, _)| p.to_owned())
                .ok_or_else(|| Error::NoData("no runs".into()))?
        }
    };
    let mut groups: BTreeMap<(Task, String), Vec<&RunEntry>> = BTreeMap::new();
    for r in runs {
        if r.report.preset != preset {
            notes.push(format!(
                "{}: a {} preset run, left out (tables of the {preset} preset)",
                r.path.display(),
                r.report.preset
            ));
            continue;
        }
        if !r.report.complete {
            notes.push(format!(
                "{}: not complete, left out (resume it first)",
                r.path.display()
            ));
            continue;
        }
        if let Some(n) = r.report.oep_seen_in_training.filter(|&n| n > 0) {
            notes.push(format!(
                "{}: {n} T_OEP configurations were seen in training: its T_OEP figures are not held out",
                r.path.display()
            ));
        }
        groups
            .entry((r.report.task, r.report.kind.as_str().to_owned()))
            .or_default()
            .push(r);
    }
    if groups.is_empty() {
        return Err(Error::NoData(format!(
            "no complete {preset} preset run among {} report(s)",
            runs.len()
        )));
    }

    let mut table1 = Vec::new();
    let mut methods = Vec::new();
    for ((task, _), group) in &groups {
        let kind = group[0].report.kind;
        if kind == RunKind::Flywheel {
            let iters = group
                .iter()
                .map(|r| r.report.iterations.len())
                .max()
                .unwrap_or(0);
            for i in 1..=iters {
                let rows: Vec<&IterView> = group
                    .iter()
                    .filter_map(|r| r.report.iterations.iter().find(|it| it.iteration == i))
                    .collect();
                let count = |f: fn(&IterView) -> usize| {
                    Cell::over(
                        &rows.iter().map(|it| f(it) as f64).collect::<Vec<_>>(),
                        None,
                    )
                };
                let rate = |f: fn(&IterView) -> Option<f64>| {
                    Cell::over(
                        &rows.iter().filter_map(|it| f(it)).collect::<Vec<_>>(),
                        None,
                    )
                };
                let sr_oep = Cell::over(
                    &rows
                        .iter()
                        .filter_map(|it| it.sr_oep_mean)
                        .collect::<Vec<_>>(),
                    rows.first().and_then(|it| it.sr_oep_std),
                );
                table1.push(Table1Row {
                    task: *task,
                    iteration: i,
                    o: count(|it| it.o),
                    e: count(|it| it.e),
                    p: count(|it| it.p),
                    configs: count(|it| it.configs),
                    trajectories: count(|it| it.trajectories),
                    sr_to_base: rate(|it| it.sr_to_base),
                    sr_to_combined: rate(|it| it.sr_to_combined),
                    sr_oep,
                    paper: paper["table1"][task.as_str()]
                        .as_array()
                        .and_then(|rows| rows.iter().find(|r| r["iteration"] == i))
                        .cloned()
                        .unwrap_or(serde_json::Value::Null),
                });
            }
        }
        let last: Vec<&IterView> = group
            .iter()
            .filter_map(|r| r.report.iterations.last())
            .collect();
        let vals = |f: fn(&IterView) -> Option<f64>| {
            last.iter().filter_map(|it| f(it)).collect::<Vec<f64>>()
        };
        let mut oep_seeds: Vec<u64> = group.iter().map(|r| r.report.oep_seed).collect();
        oep_seeds.sort_unstable();
        oep_seeds.dedup();
        let pair =
            |v: &serde_json::Value| -> Paper { Some((v.get(0)?.as_f64()?, v.get(1)?.as_f64()?)) };
        methods.push(MethodCell {
            kind,
            task: *task,
            sr_oep: Cell::over(
                &vals(|it| it.sr_oep_mean),
                last.first().and_then(|it| it.sr_oep_std),
            )
            .map(|c| c.with_ci(last.first().and_then(|it| it.sr_oep_ci95))),
            gen_success_rate: Cell::over(&vals(|it| it.gen_success_rate), None),
            seconds_per_trajectory: Cell::over(&vals(|it| it.seconds_per_trajectory), None),
            objects: Cell::over(&last.iter().map(|it| it.o as f64).collect::<Vec<_>>(), None),
            wall_s: Cell::over(
                &group.iter().map(|r| r.report.wall_s).collect::<Vec<_>>(),
                None,
            ),
            paper_sr_oep: pair(&paper["table2"][kind.as_str()][task.as_str()]),
            paper_gen_success_rate: paper["table3"][kind.as_str()][task.as_str()].as_f64(),
            oep_seeds,
        });
    }
    for task in Task::ALL {
        let seeds: Vec<&Vec<u64>> = methods
            .iter()
            .filter(|m| m.task == task)
            .map(|m| &m.oep_seeds)
            .collect();
        if seeds.windows(2).any(|w| w[0] != w[1]) {
            notes.push(format!(
                "{task}: the methods were not all evaluated on the same T_OEP (oep seeds differ): \
                 their SRs are listed but are not a like-for-like comparison"
            ));
        }
    }
    let mut listing: Vec<RunListing> = runs
        .iter()
        .map(|r| RunListing {
            path: r.path.display().to_string(),
            kind: r.report.kind,
            task: r.report.task,
            preset: r.report.preset.clone(),
            run_seed: r.report.run_seed,
            oep_seed: r.report.oep_seed,
            complete: r.report.complete,
            wall_s: r.report.wall_s,
            oep_seen_in_training: r.report.oep_seen_in_training,
        })
        .collect();
    listing.sort_by(|a, b| {
        (a.task, a.kind.as_str(), a.run_seed).cmp(&(b.task, b.kind.as_str(), b.run_seed))
    });
    Ok(Tables {
        generator: format!("dexfly-flywheel {}", env!("CARGO_PKG_VERSION")),
        preset,
        runs: listing,
        table1,
        methods,
        paper,
        notes,
    })
}

fn io_err(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Writes `tables.md` and `tables.json` into `out` (created if needed, each file atomically).
pub fn write(tables: &Tables, out: &Path) -> Result<(PathBuf, PathBuf)> {
    std::fs::create_dir_all(out).map_err(|e| io_err(out, e))?;
    let md = out.join("tables.md");
    let json = out.join("tables.json");
    dexfly_infra::fs::write_atomic(&md, markdown(tables).as_bytes()).map_err(|e| io_err(&md, e))?;
    dexfly_infra::fs::write_json(&json, tables).map_err(|e| io_err(&json, e))?;
    Ok((md, json))
}

#[cfg(test)]
mod tests;
