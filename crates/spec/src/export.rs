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
    /// Cameras rendered into the export (`observation.images.<camera>` in LeRobot,
    /// `obs/<camera>_image` and `_depth` in HDF5); empty or absent = state only.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cameras: Vec<String>,
    /// Camera image width and height in pixels (default 224), with `cameras`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_size: Option<u32>,
}

/// Image sizes an export may ask for.
pub const EXPORT_IMAGE_SIZES: std::ops::RangeInclusive<u32> = 8..=1024;
/// The image size of an export that names none.
pub const DEFAULT_IMAGE_SIZE: u32 = 224;

impl ExportOverrides {
    /// Parses and checks the shape of an export job's `overrides`; both fields are required.
    pub fn parse(v: &serde_json::Value) -> Result<Self, String> {
        if v.is_null() {
            return Err("an export job needs overrides.dataset_id and overrides.format".into());
        }
        let o: Self = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
        o.check()?;
        Ok(o)
    }

    /// Checks what can be checked without knowing the dataset's task: camera names are
    /// lowercase identifiers, none twice, and the image size is in [`EXPORT_IMAGE_SIZES`].
    pub fn check(&self) -> Result<(), String> {
        for (i, c) in self.cameras.iter().enumerate() {
            let ok = !c.is_empty()
                && c.len() <= 64
                && c.bytes()
                    .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
            if !ok {
                return Err(format!("camera name {c:?}: use 1-64 of a-z, 0-9, _"));
            }
            if self.cameras[..i].contains(c) {
                return Err(format!("camera `{c}` is listed twice"));
            }
        }
        if let Some(s) = self.image_size {
            if self.cameras.is_empty() {
                return Err("image_size goes with cameras".into());
            }
            if !EXPORT_IMAGE_SIZES.contains(&s) {
                return Err(format!(
                    "image_size {s} outside {}..={}",
                    EXPORT_IMAGE_SIZES.start(),
                    EXPORT_IMAGE_SIZES.end()
                ));
            }
        }
        Ok(())
    }

    /// The image size the export renders at.
    pub fn image_size(&self) -> u32 {
        self.image_size.unwrap_or(DEFAULT_IMAGE_SIZE)
    }

    /// The export's folder, relative to the data directory (its staging folders are
    /// `exports/.<name>.<random>`).
    pub fn rel_dir(&self) -> String {
        format!("exports/{}", self.dir_name())
    }

    /// `dataset-<id>-<format>`, with cameras `dataset-<id>-<format>-<camera>+<camera>-<size>`:
    /// the folder's name and the archive's root.
    pub fn dir_name(&self) -> String {
        let base = format!("dataset-{}-{}", self.dataset_id, self.format);
        if self.cameras.is_empty() {
            base
        } else {
            format!("{base}-{}-{}", self.cameras.join("+"), self.image_size())
        }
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
    fn cameras_name_their_own_folder_and_are_checked() {
        let o = ExportOverrides::parse(&serde_json::json!(
            {"dataset_id": 7, "format": "lerobot", "cameras": ["front", "wrist"]}
        ))
        .unwrap();
        assert_eq!(o.rel_dir(), "exports/dataset-7-lerobot-front+wrist-224");
        // Without cameras the JSON and the folder are what they were before cameras existed.
        let plain =
            ExportOverrides::parse(&serde_json::json!({"dataset_id": 7, "format": "lerobot"}))
                .unwrap();
        assert_eq!(
            serde_json::to_value(&plain).unwrap(),
            serde_json::json!({"dataset_id": 7, "format": "lerobot"})
        );
        for (bad, needle) in [
            (serde_json::json!(["front", "front"]), "twice"),
            (serde_json::json!(["../x"]), "a-z"),
            (serde_json::json!([""]), "a-z"),
        ] {
            let e = ExportOverrides::parse(&serde_json::json!(
                {"dataset_id": 7, "format": "hdf5", "cameras": bad}
            ))
            .unwrap_err();
            assert!(e.contains(needle), "{e}");
        }
        let e = ExportOverrides::parse(&serde_json::json!(
            {"dataset_id": 7, "format": "hdf5", "cameras": ["front"], "image_size": 4}
        ))
        .unwrap_err();
        assert!(e.contains("image_size 4"), "{e}");
        let e = ExportOverrides::parse(&serde_json::json!(
            {"dataset_id": 7, "format": "hdf5", "image_size": 64}
        ))
        .unwrap_err();
        assert!(e.contains("goes with cameras"), "{e}");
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
