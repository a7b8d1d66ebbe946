//! Curriculum helpers (paper appendix "Progressive Data Collection Strategy"): objects from the
//! most to the least similar to the seed's, spatial configurations from near to far, so each
//! flywheel iteration takes the first k of each and covers a wider, harder range than the last.

use dexfly_core::{EnvId, ObjectId, PoseId, Task};
use dexfly_sim::catalog::Catalog;

use crate::Result;
use crate::config::Factors;

/// Poses A_EP uses by default: the first 10 of the task's near → far pose set.
pub const DEFAULT_POSES: usize = 10;

/// The first `k` objects of the task ordered by similarity to `seed`, the seed itself first.
pub fn similar_objects(
    catalog: &Catalog,
    task: Task,
    seed: &ObjectId,
    k: usize,
) -> Result<Vec<ObjectId>> {
    ranked(catalog, task, seed, k, false)
}

/// The `k` objects most similar to `seed`, excluding `seed`: the next objects to bring in.
pub fn new_objects(
    catalog: &Catalog,
    task: Task,
    seed: &ObjectId,
    k: usize,
) -> Result<Vec<ObjectId>> {
    ranked(catalog, task, seed, k, true)
}

/// The first `k` objects by similarity to `seed`, with or without the seed itself.
fn ranked(
    catalog: &Catalog,
    task: Task,
    seed: &ObjectId,
    k: usize,
    skip_seed: bool,
) -> Result<Vec<ObjectId>> {
    Ok(catalog
        .objects_by_similarity(task, seed)?
        .into_iter()
        .filter(|o| !skip_seed || &o.id != seed)
        .take(k)
        .map(|o| o.id.clone())
        .collect())
}

/// The first `k` spatial configurations, near → far (pose 0 is the seed's placement).
pub fn near_poses(catalog: &Catalog, task: Task, k: usize) -> Vec<PoseId> {
    catalog
        .pose_set(task)
        .into_iter()
        .take(k)
        .map(|p| p.id)
        .collect()
}

/// The first `k` environments (environment 0 is the seed's). Which environments an iteration
/// adds is the caller's choice; the sampler randomises how they combine with objects and poses.
pub fn first_envs(catalog: &Catalog, k: usize) -> Vec<EnvId> {
    catalog
        .environments()
        .iter()
        .take(k)
        .map(|e| e.id)
        .collect()
}

/// A_EP's default scenario space for a source of `object`: that object only (objects change
/// through policy rollouts in the flywheel), every environment, the first [`DEFAULT_POSES`] poses.
pub fn default_factors(catalog: &Catalog, task: Task, object: &ObjectId) -> Factors {
    Factors {
        objects: vec![object.clone()],
        envs: first_envs(catalog, usize::MAX),
        poses: near_poses(catalog, task, DEFAULT_POSES),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers_follow_the_catalog_orders() {
        let cat = Catalog::bundled().unwrap();
        let seed = cat.seed_object(Task::Grasp).id.clone();
        let sim = similar_objects(&cat, Task::Grasp, &seed, 5).unwrap();
        assert_eq!(sim[0], seed);
        let new = new_objects(&cat, Task::Grasp, &seed, 4).unwrap();
        assert_eq!(new, sim[1..]);
        let poses = near_poses(&cat, Task::Grasp, 3);
        assert_eq!(poses, [PoseId(0), PoseId(1), PoseId(2)]);
        let f = default_factors(&cat, Task::Grasp, &seed);
        assert_eq!(f.envs.len(), cat.environments().len());
        assert_eq!(f.poses.len(), DEFAULT_POSES);
    }
}
