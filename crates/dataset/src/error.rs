//! The one error type of this crate. Each variant names one problem with a file or a trajectory,
//! so the server can turn it into a 4xx message and tests can assert on the exact cause.

use std::path::PathBuf;

use dexfly_core::{RobotKind, Task};

/// Everything that can go wrong writing, reading or validating a trajectory file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    #[error("{op} {path}: {source}")]
    Io {
        op: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("file is {size} bytes, over the cap of {max}")]
    FileTooLarge { size: u64, max: u64 },
    #[error("not an MCAP file (bad magic bytes at the start)")]
    BadMagic,
    #[error("file is truncated (ends inside a record or without the MCAP end magic)")]
    Truncated,
    #[error("corrupt MCAP container: {0}")]
    Corrupt(#[source] mcap::McapError),
    #[error("corrupt MCAP container: a record overruns its chunk")]
    ChunkOverrun,
    #[error("malformed MCAP record (opcode {opcode:#04x}): {reason}")]
    BadRecord { opcode: u8, reason: &'static str },
    #[error("MCAP encoding failed: {0}")]
    Write(#[source] mcap::McapError),
    #[error("no `dexfly.trajectory` metadata record")]
    MissingMetadata,
    #[error("more than one `dexfly.trajectory` metadata record")]
    DuplicateMetadata,
    #[error("invalid trajectory metadata: {0}")]
    InvalidMeta(String),
    #[error("unknown task `{0}` (expected one of: grasp, pour, lift, handover)")]
    UnknownTask(String),
    #[error("unsupported format_version {found} (this build reads {supported})")]
    UnsupportedVersion { found: u32, supported: u32 },
    #[error("metadata key `{key}` is {flat:?} but the `meta` JSON says {meta:?}")]
    MetaMismatch {
        key: &'static str,
        flat: String,
        meta: String,
    },
    #[error("task {task} is performed by robot {expected}, metadata says {found}")]
    RobotMismatch {
        task: Task,
        expected: RobotKind,
        found: RobotKind,
    },
    #[error("{what} is {found}, over the cap of {max}")]
    LimitExceeded {
        what: &'static str,
        found: u64,
        max: u64,
    },
    #[error("trajectory has no steps")]
    Empty,
    #[error("bad frame name {0:?} (empty, too long, duplicated or `world`)")]
    BadFrameName(String),
    #[error("scene object {object:?} is attached to unknown frame {frame:?}")]
    UnknownFrame { object: String, frame: String },
    #[error("camera `{camera}`: {reason}")]
    BadCamera { camera: String, reason: String },
    #[error("scene object {object:?}: {reason}")]
    BadShape {
        object: String,
        reason: &'static str,
    },
    #[error(
        "subtask {index} [{start}, {end}) of arm {arm} does not fit the robot or {length} steps"
    )]
    BadSubtask {
        index: usize,
        arm: String,
        start: u32,
        end: u32,
        length: u32,
    },
    #[error("no `/dexfly/step` channel")]
    MissingStepChannel,
    #[error("two different channels on topic `{0}`")]
    DuplicateChannel(String),
    #[error("channel `{topic}`: {reason}")]
    BadStream { topic: String, reason: String },
    #[error("channel `{topic}` has {found}, expected {expected}")]
    WrongSchema {
        topic: String,
        expected: &'static str,
        found: String,
    },
    #[error("`{which}` names on `/dexfly/step` differ from Layout::of({task})")]
    LayoutMismatch { task: Task, which: &'static str },
    #[error("step {step}: undecodable step message: {reason}")]
    StepDecode { step: usize, reason: String },
    #[error("step {step}: index field is {found} (steps missing, duplicated or reordered)")]
    StepIndex { step: usize, found: u32 },
    #[error("step {step}: {reason}")]
    Malformed { step: usize, reason: &'static str },
    #[error("meta.length is {meta} but the file holds {found} steps")]
    LengthMismatch { meta: u32, found: usize },
    #[error("step {step}: obs has {found} values, Layout::of({task}) needs {expected}")]
    WrongObsSize {
        step: usize,
        task: Task,
        expected: usize,
        found: usize,
    },
    #[error("step {step}: action has {found} values, Layout::of({task}) needs {expected}")]
    WrongActionSize {
        step: usize,
        task: Task,
        expected: usize,
        found: usize,
    },
    #[error("step {step}: {found} frame values, expected 0 or {expected} (7 per frame name)")]
    WrongFrameCount {
        step: usize,
        expected: usize,
        found: usize,
    },
    #[error("step {step}: {field}[{index}] is not finite")]
    NonFinite {
        step: usize,
        field: &'static str,
        index: usize,
    },
    #[error("metadata: {0} is not finite")]
    NonFiniteMeta(String),
    #[error("step {step}: time {t} s is negative or past the cap")]
    BadTime { step: usize, t: f32 },
    #[error("step {step}: time {t} s is not after the previous step's {prev} s")]
    NonMonotonicTime { step: usize, t: f32, prev: f32 },
    #[error("{location}: quaternion norm {norm} is not 1")]
    BadQuaternion { location: String, norm: f32 },
    #[error("step {step}: hand target action[{index}] = {value} is outside [0, 1]")]
    HandTargetOutOfRange {
        step: usize,
        index: usize,
        value: f32,
    },
    #[error("meta.success is {meta} but the last step's success flag is {last_step}")]
    SuccessMismatch { meta: bool, last_step: bool },
    #[error("checksum mismatch for {path}: expected {expected}, found {found}")]
    ChecksumMismatch {
        path: PathBuf,
        expected: String,
        found: String,
    },
}

pub type Result<T, E = DatasetError> = std::result::Result<T, E>;

impl DatasetError {
    pub(crate) fn io(op: &'static str, path: &std::path::Path, source: std::io::Error) -> Self {
        DatasetError::Io {
            op,
            path: path.to_owned(),
            source,
        }
    }

    /// Container errors from the mcap reader, with the two common causes made explicit.
    pub(crate) fn from_mcap(e: mcap::McapError) -> Self {
        match e {
            mcap::McapError::UnexpectedEof => DatasetError::Truncated,
            mcap::McapError::BadMagic => DatasetError::BadMagic,
            e => DatasetError::Corrupt(e),
        }
    }
}
