//! `export`: a stored dataset in LeRobot v3.0 or robomimic HDF5 form, written once to
//! `data/exports/dataset-<id>-<format>/` (staged in a hidden folder beside it and published by
//! one rename, so the server never streams half an export). A stored dataset never changes, so
//! a finished export is kept and later jobs for it end at once.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use dexfly_export::{ExportOptions, export_named};
use dexfly_store::spec::Stage;
use dexfly_store::{ExportOverrides, JobPayload, Progress};
use serde_json::json;

use crate::jobs::{JobCtx, JobOutput};

pub fn run(ctx: &JobCtx) -> Result<JobOutput> {
    let payload: JobPayload =
        serde_json::from_value(ctx.job.payload.clone()).context("reading the job payload")?;
    let ov = ExportOverrides::parse(&payload.overrides).map_err(|e| anyhow!("overrides: {e}"))?;
    let out = ctx.data_dir.join(ov.rel_dir());
    let detail = json!({ "dataset_id": ov.dataset_id, "format": ov.format, "cameras": ov.cameras });
    let total = ctx.dataset_files.len();
    let cached = out.exists();
    let t0 = std::time::Instant::now();
    let (episodes, frames) = if cached {
        tracing::info!(job = ctx.job.id, path = %out.display(), "export exists; nothing to build");
        (None, None)
    } else {
        if total == 0 {
            bail!("dataset {} has no trajectories to export", ov.dataset_id);
        }
        remove_stale_staging(&ctx.data_dir.join("exports"), &ov.dir_name())?;
        // Recorded as `trajectories/<name>.mcap`: an export names no storage folder.
        let files = ctx
            .dataset_files
            .iter()
            .map(|(rel, name)| {
                Ok((
                    confined(&ctx.data_dir, rel)?,
                    format!("trajectories/{name}.mcap"),
                ))
            })
            .collect::<Result<Vec<_>>>()?;
        let report = |done: usize| {
            ctx.report(Progress {
                stage: Stage::Export,
                iteration: None,
                done: done as i64,
                total: total as i64,
                detail: detail.clone(),
            })
        };
        report(0);
        let options = ExportOptions {
            threads: match ctx.threads {
                0 => ExportOptions::default().threads,
                n => n,
            },
            cameras: ov.cameras.clone(),
            image_size: ov.image_size(),
            ..Default::default()
        };
        let r = export_named(files, ov.format, &out, &options, &|done, _| report(done))
            .with_context(|| format!("exporting dataset {} as {}", ov.dataset_id, ov.format))?;
        tracing::info!(
            job = ctx.job.id,
            dataset = ov.dataset_id,
            format = %ov.format,
            episodes = r.episodes,
            frames = r.frames,
            wall_s = r.wall_s,
            "export built"
        );
        (Some(r.episodes), Some(r.frames))
    };
    Ok(JobOutput {
        result: json!({
            "kind": "export",
            "dataset_id": ov.dataset_id,
            "format": ov.format,
            "path": ov.rel_dir(),
            "cached": cached,
            "episodes": episodes,
            "frames": frames,
            "wall_s": t0.elapsed().as_secs_f64(),
        }),
        ..Default::default()
    })
}

/// A stored relative path under the data directory (the store's paths are written by the
/// service itself, but a path that leaves the data directory is refused all the same).
fn confined(data_dir: &Path, rel: &str) -> Result<PathBuf> {
    dexfly_infra::fs::under(data_dir, rel).ok_or_else(|| {
        anyhow!("trajectory path `{rel}` is not a plain path under the data directory")
    })
}

/// Staging folders (`.<name>.<random>`) of this export left by an attempt that died mid-way.
/// Only one job builds an export at a time (the server joins a running one), so any staging
/// folder of this name is dead; other exports' folders are left alone.
fn remove_stale_staging(exports: &Path, name: &str) -> Result<()> {
    let prefix = format!(".{name}.");
    let Ok(entries) = std::fs::read_dir(exports) else {
        return Ok(());
    };
    for e in entries.flatten() {
        if e.file_name().to_string_lossy().starts_with(&prefix) {
            tracing::info!(path = %e.path().display(), "removing an interrupted export");
            std::fs::remove_dir_all(e.path())
                .with_context(|| format!("removing {}", e.path().display()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_outside_the_data_directory_are_refused() {
        let root = Path::new("/data");
        assert_eq!(
            confined(root, "jobs/1/a.mcap").unwrap(),
            PathBuf::from("/data/jobs/1/a.mcap")
        );
        for bad in ["../etc/passwd", "/etc/passwd", "jobs/../../x", "./a"] {
            assert!(confined(root, bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn only_this_exports_staging_folders_are_removed() {
        let d = tempfile::tempdir().unwrap();
        for n in [
            ".dataset-1-hdf5.ab12",
            ".dataset-10-hdf5.cd34",
            "dataset-1-hdf5",
        ] {
            std::fs::create_dir(d.path().join(n)).unwrap();
        }
        remove_stale_staging(d.path(), "dataset-1-hdf5").unwrap();
        let mut left: Vec<_> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        assert_eq!(left, [".dataset-10-hdf5.cd34", "dataset-1-hdf5"]);
    }
}
