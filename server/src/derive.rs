//! Derived datasets (issue 24): a filter, merge, split or sample of stored datasets, made in the
//! store alone. A derived dataset's trajectory rows are copies of its parents' rows pointing at
//! the same files (nothing is copied on disk); it records its parents and the request, and has
//! its own counts, scenarios, manifest and exports. Deleting a dataset removes the files only it
//! referenced and its exports. The HTTP routes (`datasets.rs`) and `dexfly-server dataset` share
//! this module.

use std::collections::{BTreeSet, HashMap, HashSet};
use std::path::Path;

use dexfly_core::{Category, Task};
use dexfly_store::{
    Dataset, DatasetSummary, Deletion, Derived, NewDataset, NewDerived, NewScenario, NewTrajectory,
    ScenarioRow, Store, TrajectoryRecord,
};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::error::{ApiError, ApiResult, Code};
use crate::jobs::{int64_list, int64_list_opt, int64_opt};

/// Parents one request may name.
pub const MAX_PARENTS: usize = 16;
/// A split's default share of scenarios in the validation part.
pub const DEFAULT_VALIDATION: f64 = 0.2;

/// What to make of the parents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum DeriveOp {
    /// One parent's trajectories that match `select`.
    Filter,
    /// Every trajectory of two or more parents of one task (a file two parents share once).
    Merge,
    /// One parent's scenarios (object, environment, pose) dealt into a train and a validation
    /// dataset, no scenario in both.
    Split,
    /// At most `per_scenario` trajectories of each of one parent's scenarios.
    Sample,
}

impl DeriveOp {
    pub fn as_str(self) -> &'static str {
        match self {
            DeriveOp::Filter => "filter",
            DeriveOp::Merge => "merge",
            DeriveOp::Split => "split",
            DeriveOp::Sample => "sample",
        }
    }
}

/// A derived dataset request (`POST /datasets`). Fields another operation uses are refused.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DeriveRequest {
    pub op: DeriveOp,
    /// The datasets to derive from: one, or for `merge` two to 16.
    #[serde(deserialize_with = "int64_list")]
    pub parents: Vec<i64>,
    /// `filter`: which trajectories to keep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub select: Option<Selection>,
    /// `split`: the share of scenarios in the validation dataset, 0 < v < 1 (default 0.2;
    /// at least one scenario on each side).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation: Option<f64>,
    /// `sample`: trajectories kept per scenario (≥ 1).
    #[serde(
        default,
        deserialize_with = "int64_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub per_scenario: Option<i64>,
    /// `split`, `sample`: the seed that orders scenarios or trajectories (default 0).
    #[serde(
        default,
        deserialize_with = "int64_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub seed: Option<i64>,
}

/// A filter: every field given must hold (and within a list, any value). Every value named must
/// occur in the parent, so a typo is an error rather than an empty dataset.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Selection {
    /// grasp, pour, lift or handover (a dataset holds one task).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    /// Object ids (`tennis_ball`, `u3_mug`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objects: Option<Vec<String>>,
    /// Object categories (ball, box, can, bottle, produce, cup, bowl, other).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub categories: Option<Vec<String>>,
    /// Environment ids.
    #[serde(
        default,
        deserialize_with = "int64_list_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub envs: Option<Vec<i64>>,
    /// Pose ids.
    #[serde(
        default,
        deserialize_with = "int64_list_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub poses: Option<Vec<i64>>,
    /// Flywheel iterations stamped on the trajectories.
    #[serde(
        default,
        deserialize_with = "int64_list_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub iterations: Option<Vec<i64>>,
    /// Trajectory sources (`augmented`, `rollout`, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sources: Option<Vec<String>>,
    /// The success test's verdict.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success: Option<bool>,
    /// Shortest length kept, control steps.
    #[serde(
        default,
        deserialize_with = "int64_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub min_length: Option<i64>,
    /// Longest length kept, control steps.
    #[serde(
        default,
        deserialize_with = "int64_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub max_length: Option<i64>,
}

/// What `DELETE /datasets/{id}` removed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, ToSchema)]
pub struct DatasetDeleted {
    pub id: i64,
    /// Trajectory rows deleted.
    pub trajectories: i64,
    /// Trajectory files removed (no other dataset referenced them) and their bytes.
    pub files_removed: i64,
    pub bytes_freed: i64,
    /// Its files that derived (or parent) datasets still reference: kept.
    pub files_kept: i64,
    /// Export folders removed (`exports/dataset-<id>-…`).
    pub exports_removed: Vec<String>,
}

/// A parent as read from the store.
#[derive(Debug, Clone)]
pub struct Parent {
    pub dataset: Dataset,
    pub rows: Vec<TrajectoryRecord>,
    pub scenarios: Vec<ScenarioRow>,
}

fn invalid(message: impl Into<String>) -> ApiError {
    ApiError::new(Code::InvalidDerivation, message)
}

/// Makes the derived datasets of `req` and returns their summaries (a split: train, then
/// validation).
pub async fn derive(store: &Store, req: &DeriveRequest) -> ApiResult<Vec<DatasetSummary>> {
    check_shape(req)?;
    let mut parents = Vec::with_capacity(req.parents.len());
    for &id in &req.parents {
        let datasets = store.datasets();
        let dataset = datasets
            .get(id)
            .await?
            .ok_or_else(|| ApiError::new(Code::UnknownDataset, format!("no dataset {id}")))?;
        parents.push(Parent {
            dataset,
            rows: datasets.all_trajectories(id).await?,
            scenarios: datasets.scenarios(id).await?,
        });
    }
    // The object catalog only when a filter names categories.
    let categories = if req.select.as_ref().is_some_and(|s| s.categories.is_some()) {
        crate::objects::categories(store).await?
    } else {
        HashMap::new()
    };
    let made = plan(req, &parents, &categories)?;
    let ids = match store
        .datasets()
        .insert_derived(&made, dexfly_store::now_ms())
        .await?
    {
        Derived::Made(ids) => ids,
        Derived::ParentGone(p) => {
            return Err(ApiError::new(
                Code::UnknownDataset,
                format!("dataset {p} was deleted while this request ran; nothing was made"),
            ));
        }
    };
    let mut out = Vec::with_capacity(ids.len());
    for id in ids {
        out.push(
            store
                .datasets()
                .summary(id)
                .await?
                .ok_or_else(|| ApiError::Internal(format!("derived dataset {id} vanished")))?,
        );
    }
    Ok(out)
}

/// The request's fields against its operation, before anything is read.
pub fn check_shape(req: &DeriveRequest) -> ApiResult<()> {
    let op = req.op.as_str();
    let n = req.parents.len();
    match req.op {
        DeriveOp::Merge if !(2..=MAX_PARENTS).contains(&n) => {
            return Err(invalid(format!(
                "merge takes 2 to {MAX_PARENTS} parents, not {n}"
            )));
        }
        DeriveOp::Filter | DeriveOp::Split | DeriveOp::Sample if n != 1 => {
            return Err(invalid(format!("{op} takes one parent, not {n}")));
        }
        _ => {}
    }
    let mut seen = HashSet::new();
    if let Some(dup) = req.parents.iter().find(|p| !seen.insert(**p)) {
        return Err(invalid(format!(
            "dataset {dup} is named twice in `parents`"
        )));
    }
    let fields: [(&str, bool, &[DeriveOp]); 4] = [
        ("select", req.select.is_some(), &[DeriveOp::Filter]),
        ("validation", req.validation.is_some(), &[DeriveOp::Split]),
        (
            "per_scenario",
            req.per_scenario.is_some(),
            &[DeriveOp::Sample],
        ),
        (
            "seed",
            req.seed.is_some(),
            &[DeriveOp::Split, DeriveOp::Sample],
        ),
    ];
    for (name, given, ops) in fields {
        if given && !ops.contains(&req.op) {
            return Err(invalid(format!("`{name}` does not go with {op}")));
        }
    }
    match req.op {
        DeriveOp::Filter => {
            let s = req
                .select
                .as_ref()
                .ok_or_else(|| invalid("filter needs `select`"))?;
            if *s == Selection::default() {
                return Err(invalid(
                    "`select` names nothing to filter by (a copy of the parent is not a filter)",
                ));
            }
            check_selection(s)?;
        }
        DeriveOp::Split => {
            if let Some(v) = req.validation
                && !(v > 0.0 && v < 1.0)
            {
                return Err(invalid(format!(
                    "validation is the validation share of scenarios: 0 < v < 1, not {v}"
                )));
            }
        }
        DeriveOp::Sample => match req.per_scenario {
            None => return Err(invalid("sample needs `per_scenario`")),
            Some(k) if k < 1 => {
                return Err(invalid(format!("per_scenario must be at least 1, not {k}")));
            }
            Some(_) => {}
        },
        DeriveOp::Merge => {}
    }
    Ok(())
}

fn check_selection(s: &Selection) -> ApiResult<()> {
    let lists: [(&str, Option<usize>); 6] = [
        ("objects", s.objects.as_ref().map(Vec::len)),
        ("categories", s.categories.as_ref().map(Vec::len)),
        ("envs", s.envs.as_ref().map(Vec::len)),
        ("poses", s.poses.as_ref().map(Vec::len)),
        ("iterations", s.iterations.as_ref().map(Vec::len)),
        ("sources", s.sources.as_ref().map(Vec::len)),
    ];
    if let Some((name, _)) = lists.iter().find(|(_, n)| *n == Some(0)) {
        return Err(invalid(format!(
            "`select.{name}` is empty, which keeps nothing: leave it out to keep every value"
        )));
    }
    if let Some(t) = &s.task {
        t.parse::<Task>()
            .map_err(|_| ApiError::new(Code::UnknownTask, format!("unknown task `{t}`")))?;
    }
    for c in s.categories.iter().flatten() {
        c.parse::<Category>().map_err(|e| invalid(e.to_string()))?;
    }
    for (name, v) in [("min_length", s.min_length), ("max_length", s.max_length)] {
        if let Some(v) = v
            && v < 0
        {
            return Err(invalid(format!("select.{name} must be ≥ 0, not {v}")));
        }
    }
    if let (Some(lo), Some(hi)) = (s.min_length, s.max_length)
        && lo > hi
    {
        return Err(invalid(format!(
            "select.min_length {lo} is above select.max_length {hi}"
        )));
    }
    Ok(())
}

/// The derived datasets a checked request makes of its parents (pure: the store's rows in,
/// the rows to register out).
pub fn plan(
    req: &DeriveRequest,
    parents: &[Parent],
    categories: &HashMap<String, String>,
) -> ApiResult<Vec<NewDerived>> {
    let operation = serde_json::to_value(req).map_err(|e| ApiError::internal("encoding", e))?;
    let first = &parents[0];
    let ids: Vec<i64> = parents.iter().map(|p| p.dataset.id).collect();
    let make = |rows: Vec<&TrajectoryRecord>, operation: serde_json::Value| {
        derived(rows, parents, operation, ids.clone())
    };
    match req.op {
        DeriveOp::Filter => {
            let s = req
                .select
                .as_ref()
                .expect("checked: filter has a selection");
            check_values(s, first)?;
            let keep: Vec<&TrajectoryRecord> = first
                .rows
                .iter()
                .filter(|t| matches(s, t, categories))
                .collect();
            if keep.is_empty() {
                let why = match &s.task {
                    Some(t) if *t != first.dataset.task => {
                        format!(
                            " (dataset {} is a {} dataset)",
                            first.dataset.id, first.dataset.task
                        )
                    }
                    _ => String::new(),
                };
                return Err(ApiError::new(
                    Code::EmptySelection,
                    format!(
                        "no trajectory of dataset {} matches the selection{why}",
                        first.dataset.id
                    ),
                ));
            }
            Ok(vec![make(keep, operation)])
        }
        DeriveOp::Merge => {
            if let Some(p) = parents
                .iter()
                .find(|p| p.dataset.task != first.dataset.task)
            {
                return Err(ApiError::new(
                    Code::TaskMismatch,
                    format!(
                        "dataset {} is {} and dataset {} is {}: a merge is of one task",
                        first.dataset.id, first.dataset.task, p.dataset.id, p.dataset.task
                    ),
                ));
            }
            let rows: Vec<&TrajectoryRecord> = parents.iter().flat_map(|p| &p.rows).collect();
            if rows.is_empty() {
                return Err(ApiError::new(
                    Code::EmptyDataset,
                    "the parents have no trajectories to merge",
                ));
            }
            Ok(vec![make(rows, operation)])
        }
        DeriveOp::Split => {
            let seed = req.seed.unwrap_or(0);
            let share = req.validation.unwrap_or(DEFAULT_VALIDATION);
            let mut scenes: Vec<Scene> = first
                .rows
                .iter()
                .map(scene)
                .collect::<BTreeSet<_>>()
                .into_iter()
                .collect();
            if scenes.len() < 2 {
                return Err(ApiError::new(
                    Code::EmptySelection,
                    format!(
                        "dataset {} has {} scenario(s): a split by scenario needs at least 2",
                        first.dataset.id,
                        scenes.len()
                    ),
                ));
            }
            scenes.sort_by_key(|s| rank(seed, &scene_key(s)));
            let n = scenes.len();
            let n_val = ((share * n as f64).round() as usize).clamp(1, n - 1);
            let validation: HashSet<&Scene> = scenes[..n_val].iter().collect();
            let (val, train): (Vec<&TrajectoryRecord>, Vec<&TrajectoryRecord>) = first
                .rows
                .iter()
                .partition(|t| validation.contains(&scene(t)));
            let part = |name: &str| {
                let mut op = operation.clone();
                op["part"] = serde_json::json!(name);
                op
            };
            Ok(vec![
                make(train, part("train")),
                make(val, part("validation")),
            ])
        }
        DeriveOp::Sample => {
            let seed = req.seed.unwrap_or(0);
            let k = req.per_scenario.expect("checked: sample has per_scenario") as usize;
            let mut by_scene: HashMap<Scene, Vec<&TrajectoryRecord>> = HashMap::new();
            for t in &first.rows {
                by_scene.entry(scene(t)).or_default().push(t);
            }
            let mut chosen: HashSet<i64> = HashSet::new();
            for rows in by_scene.values_mut() {
                rows.sort_by_key(|t| (rank(seed, &t.name), t.id));
                chosen.extend(rows.iter().take(k).map(|t| t.id));
            }
            let keep = first
                .rows
                .iter()
                .filter(|t| chosen.contains(&t.id))
                .collect();
            Ok(vec![make(keep, operation)])
        }
    }
}

/// Every value a selection names occurs in the parent.
fn check_values(s: &Selection, p: &Parent) -> ApiResult<()> {
    /// The parent's values of one field (`of` each row), built only when the selection names
    /// some.
    fn check<'r, T: Ord + std::fmt::Display + 'r>(
        name: &str,
        asked: Option<&Vec<T>>,
        p: &'r Parent,
        of: impl Fn(&'r TrajectoryRecord) -> T,
    ) -> ApiResult<()> {
        let Some(asked) = asked else {
            return Ok(());
        };
        let have: BTreeSet<T> = p.rows.iter().map(of).collect();
        match asked.iter().find(|v| !have.contains(v)) {
            None => Ok(()),
            Some(v) => {
                let list: Vec<String> = have.iter().take(20).map(|v| v.to_string()).collect();
                Err(invalid(format!(
                    "select.{name}: `{v}` does not occur in dataset {} (it has {})",
                    p.dataset.id,
                    list.join(", ")
                )))
            }
        }
    }
    check("objects", s.objects.as_ref(), p, |t| t.object_id.clone())?;
    check("envs", s.envs.as_ref(), p, |t| t.env_id)?;
    check("poses", s.poses.as_ref(), p, |t| t.pose_id)?;
    check("iterations", s.iterations.as_ref(), p, |t| t.iteration)?;
    check("sources", s.sources.as_ref(), p, |t| t.source.clone())
}

fn matches(s: &Selection, t: &TrajectoryRecord, categories: &HashMap<String, String>) -> bool {
    let any = |list: &Option<Vec<_>>, v| list.as_ref().is_none_or(|l| l.contains(v));
    s.task.as_ref().is_none_or(|task| *task == t.task)
        && any(&s.objects, &t.object_id)
        && s.categories.as_ref().is_none_or(|cs| {
            categories
                .get(&t.object_id)
                .is_some_and(|c| cs.iter().any(|x| x == c))
        })
        && s.envs.as_ref().is_none_or(|l| l.contains(&t.env_id))
        && s.poses.as_ref().is_none_or(|l| l.contains(&t.pose_id))
        && s.iterations
            .as_ref()
            .is_none_or(|l| l.contains(&t.iteration))
        && any(&s.sources, &t.source)
        && s.success.is_none_or(|ok| ok == t.success)
        && s.min_length.is_none_or(|lo| t.length >= lo)
        && s.max_length.is_none_or(|hi| t.length <= hi)
}

/// A scenario: object, environment, pose.
type Scene = (String, i64, i64);

fn scene(t: &TrajectoryRecord) -> Scene {
    (t.object_id.clone(), t.env_id, t.pose_id)
}

fn scene_key((o, e, p): &Scene) -> String {
    format!("{o}/{e}/{p}")
}

/// A stable pseudo-random rank of `key` under `seed` (FNV-1a, then splitmix64's finaliser):
/// the same on every machine and build, so a split or sample is reproducible from its request.
pub fn rank(seed: i64, key: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in key.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    let mut z = h ^ (seed as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A derived dataset of `rows` (in order): a file two rows share is kept once, a name two
/// different files share gets `-2`, `-3`, … (names are file names in archives and exports);
/// counts, O/E/P and configurations recomputed; the scenario rows of the parents' kept
/// scenarios, attempts and successes summed over parents.
fn derived(
    rows: Vec<&TrajectoryRecord>,
    parents: &[Parent],
    operation: serde_json::Value,
    parent_ids: Vec<i64>,
) -> NewDerived {
    let mut paths = HashSet::new();
    let mut names = HashSet::new();
    let mut trajectories: Vec<NewTrajectory> = Vec::with_capacity(rows.len());
    for t in rows {
        if !paths.insert(t.path.clone()) {
            continue;
        }
        let mut meta = t.meta.clone();
        let mut k = 2;
        while !names.insert(meta.name.clone()) {
            meta.name = format!("{}-{k}", t.name);
            k += 1;
        }
        trajectories.push(meta);
    }
    let scenes: Vec<Scene> = {
        let mut seen = HashSet::new();
        trajectories
            .iter()
            .map(|t| (t.object_id.clone(), t.env_id, t.pose_id))
            .filter(|s| seen.insert(s.clone()))
            .collect()
    };
    let kept: HashSet<&Scene> = scenes.iter().collect();
    let mut scenarios: Vec<NewScenario> = Vec::new();
    let mut index: HashMap<Scene, usize> = HashMap::new();
    for s in parents.iter().flat_map(|p| &p.scenarios) {
        let key = (s.object_id.clone(), s.env_id, s.pose_id);
        if !kept.contains(&key) {
            continue;
        }
        match index.get(&key) {
            Some(&k) => {
                scenarios[k].attempts += s.attempts;
                scenarios[k].successes += s.successes;
            }
            None => {
                index.insert(key, scenarios.len());
                scenarios.push(NewScenario {
                    scenario_index: scenarios.len() as i64,
                    ..s.clone()
                });
            }
        }
    }
    let distinct = |f: &dyn Fn(&NewTrajectory) -> String| {
        trajectories.iter().map(f).collect::<HashSet<_>>().len() as i64
    };
    let hashes: BTreeSet<&str> = trajectories
        .iter()
        .map(|t| t.config_hash.as_str())
        .collect();
    let config_hash = match hashes.len() {
        1 => hashes.first().map(|h| h.to_string()).unwrap_or_default(),
        _ => "mixed".to_string(),
    };
    let meta = NewDataset {
        task: parents[0].dataset.task.clone(),
        source: "derived".into(),
        dir: String::new(),
        config_hash,
        objects: distinct(&|t| t.object_id.clone()),
        envs: distinct(&|t| t.env_id.to_string()),
        poses: distinct(&|t| t.pose_id.to_string()),
        configs: scenes.len() as i64,
        attempts: scenarios.iter().map(|s| s.attempts).sum(),
        successes: scenarios.iter().map(|s| s.successes).sum(),
    };
    NewDerived {
        meta,
        operation,
        parents: parent_ids,
        scenarios,
        trajectories,
    }
}

/// Deletes dataset `id` unless a queued or running job uses it: its rows, the trajectory files
/// no other dataset references, and its exports. The rows go first (one transaction), then the
/// files, so a failure part-way leaves files without rows, never rows without files.
pub async fn delete(store: &Store, data_dir: &Path, id: i64) -> ApiResult<DatasetDeleted> {
    let d = match store.datasets().delete(id).await? {
        Deletion::NotFound => return Err(ApiError::not_found(format!("dataset {id}"))),
        Deletion::InUse(jobs) => {
            let jobs: Vec<String> = jobs.iter().map(|j| format!("job {j}")).collect();
            return Err(ApiError::new(
                Code::DatasetInUse,
                format!(
                    "dataset {id} is in use by {} (queued or running): cancel it or wait for it to end",
                    jobs.join(", ")
                ),
            ));
        }
        Deletion::Deleted(d) => d,
    };
    let mut files_removed = 0;
    let mut bytes_freed = 0;
    for (rel, size) in &d.unreferenced {
        let Some(path) = dexfly_infra::fs::under(data_dir, rel) else {
            tracing::warn!(
                path = rel,
                "a stored path outside the data directory: not removed"
            );
            continue;
        };
        match tokio::fs::remove_file(&path).await {
            Ok(()) => {
                files_removed += 1;
                bytes_freed += size;
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                tracing::warn!(path = %path.display(), error = %e, "removing a trajectory file")
            }
        }
    }
    let exports_removed = remove_exports(&data_dir.join("exports"), id).await;
    Ok(DatasetDeleted {
        id,
        trajectories: d.trajectories,
        files_removed,
        bytes_freed,
        files_kept: d.shared,
        exports_removed,
    })
}

/// Export folders of dataset `id` (`dataset-<id>-…`, and staging folders `.dataset-<id>-…`).
async fn remove_exports(dir: &Path, id: i64) -> Vec<String> {
    let prefix = format!("dataset-{id}-");
    let staging = format!(".{prefix}");
    let mut removed = Vec::new();
    let Ok(mut entries) = tokio::fs::read_dir(dir).await else {
        return removed;
    };
    while let Ok(Some(e)) = entries.next_entry().await {
        let name = e.file_name().to_string_lossy().into_owned();
        if !(name.starts_with(&prefix) || name.starts_with(&staging)) {
            continue;
        }
        let path = e.path();
        let r = if path.is_dir() {
            tokio::fs::remove_dir_all(&path).await
        } else {
            tokio::fs::remove_file(&path).await
        };
        match r {
            Ok(()) => removed.push(format!("exports/{name}")),
            Err(e) => tracing::warn!(path = %path.display(), error = %e, "removing an export"),
        }
    }
    removed.sort();
    removed
}

#[cfg(test)]
mod tests {
    use super::*;
    use dexfly_store::{NewTrajectory, Operation};
    use serde_json::json;

    fn row(id: i64, ds: i64, object: &str, env: i64, pose: i64, success: bool) -> TrajectoryRecord {
        TrajectoryRecord {
            id,
            dataset_id: ds,
            meta: NewTrajectory {
                name: format!("t{id}"),
                task: "grasp".into(),
                source: "augmented".into(),
                object_id: object.into(),
                env_id: env,
                pose_id: pose,
                iteration: 1 + id % 2,
                sim_seed: id.to_string(),
                success,
                length: 90 + id,
                config_hash: "h".into(),
                parent: None,
                path: format!("jobs/{ds}/t{id}.mcap"),
                size_bytes: 100,
                sha256: format!("{id:064}"),
            },
            created_at: 0,
        }
    }

    fn parent(id: i64, rows: Vec<TrajectoryRecord>) -> Parent {
        let mut scenarios: Vec<ScenarioRow> = Vec::new();
        for t in &rows {
            if !scenarios.iter().any(|s| {
                (s.object_id.as_str(), s.env_id, s.pose_id)
                    == (t.object_id.as_str(), t.env_id, t.pose_id)
            }) {
                scenarios.push(ScenarioRow {
                    scenario_index: scenarios.len() as i64,
                    object_id: t.object_id.clone(),
                    env_id: t.env_id,
                    pose_id: t.pose_id,
                    attempts: 4,
                    successes: 2,
                });
            }
        }
        Parent {
            dataset: Dataset {
                id,
                job_id: Some(1),
                meta: NewDataset {
                    task: "grasp".into(),
                    source: "augmented".into(),
                    dir: "jobs/1".into(),
                    config_hash: "h".into(),
                    objects: 0,
                    envs: 0,
                    poses: 0,
                    configs: 0,
                    attempts: 0,
                    successes: 0,
                },
                operation: Operation::default(),
                created_at: 0,
            },
            rows,
            scenarios,
        }
    }

    /// 12 rows, two in each of 6 scenarios (3 objects × 2 envs, one pose); odd ids failed.
    fn sample_parent() -> Parent {
        let objects = ["cube", "mug", "can"];
        let rows = (0..12)
            .map(|i| row(i, 5, objects[i as usize % 3], i % 2, 0, i % 2 == 0))
            .collect();
        parent(5, rows)
    }

    fn req(v: serde_json::Value) -> DeriveRequest {
        let r: DeriveRequest = serde_json::from_value(v).unwrap();
        check_shape(&r).unwrap();
        r
    }

    fn cats() -> HashMap<String, String> {
        [("cube", "box"), ("mug", "cup"), ("can", "can")]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn a_filter_keeps_exactly_the_rows_every_field_matches() {
        let p = sample_parent();
        let r = req(json!({"op": "filter", "parents": [5],
                           "select": {"objects": ["cube", "mug"], "success": true}}));
        let d = plan(&r, std::slice::from_ref(&p), &cats())
            .unwrap()
            .remove(0);
        let names: Vec<&str> = d.trajectories.iter().map(|t| t.name.as_str()).collect();
        // Even ids succeeded; objects cycle cube, mug, can.
        assert_eq!(names, ["t0", "t4", "t6", "t10"]);
        assert_eq!((d.meta.objects, d.meta.source.as_str()), (2, "derived"));
        assert_eq!(d.parents, [5]);
        assert_eq!(d.operation["select"]["objects"], json!(["cube", "mug"]));
        // Paths point at the parent's files: nothing is copied.
        assert_eq!(d.trajectories[0].path, "jobs/5/t0.mcap");
        // Scenario rows are the parent's for the kept scenarios only.
        assert_eq!(d.scenarios.len() as i64, d.meta.configs);
        assert_eq!(d.meta.attempts, 4 * d.meta.configs);

        let by_cat = req(json!({"op": "filter", "parents": [5],
                                "select": {"categories": ["cup"], "min_length": 95, "max_length": 100}}));
        let d = plan(&by_cat, std::slice::from_ref(&p), &cats())
            .unwrap()
            .remove(0);
        let names: Vec<&str> = d.trajectories.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["t7", "t10"]);
    }

    #[test]
    fn a_filter_naming_what_the_parent_lacks_or_matching_nothing_is_refused() {
        let p = sample_parent();
        let go = |v| plan(&req(v), std::slice::from_ref(&p), &cats()).unwrap_err();
        let e = go(json!({"op": "filter", "parents": [5], "select": {"objects": ["mgu"]}}));
        assert_eq!(e.code(), Code::InvalidDerivation);
        assert!(e.to_string().contains("`mgu`"), "{e}");
        let e = go(json!({"op": "filter", "parents": [5], "select": {"envs": [7]}}));
        assert!(e.to_string().contains("select.envs"), "{e}");
        let e = go(json!({"op": "filter", "parents": [5], "select": {"task": "pour"}}));
        assert_eq!(e.code(), Code::EmptySelection);
        assert!(e.to_string().contains("grasp dataset"), "{e}");
        let e = go(json!({"op": "filter", "parents": [5],
                          "select": {"objects": ["can"], "categories": ["cup"]}}));
        assert_eq!(e.code(), Code::EmptySelection);
    }

    #[test]
    fn a_split_puts_every_scenario_on_one_side_reproducibly() {
        let p = sample_parent();
        let r = req(json!({"op": "split", "parents": [5], "validation": 0.34, "seed": 3}));
        let parts = plan(&r, std::slice::from_ref(&p), &cats()).unwrap();
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0].operation["part"], "train");
        assert_eq!(parts[1].operation["part"], "validation");
        let scenes = |d: &NewDerived| -> BTreeSet<Scene> {
            d.trajectories
                .iter()
                .map(|t| (t.object_id.clone(), t.env_id, t.pose_id))
                .collect()
        };
        let (train, val) = (scenes(&parts[0]), scenes(&parts[1]));
        assert!(train.is_disjoint(&val));
        // 6 scenarios, a third of them for validation.
        assert_eq!((train.len(), val.len()), (4, 2));
        assert_eq!(
            parts[0].trajectories.len() + parts[1].trajectories.len(),
            p.rows.len()
        );
        // The same request splits the same way; another seed (here) another way.
        let again = plan(&r, std::slice::from_ref(&p), &cats()).unwrap();
        assert_eq!(scenes(&again[1]), val);
        let other = (0..8)
            .map(|s| {
                let r = req(json!({"op": "split", "parents": [5], "validation": 0.34, "seed": s}));
                scenes(&plan(&r, std::slice::from_ref(&p), &cats()).unwrap()[1])
            })
            .collect::<BTreeSet<_>>();
        assert!(other.len() > 1, "every seed gave the same split");
        // One scenario cannot be split.
        let one = parent(
            6,
            vec![row(1, 6, "cube", 0, 0, true), row(2, 6, "cube", 0, 0, true)],
        );
        let r = req(json!({"op": "split", "parents": [6]}));
        let e = plan(&r, &[one], &cats()).unwrap_err();
        assert_eq!(e.code(), Code::EmptySelection);
    }

    #[test]
    fn a_sample_keeps_at_most_k_per_scenario() {
        let p = sample_parent();
        let r = req(json!({"op": "sample", "parents": [5], "per_scenario": 1, "seed": 1}));
        let d = plan(&r, std::slice::from_ref(&p), &cats())
            .unwrap()
            .remove(0);
        let scenes: Vec<Scene> = d
            .trajectories
            .iter()
            .map(|t| (t.object_id.clone(), t.env_id, t.pose_id))
            .collect();
        let distinct: BTreeSet<&Scene> = scenes.iter().collect();
        assert_eq!(scenes.len(), distinct.len(), "two rows of one scenario");
        assert_eq!(distinct.len(), 6);
        let r = req(json!({"op": "sample", "parents": [5], "per_scenario": 5}));
        let d = plan(&r, std::slice::from_ref(&p), &cats())
            .unwrap()
            .remove(0);
        assert_eq!(d.trajectories.len(), p.rows.len());
    }

    #[test]
    fn a_merge_keeps_a_shared_file_once_and_renames_a_clashing_name() {
        let a = sample_parent();
        let mut b = parent(6, vec![row(20, 6, "cube", 0, 0, true)]);
        // One of b's rows is a's file (b derived from a); another has a's name on another file.
        b.rows.push(a.rows[0].clone());
        let mut clash = row(21, 6, "mug", 1, 0, true);
        clash.meta.name = "t1".into();
        b.rows.push(clash);
        let r = req(json!({"op": "merge", "parents": [5, 6]}));
        let d = plan(&r, &[a.clone(), b], &cats()).unwrap().remove(0);
        assert_eq!(d.trajectories.len(), 12 + 2);
        let names: HashSet<&str> = d.trajectories.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names.len(), 14);
        assert!(names.contains("t1-2"));
        // Scenario attempts summed over the parents: cube/0/0 is in both.
        let cube = d
            .scenarios
            .iter()
            .find(|s| (s.object_id.as_str(), s.env_id, s.pose_id) == ("cube", 0, 0))
            .unwrap();
        assert_eq!(cube.attempts, 8);
        let mut pour = parent(7, vec![row(30, 7, "cube", 0, 0, true)]);
        pour.dataset.meta.task = "pour".into();
        let r = req(json!({"op": "merge", "parents": [5, 7]}));
        assert_eq!(
            plan(&r, &[a, pour], &cats()).unwrap_err().code(),
            Code::TaskMismatch
        );
    }

    #[test]
    fn requests_that_do_not_fit_their_operation_are_refused_before_any_read() {
        let bad = [
            json!({"op": "merge", "parents": [5]}),
            json!({"op": "filter", "parents": [5, 6], "select": {"success": true}}),
            json!({"op": "filter", "parents": [5]}),
            json!({"op": "filter", "parents": [5], "select": {}}),
            json!({"op": "filter", "parents": [5], "select": {"objects": []}}),
            json!({"op": "filter", "parents": [5], "select": {"categories": ["spoon"]}}),
            json!({"op": "filter", "parents": [5], "select": {"min_length": 9, "max_length": 3}}),
            json!({"op": "split", "parents": [5], "validation": 1.0}),
            json!({"op": "split", "parents": [5], "per_scenario": 2}),
            json!({"op": "sample", "parents": [5]}),
            json!({"op": "sample", "parents": [5], "per_scenario": 0}),
            json!({"op": "merge", "parents": [5, 5]}),
            json!({"op": "merge", "parents": [5, 6], "seed": 1}),
        ];
        for v in bad {
            let r: DeriveRequest = serde_json::from_value(v.clone()).unwrap();
            let e = check_shape(&r).expect_err(&v.to_string());
            assert_eq!(e.code().status(), 422, "{v}: {e}");
        }
        assert!(
            serde_json::from_value::<DeriveRequest>(json!({"op": "cut", "parents": [1]})).is_err()
        );
        assert!(
            serde_json::from_value::<DeriveRequest>(
                json!({"op": "merge", "parents": [1, 2], "x": 1})
            )
            .is_err()
        );
    }

    #[test]
    fn the_rank_is_pinned() {
        // A split or sample must come out the same on every build: the function is fixed.
        assert_ne!(rank(0, "cube/0/0"), rank(1, "cube/0/0"));
        assert_eq!(rank(0, "cube/0/0"), 0x7a59_17ba_4d8f_8b7e);
    }
}
