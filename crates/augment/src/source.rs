//! Source demonstrations: a validated, successful trajectory with a content-derived id (the
//! `parent` of everything generated from it) and its per-arm segments; and the choice of source
//! for an attempt when several are given.

use std::path::Path;

use dexfly_core::{Pose, Scenario, Subtask, Task, Trajectory};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use crate::config::SourceSelection;
use crate::{Error, Result, segment};

/// One source demo ready for editing.
#[derive(Debug, Clone)]
pub struct SourceDemo {
    /// First 16 hex digits of the SHA-256 of the file's bytes (or of the trajectory's JSON when
    /// built in memory).
    pub id: String,
    pub trajectory: Trajectory,
    /// Normalised per-arm segments (see [`segment::segments_of`]).
    pub segments: Vec<Subtask>,
}

impl SourceDemo {
    /// Read and validate a trajectory file; its id is derived from the file's bytes.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::io("read", path, e))?;
        let trajectory = dexfly_dataset::read_bytes(&bytes)?;
        Self::with_id(short_hash(&bytes), trajectory)
    }

    /// A source from a trajectory in memory; the id hashes its JSON.
    pub fn from_trajectory(trajectory: Trajectory) -> Result<Self> {
        let json = serde_json::to_vec(&trajectory)
            .map_err(|e| Error::BadSource("in-memory".into(), e.to_string()))?;
        Self::with_id(short_hash(&json), trajectory)
    }

    /// A source with a given id (e.g. a stored trajectory's id).
    pub fn with_id(id: String, trajectory: Trajectory) -> Result<Self> {
        if !trajectory.meta.success {
            return Err(Error::SourceFailed(id));
        }
        if trajectory.steps.is_empty() {
            return Err(Error::BadSource(id, "no steps".into()));
        }
        let arms = trajectory.meta.robot.arms().len();
        let consistent = trajectory
            .steps
            .iter()
            .all(|s| s.action.arms.len() == arms && s.obs.arms.len() == arms);
        if !consistent {
            return Err(Error::BadSource(
                id,
                format!("every step needs {arms} arm actions and observations"),
            ));
        }
        let segments = segment::segments_of(&trajectory);
        Ok(SourceDemo {
            id,
            trajectory,
            segments,
        })
    }

    pub fn task(&self) -> Task {
        self.trajectory.meta.task
    }

    pub fn scenario(&self) -> &Scenario {
        &self.trajectory.meta.scenario
    }

    /// Palm pose of each arm at the first recorded step: where the demo's motion starts from.
    pub fn start_palms(&self) -> Vec<Pose> {
        self.trajectory.steps[0]
            .obs
            .arms
            .iter()
            .map(|a| a.ee)
            .collect()
    }
}

pub(crate) fn short_hash(bytes: &[u8]) -> String {
    hex::encode(&Sha256::digest(bytes)[..8])
}

fn yaw(p: &Pose) -> f32 {
    let f = p.to_isometry().rotation * nalgebra::Vector3::x();
    f.y.atan2(f.x)
}

/// Position distance (m) + 0.1 × |yaw difference| (rad) between two object poses.
pub fn pose_distance(a: &Pose, b: &Pose) -> f32 {
    let d = (a.position() - b.position()).norm();
    let mut dyaw = (yaw(a) - yaw(b)).abs() % std::f32::consts::TAU;
    if dyaw > std::f32::consts::PI {
        dyaw = std::f32::consts::TAU - dyaw;
    }
    d + 0.1 * dyaw
}

/// Index of the source an attempt in `scenario` uses. Sources of the scenario's own object are
/// preferred when there are any (a demo of the same object transfers best); among those, by
/// `how`.
pub fn select(
    sources: &[SourceDemo],
    scenario: &Scenario,
    how: SourceSelection,
    rng: &mut ChaCha8Rng,
) -> usize {
    let same: Vec<usize> = (0..sources.len())
        .filter(|&i| sources[i].scenario().object_id == scenario.object_id)
        .collect();
    let pool: Vec<usize> = if same.is_empty() {
        (0..sources.len()).collect()
    } else {
        same
    };
    match how {
        SourceSelection::Random => pool[rng.random_range(0..pool.len())],
        SourceSelection::NearestPose => {
            let d =
                |i: usize| pose_distance(&sources[i].scenario().object_pose, &scenario.object_pose);
            pool.iter()
                .copied()
                .min_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)))
                .unwrap_or(0)
        }
    }
}
