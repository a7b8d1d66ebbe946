//! What the export and import tests share.

use std::path::Path;

use dexfly_core::{Task, Trajectory};

/// A dataset directory laid out like `dexfly augment`'s output: synthetic trajectories of
/// `lengths` that differ in seed and object pose, each changed by `edit(index, trajectory)`
/// before it is written.
pub fn dataset_with(
    dir: &Path,
    task: Task,
    lengths: &[u32],
    edit: impl Fn(usize, &mut Trajectory),
) -> Vec<Trajectory> {
    let trajectories = dir.join("trajectories");
    std::fs::create_dir_all(&trajectories).unwrap();
    std::fs::write(dir.join("manifest.json"), "{}").unwrap();
    lengths
        .iter()
        .enumerate()
        .map(|(i, &n)| {
            let mut t = dexfly_dataset::synthetic_trajectory(task, n);
            t.meta.sim_seed = 100 + i as u64;
            t.meta.scenario.object_pose.pos[0] += 0.01 * i as f32;
            edit(i, &mut t);
            let path = trajectories.join(format!("traj-{i:04}.mcap"));
            dexfly_dataset::write_trajectory(&path, &t).unwrap();
            t
        })
        .collect()
}
