//! The formats a dataset is exported to (besides its own MCAP files).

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_and_their_alias_parse() {
        assert_eq!("lerobot".parse(), Ok(ExportFormat::LeRobot));
        assert_eq!("robomimic".parse(), Ok(ExportFormat::Hdf5));
        assert_eq!(ExportFormat::Hdf5.to_string(), "hdf5");
        let e = "csv".parse::<ExportFormat>().unwrap_err().to_string();
        assert_eq!(e, "unknown export format `csv` (one of: lerobot, hdf5)");
    }
}
