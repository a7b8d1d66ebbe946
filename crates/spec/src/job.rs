//! What a job asks for: its kind and payload. The server parses a request into a [`JobPayload`]
//! before it is queued; the worker reads the same type back, so the two agree by construction.

use serde::{Deserialize, Serialize};

use crate::Preset;

vocabulary! {
    /// Job kinds. `replay_seed` is internal: the server queues it for every uploaded seed.
    pub enum JobKind as "job kind" {
        Flywheel,
        Augment,
        Evaluate,
        Baseline,
        ReplaySeed,
        /// A stored dataset in LeRobot or HDF5 form ([`crate::ExportOverrides`]).
        Export,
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
