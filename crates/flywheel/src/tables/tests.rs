use std::path::Path;

use serde_json::json;

use super::*;

fn iteration(i: usize, o: usize, sr_oep: f64, gen_sr: f64) -> serde_json::Value {
    json!({
        "iteration": i, "o": o, "e": 2, "p": 3, "configs": o * 6, "trajectories": 10 * i,
        "sr_to_base": if i > 1 { json!(0.5) } else { json!(null) },
        "sr_to_combined": if i > 1 { json!(0.75) } else { json!(null) },
        "sr_oep_mean": sr_oep, "sr_oep_std": 0.05,
        "gen_success_rate": gen_sr, "seconds_per_trajectory": 2.0,
        "some_field_added_later": [1, 2, 3],
    })
}

fn report(
    dir: &Path,
    kind: &str,
    task: &str,
    preset: &str,
    seed: u64,
    iters: Vec<serde_json::Value>,
) {
    std::fs::create_dir_all(dir.join("stages")).unwrap();
    let r = json!({
        "kind": kind, "task": task, "preset": preset, "complete": true, "run_seed": seed,
        "oep_seed": 77, "oep_seen_in_training": 0, "wall_s": 600.0, "iterations": iters,
    });
    std::fs::write(dir.join("report.json"), r.to_string()).unwrap();
    // A stage marker of the same name is not a report.
    std::fs::write(dir.join("stages/report.json"), "{\"stage\": true}").unwrap();
}

fn sample(root: &Path) {
    let mut baseline = iteration(1, 3, 0.65, 0.95);
    baseline["sr_oep_ci95"] = json!({"lo": 0.5, "hi": 0.8});
    let runs = [
        (
            "fw-0",
            "flywheel",
            "paper",
            0,
            vec![iteration(1, 1, 0.2, 1.0), iteration(2, 4, 0.6, 0.9)],
        ),
        (
            "fw-1",
            "flywheel",
            "paper",
            1,
            vec![iteration(1, 1, 0.3, 1.0), iteration(2, 6, 0.8, 0.7)],
        ),
        (
            "fw-1/baselines/replay_only_default",
            "replay_only_default",
            "paper",
            0,
            vec![baseline],
        ),
        (
            "smoke",
            "flywheel",
            "smoke",
            0,
            vec![iteration(1, 1, 0.0, 1.0)],
        ),
    ];
    for (dir, kind, preset, seed, iters) in runs {
        report(&root.join(dir), kind, "grasp", preset, seed, iters);
    }
}

#[test]
fn repeats_of_a_cell_are_averaged_and_their_spread_is_across_runs() {
    let d = tempfile::tempdir().unwrap();
    sample(d.path());
    let runs = find_runs(&[d.path().to_owned()]).unwrap();
    assert_eq!(runs.len(), 4, "{runs:?}");
    let t = build(&runs, None).unwrap();
    assert_eq!(t.preset, "paper");
    assert!(
        t.notes
            .iter()
            .any(|n| n.contains("smoke preset run, left out")),
        "{:?}",
        t.notes
    );

    let i2 = t.table1.iter().find(|r| r.iteration == 2).unwrap();
    let sr = i2.sr_oep.as_ref().unwrap();
    assert_eq!((sr.runs, sr.std_over), (2, "runs"));
    assert!((sr.mean - 0.7).abs() < 1e-12);
    // The sample std of 0.6 and 0.8, not the runs' own evaluation std (0.05).
    assert!((sr.std.unwrap() - 0.1414213562).abs() < 1e-9, "{sr:?}");
    assert_eq!(i2.o.as_ref().unwrap().mean, 5.0);
    assert_eq!(i2.paper["configs"], 880);

    let baseline = t
        .methods
        .iter()
        .find(|m| m.kind == RunKind::ReplayOnlyDefault)
        .unwrap();
    let b = baseline.sr_oep.as_ref().unwrap();
    assert_eq!(
        (b.runs, b.std_over, b.std),
        (1, "evaluation_runs", Some(0.05))
    );
    assert_eq!(baseline.paper_sr_oep, Some((0.303, 0.038)));
    assert_eq!(baseline.paper_gen_success_rate, Some(0.873));
    let ours = t
        .methods
        .iter()
        .find(|m| m.kind == RunKind::Flywheel)
        .unwrap();
    assert!((ours.gen_success_rate.as_ref().unwrap().mean - 0.8).abs() < 1e-12);

    let md = markdown(&t);
    assert!(
        md.contains("| grasp | i=2 | 5.0 | 2 | 3 | 30.0 | 20 |"),
        "{md}"
    );
    assert!(md.contains("70.0 ± 14.1 % (2 runs)"), "{md}");
    assert_eq!(b.ci95, Some(Interval { lo: 0.5, hi: 0.8 }));
    assert!(
        md.contains("65.0 ± 5.0 % [50.0, 80.0] (1 run) · paper 30.3 ± 3.8 %"),
        "{md}"
    );
    assert!(
        md.contains("grasp: ours 70.0 % vs DexMimicGen (Default) 65.0 %: holds, within the spread"),
        "{md}"
    );
    assert!(
        md.contains("not run · paper 85.8 ± 3.5 %"),
        "pour's flywheel cell: {md}"
    );
}

#[test]
fn the_files_are_written_and_bad_input_is_named() {
    let d = tempfile::tempdir().unwrap();
    sample(d.path());
    let t = build(&find_runs(&[d.path().join("fw-0")]).unwrap(), None).unwrap();
    let out = d.path().join("tables");
    let (md, json) = write(&t, &out).unwrap();
    assert!(
        std::fs::read_to_string(md)
            .unwrap()
            .starts_with("# DexFlyWheel against the paper")
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap();
    assert_eq!(v["table1"][1]["sr_oep"]["per_run"], json!([0.6]));

    let e = find_runs(&[d.path().join("missing")])
        .unwrap_err()
        .to_string();
    assert!(e.contains("is not a directory"), "{e}");
    let empty = d.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let e = find_runs(&[empty]).unwrap_err().to_string();
    assert!(e.contains("no report.json"), "{e}");
    std::fs::write(
        d.path().join("fw-0/report.json"),
        "{\"kind\": \"juggling\"}",
    )
    .unwrap();
    let e = find_runs(&[d.path().join("fw-0")]).unwrap_err().to_string();
    assert!(
        e.contains("fw-0/report.json") && e.contains("not a run report"),
        "{e}"
    );
    // Only smoke runs, asked for paper: nothing to tabulate, said so.
    let e = build(
        &find_runs(&[d.path().join("smoke")]).unwrap(),
        Some("paper"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no complete paper preset run"), "{e}");
}

#[test]
fn leaks_and_different_test_sets_are_flagged() {
    let d = tempfile::tempdir().unwrap();
    sample(d.path());
    let p = d
        .path()
        .join("fw-1/baselines/replay_only_default/report.json");
    let mut r: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    r["oep_seed"] = json!(78);
    r["oep_seen_in_training"] = json!(3);
    std::fs::write(&p, r.to_string()).unwrap();
    let t = build(&find_runs(&[d.path().to_owned()]).unwrap(), Some("paper")).unwrap();
    assert!(
        t.notes
            .iter()
            .any(|n| n.contains("3 T_OEP configurations were seen in training")),
        "{:?}",
        t.notes
    );
    assert!(
        t.notes
            .iter()
            .any(|n| n.starts_with("grasp: the methods were not all evaluated on the same T_OEP")),
        "{:?}",
        t.notes
    );
}

#[test]
fn an_ordering_is_clear_only_when_the_intervals_or_spreads_separate() {
    let one = |mean: f64, lo: f64, hi: f64| {
        Cell::over(&[mean], Some(0.02))
            .unwrap()
            .with_ci(Some(Interval { lo, hi }))
    };
    assert_eq!(
        markdown::verdict(&one(0.8, 0.7, 0.9), &one(0.5, 0.4, 0.6)),
        "holds, clearly"
    );
    assert_eq!(
        markdown::verdict(&one(0.6, 0.5, 0.7), &one(0.55, 0.45, 0.65)),
        "holds, within the spread"
    );
    assert_eq!(
        markdown::verdict(&one(0.3, 0.2, 0.4), &one(0.6, 0.5, 0.7)),
        "reversed, clearly"
    );
    // Several runs: no interval; the std across runs decides (0.1 apart, spread ≈ 0.014).
    let runs = |v: &[f64]| Cell::over(v, None).unwrap();
    assert_eq!(
        markdown::verdict(&runs(&[0.70, 0.72]), &runs(&[0.60, 0.62])),
        "holds, clearly"
    );
    assert_eq!(
        markdown::verdict(&runs(&[0.5, 0.9]), &runs(&[0.6, 0.62])),
        "holds, within the spread"
    );
}
