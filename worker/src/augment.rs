//! `augment`: A_EP over the job's seeds, driven exactly as `dexfly augment` drives it (preset,
//! then the same overrides as its flags), writing under `data/jobs/<id>/attempt-<n>/`. The written
//! trajectories become one dataset with a row per file.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use dexfly_augment::{AugmentConfig, AugmentReport, Augmentor, SourceDemo};
use dexfly_store::spec::Stage;
use dexfly_store::{
    AugmentOverrides, JobPayload, NewDataset, NewScenario, NewTrajectory, Progress,
};
use serde_json::json;

use crate::jobs::{JobCtx, JobOutput};
use crate::rows::trajectory_row;

pub fn run(ctx: &JobCtx) -> Result<JobOutput> {
    let payload: JobPayload =
        serde_json::from_value(ctx.job.payload.clone()).context("reading the job payload")?;
    let ov = AugmentOverrides::parse(&payload.overrides).map_err(|e| anyhow!("overrides: {e}"))?;
    let task = payload.task;
    let cat = crate::objects::catalog_with(ctx, ov.objects.as_deref().unwrap_or_default())?;
    let sources = ctx
        .seeds
        .iter()
        .map(|s| {
            let src = SourceDemo::from_file(ctx.data_dir.join(&s.path))
                .with_context(|| format!("reading seed {}", s.id))?;
            if src.task() != task {
                bail!("seed {} is a {} demo, not {task}", s.id, src.task());
            }
            Ok(src)
        })
        .collect::<Result<Vec<_>>>()?;
    let Some(first) = sources.first() else {
        bail!("an augment job needs at least one seed");
    };
    let seed_object = first.scenario().object_id.clone();

    // The same resolution as `dexfly augment` (AugmentConfig::with_overrides).
    let preset = AugmentConfig::preset(payload.preset);
    let resolved = AugmentOverrides {
        threads: Some(ov.threads.unwrap_or(ctx.threads)),
        ..ov
    };
    let cfg = preset.with_overrides(&resolved, &cat, task, &seed_object)?;
    let iteration = i64::from(cfg.iteration);

    let aug = Augmentor::new(&cat, task, sources, cfg)?;
    for w in &aug.sampling().warnings {
        tracing::warn!(job = ctx.job.id, "{w}");
    }
    let out_rel = ctx.out_rel();
    let out = ctx.data_dir.join(&out_rel);
    if out.exists() {
        std::fs::remove_dir_all(&out).with_context(|| format!("clearing {}", out.display()))?;
    }
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let total = aug.scenarios().len() as i64;
    ctx.report(Progress {
        stage: Stage::Augment,
        iteration: Some(iteration),
        done: 0,
        total,
        detail: json!({ "attempts": 0, "successes": 0 }),
    });
    let outcome = aug.run_cancellable(
        &out,
        &|p| {
            ctx.report(Progress {
                stage: Stage::Augment,
                iteration: Some(iteration),
                done: p.scenarios_done as i64,
                total: p.scenarios_total as i64,
                detail: json!({ "attempts": p.attempts, "successes": p.successes }),
            });
        },
        &|| ctx.cancel.load(std::sync::atomic::Ordering::Relaxed),
    )?;
    let report = &outcome.report;

    let mut trajectories = Vec::with_capacity(outcome.files.len());
    for f in &outcome.files {
        let rel = format!("{out_rel}/{}", f.path);
        let meta = dexfly_dataset::read_meta(ctx.data_dir.join(&rel))
            .with_context(|| format!("reading back {rel}"))?;
        let scenario = (f.object_id.as_str(), f.env_id, f.pose_id);
        trajectories.push(NewTrajectory {
            sim_seed: f.sim_seed.to_string(),
            parent: Some(f.parent.clone()),
            ..trajectory_row(&meta, f.id.clone(), rel, scenario, f.size_bytes, &f.sha256)
        });
    }
    let mut per_scenario: BTreeMap<usize, NewScenario> = BTreeMap::new();
    for a in &outcome.attempts {
        let s = per_scenario
            .entry(a.scenario_index)
            .or_insert_with(|| NewScenario {
                scenario_index: a.scenario_index as i64,
                object_id: a.object_id.to_string(),
                env_id: i64::from(a.env_id.0),
                pose_id: i64::from(a.pose_id.0),
                attempts: 0,
                successes: 0,
            });
        s.attempts += 1;
        s.successes += i64::from(a.success);
    }
    let report_json = format!("{out_rel}/report.json");
    let report_html = format!("{out_rel}/report.html");
    write_atomic(
        &ctx.data_dir.join(&report_json),
        &serde_json::to_vec_pretty(report).context("encoding the report")?,
    )?;
    write_atomic(
        &ctx.data_dir.join(&report_html),
        html(ctx.job.id, report).as_bytes(),
    )?;

    let dataset = NewDataset {
        task: task.as_str().into(),
        source: "augmented".into(),
        dir: out_rel.clone(),
        config_hash: report.config_hash.clone(),
        objects: report.objects as i64,
        envs: report.envs as i64,
        poses: report.poses as i64,
        configs: report.configs as i64,
        attempts: report.attempts as i64,
        successes: report.successes as i64,
    };
    // The report's figures (the per-object and per-category tallies are in report.json) and
    // where the run went.
    let mut result = serde_json::to_value(report).context("encoding the report")?;
    if let Some(o) = result.as_object_mut() {
        for k in ["coverage_complete", "per_object", "per_category"] {
            o.remove(k);
        }
        o.insert("kind".into(), json!("augment"));
        o.insert("task".into(), json!(task.as_str()));
        o.insert("dir".into(), json!(out_rel));
        o.insert("report_json".into(), json!(report_json));
        o.insert("report_html".into(), json!(report_html));
    }
    Ok(JobOutput {
        result,
        dataset: Some((dataset, per_scenario.into_values().collect(), trajectories)),
        seed_replay: None,
        object_prepared: None,
        seed_made: None,
        failures: crate::failures::of_augment(&ctx.data_dir, &out_rel)?,
        failure_file: None,
    })
}

/// Temp file in the same directory, fsync, rename, fsync the directory.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(dexfly_infra::fs::write_atomic(path, bytes)?)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn html(job_id: i64, r: &AugmentReport) -> String {
    let mut rows = String::new();
    for o in &r.per_object {
        rows.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            esc(o.object.as_str()),
            esc(&o.category),
            o.attempts,
            o.successes
        ));
    }
    let warnings: String = r
        .warnings
        .iter()
        .map(|w| format!("<li>{}</li>", esc(w)))
        .collect();
    format!(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>Job {job_id}: augment</title></head><body>\n\
         <h1>Job {job_id}: A_EP augmentation ({task})</h1>\n\
         <p>{summary}.</p>\n\
         <table border=\"1\"><tr><th>object</th><th>category</th><th>attempts</th><th>successes</th></tr>\n{rows}</table>\n\
         <ul>{warnings}</ul>\n<p>config hash <code>{hash}</code></p>\n</body></html>\n",
        task = r.task,
        summary = esc(&r.summary()),
        hash = esc(&r.config_hash),
    )
}
