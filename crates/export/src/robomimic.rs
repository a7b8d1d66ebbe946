//! robomimic HDF5 (what MimicGen and Isaac Lab Mimic write, what robomimic trains from):
//!
//! - `data` (attrs `total` = frames, `env_args` JSON, dimension names as JSON attrs)
//! - `data/demo_N` (attr `num_samples`, `dexfly_*` scenario attrs): `actions` (T, A), `states`
//!   (T, S: the full observation vector), `rewards` (T), `dones` (T, 1 at the last step),
//!   `obs/<key>` and `next_obs/<key>` (T, d; the last next_obs repeats the last obs)
//! - `mask/train`, `mask/valid`: demo names, a 90/10 split shuffled with a fixed, recorded seed.
//!
//! With cameras, `obs/<camera>_image` (uint8, T × H × W × 3, deflated) and `obs/<camera>_depth`
//! (float32 metres, T × H × W × 1, shuffled and deflated), chunked per frame, in `obs` and
//! `next_obs`. The frames
//! come deflated from the reader threads (`frames.rs`) and are stored with HDF5's direct chunk
//! write; `next_obs` reuses the same compressed frames shifted by one step.
//!
//! Obs keys follow robomimic's robosuite names so stock low-dim configs find them: `object`
//! (every object's 13-float state), and per arm `robot{i}_joint_pos`, `robot{i}_joint_vel`,
//! `robot{i}_gripper_qpos` / `_qvel` (the hand joints), `robot{i}_eef_pos`, `robot{i}_eef_quat`.

use std::path::Path;
use std::str::FromStr;

use dexfly_core::Layout;
use hdf5::types::{VarLenAscii, VarLenUnicode};
use hdf5::{File, Group, H5Type, Location};
use ndarray::ArrayView2;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use serde_json::json;

use crate::direct_chunk;
use crate::frames::DEFLATE_LEVEL;
use crate::source::Episode;
use crate::{ExportError, Result, Sink};

/// Seed of the train/valid shuffle (recorded as `mask` attr `split_seed`).
pub const SPLIT_SEED: u64 = 0;
/// Share of demos in `mask/valid`.
pub const VALID_FRACTION: f64 = 0.1;
/// robomimic's `EnvType.GYM_TYPE`, which Isaac Lab Mimic also writes for non-robosuite envs.
const ENV_TYPE_GYM: u32 = 2;

// The obs keys are the import's too: one list, `dexfly_formats::robomimic::obs_keys`.
use dexfly_formats::robomimic::{ACTIONS, DATA, ENV_NAME_PREFIX, OBS, REWARDS, TRAJECTORY_ID_ATTR};
pub(crate) use dexfly_formats::robomimic::{ObsKey, obs_keys};

#[derive(Debug)]
pub(crate) struct RobomimicWriter {
    file: File,
    data: Group,
    layout: Layout,
    keys: Vec<ObsKey>,
    demos: Vec<String>,
    total: u64,
}

fn str_attr(loc: &Location, name: &str, value: &str) -> Result<()> {
    let v = VarLenUnicode::from_str(value).map_err(|e| hdf5::Error::from(e.to_string()))?;
    loc.new_attr::<VarLenUnicode>()
        .create(name)?
        .write_scalar(&v)?;
    Ok(())
}

fn scalar_attr<T: H5Type>(loc: &Location, name: &str, value: T) -> Result<()> {
    loc.new_attr::<T>().create(name)?.write_scalar(&value)?;
    Ok(())
}

/// An `n × h × w × c` dataset of `T`, one chunk per frame, deflate level [`DEFLATE_LEVEL`] after
/// HDF5's byte shuffle when `shuffled` (images are most of an export's bytes; h5py and robomimic
/// read both filters transparently), whose chunk `t` is `chunks[t]`: frames compressed on the
/// reader threads for exactly this pipeline ([`crate::DeflatedFrame`]), written as they are.
fn compressed_frames<'a, T: H5Type>(
    group: &Group,
    name: &str,
    shape: [usize; 4],
    shuffled: bool,
    chunks: impl ExactSizeIterator<Item = &'a [u8]>,
) -> Result<()> {
    let [n, h, w, c] = shape;
    debug_assert_eq!(chunks.len(), n);
    let mut builder = group.new_dataset::<T>();
    builder = builder.chunk((1, h, w, c));
    if shuffled {
        builder = builder.shuffle();
    }
    let dataset = builder.deflate(DEFLATE_LEVEL).shape(shape).create(name)?;
    for (t, chunk) in chunks.enumerate() {
        direct_chunk::write_chunk(&dataset, &[t as u64, 0, 0, 0], chunk)?;
    }
    Ok(())
}

/// Frame indices of `next_obs`: `next[t] = frames[t + 1]`, the last repeated (the episode ends
/// without a further observation). Each deflated frame is written twice, compressed once.
fn next_frames(n: usize) -> impl ExactSizeIterator<Item = usize> {
    (0..n).map(move |t| (t + 1).min(n.saturating_sub(1)))
}

fn matrix(group: &Group, name: &str, rows: usize, cols: usize, values: &[f32]) -> Result<()> {
    let view = ArrayView2::from_shape((rows, cols), values)
        .map_err(|e| hdf5::Error::from(e.to_string()))?;
    group.new_dataset_builder().with_data(view).create(name)?;
    Ok(())
}

impl RobomimicWriter {
    pub fn new(path: &Path, first: &Episode) -> Result<Self> {
        let file = File::create(path)?;
        let data = file.create_group(DATA)?;
        let layout = Layout::of(first.meta.task);
        let keys = obs_keys(&layout);
        let mut env_args = json!({
            "env_name": format!("{ENV_NAME_PREFIX}{}", first.meta.task.as_str()),
            "type": ENV_TYPE_GYM,
            "env_kwargs": {
                "task": first.meta.task.as_str(),
                "robot": first.meta.task.robot().as_str(),
                "control_hz": first.meta.control_hz,
                "physics_hz": first.meta.physics_hz,
            },
        });
        if !first.cameras.is_empty() {
            // robosuite's names for the cameras an image dataset was rendered from.
            let kw = &mut env_args["env_kwargs"];
            kw["camera_names"] = json!(first.cameras.iter().map(|c| &c.name).collect::<Vec<_>>());
            kw["camera_heights"] =
                json!(first.cameras.iter().map(|c| c.height).collect::<Vec<_>>());
            kw["camera_widths"] = json!(first.cameras.iter().map(|c| c.width).collect::<Vec<_>>());
            kw["camera_depths"] = json!(true);
        }
        str_attr(&data, "env_args", &env_args.to_string())?;
        let names = layout.obs_names();
        let obs_names: serde_json::Map<String, serde_json::Value> = keys
            .iter()
            .map(|k| (k.name.clone(), json!(names[k.cols.clone()])))
            .collect();
        str_attr(&data, "state_names", &json!(names).to_string())?;
        str_attr(
            &data,
            "action_names",
            &json!(layout.action_names()).to_string(),
        )?;
        str_attr(
            &data,
            "obs_names",
            &serde_json::Value::Object(obs_names).to_string(),
        )?;
        str_attr(
            &data,
            "dexfly_generator",
            concat!("dexfly-export ", env!("CARGO_PKG_VERSION")),
        )?;
        Ok(RobomimicWriter {
            file,
            data,
            layout,
            keys,
            demos: Vec::new(),
            total: 0,
        })
    }

    fn write_split(&self) -> Result<()> {
        let mut names = self.demos.clone();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(SPLIT_SEED);
        names.shuffle(&mut rng);
        let n = names.len();
        let n_valid = if n < 2 {
            0
        } else {
            ((n as f64 * VALID_FRACTION).round() as usize).clamp(1, n - 1)
        };
        let (valid, train) = names.split_at(n_valid);
        // robomimic sorts nothing here; keep each list in demo order for readability.
        let sorted = |v: &[String]| {
            let mut v = v.to_vec();
            v.sort_by_key(|s| demo_number(s));
            v
        };
        let mask = self.file.create_group("mask")?;
        scalar_attr(&mask, "split_seed", SPLIT_SEED)?;
        for (name, list) in [("train", sorted(train)), ("valid", sorted(valid))] {
            let values = list
                .iter()
                .map(|s| VarLenAscii::from_ascii(s.as_str()))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| hdf5::Error::from(e.to_string()))?;
            mask.new_dataset_builder()
                .with_data(values.as_slice())
                .create(name)?;
        }
        Ok(())
    }
}

fn demo_number(name: &str) -> usize {
    name.trim_start_matches("demo_")
        .parse()
        .unwrap_or(usize::MAX)
}

impl Sink for RobomimicWriter {
    fn push(&mut self, ep: &Episode) -> Result<()> {
        let name = format!("demo_{}", self.demos.len());
        let demo = self.data.create_group(&name)?;
        let n = ep.len;
        scalar_attr(&demo, "num_samples", n as i64)?;
        let m = &ep.meta;
        str_attr(&demo, TRAJECTORY_ID_ATTR, &ep.id)?;
        str_attr(&demo, "dexfly_file", &ep.file)?;
        str_attr(&demo, "dexfly_object_id", m.scenario.object_id.as_str())?;
        // An uploaded object: which preparation of which file (absent for built-in objects).
        if let Some(s) = &m.object_source {
            scalar_attr(&demo, "dexfly_object_version", s.version)?;
            str_attr(&demo, "dexfly_object_sha256", &s.mesh_sha256)?;
            if let Some(u) = s.upload_id {
                scalar_attr(&demo, "dexfly_object_upload_id", u)?;
            }
        }
        scalar_attr(&demo, "dexfly_env_id", m.scenario.env_id.0)?;
        scalar_attr(&demo, "dexfly_pose_id", m.scenario.pose_id.0)?;
        scalar_attr(&demo, "dexfly_sim_seed", m.sim_seed)?;
        scalar_attr(&demo, "dexfly_success", m.success)?;
        scalar_attr(&demo, "dexfly_iteration", m.iteration)?;
        str_attr(&demo, "dexfly_source", m.source.as_str())?;
        str_attr(&demo, "dexfly_parent", m.parent.as_deref().unwrap_or(""))?;
        str_attr(
            &demo,
            "dexfly_scenario",
            &serde_json::to_string(&m.scenario)?,
        )?;
        // The rest an import restores: the subtask boundaries (A_EP segments a seed by them) and
        // the generator's config hash.
        str_attr(
            &demo,
            "dexfly_subtasks",
            &serde_json::to_string(&m.subtasks)?,
        )?;
        str_attr(&demo, "dexfly_config_hash", &m.config_hash)?;

        matrix(&demo, ACTIONS, n, ep.action_dim, &ep.action)?;
        matrix(&demo, "states", n, ep.obs_dim, &ep.obs)?;
        demo.new_dataset_builder()
            .with_data(ep.reward.as_slice())
            .create(REWARDS)?;
        let dones: Vec<i64> = (0..n).map(|i| i64::from(i + 1 == n)).collect();
        demo.new_dataset_builder()
            .with_data(dones.as_slice())
            .create("dones")?;

        let obs = demo.create_group(OBS)?;
        let next_obs = demo.create_group("next_obs")?;
        for key in &self.keys {
            let d = key.cols.len();
            let mut cols = Vec::with_capacity(n * d);
            for i in 0..n {
                cols.extend_from_slice(&ep.obs_row(i)[key.cols.clone()]);
            }
            matrix(&obs, &key.name, n, d, &cols)?;
            // next_obs[t] = obs[t + 1]; the episode ends without a further observation, so the
            // last row repeats the final one.
            let mut next = cols[d.min(cols.len())..].to_vec();
            next.extend_from_slice(&cols[cols.len().saturating_sub(d)..]);
            matrix(&next_obs, &key.name, n, d, &next)?;
        }
        // Camera images as robomimic's image modality expects them: uint8 N × H × W × 3 under
        // `<camera>_image`, depth (metres) N × H × W × 1 under `<camera>_depth`.
        for cam in &ep.cameras {
            let (h, w) = (cam.height as usize, cam.width as usize);
            let frames = &cam.deflated;
            if frames.len() != n {
                return Err(ExportError::Hdf5(hdf5::Error::from(format!(
                    "camera `{}`: {} deflated frames for {n} steps",
                    cam.name,
                    frames.len()
                ))));
            }
            let rgb = |t: usize| frames[t].rgb.as_slice();
            let depth = |t: usize| frames[t].depth.as_slice();
            let image = format!("{}_image", cam.name);
            let depth_key = format!("{}_depth", cam.name);
            let (image_shape, depth_shape) = ([n, h, w, 3], [n, h, w, 1]);
            compressed_frames::<u8>(&obs, &image, image_shape, false, (0..n).map(rgb))?;
            let next = next_frames(n).map(rgb);
            compressed_frames::<u8>(&next_obs, &image, image_shape, false, next)?;
            compressed_frames::<f32>(&obs, &depth_key, depth_shape, true, (0..n).map(depth))?;
            let next = next_frames(n).map(depth);
            compressed_frames::<f32>(&next_obs, &depth_key, depth_shape, true, next)?;
        }
        self.total += n as u64;
        self.demos.push(name);
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<()> {
        scalar_attr(&self.data, "total", self.total)?;
        self.write_split()?;
        debug_assert_eq!(
            self.layout.obs_dim(),
            self.keys.iter().map(|k| k.cols.len()).sum::<usize>()
        );
        self.file.flush()?;
        self.file
            .close()
            .map_err(|e| ExportError::Hdf5(hdf5::Error::from(e.to_string())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dexfly_core::Task;

    #[test]
    fn obs_keys_cover_the_observation_exactly_once() {
        for task in Task::ALL {
            let layout = Layout::of(task);
            let mut covered = vec![0; layout.obs_dim()];
            for k in obs_keys(&layout) {
                covered[k.cols].iter_mut().for_each(|c| *c += 1);
            }
            assert!(covered.iter().all(|&c| c == 1), "{task}");
            let names = layout.obs_names();
            let keys = obs_keys(&layout);
            let eef = keys.iter().find(|k| k.name == "robot0_eef_quat").unwrap();
            assert_eq!(names[eef.cols.start], "right.ee.qx");
            let hand = keys
                .iter()
                .find(|k| k.name == "robot0_gripper_qvel")
                .unwrap();
            assert_eq!(names[hand.cols.start], "right.thumb_yaw.vel");
        }
    }
}
