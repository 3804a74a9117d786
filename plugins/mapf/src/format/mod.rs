//! File formats: dtzoo's JSON (instances, actions, solutions), MovingAI `.map`/`.scen`,
//! and POGEMA's `maps.yaml`. Readers never panic; every error names what is wrong.

mod error;
pub mod json;
pub mod movingai;
pub mod pogema;
pub mod scenarios;

pub use error::{FileError, FormatError};

use std::path::Path;

/// Reads a whole file, naming it in the error.
pub(crate) fn read_text(path: &Path) -> Result<String, FileError> {
    std::fs::read_to_string(path).map_err(|e| FileError::new(path, FormatError::Io(e)))
}

/// Writes a whole file, naming it in the error.
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), FileError> {
    std::fs::write(path, text).map_err(|e| FileError::new(path, FormatError::Io(e)))
}
