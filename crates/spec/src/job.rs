//! What a job asks for: its kind and payload. The server parses a request into a [`JobPayload`]
//! before it is queued; the worker reads the same type back, so the two agree by construction.

use serde::{Deserialize, Serialize};

use crate::Preset;

vocabulary! {
    /// Job kinds. `replay_seed`, `prepare_object`, `retarget_seed`, `replay_failure` and
    /// `import` are internal: the server queues one for every uploaded seed, object,
    /// hand-tracking recording, replayed failure and import.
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
        /// An uploaded hand-tracking recording retargeted and simulated into a seed
        /// ([`RetargetSeedOverrides`]).
        RetargetSeed,
        /// A live teleoperation session (`POST /teleop/sessions`, [`TeleopOverrides`]): a
        /// worker's live lane runs it in real time beside its batch job.
        Teleop,
        /// A failed attempt simulated again for the failure browser's replay
        /// (`POST /failures/{id}/replay`, [`ReplayFailureOverrides`]).
        ReplayFailure,
        /// A LeRobot v3.0 dataset or robomimic HDF5 file imported as a dataset or a seed
        /// (`POST /imports`, [`ImportOverrides`]).
        Import,
    }
}

/// What a `replay_failure` job simulates (queued by `POST /failures/{id}/replay`, never by
/// `POST /jobs`): the failure's stored record and the run directory it came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayFailureOverrides {
    pub failure_id: i64,
    /// `augment` (an A_EP attempt) or `rollout`.
    pub stage: String,
    /// The A_EP output (or rollout) directory of the attempt, relative to the data directory.
    pub dir: String,
    /// The attempt's record as the run wrote it (`attempts.jsonl`).
    #[schema(value_type = Object)]
    pub record: serde_json::Value,
    /// Uploaded objects of the job that made the attempt (its catalog).
    #[serde(default)]
    pub objects: Vec<String>,
}

impl ReplayFailureOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        serde_json::from_value(v.clone())
            .map_err(|e| format!("a replay_failure job's overrides do not parse: {e}"))
    }
}

/// What an `import` job reads (queued by `POST /imports`, never by `POST /jobs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ImportOverrides {
    /// The uploaded LeRobot dataset folder or HDF5 file, relative to the data directory.
    pub input: String,
    /// `dataset` (every episode) or `seed` (episode `episode`).
    pub target: String,
    #[serde(default)]
    pub episode: usize,
    /// Fill-ins for files from other tools that lack this project's metadata.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object: Option<String>,
    #[serde(default)]
    pub env: u32,
    #[serde(default)]
    pub pose: u32,
}

impl ImportOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        serde_json::from_value(v.clone())
            .map_err(|e| format!("an import job's overrides do not parse: {e}"))
    }
}

vocabulary! {
    /// How a hand-tracking recording is written (`POST /seeds/hand-tracking?format=`).
    #[derive(Default)]
    pub enum RecordingFormat as "recording format" {
        /// `dexfly.hand-tracking/1` JSON: WebXR joints per hand and frame.
        #[default]
        Dexfly,
        /// Open-TeleVision's Vuer `HAND_MOVE` events, one JSON object per line.
        Vuer,
    }
}

/// What a `retarget_seed` job works on (queued by `POST /seeds/hand-tracking`, never by a
/// request): the stored recording and the scenario it was recorded for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RetargetSeedOverrides {
    /// The recording's file, relative to the data directory.
    pub recording: String,
    /// Its SHA-256 (checked before it is read).
    pub sha256: String,
    #[serde(default)]
    pub format: RecordingFormat,
    /// The scenario's object (default: the task's seed object); built-in id or upload key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object: Option<String>,
    #[serde(default)]
    pub env: u32,
    #[serde(default)]
    pub pose: u32,
    /// α of the retargeting objective: robot hand size / the operator's (0.5–2).
    #[serde(default = "unit_scale")]
    pub scale: f32,
}

fn unit_scale() -> f32 {
    1.0
}

impl RetargetSeedOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        serde_json::from_value(v.clone())
            .map_err(|e| format!("a retarget_seed job needs its recording in overrides: {e}"))
    }
}

/// What a `teleop` job runs (queued by `POST /teleop/sessions`, never by `POST /jobs`): the
/// scenario the operator works in and how long the session may stay idle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TeleopOverrides {
    /// The scenario's object (default: the task's seed object); built-in id or upload key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object: Option<String>,
    #[serde(default)]
    pub env: u32,
    #[serde(default)]
    pub pose: u32,
    /// Seconds without operator activity (an input that changes, a command) after which the
    /// session ends and frees its worker.
    #[serde(default = "default_idle_s")]
    pub idle_s: u32,
}

/// [`TeleopOverrides::idle_s`]'s default.
pub const TELEOP_IDLE_S: u32 = 120;

fn default_idle_s() -> u32 {
    TELEOP_IDLE_S
}

impl TeleopOverrides {
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        serde_json::from_value(v.clone())
            .map_err(|e| format!("a teleop job's overrides do not parse: {e}"))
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
