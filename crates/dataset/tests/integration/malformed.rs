//! The malformed-file corpus: each case is made from a good file by one corruption and must get
//! its own typed error from both `read_bytes` and (for metadata problems) `read_meta`.

use dexfly_dataset::DatasetError::{self as E};
use dexfly_dataset::{DatasetError, STEP_TOPIC, limits, read_bytes, read_meta, read_trajectory};
use serde_json::json;

use crate::common::{BuildOpts, ChannelDef, Msg, Parts, WireStep, good_bytes};

type Check = fn(&DatasetError) -> bool;

struct Case {
    name: &'static str,
    bytes: Vec<u8>,
    expect: Check,
    /// The metadata alone is already bad, so `read_meta` must refuse it too.
    meta_level: bool,
}

fn case(name: &'static str, bytes: Vec<u8>, expect: Check) -> Case {
    Case {
        name,
        bytes,
        expect,
        meta_level: false,
    }
}
fn meta_case(name: &'static str, bytes: Vec<u8>, expect: Check) -> Case {
    Case {
        name,
        bytes,
        expect,
        meta_level: true,
    }
}

fn quat_at(e: &DatasetError, place: &str) -> bool {
    matches!(e, DatasetError::BadQuaternion { location, .. } if location.contains(place))
}

fn edit(f: impl FnOnce(&mut Parts)) -> Vec<u8> {
    let mut p = Parts::good();
    f(&mut p);
    p.build()
}

/// The good file with step `i` edited by `f`.
fn at_step(i: usize, f: impl Fn(&mut WireStep)) -> Vec<u8> {
    edit(|p| {
        p.edit_steps(|k, s| {
            if k == i {
                f(s)
            }
        })
    })
}

fn step_channel(p: &mut Parts) -> &mut ChannelDef {
    p.channels
        .iter_mut()
        .find(|c| c.topic == STEP_TOPIC)
        .unwrap()
}

/// The first message of the step channel.
fn step_channel_message(p: &mut Parts) -> &mut Msg {
    p.messages
        .iter_mut()
        .find(|m| m.topic == STEP_TOPIC)
        .unwrap()
}

#[rustfmt::skip]
fn corpus() -> Vec<Case> {
    let good = good_bytes();
    let n = good.len();
    let truncated = |at: usize| good[..at].to_vec();
    let mut bad_magic = good.clone();
    bad_magic[1] = b'X';
    // The header record's length field claims 2^60 bytes.
    let mut huge_record = good.clone();
    huge_record[9..17].copy_from_slice(&(1u64 << 60).to_le_bytes());
    // A flipped byte in the compressed chunk data fails the chunk CRC (or zstd itself).
    let mut flipped = good.clone();
    let chunk = mcap::Summary::read(&good).unwrap().unwrap().chunk_indexes[0].clone();
    let mid = (chunk.chunk_start_offset + chunk.chunk_length / 2) as usize;
    flipped[mid] ^= 0x55;
    // Chunk body: start time, end time, uncompressed size, CRC, compression, compressed size.
    let body = chunk.chunk_start_offset as usize + 9;
    let mut chunk_claims_1tb = good.clone();
    chunk_claims_1tb[body + 16..body + 24].copy_from_slice(&(1u64 << 40).to_le_bytes());
    let mut chunk_compressed_len = good.clone();
    let at = body + 28 + 4 + "zstd".len();
    chunk_compressed_len[at..at + 8].copy_from_slice(&(u64::MAX - 3).to_le_bytes());

    // The metadata record's name claims 4 GiB (mcap's own parser would reserve that much).
    let mut huge_string = good.clone();
    let index = &mcap::Summary::read(&good)
        .unwrap()
        .unwrap()
        .metadata_indexes[0];
    let at = index.offset as usize + 9;
    huge_string[at..at + 4].copy_from_slice(&0xffff_fff0u32.to_le_bytes());

    // One case per corruption: (name, bytes, the typed error it must get). Laid out as a table,
    // one case to a line or two, hence no rustfmt.
    vec![
        meta_case("metadata string prefix of 4 GiB", huge_string,
            |e| matches!(e, E::BadRecord { opcode: 0x0c, .. })),
        // Found by the fuzzer (a schema/metadata string prefix of ~4 GiB); kept as a fixture.
        case("fuzz: oom via string prefix",
            include_bytes!("../fixtures/fuzz-oom-string-prefix.mcap").to_vec(),
            |e| matches!(e, E::BadRecord { .. })),
        // Found by the upload fuzz target (server/fuzz): an uncompressed chunk whose records
        // overrun it, which panicked mcap's reader; kept as a fixture.
        case("fuzz: uncompressed chunk records overrun",
            include_bytes!("../fixtures/fuzz-upload-chunk-overrun.mcap").to_vec(),
            |e| matches!(e, E::ChunkOverrun)),
        case("bad magic", bad_magic, |e| matches!(e, E::BadMagic)),
        case("text file", b"hello, this is not an mcap file at all".to_vec(),
            |e| matches!(e, E::BadMagic)),
        case("empty", Vec::new(), |e| matches!(e, E::Truncated)),
        case("truncated after magic", truncated(8), |e| matches!(e, E::Truncated)),
        case("truncated at 100", truncated(100), |e| matches!(e, E::Truncated)),
        case("truncated at 1/3", truncated(n / 3), |e| matches!(e, E::Truncated)),
        case("truncated at 1/2", truncated(n / 2), |e| matches!(e, E::Truncated)),
        case("truncated in footer", truncated(n - 20), |e| matches!(e, E::Truncated)),
        case("last byte missing", truncated(n - 1), |e| matches!(e, E::Truncated)),
        case("record length 2^60", huge_record, |e| matches!(e, E::Corrupt(_))),
        case("flipped chunk byte", flipped, |e| matches!(e, E::Corrupt(_))),
        meta_case("missing metadata", edit(|p| p.metadata.clear()),
            |e| matches!(e, E::MissingMetadata)),
        meta_case("duplicate metadata", edit(|p| p.metadata.push(p.metadata[0].clone())),
            |e| matches!(e, E::DuplicateMetadata)),
        meta_case("unknown task in meta JSON",
            edit(|p| {
                p.meta_map().remove("task");
                p.edit_meta_json(|v| v["task"] = json!("stack"));
            }),
            |e| matches!(e, E::UnknownTask(t) if t == "stack")),
        meta_case("unknown task in flat key",
            edit(|p| drop(p.meta_map().insert("task".into(), "juggle".into()))),
            |e| matches!(e, E::UnknownTask(t) if t == "juggle")),
        meta_case("future format version",
            edit(|p| p.edit_meta_json(|v| v["format_version"] = json!(99))),
            |e| matches!(e, E::UnsupportedVersion { found: 99, .. })),
        meta_case("meta is not JSON",
            edit(|p| drop(p.meta_map().insert("meta".into(), "{not json".into()))),
            |e| matches!(e, E::InvalidMeta(_))),
        meta_case("meta lacks a field",
            edit(|p| p.edit_meta_json(|v| drop(v.as_object_mut().unwrap().remove("scenario")))),
            |e| matches!(e, E::InvalidMeta(_))),
        meta_case("flat success disagrees",
            edit(|p| drop(p.meta_map().insert("success".into(), "false".into()))),
            |e| matches!(e, E::MetaMismatch { key: "success", .. })),
        meta_case("robot of another task",
            edit(|p| {
                p.meta_map().remove("robot");
                p.edit_meta_json(|v| v["robot"] = json!("dual_arm"));
            }),
            |e| matches!(e, E::RobotMismatch { .. })),
        meta_case("absurd length claim",
            edit(|p| {
                p.meta_map().remove("length");
                p.edit_meta_json(|v| v["length"] = json!(1_000_000));
            }),
            |e| matches!(e, E::LimitExceeded { what: "meta.length", .. })),
        meta_case("absurd frame count",
            edit(|p| {
                let names: Vec<String> = (0..300).map(|i| format!("f{i}")).collect();
                p.edit_meta_json(|v| v["frame_names"] = json!(names));
            }),
            |e| matches!(e, E::LimitExceeded { what: "frame_names", .. })),
        meta_case("absurd hull",
            edit(|p| {
                let pts: Vec<[f32; 3]> = (0..2000).map(|i| [i as f32, 0.0, 1.0]).collect();
                p.edit_meta_json(|v| {
                    v["scene"][0]["shape"] = json!({"type": "convex_hull", "points": pts})
                });
            }),
            |e| matches!(e, E::LimitExceeded { what: "convex hull points", .. })),
        meta_case("scene object on unknown frame",
            edit(|p| p.edit_meta_json(|v| v["scene"][1]["frame"] = json!("nowhere"))),
            |e| matches!(e, E::UnknownFrame { frame, .. } if frame == "nowhere")),
        meta_case("duplicate frame name",
            edit(|p| p.edit_meta_json(|v| v["frame_names"][1] = v["frame_names"][0].clone())),
            |e| matches!(e, E::BadFrameName(_))),
        meta_case("non-unit scenario quaternion",
            edit(|p| {
                p.edit_meta_json(|v| v["scenario"]["object_pose"]["quat"] = json!([0, 0, 0, 2]))
            }),
            |e| quat_at(e, "scenario")),
        meta_case("subtask past the end",
            edit(|p| p.edit_meta_json(|v| v["subtasks"][2]["end"] = json!(999))),
            |e| matches!(e, E::BadSubtask { index: 2, .. })),
        case("length claim one more than steps",
            edit(|p| {
                p.meta_map().remove("length");
                p.edit_meta_json(|v| v["length"] = json!(25));
            }),
            |e| matches!(e, E::LengthMismatch { meta: 25, found: 24 })),
        case("wrong obs size", at_step(4, |s| { s.obs.pop(); }),
            |e| matches!(e, E::WrongObsSize { step: 4, expected: 58, found: 57, .. })),
        case("wrong action size", at_step(0, |s| s.action.push(0.5)),
            |e| matches!(e, E::WrongActionSize { step: 0, expected: 13, found: 14, .. })),
        case("wrong frame count", at_step(2, |s| s.frames.truncate(7)),
            |e| matches!(e, E::WrongFrameCount { step: 2, found: 7, .. })),
        case("NaN in action", at_step(5, |s| s.action[1] = f32::NAN),
            |e| matches!(e, E::NonFinite { step: 5, field: "action", index: 1 })),
        case("inf reward", at_step(6, |s| s.reward = f32::INFINITY),
            |e| matches!(e, E::NonFinite { step: 6, field: "reward", .. })),
        case("NaN in a frame", at_step(7, |s| s.frames[0] = f32::NAN),
            |e| matches!(e, E::NonFinite { step: 7, field: "frames", index: 0 })),
        case("non-monotonic time", at_step(9, |s| s.t = 0.1),
            |e| matches!(e, E::NonMonotonicTime { step: 9, .. })),
        case("repeated time", at_step(1, |s| s.t = 0.0),
            |e| matches!(e, E::NonMonotonicTime { step: 1, .. })),
        case("negative time", at_step(0, |s| s.t = -1.0),
            |e| matches!(e, E::BadTime { step: 0, .. })),
        case("missing step",
            edit(|p| {
                let i = p.messages.iter().position(|m| m.topic == STEP_TOPIC).unwrap();
                p.messages.remove(i + 3 * 2);
            }),
            |e| matches!(e, E::StepIndex { .. })),
        case("bad obs quaternion", at_step(3, |s| s.obs[6] = 3.0), |e| quat_at(e, "step 3")),
        case("zero action quaternion", at_step(8, |s| s.action[3..7].fill(0.0)),
            |e| quat_at(e, "ee_target")),
        case("hand target out of range", at_step(10, |s| s.action[9] = 1.5),
            |e| matches!(e, E::HandTargetOutOfRange { step: 10, index: 9, .. })),
        case("last step not successful", at_step(23, |s| s.success = false),
            |e| matches!(e, E::SuccessMismatch { meta: true, last_step: false })),
        case("undecodable step message",
            edit(|p| step_channel_message(p).data = vec![0xff; 5]),
            |e| matches!(e, E::StepDecode { step: 0, .. })),
        case("no step channel",
            edit(|p| {
                p.channels.retain(|c| c.topic != STEP_TOPIC);
                p.messages.retain(|m| m.topic != STEP_TOPIC);
            }),
            |e| matches!(e, E::MissingStepChannel)),
        case("step channel with a JSON schema",
            edit(|p| {
                let c = step_channel(p);
                c.schema = Some(("dexfly.Step".into(), "jsonschema".into(), b"{}".to_vec()));
                c.message_encoding = "json".into();
            }),
            |e| matches!(e, E::WrongSchema { .. })),
        case("layout names of another task",
            edit(|p| {
                let names = "[\"object.x\"]".into();
                step_channel(p).metadata.insert("obs_names".into(), names);
            }),
            |e| matches!(e, E::LayoutMismatch { which: "obs", .. })),
        case("uncompressed file with a bad step",
            {
                let mut p = Parts::good();
                p.edit_steps(|i, s| {
                    if i == 11 {
                        s.obs[0] = f32::NEG_INFINITY
                    }
                });
                p.build_with(BuildOpts { compressed: false, ..Default::default() })
            },
            |e| matches!(e, E::NonFinite { step: 11, field: "obs", index: 0 })),
    ]
}

#[test]
fn every_malformed_file_gets_its_typed_error() {
    let dir = tempfile::tempdir().unwrap();
    let cases = corpus();
    assert!(cases.len() >= 40, "corpus has {} cases", cases.len());
    for (i, c) in cases.iter().enumerate() {
        let err = read_bytes(&c.bytes).expect_err(c.name);
        assert!((c.expect)(&err), "{}: got {err:?}", c.name);
        // The file path gives the same answer as the bytes.
        let path = dir.path().join(format!("{i}.mcap"));
        std::fs::write(&path, &c.bytes).unwrap();
        let err = read_trajectory(&path).expect_err(c.name);
        assert!((c.expect)(&err), "{} (file): got {err:?}", c.name);
        let meta = read_meta(&path);
        if c.meta_level {
            let err = meta.expect_err(c.name);
            assert!((c.expect)(&err), "{} (read_meta): got {err:?}", c.name);
        }
        // Every message is one line that names the problem.
        assert!(
            !err.to_string().is_empty() && !err.to_string().contains('\n'),
            "{}",
            c.name
        );
    }
}

#[test]
fn oversized_file_is_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.mcap");
    // Sparse: takes no disk space, and the reader must not read it anyway.
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(limits::MAX_FILE_BYTES + 1).unwrap();
    for err in [
        read_trajectory(&path).unwrap_err(),
        read_meta(&path).unwrap_err(),
    ] {
        assert!(matches!(err, DatasetError::FileTooLarge { .. }), "{err}");
    }
}
