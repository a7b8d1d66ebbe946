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

/// Overrides of an augment job, the same knobs as `dexfly augment`'s flags.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AugmentOverrides {
    /// Scenarios to sample from objects × envs × poses (default: the preset's).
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
    pub noise_pos_m: Option<f32>,
    pub noise_rot_rad: Option<f32>,
    pub jitter_xy_m: Option<f32>,
    pub jitter_yaw_rad: Option<f32>,
    /// `random` or `nearest` (default).
    pub select: Option<String>,
    /// Flywheel iteration stamped on the trajectories (default 1).
    pub iteration: Option<u32>,
}

impl AugmentOverrides {
    /// Parses and checks the shape of an augment job's `overrides` (null means none).
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        if v.is_null() {
            return Ok(Self::default());
        }
        let o: AugmentOverrides = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
        if o.scenarios == Some(0) {
            return Err("scenarios must be at least 1".into());
        }
        if o.objects.is_some() && o.new_objects.is_some() {
            return Err("objects and new_objects exclude each other".into());
        }
        if let Some(s) = &o.select
            && s != "random"
            && s != "nearest"
        {
            return Err(format!("select must be random or nearest, not `{s}`"));
        }
        Ok(o)
    }
}
