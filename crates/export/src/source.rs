//! The input side of an export: finding the trajectory files of a dataset directory and turning
//! each validated [`Trajectory`] into flat per-frame columns, read on several threads but handed
//! to the writer in file order so episode indices are deterministic.

use std::path::{Path, PathBuf};
use std::sync::mpsc;

use dexfly_core::{Layout, Trajectory, TrajectoryMeta};

use crate::frames::{self, CameraFrames, FrameSpec};
use crate::{ExportError, Result};

/// Every `.mcap` file under `dir` (recursively, skipping hidden entries such as augment's
/// `.staging/`), sorted by path. `dir` may also be one `.mcap` file. For an augment output this is
/// exactly `trajectories/*.mcap`.
pub fn find_trajectories(dir: &Path) -> Result<Vec<PathBuf>> {
    if dir.is_file() {
        if dir.extension().is_some_and(|e| e == "mcap") {
            return Ok(vec![dir.to_owned()]);
        }
        return Err(ExportError::NotADataset(dir.to_owned()));
    }
    if !dir.is_dir() {
        return Err(ExportError::NotADataset(dir.to_owned()));
    }
    let mut files = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|e| ExportError::io("list", &d, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| ExportError::io("list", &d, e))?;
            let name = entry.file_name();
            if name.to_string_lossy().starts_with('.') {
                continue;
            }
            let path = entry.path();
            let kind = entry
                .file_type()
                .map_err(|e| ExportError::io("stat", &path, e))?;
            if kind.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "mcap") {
                files.push(path);
            }
        }
    }
    if files.is_empty() {
        return Err(ExportError::NoTrajectories(dir.to_owned()));
    }
    files.sort();
    Ok(files)
}

/// One trajectory as export columns: row `i` of every vector is control step `i`.
#[derive(Debug, Clone)]
pub struct Episode {
    pub meta: TrajectoryMeta,
    /// File stem (the trajectory id for augment outputs).
    pub id: String,
    /// Path of the source file relative to the dataset directory.
    pub file: String,
    pub len: usize,
    pub obs_dim: usize,
    pub action_dim: usize,
    /// `len × obs_dim`, row-major, in [`Layout::obs_names`] order.
    pub obs: Vec<f32>,
    /// `len × action_dim`, row-major, in [`Layout::action_names`] order.
    pub action: Vec<f32>,
    /// Seconds since the episode start.
    pub t: Vec<f32>,
    /// Reward received for the step's action.
    pub reward: Vec<f32>,
    /// Success flag after the step's action.
    pub success: Vec<bool>,
    /// Camera frames, one entry per exported camera (empty without `--cameras`).
    pub cameras: Vec<CameraFrames>,
}

impl Episode {
    pub fn from_trajectory(traj: Trajectory, id: String, file: String) -> Episode {
        let layout = Layout::of(traj.meta.task);
        let (obs_dim, action_dim) = (layout.obs_dim(), layout.action_dim());
        let len = traj.steps.len();
        let mut obs = Vec::with_capacity(len * obs_dim);
        let mut action = Vec::with_capacity(len * action_dim);
        let mut t = Vec::with_capacity(len);
        let mut reward = Vec::with_capacity(len);
        let mut success = Vec::with_capacity(len);
        for s in &traj.steps {
            obs.extend(s.obs.to_vec());
            action.extend(s.action.to_vec());
            t.push(s.t);
            reward.push(s.reward);
            success.push(s.success);
        }
        Episode {
            meta: traj.meta,
            id,
            file,
            len,
            obs_dim,
            action_dim,
            obs,
            action,
            t,
            reward,
            success,
            cameras: Vec::new(),
        }
    }

    pub fn obs_row(&self, i: usize) -> &[f32] {
        &self.obs[i * self.obs_dim..(i + 1) * self.obs_dim]
    }

    pub fn action_row(&self, i: usize) -> &[f32] {
        &self.action[i * self.action_dim..(i + 1) * self.action_dim]
    }
}

/// The path an export records for `file`: relative to `root` (its own name when it is `root`).
pub(crate) fn recorded(root: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(root).unwrap_or(file);
    let rel = if rel.as_os_str().is_empty() {
        file.file_name().map(Path::new).unwrap_or(file)
    } else {
        rel
    };
    rel.to_string_lossy().into_owned()
}

/// Reads and validates `file` into an [`Episode`] recorded as `rel` (its id: `rel`'s stem).
pub(crate) fn read_episode(file: &Path, rel: &str, frames: &FrameSpec) -> Result<Episode> {
    let traj = dexfly_dataset::read_trajectory(file).map_err(|cause| ExportError::Read {
        path: file.to_owned(),
        cause,
    })?;
    let id = Path::new(rel)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let cameras = frames::render_episode(&traj, frames).map_err(|cause| ExportError::Render {
        path: file.to_owned(),
        cause,
    })?;
    let mut ep = Episode::from_trajectory(traj, id, rel.to_string());
    ep.cameras = cameras;
    Ok(ep)
}

/// Runs `read(i)` for `i in 0..n` on `threads` threads and hands the results to `consume` in index
/// order. Thread `w` reads `w, w + threads, …` into its own 2-slot channel, so at most
/// `3 × threads` results are in memory at once; an error from `consume` stops the readers.
pub(crate) fn read_in_order<T: Send>(
    n: usize,
    threads: usize,
    read: impl Fn(usize) -> T + Sync,
    mut consume: impl FnMut(usize, T) -> Result<()>,
) -> Result<()> {
    let threads = threads.clamp(1, n.max(1));
    std::thread::scope(|s| {
        let mut receivers = Vec::with_capacity(threads);
        for w in 0..threads {
            let (tx, rx) = mpsc::sync_channel(2);
            receivers.push(rx);
            let read = &read;
            s.spawn(move || {
                for i in (w..n).step_by(threads) {
                    if tx.send(read(i)).is_err() {
                        break;
                    }
                }
            });
        }
        for i in 0..n {
            let item = receivers[i % threads]
                .recv()
                .map_err(|_| ExportError::ReaderPanicked)?;
            consume(i, item)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_arrive_in_order_whatever_the_thread_count() {
        for threads in [1, 2, 3, 8] {
            let mut seen = Vec::new();
            read_in_order(
                10,
                threads,
                |i| i * 2,
                |i, v| {
                    assert_eq!(v, i * 2);
                    seen.push(i);
                    Ok(())
                },
            )
            .unwrap();
            assert_eq!(seen, (0..10).collect::<Vec<_>>());
        }
    }

    #[test]
    fn a_consumer_error_stops_the_run() {
        let r = read_in_order(
            100,
            2,
            |i| i,
            |i, _| {
                if i == 3 {
                    Err(ExportError::ReaderPanicked)
                } else {
                    Ok(())
                }
            },
        );
        assert!(matches!(r, Err(ExportError::ReaderPanicked)));
    }
}
