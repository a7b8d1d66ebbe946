//! Writing: validate, encode the whole file in memory (trajectories are small and it gives the
//! checksum for free), then publish it atomically so a crash or a concurrent reader never sees a
//! half-written trajectory.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Cursor, Read, Write};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use foxglove::Encode;
use foxglove::messages::{
    CameraCalibration, CompressedImage, FrameTransforms, RawImage, SceneUpdate,
};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions};
use prost::Message;
use serde::Serialize;
use sha2::{Digest, Sha256};

use dexfly_core::{Layout, Trajectory};

use crate::cameras::{self, CameraStream};
use crate::step::{self, StepMsg, step_channel_metadata};
use crate::validate::{self, StepChecker};
use crate::{DatasetError, META_RECORD_NAME, Result, SCENE_TOPIC, STEP_SCHEMA_NAME, STEP_TOPIC};
use crate::{TF_TOPIC, meta, scene};

/// Target uncompressed chunk size: a typical trajectory is one or two chunks.
const CHUNK_BYTES: u64 = 1024 * 1024;

/// A trajectory file on disk, as recorded in the store.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct WrittenFile {
    pub path: PathBuf,
    pub size_bytes: u64,
    /// Lowercase hex SHA-256 of the file's bytes.
    pub sha256: String,
}

/// `log_time` of a step: its time in nanoseconds (validated finite, >= 0 and capped).
pub(crate) fn log_time_ns(t: f32) -> u64 {
    (f64::from(t) * 1e9).round() as u64
}

fn well_known_schema<T: Encode>() -> (String, String, Vec<u8>) {
    match T::get_schema() {
        Some(s) => (s.name, s.encoding, s.data.into_owned()),
        None => (String::new(), String::new(), Vec::new()),
    }
}

/// Validates `traj` and encodes it as an MCAP file in memory.
pub fn write_bytes(traj: &Trajectory) -> Result<Vec<u8>> {
    write_bytes_with_cameras(traj, &[])
}

/// [`write_bytes`] with camera frames embedded (see [`CameraStream`] for the channels).
pub fn write_bytes_with_cameras(traj: &Trajectory, cameras: &[CameraStream]) -> Result<Vec<u8>> {
    write_bytes_with(traj, cameras, &[])
}

/// Reads back the messages of a [`JsonStream`] channel `topic` (log time in ns, message).
pub fn json_messages(bytes: &[u8], topic: &str) -> Result<Vec<(u64, serde_json::Value)>> {
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(bytes).map_err(DatasetError::Write)? {
        let m = m.map_err(DatasetError::Write)?;
        if m.channel.topic != topic {
            continue;
        }
        let v = serde_json::from_slice(&m.data).map_err(|e| DatasetError::BadStream {
            topic: topic.into(),
            reason: e.to_string(),
        })?;
        out.push((m.log_time, v));
    }
    Ok(out)
}

/// A channel of JSON messages written beside the steps (`json` encoding, a `jsonschema`
/// schema), e.g. a live session's operator input on `/teleop/input`. Readers of trajectories
/// skip it; [`crate::json_messages`] reads it back.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonStream {
    pub topic: String,
    /// The schema's name (e.g. `dexfly.TeleopInput`).
    pub schema_name: String,
    /// A JSON Schema of the messages.
    pub schema: serde_json::Value,
    /// (episode time in seconds, message), in time order.
    pub messages: Vec<(f32, serde_json::Value)>,
}

/// [`write_bytes_with_cameras`] with JSON channels besides.
pub fn write_bytes_with(
    traj: &Trajectory,
    cameras: &[CameraStream],
    json: &[JsonStream],
) -> Result<Vec<u8>> {
    let meta = &traj.meta;
    for j in json {
        if [STEP_TOPIC, TF_TOPIC, SCENE_TOPIC].contains(&j.topic.as_str())
            || j.topic.starts_with("/camera/")
            || json.iter().filter(|o| o.topic == j.topic).count() > 1
        {
            return Err(DatasetError::DuplicateChannel(j.topic.clone()));
        }
        if j.messages.iter().any(|(t, _)| !t.is_finite() || *t < 0.0) {
            return Err(DatasetError::BadStream {
                topic: j.topic.clone(),
                reason: "a message time is not finite and >= 0".into(),
            });
        }
    }
    // Three channels each, next to the step, /tf and /scene channels.
    let most = (crate::limits::MAX_CHANNELS - 3) / 3;
    if cameras.len() > most {
        return Err(DatasetError::LimitExceeded {
            what: "cameras",
            found: cameras.len() as u64,
            max: most as u64,
        });
    }
    for c in cameras {
        c.check(meta, traj.steps.len())?;
    }
    if let Some(dup) = cameras
        .iter()
        .enumerate()
        .find(|(i, c)| cameras[..*i].iter().any(|o| o.name == c.name))
    {
        return Err(DatasetError::BadCamera {
            camera: dup.1.name.clone(),
            reason: "given twice".into(),
        });
    }
    validate::meta(meta)?;
    let layout = Layout::of(meta.task);
    let mut checker = StepChecker::new(meta);
    let mut msgs = Vec::with_capacity(traj.steps.len());
    for (i, s) in traj.steps.iter().enumerate() {
        validate::step_structure(i, s, &layout)?;
        let msg = StepMsg::from_step(i as u32, s);
        checker.check(&msg)?;
        msgs.push(msg);
    }
    checker.finish()?;

    let m = DatasetError::Write;
    let out = Cursor::new(Vec::with_capacity(64 * 1024 + traj.steps.len() * 1024));
    let mut w = WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .chunk_size(Some(CHUNK_BYTES))
        // One thread: workers already write many files in parallel.
        .compression_threads(0)
        .library(concat!(
            "dexfly-dataset/",
            env!("CARGO_PKG_VERSION"),
            " mcap-rust"
        ))
        .create(out)
        .map_err(m)?;

    // Metadata first, so a streaming reader knows the task before the first step.
    w.write_metadata(&Metadata {
        name: META_RECORD_NAME.to_owned(),
        metadata: meta::to_record(meta)?,
    })
    .map_err(m)?;

    let step_schema = w
        .add_schema(STEP_SCHEMA_NAME, "protobuf", &step::descriptor_bytes())
        .map_err(m)?;
    let step_ch = w
        .add_channel(
            step_schema,
            STEP_TOPIC,
            "protobuf",
            &step_channel_metadata(&layout),
        )
        .map_err(m)?;
    let (name, enc, data) = well_known_schema::<FrameTransforms>();
    let tf_schema = w.add_schema(&name, &enc, &data).map_err(m)?;
    let tf_ch = w
        .add_channel(tf_schema, TF_TOPIC, "protobuf", &BTreeMap::new())
        .map_err(m)?;
    let (name, enc, data) = well_known_schema::<SceneUpdate>();
    let scene_schema = w.add_schema(&name, &enc, &data).map_err(m)?;
    let scene_ch = w
        .add_channel(scene_schema, SCENE_TOPIC, "protobuf", &BTreeMap::new())
        .map_err(m)?;

    let t0 = log_time_ns(traj.steps[0].t);
    let header = |channel_id, sequence, log_time| MessageHeader {
        channel_id,
        sequence,
        log_time,
        publish_time: log_time,
    };
    let scene = scene::scene_update(meta, t0).encode_to_vec();
    w.write_to_known_channel(&header(scene_ch, 0, t0), &scene)
        .map_err(m)?;

    // Per camera: image, depth and calibration channels (ids in that order).
    let mut cam_ch = Vec::with_capacity(cameras.len());
    if !cameras.is_empty() {
        let (name, enc, data) = well_known_schema::<CompressedImage>();
        let image_schema = w.add_schema(&name, &enc, &data).map_err(m)?;
        let (name, enc, data) = well_known_schema::<RawImage>();
        let depth_schema = w.add_schema(&name, &enc, &data).map_err(m)?;
        let (name, enc, data) = well_known_schema::<CameraCalibration>();
        let calib_schema = w.add_schema(&name, &enc, &data).map_err(m)?;
        let none = BTreeMap::new();
        for c in cameras {
            let image = w
                .add_channel(image_schema, &c.image_topic(), "protobuf", &none)
                .map_err(m)?;
            let depth = if c.depth.is_empty() {
                None
            } else {
                Some(
                    w.add_channel(depth_schema, &c.depth_topic(), "protobuf", &none)
                        .map_err(m)?,
                )
            };
            let calib = w
                .add_channel(calib_schema, &c.calibration_topic(), "protobuf", &none)
                .map_err(m)?;
            w.write_to_known_channel(&header(calib, 0, t0), &c.calibration(t0).encode_to_vec())
                .map_err(m)?;
            cam_ch.push((image, depth));
        }
    }

    let mut tf_seq = 0;
    if !cameras.is_empty() {
        let tf = cameras::camera_transforms(cameras, t0).encode_to_vec();
        w.write_to_known_channel(&header(tf_ch, tf_seq, t0), &tf)
            .map_err(m)?;
        tf_seq += 1;
    }
    for (i, (msg, s)) in msgs.iter().zip(&traj.steps).enumerate() {
        let ns = log_time_ns(s.t);
        w.write_to_known_channel(&header(step_ch, i as u32, ns), &msg.encode_to_vec())
            .map_err(m)?;
        if !s.frames.is_empty() {
            let tf = scene::frame_transforms(&meta.frame_names, &s.frames, ns).encode_to_vec();
            w.write_to_known_channel(&header(tf_ch, tf_seq, ns), &tf)
                .map_err(m)?;
            tf_seq += 1;
        }
        for (c, &(image, depth)) in cameras.iter().zip(&cam_ch) {
            w.write_to_known_channel(
                &header(image, i as u32, ns),
                &c.image(i, ns).encode_to_vec(),
            )
            .map_err(m)?;
            if let (Some(ch), Some(d)) = (depth, c.depth_image(i, ns)) {
                w.write_to_known_channel(&header(ch, i as u32, ns), &d.encode_to_vec())
                    .map_err(m)?;
            }
        }
    }
    for j in json {
        let bad = |e: serde_json::Error| DatasetError::BadStream {
            topic: j.topic.clone(),
            reason: e.to_string(),
        };
        let schema = serde_json::to_vec(&j.schema).map_err(bad)?;
        let sid = w
            .add_schema(&j.schema_name, "jsonschema", &schema)
            .map_err(m)?;
        let ch = w
            .add_channel(sid, &j.topic, "json", &BTreeMap::new())
            .map_err(m)?;
        for (i, (t, v)) in j.messages.iter().enumerate() {
            let body = serde_json::to_vec(v).map_err(bad)?;
            w.write_to_known_channel(&header(ch, i as u32, log_time_ns(*t)), &body)
                .map_err(m)?;
        }
    }
    w.finish().map_err(m)?;
    Ok(w.into_inner().into_inner())
}

fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// Validates and writes `traj` to `path` atomically: a temp file in the same directory, fsync,
/// rename over `path`, fsync of the directory.
pub fn write_trajectory(path: impl AsRef<Path>, traj: &Trajectory) -> Result<WrittenFile> {
    write_trajectory_with_cameras(path, traj, &[])
}

/// [`write_trajectory`] with camera frames embedded (see [`CameraStream`]).
pub fn write_trajectory_with_cameras(
    path: impl AsRef<Path>,
    traj: &Trajectory,
    cameras: &[CameraStream],
) -> Result<WrittenFile> {
    write_trajectory_with(path, traj, cameras, &[])
}

/// [`write_trajectory_with_cameras`] with JSON channels besides (see [`JsonStream`]).
pub fn write_trajectory_with(
    path: impl AsRef<Path>,
    traj: &Trajectory,
    cameras: &[CameraStream],
    json: &[JsonStream],
) -> Result<WrittenFile> {
    let path = path.as_ref();
    let bytes = write_bytes_with(traj, cameras, json)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let stem = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("trajectory");
    // Trajectory files are data to share: readable by all (tempfile defaults to 0600).
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!(".{stem}."))
        .suffix(".mcap.tmp")
        .permissions(std::fs::Permissions::from_mode(0o644))
        .tempfile_in(dir)
        .map_err(|e| DatasetError::io("create temp file in", dir, e))?;
    tmp.write_all(&bytes)
        .map_err(|e| DatasetError::io("write", tmp.path(), e))?;
    tmp.as_file()
        .sync_all()
        .map_err(|e| DatasetError::io("fsync", tmp.path(), e))?;
    tmp.persist(path)
        .map_err(|e| DatasetError::io("rename temp file to", path, e.error))?;
    // The rename is durable only once the directory entry is.
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| DatasetError::io("fsync directory", dir, e))?;
    Ok(WrittenFile {
        path: path.to_owned(),
        size_bytes: bytes.len() as u64,
        sha256: sha256_hex(&bytes),
    })
}

/// Streams `path` through SHA-256 and compares with `expected_sha256` (hex, any case).
pub fn verify_file(path: impl AsRef<Path>, expected_sha256: &str) -> Result<()> {
    let path = path.as_ref();
    let mut f = File::open(path).map_err(|e| DatasetError::io("open", path, e))?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 256 * 1024];
    loop {
        let n = f
            .read(&mut buf)
            .map_err(|e| DatasetError::io("read", path, e))?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    let found = hex::encode(hasher.finalize());
    if !found.eq_ignore_ascii_case(expected_sha256.trim()) {
        return Err(DatasetError::ChecksumMismatch {
            path: path.to_owned(),
            expected: expected_sha256.to_owned(),
            found,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_time_rounds_to_the_nearest_nanosecond() {
        assert_eq!(log_time_ns(0.0), 0);
        assert_eq!(log_time_ns(0.05), 50_000_001); // 0.05f32 is 0.0500000007...
        assert_eq!(log_time_ns(2.5), 2_500_000_000);
    }
}
