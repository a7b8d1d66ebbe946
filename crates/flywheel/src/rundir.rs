//! The run directory: `run.json` (the [`Manifest`]), `stages/<key>.json` markers and atomic
//! writes. A stage is complete exactly when its marker exists; the marker holds the stage's
//! output, so a re-run reads it back instead of redoing the work. [`StageKey`] is the one place
//! that names a marker.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use dexfly_augment::ScenarioSpec;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::plan::{FlywheelConfig, Plan};
use crate::{Error, Result, Stage};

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

/// Replaces `path` with `bytes` atomically and durably (`dexfly_infra::fs::write_atomic`).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    dexfly_infra::fs::write_atomic(path, bytes).map_err(io_err(path))
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    dexfly_infra::fs::write_json(path, value).map_err(io_err(path))
}

pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    serde_json::from_slice(&bytes).map_err(|e| crate::corrupt(path, e))
}

/// A stage of a run: which stage, in which iteration (0 for run-level stages: the warm-up, the
/// report). Its marker is `stages/<key>.json` with key `iter-<i>-<stage>` or `<stage>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct StageKey {
    pub stage: Stage,
    pub iteration: usize,
}

impl StageKey {
    pub fn new(stage: Stage, iteration: usize) -> Self {
        StageKey { stage, iteration }
    }
}

impl fmt::Display for StageKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.iteration > 0 {
            write!(f, "iter-{}-{}", self.iteration, self.stage)
        } else {
            write!(f, "{}", self.stage)
        }
    }
}

/// `run.json`: what the run is and where its artifacts are.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub generator: String,
    pub config: FlywheelConfig,
    pub config_hash: String,
    pub seed_file: String,
    pub seed_sha256: String,
    pub plan: Plan,
    /// The final `T_OEP` (the headline).
    pub oep: Vec<ScenarioSpec>,
    /// The development `T_OEP`; empty in runs made before it existed.
    #[serde(default)]
    pub oep_dev: Vec<ScenarioSpec>,
    pub stages_done: Vec<String>,
    /// Per iteration: dataset directory(ies), base and residual models.
    pub artifacts: BTreeMap<String, String>,
}

/// The SHA-256 of a config's JSON: a resumed run must have the same.
pub fn config_hash(cfg: &FlywheelConfig) -> String {
    // Keeping failed attempts' files changes no result (as for A_EP's own hash).
    let mut canonical = cfg.clone();
    canonical.augment.keep_failed = false;
    let json = serde_json::to_vec(&canonical).unwrap_or_default();
    hex::encode(Sha256::digest(&json))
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

    /// The marker file of `key`.
    pub fn marker(&self, key: StageKey) -> PathBuf {
        self.root.join(STAGES_DIR).join(format!("{key}.json"))
    }

    pub fn is_done(&self, key: StageKey) -> bool {
        self.marker(key).is_file()
    }

    /// The output a finished stage recorded, if it has finished (and its marker reads).
    pub fn read_marker<T: DeserializeOwned>(&self, key: StageKey) -> Option<T> {
        read_json(&self.marker(key)).ok()
    }

    /// Records `key` as finished with `out` as its output.
    pub fn write_marker<T: Serialize>(&self, key: StageKey, out: &T) -> Result<()> {
        write_json(&self.marker(key), out)
    }

    pub fn manifest(&self) -> Result<Manifest> {
        read_json(&self.path(MANIFEST))
    }

    pub fn write_manifest(&self, m: &Manifest) -> Result<()> {
        write_json(&self.path(MANIFEST), m)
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
