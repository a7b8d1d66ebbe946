//! Store rows for the trajectory files a job wrote, shared by the job kinds that make datasets.

use dexfly_core::TrajectoryMeta;
use dexfly_store::NewTrajectory;

/// The row of a written trajectory file named `name` at `path` (relative to the data directory):
/// task, source, iteration, seed, outcome, length, config hash and parent as the file's own
/// metadata says; the (object, env, pose) `scenario`, size and hash as the producing run recorded
/// them.
pub(crate) fn trajectory_row(
    meta: &TrajectoryMeta,
    name: String,
    path: String,
    (object_id, env_id, pose_id): (&str, u32, u32),
    size_bytes: u64,
    sha256: &str,
) -> NewTrajectory {
    NewTrajectory {
        name,
        task: meta.task.as_str().into(),
        source: meta.source.as_str().into(),
        object_id: object_id.to_owned(),
        env_id: i64::from(env_id),
        pose_id: i64::from(pose_id),
        iteration: i64::from(meta.iteration),
        sim_seed: meta.sim_seed.to_string(),
        success: meta.success,
        length: i64::from(meta.length),
        config_hash: meta.config_hash.clone(),
        parent: meta.parent.clone(),
        path,
        size_bytes: size_bytes as i64,
        sha256: sha256.to_owned(),
    }
}
