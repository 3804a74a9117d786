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
    /// Stopped by Ctrl-C after the write in flight; it goes on from there.
    #[error("{what} was interrupted")]
    Interrupted { what: Stopped },
}

/// What a Ctrl-C stopped, kept so that it can be resumed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Stopped {
    /// An evaluation run of the run store.
    Run(i64),
    /// A training, checkpointed at `step`.
    Training { name: String, step: usize },
    /// A collection into the store `db`, every transaction that began ended.
    Collection { db: std::path::PathBuf },
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stopped::Run(run) => write!(f, "run {run}"),
            Stopped::Training { name, step } => {
                write!(f, "training `{name}` (checkpointed at step {step})")
            }
            Stopped::Collection { db } => write!(f, "collecting into {}", db.display()),
        }
    }
}

impl ApiError {
    pub fn request(e: impl Into<Source>) -> ApiError {
        ApiError::Request(e.into())
    }

    pub fn work(e: impl Into<Source>) -> ApiError {
        ApiError::Work(e.into())
    }
}
