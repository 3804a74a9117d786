use crate::grid::GridError;
use crate::instance::InstanceError;
use std::fmt;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// What is wrong with the content of a file.
#[derive(Debug, Error)]
pub enum FormatError {
    #[error("{0}")]
    Io(std::io::Error),
    #[error("not valid JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("grid: {0}")]
    Grid(#[from] GridError),
    #[error("{0}")]
    Instance(#[from] InstanceError),
    /// A field or line with a bad value: `at` says where (`actions[3][1]`, `line 7`).
    #[error("{at}: {problem}")]
    Bad { at: String, problem: String },
}

impl FormatError {
    pub(crate) fn bad(at: impl fmt::Display, problem: impl fmt::Display) -> FormatError {
        FormatError::Bad {
            at: at.to_string(),
            problem: problem.to_string(),
        }
    }
}

/// A [`FormatError`] in a named file.
#[derive(Debug, Error)]
#[error("{}: {error}", path.display())]
pub struct FileError {
    pub path: PathBuf,
    pub error: FormatError,
}

impl FileError {
    pub fn new(path: &Path, error: FormatError) -> FileError {
        FileError {
            path: path.to_path_buf(),
            error,
        }
    }
}
