//! Imports, the reverse of the exports: a LeRobot v3.0 directory or a robomimic HDF5 file becomes
//! a dataset directory of MCAP trajectories (`trajectories/<id>.mcap`, what augment and the
//! flywheel read), or one episode becomes a seed. `dexfly_formats::inspect` checks the headers
//! against the task's layout first; one reader per format (`lerobot.rs`, `robomimic.rs`, behind
//! `EpisodeReader`) hands episodes over in order as flat rows, and this module turns each into
//! a validated [`Trajectory`].
//!
//! Our own exports carry the metadata to restore each trajectory as it was (LeRobot
//! `meta/dexfly_episodes.jsonl`; HDF5 `dexfly_*` demo attributes and `env_args`), so export →
//! import → export writes the same dataset again. Files from other tools that fit the layout get
//! [`ImportOptions`]' defaults: the given object (the task's seed object in the CLI),
//! environment 0, pose 0, the object poses of the first frame, source `seed`, iteration 0, sim
//! seed 0, no subtasks, episodes named `import-NNNN`; without a success feature an episode counts
//! as a successful demonstration (its last step succeeds), without rewards they are 0, and
//! without timestamps steps are `1 / control_hz` apart.
//!
//! Not restored (neither export writes them): the 3D scene and frame names, each step's frame
//! poses. An HDF5 export also lacks the generator and the per-step success flags (all but the
//! last step read as not yet successful); its subtasks and config hash come back from exports
//! that write them (`dexfly_subtasks`, `dexfly_config_hash`).

mod lerobot;
mod robomimic;

use std::collections::HashSet;
use std::path::{Component, Path, PathBuf};
use std::time::Instant;

use dexfly_core::{
    Action, ArmAction, EnvId, FORMAT_VERSION, Layout, ObjectId, Observation, PoseId, Scenario,
    Source, Step, Task, Trajectory, TrajectoryMeta,
};
use dexfly_formats::{InspectOptions, Inspected};

use crate::{ExportError, Format, Result};

/// The simulator's control rate (`SimConfig::default`), for files that state none.
pub const DEFAULT_CONTROL_HZ: f32 = 20.0;
/// The simulator's physics rate (`SimConfig::default`): no format records it but our HDF5.
pub const DEFAULT_PHYSICS_HZ: f32 = 240.0;
/// The folder of a dataset directory that imported trajectories go to.
pub const TRAJECTORIES_DIR: &str = "trajectories";

/// Defaults for what a dataset from another tool does not say. Our own exports' metadata win
/// over every field but `task`, which must then agree with them.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// The task to check the dataset against (needed where layouts coincide: lift, handover).
    pub task: Option<Task>,
    /// The manipulated object of episodes without our metadata (the CLI gives the task's seed
    /// object); an import of such episodes without it fails with [`ExportError::NoObjectId`].
    pub object_id: Option<ObjectId>,
    pub env_id: EnvId,
    pub pose_id: PoseId,
    pub source: Source,
    /// Control rate where the file states none (robomimic files of other tools).
    pub control_hz: f32,
    pub physics_hz: f32,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            task: None,
            object_id: None,
            env_id: EnvId(0),
            pose_id: PoseId(0),
            source: Source::Seed,
            control_hz: DEFAULT_CONTROL_HZ,
            physics_hz: DEFAULT_PHYSICS_HZ,
        }
    }
}

impl ImportOptions {
    pub fn inspect_options(&self) -> InspectOptions {
        InspectOptions { task: self.task }
    }
}

/// One trajectory an import wrote.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ImportedFile {
    pub id: String,
    /// Relative to the import's `out`.
    pub path: PathBuf,
    pub steps: usize,
    pub success: bool,
}

/// What an import wrote.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ImportReport {
    pub format: &'static str,
    pub task: Task,
    /// The dataset directory written.
    pub out: PathBuf,
    pub episodes: usize,
    pub frames: u64,
    /// In episode order.
    pub files: Vec<ImportedFile>,
    /// `"<feature>: <why>"` for what the dataset has and the import leaves out.
    pub ignored: Vec<String>,
    /// Whether our exports' metadata restored the trajectories (else [`ImportOptions`]).
    pub dexfly_meta: bool,
    pub wall_s: f64,
}

/// What our own export recorded about one episode.
#[derive(Debug, Clone)]
pub(crate) struct Recorded {
    pub id: String,
    /// The trajectory file's path relative to the exported dataset directory.
    pub file: String,
    /// Complete but for the scene and frame names (empty).
    pub meta: TrajectoryMeta,
}

/// One episode as a reader hands it over: `len` rows of every column.
#[derive(Debug, Clone, Default)]
pub(crate) struct RawEpisode {
    pub len: usize,
    /// `len × obs_dim`, row-major, in layout order.
    pub obs: Vec<f32>,
    /// `len × action_dim`.
    pub action: Vec<f32>,
    pub t: Option<Vec<f32>>,
    pub reward: Option<Vec<f32>>,
    pub success: Option<Vec<bool>>,
    pub recorded: Option<Recorded>,
}

/// One format's episodes, in order.
pub(crate) trait EpisodeReader {
    /// The next episode, `None` after the last.
    fn next_episode(&mut self) -> Result<Option<RawEpisode>>;

    /// Passes over the next `n` episodes.
    fn skip(&mut self, n: usize) -> Result<()> {
        for _ in 0..n {
            self.next_episode()?;
        }
        Ok(())
    }
}

fn open(inspected: &Inspected) -> Result<Box<dyn EpisodeReader>> {
    Ok(match inspected.format {
        dexfly_formats::Format::LeRobot => Box::new(lerobot::LeRobotReader::open(inspected)?),
        dexfly_formats::Format::Hdf5 => Box::new(robomimic::RobomimicReader::open(inspected)?),
    })
}

fn export_format(f: dexfly_formats::Format) -> Format {
    match f {
        dexfly_formats::Format::LeRobot => Format::LeRobot,
        dexfly_formats::Format::Hdf5 => Format::Hdf5,
    }
}

/// Imports every episode of the dataset at `input` (a LeRobot v3.0 root, or a robomimic
/// `.hdf5`/`.h5` file or the directory an HDF5 export wrote it to) into the dataset directory
/// `out` (which must not exist yet, or be empty): one MCAP trajectory per episode, at the file
/// name our export recorded or `trajectories/<id>.mcap`. Built in a hidden staging folder next to
/// `out` and renamed into place at the end, so a failure leaves nothing at `out`.
/// `progress(done, total)` is called after each episode.
pub fn import(
    input: &Path,
    out: &Path,
    options: &ImportOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ImportReport> {
    let t0 = Instant::now();
    let inspected = dexfly_formats::inspect(input, &options.inspect_options())?;
    crate::check_output(out)?;
    let staging = crate::staging_beside(out, "import")?;

    let mut reader = open(&inspected)?;
    let mut files = Vec::with_capacity(inspected.episodes);
    let mut taken = HashSet::new();
    let mut frames = 0u64;
    while let Some(raw) = reader.next_episode()? {
        let index = files.len();
        let (id, rel, traj) = trajectory(raw, index, &inspected, options)?;
        if !taken.insert(rel.clone()) {
            return Err(ExportError::ImportData {
                path: inspected.path.clone(),
                cause: format!(
                    "episodes {} and {index} would both be written to {}",
                    files
                        .iter()
                        .position(|f: &ImportedFile| f.path == rel)
                        .unwrap_or(0),
                    rel.display()
                ),
            });
        }
        let path = staging.path().join(&rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| ExportError::io("create", dir, e))?;
        }
        dexfly_dataset::write_trajectory(&path, &traj)
            .map_err(|cause| ExportError::ImportEpisode { index, cause })?;
        frames += traj.steps.len() as u64;
        files.push(ImportedFile {
            id,
            path: rel,
            steps: traj.steps.len(),
            success: traj.meta.success,
        });
        progress(files.len(), inspected.episodes);
    }
    if files.len() != inspected.episodes || frames != inspected.frames {
        return Err(ExportError::ImportData {
            path: inspected.path.clone(),
            cause: format!(
                "the headers announce {} episodes of {} frames, the data holds {} of {frames}",
                inspected.episodes,
                inspected.frames,
                files.len()
            ),
        });
    }

    let staged = staging.keep();
    if out.is_dir() {
        std::fs::remove_dir(out).map_err(|e| ExportError::io("replace", out, e))?;
    }
    if let Err(e) = std::fs::rename(&staged, out) {
        let _ = std::fs::remove_dir_all(&staged);
        return Err(ExportError::io("publish", out, e));
    }
    Ok(ImportReport {
        format: export_format(inspected.format).as_str(),
        task: inspected.task,
        out: out.to_owned(),
        episodes: files.len(),
        frames,
        files,
        ignored: inspected.ignored,
        dexfly_meta: inspected.dexfly_meta,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// Episode `index` (0-based, in the dataset's order) of the dataset at `input` as a validated
/// trajectory, e.g. a seed to augment.
pub fn import_episode(input: &Path, index: usize, options: &ImportOptions) -> Result<Trajectory> {
    let inspected = dexfly_formats::inspect(input, &options.inspect_options())?;
    if index >= inspected.episodes {
        return Err(ExportError::EpisodeOutOfRange {
            path: inspected.path,
            index,
            episodes: inspected.episodes,
        });
    }
    let mut reader = open(&inspected)?;
    reader.skip(index)?;
    let raw = reader
        .next_episode()?
        .ok_or_else(|| ExportError::ImportData {
            path: inspected.path.clone(),
            cause: format!("the data end before episode {index}"),
        })?;
    let (_, _, traj) = trajectory(raw, index, &inspected, options)?;
    // What `write_trajectory` would refuse is refused here too: the seed is valid.
    dexfly_dataset::write_bytes(&traj)
        .map_err(|cause| ExportError::ImportEpisode { index, cause })?;
    Ok(traj)
}

/// `import-0007`: zero-padded so that file order is episode order.
fn import_id(index: usize, episodes: usize) -> String {
    let width = episodes.saturating_sub(1).to_string().len().max(4);
    format!("import-{index:0width$}")
}

/// A recorded file name, if it is a plain relative `.mcap` path an export would find again
/// (no `..`, no root, no hidden component).
fn safe_relative(file: &str) -> Option<PathBuf> {
    let p = Path::new(file);
    let plain = p.components().all(|c| match c {
        Component::Normal(s) => !s.to_string_lossy().starts_with('.'),
        _ => false,
    });
    (plain && p.extension().is_some_and(|e| e == "mcap")).then(|| p.to_owned())
}

/// One episode as a trajectory: its id, its path relative to the output, the trajectory.
fn trajectory(
    raw: RawEpisode,
    index: usize,
    inspected: &Inspected,
    options: &ImportOptions,
) -> Result<(String, PathBuf, Trajectory)> {
    let task = inspected.task;
    let layout = Layout::of(task);
    let bad = |cause: String| ExportError::ImportData {
        path: inspected.path.clone(),
        cause: format!("episode {index}: {cause}"),
    };
    let n = raw.len;
    let columns = [
        ("observation", raw.obs.len(), n * layout.obs_dim()),
        ("action", raw.action.len(), n * layout.action_dim()),
        ("time", raw.t.as_ref().map_or(n, Vec::len), n),
        ("reward", raw.reward.as_ref().map_or(n, Vec::len), n),
        ("success", raw.success.as_ref().map_or(n, Vec::len), n),
    ];
    if n == 0 {
        return Err(bad("no frames".into()));
    }
    if let Some((what, found, expected)) = columns.iter().find(|(_, f, e)| f != e) {
        return Err(bad(format!("{found} {what} values for {expected}")));
    }
    let obs_row = |i: usize| &raw.obs[i * layout.obs_dim()..(i + 1) * layout.obs_dim()];
    let first = Observation::from_slice(&layout, obs_row(0)).expect("row has the layout's size");
    let hz = raw
        .recorded
        .as_ref()
        .map(|r| r.meta.control_hz)
        .or(inspected.fps)
        .unwrap_or(options.control_hz);
    let (id, file, mut meta) = match raw.recorded {
        Some(r) => {
            if r.meta.task != task {
                return Err(bad(format!(
                    "its metadata say {}, the dataset is {task}",
                    r.meta.task
                )));
            }
            if r.meta.length as usize != n {
                return Err(bad(format!(
                    "its metadata say {} steps, the data hold {n}",
                    r.meta.length
                )));
            }
            (r.id, r.file, r.meta)
        }
        None => {
            let object_id = options
                .object_id
                .clone()
                .ok_or_else(|| ExportError::NoObjectId(inspected.path.clone()))?;
            let id = import_id(index, inspected.episodes);
            let file = format!("{TRAJECTORIES_DIR}/{id}.mcap");
            let meta = TrajectoryMeta {
                format_version: FORMAT_VERSION,
                task,
                robot: task.robot(),
                scenario: Scenario {
                    task,
                    object_id,
                    env_id: options.env_id,
                    pose_id: options.pose_id,
                    object_pose: first.objects[0].pose,
                    target_pose: first.objects.get(1).map(|o| o.pose),
                },
                source: options.source,
                iteration: 0,
                config_hash: format!("import-{}", inspected.format),
                sim_seed: 0,
                success: true,
                length: n as u32,
                control_hz: hz,
                physics_hz: options.physics_hz,
                subtasks: Vec::new(),
                parent: None,
                generator: concat!("dexfly-export ", env!("CARGO_PKG_VERSION"), " import").into(),
                frame_names: Vec::new(),
                scene: Vec::new(),
                object_source: None,
            };
            (id, file, meta)
        }
    };
    // Without per-step flags the last step carries the episode's outcome.
    let success = raw.success.unwrap_or_else(|| {
        let mut s = vec![false; n];
        s[n - 1] = meta.success;
        s
    });
    meta.success = success[n - 1];
    let steps = (0..n)
        .map(|i| {
            let a = &raw.action[i * layout.action_dim()..(i + 1) * layout.action_dim()];
            Step {
                t: raw.t.as_ref().map_or(i as f32 / hz, |t| t[i]),
                obs: Observation::from_slice(&layout, obs_row(i))
                    .expect("row has the layout's size"),
                // Exactly the values in the file: `Action::from_slice` would renormalise.
                action: Action {
                    arms: layout
                        .arms
                        .iter()
                        .map(|arm| ArmAction::from_slice(&a[arm.action_offset..]))
                        .collect(),
                },
                reward: raw.reward.as_ref().map_or(0.0, |r| r[i]),
                success: success[i],
                frames: Vec::new(),
            }
        })
        .collect();
    let rel = safe_relative(&file)
        .unwrap_or_else(|| PathBuf::from(format!("{TRAJECTORIES_DIR}/{id}.mcap")));
    Ok((id, rel, Trajectory { meta, steps }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn import_ids_sort_in_episode_order() {
        assert_eq!(import_id(7, 3), "import-0007");
        assert_eq!(import_id(12_345, 20_000), "import-12345");
        let ids: Vec<String> = (0..12_000).map(|i| import_id(i, 12_000)).collect();
        assert!(ids.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn only_plain_relative_mcap_paths_are_kept() {
        assert_eq!(
            safe_relative("trajectories/a.mcap"),
            Some(PathBuf::from("trajectories/a.mcap"))
        );
        for bad in [
            "/etc/a.mcap",
            "../a.mcap",
            "x/../../a.mcap",
            ".staging/a.mcap",
            "a.json",
            "",
        ] {
            assert_eq!(safe_relative(bad), None, "{bad}");
        }
    }

    #[test]
    fn format_names_and_file_names_agree_with_the_export() {
        assert_eq!(dexfly_formats::HDF5_FILE_NAME, crate::HDF5_FILE_NAME);
        for f in [
            dexfly_formats::Format::LeRobot,
            dexfly_formats::Format::Hdf5,
        ] {
            assert_eq!(f.as_str(), export_format(f).as_str());
        }
        assert_eq!(
            dexfly_formats::lerobot::CODEBASE_VERSION,
            crate::lerobot::CODEBASE_VERSION
        );
    }
}
