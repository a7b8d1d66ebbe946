//! The catalogs the flywheel varies, all data in `assets/`: objects (O, `objects.json`),
//! environments (E, `environments.json`) and per-task spatial configurations (P, `poses.json`).
//! [`Catalog`] loads and validates them once; every lookup by id returns a typed error.
//!
//! - `object`: shape families, geometry, mass and surface of one object.
//! - `environment`: one table and scene.
//! - `poses`: one spatial configuration and the checks on a task's pose set.
//! - `similarity`: the order the object curriculum walks.

mod checks;
mod environment;
mod object;
mod poses;
mod similarity;

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use dexfly_core::{EnvId, ObjectId, PoseId, Task};
use serde::Deserialize;

pub use dexfly_core::{Lighting, Look, Texture};
pub use environment::EnvironmentSpec;
pub use object::{
    Category, Container, DEFAULT_CONTAINER_SEGMENTS, Geometry, MAX_HULLS, Mass, ObjectProperties,
    ObjectSpec,
};
pub use poses::{MAX_POSE_OFFSET_M, PoseOffset};
pub use similarity::category_distance;

use crate::{Error, Result};

pub const OBJECTS_FILE: &str = "objects.json";
pub const ENVIRONMENTS_FILE: &str = "environments.json";
pub const POSES_FILE: &str = "poses.json";
/// Version of the three catalog files' layout; bump on any schema change.
pub const CATALOG_FORMAT_VERSION: u32 = 1;
/// The seed demonstration's environment.
pub const SEED_ENV: EnvId = EnvId(0);

const BUNDLED_OBJECTS: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/objects.json"
));
const BUNDLED_ENVIRONMENTS: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/environments.json"
));
const BUNDLED_POSES: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/poses.json"
));

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectsFile {
    format_version: u32,
    seed_objects: BTreeMap<Task, ObjectId>,
    seed_bowl: ObjectId,
    objects: Vec<ObjectSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvironmentsFile {
    format_version: u32,
    environments: Vec<EnvironmentSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PosesFile {
    format_version: u32,
    pose_sets: BTreeMap<Task, Vec<PoseOffset>>,
}

/// The validated catalogs. Every lookup that takes an id returns a typed error for an unknown one.
#[derive(Debug, Clone)]
pub struct Catalog {
    objects: Vec<ObjectSpec>,
    index: HashMap<ObjectId, usize>,
    environments: Vec<EnvironmentSpec>,
    seed_objects: BTreeMap<Task, usize>,
    seed_bowl: usize,
    pose_sets: BTreeMap<Task, Vec<PoseOffset>>,
}

impl Catalog {
    /// Reads `objects.json`, `environments.json` and `poses.json` from `dir` (normally
    /// `assets/`).
    pub fn load(dir: impl AsRef<Path>) -> Result<Catalog> {
        let dir = dir.as_ref();
        let read = |name: &str| {
            let path = dir.join(name);
            std::fs::read_to_string(&path)
                .map_err(|e| Error::Catalog(format!("cannot read {}: {e}", path.display())))
        };
        Self::from_json(
            &read(OBJECTS_FILE)?,
            &read(ENVIRONMENTS_FILE)?,
            &read(POSES_FILE)?,
        )
    }

    /// The catalogs compiled into the binary, so tools work from any directory.
    pub fn bundled() -> Result<Catalog> {
        Self::from_json(BUNDLED_OBJECTS, BUNDLED_ENVIRONMENTS, BUNDLED_POSES)
    }

    /// Parses and validates the three catalog documents.
    pub fn from_json(
        objects_json: &str,
        environments_json: &str,
        poses_json: &str,
    ) -> Result<Catalog> {
        let mut objects: ObjectsFile = serde_json::from_str(objects_json)
            .map_err(|e| Error::Catalog(format!("{OBJECTS_FILE}: {e}")))?;
        let envs: EnvironmentsFile = serde_json::from_str(environments_json)
            .map_err(|e| Error::Catalog(format!("{ENVIRONMENTS_FILE}: {e}")))?;
        let poses: PosesFile = serde_json::from_str(poses_json)
            .map_err(|e| Error::Catalog(format!("{POSES_FILE}: {e}")))?;
        for (file, v) in [
            (OBJECTS_FILE, objects.format_version),
            (ENVIRONMENTS_FILE, envs.format_version),
            (POSES_FILE, poses.format_version),
        ] {
            if v != CATALOG_FORMAT_VERSION {
                return Err(Error::Catalog(format!(
                    "{file}: format_version {v}, this build reads {CATALOG_FORMAT_VERSION}"
                )));
            }
        }

        let mut index = HashMap::with_capacity(objects.objects.len());
        for (i, o) in objects.objects.iter_mut().enumerate() {
            o.prepare()
                .map_err(|m| Error::Catalog(format!("{OBJECTS_FILE}: object `{}`: {m}", o.id)))?;
            if index.insert(o.id.clone(), i).is_some() {
                return Err(Error::Catalog(format!(
                    "{OBJECTS_FILE}: duplicate object id `{}`",
                    o.id
                )));
            }
        }
        for (i, e) in envs.environments.iter().enumerate() {
            if e.id.0 as usize != i {
                return Err(Error::Catalog(format!(
                    "{ENVIRONMENTS_FILE}: environment at position {i} has id {}; ids must be 0, 1, 2, … in order",
                    e.id.0
                )));
            }
            e.validate().map_err(|m| {
                Error::Catalog(format!(
                    "{ENVIRONMENTS_FILE}: environment {} `{}`: {m}",
                    e.id.0, e.name
                ))
            })?;
        }
        if envs.environments.is_empty() {
            return Err(Error::Catalog(format!(
                "{ENVIRONMENTS_FILE}: no environments"
            )));
        }

        let lookup = |id: &ObjectId, what: &str| {
            index.get(id).copied().ok_or_else(|| {
                Error::Catalog(format!(
                    "{OBJECTS_FILE}: {what} `{id}` is not in the catalog"
                ))
            })
        };
        let mut seed_objects = BTreeMap::new();
        for task in Task::ALL {
            let id = objects.seed_objects.get(&task).ok_or_else(|| {
                Error::Catalog(format!(
                    "{OBJECTS_FILE}: seed_objects has no entry for {task}"
                ))
            })?;
            let i = lookup(id, &format!("seed object for {task}"))?;
            let o = &objects.objects[i];
            if !o.used_for(task) || o.is_pour_target() {
                return Err(Error::Catalog(format!(
                    "{OBJECTS_FILE}: seed object `{id}` for {task} is not an object {task} manipulates"
                )));
            }
            seed_objects.insert(task, i);
        }
        let seed_bowl = lookup(&objects.seed_bowl, "seed_bowl")?;
        if !objects.objects[seed_bowl].is_pour_target() {
            return Err(Error::Catalog(format!(
                "{OBJECTS_FILE}: seed_bowl `{}` is not a bowl",
                objects.seed_bowl
            )));
        }
        for task in Task::ALL {
            let set = poses.pose_sets.get(&task).ok_or_else(|| {
                Error::Catalog(format!("{POSES_FILE}: no pose set for task {task}"))
            })?;
            poses::validate_pose_set(set)
                .map_err(|m| Error::Catalog(format!("{POSES_FILE}: {task}: {m}")))?;
        }

        let catalog = Catalog {
            objects: objects.objects,
            index,
            environments: envs.environments,
            seed_objects,
            seed_bowl,
            pose_sets: poses.pose_sets,
        };
        for task in Task::ALL {
            if catalog.objects_for(task).is_empty() {
                return Err(Error::Catalog(format!(
                    "{OBJECTS_FILE}: no object for task {task}"
                )));
            }
        }
        Ok(catalog)
    }

    /// This catalog with `extra` objects after its own (uploaded ones): same checks, ids must
    /// be new. Built-in objects keep their positions, so samplers over them are unchanged.
    pub fn with_objects(mut self, extra: impl IntoIterator<Item = ObjectSpec>) -> Result<Catalog> {
        for mut o in extra {
            o.prepare()
                .map_err(|m| Error::Catalog(format!("object `{}`: {m}", o.id)))?;
            if self.index.contains_key(&o.id) {
                return Err(Error::Catalog(format!("duplicate object id `{}`", o.id)));
            }
            self.index.insert(o.id.clone(), self.objects.len());
            self.objects.push(o);
        }
        Ok(self)
    }

    pub fn objects(&self) -> &[ObjectSpec] {
        &self.objects
    }

    pub fn object(&self, id: &ObjectId) -> Result<&ObjectSpec> {
        self.index
            .get(id)
            .map(|&i| &self.objects[i])
            .ok_or_else(|| Error::UnknownObject(id.to_string()))
    }

    /// The object, checked to be one that `task` manipulates (or, for pour, its bowl).
    pub fn object_for(&self, id: &ObjectId, task: Task) -> Result<&ObjectSpec> {
        let o = self.object(id)?;
        if o.used_for(task) {
            Ok(o)
        } else {
            Err(Error::ObjectNotForTask(id.to_string(), task))
        }
    }

    pub fn environments(&self) -> &[EnvironmentSpec] {
        &self.environments
    }

    pub fn env(&self, id: EnvId) -> Result<&EnvironmentSpec> {
        self.environments
            .get(id.0 as usize)
            .ok_or(Error::UnknownEnv(id.0))
    }

    /// Objects the task's hand(s) manipulate, in catalog order. For pour: the source cups,
    /// not the bowls (see [`Catalog::pour_targets`]).
    pub fn objects_for(&self, task: Task) -> Vec<&ObjectSpec> {
        self.objects
            .iter()
            .filter(|o| o.used_for(task) && !o.is_pour_target())
            .collect()
    }

    /// Bowls that pour may pour into, in catalog order.
    pub fn pour_targets(&self) -> Vec<&ObjectSpec> {
        self.objects
            .iter()
            .filter(|o| o.used_for(Task::Pour) && o.is_pour_target())
            .collect()
    }

    /// Categories present in the catalog, in `Category` order.
    pub fn categories(&self) -> Vec<Category> {
        self.objects
            .iter()
            .map(|o| o.category)
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect()
    }

    /// The object of the task's seed demonstration.
    pub fn seed_object(&self, task: Task) -> &ObjectSpec {
        // Validated at load: every task has a seed object.
        &self.objects[self.seed_objects[&task]]
    }

    /// The bowl of the pour seed demonstration.
    pub fn seed_bowl(&self) -> &ObjectSpec {
        &self.objects[self.seed_bowl]
    }

    /// The task's spatial configurations, near → far; pose 0 is the seed's own placement.
    pub fn pose_set(&self, task: Task) -> Vec<PoseOffset> {
        self.poses(task).to_vec()
    }

    pub fn pose(&self, task: Task, id: PoseId) -> Result<PoseOffset> {
        self.poses(task)
            .get(id.0 as usize)
            .copied()
            .ok_or(Error::UnknownPose(id.0, task))
    }

    fn poses(&self, task: Task) -> &[PoseOffset] {
        // Validated at load: every task has a pose set.
        &self.pose_sets[&task]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bundled_json() -> (String, String) {
        (BUNDLED_OBJECTS.to_owned(), BUNDLED_ENVIRONMENTS.to_owned())
    }

    fn from_json(objects: &str, envs: &str) -> Result<Catalog> {
        Catalog::from_json(objects, envs, BUNDLED_POSES)
    }

    /// Each `(from, to, needle)` case edits the first `from` of `text` into `to`: `load` must
    /// refuse the result with a catalog error that mentions `needle`.
    pub(crate) fn assert_edits_refused(
        text: &str,
        cases: &[(&str, &str, &str)],
        load: impl Fn(&str) -> Result<Catalog>,
    ) {
        for &(from, to, needle) in cases {
            let edited = text.replacen(from, to, 1);
            assert_ne!(edited, text, "case {needle} did not change the file");
            let err = load(&edited).unwrap_err().to_string();
            assert!(err.contains(needle), "{err:?} does not mention {needle:?}");
            assert!(err.starts_with("catalog: "), "{err}");
        }
    }

    #[test]
    fn bundled_catalog_validates() {
        let c = Catalog::bundled().unwrap();
        assert_eq!(c.env(SEED_ENV).unwrap().id, SEED_ENV);
        assert!(matches!(c.env(EnvId(999)), Err(Error::UnknownEnv(999))));
        let missing = ObjectId::parse("no_such_object").unwrap();
        assert!(matches!(c.object(&missing), Err(Error::UnknownObject(_))));
        let cube = ObjectId::parse("cube").unwrap();
        assert!(matches!(
            c.object_for(&cube, Task::Pour),
            Err(Error::ObjectNotForTask(_, Task::Pour))
        ));
    }

    #[test]
    fn bad_data_is_a_catalog_error_naming_the_object() {
        let (objects, envs) = bundled_json();
        // (text to replace, its replacement, what the error must mention)
        let cases = [
            ("\"friction\": 0.9", "\"friction\": 7.0", "friction 7"),
            (
                "\"radius\": 0.0335",
                "\"radius\": -0.0335",
                "radius must be positive",
            ),
            (
                "\"id\": \"bowling_ball\"",
                "\"id\": \"tennis_ball\"",
                "duplicate object id",
            ),
            ("\"grasp\": \"cube\"", "\"grasp\": \"cube_9cm\"", "cube_9cm"),
            ("\"size_m\": 0.067", "\"size_m\": 0.5", "size_m 0.5"),
            (
                "\"mass_kg\": 0.058",
                "\"mass_kg\": 0.058, \"density_kg_m3\": 3",
                "exactly one",
            ),
            (
                "\"restitution\": 0.1",
                "\"restitutoin\": 0.1",
                "restitutoin",
            ),
            (
                "\"handover\": \"coke_can\"",
                "\"handover\": \"bowl\"",
                "not an object handover",
            ),
        ];
        assert_edits_refused(&objects, &cases, |text| from_json(text, &envs));
        let bad_env = envs.replacen("\"id\": 1,", "\"id\": 5,", 1);
        let err = from_json(&objects, &bad_env).unwrap_err().to_string();
        assert!(err.contains("position 1 has id 5"), "{err}");
        let bad_env = envs.replacen("\"table_friction\": 1.0", "\"table_friction\": 9.0", 1);
        let err = from_json(&objects, &bad_env).unwrap_err().to_string();
        assert!(err.contains("table_friction 9"), "{err}");
        let err = from_json("{", &envs).unwrap_err().to_string();
        assert!(err.contains(OBJECTS_FILE), "{err}");
    }
}
