//! What a job asks for: its kind and JSON payload. The server validates a request into a
//! [`JobPayload`] before it is queued; the worker reads the same types back, so the two agree on
//! the payload by construction.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Job kinds. `replay_seed` is internal: the server queues it for every uploaded seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    Flywheel,
    Augment,
    Evaluate,
    Baseline,
    ReplaySeed,
}

impl JobKind {
    pub const ALL: [JobKind; 5] = [
        JobKind::Flywheel,
        JobKind::Augment,
        JobKind::Evaluate,
        JobKind::Baseline,
        JobKind::ReplaySeed,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobKind::Flywheel => "flywheel",
            JobKind::Augment => "augment",
            JobKind::Evaluate => "evaluate",
            JobKind::Baseline => "baseline",
            JobKind::ReplaySeed => "replay_seed",
        }
    }
}

impl fmt::Display for JobKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for JobKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        JobKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| format!("unknown job kind `{s}`"))
    }
}

/// The stored payload of a job (`jobs.payload`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct JobPayload {
    /// grasp, pour, lift or handover.
    #[schema(value_type = String)]
    pub task: dexfly_core::Task,
    /// Seed records (`/seeds/{id}`) the job starts from.
    #[serde(default)]
    pub seed_ids: Vec<i64>,
    /// `smoke` or `paper`.
    #[serde(default = "default_preset")]
    pub preset: String,
    /// Kind-specific overrides of the preset (for augment: [`AugmentOverrides`]).
    #[serde(default)]
    #[schema(value_type = Object)]
    pub overrides: serde_json::Value,
}

fn default_preset() -> String {
    "smoke".into()
}

/// The presets a job may name.
pub const PRESETS: [&str; 2] = ["smoke", "paper"];

pub use dexfly_core::AugmentOverrides;

/// The loop ablations a flywheel job may run instead of the full loop.
pub const ABLATIONS: [&str; 3] = ["no_residual", "no_aep", "no_both"];

/// The run kinds of a baseline job (the paper's Tables 2 and 4).
pub const BASELINE_KINDS: [&str; 7] = [
    "human_demo_default",
    "human_demo_enhanced",
    "replay_only_default",
    "replay_only_enhanced",
    "no_residual",
    "no_aep",
    "no_both",
];

fn check_iterations(n: Option<usize>) -> Result<(), String> {
    match n {
        Some(0) => Err("iterations must be at least 1".into()),
        Some(n) if n > 10 => Err(format!("iterations {n}: at most 10")),
        _ => Ok(()),
    }
}

fn parse_obj<T: serde::de::DeserializeOwned + Default>(v: &serde_json::Value) -> Result<T, String> {
    if v.is_null() {
        return Ok(T::default());
    }
    serde_json::from_value(v.clone()).map_err(|e| e.to_string())
}

/// Overrides of a flywheel job, the knobs of `dexfly flywheel`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FlywheelOverrides {
    /// Iterations (default: the preset's; at most 10).
    pub iterations: Option<usize>,
    /// Run seed (default 0); every stage's seed derives from it.
    pub seed: Option<u64>,
    /// Run a loop ablation instead: no_residual, no_aep or no_both.
    pub ablation: Option<String>,
    /// Objects D_i+1's A_EP edits onto (`dexfly flywheel --aep-objects`): `collected` (the
    /// presets', the paper's loop: only objects the data holds) or `introduced` (also the
    /// introduced objects the rollouts missed).
    pub aep_objects: Option<String>,
}

impl FlywheelOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        let o: Self = parse_obj(v)?;
        check_iterations(o.iterations)?;
        if let Some(a) = &o.aep_objects
            && !["introduced", "collected"].contains(&a.as_str())
        {
            return Err(format!(
                "aep_objects `{a}` is not one of [\"introduced\", \"collected\"]"
            ));
        }
        if let Some(a) = &o.ablation
            && !ABLATIONS.contains(&a.as_str())
        {
            return Err(format!("ablation `{a}` is not one of {ABLATIONS:?}"));
        }
        Ok(o)
    }
}

/// Overrides of a baseline job (`dexfly baseline`); `kind` is required.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BaselineOverrides {
    /// One of [`BASELINE_KINDS`].
    pub kind: String,
    /// Iterations of a loop ablation (default: the preset's).
    pub iterations: Option<usize>,
    /// Run seed (default 0).
    pub seed: Option<u64>,
}

impl BaselineOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        if v.is_null() {
            return Err(format!(
                "a baseline job needs overrides.kind, one of {BASELINE_KINDS:?}"
            ));
        }
        let o: Self = parse_obj(v)?;
        if !BASELINE_KINDS.contains(&o.kind.as_str()) {
            return Err(format!(
                "kind `{}` is not one of {BASELINE_KINDS:?}",
                o.kind
            ));
        }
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
    /// `oep` (default) or `o:N`.
    pub set: Option<String>,
    /// Independent runs (default 5, at most 20).
    pub runs: Option<usize>,
    /// Whose policies (default: the set's iteration for o:N, the last for oep).
    pub iteration: Option<usize>,
}

impl EvaluateOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        if v.is_null() {
            return Err("an evaluate job needs overrides.run_job".into());
        }
        let o: Self = parse_obj(v)?;
        match o.set.as_deref() {
            None | Some("oep") => {}
            Some(s) => match s.strip_prefix("o:").map(str::parse::<usize>) {
                Some(Ok(n)) if n >= 1 => {}
                _ => return Err(format!("set `{s}` is not `oep` or `o:N` with N ≥ 1")),
            },
        }
        match o.runs {
            Some(0) => return Err("runs must be at least 1".into()),
            Some(n) if n > 20 => return Err(format!("runs {n}: at most 20")),
            _ => {}
        }
        if o.iteration == Some(0) {
            return Err("iteration must be at least 1".into());
        }
        Ok(o)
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
        assert!(FlywheelOverrides::parse(&json!({"ablation": "no_aep"})).is_ok());
        assert!(FlywheelOverrides::parse(&json!({"ablation": "flywheel"})).is_err());
        assert!(FlywheelOverrides::parse(&json!({"nonsense": 1})).is_err());
        assert!(FlywheelOverrides::parse(&json!({"aep_objects": "collected"})).is_ok());
        assert!(FlywheelOverrides::parse(&json!({"aep_objects": "all"})).is_err());
        assert!(BaselineOverrides::parse(&serde_json::Value::Null).is_err());
        assert!(BaselineOverrides::parse(&json!({"kind": "replay_only_default"})).is_ok());
        assert!(BaselineOverrides::parse(&json!({"kind": "flywheel"})).is_err());
        assert!(EvaluateOverrides::parse(&json!({"set": "oep"})).is_err());
        assert!(EvaluateOverrides::parse(&json!({"run_job": 3, "set": "o:2", "runs": 5})).is_ok());
        assert!(EvaluateOverrides::parse(&json!({"run_job": 3, "set": "o:0"})).is_err());
        assert!(EvaluateOverrides::parse(&json!({"run_job": 3, "set": "x"})).is_err());
        assert!(EvaluateOverrides::parse(&json!({"run_job": 3, "runs": -1})).is_err());
    }
}
