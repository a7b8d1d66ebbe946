//! `tables.md`: the tables in the paper's layout, each cell ours beside the paper's.

use std::fmt::Write;

use dexfly_core::Task;

use super::{Cell, MethodCell, Tables};
use crate::plan::RunKind;

fn runs(c: &Cell) -> String {
    match c.runs {
        1 => "1 run".into(),
        n => format!("{n} runs"),
    }
}

fn pct(c: &Option<Cell>) -> String {
    match c {
        None => "—".into(),
        Some(c) => {
            let ci = c.ci95.map_or(String::new(), |i| {
                format!(" [{:.1}, {:.1}]", 100.0 * i.lo, 100.0 * i.hi)
            });
            match c.std {
                Some(s) => format!(
                    "{:.1} ± {:.1} %{ci} ({})",
                    100.0 * c.mean,
                    100.0 * s,
                    runs(c)
                ),
                None => format!("{:.1} %{ci} ({})", 100.0 * c.mean, runs(c)),
            }
        }
    }
}

fn count(c: &Option<Cell>) -> String {
    match c {
        None => "—".into(),
        Some(c) if c.runs > 1 && c.per_run.windows(2).any(|w| w[0] != w[1]) => {
            format!("{:.1}", c.mean)
        }
        Some(c) => format!("{}", c.mean.round() as i64),
    }
}

fn paper_pct(v: &serde_json::Value) -> String {
    match (
        v.get(0).and_then(|x| x.as_f64()),
        v.get(1).and_then(|x| x.as_f64()),
    ) {
        (Some(m), Some(s)) => format!("{:.1} ± {:.1} %", 100.0 * m, 100.0 * s),
        _ => "—".into(),
    }
}

fn paper_int(v: &serde_json::Value) -> String {
    v.as_u64().map_or("—".into(), |n| n.to_string())
}

fn cell_of(t: &Tables, kind: RunKind, task: Task) -> Option<&MethodCell> {
    t.methods.iter().find(|m| m.kind == kind && m.task == task)
}

const TABLE2: [RunKind; 5] = [
    RunKind::HumanDemoDefault,
    RunKind::HumanDemoEnhanced,
    RunKind::ReplayOnlyDefault,
    RunKind::ReplayOnlyEnhanced,
    RunKind::Flywheel,
];
const ABLATIONS: [RunKind; 4] = [
    RunKind::Flywheel,
    RunKind::NoResidual,
    RunKind::NoAep,
    RunKind::NoBoth,
];

/// Whether `a` beats `b` on SR(T_OEP), and how clearly: when both cells are single runs with
/// bootstrap intervals, clear means the 95 % intervals do not overlap; otherwise a difference
/// counts as clear only beyond twice the two cells' combined std (across runs, or over
/// evaluation runs for a single run).
pub(super) fn verdict(a: &Cell, b: &Cell) -> &'static str {
    let d = a.mean - b.mean;
    let clear = match (a.ci95, b.ci95) {
        (Some(x), Some(y)) => x.lo > y.hi || y.lo > x.hi,
        _ => {
            let spread = (a.std.unwrap_or(0.0).powi(2) + b.std.unwrap_or(0.0).powi(2)).sqrt();
            d.abs() > 2.0 * spread
        }
    };
    match (d > 0.0, clear) {
        (true, true) => "holds, clearly",
        (true, false) => "holds, within the spread",
        (false, true) => "reversed, clearly",
        (false, false) => "reversed, within the spread",
    }
}

pub fn markdown(t: &Tables) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# DexFlyWheel against the paper — `{}` preset\n\n\
         Each cell: ours (mean ± std, and how many whole runs; with one run the std is over its \
         evaluation runs) · the paper's figure. Made by `dexfly tables` from {} run \
         report(s) ({}).\n",
        t.preset,
        t.runs.len(),
        t.generator
    );
    if !t.notes.is_empty() {
        s.push_str("**Notes**\n\n");
        for n in &t.notes {
            let _ = writeln!(s, "- {n}");
        }
        s.push('\n');
    }

    s.push_str("## Table 1 — Self-improving data generation (DexFlyWheel runs)\n\n");
    s.push_str(
        "| Task | Iter. | O | E | P | Configs | Traj. | SR on T_O(i): base → combined | \
         SR of π_combined on T_OEP | paper: O / E / P / Configs / Traj. | paper: T_O base → combined | paper: T_OEP |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    if t.table1.is_empty() {
        s.push_str("| (no flywheel run) | | | | | | | | | | | |\n");
    }
    for r in &t.table1 {
        let p = &r.paper;
        let boost = match (&r.sr_to_base, &r.sr_to_combined) {
            (None, _) => "—".into(),
            (b, None) => format!("{} (base only)", pct(b)),
            (b, c) => format!("{} → {}", pct(b), pct(c)),
        };
        let paper_boost = if p["sr_to_base"].is_null() {
            "—".into()
        } else {
            format!(
                "{} → {}",
                paper_pct(&p["sr_to_base"]),
                paper_pct(&p["sr_to_combined"])
            )
        };
        let _ = writeln!(
            s,
            "| {} | i={} | {} | {} | {} | {} | {} | {} | {} | {} / {} / {} / {} / {} | {} | {} |",
            r.task,
            r.iteration,
            count(&r.o),
            count(&r.e),
            count(&r.p),
            count(&r.configs),
            count(&r.trajectories),
            boost,
            pct(&r.sr_oep),
            paper_int(&p["o"]),
            paper_int(&p["e"]),
            paper_int(&p["p"]),
            paper_int(&p["configs"]),
            paper_int(&p["trajectories"]),
            paper_boost,
            paper_pct(&p["sr_oep"]),
        );
    }

    s.push_str("\n## Table 2 — SR on T_OEP: DexFlyWheel and the baselines\n\n");
    s.push_str("| Method | Grasp | Pour | Lift | Handover | Avg. (tasks present) |\n|---|---|---|---|---|---|\n");
    for kind in TABLE2 {
        let mut row = format!("| {} |", kind.label());
        let mut means = Vec::new();
        for task in Task::ALL {
            match cell_of(t, kind, task) {
                Some(m) => {
                    if let Some(c) = &m.sr_oep {
                        means.push(c.mean);
                    }
                    let paper = m.paper_sr_oep.map_or("—".into(), |(a, b)| {
                        format!("{:.1} ± {:.1} %", 100.0 * a, 100.0 * b)
                    });
                    let _ = write!(row, " {} · paper {} |", pct(&m.sr_oep), paper);
                }
                None => {
                    let paper = &t.paper["table2"][kind.as_str()][task.as_str()];
                    let _ = write!(row, " not run · paper {} |", paper_pct(paper));
                }
            }
        }
        let avg = if means.is_empty() {
            "—".into()
        } else {
            format!(
                "{:.1} %",
                100.0 * means.iter().sum::<f64>() / means.len() as f64
            )
        };
        let _ = writeln!(s, "{row} {avg} |");
    }

    s.push_str(
        "\n**Does the paper's ordering hold?** (DexFlyWheel against each baseline, per task)\n\n",
    );
    let mut any = false;
    for task in Task::ALL {
        let Some(ours) = cell_of(t, RunKind::Flywheel, task).and_then(|m| m.sr_oep.as_ref()) else {
            continue;
        };
        for kind in &TABLE2[..4] {
            let Some(m) = cell_of(t, *kind, task) else {
                continue;
            };
            let Some(b) = &m.sr_oep else { continue };
            any = true;
            let _ = writeln!(
                s,
                "- {task}: ours {:.1} % vs {} {:.1} %: {}",
                100.0 * ours.mean,
                kind.label(),
                100.0 * b.mean,
                verdict(ours, b)
            );
        }
    }
    if !any {
        s.push_str("- (no task has both a DexFlyWheel run and a baseline run)\n");
    }
    s.push_str("\n(\"clearly\": the difference exceeds twice the two cells' combined std.)\n");

    s.push_str("\n## Table 3 — Data generation success rate\n\n");
    s.push_str("| Method | Grasp | Pour | Lift | Handover |\n|---|---|---|---|---|\n");
    for (kind, label) in [
        (RunKind::ReplayOnlyDefault, "DexMimicGen (replay-only)"),
        (RunKind::Flywheel, "DexFlyWheel (ours, final iteration)"),
    ] {
        let mut row = format!("| {label} |");
        for task in Task::ALL {
            let paper = t.paper["table3"][kind.as_str()][task.as_str()]
                .as_f64()
                .map_or("—".into(), |v| format!("{:.1} %", 100.0 * v));
            let ours =
                cell_of(t, kind, task).map_or("not run".into(), |m| pct(&m.gen_success_rate));
            let _ = write!(row, " {ours} · paper {paper} |");
        }
        let _ = writeln!(s, "{row}");
    }

    s.push_str("\n## Table 4 — Data generation time (final iteration's dataset)\n\n");
    s.push_str(
        "| Method | Task | s per trajectory | h for 500 successful | whole run wall time | paper (lift): s per traj. / h for 500 |\n\
         |---|---|---|---|---|---|\n",
    );
    let p4 = &t.paper["table4"];
    let _ = writeln!(
        s,
        "| Human teleoperation | lift | — | — | — | {} s / {} h |",
        p4["human_teleoperation"]["seconds_per_trajectory"],
        p4["human_teleoperation"]["hours_for_500"]
    );
    for kind in [RunKind::ReplayOnlyDefault, RunKind::Flywheel] {
        for task in Task::ALL {
            let Some(m) = cell_of(t, kind, task) else {
                continue;
            };
            let spt = m.seconds_per_trajectory.as_ref();
            let paper = if task == Task::Lift {
                format!(
                    "{} s / {} h",
                    p4[kind.as_str()]["seconds_per_trajectory"],
                    p4[kind.as_str()]["hours_for_500"]
                )
            } else {
                "—".into()
            };
            let _ = writeln!(
                s,
                "| {} | {task} | {} | {} | {} | {paper} |",
                kind.label(),
                spt.map_or("—".into(), |c| format!("{:.2}", c.mean)),
                spt.map_or("—".into(), |c| format!("{:.2}", c.mean * 500.0 / 3600.0)),
                m.wall_s.as_ref().map_or("—".into(), |c| format!(
                    "{:.0} min ({})",
                    c.mean / 60.0,
                    runs(c)
                )),
            );
        }
    }

    s.push_str("\n## Ablations — SR on T_OEP and objects in the final dataset (the paper gives a figure, no numbers)\n\n");
    s.push_str("| Method | Grasp | Pour | Lift | Handover |\n|---|---|---|---|---|\n");
    for kind in ABLATIONS {
        let mut row = format!("| {} |", kind.label());
        for task in Task::ALL {
            let cell = cell_of(t, kind, task).map_or("not run".into(), |m| {
                format!("{}, {} objects", pct(&m.sr_oep), count(&m.objects))
            });
            let _ = write!(row, " {cell} |");
        }
        let _ = writeln!(s, "{row}");
    }

    s.push_str("\n## Runs\n\n| Run directory | Kind | Task | Run seed | T_OEP seed | Complete | Wall time | T_OEP seen in training |\n|---|---|---|---|---|---|---|---|\n");
    for r in &t.runs {
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} | {} | {} | {:.0} min | {} |",
            r.path,
            r.kind,
            r.task,
            r.run_seed,
            r.oep_seed,
            if r.complete { "yes" } else { "no" },
            r.wall_s / 60.0,
            r.oep_seen_in_training
                .map_or("not recorded".into(), |n| n.to_string()),
        );
    }
    s
}
