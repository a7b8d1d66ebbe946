//! Imports: our own exports come back as the trajectories they were written from (export →
//! import → export writes the same dataset again), files from other tools that fit a layout
//! import with the defaults, and every mismatch names its feature with nothing left behind.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use dexfly_core::{EnvId, ObjectId, PoseId, Source, Task, Trajectory};
use dexfly_export::{
    ExportError, ExportOptions, Format, ImportOptions, export, import, import_episode,
};
use dexfly_formats::FormatError;
use hdf5::types::{TypeDescriptor, VarLenAscii, VarLenUnicode};
use serde_json::{Value, json};

mod common;

/// A dataset directory laid out like `dexfly augment`'s output: synthetic trajectories (every
/// dimension of the task's layout, subtasks, a parent) that differ in length, seed, iteration,
/// pose and (the second) source.
fn dataset(dir: &Path, task: Task, lengths: &[u32]) -> Vec<Trajectory> {
    common::dataset_with(dir, task, lengths, |i, t| {
        t.meta.iteration = i as u32;
        if i == 1 {
            t.meta.source = Source::Rollout;
            t.meta.parent = None;
        }
    })
}

fn no_progress(_: usize, _: usize) {}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn export_to(src: &Path, format: Format, out: &Path, options: &ExportOptions) -> PathBuf {
    export(src, format, out, options, &no_progress).unwrap().out
}

fn import_defaults(input: &Path, out: &Path) -> dexfly_export::Result<dexfly_export::ImportReport> {
    import(input, out, &ImportOptions::default(), &no_progress)
}

/// Every file under `dir` by relative path.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn assert_same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (path, bytes) in &fa {
        assert!(bytes == &fb[path], "{} differs", path.display());
    }
}

/// The imported trajectories, by file stem.
fn read_dir_trajectories(dir: &Path) -> Vec<Trajectory> {
    dexfly_export::find_trajectories(dir)
        .unwrap()
        .iter()
        .map(|p| dexfly_dataset::read_trajectory(p).unwrap())
        .collect()
}

/// Values every import keeps: the steps' vectors (exactly), rewards and times where recorded.
fn assert_same_steps(imported: &Trajectory, original: &Trajectory, times: bool) {
    assert_eq!(imported.steps.len(), original.steps.len());
    for (a, b) in imported.steps.iter().zip(&original.steps) {
        assert_eq!(a.obs, b.obs);
        assert_eq!(a.action, b.action);
        assert_eq!(a.reward.to_bits(), b.reward.to_bits());
        if times {
            assert_eq!(a.t.to_bits(), b.t.to_bits());
        }
        assert!(a.frames.is_empty());
    }
}

/// LeRobot: export → import → export gives the same bytes in every file (parquet and JSON),
/// with data files rolling over mid-dataset, and the import is the trajectories but their scene.
#[test]
fn lerobot_export_import_export_is_byte_identical() {
    for (task, lengths, file_mb) in [
        (Task::Grasp, &[1800, 1800, 1800, 5][..], 1),
        (Task::Lift, &[6, 2, 9][..], 100),
    ] {
        let dir = tmp();
        let src = dir.path().join("ds");
        let trajs = dataset(&src, task, lengths);
        let options = ExportOptions {
            data_file_size_mb: file_mb,
            ..ExportOptions::default()
        };
        let first = export_to(&src, Format::LeRobot, &dir.path().join("a"), &options);
        if file_mb == 1 {
            assert!(first.join("data/chunk-000/file-001.parquet").is_file());
        }
        let back = dir.path().join("back");
        let progress = std::sync::Mutex::new(Vec::new());
        let report = import(&first, &back, &ImportOptions::default(), &|d, n| {
            progress.lock().unwrap().push((d, n))
        })
        .unwrap();
        assert_eq!(report.format, "lerobot");
        assert_eq!((report.task, report.episodes), (task, lengths.len()));
        assert!(report.dexfly_meta);
        assert_eq!(
            report.frames,
            lengths.iter().map(|&n| u64::from(n)).sum::<u64>()
        );
        assert_eq!(
            progress.lock().unwrap().last(),
            Some(&(lengths.len(), lengths.len()))
        );
        assert_eq!(
            report.files[1].path,
            PathBuf::from("trajectories/traj-0001.mcap")
        );
        assert_eq!(report.files[1].id, "traj-0001");
        assert!(report.ignored.iter().any(|s| s.starts_with("index: ")));

        for (imported, original) in read_dir_trajectories(&back).iter().zip(&trajs) {
            assert_same_steps(imported, original, true);
            let mut meta = original.meta.clone();
            meta.scene.clear();
            meta.frame_names.clear();
            assert_eq!(imported.meta, meta);
            assert_eq!(
                imported.steps.iter().map(|s| s.success).collect::<Vec<_>>(),
                original.steps.iter().map(|s| s.success).collect::<Vec<_>>()
            );
        }
        let again = export_to(&back, Format::LeRobot, &dir.path().join("b"), &options);
        assert_same_files(&first, &again);
    }
}

/// Every group, dataset (shape, type, values) and attribute (type, value) of an HDF5 file, by
/// path: what two files must share to hold the same data.
fn hdf5_contents(path: &Path) -> BTreeMap<String, String> {
    fn value(c: &hdf5::Container) -> String {
        let d = c.dtype().unwrap().to_descriptor().unwrap();
        let v = match &d {
            TypeDescriptor::Float(_) => format!(
                "{:?}",
                c.read_raw::<f64>()
                    .unwrap()
                    .iter()
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>()
            ),
            TypeDescriptor::Integer(_) => format!("{:?}", c.read_raw::<i64>().unwrap()),
            TypeDescriptor::Unsigned(_) => format!("{:?}", c.read_raw::<u64>().unwrap()),
            TypeDescriptor::Boolean => format!("{:?}", c.read_raw::<bool>().unwrap()),
            TypeDescriptor::VarLenUnicode => {
                format!("{:?}", c.read_raw::<VarLenUnicode>().unwrap())
            }
            TypeDescriptor::VarLenAscii => format!("{:?}", c.read_raw::<VarLenAscii>().unwrap()),
            other => panic!("no comparison for {other}"),
        };
        format!("{d} {:?} {v}", c.shape())
    }
    fn walk(g: &hdf5::Group, prefix: &str, out: &mut BTreeMap<String, String>) {
        for a in g.attr_names().unwrap() {
            out.insert(format!("{prefix}@{a}"), value(&g.attr(&a).unwrap()));
        }
        for m in g.member_names().unwrap() {
            let p = format!("{prefix}/{m}");
            match g.group(&m) {
                Ok(sub) => {
                    out.insert(p.clone(), "group".into());
                    walk(&sub, &p, out);
                }
                Err(_) => {
                    let ds = g.dataset(&m).unwrap();
                    for a in ds.attr_names().unwrap() {
                        out.insert(format!("{p}@{a}"), value(&ds.attr(&a).unwrap()));
                    }
                    out.insert(p, value(&ds));
                }
            }
        }
    }
    let f = hdf5::File::open(path).unwrap();
    let mut out = BTreeMap::new();
    walk(&f, "", &mut out);
    out
}

/// HDF5: export → import → export writes the same file (every dataset and attribute equal,
/// compared first for a readable failure, then the bytes), and the import restores what the
/// file records of each trajectory.
#[test]
fn hdf5_export_import_export_keeps_every_dataset_and_attribute() {
    for (task, lengths) in [
        (Task::Pour, &[5, 8, 3, 4][..]),
        (Task::Handover, &[7, 2][..]),
    ] {
        let dir = tmp();
        let src = dir.path().join("ds");
        let trajs = dataset(&src, task, lengths);
        let first = export_to(
            &src,
            Format::Hdf5,
            &dir.path().join("a.hdf5"),
            &ExportOptions::default(),
        );
        let back = dir.path().join("back");
        let report = import_defaults(&first, &back).unwrap();
        assert_eq!((report.format, report.task), ("hdf5", task));
        assert!(report.dexfly_meta);
        assert!(report.ignored.iter().any(|s| s.starts_with("states: ")));
        for (imported, original) in read_dir_trajectories(&back).iter().zip(&trajs) {
            assert_same_steps(imported, original, true);
            let (a, b) = (&imported.meta, &original.meta);
            assert_eq!(a.scenario, b.scenario);
            assert_eq!(
                (a.source, a.iteration, a.sim_seed, a.success, &a.parent),
                (b.source, b.iteration, b.sim_seed, b.success, &b.parent)
            );
            assert_eq!((a.control_hz, a.physics_hz), (b.control_hz, b.physics_hz));
            assert_eq!(a.object_source, b.object_source);
            assert!(!b.subtasks.is_empty());
            assert_eq!((&a.subtasks, &a.config_hash), (&b.subtasks, &b.config_hash));
        }
        // Into a directory this time: it gets dataset.hdf5, and a directory imports too.
        let again = export_to(
            &back,
            Format::Hdf5,
            &dir.path().join("b"),
            &ExportOptions::default(),
        );
        let (a, b) = (hdf5_contents(&first), hdf5_contents(&again));
        assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
        for (k, v) in &a {
            assert_eq!(v, &b[k], "{k}");
        }
        // libhdf5 records no object times here (checked with exports seconds apart), so the
        // files are the same bytes too.
        assert!(
            std::fs::read(&first).unwrap() == std::fs::read(&again).unwrap(),
            "the same bytes"
        );
        let from_dir = import_defaults(&dir.path().join("b"), &dir.path().join("c")).unwrap();
        assert_eq!(from_dir.files, report.files);
    }
}

/// Our HDF5 export without its `dexfly_*` attributes, names and env_args: another tool's file.
fn strip_hdf5(path: &Path) {
    let f = hdf5::File::open_rw(path).unwrap();
    let data = f.group("data").unwrap();
    for a in [
        "action_names",
        "obs_names",
        "state_names",
        "dexfly_generator",
        "env_args",
    ] {
        data.delete_attr(a).unwrap();
    }
    let env =
        VarLenUnicode::from_str(r#"{"env_name": "Other", "type": 1, "env_kwargs": {}}"#).unwrap();
    data.new_attr::<VarLenUnicode>()
        .create("env_args")
        .unwrap()
        .write_scalar(&env)
        .unwrap();
    for m in data.member_names().unwrap() {
        let demo = data.group(&m).unwrap();
        for a in demo.attr_names().unwrap() {
            if a.starts_with("dexfly_") {
                demo.delete_attr(&a).unwrap();
            }
        }
    }
}

#[test]
fn a_foreign_hdf5_file_imports_with_the_defaults() {
    let dir = tmp();
    let src = dir.path().join("ds");
    let trajs = dataset(&src, Task::Grasp, &[4, 6]);
    let file = export_to(
        &src,
        Format::Hdf5,
        &dir.path().join("x.hdf5"),
        &ExportOptions::default(),
    );
    strip_hdf5(&file);
    let out = dir.path().join("out");
    // No object to put in the scenarios: refused, nothing written.
    let e = import_defaults(&file, &out).unwrap_err();
    assert!(matches!(e, ExportError::NoObjectId(_)), "{e}");
    assert!(!out.exists());
    let options = ImportOptions {
        object_id: Some(ObjectId::parse("water_bottle").unwrap()),
        env_id: EnvId(2),
        ..ImportOptions::default()
    };
    let report = import(&file, &out, &options, &no_progress).unwrap();
    assert!(!report.dexfly_meta);
    let names: Vec<_> = report.files.iter().map(|f| f.path.clone()).collect();
    assert_eq!(
        names,
        [
            PathBuf::from("trajectories/import-0000.mcap"),
            PathBuf::from("trajectories/import-0001.mcap")
        ]
    );
    for (t, original) in read_dir_trajectories(&out).iter().zip(&trajs) {
        // No timestamps in the file: steps at the default control rate.
        assert_same_steps(t, original, false);
        assert_eq!(t.steps[1].t, 1.0 / 20.0);
        let m = &t.meta;
        assert_eq!(m.scenario.object_id.as_str(), "water_bottle");
        assert_eq!(
            (m.scenario.env_id, m.scenario.pose_id),
            (EnvId(2), PoseId(0))
        );
        assert_eq!(
            m.scenario.object_pose,
            original.steps[0].obs.objects[0].pose
        );
        assert_eq!((m.source, m.iteration, m.sim_seed), (Source::Seed, 0, 0));
        assert!(m.success && t.steps.last().unwrap().success);
        assert!(m.subtasks.is_empty());
    }
    let seed = import_episode(&file, 1, &options).unwrap();
    assert_eq!(seed.steps.len(), 6);
    assert_eq!(seed.meta.scenario.object_id.as_str(), "water_bottle");
}

#[test]
fn a_foreign_lerobot_dataset_imports_with_the_defaults_and_a_task_hint() {
    let dir = tmp();
    let src = dir.path().join("ds");
    let trajs = dataset(&src, Task::Lift, &[5, 3]);
    let root = export_to(
        &src,
        Format::LeRobot,
        &dir.path().join("lr"),
        &ExportOptions::default(),
    );
    std::fs::remove_file(root.join("meta/dexfly_episodes.jsonl")).unwrap();
    edit_info(&root, |info| {
        info.as_object_mut().unwrap().remove("dexfly");
    });
    let options = ImportOptions {
        object_id: Some(ObjectId::parse("cardboard_box").unwrap()),
        ..ImportOptions::default()
    };
    // Lift and handover share a layout: without the task, ambiguous.
    let e = import(&root, &dir.path().join("x"), &options, &no_progress).unwrap_err();
    assert!(
        matches!(e, ExportError::Format(FormatError::AmbiguousTask { .. })),
        "{e}"
    );
    let options = ImportOptions {
        task: Some(Task::Handover),
        ..options
    };
    let out = dir.path().join("out");
    let report = import(&root, &out, &options, &no_progress).unwrap();
    assert_eq!(report.task, Task::Handover);
    for (t, original) in read_dir_trajectories(&out).iter().zip(&trajs) {
        assert_same_steps(t, original, true);
        assert_eq!(t.meta.task, Task::Handover);
        assert_eq!(t.meta.source, Source::Seed);
        // LeRobot keeps per-step success: the episode's outcome is its last step's.
        assert_eq!(
            t.steps.iter().map(|s| s.success).collect::<Vec<_>>(),
            original.steps.iter().map(|s| s.success).collect::<Vec<_>>()
        );
    }
}

fn edit_info(root: &Path, edit: impl FnOnce(&mut Value)) {
    let path = root.join("meta/info.json");
    let mut info: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    edit(&mut info);
    std::fs::write(&path, serde_json::to_vec_pretty(&info).unwrap()).unwrap();
}

/// The import must fail with `Mismatch` on `feature`, leaving nothing at `out` or beside it.
fn assert_mismatch(input: &Path, out: &Path, feature: &str) {
    let e = import_defaults(input, out).unwrap_err();
    match &e {
        ExportError::Format(FormatError::Mismatch { feature: f, .. }) => {
            assert_eq!(f, feature, "{e}")
        }
        _ => panic!("expected a mismatch of {feature}, got {e}"),
    }
    assert!(!out.exists());
    let parent = out.parent().unwrap();
    let hidden: Vec<_> = std::fs::read_dir(parent)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
}

#[test]
fn mismatches_name_the_feature_and_write_nothing() {
    let dir = tmp();
    let src = dir.path().join("ds");
    dataset(&src, Task::Grasp, &[4, 3]);
    let out = dir.path().join("out");
    let lerobot = |name: &str| {
        export_to(
            &src,
            Format::LeRobot,
            &dir.path().join(name),
            &ExportOptions::default(),
        )
    };

    let root = lerobot("renamed");
    edit_info(&root, |i| {
        let f = i["features"].as_object_mut().unwrap();
        let a = f.remove("action").unwrap();
        f.insert("actions".into(), a);
    });
    assert_mismatch(&root, &out, "action");

    let root = lerobot("dims");
    edit_info(&root, |i| {
        i["features"]["observation.state"]["shape"] = json!([57])
    });
    assert_mismatch(&root, &out, "observation.state");
    let e = import_defaults(&root, &out).unwrap_err().to_string();
    assert_eq!(
        e,
        "observation.state: 57 dimensions, the grasp layout has 58"
    );

    let root = lerobot("names");
    edit_info(&root, |i| {
        i["features"]["observation.state"]["names"][14] = json!("foo")
    });
    assert_mismatch(&root, &out, "observation.state");

    let root = lerobot("version");
    edit_info(&root, |i| i["codebase_version"] = json!("v2.1"));
    let e = import_defaults(&root, &out).unwrap_err();
    match &e {
        ExportError::Format(f @ FormatError::UnsupportedVersion { .. }) => {
            assert_eq!(f.feature(), Some("codebase_version"))
        }
        _ => panic!("{e}"),
    }
    assert!(!out.exists());

    // HDF5: a renamed obs key, a demo without actions.
    let file = export_to(
        &src,
        Format::Hdf5,
        &dir.path().join("h.hdf5"),
        &ExportOptions::default(),
    );
    {
        let f = hdf5::File::open_rw(&file).unwrap();
        let obs = f.group("data/demo_1/obs").unwrap();
        obs.relink("robot0_joint_pos", "robot0_joint_position")
            .unwrap();
    }
    assert_mismatch(&file, &out, "data/demo_1/obs/robot0_joint_pos");
    {
        let f = hdf5::File::open_rw(&file).unwrap();
        f.group("data/demo_0").unwrap().unlink("actions").unwrap();
    }
    assert_mismatch(&file, &out, "data/demo_0/actions");

    // Not a dataset at all.
    let e = import_defaults(&src, &out).unwrap_err();
    assert!(
        matches!(e, ExportError::Format(FormatError::NotADataset(_))),
        "{e}"
    );
}

#[test]
fn one_episode_imports_as_a_seed_and_out_of_range_is_refused() {
    let dir = tmp();
    let src = dir.path().join("ds");
    let trajs = dataset(&src, Task::Grasp, &[4, 7, 3]);
    let root = export_to(
        &src,
        Format::LeRobot,
        &dir.path().join("lr"),
        &ExportOptions::default(),
    );
    let file = export_to(
        &src,
        Format::Hdf5,
        &dir.path().join("h.hdf5"),
        &ExportOptions::default(),
    );
    for input in [&root, &file] {
        let seed = import_episode(input, 1, &ImportOptions::default()).unwrap();
        assert_same_steps(&seed, &trajs[1], true);
        assert_eq!(seed.meta.scenario, trajs[1].meta.scenario);
        let e = import_episode(input, 3, &ImportOptions::default()).unwrap_err();
        assert!(
            matches!(
                e,
                ExportError::EpisodeOutOfRange {
                    index: 3,
                    episodes: 3,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("has 3 episodes"), "{e}");
    }
    // The seed is a valid trajectory file.
    let seed = import_episode(&root, 2, &ImportOptions::default()).unwrap();
    let bytes = dexfly_dataset::write_bytes(&seed).unwrap();
    assert_eq!(dexfly_dataset::read_bytes(&bytes).unwrap(), seed);
}
