//! What the library's entry points fail with.

use std::error::Error;

type Source = Box<dyn Error + Send + Sync>;

/// Why a request could not be done.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The request cannot be done as asked: a model, preset, suite, option or run that
    /// does not exist or does not fit (the CLI's exit 2).
    #[error("{0}")]
    Request(Source),
    /// The work itself failed (exit 1).
    #[error("{0}")]
    Work(Source),
    /// Stopped by Ctrl-C after the write in flight; the run goes on from there.
    #[error("run {run} was interrupted")]
    Interrupted { run: i64 },
}

impl ApiError {
    pub fn request(e: impl Into<Source>) -> ApiError {
        ApiError::Request(e.into())
    }

    pub fn work(e: impl Into<Source>) -> ApiError {
        ApiError::Work(e.into())
    }
}
