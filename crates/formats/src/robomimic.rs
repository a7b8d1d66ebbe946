//! robomimic HDF5 headers: the `data` group's attributes (`env_args`, and the dimension-name
//! attributes dexfly-export writes: `action_names`, `obs_names`), then every `data/demo_N` in
//! demo order: `actions` and each `obs/<key>` of the layout (shape and dtype only, no data),
//! optional `rewards`, the `num_samples` attribute. Checked in that order, so the first mismatch
//! is always the same one.
//!
//! The observation is assembled from `obs/<key>` (robosuite's names, as dexfly-export writes
//! them: [`obs_keys`]); `states` (a simulator state in other tools' files, the flat observation
//! again in ours), `next_obs`, `dones` and `mask` are left out: exports write them again.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::Path;
use std::str::FromStr;

use dexfly_core::layout::{ARM_JOINTS, HAND_JOINTS, OBJECT_STATE};
use dexfly_core::{Layout, Task};
use hdf5::types::{TypeDescriptor, VarLenAscii, VarLenUnicode};
use serde_json::Value;

use crate::check::{self, Checks, Miss};
use crate::{Format, FormatError, InspectOptions, Inspected, Result};

pub const DATA: &str = "data";
pub const ACTIONS: &str = "actions";
pub const REWARDS: &str = "rewards";
pub const OBS: &str = "obs";
/// The `env_args` environment name of dexfly-export's files: `DexFlyWheel-<task>`.
pub const ENV_NAME_PREFIX: &str = "DexFlyWheel-";
/// A demo attribute only dexfly-export writes: its metadata are in the file.
pub const TRAJECTORY_ID_ATTR: &str = "dexfly_trajectory_id";

/// One obs key: its name and where its columns sit in the flat observation vector.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObsKey {
    pub name: String,
    pub cols: Range<usize>,
}

/// The obs keys of a layout in observation order: `object` (every object's 13 floats), then per
/// arm `robot{i}_joint_pos`, `_gripper_qpos`, `_joint_vel`, `_gripper_qvel`, `_eef_pos`,
/// `_eef_quat`.
pub fn obs_keys(layout: &Layout) -> Vec<ObsKey> {
    let mut keys = vec![ObsKey {
        name: "object".into(),
        cols: 0..layout.num_objects * OBJECT_STATE,
    }];
    for (i, a) in layout.arms.iter().enumerate() {
        let p = a.proprio_offset;
        let n = ARM_JOINTS + HAND_JOINTS;
        for (suffix, start, len) in [
            ("joint_pos", 0, ARM_JOINTS),
            ("gripper_qpos", ARM_JOINTS, HAND_JOINTS),
            ("joint_vel", n, ARM_JOINTS),
            ("gripper_qvel", n + ARM_JOINTS, HAND_JOINTS),
            ("eef_pos", 2 * n, 3),
            ("eef_quat", 2 * n + 3, 4),
        ] {
            keys.push(ObsKey {
                name: format!("robot{i}_{suffix}"),
                cols: p + start..p + start + len,
            });
        }
    }
    keys
}

/// The number of a `demo_N` group name.
pub fn demo_number(name: &str) -> Option<u64> {
    let digits = name.strip_prefix("demo_")?;
    (!digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()))
        .then(|| digits.parse().ok())
        .flatten()
}

/// The `demo_N` names among `names`, in demo order (by N).
pub fn demo_order<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut demos: Vec<(u64, &str)> = names
        .into_iter()
        .filter_map(|n| demo_number(n).map(|k| (k, n)))
        .collect();
    demos.sort();
    demos.into_iter().map(|(_, n)| n.to_owned()).collect()
}

/// A string attribute of `loc` (variable- or fixed-length, ASCII or UTF-8), `None` if absent.
pub fn str_attr(loc: &hdf5::Location, name: &str) -> hdf5::Result<Option<String>> {
    if !loc.attr_names()?.iter().any(|n| n == name) {
        return Ok(None);
    }
    let attr = loc.attr(name)?;
    let s = match attr.dtype()?.to_descriptor()? {
        TypeDescriptor::VarLenUnicode => attr.read_scalar::<VarLenUnicode>()?.as_str().to_owned(),
        TypeDescriptor::VarLenAscii => attr.read_scalar::<VarLenAscii>()?.as_str().to_owned(),
        TypeDescriptor::FixedAscii(_) | TypeDescriptor::FixedUnicode(_) => {
            let s = attr.read_scalar::<hdf5::types::FixedUnicode<4096>>()?;
            s.as_str().to_owned()
        }
        other => {
            return Err(hdf5::Error::from(format!(
                "{name} is {other}, not a string"
            )));
        }
    };
    Ok(Some(s))
}

/// What a dataset's values are, as far as the checks care.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Kind {
    Float,
    Int,
    Other(String),
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Ds {
    pub shape: Vec<usize>,
    pub kind: Kind,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Demo {
    pub name: String,
    pub num_samples: Option<i64>,
    /// By path inside the demo: `actions`, `obs/object`, `next_obs/object`, …
    pub datasets: BTreeMap<String, Ds>,
    /// Members that are neither datasets nor the `obs`/`next_obs` groups' datasets.
    pub other: Vec<String>,
    pub dexfly: bool,
}

/// Everything the checks read from a file, gathered first so that they stay pure.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Header {
    pub env_args: Option<String>,
    pub action_names: Option<String>,
    pub obs_names: Option<String>,
    pub total: Option<u64>,
    /// In demo order.
    pub demos: Vec<Demo>,
    /// Members of `data` that are not demos, and of the file beside `data` (`mask`).
    pub other: Vec<String>,
}

fn kind(ds: &hdf5::Dataset) -> hdf5::Result<Kind> {
    Ok(match ds.dtype()?.to_descriptor()? {
        TypeDescriptor::Float(_) => Kind::Float,
        TypeDescriptor::Integer(_) | TypeDescriptor::Unsigned(_) => Kind::Int,
        other => Kind::Other(other.to_string()),
    })
}

fn read_demo(data: &hdf5::Group, name: &str) -> hdf5::Result<Demo> {
    let g = data.group(name)?;
    let mut demo = Demo {
        name: name.to_owned(),
        dexfly: g.attr_names()?.iter().any(|n| n == TRAJECTORY_ID_ATTR),
        ..Demo::default()
    };
    if g.attr_names()?.iter().any(|n| n == "num_samples") {
        demo.num_samples = Some(g.attr("num_samples")?.read_scalar::<i64>()?);
    }
    for member in g.member_names()? {
        match g.loc_type_by_name(&member)? {
            hdf5::LocationType::Dataset => {
                let ds = g.dataset(&member)?;
                demo.datasets.insert(
                    member,
                    Ds {
                        shape: ds.shape(),
                        kind: kind(&ds)?,
                    },
                );
            }
            hdf5::LocationType::Group if member == OBS || member == "next_obs" => {
                let sub = g.group(&member)?;
                for key in sub.member_names()? {
                    match sub.dataset(&key) {
                        Ok(ds) => {
                            let d = Ds {
                                shape: ds.shape(),
                                kind: kind(&ds)?,
                            };
                            demo.datasets.insert(format!("{member}/{key}"), d);
                        }
                        Err(_) => demo.other.push(format!("{member}/{key}")),
                    }
                }
            }
            _ => demo.other.push(member),
        }
    }
    Ok(demo)
}

pub(crate) fn read_header(file: &hdf5::File) -> hdf5::Result<Header> {
    let mut h = Header::default();
    for member in file.member_names()? {
        if member != DATA {
            h.other.push(member);
        }
    }
    let Ok(data) = file.group(DATA) else {
        return Ok(h);
    };
    h.env_args = str_attr(&data, "env_args")?;
    h.action_names = str_attr(&data, "action_names")?;
    h.obs_names = str_attr(&data, "obs_names")?;
    if data.attr_names()?.iter().any(|n| n == "total") {
        h.total = Some(data.attr("total")?.read_scalar::<u64>()?);
    }
    let members = data.member_names()?;
    let demos = demo_order(members.iter().map(String::as_str));
    h.other.extend(
        members
            .iter()
            .filter(|m| demo_number(m).is_none())
            .map(|m| format!("{DATA}/{m}")),
    );
    for name in demos {
        h.demos.push(read_demo(&data, &name)?);
    }
    Ok(h)
}

/// `(T, d)` float rows: the row count.
fn matrix(ds: Option<&Ds>, cols: usize, rows: Option<usize>, task: Task) -> Result<usize, String> {
    let ds = ds.ok_or_else(|| format!("missing (the {task} layout needs it)"))?;
    match &ds.kind {
        Kind::Float => {}
        Kind::Int => return Err("integers, expected floats".into()),
        Kind::Other(t) => return Err(format!("dtype {t}, expected floats")),
    }
    let [n, d] = ds.shape[..] else {
        return Err(format!("shape {:?}, expected (T, {cols})", ds.shape));
    };
    check::dims(d, cols, task, "columns")?;
    match rows {
        Some(t) if t != n => Err(format!("{n} rows, the demo's actions have {t}")),
        _ if n == 0 => Err("no rows".into()),
        _ => Ok(n),
    }
}

/// A demo's length: its actions' rows (0 where they are missing).
fn rows(demo: &Demo) -> usize {
    demo.datasets
        .get(ACTIONS)
        .and_then(|a| a.shape.first().copied())
        .unwrap_or(0)
}

fn json_names(raw: &str) -> Option<Vec<String>> {
    serde_json::from_str(raw).ok()
}

fn json_name_map(raw: &str) -> Option<BTreeMap<String, Vec<String>>> {
    serde_json::from_str(raw).ok()
}

/// The header against `task`'s layout; the imported features.
fn check_header(h: &Header, task: Task) -> Result<Vec<String>, Miss> {
    let layout = Layout::of(task);
    let keys = obs_keys(&layout);
    let mut c = Checks::default();
    if let Some(raw) = &h.action_names {
        let f = "data/action_names";
        let found = c.outcome(
            f,
            json_names(raw).ok_or("not a JSON list of strings".into()),
        )?;
        c.outcome(f, check::names(&found, &layout.action_names(), task))?;
    }
    if let Some(raw) = &h.obs_names {
        let map = c.outcome(
            "data/obs_names",
            json_name_map(raw).ok_or("not a JSON object of name lists".into()),
        )?;
        let obs = layout.obs_names();
        for k in &keys {
            let f = format!("data/obs_names[{}]", k.name);
            let found = c.outcome(&f, map.get(&k.name).ok_or("missing".to_owned()))?;
            c.outcome(&f, check::names(found, &obs[k.cols.clone()], task))?;
        }
        if let Some(extra) = map.keys().find(|m| !keys.iter().any(|k| &k.name == *m)) {
            let f = format!("data/obs_names[{extra}]");
            c.check(false, || f, || format!("not part of the {task} layout"))?;
        }
    }
    c.check(
        !h.demos.is_empty(),
        || DATA.into(),
        || "no demo_N groups".into(),
    )?;
    let mut rewards = false;
    for demo in &h.demos {
        let p = format!("{DATA}/{}", demo.name);
        let f = format!("{p}/{ACTIONS}");
        let t = c.outcome(
            &f,
            matrix(demo.datasets.get(ACTIONS), layout.action_dim(), None, task),
        )?;
        if let Some(n) = demo.num_samples {
            c.check(
                n == t as i64,
                || format!("{p}/num_samples"),
                || format!("{n}, the demo's actions have {t} rows"),
            )?;
        }
        for k in &keys {
            let f = format!("{p}/{OBS}/{}", k.name);
            let ds = demo.datasets.get(&format!("{OBS}/{}", k.name));
            c.outcome(&f, matrix(ds, k.cols.len(), Some(t), task))?;
        }
        if let Some(r) = demo.datasets.get(REWARDS) {
            let ok = r.kind == Kind::Float && (r.shape == [t] || r.shape == [t, 1]);
            c.check(
                ok,
                || format!("{p}/{REWARDS}"),
                || format!("shape {:?} of {:?}, expected {t} floats", r.shape, r.kind),
            )?;
            rewards = true;
        }
    }
    if let Some(total) = h.total {
        let frames: usize = h.demos.iter().map(rows).sum();
        c.check(
            total == frames as u64,
            || "data/total".into(),
            || format!("{total}, the demos have {frames} rows"),
        )?;
    }
    let mut features = vec![ACTIONS.to_owned()];
    features.extend(keys.iter().map(|k| format!("{OBS}/{}", k.name)));
    if rewards {
        features.push(REWARDS.to_owned());
    }
    Ok(features)
}

/// Why a member of the file is left out (`path` inside a demo, or at the file's top).
fn ignored_reason(path: &str, ds: Option<&Ds>, task: Task) -> String {
    let camera = path.ends_with("_image")
        || path.ends_with("_depth")
        || ds.is_some_and(|d| d.shape.len() >= 3);
    match path {
        "states" => "the flat observation again (or another tool's simulator state): the observation is assembled from obs/*".into(),
        "dones" => "1 at each demo's last step: written again on export".into(),
        "next_obs" => "obs shifted by one step: written again on export".into(),
        "mask" => "the train/valid split: drawn again on export".into(),
        _ if camera => "camera frames: not imported, exports render them again".into(),
        _ => format!("not part of the {task} layout"),
    }
}

/// The task dexfly-export recorded in `env_args` (`env_kwargs.task` of a `DexFlyWheel-*` env).
fn recorded_task(env_args: Option<&str>) -> Result<(Option<Task>, Option<f32>)> {
    let Some(raw) = env_args else {
        return Ok((None, None));
    };
    let v: Value = serde_json::from_str(raw)
        .map_err(|e| FormatError::mismatch("data/env_args", format!("not JSON: {e}")))?;
    let ours = v["env_name"]
        .as_str()
        .is_some_and(|n| n.starts_with(ENV_NAME_PREFIX));
    if !ours {
        return Ok((None, None));
    }
    let kw = &v["env_kwargs"];
    let task = kw["task"]
        .as_str()
        .and_then(|s| Task::from_str(s).ok())
        .ok_or_else(|| {
            FormatError::mismatch("data/env_args", format!("unknown task {}", kw["task"]))
        })?;
    let hz = kw["control_hz"].as_f64().filter(|h| *h > 0.0);
    Ok((Some(task), hz.map(|h| h as f32)))
}

pub(crate) fn inspect_header(
    path: &Path,
    h: &Header,
    options: &InspectOptions,
) -> Result<Inspected> {
    let (recorded, fps) = recorded_task(h.env_args.as_deref())?;
    let (task, features) = check::decide_task(
        options.task,
        recorded.map(|t| (t, "data/env_args")),
        |task| check_header(h, task),
    )?;
    let imported: BTreeSet<&str> = features.iter().map(String::as_str).collect();
    let mut ignored: BTreeMap<String, String> = BTreeMap::new();
    for demo in &h.demos {
        for (name, ds) in &demo.datasets {
            if imported.contains(name.as_str()) {
                continue;
            }
            let key = if name.starts_with("next_obs/") {
                "next_obs"
            } else {
                name
            };
            let reason = ignored_reason(key, Some(ds), task);
            ignored.entry(key.to_owned()).or_insert(reason);
        }
        for name in &demo.other {
            let reason = ignored_reason(name, None, task);
            ignored.entry(name.clone()).or_insert(reason);
        }
    }
    for name in &h.other {
        let reason = ignored_reason(name, None, task);
        ignored.entry(name.clone()).or_insert(reason);
    }
    let frames = h.demos.iter().map(|d| rows(d) as u64).sum();
    Ok(Inspected {
        format: Format::Hdf5,
        path: path.to_owned(),
        task,
        episodes: h.demos.len(),
        frames,
        fps,
        features,
        ignored: ignored
            .into_iter()
            .map(|(k, why)| format!("{k}: {why}"))
            .collect(),
        dexfly_meta: recorded.is_some() && h.demos.iter().all(|d| d.dexfly),
    })
}

pub(crate) fn inspect(path: &Path, options: &InspectOptions) -> Result<Inspected> {
    let file = hdf5::File::open(path).map_err(|e| FormatError::unreadable(path, e))?;
    let header = read_header(&file).map_err(|e| FormatError::unreadable(path, e))?;
    inspect_header(path, &header, options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn ds(shape: &[usize]) -> Ds {
        Ds {
            shape: shape.to_vec(),
            kind: Kind::Float,
        }
    }

    /// A header as dexfly-export writes it for `task`, demos of the given lengths.
    fn header(task: Task, lengths: &[usize]) -> Header {
        let layout = Layout::of(task);
        let keys = obs_keys(&layout);
        let names = layout.obs_names();
        let obs_names: BTreeMap<String, Vec<String>> = keys
            .iter()
            .map(|k| (k.name.clone(), names[k.cols.clone()].to_vec()))
            .collect();
        let demos = lengths
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let mut datasets = BTreeMap::from([
                    (ACTIONS.to_owned(), ds(&[t, layout.action_dim()])),
                    ("states".to_owned(), ds(&[t, layout.obs_dim()])),
                    (REWARDS.to_owned(), ds(&[t])),
                    (
                        "dones".to_owned(),
                        Ds {
                            shape: vec![t],
                            kind: Kind::Int,
                        },
                    ),
                    ("obs/front_image".to_owned(), ds(&[t, 8, 8, 3])),
                ]);
                for k in &keys {
                    for g in ["obs", "next_obs"] {
                        datasets.insert(format!("{g}/{}", k.name), ds(&[t, k.cols.len()]));
                    }
                }
                Demo {
                    name: format!("demo_{i}"),
                    num_samples: Some(t as i64),
                    datasets,
                    other: Vec::new(),
                    dexfly: true,
                }
            })
            .collect();
        Header {
            env_args: Some(
                json!({"env_name": format!("DexFlyWheel-{task}"), "type": 2,
                       "env_kwargs": {"task": task.as_str(), "control_hz": 20.0}})
                .to_string(),
            ),
            action_names: Some(json!(layout.action_names()).to_string()),
            obs_names: Some(json!(obs_names).to_string()),
            total: Some(lengths.iter().sum::<usize>() as u64),
            demos,
            other: vec!["mask".into()],
        }
    }

    fn run(h: &Header, task: Option<Task>) -> Result<Inspected> {
        inspect_header(Path::new("d.hdf5"), h, &InspectOptions { task })
    }

    fn mismatch(h: &Header, task: Option<Task>) -> (String, String) {
        match run(h, task).unwrap_err() {
            FormatError::Mismatch { feature, message } => (feature, message),
            e => panic!("expected a mismatch, got {e}"),
        }
    }

    /// Without dexfly-export's attributes: what another tool would write.
    fn foreign(mut h: Header) -> Header {
        h.env_args = Some(json!({"env_name": "Lift", "type": 1, "env_kwargs": {}}).to_string());
        h.action_names = None;
        h.obs_names = None;
        for d in &mut h.demos {
            d.dexfly = false;
        }
        h
    }

    #[test]
    fn our_own_header_passes_for_every_task() {
        for task in Task::ALL {
            let i = run(&header(task, &[3, 5]), None).unwrap();
            assert_eq!((i.task, i.episodes, i.frames), (task, 2, 8));
            assert_eq!(i.fps, Some(20.0));
            assert!(i.dexfly_meta);
            assert_eq!(i.features.len(), 1 + obs_keys(&Layout::of(task)).len() + 1);
            let ignored: Vec<&str> = i
                .ignored
                .iter()
                .map(|s| s.split(':').next().unwrap())
                .collect();
            assert_eq!(
                ignored,
                ["dones", "mask", "next_obs", "obs/front_image", "states"]
            );
            assert!(i.ignored[3].contains("camera frames"), "{}", i.ignored[3]);
        }
    }

    #[test]
    fn a_foreign_header_is_matched_by_its_layout() {
        let h = foreign(header(Task::Pour, &[4]));
        let i = run(&h, None).unwrap();
        assert_eq!((i.task, i.fps, i.dexfly_meta), (Task::Pour, None, false));
        let h = foreign(header(Task::Handover, &[4]));
        assert!(matches!(
            run(&h, None),
            Err(FormatError::AmbiguousTask { .. })
        ));
        assert_eq!(run(&h, Some(Task::Handover)).unwrap().task, Task::Handover);
    }

    #[test]
    fn the_first_mismatch_is_named() {
        let mut h = foreign(header(Task::Grasp, &[4, 4]));
        h.demos[1]
            .datasets
            .insert("obs/robot0_joint_pos".into(), ds(&[4, 6]));
        h.demos[0]
            .datasets
            .insert("obs/robot0_eef_pos".into(), ds(&[3, 3]));
        assert_eq!(
            mismatch(&h, None),
            (
                "data/demo_0/obs/robot0_eef_pos".into(),
                "3 rows, the demo's actions have 4".into()
            )
        );
        h.demos[0]
            .datasets
            .insert("obs/robot0_eef_pos".into(), ds(&[4, 3]));
        assert_eq!(
            mismatch(&h, None),
            (
                "data/demo_1/obs/robot0_joint_pos".into(),
                "6 columns, the grasp layout has 7".into()
            )
        );

        let mut h = header(Task::Lift, &[4]);
        h.demos[0].datasets.remove(ACTIONS);
        assert_eq!(
            mismatch(&h, None),
            (
                "data/demo_0/actions".into(),
                "missing (the lift layout needs it)".into()
            )
        );

        let mut h = header(Task::Grasp, &[4]);
        let mut names = Layout::of(Task::Grasp).action_names();
        names[2] = "z".into();
        h.action_names = Some(json!(names).to_string());
        let (feature, message) = mismatch(&h, None);
        assert_eq!(feature, "data/action_names");
        assert!(message.starts_with("names[2] is \"z\""), "{message}");

        let mut h = header(Task::Grasp, &[4]);
        let mut map: BTreeMap<String, Vec<String>> =
            serde_json::from_str(h.obs_names.as_deref().unwrap()).unwrap();
        map.insert("robot1_joint_pos".into(), vec![]);
        h.obs_names = Some(json!(map).to_string());
        assert_eq!(mismatch(&h, None).0, "data/obs_names[robot1_joint_pos]");

        let mut h = header(Task::Grasp, &[4]);
        h.demos[0].num_samples = Some(5);
        assert_eq!(mismatch(&h, None).0, "data/demo_0/num_samples");
        let mut h = header(Task::Grasp, &[4]);
        h.demos[0].datasets.insert(REWARDS.into(), ds(&[3]));
        assert_eq!(mismatch(&h, None).0, "data/demo_0/rewards");
        let mut h = header(Task::Grasp, &[4]);
        h.demos.clear();
        h.total = None;
        assert_eq!(mismatch(&h, None).0, DATA);
        let mut h = header(Task::Grasp, &[4]);
        h.demos[0].datasets.get_mut(ACTIONS).unwrap().kind = Kind::Int;
        assert_eq!(mismatch(&h, None).0, "data/demo_0/actions");
        // A hint against the recorded task names env_args.
        assert_eq!(
            mismatch(&header(Task::Grasp, &[2]), Some(Task::Lift)).0,
            "data/env_args"
        );
    }

    #[test]
    fn demos_are_ordered_by_number() {
        let names = ["demo_10", "demo_2", "mask", "demo_x", "demo_0", "demo_"];
        assert_eq!(demo_order(names), ["demo_0", "demo_2", "demo_10"]);
        assert_eq!(demo_number("demo_007"), Some(7));
    }
}
