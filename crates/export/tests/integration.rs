//! Round trips: trajectories written as MCAP, exported, read back with the parquet and HDF5
//! readers, compared value by value with the source.

use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Int64Type};
use arrow_array::{Array, RecordBatch};
use dexfly_core::{Layout, Task, Trajectory};
use dexfly_export::{ExportError, ExportOptions, Format, export};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

mod common;

/// A dataset directory laid out like `dexfly augment`'s output, with `lengths.len()`
/// trajectories that differ in length, seed and object pose.
fn dataset(dir: &Path, task: Task, lengths: &[u32]) -> Vec<Trajectory> {
    common::dataset_with(dir, task, lengths, |_, _| {})
}

fn read_parquet(path: &Path) -> Vec<RecordBatch> {
    let f = File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap()
        .map(|b| b.unwrap())
        .collect()
}

fn column_f32_rows(batch: &RecordBatch, name: &str) -> Vec<Vec<f32>> {
    let list = batch.column_by_name(name).unwrap().as_fixed_size_list();
    (0..list.len())
        .map(|i| {
            list.value(i)
                .as_primitive::<Float32Type>()
                .values()
                .to_vec()
        })
        .collect()
}

fn no_progress(_: usize, _: usize) {}

/// `export` with the default options and no progress reporting.
fn export_defaults(
    src: &Path,
    format: Format,
    out: &Path,
) -> dexfly_export::Result<dexfly_export::ExportReport> {
    export(src, format, out, &ExportOptions::default(), &no_progress)
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn lerobot_export_round_trips_frames_and_metadata() {
    let dir = tmp();
    let src = dir.path().join("ds");
    let trajs = dataset(&src, Task::Grasp, &[5, 9, 3]);
    let out = dir.path().join("lerobot");
    let report = export_defaults(&src, Format::LeRobot, &out).unwrap();
    assert_eq!(report.episodes, 3);
    assert_eq!(report.frames, 17);

    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta/info.json")).unwrap()).unwrap();
    let layout = Layout::of(Task::Grasp);
    assert_eq!(info["codebase_version"], "v3.0");
    assert_eq!(info["total_episodes"], 3);
    assert_eq!(info["total_frames"], 17);
    assert_eq!(info["splits"]["train"], "0:3");
    assert_eq!(
        info["features"]["observation.state"]["shape"][0],
        layout.obs_dim()
    );
    let names: Vec<String> =
        serde_json::from_value(info["features"]["action"]["names"].clone()).unwrap();
    assert_eq!(names, layout.action_names());

    let batches = read_parquet(&out.join("data/chunk-000/file-000.parquet"));
    let rows: Vec<Vec<f32>> = batches
        .iter()
        .flat_map(|b| column_f32_rows(b, "observation.state"))
        .collect();
    let actions: Vec<Vec<f32>> = batches
        .iter()
        .flat_map(|b| column_f32_rows(b, "action"))
        .collect();
    let expected: Vec<Vec<f32>> = trajs
        .iter()
        .flat_map(|t| t.steps.iter().map(|s| s.obs.to_vec()))
        .collect();
    let expected_actions: Vec<Vec<f32>> = trajs
        .iter()
        .flat_map(|t| t.steps.iter().map(|s| s.action.to_vec()))
        .collect();
    assert_eq!(rows, expected);
    assert_eq!(actions, expected_actions);
    let index: Vec<i64> = batches
        .iter()
        .flat_map(|b| {
            b.column_by_name("index")
                .unwrap()
                .as_primitive::<Int64Type>()
                .values()
                .to_vec()
        })
        .collect();
    assert_eq!(index, (0..17).collect::<Vec<_>>());

    let episodes = read_parquet(&out.join("meta/episodes/chunk-000/file-000.parquet"));
    let e = &episodes[0];
    let col = |name: &str| {
        e.column_by_name(name)
            .unwrap_or_else(|| panic!("no column {name}"))
            .as_primitive::<Int64Type>()
            .values()
            .to_vec()
    };
    assert_eq!(col("length"), vec![5, 9, 3]);
    assert_eq!(col("dataset_from_index"), vec![0, 5, 14]);
    assert_eq!(col("dataset_to_index"), vec![5, 14, 17]);
    assert!(e.column_by_name("stats/observation.state/mean").is_some());
    let seeds = e
        .column_by_name("dexfly/sim_seed")
        .unwrap()
        .as_primitive::<arrow_array::types::UInt64Type>()
        .values()
        .to_vec();
    assert_eq!(seeds, vec![100, 101, 102]);

    let tasks = read_parquet(&out.join("meta/tasks.parquet"));
    assert_eq!(tasks[0].num_rows(), 1);
    let task = tasks[0].column_by_name("task").unwrap().as_string::<i32>();
    assert!(task.value(0).starts_with("grasp the "));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta/stats.json")).unwrap()).unwrap();
    assert_eq!(stats["index"]["max"][0], 16.0);
    assert_eq!(stats["observation.state"]["count"][0], 17);
}

#[test]
fn lerobot_data_files_roll_over_at_the_size_limit_between_episodes() {
    let dir = tmp();
    let src = dir.path().join("ds");
    dataset(&src, Task::Grasp, &[2000, 2000, 2000, 2000]);
    let out = dir.path().join("lerobot");
    let options = ExportOptions {
        threads: 2,
        data_file_size_mb: 1,
        ..ExportOptions::default()
    };
    export(&src, Format::LeRobot, &out, &options, &no_progress).unwrap();
    let episodes = read_parquet(&out.join("meta/episodes/chunk-000/file-000.parquet"));
    let files: Vec<i64> = episodes[0]
        .column_by_name("data/file_index")
        .unwrap()
        .as_primitive::<Int64Type>()
        .values()
        .to_vec();
    assert!(
        files.last().unwrap() > &0,
        "expected several files: {files:?}"
    );
    for (ep, file) in files.iter().enumerate() {
        let path = out.join(format!("data/chunk-000/file-{file:03}.parquet"));
        let frames: Vec<i64> = read_parquet(&path)
            .iter()
            .flat_map(|b| {
                b.column_by_name("episode_index")
                    .unwrap()
                    .as_primitive::<Int64Type>()
                    .values()
                    .to_vec()
            })
            .filter(|&e| e == ep as i64)
            .collect();
        assert_eq!(
            frames.len(),
            2000,
            "episode {ep} must sit whole in file {file}"
        );
    }
}

#[test]
fn hdf5_export_has_the_robomimic_layout_and_source_values() {
    let dir = tmp();
    let src = dir.path().join("ds");
    let trajs = dataset(&src, Task::Lift, &[4, 6, 2, 3, 5]);
    let out: PathBuf = dir.path().join("demo.hdf5");
    let report = export_defaults(&src, Format::Hdf5, &out).unwrap();
    assert_eq!(report.out, out);
    let f = hdf5::File::open(&out).unwrap();
    let data = f.group("data").unwrap();
    assert_eq!(
        data.attr("total").unwrap().read_scalar::<u64>().unwrap(),
        20
    );
    for (i, t) in trajs.iter().enumerate() {
        let demo = data.group(&format!("demo_{i}")).unwrap();
        let n = t.steps.len();
        assert_eq!(
            demo.attr("num_samples")
                .unwrap()
                .read_scalar::<i64>()
                .unwrap(),
            n as i64
        );
        let actions = demo.dataset("actions").unwrap().read_2d::<f32>().unwrap();
        assert_eq!(actions.shape(), [n, 26]);
        assert_eq!(actions.row(n - 1).to_vec(), t.steps[n - 1].action.to_vec());
        let states = demo.dataset("states").unwrap().read_2d::<f32>().unwrap();
        assert_eq!(states.row(0).to_vec(), t.steps[0].obs.to_vec());
        let eef = demo
            .dataset("obs/robot1_eef_pos")
            .unwrap()
            .read_2d::<f32>()
            .unwrap();
        assert_eq!(eef.row(0).to_vec(), t.steps[0].obs.arms[1].ee.pos.to_vec());
        let next = demo
            .dataset("next_obs/object")
            .unwrap()
            .read_2d::<f32>()
            .unwrap();
        let obj = demo
            .dataset("obs/object")
            .unwrap()
            .read_2d::<f32>()
            .unwrap();
        assert_eq!(next.row(0), obj.row(1));
        assert_eq!(next.row(n - 1), obj.row(n - 1));
        let dones = demo.dataset("dones").unwrap().read_1d::<i64>().unwrap();
        assert_eq!(dones.sum(), 1);
        assert_eq!(dones[n - 1], 1);
    }
    let train = f.dataset("mask/train").unwrap().shape()[0];
    let valid = f.dataset("mask/valid").unwrap().shape()[0];
    assert_eq!((train, valid), (4, 1));
}

#[test]
fn bad_inputs_are_typed_errors_and_leave_nothing_behind() {
    let dir = tmp();
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = dir.path().join("out");
    let r = export_defaults(&empty, Format::LeRobot, &out);
    assert!(matches!(r, Err(ExportError::NoTrajectories(_))), "{r:?}");

    let mixed = dir.path().join("mixed");
    dataset(&mixed, Task::Grasp, &[3]);
    let pour = dexfly_dataset::synthetic_trajectory(Task::Pour, 3);
    dexfly_dataset::write_trajectory(mixed.join("trajectories/zz.mcap"), &pour).unwrap();
    let r = export_defaults(&mixed, Format::Hdf5, &out);
    assert!(matches!(r, Err(ExportError::MixedTasks { .. })), "{r:?}");

    std::fs::write(mixed.join("trajectories/zz.mcap"), b"not an mcap").unwrap();
    let r = export_defaults(&mixed, Format::LeRobot, &out);
    assert!(matches!(r, Err(ExportError::Read { .. })), "{r:?}");
    assert!(!out.exists());
    // Only the inputs remain: no staging folder was left in the parent.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(left.iter().all(|n| !n.starts_with('.')), "{left:?}");

    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("x"), b"x").unwrap();
    let r = export_defaults(&src_ok(&dir), Format::LeRobot, &out);
    assert!(matches!(r, Err(ExportError::OutputExists(_))), "{r:?}");
}

fn src_ok(dir: &tempfile::TempDir) -> PathBuf {
    let p = dir.path().join("ok");
    dataset(&p, Task::Grasp, &[2]);
    p
}

#[test]
fn camera_frames_are_the_same_for_any_reader_thread_count() {
    let dir = tmp();
    let src = dir.path().join("ds");
    dataset(&src, Task::Grasp, &[6, 9, 4]);
    let run = |threads: usize, name: &str| {
        let out = dir.path().join(name);
        let options = ExportOptions {
            threads,
            // The synthetic scene has no `right.link7`, so no wrist camera.
            cameras: vec!["front".into()],
            image_size: 32,
            ..ExportOptions::default()
        };
        let r = export(&src, Format::LeRobot, &out, &options, &no_progress).unwrap();
        assert_eq!(r.frames, 19);
        std::fs::read(out.join("data/chunk-000/file-000.parquet")).unwrap()
    };
    let one = run(1, "one");
    assert_eq!(one, run(3, "three"));
    let batches = read_parquet(&dir.path().join("one/data/chunk-000/file-000.parquet"));
    let images = batches[0]
        .column_by_name("observation.images.front")
        .expect("an image column per camera");
    assert_eq!(images.len(), 19);
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("one/meta/info.json")).unwrap())
            .unwrap();
    assert_eq!(
        info["features"]["observation.images.front"]["shape"],
        serde_json::json!([32, 32, 3])
    );
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("one/meta/stats.json")).unwrap())
            .unwrap();
    assert_eq!(stats["observation.images.front"]["count"][0], 19);
    assert_eq!(
        stats["observation.images.front"]["mean"]
            .as_array()
            .unwrap()
            .len(),
        3
    );

    // A camera the task does not have fails the export and leaves nothing behind.
    let out = dir.path().join("bad");
    let options = ExportOptions {
        cameras: vec!["top".into()],
        ..ExportOptions::default()
    };
    let e = export(&src, Format::Hdf5, &out, &options, &no_progress).unwrap_err();
    assert!(e.to_string().contains("no camera `top`"), "{e}");
    assert!(!out.exists());
}

/// HDF5's camera frames are deflated on the reader threads and stored with libhdf5's direct chunk
/// write, past its filter pipeline: read back through that pipeline they must be exactly the frames
/// `dexfly-render` draws (next_obs shifted by one step, the last repeated), in ordinary
/// deflate-filtered datasets chunked per frame, and the same for one and two reader threads.
#[test]
fn hdf5_camera_frames_read_back_as_the_rendered_frames_for_any_thread_count() {
    use dexfly_render::{CameraCatalog, Looks, RenderOptions, TrajectoryView};
    use hdf5::filters::Filter;

    let dir = tmp();
    let src = dir.path().join("ds");
    let trajs = dataset(&src, Task::Grasp, &[5, 1, 7]);
    let size = 32u32;
    let run = |threads: usize, name: &str| -> PathBuf {
        let options = ExportOptions {
            threads,
            cameras: vec!["front".into()],
            image_size: size,
            ..ExportOptions::default()
        };
        let r = export(
            &src,
            Format::Hdf5,
            &dir.path().join(name),
            &options,
            &no_progress,
        )
        .unwrap();
        assert_eq!(r.frames, 13);
        r.out
    };
    // Every camera dataset of every demo, read through libhdf5 (and so through its inflate).
    // obs image, obs depth, next_obs image, next_obs depth.
    type Frames = (Vec<u8>, Vec<f32>, Vec<u8>, Vec<f32>);
    let read = |path: &Path| -> Vec<Frames> {
        let f = hdf5::File::open(path).unwrap();
        (0..trajs.len())
            .map(|i| {
                let demo = f.group(&format!("data/demo_{i}")).unwrap();
                let n = trajs[i].steps.len();
                let s = size as usize;
                let ds = |key: &str, c: usize| {
                    let d = demo.dataset(key).unwrap();
                    assert_eq!(d.shape(), [n, s, s, c], "{key}");
                    assert_eq!(d.chunk(), Some(vec![1, s, s, c]), "{key}");
                    // Depth (float32) is byte-shuffled before the deflate; the images are not.
                    let filters = match c {
                        1 => vec![Filter::Shuffle, Filter::Deflate(1)],
                        _ => vec![Filter::Deflate(1)],
                    };
                    assert_eq!(d.filters(), filters, "{key}");
                    d
                };
                let image = ds("obs/front_image", 3);
                let depth = ds("obs/front_depth", 1);
                // Compressed chunks, not raw bytes behind a deflate filter.
                assert!(image.storage_size() < (n * s * s * 3) as u64);
                (
                    image.read_raw::<u8>().unwrap(),
                    depth.read_raw::<f32>().unwrap(),
                    ds("next_obs/front_image", 3).read_raw::<u8>().unwrap(),
                    ds("next_obs/front_depth", 1).read_raw::<f32>().unwrap(),
                )
            })
            .collect()
    };
    let one = read(&run(1, "one.hdf5"));

    let (cams, looks) = (CameraCatalog::bundled(), Looks::bundled());
    let bits = |v: &[f32]| v.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
    for (t, (image, depth, next_image, next_depth)) in trajs.iter().zip(&one) {
        let view = TrajectoryView::new(&t.meta, "front", size, &cams, &looks).unwrap();
        let frames: Vec<_> = t
            .steps
            .iter()
            .map(|s| view.render(&s.frames, &RenderOptions::default()).unwrap())
            .collect();
        let rgb: Vec<u8> = frames.iter().flat_map(|f| f.rgb.iter().copied()).collect();
        let z: Vec<f32> = frames
            .iter()
            .flat_map(|f| f.depth.iter().copied())
            .collect();
        assert_eq!(*image, rgb);
        assert_eq!(bits(depth), bits(&z));
        assert!(z.iter().any(|&d| d > 0.0), "the camera sees the scene");
        let (px, n) = (size as usize * size as usize, t.steps.len());
        let shift = |v: &[u8]| [&v[(3 * px).min(v.len())..], &v[3 * px * (n - 1)..]].concat();
        assert_eq!(*next_image, shift(&rgb));
        let next_z = [&z[px.min(z.len())..], &z[px * (n - 1)..]].concat();
        assert_eq!(bits(next_depth), bits(&next_z));
    }
    assert_eq!(one, read(&run(2, "two.hdf5")));
}
