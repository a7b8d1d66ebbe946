//! The overrides of an augment preset, shared by `dexfly augment`, the HTTP API (an augment
//! job's `overrides`) and the worker.

use serde::{Deserialize, Serialize};

/// Overrides of an augment preset: the fields of an augment job's `overrides` and the flags of
/// `dexfly augment`. Both resolve through `dexfly_augment::AugmentConfig::with_overrides`, so the
/// CLI and the service make the same configuration from the same request; `None` keeps the
/// preset's value.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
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
    /// Action noise σ and object-pose jitter (default: the preset's, as for `dexfly augment`).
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
