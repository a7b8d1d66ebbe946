//! Trajectory files: one MCAP file per [`Trajectory`], written atomically with a checksum and
//! read back through strict validation, so an upload from outside (a teleop seed) either becomes a
//! valid `Trajectory` or a typed [`DatasetError`] that names the problem. Nothing downstream
//! re-checks what this crate accepted.
//!
//! # API
//! - [`write_trajectory`]`(path, &Trajectory) -> Result<`[`WrittenFile`]`>`: validate, encode,
//!   write to a temp file in the same directory, fsync, rename; returns size and SHA-256.
//! - [`write_bytes`]`(&Trajectory) -> Result<Vec<u8>>`: the same file, in memory.
//! - [`read_trajectory`]`(path)` / [`read_bytes`]`(&[u8])`: decode and validate everything.
//! - [`read_meta`]`(path)`: only the metadata record, found through the summary (fast listing).
//! - [`verify_file`]`(path, sha256)`: checksum check for stored files.
//! - [`bench_read`] / [`bench_write`]: figures for `dexfly bench`; [`synthetic_trajectory`] makes
//!   deterministic input for them and for tests.
//!
//! # File layout (format version [`FORMAT_VERSION`])
//! - metadata record [`META_RECORD_NAME`] (first record of the data section): key `meta` holds the
//!   [`TrajectoryMeta`] as JSON; flat keys `format_version`, `task`, `robot`, `source`, `success`,
//!   `length`, `object_id` repeat its fields for tools that do not parse JSON.
//! - [`STEP_TOPIC`]: one protobuf `dexfly.Step` message per control step ([`STEP_PROTO`]),
//!   `log_time` = step time in ns. This channel alone is the trajectory; the others are views.
//! - [`TF_TOPIC`]: `foxglove.FrameTransforms`, every frame of `meta.frame_names` under `world`.
//! - [`SCENE_TOPIC`]: one `foxglove.SceneUpdate` at the first step with every `meta.scene`
//!   object as a frame-locked entity (cubes, spheres, cylinders, triangle lists for hulls).
//! - zstd-compressed chunks, message and chunk indexes, summary section with statistics.

mod bench;
mod cameras;
mod error;
mod meta;
mod read;
mod records;
mod scene;
mod step;
mod synthetic;
mod validate;
mod write;

pub use bench::{BenchFigures, bench_read, bench_write};
pub use cameras::{CameraStream, image_topic};
pub use error::{DatasetError, Result};
pub use read::{read_bytes, read_meta, read_trajectory};
pub use step::{STEP_PROTO, STEP_SCHEMA_NAME};
pub use synthetic::synthetic_trajectory;
pub use write::{
    JsonStream, WrittenFile, json_messages, verify_file, write_bytes, write_bytes_with,
    write_bytes_with_cameras, write_trajectory, write_trajectory_with,
    write_trajectory_with_cameras,
};

pub use dexfly_core::{FORMAT_VERSION, Trajectory, TrajectoryMeta};

/// Name of the MCAP metadata record that holds the [`TrajectoryMeta`].
pub const META_RECORD_NAME: &str = "dexfly.trajectory";
/// Topic of the step channel (the trajectory itself).
pub const STEP_TOPIC: &str = "/dexfly/step";
/// Topic of the frame transforms for 3D replay.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the scene primitives for 3D replay.
pub const SCENE_TOPIC: &str = "/scene";
/// Parent frame of every transform on [`TF_TOPIC`].
pub const WORLD_FRAME: &str = "world";

/// Caps applied to every file read (and to every trajectory written, so we never write a file we
/// would refuse). They bound memory and time on untrusted input; legitimate trajectories are far
/// below them (a 600-step single-arm seed is under 1 MiB).
pub mod limits {
    /// Largest file accepted.
    pub const MAX_FILE_BYTES: u64 = 512 * 1024 * 1024;
    /// Most control steps (the longest task episode is 800).
    pub const MAX_STEPS: u32 = 20_000;
    /// Most entries in `meta.frame_names`.
    pub const MAX_FRAMES: usize = 256;
    /// Most entries in `meta.scene`.
    pub const MAX_SCENE_OBJECTS: usize = 512;
    /// Most points of one convex hull.
    pub const MAX_HULL_POINTS: usize = 1024;
    /// Most vertices and triangles of one drawn mesh (an uploaded object's surface, decimated
    /// to at most 2 000 triangles when it is prepared).
    pub const MAX_MESH_VERTICES: usize = 20_000;
    pub const MAX_MESH_TRIANGLES: usize = 20_000;
    /// Most subtask segments.
    pub const MAX_SUBTASKS: usize = 256;
    /// Longest frame or scene-object name, in bytes.
    pub const MAX_NAME_BYTES: usize = 128;
    /// Largest single MCAP record (the `/scene` message with 512 large hulls is about 30 MiB).
    pub const MAX_RECORD_BYTES: usize = 64 * 1024 * 1024;
    /// Largest metadata record.
    pub const MAX_META_RECORD_BYTES: u64 = 32 * 1024 * 1024;
    /// Largest summary section.
    pub const MAX_SUMMARY_BYTES: u64 = 4 * 1024 * 1024;
    /// Most bytes of records (after decompression) in one file: stops zstd bombs.
    pub const MAX_TOTAL_RECORD_BYTES: u64 = 2 * 1024 * 1024 * 1024;
    /// Most schemas and most channels in one file.
    pub const MAX_CHANNELS: usize = 64;
    /// Latest step time accepted, seconds.
    pub const MAX_TIME_S: f32 = 1.0e6;
    /// Allowed `| |q| - 1 |` for every stored quaternion.
    pub const QUAT_TOLERANCE: f32 = 1.0e-2;
    /// Hand actuator targets must lie in `[-HAND_TOLERANCE, 1 + HAND_TOLERANCE]`.
    pub const HAND_TOLERANCE: f32 = 1.0e-2;
}
