//! The run's report: `report.json` (per-iteration figures in the paper's Table 1 shape, the
//! evaluation sets, config and seeds, every trajectory file) and a self-contained `report.html`
//! with the tables and hand-written inline SVG plots. Baseline runs placed under
//! `<run>/baselines/<kind>/` are picked up as the comparison rows (Tables 2–4).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use dexfly_augment::ScenarioSpec;
use serde::{Deserialize, Serialize};

use crate::evalset::SetResult;
use crate::metrics::FileEntry;
use crate::pipeline::{
    BaseOut, DatasetOut, EvalObjectsOut, EvalOepOut, ResidualOut, Runner, Stage, config_hash,
};
use crate::plan::{FlywheelConfig, RunKind};
use crate::rundir::{self, read_json};
use crate::{Error, Result};

/// One row of Table 1 plus the paper's appendix figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationReport {
    pub iteration: usize,
    pub o: usize,
    pub e: usize,
    pub p: usize,
    pub configs: usize,
    pub trajectories: usize,
    /// SR of the base on `T_O(i)` (mean over runs); `None` when the iteration has no new objects.
    pub sr_to_base: Option<f64>,
    pub sr_to_base_std: Option<f64>,
    /// SR of base + residual on `T_O(i)`; `None` without a residual (iteration 1, ablations).
    pub sr_to_combined: Option<f64>,
    pub sr_to_combined_std: Option<f64>,
    /// SR of the combined policy (the base where there is no residual) on `T_OEP`.
    pub sr_oep_mean: Option<f64>,
    pub sr_oep_std: Option<f64>,
    /// Successes / attempts of the stages that generated D_i (rollouts and A_EP).
    pub gen_success_rate: Option<f64>,
    pub rollout_success_rate: Option<f64>,
    pub augment_success_rate: Option<f64>,
    /// Generation wall time per trajectory of D_i (s).
    pub seconds_per_trajectory: Option<f64>,
    pub joint_diff_rad: Option<f64>,
    pub rnr: Option<f64>,
    /// Set when a residual was trained but lowered the base's SR on `T_O(i)`: the iteration's
    /// policy (`T_OEP`, rollouts) is then the base alone, and this says why.
    #[serde(default)]
    pub residual_gate: Option<String>,
    pub new_objects: Vec<String>,
    pub to_base: Option<SetResult>,
    pub to_combined: Option<SetResult>,
    pub oep: Option<SetResult>,
    pub base_model: Option<String>,
    pub residual_model: Option<String>,
    pub base_train: Option<BaseOut>,
    pub residual_train: Option<ResidualOut>,
    /// Files of D_i, relative to the run directory.
    pub dataset: Vec<FileEntry>,
    /// Wall seconds of this iteration's stages (training, evaluation, generation of D_i).
    pub wall_s: f64,
}

/// Another run's headline, for the comparison tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparisonRow {
    pub kind: RunKind,
    pub label: String,
    pub sr_oep_mean: Option<f64>,
    pub sr_oep_std: Option<f64>,
    pub gen_success_rate: Option<f64>,
    pub trajectories: usize,
    pub configs: usize,
    /// Distinct objects in the run's final dataset (the paper's "objects successfully
    /// manipulated during data generation"); absent in reports written before it was added.
    #[serde(default)]
    pub objects: Option<usize>,
    /// Whether the run was evaluated on the same `T_OEP` (and task) as the run it is compared
    /// with; a row on another test set is listed, labelled, but is not a comparison.
    #[serde(default = "yes")]
    pub same_oep: bool,
    pub wall_s: f64,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    pub generator: String,
    pub kind: RunKind,
    pub task: dexfly_core::Task,
    pub preset: String,
    pub complete: bool,
    pub config: FlywheelConfig,
    pub config_hash: String,
    pub run_seed: u64,
    pub seed_sha256: String,
    pub seed_object: String,
    pub oep_seed: u64,
    pub oep: Vec<ScenarioSpec>,
    /// `T_OEP` configurations that also appear in some training dataset of the run.
    pub oep_seen_in_training: usize,
    pub iterations: Vec<IterationReport>,
    pub comparisons: Vec<ComparisonRow>,
    /// Sum of the stages' wall times (a resumed run counts each stage once).
    pub wall_s: f64,
    pub stages_done: Vec<String>,
}

impl RunReport {
    /// The run's figures as JSON (`dexfly flywheel --json`, a service job's result): per
    /// iteration o, e, p, configs, trajectories, the success rates, the generation success rate,
    /// seconds per trajectory, JointDiff and RNR; the comparison rows; stage wall time.
    pub fn figures(&self) -> serde_json::Value {
        use serde_json::json;
        let opt = |v: Option<f64>| v.map_or(serde_json::Value::Null, |x| json!(x));
        let iterations: Vec<_> = self
            .iterations
            .iter()
            .map(|i| {
                json!({
                    "iteration": i.iteration,
                    "o": i.o,
                    "e": i.e,
                    "p": i.p,
                    "configs": i.configs,
                    "trajectories": i.trajectories,
                    "sr_to_base": opt(i.sr_to_base),
                    "sr_to_combined": opt(i.sr_to_combined),
                    "sr_oep_mean": opt(i.sr_oep_mean),
                    "sr_oep_std": opt(i.sr_oep_std),
                    "gen_success_rate": opt(i.gen_success_rate),
                    "seconds_per_trajectory": opt(i.seconds_per_trajectory),
                    "joint_diff_rad": opt(i.joint_diff_rad),
                    "rnr": opt(i.rnr),
                    "residual_gate": i.residual_gate,
                })
            })
            .collect();
        json!({
            "kind": self.kind.as_str(),
            "task": self.task.as_str(),
            "preset": self.preset,
            "complete": self.complete,
            "iterations": iterations,
            "comparisons": self.comparisons.iter().map(|c| json!({
                "kind": c.kind.as_str(),
                "sr_oep_mean": opt(c.sr_oep_mean),
                "sr_oep_std": opt(c.sr_oep_std),
                "same_oep": c.same_oep,
            })).collect::<Vec<_>>(),
            "stage_wall_s": self.wall_s,
        })
    }

    /// The headline row for another run's comparison table.
    pub fn headline(&self) -> ComparisonRow {
        let last = self.iterations.last();
        ComparisonRow {
            kind: self.kind,
            // A run still going (or stopped) shows its latest iteration: say so.
            label: if self.complete {
                self.kind.label().to_string()
            } else {
                format!(
                    "{} (incomplete: iteration {} of {})",
                    self.kind.label(),
                    last.map_or(0, |i| i.iteration),
                    self.config.reported_iterations()
                )
            },
            sr_oep_mean: last.and_then(|i| i.sr_oep_mean),
            sr_oep_std: last.and_then(|i| i.sr_oep_std),
            gen_success_rate: last.and_then(|i| i.gen_success_rate),
            trajectories: last.map_or(0, |i| i.trajectories),
            configs: last.map_or(0, |i| i.configs),
            objects: last.map(|i| i.o),
            same_oep: true,
            wall_s: self.wall_s,
        }
    }
}

pub(crate) fn build(r: &Runner) -> Result<RunReport> {
    let mut iterations = Vec::new();
    let mut wall = 0.0;
    let warm: Option<crate::pipeline::DataOut> = r.marker(Stage::Warmup, 0);
    wall += warm.as_ref().map_or(0.0, |w| w.wall_s);
    let n_iter = r.cfg.reported_iterations();
    let mut training_configs = std::collections::BTreeSet::new();
    for i in 1..=n_iter {
        let Some(ds) = r.marker::<DatasetOut>(Stage::DatasetStats, i) else {
            break;
        };
        for f in &ds.files {
            training_configs.insert((f.object_id.clone(), f.env_id, f.pose_id));
        }
        let base: Option<BaseOut> = r.marker(Stage::TrainBase, i);
        let res: Option<ResidualOut> = r.marker(Stage::TrainResidual, i);
        let to: Option<EvalObjectsOut> = r.marker(Stage::EvalObjects, i);
        let oep: Option<EvalOepOut> = r.marker(Stage::EvalOep, i);
        let d = &ds.diversity;
        let to_combined = to.as_ref().and_then(|t| t.combined.clone());
        let oep_res = oep.as_ref().map(|o| o.result.clone());
        let rnr = to_combined
            .as_ref()
            .and_then(|c| c.rnr)
            .or_else(|| oep_res.as_ref().and_then(|o| o.rnr));
        let mut it_wall = ds.gen_wall_s + ds.wall_s;
        it_wall += base.as_ref().map_or(0.0, |b| b.wall_s);
        it_wall += res.as_ref().map_or(0.0, |b| b.wall_s);
        it_wall += to.as_ref().map_or(0.0, |b| b.wall_s);
        it_wall += oep.as_ref().map_or(0.0, |b| b.wall_s);
        // The warm-up's time is counted in D_1's generation time.
        wall += it_wall - if i == 1 { ds.gen_wall_s } else { 0.0 };
        iterations.push(IterationReport {
            iteration: i,
            o: d.o,
            e: d.e,
            p: d.p,
            configs: d.configs,
            trajectories: d.trajectories,
            sr_to_base: to.as_ref().map(|t| t.base.sr.mean),
            sr_to_base_std: to.as_ref().map(|t| t.base.sr.std),
            sr_to_combined: to_combined.as_ref().map(|c| c.sr.mean),
            sr_to_combined_std: to_combined.as_ref().map(|c| c.sr.std),
            sr_oep_mean: oep_res.as_ref().map(|o| o.sr.mean),
            sr_oep_std: oep_res.as_ref().map(|o| o.sr.std),
            gen_success_rate: (ds.attempts > 0).then(|| ds.successes as f64 / ds.attempts as f64),
            rollout_success_rate: ds.rollout_success_rate,
            augment_success_rate: ds.augment_success_rate,
            seconds_per_trajectory: (d.trajectories > 0)
                .then(|| ds.gen_wall_s / d.trajectories as f64),
            joint_diff_rad: ds.joint_diff_rad,
            rnr,
            residual_gate: oep.as_ref().and_then(|o| o.residual_gate.clone()),
            new_objects: r
                .plan
                .iteration(i)
                .new_objects
                .iter()
                .map(|o| o.to_string())
                .collect(),
            to_base: to.as_ref().map(|t| t.base.clone()),
            to_combined,
            oep: oep_res,
            base_model: base.as_ref().map(|b| b.model.clone()),
            residual_model: res.as_ref().map(|b| b.model.clone()),
            base_train: base,
            residual_train: res,
            dataset: ds.files,
            wall_s: it_wall,
        });
    }
    // Rollouts and A_EP of the last iteration are not part of any D_i listed; count their time.
    for i in 1..=n_iter {
        if i + 1 > iterations.len() {
            for s in [Stage::Rollout, Stage::Augment] {
                if let Some(d) = r.marker::<crate::pipeline::DataOut>(s, i) {
                    wall += d.wall_s;
                }
            }
        }
    }
    let oep_seen_in_training = r
        .oep
        .iter()
        .filter(|s| training_configs.contains(&(s.object.to_string(), s.env.0, s.pose.0)))
        .count();
    let complete = iterations.len() == n_iter && iterations.iter().all(|i| i.oep.is_some());
    Ok(RunReport {
        generator: concat!("dexfly-flywheel ", env!("CARGO_PKG_VERSION")).to_string(),
        kind: r.cfg.kind,
        task: r.cfg.task,
        preset: r.cfg.preset.as_str().to_string(),
        complete,
        config: r.cfg.clone(),
        config_hash: config_hash(&r.cfg),
        run_seed: r.cfg.seed,
        seed_sha256: r.manifest.seed_sha256.clone(),
        seed_object: r.plan.seed_object.to_string(),
        oep_seed: r.cfg.oep_seed,
        oep: r.oep.clone(),
        oep_seen_in_training,
        iterations,
        comparisons: comparisons(&r.dir.root, r.cfg.task, &r.oep)?,
        wall_s: wall,
        stages_done: r.dir.done_stages(),
    })
}

/// Reports of runs under `<root>/baselines/*/`. A run of another task, or one evaluated on
/// another `T_OEP` (another `--iterations` or OEP seed draws another set), is kept but marked.
fn comparisons(
    root: &std::path::Path,
    task: dexfly_core::Task,
    oep: &[ScenarioSpec],
) -> Result<Vec<ComparisonRow>> {
    let dir = root.join("baselines");
    let mut rows = Vec::new();
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Ok(rows);
    };
    for e in entries.flatten() {
        let p = e.path().join(rundir::REPORT_JSON);
        if p.is_file() {
            let rep: RunReport = read_json(&p)
                .map_err(|err| Error::Invalid(format!("baseline report {}: {err}", p.display())))?;
            let mut row = rep.headline();
            if rep.task != task || rep.oep != oep {
                row.same_oep = false;
                row.label = format!("{} (another T_OEP: not comparable)", row.label);
            }
            rows.push(row);
        }
    }
    rows.sort_by_key(|r| r.kind);
    Ok(rows)
}

fn pct(v: Option<f64>) -> String {
    v.map_or("—".into(), |x| format!("{:.1}%", 100.0 * x))
}

fn pm(m: Option<f64>, s: Option<f64>) -> String {
    match (m, s) {
        (Some(m), Some(s)) => format!("{:.1}% ± {:.1}%", 100.0 * m, 100.0 * s),
        _ => "—".into(),
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const W: f64 = 560.0;
const H: f64 = 260.0;
const PAD: f64 = 44.0;

/// Lines over iterations; values in 0..=ymax, `tick` labels the five grid lines.
fn svg_lines(
    title: &str,
    xs: &[String],
    series: &[(&str, &str, Vec<Option<f64>>)],
    ymax: f64,
    tick: &dyn Fn(f64) -> String,
) -> String {
    let mut s = String::new();
    let n = xs.len().max(1);
    let x = |k: usize| {
        PAD + (W - 2.0 * PAD)
            * if n == 1 {
                0.5
            } else {
                k as f64 / (n - 1) as f64
            }
    };
    let y = |v: f64| H - PAD - (H - 2.0 * PAD) * (v / ymax).clamp(0.0, 1.0);
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" role="img"><title>{t}</title><text x="{cx}" y="16" text-anchor="middle" font-size="13">{t}</text>"#,
        t = esc(title),
        cx = W / 2.0
    );
    for k in 0..=4 {
        let v = ymax * k as f64 / 4.0;
        let _ = write!(
            s,
            r##"<line x1="{PAD}" x2="{x2}" y1="{yy}" y2="{yy}" stroke="#ddd"/><text x="{tx}" y="{ty}" font-size="10" text-anchor="end">{label}</text>"##,
            label = esc(&tick(v)),
            x2 = W - PAD,
            yy = y(v),
            tx = PAD - 4.0,
            ty = y(v) + 3.0,
        );
    }
    for (k, label) in xs.iter().enumerate() {
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" font-size="11" text-anchor="middle">{}</text>"#,
            x(k),
            H - PAD + 16.0,
            esc(label)
        );
    }
    for (si, (name, color, vals)) in series.iter().enumerate() {
        let pts: Vec<String> = vals
            .iter()
            .enumerate()
            .filter_map(|(k, v)| v.map(|v| format!("{:.1},{:.1}", x(k), y(v))))
            .collect();
        if !pts.is_empty() {
            let _ = write!(
                s,
                r#"<polyline fill="none" stroke="{color}" stroke-width="2" points="{}"/>"#,
                pts.join(" ")
            );
            for p in &pts {
                let (px, py) = p.split_once(',').unwrap_or(("0", "0"));
                let _ = write!(s, r#"<circle cx="{px}" cy="{py}" r="3" fill="{color}"/>"#);
            }
        }
        let _ = write!(
            s,
            r#"<rect x="{lx}" y="{ly}" width="10" height="10" fill="{color}"/><text x="{tx}" y="{ty}" font-size="11">{}</text>"#,
            esc(name),
            lx = PAD + 10.0 + 150.0 * si as f64,
            ly = 24.0,
            tx = PAD + 24.0 + 150.0 * si as f64,
            ty = 33.0,
        );
    }
    s.push_str("</svg>");
    s
}

/// Horizontal bars; values in 0..=1 shown as percentages.
fn svg_bars(title: &str, rows: &[(String, f64, Option<f64>)]) -> String {
    let bar_h = 18.0;
    let left = 190.0;
    let h = 40.0 + bar_h * 1.4 * rows.len() as f64;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}" role="img"><title>{t}</title><text x="{cx}" y="16" text-anchor="middle" font-size="13">{t}</text>"#,
        t = esc(title),
        cx = W / 2.0
    );
    let span = W - left - 60.0;
    for (k, (label, v, sd)) in rows.iter().enumerate() {
        let yy = 30.0 + bar_h * 1.4 * k as f64;
        let len = span * v.clamp(0.0, 1.0);
        let _ = write!(
            s,
            r##"<text x="{tx}" y="{ty}" font-size="11" text-anchor="end">{l}</text><rect x="{left}" y="{yy}" width="{len:.1}" height="{bar_h}" fill="#4a7bd0"/><text x="{vx}" y="{ty}" font-size="11">{v:.1}%</text>"##,
            tx = left - 6.0,
            ty = yy + 13.0,
            l = esc(label),
            vx = left + len + 4.0,
            v = 100.0 * v,
        );
        if let Some(sd) = sd {
            let (a, b) = (
                span * (v - sd).clamp(0.0, 1.0),
                span * (v + sd).clamp(0.0, 1.0),
            );
            let _ = write!(
                s,
                r##"<line x1="{x1:.1}" x2="{x2:.1}" y1="{ym}" y2="{ym}" stroke="#222"/>"##,
                x1 = left + a,
                x2 = left + b,
                ym = yy + bar_h / 2.0,
            );
        }
    }
    s.push_str("</svg>");
    s
}

/// The HTML page: tables in the paper's shape and four plots, nothing loaded from elsewhere.
pub fn html(rep: &RunReport) -> String {
    let mut h = String::new();
    let title = format!(
        "DexFlyWheel {} — {} ({} preset)",
        rep.kind, rep.task, rep.preset
    );
    let _ = write!(
        h,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>{t}</title><style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:4px 8px;text-align:right}}th{{background:#eee}}td:first-child,th:first-child{{text-align:left}}.plots svg{{margin:0.5em;border:1px solid #eee}}pre{{background:#f6f6f6;padding:1em;overflow:auto;font-size:11px}}</style></head><body><h1>{t}</h1>",
        t = esc(&title)
    );
    let _ = write!(
        h,
        "<p>Seed object <b>{}</b>, seed file sha256 <code>{}</code>, run seed {}, T_OEP seed {} ({} configurations, {} also seen in training). Total stage time {:.0} s. {}</p>",
        esc(&rep.seed_object),
        esc(&rep.seed_sha256[..16.min(rep.seed_sha256.len())]),
        rep.run_seed,
        rep.oep_seed,
        rep.oep.len(),
        rep.oep_seen_in_training,
        rep.wall_s,
        if rep.complete {
            ""
        } else {
            "<b>The run is not complete.</b>"
        }
    );

    h.push_str("<h2>Table 1 — data diversity and policy performance</h2><table><tr><th>Iter.</th><th>O</th><th>E</th><th>P</th><th>Configs</th><th>Traj.</th><th>SR on T_O(i): base → combined</th><th>SR of combined on T_OEP</th></tr>");
    for it in &rep.iterations {
        let boost = match (it.sr_to_base, it.sr_to_combined) {
            (Some(_), Some(_)) => format!(
                "{} → <b>{}</b>",
                pm(it.sr_to_base, it.sr_to_base_std),
                pm(it.sr_to_combined, it.sr_to_combined_std)
            ),
            (Some(_), None) => format!("{} (base only)", pm(it.sr_to_base, it.sr_to_base_std)),
            _ => "—".into(),
        };
        let _ = write!(
            h,
            "<tr><td>i={}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            it.iteration,
            it.o,
            it.e,
            it.p,
            it.configs,
            it.trajectories,
            boost,
            pm(it.sr_oep_mean, it.sr_oep_std)
        );
    }
    h.push_str("</table>");

    h.push_str("<h2>Generation and adaptation figures</h2><table><tr><th>Iter.</th><th>Data generation SR</th><th>Rollout SR</th><th>A_EP SR</th><th>s / trajectory</th><th>JointDiff (rad)</th><th>RNR</th><th>Stage time (s)</th></tr>");
    for it in &rep.iterations {
        let _ = write!(
            h,
            "<tr><td>i={}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.0}</td></tr>",
            it.iteration,
            pct(it.gen_success_rate),
            pct(it.rollout_success_rate),
            pct(it.augment_success_rate),
            it.seconds_per_trajectory
                .map_or("—".into(), |s| format!("{s:.2}")),
            it.joint_diff_rad.map_or("—".into(), |s| format!("{s:.3}")),
            it.rnr.map_or("—".into(), |s| format!("{:.1}%", 100.0 * s)),
            it.wall_s
        );
    }
    h.push_str("</table>");

    let mine = rep.headline();
    let mut rows: Vec<ComparisonRow> = rep.comparisons.clone();
    rows.push(mine);
    let baselines: Vec<&ComparisonRow> = rows
        .iter()
        .filter(|r| {
            !matches!(
                r.kind,
                RunKind::NoResidual | RunKind::NoAep | RunKind::NoBoth
            )
        })
        .collect();
    let ablations: Vec<&ComparisonRow> = rows
        .iter()
        .filter(|r| {
            matches!(
                r.kind,
                RunKind::Flywheel | RunKind::NoResidual | RunKind::NoAep | RunKind::NoBoth
            )
        })
        .collect();
    let table = |h: &mut String, title: &str, rows: &[&ComparisonRow]| {
        let _ = write!(
            h,
            "<h2>{title}</h2><table><tr><th>Method</th><th>SR on T_OEP ({})</th><th>Data generation SR</th><th>Traj.</th><th>Configs</th><th>Objects</th></tr>",
            rep.task
        );
        for r in rows {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(&r.label),
                pm(r.sr_oep_mean, r.sr_oep_std),
                pct(r.gen_success_rate),
                r.trajectories,
                r.configs,
                r.objects.map_or("—".into(), |o| o.to_string())
            );
        }
        h.push_str("</table>");
    };
    table(
        &mut h,
        "Table 2 — comparison with baselines (and Table 3: data generation SR)",
        &baselines,
    );
    table(&mut h, "Table 4 — ablations", &ablations);
    if rep.comparisons.is_empty() {
        h.push_str("<p>No baseline runs under <code>baselines/</code> yet: run <code>dexfly baseline --kind K --out RUN/baselines/K</code> and re-run this command to add them.</p>");
    }

    h.push_str("<h2>Plots</h2><div class=\"plots\">");
    let xs: Vec<String> = rep
        .iterations
        .iter()
        .map(|i| format!("i={}", i.iteration))
        .collect();
    let pctv = |v: Option<f64>| v.map(|x| 100.0 * x);
    h.push_str(&svg_lines(
        "Success rate per iteration",
        &xs,
        &[
            (
                "T_OEP combined",
                "#d0487b",
                rep.iterations.iter().map(|i| pctv(i.sr_oep_mean)).collect(),
            ),
            (
                "T_O(i) base",
                "#999999",
                rep.iterations.iter().map(|i| pctv(i.sr_to_base)).collect(),
            ),
            (
                "T_O(i) combined",
                "#4a7bd0",
                rep.iterations
                    .iter()
                    .map(|i| pctv(i.sr_to_combined))
                    .collect(),
            ),
        ],
        100.0,
        &|v| format!("{v:.0}%"),
    ));
    let cmax = rep
        .iterations
        .iter()
        .map(|i| i.configs.max(i.trajectories))
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    h.push_str(&svg_lines(
        "Diversity growth (counts, log scale)",
        &xs,
        &[
            (
                "configs",
                "#4a7bd0",
                rep.iterations
                    .iter()
                    .map(|i| Some((i.configs.max(1) as f64).log10()))
                    .collect(),
            ),
            (
                "trajectories",
                "#d0487b",
                rep.iterations
                    .iter()
                    .map(|i| Some((i.trajectories.max(1) as f64).log10()))
                    .collect(),
            ),
            (
                "O·E·P factors",
                "#3a9a5a",
                rep.iterations
                    .iter()
                    .map(|i| Some(((i.o + i.e + i.p).max(1) as f64).log10()))
                    .collect(),
            ),
        ],
        cmax.log10().ceil().max(1.0),
        // The axis is log10 of a count: label the grid with the counts themselves.
        &|v| format!("{}", 10f64.powf(v).round()),
    ));
    let bar_rows: Vec<(String, f64, Option<f64>)> = rows
        .iter()
        .filter_map(|r| r.sr_oep_mean.map(|m| (r.label.clone(), m, r.sr_oep_std)))
        .collect();
    h.push_str(&svg_bars("SR on T_OEP by method", &bar_rows));
    let mut per_object: BTreeMap<String, f64> = BTreeMap::new();
    for it in &rep.iterations {
        if let Some(s) = it.to_combined.as_ref().or(it.to_base.as_ref()) {
            for (o, v) in &s.per_object {
                per_object.insert(format!("{o} (i={})", it.iteration), *v);
            }
        }
    }
    let obj_rows: Vec<(String, f64, Option<f64>)> =
        per_object.into_iter().map(|(k, v)| (k, v, None)).collect();
    h.push_str(&svg_bars(
        "Per-object SR on T_O(i) (combined where trained)",
        &obj_rows,
    ));
    h.push_str("</div>");

    h.push_str("<h2>T_OEP configurations</h2><table><tr><th>#</th><th>object</th><th>env</th><th>pose</th></tr>");
    for (k, s) in rep.oep.iter().enumerate() {
        let _ = write!(
            h,
            "<tr><td>{k}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(s.object.as_str()),
            s.env.0,
            s.pose.0
        );
    }
    h.push_str("</table>");
    let cfg = serde_json::to_string_pretty(&rep.config).unwrap_or_default();
    let _ = writeln!(
        h,
        "<h2>Configuration</h2><p>config hash <code>{}</code></p><pre>{}</pre></body></html>",
        esc(&rep.config_hash),
        esc(&cfg)
    );
    h
}
