//! The one error type of this crate: each variant one line the CLI and the server print as it is.

use std::fmt;
use std::path::PathBuf;

use dexfly_core::Task;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FormatError {
    #[error(
        "{0} is not a dataset: expected a LeRobot v3.0 directory (with meta/info.json) or a robomimic .hdf5/.h5 file"
    )]
    NotADataset(PathBuf),
    #[error("{path}: codebase_version {found:?}, only LeRobot {supported} is supported")]
    UnsupportedVersion {
        path: PathBuf,
        found: String,
        supported: &'static str,
    },
    /// The file exists but cannot be read as its format (I/O, JSON syntax, libhdf5).
    #[error("reading {path}: {cause}")]
    Unreadable { path: PathBuf, cause: String },
    /// The first feature (in the order the checks run) that does not fit the task's layout.
    #[error("{feature}: {message}")]
    Mismatch { feature: String, message: String },
    /// Nothing in the file tells tasks with the same layout apart (lift and handover).
    #[error("the dataset fits the layouts of {}: name its task", TaskList(.candidates))]
    AmbiguousTask { candidates: Vec<Task> },
}

impl FormatError {
    /// The feature an error is about (`codebase_version` for an unsupported version).
    pub fn feature(&self) -> Option<&str> {
        match self {
            FormatError::Mismatch { feature, .. } => Some(feature),
            FormatError::UnsupportedVersion { .. } => Some("codebase_version"),
            _ => None,
        }
    }

    pub(crate) fn unreadable(path: impl Into<PathBuf>, cause: impl fmt::Display) -> Self {
        FormatError::Unreadable {
            path: path.into(),
            cause: cause.to_string(),
        }
    }

    pub(crate) fn mismatch(feature: impl Into<String>, message: impl Into<String>) -> Self {
        FormatError::Mismatch {
            feature: feature.into(),
            message: message.into(),
        }
    }
}

struct TaskList<'a>(&'a [Task]);

impl fmt::Display for TaskList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, t) in self.0.iter().enumerate() {
            match i {
                0 => {}
                _ if i + 1 == self.0.len() => f.write_str(" and ")?,
                _ => f.write_str(", ")?,
            }
            write!(f, "{t}")?;
        }
        Ok(())
    }
}

pub type Result<T, E = FormatError> = std::result::Result<T, E>;
