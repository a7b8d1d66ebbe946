//! The per-kind overrides of a job's preset: the fields of a job's `overrides` and the flags of
//! the matching `dexfly` command. Each kind's `parse` is the one check of its shape, at submit
//! time in the server and again when the worker reads the payload back.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::{Ablation, AepObjects, BaselineKind, SetId, names};

/// The most iterations a job may ask for.
pub const MAX_ITERATIONS: usize = 10;
/// The most independent evaluation runs a job may ask for.
pub const MAX_EVAL_RUNS: usize = 20;

fn check_iterations(n: Option<usize>) -> Result<(), String> {
    match n {
        Some(0) => Err("iterations must be at least 1".into()),
        Some(n) if n > MAX_ITERATIONS => Err(format!("iterations {n}: at most {MAX_ITERATIONS}")),
        _ => Ok(()),
    }
}

fn parse_obj<T: DeserializeOwned + Default>(v: &serde_json::Value) -> Result<T, String> {
    if v.is_null() {
        return Ok(T::default());
    }
    serde_json::from_value(v.clone()).map_err(|e| e.to_string())
}

vocabulary! {
    /// How A_EP picks the source demo of an attempt (`dexfly augment --select`).
    pub enum SourceSelect as "source selection" {
        /// Uniformly at random.
        Random,
        /// The source whose initial object pose is nearest (the default).
        Nearest,
    }
}

/// Overrides of an augment preset: the fields of an augment job's `overrides` and the flags of
/// `dexfly augment`. Both resolve through `dexfly_augment::AugmentConfig::with_overrides`, so the
/// CLI and the service make the same configuration from the same request; `None` keeps the
/// preset's value.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AugmentOverrides {
    /// Scenarios to sample from objects × envs × poses (default: the preset's).
    #[schema(minimum = 1)]
    pub scenarios: Option<usize>,
    /// Run seed (default 0).
    pub seed: Option<u64>,
    /// Object ids (default: the first seed's object).
    pub objects: Option<Vec<String>>,
    /// The K objects most similar to the first seed's object, excluding it.
    pub new_objects: Option<usize>,
    /// Use the first K environments (default: all).
    pub envs: Option<usize>,
    /// Use the first K poses, near → far (default: 10).
    pub poses: Option<usize>,
    /// Simulation threads (default: available parallelism).
    pub threads: Option<usize>,
    pub max_tries: Option<u32>,
    pub successes_per_scenario: Option<u32>,
    /// Downsample the kept trajectories to this many.
    pub target: Option<usize>,
    pub blend_steps: Option<u32>,
    pub hold_steps: Option<u32>,
    /// Action noise σ and object-pose jitter (default: the preset's, as for `dexfly augment`).
    pub noise_pos_m: Option<f32>,
    pub noise_rot_rad: Option<f32>,
    pub jitter_xy_m: Option<f32>,
    pub jitter_yaw_rad: Option<f32>,
    /// `random` or `nearest` (default).
    pub select: Option<SourceSelect>,
    /// Flywheel iteration stamped on the trajectories (default 1).
    pub iteration: Option<u32>,
    /// Keep every failed attempt's trajectory for the failure browser's replay (default: off;
    /// a failed attempt is then simulated again from its seed and scenario when replayed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub keep_failed: Option<bool>,
}

impl AugmentOverrides {
    /// Parses and checks the shape of an augment job's `overrides` (null means none).
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        let o: AugmentOverrides = parse_obj(v)?;
        if o.scenarios == Some(0) {
            return Err("scenarios must be at least 1".into());
        }
        if o.objects.is_some() && o.new_objects.is_some() {
            return Err("objects and new_objects exclude each other".into());
        }
        Ok(o)
    }
}

/// Overrides of a flywheel job, the knobs of `dexfly flywheel`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FlywheelOverrides {
    /// Iterations (default: the preset's; at most 10).
    #[schema(minimum = 1, maximum = 10)]
    pub iterations: Option<usize>,
    /// Run seed (default 0); every stage's seed derives from it.
    pub seed: Option<u64>,
    /// Run a loop ablation instead: no_residual, no_aep or no_both.
    pub ablation: Option<Ablation>,
    /// Objects D_i+1's A_EP edits onto (`dexfly flywheel --aep-objects`): `collected` (the
    /// presets', the paper's loop: only objects the data holds) or `introduced` (also the
    /// introduced objects the rollouts missed).
    pub aep_objects: Option<AepObjects>,
    /// Seed of the final `T_OEP` (`dexfly flywheel --oep-seed`; default: the preset's per
    /// task). It must differ from the development set's seed.
    pub oep_seed: Option<u64>,
    /// Uploaded objects to introduce (their keys, e.g. `u3_mug`; offline, `dexfly flywheel
    /// --object-file FILE`): `T_O(1)` begins with them, so iteration 1's policy is tested on
    /// them, its rollouts collect them (with `aep_objects: introduced`, `D_2`'s A_EP also edits
    /// onto them) and `T_OEP` draws from them. Each must be ready and made for the job's task.
    pub objects: Option<Vec<String>>,
    /// Keep the trajectories of failed A_EP attempts and rollouts for the failure browser's
    /// replay (`dexfly flywheel --keep-failed`; default: off, a failed A_EP attempt is then
    /// simulated again from its seed and scenario when replayed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub keep_failed: Option<bool>,
}

impl FlywheelOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        let o: Self = parse_obj(v)?;
        check_iterations(o.iterations)?;
        Ok(o)
    }
}

/// Overrides of a baseline job (`dexfly baseline`); `kind` is required.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BaselineOverrides {
    /// Which baseline or ablation.
    pub kind: BaselineKind,
    /// Iterations of a loop ablation (default: the preset's).
    #[schema(minimum = 1, maximum = 10)]
    pub iterations: Option<usize>,
    /// Run seed (default 0).
    pub seed: Option<u64>,
    /// Seed of the final `T_OEP` (`dexfly baseline --oep-seed`): give a baseline its flywheel
    /// run's, so both are scored on the same set.
    pub oep_seed: Option<u64>,
    /// Uploaded objects to introduce, as in a flywheel job's `objects`: give a baseline its
    /// flywheel run's, so both are scored on the same objects.
    pub objects: Option<Vec<String>>,
}

impl BaselineOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        if v.is_null() {
            return Err(format!(
                "a baseline job needs overrides.kind, one of {:?}",
                names::<BaselineKind>()
            ));
        }
        let o: Self = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
        check_iterations(o.iterations)?;
        Ok(o)
    }
}

/// Overrides of an evaluate job (`dexfly eval`): a finished flywheel or baseline job's policies
/// on a set again.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaluateOverrides {
    /// The flywheel or baseline job whose run directory holds the policies.
    pub run_job: i64,
    /// `oep` (default, the final T_OEP), `oep_dev` (the development T_OEP) or `o:N`.
    #[serde(default, with = "set_name")]
    #[schema(value_type = Option<String>, pattern = "^(oep|oep_dev|o:[1-9][0-9]*)$")]
    pub set: Option<SetId>,
    /// Independent runs (default 5, at most 20).
    #[schema(minimum = 1, maximum = 20)]
    pub runs: Option<usize>,
    /// Whose policies (default: the set's iteration for o:N, the last for oep).
    #[schema(minimum = 1)]
    pub iteration: Option<usize>,
}

impl EvaluateOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        if v.is_null() {
            return Err("an evaluate job needs overrides.run_job".into());
        }
        let o: Self = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
        match o.runs {
            Some(0) => return Err("runs must be at least 1".into()),
            Some(n) if n > MAX_EVAL_RUNS => {
                return Err(format!("runs {n}: at most {MAX_EVAL_RUNS}"));
            }
            _ => {}
        }
        if o.iteration == Some(0) {
            return Err("iteration must be at least 1".into());
        }
        Ok(o)
    }
}

/// An optional [`SetId`] written as its command-line name (`oep`, `oep_dev`, `o:N`).
mod set_name {
    use serde::{Deserialize, Deserializer, Serializer};

    use crate::SetId;

    pub fn serialize<S: Serializer>(v: &Option<SetId>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(set) => s.collect_str(set),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<SetId>, D::Error> {
        Option::<String>::deserialize(d)?
            .map(|s| s.parse().map_err(serde::de::Error::custom))
            .transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn overrides_are_checked() {
        assert_eq!(
            FlywheelOverrides::parse(&serde_json::Value::Null),
            Ok(FlywheelOverrides::default())
        );
        assert!(FlywheelOverrides::parse(&json!({"iterations": 0})).is_err());
        assert!(FlywheelOverrides::parse(&json!({"iterations": 11})).is_err());
        assert_eq!(
            FlywheelOverrides::parse(&json!({"ablation": "no_aep"}))
                .unwrap()
                .ablation,
            Some(Ablation::NoAep)
        );
        assert!(FlywheelOverrides::parse(&json!({"ablation": "flywheel"})).is_err());
        assert!(FlywheelOverrides::parse(&json!({"nonsense": 1})).is_err());
        assert!(FlywheelOverrides::parse(&json!({"aep_objects": "collected"})).is_ok());
        assert!(FlywheelOverrides::parse(&json!({"aep_objects": "all"})).is_err());
        let e = BaselineOverrides::parse(&serde_json::Value::Null).unwrap_err();
        assert!(
            e.contains("human_demo_default") && e.contains("no_both"),
            "{e}"
        );
        assert_eq!(
            BaselineOverrides::parse(&json!({"kind": "replay_only_default"}))
                .unwrap()
                .kind,
            BaselineKind::ReplayOnlyDefault
        );
        assert!(BaselineOverrides::parse(&json!({"kind": "flywheel"})).is_err());
        assert!(EvaluateOverrides::parse(&json!({"set": "oep"})).is_err());
        let ev = EvaluateOverrides::parse(&json!({"run_job": 3, "set": "o:2", "runs": 5})).unwrap();
        assert_eq!(ev.set, Some(SetId::Objects(2)));
        let dev = EvaluateOverrides::parse(&json!({"run_job": 3, "set": "oep_dev"})).unwrap();
        assert_eq!(dev.set, Some(SetId::OepDev));
        let fly = FlywheelOverrides::parse(&json!({"oep_seed": 7})).unwrap();
        assert_eq!(fly.oep_seed, Some(7));
        let b = json!({"kind": "no_aep", "oep_seed": 7});
        assert_eq!(BaselineOverrides::parse(&b).unwrap().oep_seed, Some(7));
        assert_eq!(serde_json::to_value(&ev).unwrap()["set"], "o:2");
        assert!(EvaluateOverrides::parse(&json!({"run_job": 3, "set": "o:0"})).is_err());
        assert!(EvaluateOverrides::parse(&json!({"run_job": 3, "set": "x"})).is_err());
        assert!(EvaluateOverrides::parse(&json!({"run_job": 3, "runs": -1})).is_err());
        assert!(EvaluateOverrides::parse(&json!({"run_job": 3, "runs": 21})).is_err());
        assert!(AugmentOverrides::parse(&json!({"select": "nearest"})).is_ok());
        let e = AugmentOverrides::parse(&json!({"select": "best"})).unwrap_err();
        assert!(e.contains("random") && e.contains("nearest"), "{e}");
        assert!(AugmentOverrides::parse(&json!({"objects": ["a"], "new_objects": 2})).is_err());
    }
}
