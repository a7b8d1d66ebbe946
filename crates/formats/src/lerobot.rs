//! LeRobot v3.0 headers: `meta/info.json` (`codebase_version`, `fps`, totals and `features` with
//! dtype, shape and dimension names), checked against a task's layout in a stable order:
//! `observation.state`, `action`, then `timestamp`, `episode_index`, `next.reward`,
//! `next.success`. Image and video features are listed as ignored (exports render them again),
//! as are LeRobot's own frame bookkeeping and features outside the layout.

use std::path::Path;

use dexfly_core::{Layout, Task};
use serde_json::{Map, Value};

use crate::check::{self, Checks, Miss};
use crate::{Format, FormatError, InspectOptions, Inspected, Result};

pub const CODEBASE_VERSION: &str = "v3.0";
pub const INFO_FILE: &str = "meta/info.json";
/// dexfly-export's full trajectory metadata, one JSON object per episode.
pub const DEXFLY_EPISODES_FILE: &str = "meta/dexfly_episodes.jsonl";
pub const STATE: &str = "observation.state";
pub const ACTION: &str = "action";
pub const TIMESTAMP: &str = "timestamp";
pub const EPISODE_INDEX: &str = "episode_index";
pub const REWARD: &str = "next.reward";
pub const SUCCESS: &str = "next.success";
/// The key of `info.json` where dexfly-export records the task.
pub const TASK_KEY: &str = "dexfly.task";
/// Per-frame bookkeeping LeRobot keeps and an export writes again from the frames.
const DERIVED: [&str; 4] = ["frame_index", "index", "task_index", "next.done"];

/// A scalar feature: what its values must be, and whether an import needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Float,
    Int,
    Bool,
}

const SCALARS: [(&str, Kind, bool); 4] = [
    (TIMESTAMP, Kind::Float, false),
    (EPISODE_INDEX, Kind::Int, true),
    (REWARD, Kind::Float, false),
    (SUCCESS, Kind::Bool, false),
];

impl Kind {
    fn accepts(self, dtype: &str) -> bool {
        match self {
            Kind::Float => matches!(dtype, "float32" | "float64"),
            Kind::Int => matches!(dtype, "int64" | "int32"),
            Kind::Bool => dtype == "bool",
        }
    }

    fn expected(self) -> &'static str {
        match self {
            Kind::Float => "float32 or float64",
            Kind::Int => "int64 or int32",
            Kind::Bool => "bool",
        }
    }
}

/// One entry of `features`.
#[derive(Debug, Clone, PartialEq)]
struct Feature {
    dtype: String,
    shape: Vec<u64>,
    names: Option<Vec<String>>,
}

fn feature(v: &Value) -> Result<Feature, String> {
    let dtype = v["dtype"].as_str().ok_or("no dtype string")?.to_owned();
    let shape = v["shape"]
        .as_array()
        .and_then(|s| s.iter().map(Value::as_u64).collect::<Option<Vec<_>>>())
        .ok_or("shape is not a list of sizes")?;
    let strings = |v: &Value| -> Option<Vec<String>> {
        v.as_array()?
            .iter()
            .map(|n| n.as_str().map(str::to_owned))
            .collect()
    };
    let names = match &v["names"] {
        Value::Null => None,
        // Older LeRobot datasets wrap the list: {"motors": [...]}.
        Value::Object(m) if m.len() == 1 => m.values().next().and_then(strings),
        other => strings(other),
    };
    if names.is_none() && !v["names"].is_null() && !dtype_is_camera(&dtype) {
        return Err("names is neither a list of strings nor null".into());
    }
    Ok(Feature {
        dtype,
        shape,
        names,
    })
}

fn dtype_is_camera(dtype: &str) -> bool {
    matches!(dtype, "image" | "video")
}

/// The vector and scalar features of `features` against `task`'s layout; the imported ones.
fn check_features(features: &Map<String, Value>, task: Task) -> Result<Vec<String>, Miss> {
    let layout = Layout::of(task);
    let mut c = Checks::default();
    let mut imported = Vec::new();
    for (name, expected) in [(STATE, layout.obs_names()), (ACTION, layout.action_names())] {
        let f = c.outcome(
            name,
            features
                .get(name)
                .ok_or_else(|| format!("missing (the {task} layout needs it)"))
                .and_then(feature),
        )?;
        c.check(
            Kind::Float.accepts(&f.dtype),
            || name.into(),
            || format!("dtype {:?}, expected float32 or float64", f.dtype),
        )?;
        let shape = match f.shape.as_slice() {
            [n] => Ok(*n as usize),
            other => Err(format!(
                "shape {other:?}, expected [{}] (one dimension)",
                expected.len()
            )),
        };
        let n = c.outcome(name, shape)?;
        c.outcome(name, check::dims(n, expected.len(), task, "dimensions"))?;
        if let Some(names) = &f.names {
            c.outcome(name, check::names(names, &expected, task))?;
        }
        imported.push(name.to_owned());
    }
    for (name, kind, required) in SCALARS {
        let Some(v) = features.get(name) else {
            c.check(
                !required,
                || name.into(),
                || "missing (every LeRobot dataset has it)".into(),
            )?;
            continue;
        };
        let f = c.outcome(name, feature(v))?;
        c.check(
            kind.accepts(&f.dtype),
            || name.into(),
            || format!("dtype {:?}, expected {}", f.dtype, kind.expected()),
        )?;
        c.check(
            matches!(f.shape.as_slice(), [] | [1]),
            || name.into(),
            || format!("shape {:?}, expected [1]", f.shape),
        )?;
        imported.push(name.to_owned());
    }
    Ok(imported)
}

/// Why a feature outside the import is left out.
fn ignored_reason(name: &str, v: &Value, task: Task) -> String {
    let dtype = v["dtype"].as_str().unwrap_or("");
    if dtype_is_camera(dtype) {
        format!("camera frames ({dtype}): not imported, exports render them again")
    } else if DERIVED.contains(&name) {
        "LeRobot's frame bookkeeping: written again on export".into()
    } else {
        format!("not part of the {task} layout")
    }
}

fn number(info: &Value, key: &str) -> Result<u64> {
    info[key]
        .as_u64()
        .ok_or_else(|| FormatError::mismatch(key, "missing or not a count"))
}

/// Checks a parsed `meta/info.json` of the dataset at `root`; `dexfly_meta` is whether
/// [`DEXFLY_EPISODES_FILE`] exists beside it.
pub(crate) fn inspect_info(
    root: &Path,
    info: &Value,
    dexfly_meta: bool,
    options: &InspectOptions,
) -> Result<Inspected> {
    match info["codebase_version"].as_str() {
        Some(CODEBASE_VERSION) => {}
        found => {
            return Err(FormatError::UnsupportedVersion {
                path: root.join(INFO_FILE),
                found: found.unwrap_or("(none)").to_owned(),
                supported: CODEBASE_VERSION,
            });
        }
    }
    let features = info["features"]
        .as_object()
        .ok_or_else(|| FormatError::mismatch("features", "missing or not an object"))?;
    let fps = info["fps"]
        .as_f64()
        .filter(|f| f.is_finite() && *f > 0.0)
        .ok_or_else(|| FormatError::mismatch("fps", "missing or not a positive number"))?;
    let episodes = number(info, "total_episodes")?;
    let frames = number(info, "total_frames")?;
    if episodes == 0 || frames == 0 {
        return Err(FormatError::mismatch(
            "total_episodes",
            format!("{episodes} episodes of {frames} frames: nothing to import"),
        ));
    }
    let recorded = match &info["dexfly"]["task"] {
        Value::Null => None,
        v => Some(
            v.as_str()
                .and_then(|s| s.parse::<Task>().ok())
                .ok_or_else(|| FormatError::mismatch(TASK_KEY, format!("unknown task {v}")))?,
        ),
    };
    let (task, imported) =
        check::decide_task(options.task, recorded.map(|t| (t, TASK_KEY)), |task| {
            check_features(features, task)
        })?;
    let ignored = features
        .iter()
        .filter(|(name, _)| !imported.contains(name))
        .map(|(name, v)| format!("{name}: {}", ignored_reason(name, v, task)))
        .collect();
    Ok(Inspected {
        format: Format::LeRobot,
        path: root.to_owned(),
        task,
        episodes: episodes as usize,
        frames,
        fps: Some(fps as f32),
        features: imported,
        ignored,
        dexfly_meta: dexfly_meta && recorded.is_some(),
    })
}

pub(crate) fn inspect(root: &Path, options: &InspectOptions) -> Result<Inspected> {
    let path = root.join(INFO_FILE);
    let bytes = std::fs::read(&path).map_err(|e| FormatError::unreadable(&path, e))?;
    let info: Value =
        serde_json::from_slice(&bytes).map_err(|e| FormatError::unreadable(&path, e))?;
    let dexfly_meta = root.join(DEXFLY_EPISODES_FILE).is_file();
    inspect_info(root, &info, dexfly_meta, options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// An info.json as dexfly-export writes it for `task`, with one camera.
    fn info(task: Task) -> Value {
        let l = Layout::of(task);
        json!({
            "codebase_version": "v3.0",
            "fps": 20,
            "total_episodes": 2,
            "total_frames": 30,
            "features": {
                "observation.state": {"dtype": "float32", "shape": [l.obs_dim()], "names": l.obs_names()},
                "action": {"dtype": "float32", "shape": [l.action_dim()], "names": l.action_names()},
                "observation.images.front": {"dtype": "image", "shape": [32, 32, 3], "names": ["height", "width", "channels"]},
                "timestamp": {"dtype": "float32", "shape": [1], "names": null},
                "frame_index": {"dtype": "int64", "shape": [1], "names": null},
                "episode_index": {"dtype": "int64", "shape": [1], "names": null},
                "index": {"dtype": "int64", "shape": [1], "names": null},
                "task_index": {"dtype": "int64", "shape": [1], "names": null},
                "next.reward": {"dtype": "float32", "shape": [1], "names": null},
                "next.done": {"dtype": "bool", "shape": [1], "names": null},
                "next.success": {"dtype": "bool", "shape": [1], "names": null},
            },
            "dexfly": {"task": task.as_str()},
        })
    }

    fn run(info: &Value, task: Option<Task>) -> Result<Inspected> {
        inspect_info(Path::new("ds"), info, true, &InspectOptions { task })
    }

    fn mismatch(info: &Value, task: Option<Task>) -> (String, String) {
        match run(info, task).unwrap_err() {
            FormatError::Mismatch { feature, message } => (feature, message),
            e => panic!("expected a mismatch, got {e}"),
        }
    }

    #[test]
    fn our_own_info_passes_for_every_task() {
        for task in Task::ALL {
            let i = run(&info(task), None).unwrap();
            assert_eq!(i.task, task);
            assert_eq!((i.episodes, i.frames, i.fps), (2, 30, Some(20.0)));
            assert!(i.dexfly_meta);
            assert_eq!(
                i.features,
                [STATE, ACTION, TIMESTAMP, EPISODE_INDEX, REWARD, SUCCESS]
            );
            assert_eq!(i.ignored.len(), 5, "{:?}", i.ignored);
            let camera = i
                .ignored
                .iter()
                .find(|s| s.starts_with("observation.images.front: "))
                .unwrap();
            assert!(camera.contains("camera frames"), "{camera}");
        }
    }

    #[test]
    fn a_foreign_info_is_matched_by_its_layout() {
        let mut i = info(Task::Pour);
        i.as_object_mut().unwrap().remove("dexfly");
        let r = run(&i, None).unwrap();
        assert_eq!(r.task, Task::Pour);
        assert!(!r.dexfly_meta);
        // Lift and handover share one layout: only a hint tells them apart.
        let mut i = info(Task::Lift);
        i.as_object_mut().unwrap().remove("dexfly");
        assert!(matches!(
            run(&i, None),
            Err(FormatError::AmbiguousTask { .. })
        ));
        assert_eq!(run(&i, Some(Task::Handover)).unwrap().task, Task::Handover);
        // Without names only the dimensions are checked.
        let mut i = info(Task::Grasp);
        i.as_object_mut().unwrap().remove("dexfly");
        i["features"][STATE]["names"] = Value::Null;
        i["features"][ACTION]["names"] = json!({"motors": Layout::of(Task::Grasp).action_names()});
        assert_eq!(run(&i, None).unwrap().task, Task::Grasp);
        // Optional scalars may be missing.
        let f = i["features"].as_object_mut().unwrap();
        f.remove(REWARD);
        f.remove(SUCCESS);
        f.remove(TIMESTAMP);
        assert_eq!(
            run(&i, None).unwrap().features,
            [STATE, ACTION, EPISODE_INDEX]
        );
    }

    #[test]
    fn the_first_mismatch_is_named() {
        let names = Layout::of(Task::Grasp).obs_names();
        let mut i = info(Task::Grasp);
        i.as_object_mut().unwrap().remove("dexfly");
        i["features"][STATE]["shape"] = json!([57]);
        i["features"][ACTION]["shape"] = json!([3]);
        assert_eq!(
            mismatch(&i, None),
            (
                STATE.into(),
                "57 dimensions, the grasp layout has 58".into()
            )
        );

        let mut i = info(Task::Grasp);
        i["features"][STATE]["names"][14] = json!("foo");
        let (feature, message) = mismatch(&i, None);
        assert_eq!(feature, STATE);
        assert_eq!(
            message,
            format!("names[14] is \"foo\", the grasp layout has {:?}", names[14])
        );

        let mut i = info(Task::Lift);
        let f = i["features"].as_object_mut().unwrap();
        let action = f.remove(ACTION).unwrap();
        f.insert("actions".into(), action);
        assert_eq!(mismatch(&i, None).0, ACTION);
        // Without the recorded task, lift and handover both get furthest: lift (first) says so.
        i.as_object_mut().unwrap().remove("dexfly");
        assert_eq!(
            mismatch(&i, None),
            (ACTION.into(), "missing (the lift layout needs it)".into())
        );

        let mut i = info(Task::Grasp);
        i["features"][ACTION]["dtype"] = json!("string");
        assert_eq!(mismatch(&i, None).0, ACTION);
        let mut i = info(Task::Grasp);
        i["features"][EPISODE_INDEX]["dtype"] = json!("float32");
        assert_eq!(mismatch(&i, None).0, EPISODE_INDEX);
        let mut i = info(Task::Grasp);
        i["features"][STATE]["shape"] = json!([58, 2]);
        assert_eq!(mismatch(&i, None).0, STATE);
        // A hint that contradicts the recorded task names the record.
        assert_eq!(mismatch(&info(Task::Grasp), Some(Task::Pour)).0, TASK_KEY);
        let mut i = info(Task::Grasp);
        i["fps"] = json!(0);
        assert_eq!(mismatch(&i, None).0, "fps");
        let mut i = info(Task::Grasp);
        i["total_episodes"] = json!(0);
        assert_eq!(mismatch(&i, None).0, "total_episodes");
    }

    #[test]
    fn other_versions_are_refused() {
        let mut i = info(Task::Grasp);
        i["codebase_version"] = json!("v2.1");
        let e = run(&i, None).unwrap_err();
        assert!(
            matches!(&e, FormatError::UnsupportedVersion { found, .. } if found == "v2.1"),
            "{e}"
        );
        assert_eq!(e.feature(), Some("codebase_version"));
        assert_eq!(
            e.to_string(),
            "ds/meta/info.json: codebase_version \"v2.1\", only LeRobot v3.0 is supported"
        );
    }
}
