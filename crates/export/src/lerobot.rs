//! LeRobot dataset format v3.0 (what `lerobot.datasets.LeRobotDataset` loads from a local root):
//!
//! - `data/chunk-CCC/file-FFF.parquet`: one row per frame, whole episodes per file, a new file
//!   once one reaches `data_files_size_in_mb`, a new chunk every `chunks_size` files.
//! - `meta/info.json`: version, fps, features (dtype, shape, dimension names), totals, paths.
//! - `meta/stats.json`: min / max / mean / std / count per feature over the whole dataset.
//! - `meta/tasks.parquet`: `task_index` with the task string as the pandas index named `task`
//!   (LeRobot reads it with `pd.read_parquet` and looks tasks up by index).
//! - `meta/episodes/chunk-000/file-000.parquet`: one row per episode (where its frames are, its
//!   tasks, `stats/<feature>/<stat>`), plus `dexfly/*` scenario columns LeRobot passes through.
//! - `meta/dexfly_episodes.jsonl`: the full trajectory metadata per episode (scenario, subtasks).

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::builder::{
    Float32Builder, Float64Builder, Int64Builder, ListBuilder, StringBuilder,
};
use arrow_array::{
    ArrayRef, BinaryArray, BooleanArray, FixedSizeListArray, Float32Array, Int64Array, RecordBatch,
    StringArray, StructArray, UInt64Array,
};
use arrow_schema::{DataType, Field, Fields, Schema, SchemaRef};
use dexfly_core::{Layout, Task, TrajectoryMeta};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use serde_json::{Value, json};

use crate::frames::image_stats_json;
use crate::source::Episode;
use crate::stats::Stats;
use crate::{ExportError, Result, Sink};

// The names the import reads back, from one place (`dexfly_formats::lerobot`).
pub use dexfly_formats::lerobot::CODEBASE_VERSION;
use dexfly_formats::lerobot::{ACTION, DEXFLY_EPISODES_FILE, INFO_FILE, STATE};
pub const CHUNKS_SIZE: usize = 1000;
pub const DEFAULT_DATA_FILE_SIZE_MB: usize = 100;
const VIDEO_FILES_SIZE_MB: usize = 200;
const DATA_PATH: &str = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
const EPISODES_FILE: &str = "meta/episodes/chunk-000/file-000.parquet";

/// Frame features in column order: (name, LeRobot dtype). The two vectors come first.
const SCALARS: [(&str, &str); 8] = [
    ("timestamp", "float32"),
    ("frame_index", "int64"),
    ("episode_index", "int64"),
    ("index", "int64"),
    ("task_index", "int64"),
    ("next.reward", "float32"),
    ("next.done", "bool"),
    ("next.success", "bool"),
];
/// Camera `c` is the image feature `observation.images.c`.
const IMAGES: &str = "observation.images.";

/// The natural-language task of an episode (LeRobot's `task`, what language-conditioned
/// policies read): one string per task and object.
pub fn instruction(meta: &TrajectoryMeta) -> String {
    let object = meta.scenario.object_id.as_str().replace('_', " ");
    match meta.task {
        Task::Grasp => format!("grasp the {object} and lift it"),
        Task::Pour => format!("pour the balls from the {object} into the bowl"),
        Task::Lift => format!("lift the {object} with both hands"),
        Task::Handover => format!("hand the {object} from the right hand to the left hand"),
    }
}

fn fps_json(hz: f32) -> Value {
    if (hz - hz.round()).abs() < 1e-4 {
        json!(hz.round() as i64)
    } else {
        json!(hz)
    }
}

#[derive(Debug)]
struct EpisodeRow {
    episode_index: i64,
    task: String,
    length: i64,
    chunk_index: i64,
    file_index: i64,
    from_index: i64,
    to_index: i64,
    stats: Vec<Stats>,
    /// Per camera, in the writer's camera order.
    image_stats: Vec<Stats>,
    meta: TrajectoryMeta,
    id: String,
    file: String,
}

#[derive(Debug)]
pub(crate) struct LeRobotWriter {
    root: PathBuf,
    layout: Layout,
    control_hz: f32,
    data_file_size_bytes: usize,
    schema: SchemaRef,
    item_field: Arc<Field>,
    props: WriterProperties,
    writer: Option<ArrowWriter<File>>,
    chunk_index: usize,
    file_index: usize,
    files_written: usize,
    frames: i64,
    tasks: Vec<String>,
    task_lookup: HashMap<String, i64>,
    episodes: Vec<EpisodeRow>,
    totals: Vec<Stats>,
    /// The image features: camera name and (height, width), in column order.
    cameras: Vec<(String, u32, u32)>,
    image_totals: Vec<Stats>,
}

impl LeRobotWriter {
    pub fn new(root: &Path, first: &Episode, data_file_size_mb: usize) -> Result<Self> {
        let layout = Layout::of(first.meta.task);
        let item_field = Arc::new(Field::new("item", DataType::Float32, true));
        let vector = |name: &str, dim: usize| {
            Field::new(
                name,
                DataType::FixedSizeList(item_field.clone(), dim as i32),
                false,
            )
        };
        let mut fields = vec![
            vector(STATE, layout.obs_dim()),
            vector(ACTION, layout.action_dim()),
        ];
        // Images as Hugging Face `datasets.Image` stores them: a struct of the encoded bytes and
        // an optional path, which LeRobot decodes to a 3 × H × W tensor.
        let cameras: Vec<(String, u32, u32)> = first
            .cameras
            .iter()
            .map(|c| (c.name.clone(), c.height, c.width))
            .collect();
        for (name, _, _) in &cameras {
            fields.push(Field::new(
                format!("{IMAGES}{name}"),
                DataType::Struct(image_fields()),
                false,
            ));
        }
        fields.extend(SCALARS.iter().map(|&(name, dtype)| {
            let dt = match dtype {
                "float32" => DataType::Float32,
                "int64" => DataType::Int64,
                _ => DataType::Boolean,
            };
            Field::new(name, dt, false)
        }));
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            // Floats rarely repeat: dictionary pages only cost time here.
            .set_dictionary_enabled(false)
            .build();
        Ok(LeRobotWriter {
            root: root.to_owned(),
            totals: feature_dims(&layout)
                .iter()
                .map(|&d| Stats::new(d))
                .collect(),
            layout,
            control_hz: first.meta.control_hz,
            image_totals: cameras.iter().map(|_| Stats::new(3)).collect(),
            cameras,
            data_file_size_bytes: data_file_size_mb.max(1) * 1024 * 1024,
            schema: Arc::new(Schema::new(fields)),
            item_field,
            props,
            writer: None,
            chunk_index: 0,
            file_index: 0,
            files_written: 0,
            frames: 0,
            tasks: Vec::new(),
            task_lookup: HashMap::new(),
            episodes: Vec::new(),
        })
    }

    fn data_file(&self, chunk: usize, file: usize) -> PathBuf {
        self.root
            .join(format!("data/chunk-{chunk:03}/file-{file:03}.parquet"))
    }

    fn open_data_file(&mut self) -> Result<&mut ArrowWriter<File>> {
        if self.writer.is_none() {
            let path = self.data_file(self.chunk_index, self.file_index);
            let dir = path.parent().expect("data file has a parent");
            std::fs::create_dir_all(dir).map_err(|e| ExportError::io("create", dir, e))?;
            let f = File::create(&path).map_err(|e| ExportError::io("create", &path, e))?;
            self.writer = Some(ArrowWriter::try_new(
                f,
                self.schema.clone(),
                Some(self.props.clone()),
            )?);
            self.files_written += 1;
        }
        Ok(self.writer.as_mut().expect("just opened"))
    }

    fn close_data_file(&mut self) -> Result<()> {
        if let Some(w) = self.writer.take() {
            w.close()?;
            if self.file_index + 1 == CHUNKS_SIZE {
                self.chunk_index += 1;
                self.file_index = 0;
            } else {
                self.file_index += 1;
            }
        }
        Ok(())
    }

    fn task_index(&mut self, task: String) -> i64 {
        if let Some(&i) = self.task_lookup.get(&task) {
            return i;
        }
        let i = self.tasks.len() as i64;
        self.tasks.push(task.clone());
        self.task_lookup.insert(task, i);
        i
    }

    fn frame_batch(
        &self,
        ep: &Episode,
        episode_index: i64,
        task_index: i64,
    ) -> Result<RecordBatch> {
        let n = ep.len;
        let vector = |values: &[f32], dim: usize| -> Result<ArrayRef> {
            Ok(Arc::new(FixedSizeListArray::try_new(
                self.item_field.clone(),
                dim as i32,
                Arc::new(Float32Array::from(values.to_vec())),
                None,
            )?))
        };
        let from = self.frames;
        let mut done = vec![false; n];
        if let Some(last) = done.last_mut() {
            *last = true;
        }
        let mut columns: Vec<ArrayRef> = vec![
            vector(&ep.obs, ep.obs_dim)?,
            vector(&ep.action, ep.action_dim)?,
        ];
        for (name, h, w) in &self.cameras {
            let frames = ep
                .cameras
                .iter()
                .find(|c| &c.name == name && c.height == *h && c.width == *w)
                .ok_or_else(|| ExportError::Render {
                    path: PathBuf::from(&ep.file),
                    cause: format!("no {w}×{h} frames of camera `{name}`"),
                })?;
            if frames.png.len() != n {
                return Err(ExportError::Render {
                    path: PathBuf::from(&ep.file),
                    cause: format!(
                        "{} frames of camera `{name}` for {n} steps",
                        frames.png.len()
                    ),
                });
            }
            let bytes = BinaryArray::from_iter_values(frames.png.iter());
            let paths = StringArray::from(vec![None::<&str>; n]);
            columns.push(Arc::new(StructArray::try_new(
                image_fields(),
                vec![Arc::new(bytes), Arc::new(paths)],
                None,
            )?));
        }
        columns.extend::<[ArrayRef; 8]>([
            Arc::new(Float32Array::from(ep.t.clone())),
            Arc::new(Int64Array::from_iter_values(0..n as i64)),
            Arc::new(Int64Array::from_iter_values(std::iter::repeat_n(
                episode_index,
                n,
            ))),
            Arc::new(Int64Array::from_iter_values(from..from + n as i64)),
            Arc::new(Int64Array::from_iter_values(std::iter::repeat_n(
                task_index, n,
            ))),
            Arc::new(Float32Array::from(ep.reward.clone())),
            Arc::new(BooleanArray::from(done)),
            Arc::new(BooleanArray::from(ep.success.clone())),
        ]);
        Ok(RecordBatch::try_new(self.schema.clone(), columns)?)
    }

    fn write_tasks(&self) -> Result<()> {
        let pandas = json!({
            "index_columns": ["task"],
            "column_indexes": [{"name": null, "field_name": null, "pandas_type": "unicode",
                                "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
            "columns": [
                {"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                 "numpy_type": "int64", "metadata": null},
                {"name": "task", "field_name": "task", "pandas_type": "unicode",
                 "numpy_type": "object", "metadata": null},
            ],
            "attributes": {},
            "creator": {"library": "dexfly-export", "version": env!("CARGO_PKG_VERSION")},
            "pandas_version": "2.2.0",
        });
        let schema = Arc::new(Schema::new_with_metadata(
            vec![
                Field::new("task_index", DataType::Int64, false),
                Field::new("task", DataType::Utf8, false),
            ],
            HashMap::from([("pandas".to_owned(), pandas.to_string())]),
        ));
        let batch = RecordBatch::try_new(
            schema.clone(),
            vec![
                Arc::new(Int64Array::from_iter_values(0..self.tasks.len() as i64)),
                Arc::new(StringArray::from_iter_values(&self.tasks)),
            ],
        )?;
        write_parquet(&self.root.join("meta/tasks.parquet"), schema, &batch)
    }

    fn write_episodes(&self) -> Result<()> {
        let mut fields = Vec::new();
        let mut columns: Vec<ArrayRef> = Vec::new();
        let mut int = |name: &str, f: &dyn Fn(&EpisodeRow) -> i64| {
            fields.push(Field::new(name, DataType::Int64, false));
            columns.push(Arc::new(Int64Array::from_iter_values(
                self.episodes.iter().map(f),
            )));
        };
        int("episode_index", &|e| e.episode_index);
        int("length", &|e| e.length);
        int("data/chunk_index", &|e| e.chunk_index);
        int("data/file_index", &|e| e.file_index);
        int("dataset_from_index", &|e| e.from_index);
        int("dataset_to_index", &|e| e.to_index);
        int("meta/episodes/chunk_index", &|_| 0);
        int("meta/episodes/file_index", &|_| 0);
        int("dexfly/env_id", &|e| i64::from(e.meta.scenario.env_id.0));
        int("dexfly/pose_id", &|e| i64::from(e.meta.scenario.pose_id.0));
        int("dexfly/iteration", &|e| i64::from(e.meta.iteration));

        let mut tasks = ListBuilder::new(StringBuilder::new());
        for e in &self.episodes {
            tasks.values().append_value(&e.task);
            tasks.append(true);
        }
        fields.insert(
            1,
            Field::new(
                "tasks",
                DataType::List(Arc::new(Field::new("item", DataType::Utf8, true))),
                false,
            ),
        );
        columns.insert(1, Arc::new(tasks.finish()));

        let mut string = |name: &str, f: &dyn Fn(&EpisodeRow) -> Option<String>| {
            fields.push(Field::new(name, DataType::Utf8, true));
            columns.push(Arc::new(StringArray::from_iter(
                self.episodes.iter().map(f),
            )));
        };
        string("dexfly/trajectory_id", &|e| Some(e.id.clone()));
        string("dexfly/file", &|e| Some(e.file.clone()));
        string("dexfly/object_id", &|e| {
            Some(e.meta.scenario.object_id.as_str().to_owned())
        });
        string("dexfly/source", &|e| {
            Some(e.meta.source.as_str().to_owned())
        });
        string("dexfly/parent", &|e| e.meta.parent.clone());
        string("dexfly/config_hash", &|e| Some(e.meta.config_hash.clone()));
        fields.push(Field::new("dexfly/sim_seed", DataType::UInt64, false));
        columns.push(Arc::new(UInt64Array::from_iter_values(
            self.episodes.iter().map(|e| e.meta.sim_seed),
        )));
        fields.push(Field::new("dexfly/success", DataType::Boolean, false));
        columns.push(Arc::new(BooleanArray::from_iter(
            self.episodes.iter().map(|e| Some(e.meta.success)),
        )));
        let mut pose = ListBuilder::new(Float32Builder::new());
        for e in &self.episodes {
            pose.values()
                .append_slice(&e.meta.scenario.object_pose.to_array());
            pose.append(true);
        }
        fields.push(Field::new(
            "dexfly/object_pose",
            DataType::List(Arc::new(Field::new("item", DataType::Float32, true))),
            false,
        ));
        columns.push(Arc::new(pose.finish()));

        // Per-episode stats, as LeRobot's own writer flattens them.
        let list_f64 = DataType::List(Arc::new(Field::new("item", DataType::Float64, true)));
        let list_i64 = DataType::List(Arc::new(Field::new("item", DataType::Int64, true)));
        for (k, name) in feature_names().iter().enumerate() {
            for stat in Stats::NAMES {
                let mut b = ListBuilder::new(Float64Builder::new());
                for e in &self.episodes {
                    b.values().append_slice(&e.stats[k].named(stat));
                    b.append(true);
                }
                fields.push(Field::new(
                    format!("stats/{name}/{stat}"),
                    list_f64.clone(),
                    false,
                ));
                columns.push(Arc::new(b.finish()));
            }
            let mut b = ListBuilder::new(Int64Builder::new());
            for e in &self.episodes {
                b.values().append_value(e.stats[k].count() as i64);
                b.append(true);
            }
            fields.push(Field::new(
                format!("stats/{name}/count"),
                list_i64.clone(),
                false,
            ));
            columns.push(Arc::new(b.finish()));
        }
        // Image stats are [3, 1, 1] per statistic (LeRobot's shape), in 0..1.
        let item = |dt: DataType| Arc::new(Field::new("item", dt, true));
        let nested = DataType::List(item(DataType::List(item(list_f64.clone()))));
        for (k, (name, _, _)) in self.cameras.iter().enumerate() {
            for stat in Stats::NAMES {
                let mut b =
                    ListBuilder::new(ListBuilder::new(ListBuilder::new(Float64Builder::new())));
                for e in &self.episodes {
                    for x in e.image_stats[k].named(stat) {
                        b.values().values().values().append_value(x / 255.0);
                        b.values().values().append(true);
                        b.values().append(true);
                    }
                    b.append(true);
                }
                fields.push(Field::new(
                    format!("stats/{IMAGES}{name}/{stat}"),
                    nested.clone(),
                    false,
                ));
                columns.push(Arc::new(b.finish()));
            }
            let mut b = ListBuilder::new(Int64Builder::new());
            for e in &self.episodes {
                b.values().append_value(e.length);
                b.append(true);
            }
            fields.push(Field::new(
                format!("stats/{IMAGES}{name}/count"),
                list_i64.clone(),
                false,
            ));
            columns.push(Arc::new(b.finish()));
        }
        let schema = Arc::new(Schema::new(fields));
        let batch = RecordBatch::try_new(schema.clone(), columns)?;
        write_parquet(&self.root.join(EPISODES_FILE), schema, &batch)
    }

    fn write_info(&self) -> Result<()> {
        let mut features = serde_json::Map::new();
        features.insert(
            STATE.into(),
            json!({"dtype": "float32", "shape": [self.layout.obs_dim()], "names": self.layout.obs_names()}),
        );
        features.insert(
            ACTION.into(),
            json!({"dtype": "float32", "shape": [self.layout.action_dim()], "names": self.layout.action_names()}),
        );
        for (name, h, w) in &self.cameras {
            features.insert(
                format!("{IMAGES}{name}"),
                json!({"dtype": "image", "shape": [h, w, 3], "names": ["height", "width", "channels"]}),
            );
        }
        for (name, dtype) in SCALARS {
            features.insert(
                name.into(),
                json!({"dtype": dtype, "shape": [1], "names": null}),
            );
        }
        let n = self.episodes.len();
        let info = json!({
            "codebase_version": CODEBASE_VERSION,
            "robot_type": self.layout.task.robot().as_str(),
            "total_episodes": n,
            "total_frames": self.frames,
            "total_tasks": self.tasks.len(),
            "chunks_size": CHUNKS_SIZE,
            "data_files_size_in_mb": self.data_file_size_bytes / (1024 * 1024),
            "video_files_size_in_mb": VIDEO_FILES_SIZE_MB,
            "fps": fps_json(self.control_hz),
            "splits": {"train": format!("0:{n}")},
            "data_path": DATA_PATH,
            "video_path": null,
            "features": features,
            "dexfly": {
                "task": self.layout.task.as_str(),
                "generator": concat!("dexfly-export ", env!("CARGO_PKG_VERSION")),
                "observation_layout": "objects (13 each: x y z qx qy qz qw vx vy vz wx wy wz), then per arm: arm+hand joint positions, joint velocities, end-effector pose",
                "action_layout": "per arm: end-effector target pose (x y z qx qy qz qw), hand actuator targets 0 = open .. 1 = closed",
            },
        });
        write_json(&self.root.join(INFO_FILE), &info)?;
        let mut stats: serde_json::Map<String, Value> = feature_names()
            .iter()
            .zip(&self.totals)
            .map(|(name, s)| (name.to_string(), s.to_json()))
            .collect();
        for ((name, _, _), s) in self.cameras.iter().zip(&self.image_totals) {
            stats.insert(
                format!("{IMAGES}{name}"),
                image_stats_json(s, self.frames as u64),
            );
        }
        write_json(&self.root.join("meta/stats.json"), &Value::Object(stats))
    }

    fn write_dexfly_episodes(&self) -> Result<()> {
        let path = self.root.join(DEXFLY_EPISODES_FILE);
        let f = File::create(&path).map_err(|e| ExportError::io("create", &path, e))?;
        let mut w = BufWriter::new(f);
        for e in &self.episodes {
            // The 3D scene and frame names are for replay viewers, not for training.
            let mut meta = serde_json::to_value(&e.meta)?;
            if let Some(m) = meta.as_object_mut() {
                m.remove("scene");
                m.remove("frame_names");
            }
            let row = json!({
                "episode_index": e.episode_index,
                "trajectory_id": e.id,
                "file": e.file,
                "meta": meta,
            });
            serde_json::to_writer(&mut w, &row)?;
            w.write_all(b"\n")
                .map_err(|err| ExportError::io("write", &path, err))?;
        }
        w.flush().map_err(|e| ExportError::io("write", &path, e))
    }
}

/// The storage of a Hugging Face `datasets.Image`: encoded bytes and an optional file path.
fn image_fields() -> Fields {
    Fields::from(vec![
        Field::new("bytes", DataType::Binary, true),
        Field::new("path", DataType::Utf8, true),
    ])
}

/// Features that get statistics, in the order of [`feature_dims`].
fn feature_names() -> Vec<&'static str> {
    let mut v = vec![STATE, ACTION];
    v.extend(SCALARS.iter().map(|(n, _)| *n));
    v
}

fn feature_dims(layout: &Layout) -> Vec<usize> {
    let mut v = vec![layout.obs_dim(), layout.action_dim()];
    v.extend(std::iter::repeat_n(1, SCALARS.len()));
    v
}

fn episode_stats(
    layout: &Layout,
    ep: &Episode,
    episode_index: i64,
    from: i64,
    task_index: i64,
) -> Vec<Stats> {
    let mut s: Vec<Stats> = feature_dims(layout)
        .iter()
        .map(|&d| Stats::new(d))
        .collect();
    for i in 0..ep.len {
        s[0].push(ep.obs_row(i).iter().map(|&x| f64::from(x)));
        s[1].push(ep.action_row(i).iter().map(|&x| f64::from(x)));
        let done = i + 1 == ep.len;
        let scalars = [
            f64::from(ep.t[i]),
            i as f64,
            episode_index as f64,
            (from + i as i64) as f64,
            task_index as f64,
            f64::from(ep.reward[i]),
            f64::from(u8::from(done)),
            f64::from(u8::from(ep.success[i])),
        ];
        for (k, x) in scalars.into_iter().enumerate() {
            s[2 + k].push([x]);
        }
    }
    s
}

impl Sink for LeRobotWriter {
    fn push(&mut self, ep: &Episode) -> Result<()> {
        let episode_index = self.episodes.len() as i64;
        let task = instruction(&ep.meta);
        let task_index = self.task_index(task.clone());
        let batch = self.frame_batch(ep, episode_index, task_index)?;
        let (chunk, file) = (self.chunk_index, self.file_index);
        let limit = self.data_file_size_bytes;
        let w = self.open_data_file()?;
        w.write(&batch)?;
        let size = w.bytes_written() + w.in_progress_size();
        let stats = episode_stats(&self.layout, ep, episode_index, self.frames, task_index);
        for (t, s) in self.totals.iter_mut().zip(&stats) {
            t.merge(s);
        }
        let mut image_stats = Vec::with_capacity(self.cameras.len());
        for ((name, _, _), total) in self.cameras.iter().zip(&mut self.image_totals) {
            let s = ep
                .cameras
                .iter()
                .find(|c| &c.name == name)
                .map(|c| c.stats.clone())
                .unwrap_or_else(|| Stats::new(3));
            total.merge(&s);
            image_stats.push(s);
        }
        let from = self.frames;
        self.frames += ep.len as i64;
        self.episodes.push(EpisodeRow {
            image_stats,
            episode_index,
            task,
            length: ep.len as i64,
            chunk_index: chunk as i64,
            file_index: file as i64,
            from_index: from,
            to_index: self.frames,
            stats,
            meta: ep.meta.clone(),
            id: ep.id.clone(),
            file: ep.file.clone(),
        });
        // An episode never spans two files; the next one starts a new file past the limit.
        if size >= limit {
            self.close_data_file()?;
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<()> {
        self.close_data_file()?;
        self.write_tasks()?;
        self.write_episodes()?;
        self.write_dexfly_episodes()?;
        self.write_info()
    }
}

fn write_parquet(path: &Path, schema: SchemaRef, batch: &RecordBatch) -> Result<()> {
    let dir = path.parent().expect("parquet path has a parent");
    std::fs::create_dir_all(dir).map_err(|e| ExportError::io("create", dir, e))?;
    let f = File::create(path).map_err(|e| ExportError::io("create", path, e))?;
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .build();
    let mut w = ArrowWriter::try_new(f, schema, Some(props))?;
    w.write(batch)?;
    w.close()?;
    Ok(())
}

fn write_json(path: &Path, value: &Value) -> Result<()> {
    let dir = path.parent().expect("json path has a parent");
    std::fs::create_dir_all(dir).map_err(|e| ExportError::io("create", dir, e))?;
    let mut bytes = serde_json::to_vec_pretty(value)?;
    bytes.push(b'\n');
    std::fs::write(path, bytes).map_err(|e| ExportError::io("write", path, e))
}
