//! Write -> read equality for every task's layout, atomic writes, checksums, and files that are
//! valid though not written by us (metadata last, no summary, extra channels).

use dexfly_core::{ObjectSource, Pose, SceneObject, Shape, Task, Trajectory};
use dexfly_dataset::{
    DatasetError, read_bytes, read_meta, read_trajectory, synthetic_trajectory, verify_file,
    write_bytes, write_trajectory,
};

use crate::common::{BuildOpts, ChannelDef, Msg, Parts, good_bytes, good_trajectory};

#[test]
fn an_uploaded_objects_surface_and_source_round_trip() {
    let mut traj = synthetic_trajectory(Task::Grasp, 5);
    let frame = traj.meta.frame_names.last().unwrap().clone();
    traj.meta.scene.push(SceneObject {
        name: "mug.surface".into(),
        frame,
        local: Pose::IDENTITY,
        shape: Shape::Mesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [0.05, 0.0, 0.0],
                [0.0, 0.05, 0.0],
                [0.0, 0.0, 0.05],
            ],
            triangles: vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]],
        },
        color: [0.8, 0.3, 0.2, 1.0],
    });
    traj.meta.object_source = Some(ObjectSource {
        upload_id: Some(3),
        version: 1,
        mesh_sha256: "ab".repeat(32),
    });
    let bytes = write_bytes(&traj).unwrap();
    assert_eq!(read_bytes(&bytes).unwrap(), traj);
    // A triangle indexing past the vertices is refused before anything is written.
    let Shape::Mesh { triangles, .. } = &mut traj.meta.scene.last_mut().unwrap().shape else {
        unreachable!()
    };
    triangles[0] = [0, 1, 9];
    assert!(matches!(
        write_bytes(&traj),
        Err(DatasetError::BadShape { .. })
    ));
}

#[test]
fn every_task_round_trips_through_a_file() {
    let dir = tempfile::tempdir().unwrap();
    for task in Task::ALL {
        let traj = synthetic_trajectory(task, 37);
        assert!(!traj.meta.scene.is_empty() && !traj.steps[0].frames.is_empty());
        let path = dir.path().join(format!("{task}.mcap"));
        let written = write_trajectory(&path, &traj).unwrap();
        assert_eq!(written.path, path);
        assert_eq!(written.size_bytes, std::fs::metadata(&path).unwrap().len());
        assert_eq!(read_trajectory(&path).unwrap(), traj, "{task}");
        assert_eq!(read_meta(&path).unwrap(), traj.meta, "{task}");
        verify_file(&path, &written.sha256).unwrap();
        verify_file(&path, &written.sha256.to_uppercase()).unwrap();
    }
    // Nothing but the published files: temp files were renamed away.
    let mut names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["grasp.mcap", "handover.mcap", "lift.mcap", "pour.mcap"]
    );
}

#[test]
fn encoding_is_deterministic_and_compressed() {
    let traj = synthetic_trajectory(Task::Lift, 200);
    let a = write_bytes(&traj).unwrap();
    assert_eq!(a, write_bytes(&traj).unwrap());
    let summary = mcap::Summary::read(&a).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
    let stats = summary.stats.unwrap();
    // 200 steps + 200 transforms + 1 scene update.
    assert_eq!(stats.message_count, 401);
}

#[test]
fn frames_are_optional() {
    let mut traj = good_trajectory();
    for s in &mut traj.steps {
        s.frames.clear();
    }
    let bytes = write_bytes(&traj).unwrap();
    assert_eq!(read_bytes(&bytes).unwrap(), traj);
    let tf = Parts::from_bytes(&bytes)
        .messages
        .iter()
        .filter(|m| m.topic == "/tf")
        .count();
    assert_eq!(tf, 0);
}

#[test]
fn single_step_trajectory_round_trips() {
    let traj = synthetic_trajectory(Task::Pour, 1);
    assert_eq!(read_bytes(&write_bytes(&traj).unwrap()).unwrap(), traj);
}

#[test]
fn overwrite_replaces_atomically_and_checksum_detects_changes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.mcap");
    let first = write_trajectory(&path, &synthetic_trajectory(Task::Grasp, 10)).unwrap();
    let second = write_trajectory(&path, &synthetic_trajectory(Task::Grasp, 11)).unwrap();
    assert_ne!(first.sha256, second.sha256);
    assert_eq!(read_trajectory(&path).unwrap().steps.len(), 11);
    let err = verify_file(&path, &first.sha256).unwrap_err();
    assert!(
        matches!(err, DatasetError::ChecksumMismatch { .. }),
        "{err}"
    );
}

#[test]
fn invalid_trajectory_is_refused_before_touching_disk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    let mut traj = good_trajectory();
    traj.steps[3].action.arms[0].hand[2] = f32::NAN;
    let err = write_trajectory(&path, &traj).unwrap_err();
    assert!(
        matches!(
            err,
            DatasetError::NonFinite {
                step: 3,
                field: "action",
                ..
            }
        ),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

    let mut traj = good_trajectory();
    traj.steps[2].obs.arms[0].joint_pos.pop();
    traj.steps[2].obs.arms[0].joint_vel.push(0.0);
    let err = write_bytes(&traj).unwrap_err();
    assert!(
        matches!(err, DatasetError::Malformed { step: 2, .. }),
        "{err}"
    );

    let mut traj = good_trajectory();
    traj.meta.length += 1;
    assert!(matches!(
        write_bytes(&traj),
        Err(DatasetError::LengthMismatch { .. })
    ));
}

#[test]
fn write_into_missing_directory_is_an_io_error() {
    let dir = tempfile::tempdir().unwrap();
    let err = write_trajectory(dir.path().join("nope/t.mcap"), &good_trajectory()).unwrap_err();
    assert!(matches!(err, DatasetError::Io { .. }), "{err}");
    let err = read_trajectory(dir.path().join("missing.mcap")).unwrap_err();
    assert!(matches!(err, DatasetError::Io { op: "open", .. }), "{err}");
}

fn expect_same(bytes: &[u8], traj: &Trajectory) {
    assert_eq!(&read_bytes(bytes).unwrap(), traj);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    std::fs::write(&path, bytes).unwrap();
    assert_eq!(read_meta(&path).unwrap(), traj.meta);
}

#[test]
fn foreign_layouts_are_accepted() {
    let traj = good_trajectory();
    let parts = Parts::good();
    // Metadata after the steps, as a streaming teleop recorder would write it; with and without
    // a summary (without one, the metadata is found by scanning).
    for summary in [true, false] {
        for compressed in [true, false] {
            let o = BuildOpts {
                compressed,
                meta_last: true,
                summary,
            };
            expect_same(&parts.build_with(o), &traj);
        }
    }
    // Extra channels (camera, debugging) are ignored.
    let mut p = parts.clone();
    p.channels.push(ChannelDef {
        topic: "/camera/info".into(),
        message_encoding: "json".into(),
        metadata: Default::default(),
        schema: None,
    });
    p.messages.insert(
        3,
        Msg {
            topic: "/camera/info".into(),
            log_time: 1,
            data: b"{}".to_vec(),
        },
    );
    expect_same(&p.build(), &traj);
}

#[test]
fn good_bytes_is_stable_under_rebuild() {
    // The test helper itself must not change a file's meaning.
    assert_eq!(
        read_bytes(&Parts::good().build()).unwrap(),
        read_bytes(&good_bytes()).unwrap()
    );
}

#[test]
fn wire_format_matches_the_documented_proto() {
    // Decoded with an independent prost definition of STEP_PROTO, not the crate's own.
    let traj = good_trajectory();
    let wire = Parts::good().steps();
    assert_eq!(wire.len(), traj.steps.len());
    for (i, (w, s)) in wire.iter().zip(&traj.steps).enumerate() {
        assert_eq!(w.index as usize, i);
        assert_eq!((w.t, w.reward, w.success), (s.t, s.reward, s.success));
        assert_eq!(w.obs, s.obs.to_vec());
        assert_eq!(w.action, s.action.to_vec());
        let frames: Vec<f32> = s.frames.iter().flat_map(|p| p.to_array()).collect();
        assert_eq!(w.frames, frames);
    }
}
