//! The `dexfly.trajectory` metadata record: `meta` (the full `TrajectoryMeta` as JSON) plus flat
//! keys for tools that only list files. On read the flat keys must agree with the JSON, and the
//! task and version are probed before the full parse so those errors are named exactly.

use std::collections::BTreeMap;

use serde::Deserialize;

use dexfly_core::{FORMAT_VERSION, Task, TrajectoryMeta};

use crate::validate;
use crate::{DatasetError, Result};

pub(crate) const META_KEY: &str = "meta";

/// Flat keys written next to `meta`, each derived from the meta.
fn flat_keys(meta: &TrajectoryMeta) -> [(&'static str, String); 7] {
    [
        ("format_version", meta.format_version.to_string()),
        ("task", meta.task.as_str().to_owned()),
        ("robot", meta.robot.as_str().to_owned()),
        ("source", meta.source.as_str().to_owned()),
        ("success", meta.success.to_string()),
        ("length", meta.length.to_string()),
        ("object_id", meta.scenario.object_id.as_str().to_owned()),
    ]
}

pub(crate) fn to_record(meta: &TrajectoryMeta) -> Result<BTreeMap<String, String>> {
    let json = serde_json::to_string(meta)
        .map_err(|e| DatasetError::InvalidMeta(format!("cannot serialize: {e}")))?;
    let mut map: BTreeMap<String, String> = flat_keys(meta)
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect();
    map.insert(META_KEY.to_owned(), json);
    Ok(map)
}

/// Only the fields whose errors deserve their own variant; everything else is skipped without
/// allocating.
#[derive(Deserialize)]
struct Probe {
    format_version: Option<u32>,
    task: Option<String>,
}

/// Parses and validates the metadata record. Unknown extra keys are ignored (forward
/// compatibility); known flat keys must match the JSON.
pub(crate) fn from_record(map: &BTreeMap<String, String>) -> Result<TrajectoryMeta> {
    let json = map
        .get(META_KEY)
        .ok_or_else(|| DatasetError::InvalidMeta(format!("missing key `{META_KEY}`")))?;
    if let Some(task) = map.get("task") {
        task.parse::<Task>()
            .map_err(|_| DatasetError::UnknownTask(task.clone()))?;
    }
    let probe: Probe = serde_json::from_str(json)
        .map_err(|e| DatasetError::InvalidMeta(format!("`meta` is not valid JSON: {e}")))?;
    if let Some(found) = probe.format_version
        && found != FORMAT_VERSION
    {
        return Err(DatasetError::UnsupportedVersion {
            found,
            supported: FORMAT_VERSION,
        });
    }
    if let Some(task) = probe.task {
        task.parse::<Task>()
            .map_err(|_| DatasetError::UnknownTask(task))?;
    }
    let meta: TrajectoryMeta =
        serde_json::from_str(json).map_err(|e| DatasetError::InvalidMeta(e.to_string()))?;
    for (key, expected) in flat_keys(&meta) {
        if let Some(flat) = map.get(key)
            && *flat != expected
        {
            return Err(DatasetError::MetaMismatch {
                key,
                flat: flat.clone(),
                meta: expected,
            });
        }
    }
    validate::meta(&meta)?;
    Ok(meta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic_trajectory;

    #[test]
    fn record_round_trips_and_ignores_unknown_keys() {
        let meta = synthetic_trajectory(Task::Pour, 4).meta;
        let mut map = to_record(&meta).unwrap();
        assert_eq!(map["task"], "pour");
        assert_eq!(map["length"], "4");
        map.insert("recorded_by".into(), "teleop-rig-2".into());
        assert_eq!(from_record(&map).unwrap(), meta);
        // Flat keys are optional: `meta` alone is enough.
        map.retain(|k, _| k == META_KEY);
        assert_eq!(from_record(&map).unwrap(), meta);
    }
}
