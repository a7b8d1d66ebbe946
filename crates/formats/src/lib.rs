//! Datasets from outside, checked before anything is imported: a LeRobot v3.0 directory or a
//! robomimic HDF5 file is recognised, only its headers are read (LeRobot's `meta/info.json`;
//! HDF5 attributes and dataset shapes, no data), and they are held against this project's layout
//! of a task (`dexfly_core::Layout`, the one place naming every dimension). The import itself
//! (parquet and HDF5 data → MCAP trajectories) is `dexfly-export`'s `import`; this crate has no
//! arrow or parquet so that the HTTP server can check an upload with it.
//!
//! # API
//! - [`inspect`]`(path, &`[`InspectOptions`]`) -> Result<`[`Inspected`]`>`: format, task,
//!   episodes, frames, fps, the features that will be imported and those that will not (with why).
//! - [`FormatError`]: not a dataset, an unsupported version, an unreadable file, the first
//!   [`FormatError::Mismatch`] (in a stable order), or a task the layouts cannot tell apart.
//! - [`lerobot`] and [`robomimic`]: the names both sides of the import share.

mod check;
mod error;
pub mod lerobot;
pub mod robomimic;

use std::path::{Path, PathBuf};

use dexfly_core::Task;
use serde::Serialize;

pub use error::{FormatError, Result};

/// What `dexfly-export` names the HDF5 file of an export into a directory.
pub const HDF5_FILE_NAME: &str = "dataset.hdf5";

/// The two formats an import reads (the names are `dexfly-spec`'s `ExportFormat` names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Format {
    /// LeRobot dataset format v3.0: a directory with `meta/info.json` and parquet data.
    #[serde(rename = "lerobot")]
    LeRobot,
    /// robomimic HDF5: one file, `data/demo_N` groups.
    #[serde(rename = "hdf5")]
    Hdf5,
}

impl Format {
    pub fn as_str(self) -> &'static str {
        match self {
            Format::LeRobot => "lerobot",
            Format::Hdf5 => "hdf5",
        }
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct InspectOptions {
    /// The task to check the dataset against. Without it: the task the dataset records (our own
    /// exports), else the one task whose layout fits.
    pub task: Option<Task>,
}

/// A dataset's headers, checked: what an import of it reads.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inspected {
    pub format: Format,
    /// What is read: the LeRobot root, or the HDF5 file (a directory holding only an HDF5
    /// export's [`HDF5_FILE_NAME`] resolves to that file).
    pub path: PathBuf,
    pub task: Task,
    pub episodes: usize,
    pub frames: u64,
    /// Frames per second, where the dataset states it (LeRobot always; robomimic files from
    /// dexfly-export in `env_args`).
    pub fps: Option<f32>,
    /// The features that will be imported, in the order they were checked.
    pub features: Vec<String>,
    /// `"<feature>: <why it is not imported>"`, e.g. camera frames, which exports render again.
    pub ignored: Vec<String>,
    /// Written by dexfly-export: its metadata restore each trajectory's own (scenario, source,
    /// iteration, seeds, ids, file names) instead of an import's defaults.
    pub dexfly_meta: bool,
}

/// Recognises the dataset at `path` and checks its headers against the task's layout.
pub fn inspect(path: &Path, options: &InspectOptions) -> Result<Inspected> {
    match detect(path)? {
        (Format::LeRobot, root) => lerobot::inspect(&root, options),
        (Format::Hdf5, file) => robomimic::inspect(&file, options),
    }
}

/// The format of `path` and what to read: a directory with `meta/info.json` is LeRobot, an
/// `.hdf5`/`.h5` file (or a directory with [`HDF5_FILE_NAME`] and no `meta/info.json`) robomimic.
pub fn detect(path: &Path) -> Result<(Format, PathBuf)> {
    if path.is_dir() {
        if path.join(lerobot::INFO_FILE).is_file() {
            return Ok((Format::LeRobot, path.to_owned()));
        }
        let file = path.join(HDF5_FILE_NAME);
        if file.is_file() {
            return Ok((Format::Hdf5, file));
        }
        return Err(FormatError::NotADataset(path.to_owned()));
    }
    let hdf5 = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("hdf5") || e.eq_ignore_ascii_case("h5"));
    if hdf5 && path.is_file() {
        return Ok((Format::Hdf5, path.to_owned()));
    }
    Err(FormatError::NotADataset(path.to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_are_recognised_by_their_layout_on_disk() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path();
        assert!(matches!(detect(p), Err(FormatError::NotADataset(_))));
        std::fs::write(p.join("x.mcap"), b"").unwrap();
        assert!(matches!(
            detect(&p.join("x.mcap")),
            Err(FormatError::NotADataset(_))
        ));
        assert!(matches!(
            detect(&p.join("missing.hdf5")),
            Err(FormatError::NotADataset(_))
        ));
        std::fs::write(p.join(HDF5_FILE_NAME), b"").unwrap();
        assert_eq!(detect(p).unwrap(), (Format::Hdf5, p.join(HDF5_FILE_NAME)));
        std::fs::write(p.join("d.H5"), b"").unwrap();
        assert_eq!(detect(&p.join("d.H5")).unwrap().0, Format::Hdf5);
        std::fs::create_dir_all(p.join("meta")).unwrap();
        std::fs::write(p.join(lerobot::INFO_FILE), b"{}").unwrap();
        assert_eq!(detect(p).unwrap(), (Format::LeRobot, p.to_owned()));
        // Not an HDF5 file at all: unreadable, not a panic.
        let e = inspect(&p.join("d.H5"), &InspectOptions::default()).unwrap_err();
        assert!(matches!(e, FormatError::Unreadable { .. }), "{e}");
    }

    #[test]
    fn format_names_are_the_export_names() {
        for f in [Format::LeRobot, Format::Hdf5] {
            assert_eq!(
                serde_json::to_value(f).unwrap(),
                serde_json::json!(f.as_str())
            );
        }
    }
}
