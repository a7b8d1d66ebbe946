//! The run directory: `run.json` (the manifest), `stages/<name>.json` markers and atomic writes.
//! A stage is complete exactly when its marker exists; the marker holds the stage's output, so a
//! re-run reads it back instead of redoing the work.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::{Error, Result};

pub const MANIFEST: &str = "run.json";
pub const STAGES_DIR: &str = "stages";
pub const REPORT_JSON: &str = "report.json";
pub const REPORT_HTML: &str = "report.html";

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Write `bytes` to `path` atomically: temp file in the same directory, fsync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("file");
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(io_err(dir))?;
    tmp.write_all(bytes).map_err(io_err(path))?;
    tmp.as_file().sync_all().map_err(io_err(path))?;
    tmp.persist(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e.error,
    })?;
    Ok(())
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut buf = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::Invalid(format!("encoding {}: {e}", path.display())))?;
    buf.push(b'\n');
    write_atomic(path, &buf)
}

pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    serde_json::from_slice(&bytes).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))
}

/// A run directory.
#[derive(Debug, Clone)]
pub struct RunDir {
    pub root: PathBuf,
}

impl RunDir {
    pub fn new(root: &Path) -> Self {
        RunDir {
            root: root.to_path_buf(),
        }
    }

    pub fn path(&self, rel: &str) -> PathBuf {
        self.root.join(rel)
    }

    pub fn marker(&self, stage: &str) -> PathBuf {
        self.root.join(STAGES_DIR).join(format!("{stage}.json"))
    }

    pub fn is_done(&self, stage: &str) -> bool {
        self.marker(stage).is_file()
    }

    /// Stage names with a marker, sorted.
    pub fn done_stages(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.root.join(STAGES_DIR))
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                (!n.starts_with('.'))
                    .then(|| n.strip_suffix(".json").map(str::to_string))
                    .flatten()
            })
            .collect();
        v.sort();
        v
    }

    /// A directory a stage writes into, emptied first (leftovers of a killed attempt were never
    /// marked complete).
    pub fn fresh_dir(&self, rel: &str) -> Result<PathBuf> {
        let p = self.path(rel);
        if p.exists() {
            std::fs::remove_dir_all(&p).map_err(io_err(&p))?;
        }
        std::fs::create_dir_all(&p).map_err(io_err(&p))?;
        Ok(p)
    }
}
