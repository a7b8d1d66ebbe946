//! What every pipeline test checks of a finished run: the report against the files the run
//! wrote, the recorded evaluation runs, the scenario tallies; and running a pipeline up to a stage.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use dexfly_flywheel::report::StageTime;
use dexfly_flywheel::stages::Stopped;
use dexfly_flywheel::{
    FlywheelConfig, Hooks, Manifest, Progress, RunDir, RunReport, Stage, StageKey,
};

use crate::catalog;

pub fn check_report(root: &Path, rep: &RunReport, cfg: &FlywheelConfig) {
    assert!(rep.complete, "{:?}", rep.stages_done);
    let n = if cfg.kind.is_loop() {
        cfg.iterations
    } else {
        1
    };
    assert_eq!(rep.iterations.len(), n);
    assert_eq!(
        (rep.oep.len(), rep.oep_dev.len()),
        (cfg.eval.oep_size, cfg.eval.oep_size)
    );
    assert_eq!(
        (rep.oep_seed, rep.oep_dev_seed),
        (cfg.oep_seed, cfg.oep_dev_seed)
    );
    // Held out by construction: no test-set triple in what any stage trained or collected
    // on, recounted here from the trajectory files themselves and every A_EP attempt.
    assert_eq!(
        (rep.oep_seen_in_training, rep.oep_dev_seen_in_training),
        (0, 0)
    );
    let held: BTreeSet<(String, u32, u32)> = rep
        .oep
        .iter()
        .chain(&rep.oep_dev)
        .map(|s| (s.object.to_string(), s.env.0, s.pose.0))
        .collect();
    assert_eq!(
        held.len(),
        2 * cfg.eval.oep_size,
        "the two sets are disjoint"
    );
    for line in attempt_lines(root) {
        let a: dexfly_augment::AttemptRecord = serde_json::from_str(&line).unwrap();
        let c = (a.object_id.to_string(), a.env_id.0, a.pose_id.0);
        assert!(!held.contains(&c), "A_EP attempted the held-out {c:?}");
    }
    for it in &rep.iterations {
        // O, E, P and configs of D_i recounted from the files' own metadata.
        let mut scen = BTreeSet::new();
        for f in &it.dataset {
            let p = root.join(&f.path);
            dexfly_dataset::verify_file(&p, &f.sha256).unwrap();
            let t = dexfly_dataset::read_trajectory(&p).unwrap();
            assert!(t.meta.success);
            assert_eq!(t.meta.task, cfg.task);
            let sc = &t.meta.scenario;
            scen.insert((sc.object_id.to_string(), sc.env_id.0, sc.pose_id.0));
        }
        assert!(
            scen.is_disjoint(&held),
            "D_{} holds a test-set triple",
            it.iteration
        );
        let count = |k: usize| {
            scen.iter()
                .map(|c| [c.0.clone(), c.1.to_string(), c.2.to_string()][k].clone())
                .collect::<BTreeSet<_>>()
                .len()
        };
        assert_eq!(
            (it.o, it.e, it.p, it.configs),
            (count(0), count(1), count(2), scen.len()),
            "iteration {}",
            it.iteration
        );
        let oep = it.oep.as_ref().expect("T_OEP evaluated");
        assert_eq!(oep.configs, cfg.eval.oep_size);
        check_runs_recorded(oep);
        let fig = &rep.figures()["iterations"][it.iteration - 1];
        assert_eq!(
            fig["oep_success_per_run"],
            serde_json::json!(oep.per_run_success)
        );
        assert_eq!(
            fig["sr_oep_ci95"][0],
            serde_json::json!(oep.ci95.unwrap().lo)
        );
        let dev = it
            .oep_dev
            .as_ref()
            .expect("the development T_OEP evaluated");
        assert_eq!(oep.set, dexfly_flywheel::SetId::Oep);
        assert_eq!(dev.set, dexfly_flywheel::SetId::OepDev);
        assert_eq!(
            (oep.per_run.len(), dev.per_run.len()),
            (cfg.eval.runs, cfg.eval.runs)
        );
        assert_eq!(
            it.sr_oep_mean,
            Some(oep.sr.mean),
            "the headline is the final set"
        );
        assert_eq!(it.sr_oep_dev_mean, Some(dev.sr.mean));
        if cfg.kind.is_loop() && !it.new_objects.is_empty() {
            let to = it.to_base.as_ref().expect("T_O(i) evaluated");
            assert_eq!(to.configs, it.new_objects.len());
        }
        if it.iteration == 1 {
            assert!(it.sr_to_combined.is_none(), "iteration 1 is IL only");
        }
        // An A_EP-made D_i says how it filled its target, and the files agree.
        if let Some(f) = &it.fill {
            assert_eq!(f.reached, it.dataset.len(), "iteration {}", it.iteration);
            assert!(f.attempts <= f.cap && f.reached <= f.target, "{f:?}");
            assert_eq!(f.stopped == Stopped::Target, f.reached == f.target, "{f:?}");
        }
    }
    check_stage_times(root, rep);
    check_scenario_tallies(root);
    assert!(root.join("run.json").is_file() && root.join("report.json").is_file());
    let html = std::fs::read_to_string(root.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("Table 1") && !html.contains("http://cdn"));
    let m: Manifest =
        serde_json::from_slice(&std::fs::read(root.join("run.json")).unwrap()).unwrap();
    assert_eq!(m.config, *cfg);
    // serde_json's default float parsing is not bit-exact: compare what is not a float.
    let back: RunReport =
        serde_json::from_slice(&std::fs::read(root.join("report.json")).unwrap()).unwrap();
    assert_eq!((&back.oep, &back.stages_done), (&rep.oep, &rep.stages_done));
    for (a, b) in back.iterations.iter().zip(&rep.iterations) {
        assert_eq!((a.o, a.e, a.p, a.configs), (b.o, b.e, b.p, b.configs));
        assert_eq!(a.dataset, b.dataset);
    }
}

/// Where the time goes: one entry per stage marker the run wrote (the report stage aside), each
/// with the marker's own wall time, shares summing to 1 and the run's wall time their sum; the
/// HTML draws a segment per entry.
fn check_stage_times(root: &Path, rep: &RunReport) {
    let markers: BTreeSet<String> = rep
        .stages_done
        .iter()
        .filter(|s| !s.starts_with("report"))
        .cloned()
        .collect();
    let key = |t: &StageTime| StageKey::new(t.stage, t.iteration);
    let listed: BTreeSet<String> = rep.stage_times.iter().map(|t| key(t).to_string()).collect();
    assert_eq!(listed, markers, "a time for every finished stage");
    let dir = RunDir::new(root);
    for t in &rep.stage_times {
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.marker(key(t))).unwrap()).unwrap();
        assert_eq!(m["wall_s"].as_f64(), Some(t.wall_s), "{}", key(t));
        assert!(t.wall_s >= 0.0 && (0.0..=1.0).contains(&t.share), "{t:?}");
    }
    let total: f64 = rep.stage_times.iter().map(|t| t.wall_s).sum();
    let shares: f64 = rep.stage_times.iter().map(|t| t.share).sum();
    assert!((rep.wall_s - total).abs() < 1e-9 && (shares - 1.0).abs() < 1e-9);
    // An iteration's row counts its training and evaluation and the generation of its D_i; its
    // rollouts and A_EP (which make D_i+1) are in its bar but in the next row's figure.
    for it in &rep.iterations {
        let own: f64 = rep
            .stage_times
            .iter()
            .filter(|t| t.iteration == it.iteration)
            .filter(|t| !matches!(t.stage, Stage::Rollout | Stage::Augment))
            .map(|t| t.wall_s)
            .sum();
        assert!(own <= it.wall_s + 1e-9, "iteration {}", it.iteration);
    }
    let html = std::fs::read_to_string(root.join("report.html")).unwrap();
    assert_eq!(
        html.matches("<rect class=\"stage\"").count(),
        rep.stage_times.len()
    );
    assert_eq!(
        rep.figures()["stage_times"].as_array().map(Vec::len),
        Some(rep.stage_times.len())
    );
}

/// A set's record of its runs: each run's outcome and perturbation per configuration, the
/// perturbations re-drawn from their seeds and within the stated ranges, a different world
/// per run, and the per-run rates and bootstrap interval consistent with the outcomes.
pub fn check_runs_recorded(s: &dexfly_flywheel::SetResult) {
    use dexfly_sim::perturb::{POS_JITTER_M, Perturbation};
    assert_eq!(s.per_run_success.len(), s.runs);
    assert_eq!(s.perturbations.len(), s.runs);
    for (r, (ok, p)) in s.per_run_success.iter().zip(&s.perturbations).enumerate() {
        assert_eq!((ok.len(), p.len()), (s.configs, s.configs));
        let hits = ok.iter().filter(|x| **x).count() as f64;
        assert_eq!(s.per_run[r], hits / s.configs as f64);
        for q in p {
            assert_eq!(Perturbation::draw(q.seed), *q);
            assert!(q.dx_m.abs() <= POS_JITTER_M && q.dy_m.abs() <= POS_JITTER_M);
        }
    }
    for k in 0..s.configs {
        let mut seeds: Vec<u64> = s.perturbations.iter().map(|p| p[k].seed).collect();
        seeds.dedup();
        assert_eq!(seeds.len(), s.runs, "config {k}: runs share a world");
    }
    let ci = s.ci95.expect("bootstrap interval");
    assert!(
        ci.lo <= s.sr.mean + 1e-12 && s.sr.mean <= ci.hi + 1e-12,
        "{ci:?}"
    );
}

/// Every dataset's scenario rows (what the service registers and the dashboard shows) count
/// the generating stages' attempts, failures included, not the kept files.
fn attempt_lines(root: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut dirs = vec![root.to_path_buf()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.file_name().is_some_and(|n| n == "attempts.jsonl") {
                let text = std::fs::read_to_string(&p).unwrap();
                out.extend(text.lines().map(str::to_owned));
            }
        }
    }
    out
}

fn check_scenario_tallies(root: &Path) {
    let dir = dexfly_flywheel::RunDir::new(root);
    let mut producers = std::collections::BTreeMap::new();
    for name in dir.done_stages() {
        let p = root.join("stages").join(format!("{name}.json"));
        if let Ok(out) =
            serde_json::from_slice::<dexfly_flywheel::stages::DataOut>(&std::fs::read(&p).unwrap())
        {
            producers.insert(out.dir.clone(), out);
        }
    }
    for d in dexfly_flywheel::run_datasets(root).unwrap() {
        let tallies = dexfly_flywheel::dataset_scenarios(root, &d).unwrap();
        let mut dirs: Vec<&str> = d
            .files
            .iter()
            .map(|f| f.path.split_once("/trajectories/").unwrap().0)
            .collect();
        dirs.sort_unstable();
        dirs.dedup();
        let expected = dirs.iter().fold((0, 0), |(a, s), dir| {
            let g = &producers[*dir];
            (a + g.attempts, s + g.successes)
        });
        let got = tallies
            .iter()
            .fold((0, 0), |(a, s), t| (a + t.attempts, s + t.successes));
        assert_eq!(got, expected, "D_{}: {tallies:?}", d.iteration);
        for f in &d.files {
            assert!(
                tallies
                    .iter()
                    .any(|t| (t.object_id.as_str(), t.env_id, t.pose_id)
                        == (f.object_id.as_str(), f.env_id, f.pose_id)),
                "D_{}: the scenario of {} is not listed",
                d.iteration,
                f.path
            );
        }
        assert!(tallies.iter().all(|t| t.successes <= t.attempts));
    }
}

/// Runs `cfg` into `out` and cancels it as soon as `stage` of `iteration` starts.
pub fn run_until(cfg: &FlywheelConfig, seed: &Path, out: &Path, stage: Stage, iteration: usize) {
    let stop = AtomicBool::new(false);
    let progress = |p: &Progress| {
        if p.stage == stage && p.iteration == iteration {
            stop.store(true, Ordering::Relaxed);
        }
    };
    let cancel = || stop.load(Ordering::Relaxed);
    let hooks = Hooks {
        progress: &progress,
        cancel: &cancel,
    };
    let err = dexfly_flywheel::run(catalog(), cfg, seed, out, &hooks).unwrap_err();
    assert!(matches!(err, dexfly_flywheel::Error::Canceled), "{err}");
}
