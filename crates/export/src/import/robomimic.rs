//! robomimic HDF5 episodes: each `data/demo_N` in demo order, the observation assembled from its
//! `obs/<key>` datasets (the layout's keys, `dexfly_formats::robomimic::obs_keys`), `actions`,
//! optional `rewards`. Demos our export wrote carry their trajectory's metadata as `dexfly_*`
//! attributes (scenario as JSON) and the rates in `data`'s `env_args`.

use std::path::PathBuf;
use std::str::FromStr;

use dexfly_core::{FORMAT_VERSION, Layout, ObjectSource, Scenario, Source, Task, TrajectoryMeta};
use dexfly_formats::Inspected;
use dexfly_formats::robomimic::{
    ACTIONS, DATA, OBS, ObsKey, REWARDS, TRAJECTORY_ID_ATTR, demo_order, obs_keys, str_attr,
};
use hdf5::{Group, H5Type};
use serde_json::Value;

use super::{EpisodeReader, RawEpisode, Recorded};
use crate::{ExportError, Result};

#[derive(Debug)]
pub(crate) struct RobomimicReader {
    path: PathBuf,
    data: Group,
    demos: Vec<String>,
    next: usize,
    task: Task,
    layout: Layout,
    keys: Vec<ObsKey>,
    dexfly_meta: bool,
    /// `env_args.env_kwargs` rates, where our export wrote them.
    control_hz: Option<f32>,
    physics_hz: Option<f32>,
}

fn scalar<T: H5Type>(g: &Group, name: &str) -> hdf5::Result<Option<T>> {
    if g.attr_names()?.iter().any(|n| n == name) {
        Ok(Some(g.attr(name)?.read_scalar::<T>()?))
    } else {
        Ok(None)
    }
}

impl RobomimicReader {
    pub fn open(inspected: &Inspected) -> Result<Self> {
        let path = inspected.path.clone();
        let file = hdf5::File::open(&path)?;
        let data = file.group(DATA)?;
        let names = data.member_names()?;
        let demos = demo_order(names.iter().map(String::as_str));
        let env_args: Option<Value> =
            str_attr(&data, "env_args")?.and_then(|s| serde_json::from_str(&s).ok());
        let rate = |key: &str| {
            env_args
                .as_ref()
                .and_then(|v| v["env_kwargs"][key].as_f64())
                .filter(|h| *h > 0.0)
                .map(|h| h as f32)
        };
        let layout = Layout::of(inspected.task);
        Ok(RobomimicReader {
            control_hz: rate("control_hz"),
            physics_hz: rate("physics_hz"),
            keys: obs_keys(&layout),
            layout,
            task: inspected.task,
            dexfly_meta: inspected.dexfly_meta,
            data,
            demos,
            next: 0,
            path,
        })
    }

    fn bad(&self, demo: &str, cause: impl std::fmt::Display) -> ExportError {
        ExportError::ImportData {
            path: self.path.clone(),
            cause: format!("{DATA}/{demo}: {cause}"),
        }
    }

    /// The trajectory metadata our export wrote on `demo` (all but the generator, which it does
    /// not write; subtasks and config hash from exports that write them, empty before).
    fn recorded(&self, name: &str, demo: &Group, len: usize) -> Result<Recorded> {
        let text = |key: &str| -> Result<String> {
            str_attr(demo, key)?.ok_or_else(|| self.bad(name, format!("no {key} attribute")))
        };
        let number = |key: &str| -> Result<u64> {
            scalar::<u64>(demo, key)?.ok_or_else(|| self.bad(name, format!("no {key} attribute")))
        };
        let scenario: Scenario = serde_json::from_str(&text("dexfly_scenario")?)
            .map_err(|e| self.bad(name, format!("dexfly_scenario: {e}")))?;
        let source = Source::from_str(&text("dexfly_source")?).map_err(|e| self.bad(name, e))?;
        let parent = text("dexfly_parent")?;
        let object_source = match scalar::<u32>(demo, "dexfly_object_version")? {
            None => None,
            Some(version) => Some(ObjectSource {
                upload_id: scalar::<i64>(demo, "dexfly_object_upload_id")?,
                version,
                mesh_sha256: text("dexfly_object_sha256")?,
            }),
        };
        let success = scalar::<bool>(demo, "dexfly_success")?
            .ok_or_else(|| self.bad(name, "no dexfly_success attribute"))?;
        let iteration = u32::try_from(number("dexfly_iteration")?)
            .map_err(|e| self.bad(name, format!("dexfly_iteration: {e}")))?;
        let subtasks = match str_attr(demo, "dexfly_subtasks")? {
            Some(t) => serde_json::from_str(&t)
                .map_err(|e| self.bad(name, format!("dexfly_subtasks: {e}")))?,
            None => Vec::new(),
        };
        let config_hash = str_attr(demo, "dexfly_config_hash")?.unwrap_or_default();
        let meta = TrajectoryMeta {
            format_version: FORMAT_VERSION,
            task: self.task,
            robot: self.task.robot(),
            scenario,
            source,
            iteration,
            config_hash,
            sim_seed: number("dexfly_sim_seed")?,
            success,
            length: u32::try_from(len).map_err(|e| self.bad(name, e))?,
            control_hz: self.control_hz.unwrap_or(super::DEFAULT_CONTROL_HZ),
            physics_hz: self.physics_hz.unwrap_or(super::DEFAULT_PHYSICS_HZ),
            subtasks,
            parent: (!parent.is_empty()).then_some(parent),
            generator: concat!(
                "dexfly-export ",
                env!("CARGO_PKG_VERSION"),
                " import (hdf5)"
            )
            .into(),
            frame_names: Vec::new(),
            scene: Vec::new(),
            object_source,
        };
        Ok(Recorded {
            id: text(TRAJECTORY_ID_ATTR)?,
            file: text("dexfly_file")?,
            meta,
        })
    }

    fn read_demo(&self, name: &str) -> Result<RawEpisode> {
        let demo = self.data.group(name)?;
        let actions = demo.dataset(ACTIONS)?.read_2d::<f32>()?;
        let len = actions.nrows();
        let (od, ad) = (self.layout.obs_dim(), self.layout.action_dim());
        if actions.ncols() != ad {
            return Err(self.bad(name, format!("actions have {} columns", actions.ncols())));
        }
        let mut obs = vec![0.0f32; len * od];
        for key in &self.keys {
            let m = demo
                .dataset(&format!("{OBS}/{}", key.name))?
                .read_2d::<f32>()?;
            if m.dim() != (len, key.cols.len()) {
                return Err(self.bad(name, format!("obs/{} is {:?}", key.name, m.dim())));
            }
            for (i, row) in m.rows().into_iter().enumerate() {
                for (j, &x) in row.iter().enumerate() {
                    obs[i * od + key.cols.start + j] = x;
                }
            }
        }
        let reward = if demo.link_exists(REWARDS) {
            let r = demo.dataset(REWARDS)?.read_raw::<f32>()?;
            if r.len() != len {
                return Err(self.bad(name, format!("{} rewards for {len} steps", r.len())));
            }
            Some(r)
        } else {
            None
        };
        let recorded = match self.dexfly_meta {
            true => Some(self.recorded(name, &demo, len)?),
            false => None,
        };
        Ok(RawEpisode {
            len,
            obs,
            action: actions.iter().copied().collect(),
            t: None,
            reward,
            success: None,
            recorded,
        })
    }
}

impl EpisodeReader for RobomimicReader {
    fn next_episode(&mut self) -> Result<Option<RawEpisode>> {
        let Some(name) = self.demos.get(self.next).cloned() else {
            return Ok(None);
        };
        self.next += 1;
        self.read_demo(&name).map(Some)
    }

    fn skip(&mut self, n: usize) -> Result<()> {
        self.next = (self.next + n).min(self.demos.len());
        Ok(())
    }
}
