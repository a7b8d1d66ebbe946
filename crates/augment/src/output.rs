//! The output directory of a run: `trajectories/<id>.mcap`, `attempts.jsonl` (every attempt) and
//! `manifest.json` (config, report, files), each published atomically (temp file + fsync +
//! rename). Successes are written to a hidden staging folder while the run goes and only the
//! downsampled ones are moved into `trajectories/`, so no half-written or discarded file is ever
//! visible there; the manifest is written last and marks a finished run.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::augmentor::AugmentReport;
use crate::config::AugmentConfig;
use crate::{Error, Result};

pub const TRAJECTORIES_DIR: &str = "trajectories";
pub const ATTEMPTS_FILE: &str = "attempts.jsonl";
pub const MANIFEST_FILE: &str = "manifest.json";
pub(crate) const STAGING_DIR: &str = ".staging";
/// The run's source demos (hidden, like `FAILED_DIR`: no reader of `trajectories` takes them).
pub const SOURCES_DIR: &str = ".sources";
/// With `keep_failed`: the failed attempts' trajectories.
pub const FAILED_DIR: &str = ".failed";

/// One written trajectory.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestFile {
    pub id: String,
    /// Relative to the output directory.
    pub path: String,
    pub size_bytes: u64,
    pub sha256: String,
    pub scenario_index: usize,
    pub try_index: u32,
    pub object_id: String,
    pub env_id: u32,
    pub pose_id: u32,
    pub sim_seed: u64,
    pub parent: String,
}

/// A source demo the run used.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestSource {
    pub id: String,
    pub object_id: String,
    pub env_id: u32,
    pub pose_id: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub generator: String,
    pub config: AugmentConfig,
    pub config_hash: String,
    pub sources: Vec<ManifestSource>,
    pub report: AugmentReport,
    pub files: Vec<ManifestFile>,
}

/// Create `out` (and its staging folder), refusing a directory that already holds a finished run.
pub(crate) fn prepare(out: &Path) -> Result<()> {
    if out.join(MANIFEST_FILE).exists() {
        return Err(Error::OutputExists(out.to_owned()));
    }
    let staging = out.join(STAGING_DIR);
    for dir in [SOURCES_DIR, FAILED_DIR] {
        let dir = out.join(dir);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io("create", &dir, e))?;
    }
    // Left over from an interrupted run: nothing in it was ever published.
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(|e| Error::io("remove", &staging, e))?;
    }
    for dir in [staging, out.join(TRAJECTORIES_DIR)] {
        std::fs::create_dir_all(&dir).map_err(|e| Error::io("create", &dir, e))?;
    }
    Ok(())
}

pub(crate) fn staging_path(out: &Path, id: &str) -> PathBuf {
    out.join(STAGING_DIR).join(format!("{id}.mcap"))
}

pub(crate) fn source_rel_path(id: &str) -> String {
    format!("{SOURCES_DIR}/{id}.mcap")
}

pub(crate) fn failed_rel_path(scenario: usize, try_index: u32) -> String {
    format!("{FAILED_DIR}/{scenario}-{try_index}.mcap")
}

pub(crate) fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|e| Error::io("read", path, e))?;
    serde_json::from_slice(&bytes)
        .map_err(|e| Error::io("parse", path, std::io::Error::other(e.to_string())))
}

pub(crate) fn final_rel_path(id: &str) -> String {
    format!("{TRAJECTORIES_DIR}/{id}.mcap")
}

/// Move a staged trajectory into `trajectories/` (same file system: an atomic rename).
pub(crate) fn publish(out: &Path, id: &str) -> Result<()> {
    let from = staging_path(out, id);
    let to = out.join(final_rel_path(id));
    std::fs::rename(&from, &to).map_err(|e| Error::io("rename", &from, e))
}

pub(crate) fn finish(out: &Path) -> Result<()> {
    let staging = out.join(STAGING_DIR);
    std::fs::remove_dir_all(&staging).map_err(|e| Error::io("remove", &staging, e))?;
    sync_dir(&out.join(TRAJECTORIES_DIR))
}

fn sync_dir(dir: &Path) -> Result<()> {
    dexfly_infra::fs::sync_dir(dir).map_err(|e| Error::io("fsync directory", dir, e))
}

/// One JSON object per line, written atomically (`dexfly_infra::fs`).
pub(crate) fn write_jsonl<T: Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    dexfly_infra::fs::write_jsonl(path, rows).map_err(|e| Error::io("write", path, e))
}

pub(crate) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    dexfly_infra::fs::write_json(path, value).map_err(|e| Error::io("write", path, e))
}
