//! The formats a dataset is exported to (besides its own MCAP files), and the job that builds
//! one export of a stored dataset.

use serde::{Deserialize, Serialize};

vocabulary! {
    /// An export format of `dexfly export` and `/datasets/{id}/archive?format=`.
    pub enum ExportFormat as "export format" {
        /// LeRobot dataset format v3.0 (parquet).
        #[serde(rename = "lerobot")]
        #[strum(serialize = "lerobot")]
        LeRobot,
        /// robomimic HDF5 (`robomimic` is accepted as another name for it).
        Hdf5,
    }
    aliases { "robomimic" => Hdf5 }
}

/// The overrides of an `export` job: which stored dataset, in which format. The worker writes
/// `data/exports/dataset-<dataset_id>-<format>/` (published by one rename when complete); the
/// server streams it from `GET /datasets/{id}/archive?format=`, which queues this job when the
/// export does not exist yet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ExportOverrides {
    /// The dataset (`/datasets/{id}`).
    pub dataset_id: i64,
    /// `lerobot` or `hdf5`.
    pub format: ExportFormat,
}

impl ExportOverrides {
    /// Parses and checks the shape of an export job's `overrides`; both fields are required.
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        if v.is_null() {
            return Err("an export job needs overrides.dataset_id and overrides.format".into());
        }
        serde_json::from_value(v.clone()).map_err(|e| e.to_string())
    }

    /// The export's folder, relative to the data directory (its staging folders are
    /// `exports/.<name>.<random>`).
    pub fn rel_dir(&self) -> String {
        format!("exports/{}", self.dir_name())
    }

    /// `dataset-<id>-<format>`: the folder's name and the archive's root.
    pub fn dir_name(&self) -> String {
        format!("dataset-{}-{}", self.dataset_id, self.format)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn export_overrides_need_both_fields() {
        let o = ExportOverrides::parse(&serde_json::json!({"dataset_id": 7, "format": "hdf5"}))
            .unwrap();
        assert_eq!(o.format, ExportFormat::Hdf5);
        assert_eq!(o.rel_dir(), "exports/dataset-7-hdf5");
        assert!(ExportOverrides::parse(&serde_json::Value::Null).is_err());
        let e = ExportOverrides::parse(&serde_json::json!({"dataset_id": 7})).unwrap_err();
        assert!(e.contains("format"), "{e}");
        let e = ExportOverrides::parse(&serde_json::json!({"dataset_id": 7, "format": "csv"}))
            .unwrap_err();
        assert!(e.contains("csv"), "{e}");
    }

    #[test]
    fn formats_and_their_alias_parse() {
        assert_eq!("lerobot".parse(), Ok(ExportFormat::LeRobot));
        assert_eq!("robomimic".parse(), Ok(ExportFormat::Hdf5));
        assert_eq!(ExportFormat::Hdf5.to_string(), "hdf5");
        let e = "csv".parse::<ExportFormat>().unwrap_err().to_string();
        assert_eq!(e, "unknown export format `csv` (one of: lerobot, hdf5)");
    }
}
