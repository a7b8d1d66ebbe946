//! LeRobot v3.0 episodes: every `data/**/*.parquet` file in path order (the chunk/file order
//! the format names them in), only the imported columns decoded (camera images are projected
//! away), rows grouped by `episode_index` as they arrive. One episode at a time is held: an
//! episode whose rows are not contiguous is refused. `meta/dexfly_episodes.jsonl`, where our
//! export wrote it, gives each episode's metadata.

use std::collections::{BTreeMap, HashSet, VecDeque};
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Float64Type, Int32Type, Int64Type};
use arrow_array::{Array, ArrayRef, RecordBatch};
use arrow_schema::DataType;
use dexfly_core::{Layout, TrajectoryMeta};
use dexfly_formats::Inspected;
use dexfly_formats::lerobot::{
    ACTION, DEXFLY_EPISODES_FILE, EPISODE_INDEX, REWARD, STATE, SUCCESS, TIMESTAMP,
};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use serde_json::Value;

use super::{EpisodeReader, RawEpisode, Recorded};
use crate::{ExportError, Result};

const BATCH_ROWS: usize = 8192;

#[derive(Debug)]
pub(crate) struct LeRobotReader {
    root: PathBuf,
    files: VecDeque<PathBuf>,
    /// The file being read and its batches.
    current: Option<(PathBuf, ParquetRecordBatchReader)>,
    obs_dim: usize,
    action_dim: usize,
    /// Which optional columns the features declare.
    has_t: bool,
    has_reward: bool,
    has_success: bool,
    /// The episode whose rows are arriving.
    open: Option<(i64, RawEpisode)>,
    finished: VecDeque<RawEpisode>,
    seen: HashSet<i64>,
    recorded: Option<BTreeMap<i64, Recorded>>,
}

fn data_files(root: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut stack = vec![root.join("data")];
    while let Some(dir) = stack.pop() {
        let entries = std::fs::read_dir(&dir).map_err(|e| ExportError::io("list", &dir, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| ExportError::io("list", &dir, e))?;
            let path = entry.path();
            if entry.file_name().to_string_lossy().starts_with('.') {
                continue;
            }
            let kind = entry
                .file_type()
                .map_err(|e| ExportError::io("stat", &path, e))?;
            if kind.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "parquet") {
                files.push(path);
            }
        }
    }
    files.sort();
    Ok(files)
}

/// `meta/dexfly_episodes.jsonl`: episode index → what our export recorded.
fn read_recorded(root: &Path) -> Result<BTreeMap<i64, Recorded>> {
    let path = root.join(DEXFLY_EPISODES_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| ExportError::io("read", &path, e))?;
    let bad = |line: usize, cause: String| ExportError::ImportData {
        path: path.clone(),
        cause: format!("line {line}: {cause}"),
    };
    let mut out = BTreeMap::new();
    for (i, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let mut row: Value = serde_json::from_str(line).map_err(|e| bad(i + 1, e.to_string()))?;
        let index = row["episode_index"]
            .as_i64()
            .ok_or_else(|| bad(i + 1, "no episode_index".into()))?;
        let text_of = |key: &str| {
            row[key]
                .as_str()
                .map(str::to_owned)
                .ok_or_else(|| bad(i + 1, format!("no {key}")))
        };
        let (id, file) = (text_of("trajectory_id")?, text_of("file")?);
        // The export leaves the 3D scene out (it is for viewers, not training).
        let meta = row["meta"]
            .as_object_mut()
            .ok_or_else(|| bad(i + 1, "no meta object".into()))?;
        meta.entry("scene").or_insert(Value::Array(Vec::new()));
        meta.entry("frame_names")
            .or_insert(Value::Array(Vec::new()));
        let meta: TrajectoryMeta =
            serde_json::from_value(row["meta"].take()).map_err(|e| bad(i + 1, e.to_string()))?;
        if out.insert(index, Recorded { id, file, meta }).is_some() {
            return Err(bad(i + 1, format!("episode {index} a second time")));
        }
    }
    Ok(out)
}

fn not_null(col: &ArrayRef) -> Result<(), String> {
    if col.null_count() > 0 {
        Err(format!("{} null values", col.null_count()))
    } else {
        Ok(())
    }
}

fn floats(col: &ArrayRef) -> Result<Vec<f32>, String> {
    not_null(col)?;
    match col.data_type() {
        DataType::Float32 => Ok(col.as_primitive::<Float32Type>().values().to_vec()),
        DataType::Float64 => Ok(col
            .as_primitive::<Float64Type>()
            .values()
            .iter()
            .map(|&x| x as f32)
            .collect()),
        t => Err(format!("{t} values, expected floats")),
    }
}

fn ints(col: &ArrayRef) -> Result<Vec<i64>, String> {
    not_null(col)?;
    match col.data_type() {
        DataType::Int64 => Ok(col.as_primitive::<Int64Type>().values().to_vec()),
        DataType::Int32 => Ok(col
            .as_primitive::<Int32Type>()
            .values()
            .iter()
            .map(|&x| i64::from(x))
            .collect()),
        t => Err(format!("{t} values, expected integers")),
    }
}

fn bools(col: &ArrayRef) -> Result<Vec<bool>, String> {
    not_null(col)?;
    match col.data_type() {
        DataType::Boolean => Ok(col.as_boolean().values().iter().collect()),
        t => Err(format!("{t} values, expected booleans")),
    }
}

/// A column of `dim`-vectors (fixed-size or variable lists of floats), flattened row-major.
fn vectors(col: &ArrayRef, dim: usize) -> Result<Vec<f32>, String> {
    not_null(col)?;
    let rows = col.len();
    let (values, start, lengths): (ArrayRef, usize, Vec<usize>) = match col.data_type() {
        DataType::FixedSizeList(_, n) => {
            let l = col.as_fixed_size_list();
            let n = usize::try_from(*n).unwrap_or(0);
            // A slice shares the child values: its rows start at its own offset.
            (l.values().clone(), l.value_offset_at(0), vec![n; rows])
        }
        DataType::List(_) => {
            let l = col.as_list::<i32>();
            let o = l.value_offsets();
            let lengths = o.windows(2).map(|w| (w[1] - w[0]) as usize).collect();
            (l.values().clone(), o[0] as usize, lengths)
        }
        DataType::LargeList(_) => {
            let l = col.as_list::<i64>();
            let o = l.value_offsets();
            let lengths = o.windows(2).map(|w| (w[1] - w[0]) as usize).collect();
            (l.values().clone(), o[0] as usize, lengths)
        }
        t => return Err(format!("{t} values, expected lists of floats")),
    };
    if let Some((row, n)) = lengths.iter().enumerate().find(|(_, n)| **n != dim) {
        return Err(format!("row {row} has {n} values, expected {dim}"));
    }
    let values = floats(&values)?;
    values
        .get(start..start + rows * dim)
        .map(<[f32]>::to_vec)
        .ok_or_else(|| "list values end early".into())
}

impl LeRobotReader {
    pub fn open(inspected: &Inspected) -> Result<Self> {
        let root = inspected.path.clone();
        let has = |f: &str| inspected.features.iter().any(|x| x == f);
        let layout = Layout::of(inspected.task);
        let recorded = if inspected.dexfly_meta {
            Some(read_recorded(&root)?)
        } else {
            None
        };
        Ok(LeRobotReader {
            files: data_files(&root)?.into(),
            current: None,
            obs_dim: layout.obs_dim(),
            action_dim: layout.action_dim(),
            has_t: has(TIMESTAMP),
            has_reward: has(REWARD),
            has_success: has(SUCCESS),
            open: None,
            finished: VecDeque::new(),
            seen: HashSet::new(),
            recorded,
            root,
        })
    }

    fn columns(&self) -> Vec<&'static str> {
        let mut c = vec![STATE, ACTION, EPISODE_INDEX];
        for (has, name) in [
            (self.has_t, TIMESTAMP),
            (self.has_reward, REWARD),
            (self.has_success, SUCCESS),
        ] {
            if has {
                c.push(name);
            }
        }
        c
    }

    fn open_file(&self, path: &Path) -> Result<ParquetRecordBatchReader> {
        let f = File::open(path).map_err(|e| ExportError::io("open", path, e))?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(f)?;
        let schema = builder.schema().clone();
        let mut roots = Vec::new();
        for name in self.columns() {
            let i = schema.index_of(name).map_err(|_| ExportError::ImportData {
                path: path.to_owned(),
                cause: format!("no column `{name}`, which meta/info.json declares"),
            })?;
            roots.push(i);
        }
        let mask = ProjectionMask::roots(builder.parquet_schema(), roots);
        Ok(builder
            .with_projection(mask)
            .with_batch_size(BATCH_ROWS)
            .build()?)
    }

    /// The next batch of rows, `None` past the last file.
    fn next_batch(&mut self) -> Result<Option<(PathBuf, RecordBatch)>> {
        loop {
            if let Some((path, reader)) = &mut self.current {
                match reader.next() {
                    Some(batch) => {
                        let batch = batch?;
                        return Ok(Some((path.clone(), batch)));
                    }
                    None => self.current = None,
                }
            }
            let Some(path) = self.files.pop_front() else {
                return Ok(None);
            };
            let reader = self.open_file(&path)?;
            self.current = Some((path, reader));
        }
    }

    fn close_open(&mut self) -> Result<()> {
        if let Some((index, mut ep)) = self.open.take() {
            if let Some(recorded) = &mut self.recorded {
                let r = recorded
                    .remove(&index)
                    .ok_or_else(|| ExportError::ImportData {
                        path: self.root.join(DEXFLY_EPISODES_FILE),
                        cause: format!("no row for episode_index {index}"),
                    })?;
                ep.recorded = Some(r);
            }
            self.finished.push_back(ep);
        }
        Ok(())
    }

    /// Splits a batch into its episodes' rows.
    fn take_batch(&mut self, path: &Path, batch: &RecordBatch) -> Result<()> {
        let col = |name: &str| {
            batch
                .column_by_name(name)
                .cloned()
                .ok_or_else(|| format!("no column `{name}`"))
        };
        let decoded = (|| -> Result<_, String> {
            let episode =
                ints(&col(EPISODE_INDEX)?).map_err(|e| format!("{EPISODE_INDEX}: {e}"))?;
            let obs = vectors(&col(STATE)?, self.obs_dim).map_err(|e| format!("{STATE}: {e}"))?;
            let action =
                vectors(&col(ACTION)?, self.action_dim).map_err(|e| format!("{ACTION}: {e}"))?;
            let t = match self.has_t {
                true => Some(floats(&col(TIMESTAMP)?).map_err(|e| format!("{TIMESTAMP}: {e}"))?),
                false => None,
            };
            let reward = match self.has_reward {
                true => Some(floats(&col(REWARD)?).map_err(|e| format!("{REWARD}: {e}"))?),
                false => None,
            };
            let success = match self.has_success {
                true => Some(bools(&col(SUCCESS)?).map_err(|e| format!("{SUCCESS}: {e}"))?),
                false => None,
            };
            Ok((episode, obs, action, t, reward, success))
        })();
        let (episode, obs, action, t, reward, success) =
            decoded.map_err(|cause| ExportError::ImportData {
                path: path.to_owned(),
                cause,
            })?;
        let (od, ad) = (self.obs_dim, self.action_dim);
        let mut start = 0;
        while start < episode.len() {
            let index = episode[start];
            let end = start
                + episode[start..]
                    .iter()
                    .position(|&e| e != index)
                    .unwrap_or(episode.len() - start);
            if self.open.as_ref().is_none_or(|(i, _)| *i != index) {
                self.close_open()?;
                if !self.seen.insert(index) {
                    return Err(ExportError::ImportData {
                        path: path.to_owned(),
                        cause: format!("the frames of episode_index {index} are not contiguous"),
                    });
                }
                let ep = RawEpisode {
                    t: t.as_ref().map(|_| Vec::new()),
                    reward: reward.as_ref().map(|_| Vec::new()),
                    success: success.as_ref().map(|_| Vec::new()),
                    ..RawEpisode::default()
                };
                self.open = Some((index, ep));
            }
            let (_, ep) = self.open.as_mut().expect("opened above");
            ep.len += end - start;
            ep.obs.extend_from_slice(&obs[start * od..end * od]);
            ep.action.extend_from_slice(&action[start * ad..end * ad]);
            if let (Some(dst), Some(src)) = (&mut ep.t, &t) {
                dst.extend_from_slice(&src[start..end]);
            }
            if let (Some(dst), Some(src)) = (&mut ep.reward, &reward) {
                dst.extend_from_slice(&src[start..end]);
            }
            if let (Some(dst), Some(src)) = (&mut ep.success, &success) {
                dst.extend_from_slice(&src[start..end]);
            }
            start = end;
        }
        Ok(())
    }
}

impl EpisodeReader for LeRobotReader {
    fn next_episode(&mut self) -> Result<Option<RawEpisode>> {
        loop {
            if let Some(ep) = self.finished.pop_front() {
                return Ok(Some(ep));
            }
            match self.next_batch()? {
                Some((path, batch)) => self.take_batch(&path, &batch)?,
                None if self.open.is_some() => self.close_open()?,
                None => return Ok(None),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::builder::{FixedSizeListBuilder, Float64Builder, ListBuilder};
    use std::sync::Arc;

    #[test]
    fn vectors_read_fixed_size_and_variable_lists_of_either_float() {
        let mut fixed = FixedSizeListBuilder::new(Float64Builder::new(), 2);
        for row in [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]] {
            fixed.values().append_slice(&row);
            fixed.append(true);
        }
        let fixed: ArrayRef = Arc::new(fixed.finish());
        assert_eq!(vectors(&fixed, 2).unwrap(), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        // A slice starts inside the child values.
        assert_eq!(
            vectors(&fixed.slice(1, 2), 2).unwrap(),
            [3.0, 4.0, 5.0, 6.0]
        );
        assert!(vectors(&fixed, 3).is_err());

        let mut list = ListBuilder::new(Float64Builder::new());
        for row in [&[1.0, 2.0][..], &[3.0, 4.0], &[5.0]] {
            list.values().append_slice(row);
            list.append(true);
        }
        let list: ArrayRef = Arc::new(list.finish());
        assert_eq!(vectors(&list.slice(0, 2), 2).unwrap(), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(
            vectors(&list, 2).unwrap_err(),
            "row 2 has 1 values, expected 2"
        );
        let ints: ArrayRef = Arc::new(arrow_array::Int64Array::from(vec![1, 2]));
        assert!(vectors(&ints, 1).is_err());
        assert!(floats(&ints).is_err());
    }
}
