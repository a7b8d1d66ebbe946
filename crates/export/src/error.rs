//! The one error type of this crate: each variant names what is wrong with the input dataset or
//! what failed while writing, in one line the CLI can print as it is.

use std::path::PathBuf;

use dexfly_core::Task;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    // The cause is part of the message and deliberately not a `source()`: `{:#}` in the CLI
    // would print it twice.
    #[error("{op} {path}: {cause}")]
    Io {
        op: &'static str,
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("{0} is not a directory or an .mcap file")]
    NotADataset(PathBuf),
    #[error("no .mcap trajectory files under {0}")]
    NoTrajectories(PathBuf),
    #[error("output {0} already exists and is not empty")]
    OutputExists(PathBuf),
    #[error("reading {path}: {cause}")]
    Read {
        path: PathBuf,
        cause: dexfly_dataset::DatasetError,
    },
    #[error(
        "{path} is a {found} trajectory but the dataset's first one is {expected}: export one task at a time"
    )]
    MixedTasks {
        path: PathBuf,
        expected: Task,
        found: Task,
    },
    #[error("{path} runs at {found} Hz but the dataset's first trajectory at {expected} Hz")]
    MixedRates {
        path: PathBuf,
        expected: f32,
        found: f32,
    },
    #[error("cameras: {0}")]
    Cameras(String),
    #[error("rendering camera frames of {path}: {cause}")]
    Render { path: PathBuf, cause: String },
    #[error("writing parquet: {0}")]
    Parquet(parquet::errors::ParquetError),
    #[error("building arrow arrays: {0}")]
    Arrow(arrow_schema::ArrowError),
    #[error("writing HDF5: {0}")]
    Hdf5(hdf5::Error),
    #[error("encoding JSON: {0}")]
    Json(serde_json::Error),
    #[error("a trajectory reader thread panicked")]
    ReaderPanicked,
    /// The dataset to import is not one, or does not fit the task's layout.
    #[error("{0}")]
    Format(dexfly_formats::FormatError),
    /// The data of a dataset to import contradict its headers or themselves.
    #[error("importing {path}: {cause}")]
    ImportData { path: PathBuf, cause: String },
    #[error("episode {index} is not a valid trajectory: {cause}")]
    ImportEpisode {
        index: usize,
        cause: dexfly_dataset::DatasetError,
    },
    #[error("{path} has {episodes} episodes (0..{episodes}), there is no episode {index}")]
    EpisodeOutOfRange {
        path: PathBuf,
        index: usize,
        episodes: usize,
    },
    #[error("{0} has no dexfly metadata naming its object: give the object id (`--object`)")]
    NoObjectId(PathBuf),
}

impl ExportError {
    pub(crate) fn io(op: &'static str, path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        ExportError::Io {
            op,
            path: path.into(),
            cause,
        }
    }
}

macro_rules! from_library_error {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        $(impl From<$ty> for ExportError {
            fn from(e: $ty) -> Self {
                ExportError::$variant(e)
            }
        })*
    };
}
from_library_error!(
    Parquet(parquet::errors::ParquetError),
    Arrow(arrow_schema::ArrowError),
    Hdf5(hdf5::Error),
    Json(serde_json::Error),
    Format(dexfly_formats::FormatError),
);

pub type Result<T, E = ExportError> = std::result::Result<T, E>;
