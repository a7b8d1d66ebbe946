//! `report.html`: the run's tables in the paper's shape and hand-written inline SVG plots, a
//! self-contained page (nothing loaded from elsewhere).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::{ComparisonRow, RunReport, StageTime};
use crate::evalset::SetResult;
use crate::metrics::Interval;
use crate::plan::RunKind;

fn pct(v: Option<f64>) -> String {
    v.map_or("—".into(), |x| format!("{:.1}%", 100.0 * x))
}

fn pm(m: Option<f64>, s: Option<f64>) -> String {
    match (m, s) {
        (Some(m), Some(s)) => format!("{:.1}% ± {:.1}%", 100.0 * m, 100.0 * s),
        _ => "—".into(),
    }
}

/// `pm` with the 95 % bootstrap interval over configurations after it.
fn pm_ci(m: Option<f64>, s: Option<f64>, ci: Option<Interval>) -> String {
    match ci {
        Some(c) if m.is_some() => format!(
            "{} <small>[{:.1}, {:.1}]</small>",
            pm(m, s),
            100.0 * c.lo,
            100.0 * c.hi
        ),
        _ => pm(m, s),
    }
}

/// One set's runs: each run's SR and its outcomes per configuration (✓ / ·).
fn runs_row(h: &mut String, iteration: usize, what: &str, s: &SetResult) {
    for (r, rate) in s.per_run.iter().enumerate() {
        let outcomes: String = s
            .per_run_success
            .get(r)
            .map(|v| v.iter().map(|ok| if *ok { '✓' } else { '·' }).collect())
            .unwrap_or_default();
        let _ = write!(
            h,
            "<tr><td>i={iteration}</td><td>{}</td><td>{r}</td><td>{:.1}%</td><td><code>{outcomes}</code></td></tr>",
            esc(what),
            100.0 * rate
        );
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

/// One colour per stage, in stage order, for the time bars.
const STAGE_COLORS: [&str; 8] = [
    "#8a94a6", "#c98a00", "#2f6fed", "#7a4fd6", "#1f9d55", "#0f8a8a", "#d64545", "#e07b39",
];

fn stage_color(stage: crate::Stage) -> &'static str {
    STAGE_COLORS[(stage as usize) % STAGE_COLORS.len()]
}

fn fmt_secs(s: f64) -> String {
    if s >= 90.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{s:.1} s")
    }
}

/// "Where the time goes": a bar per iteration (the warm-up its own), split by stage, all on one
/// scale, and the table of every stage's wall time and share.
fn time_section(h: &mut String, times: &[StageTime]) {
    if times.is_empty() {
        return;
    }
    let mut rows: BTreeMap<usize, Vec<&StageTime>> = BTreeMap::new();
    for t in times {
        rows.entry(t.iteration).or_default().push(t);
    }
    let longest = rows
        .values()
        .map(|r| r.iter().map(|t| t.wall_s).sum::<f64>())
        .fold(0.0_f64, f64::max)
        .max(1e-9);
    let (bar_h, left, right) = (18.0, 80.0, 90.0);
    let mut stages: Vec<crate::Stage> = Vec::new();
    for t in times {
        if !stages.contains(&t.stage) {
            stages.push(t.stage);
        }
    }
    let height = 40.0 + bar_h * 1.5 * rows.len() as f64 + 22.0;
    let span = W - left - right;
    let _ = write!(
        h,
        r#"<h2>Where the time goes</h2><svg id="stage-times" xmlns="http://www.w3.org/2000/svg" width="{W}" height="{height}" viewBox="0 0 {W} {height}" role="img"><title>Wall time per iteration, by stage</title><text x="{cx}" y="16" text-anchor="middle" font-size="13">Wall time per iteration, by stage</text>"#,
        cx = W / 2.0
    );
    for (k, (i, parts)) in rows.iter().enumerate() {
        let y = 30.0 + bar_h * 1.5 * k as f64;
        let label = if *i == 0 {
            "warm-up".to_string()
        } else {
            format!("i={i}")
        };
        let _ = write!(
            h,
            r#"<text x="{tx}" y="{ty}" font-size="11" text-anchor="end">{label}</text>"#,
            tx = left - 6.0,
            ty = y + 13.0
        );
        let mut x = left;
        for t in parts {
            let w = span * t.wall_s / longest;
            let _ = write!(
                h,
                r#"<rect class="stage" data-stage="{st}" x="{x:.1}" y="{y}" width="{w:.1}" height="{bar_h}" fill="{c}"><title>{st} (i={i}): {d}, {p:.1}% of the run</title></rect>"#,
                st = t.stage,
                c = stage_color(t.stage),
                d = fmt_secs(t.wall_s),
                p = 100.0 * t.share
            );
            x += w;
        }
        let total: f64 = parts.iter().map(|t| t.wall_s).sum();
        let _ = write!(
            h,
            r#"<text x="{vx:.1}" y="{ty}" font-size="11">{d}</text>"#,
            vx = x + 4.0,
            ty = y + 13.0,
            d = fmt_secs(total)
        );
    }
    let mut lx = left;
    let ly = height - 14.0;
    for st in &stages {
        let name = st.to_string();
        let _ = write!(
            h,
            r#"<rect x="{lx:.1}" y="{ry}" width="10" height="10" fill="{c}"/><text x="{tx:.1}" y="{ly}" font-size="10">{name}</text>"#,
            ry = ly - 9.0,
            c = stage_color(*st),
            tx = lx + 13.0
        );
        lx += 18.0 + 6.0 * name.len() as f64;
    }
    h.push_str("</svg>");
    h.push_str(
        "<table><tr><th>Iter.</th><th>stage</th><th>wall time</th><th>share of the run</th></tr>",
    );
    for t in times {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.1}%</td></tr>",
            if t.iteration == 0 {
                "warm-up".to_string()
            } else {
                format!("i={}", t.iteration)
            },
            t.stage,
            fmt_secs(t.wall_s),
            100.0 * t.share
        );
    }
    h.push_str("</table>");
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
        "<p>Seed object <b>{}</b>, seed file sha256 <code>{}</code>, run seed {}. Test sets, both drawn before any training configuration and held out of all: the <b>final T_OEP</b> (the headline figures), seed {} ({} configurations, {} seen in training), and the development T_OEP (for tuning), seed {} ({} configurations, {} seen in training). Total stage time {:.0} s. {}</p>",
        esc(&rep.seed_object),
        esc(&rep.seed_sha256[..16.min(rep.seed_sha256.len())]),
        rep.run_seed,
        rep.oep_seed,
        rep.oep.len(),
        rep.oep_seen_in_training,
        rep.oep_dev_seed,
        rep.oep_dev.len(),
        rep.oep_dev_seen_in_training,
        rep.wall_s,
        if rep.complete {
            ""
        } else {
            "<b>The run is not complete.</b>"
        }
    );

    h.push_str("<h2>Table 1 — data diversity and policy performance</h2><table><tr><th>Iter.</th><th>O</th><th>E</th><th>P</th><th>Configs</th><th>Traj.</th><th>SR on T_O(i): base → combined</th><th>SR of combined on T_OEP (final)</th><th>on T_OEP (dev)</th><th>A_EP fill: reached / target (attempts / cap, stopped)</th></tr>");
    for it in &rep.iterations {
        let boost = match (it.sr_to_base, it.sr_to_combined) {
            (Some(_), Some(_)) => format!(
                "{} → <b>{}</b>",
                pm_ci(it.sr_to_base, it.sr_to_base_std, it.sr_to_base_ci95),
                pm_ci(
                    it.sr_to_combined,
                    it.sr_to_combined_std,
                    it.sr_to_combined_ci95
                )
            ),
            (Some(_), None) => format!(
                "{} (base only)",
                pm_ci(it.sr_to_base, it.sr_to_base_std, it.sr_to_base_ci95)
            ),
            _ => "—".into(),
        };
        let _ = write!(
            h,
            "<tr><td>i={}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            it.iteration,
            it.o,
            it.e,
            it.p,
            it.configs,
            it.trajectories,
            boost,
            pm_ci(it.sr_oep_mean, it.sr_oep_std, it.sr_oep_ci95),
            pm(it.sr_oep_dev_mean, it.sr_oep_dev_std),
            it.fill.as_ref().map_or("—".into(), |f| format!(
                "{} / {} ({} / {}, {})",
                f.reached,
                f.target,
                f.attempts,
                f.cap,
                f.stopped.as_str()
            ))
        );
    }
    h.push_str("</table>");
    let _ = write!(
        h,
        "<p>SR = mean ± std over the runs, <small>[95 % bootstrap interval over configurations, {} resamples]</small>. Each run draws its own perturbation per configuration: object start ±{:.0} mm in x and y, ±{:.0}° yaw, friction × {}–{}, mass × {}–{} (<code>dexfly_sim::perturb</code>), plus its own policy sampling seed.</p>",
        crate::metrics::BOOTSTRAP_RESAMPLES,
        1000.0 * dexfly_sim::perturb::POS_JITTER_M,
        dexfly_sim::perturb::YAW_JITTER_RAD.to_degrees(),
        dexfly_sim::perturb::FRICTION_SCALE.0,
        dexfly_sim::perturb::FRICTION_SCALE.1,
        dexfly_sim::perturb::MASS_SCALE.0,
        dexfly_sim::perturb::MASS_SCALE.1,
    );
    if !rep.schedule_notes.is_empty() {
        h.push_str("<p><b>Where the schedule differs from the paper's Table 1 row</b> (the catalog has fewer items):</p><ul>");
        for n in &rep.schedule_notes {
            let _ = write!(h, "<li>{}</li>", esc(n));
        }
        h.push_str("</ul>");
    }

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
    time_section(&mut h, &rep.stage_times);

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
            "<h2>{title}</h2><table><tr><th>Method</th><th>SR on T_OEP ({}) [95 % CI]</th><th>Data generation SR</th><th>Traj.</th><th>Configs</th><th>Objects</th></tr>",
            rep.task
        );
        for r in rows {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(&r.label),
                pm_ci(r.sr_oep_mean, r.sr_oep_std, r.sr_oep_ci95),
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

    h.push_str("<h2>Evaluation runs</h2><table><tr><th>Iter.</th><th>set</th><th>run</th><th>SR</th><th>outcome per configuration</th></tr>");
    for it in &rep.iterations {
        for (what, s) in [
            ("T_O(i) base", &it.to_base),
            ("T_O(i) combined", &it.to_combined),
            ("T_OEP", &it.oep),
        ] {
            if let Some(s) = s {
                runs_row(&mut h, it.iteration, what, s);
            }
        }
    }
    h.push_str("</table>");

    for (name, set) in [("final", &rep.oep), ("development", &rep.oep_dev)] {
        let _ = write!(
            h,
            "<h2>T_OEP configurations ({name})</h2><table><tr><th>#</th><th>object</th><th>env</th><th>pose</th></tr>"
        );
        for (k, s) in set.iter().enumerate() {
            let _ = write!(
                h,
                "<tr><td>{k}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(s.object.as_str()),
                s.env.0,
                s.pose.0
            );
        }
        h.push_str("</table>");
    }
    let cfg = serde_json::to_string_pretty(&rep.config).unwrap_or_default();
    let _ = writeln!(
        h,
        "<h2>Configuration</h2><p>config hash <code>{}</code></p><pre>{}</pre></body></html>",
        esc(&rep.config_hash),
        esc(&cfg)
    );
    h
}
