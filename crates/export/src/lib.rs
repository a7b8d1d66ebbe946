//! Dataset exports: the trajectories of a dataset directory (what `dexfly augment` writes, or any
//! folder of `.mcap` trajectory files) as a LeRobot v3.0 dataset or a robomimic HDF5 file, so users
//! train on generated data with the tools they already use. Every trajectory is read through
//! `dexfly-dataset`'s validating reader; the dimension names come from `dexfly_core::Layout`.
//!
//! Kept out of `dexfly-dataset` on purpose: arrow/parquet and libhdf5 are the heaviest builds in the
//! workspace and only the CLI (and the server's archive route) need them.
//!
//! # API
//! - [`export`]`(dataset, format, out, &options, progress) -> Result<`[`ExportReport`]`>`
//! - [`find_trajectories`]`(dir)`: the files an export reads, in episode order.
//! - [`import()`]`(input, out, &options, progress) -> Result<`[`ImportReport`]`>`: the reverse, a
//!   LeRobot v3.0 or robomimic HDF5 dataset as a directory of MCAP trajectories (our own exports
//!   come back as they were); [`import_episode`] for one episode as a seed.
//!
//! Output is built in a hidden staging folder next to `out` and renamed into place at the end,
//! so a failed or interrupted export never leaves a half-written dataset at `out`.

mod direct_chunk;
mod error;
mod frames;
pub mod import;
pub mod lerobot;
pub mod robomimic;
mod source;
mod stats;

use std::path::{Path, PathBuf};
use std::time::Instant;

use dexfly_core::Task;

pub use error::{ExportError, Result};
pub use frames::{CameraFrames, DEFLATE_LEVEL, DeflatedFrame, FrameSpec};
pub use import::{ImportOptions, ImportReport, ImportedFile, import, import_episode};
pub use source::{Episode, find_trajectories};

/// File name of the HDF5 export inside an output directory.
pub const HDF5_FILE_NAME: &str = "dataset.hdf5";

/// The export formats are dexfly-spec's vocabulary (`lerobot`, `hdf5`/`robomimic`).
pub use dexfly_spec::ExportFormat as Format;

#[derive(Debug, Clone)]
pub struct ExportOptions {
    /// Threads that read and decode trajectory files (the writer is one more).
    pub threads: usize,
    /// LeRobot: start a new data file once one reaches this size.
    pub data_file_size_mb: usize,
    /// Cameras to render into the export (`observation.images.<camera>` in LeRobot,
    /// `obs/<camera>_image` and `obs/<camera>_depth` in HDF5); empty = state only.
    pub cameras: Vec<String>,
    /// Width and height of the camera images, pixels.
    pub image_size: u32,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions {
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            data_file_size_mb: lerobot::DEFAULT_DATA_FILE_SIZE_MB,
            cameras: Vec::new(),
            image_size: dexfly_render::CameraCatalog::bundled().image_size,
        }
    }
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ExportReport {
    pub format: &'static str,
    pub task: Task,
    /// The dataset directory (LeRobot) or HDF5 file written.
    pub out: PathBuf,
    pub episodes: usize,
    pub frames: u64,
    pub wall_s: f64,
    pub frames_per_s: f64,
}

/// One output format: takes episodes in order, then writes its metadata.
pub(crate) trait Sink {
    fn push(&mut self, ep: &Episode) -> Result<()>;
    fn finish(self: Box<Self>) -> Result<()>;
}

/// Exports every trajectory under `dataset` to `out`. For LeRobot `out` is the dataset root; for
/// HDF5 it is the file when it ends in `.hdf5`/`.h5`, else a directory that gets
/// [`HDF5_FILE_NAME`]. `out` must not exist yet (an empty directory is fine). `progress(done,
/// total)` is called after each episode. All trajectories must be of one task.
pub fn export(
    dataset: &Path,
    format: Format,
    out: &Path,
    options: &ExportOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ExportReport> {
    let files = find_trajectories(dataset)?;
    let root = if dataset.is_dir() {
        dataset
    } else {
        dataset.parent().unwrap_or(Path::new("."))
    };
    export_files(root, files, format, out, options, progress)
}

/// [`export`] of a given list of trajectory files (exported in this order); `root` is the
/// directory their recorded relative paths start from.
pub fn export_files(
    root: &Path,
    files: Vec<PathBuf>,
    format: Format,
    out: &Path,
    options: &ExportOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ExportReport> {
    if files.is_empty() {
        return Err(ExportError::NoTrajectories(root.to_owned()));
    }
    let named = files
        .into_iter()
        .map(|f| {
            let rel = source::recorded(root, &f);
            (f, rel)
        })
        .collect();
    export_named(named, format, out, options, progress)
}

/// [`export`] of given trajectory files, each with the path the export records for it (its
/// `file` in `meta/dexfly_episodes.jsonl` and the HDF5 attrs; its stem is the episode's id). The
/// service exports a stored dataset this way: its rows' files, recorded as
/// `trajectories/<name>.mcap` whatever the folders they are stored in, so an export names no
/// storage path and imports back into the same names.
pub fn export_named(
    files: Vec<(PathBuf, String)>,
    format: Format,
    out: &Path,
    options: &ExportOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ExportReport> {
    let t0 = Instant::now();
    if files.is_empty() {
        return Err(ExportError::NoTrajectories(out.to_owned()));
    }
    let single_file = format == Format::Hdf5
        && out
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("hdf5") || e.eq_ignore_ascii_case("h5"));
    check_output(out)?;
    let staging = staging_beside(out, "export")?;

    let cams = &options.cameras;
    if let Some((_, c)) = cams
        .iter()
        .enumerate()
        .find(|(i, c)| cams[..*i].contains(c))
    {
        return Err(ExportError::Cameras(format!("`{c}` is listed twice")));
    }
    let spec = FrameSpec {
        cameras: options.cameras.clone(),
        image_size: options.image_size,
        png: format == Format::LeRobot,
        raw: false,
        deflate: format == Format::Hdf5,
        stats: format == Format::LeRobot,
    };
    let mut sink: Option<Box<dyn Sink>> = None;
    let mut task = None;
    let mut frames = 0u64;
    let total = files.len();
    source::read_in_order(
        files.len(),
        options.threads,
        |i| source::read_episode(&files[i].0, &files[i].1, &spec),
        |i, ep| {
            let ep = ep?;
            let (expected_task, expected_hz) =
                *task.get_or_insert((ep.meta.task, ep.meta.control_hz));
            if ep.meta.task != expected_task {
                return Err(ExportError::MixedTasks {
                    path: files[i].0.clone(),
                    expected: expected_task,
                    found: ep.meta.task,
                });
            }
            if ep.meta.control_hz != expected_hz {
                return Err(ExportError::MixedRates {
                    path: files[i].0.clone(),
                    expected: expected_hz,
                    found: ep.meta.control_hz,
                });
            }
            let s = match &mut sink {
                Some(s) => s,
                None => sink.insert(match format {
                    Format::LeRobot => Box::new(lerobot::LeRobotWriter::new(
                        staging.path(),
                        &ep,
                        options.data_file_size_mb,
                    )?),
                    Format::Hdf5 => Box::new(robomimic::RobomimicWriter::new(
                        &staging.path().join(HDF5_FILE_NAME),
                        &ep,
                    )?),
                }),
            };
            s.push(&ep)?;
            frames += ep.len as u64;
            progress(i + 1, total);
            Ok(())
        },
    )?;
    sink.expect("at least one trajectory was read").finish()?;

    // Publish: the staging folder becomes `out` (or its one file does).
    let staged = staging.keep();
    let (from, to) = if single_file {
        (staged.join(HDF5_FILE_NAME), out.to_owned())
    } else {
        if out.is_dir() {
            std::fs::remove_dir(out).map_err(|e| ExportError::io("replace", out, e))?;
        }
        (staged.clone(), out.to_owned())
    };
    std::fs::rename(&from, &to).map_err(|e| ExportError::io("publish", &to, e))?;
    if single_file {
        std::fs::remove_dir(&staged).map_err(|e| ExportError::io("remove", &staged, e))?;
    }
    let written = match (format, single_file) {
        (Format::Hdf5, false) => out.join(HDF5_FILE_NAME),
        _ => out.to_owned(),
    };
    let wall_s = t0.elapsed().as_secs_f64();
    Ok(ExportReport {
        format: format.as_str(),
        task: task.expect("at least one trajectory was read").0,
        out: written,
        episodes: total,
        frames,
        wall_s,
        frames_per_s: frames as f64 / wall_s.max(1e-9),
    })
}

/// `out` must be new, or an empty directory.
fn check_output(out: &Path) -> Result<()> {
    match std::fs::read_dir(out) {
        Ok(mut entries) => {
            if entries.next().is_some() {
                return Err(ExportError::OutputExists(out.to_owned()));
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(_) => Err(ExportError::OutputExists(out.to_owned())),
    }
}

/// A hidden staging folder (`.<name>.XXXX`) beside `out` (its folder created), where an export
/// or import is built before one rename publishes it.
pub(crate) fn staging_beside(out: &Path, default_name: &str) -> Result<tempfile::TempDir> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| ExportError::io("create", &parent, e))?;
    let staging = tempfile::Builder::new()
        .prefix(&format!(
            ".{}.",
            out.file_name()
                .map_or(default_name.into(), |n| n.to_string_lossy())
        ))
        .tempdir_in(&parent)
        .map_err(|e| ExportError::io("create staging folder in", &parent, e))?;
    Ok(staging)
}
