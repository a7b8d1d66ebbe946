//! What a job asks for: its kind and payload. The server parses a request into a [`JobPayload`]
//! before it is queued; the worker reads the same type back, so the two agree by construction.

use serde::{Deserialize, Serialize};

use crate::Preset;

vocabulary! {
    /// Job kinds. `replay_seed` and `prepare_object` are internal: the server queues one for
    /// every uploaded seed and object.
    pub enum JobKind as "job kind" {
        Flywheel,
        Augment,
        Evaluate,
        Baseline,
        ReplaySeed,
        /// A stored dataset in LeRobot or HDF5 form ([`crate::ExportOverrides`]).
        Export,
        /// An uploaded mesh made a catalog object ([`PrepareObjectOverrides`]).
        PrepareObject,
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
    /// `smoke` (default) or `paper`.
    #[serde(default)]
    pub preset: Preset,
    /// Kind-specific overrides of the preset: [`crate::AugmentOverrides`],
    /// [`crate::FlywheelOverrides`], [`crate::BaselineOverrides`] or
    /// [`crate::EvaluateOverrides`] or [`crate::ExportOverrides`], parsed with the kind's `parse`.
    #[serde(default)]
    #[schema(value_type = Object)]
    pub overrides: serde_json::Value,
}

/// What a `prepare_object` job works on (queued by `POST /objects`, never by a request): the
/// uploaded object (`/objects/{key}`'s row id). The payload's `preset` picks the decomposition
/// (`smoke`: coarse, for tests; otherwise the default).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PrepareObjectOverrides {
    pub object_id: i64,
}

impl PrepareObjectOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        serde_json::from_value(v.clone())
            .map_err(|e| format!("a prepare_object job needs overrides.object_id: {e}"))
    }
}
