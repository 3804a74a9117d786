//! The store's SQLite schema, and opening a file as a store.
//!
//! - `schema_version(version)`: one row; a store of another version is refused.
//! - `meta(key, value)`: recipe (name and text), expert, context K, observation size.
//! - `instances`: one row per recipe instance, solved or failed (with its reason).
//! - `trajectories`: one row per agent of a solved instance: its actions, step events
//!   and packed observations as blobs, one entry per step.

use rusqlite::{Connection, OpenFlags, OptionalExtension, params};
use std::path::{Path, PathBuf};
use thiserror::Error;

pub const SCHEMA_VERSION: i64 = 1;

const SCHEMA: &str = "
CREATE TABLE schema_version (version INTEGER NOT NULL);
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE instances (
    id INTEGER PRIMARY KEY,
    key TEXT NOT NULL UNIQUE,
    name TEXT NOT NULL,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    agents INTEGER NOT NULL,
    obstacles INTEGER NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('solved', 'failed')),
    reason TEXT,
    expert TEXT NOT NULL,
    soc INTEGER,
    makespan INTEGER,
    runtime_ms REAL,
    steps INTEGER NOT NULL DEFAULT 0,
    success INTEGER NOT NULL DEFAULT 0,
    instance TEXT NOT NULL
);
CREATE TABLE trajectories (
    id INTEGER PRIMARY KEY,
    instance_id INTEGER NOT NULL REFERENCES instances(id),
    agent INTEGER NOT NULL,
    length INTEGER NOT NULL,
    actions BLOB NOT NULL,
    events BLOB NOT NULL,
    observations BLOB NOT NULL,
    UNIQUE (instance_id, agent)
);
";

/// Relabelled stores only (`collect --from-run`): the episode step at which an
/// instance's state was taken, so its chunks carry the timesteps the DT saw there.
/// A store without the table (or an instance without a row) starts at step 0.
pub const OFFSETS: &str = "
CREATE TABLE IF NOT EXISTS offsets (
    instance_id INTEGER PRIMARY KEY REFERENCES instances(id),
    first_step INTEGER NOT NULL
);
";

/// Whether the store has an `offsets` table.
pub fn has_offsets(conn: &Connection, path: &Path) -> Result<bool, StoreError> {
    conn.query_row(
        "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'offsets'",
        [],
        |r| r.get::<_, i64>(0),
    )
    .map(|n| n > 0)
    .at(path)
}

#[derive(Debug, Error)]
pub enum StoreError {
    #[error("{}: {problem}", path.display())]
    Bad { path: PathBuf, problem: String },
    #[error("{}: {source}", path.display())]
    Sqlite {
        path: PathBuf,
        source: rusqlite::Error,
    },
}

impl StoreError {
    pub fn bad(path: &Path, problem: impl Into<String>) -> StoreError {
        StoreError::Bad {
            path: path.to_path_buf(),
            problem: problem.into(),
        }
    }
}

/// Wraps SQLite errors with the store's file name.
pub trait Context<T> {
    fn at(self, path: &Path) -> Result<T, StoreError>;
}

impl<T> Context<T> for rusqlite::Result<T> {
    fn at(self, path: &Path) -> Result<T, StoreError> {
        self.map_err(|source| StoreError::Sqlite {
            path: path.to_path_buf(),
            source,
        })
    }
}

fn tune(conn: &Connection, path: &Path) -> Result<(), StoreError> {
    // WAL: a reader never waits for the writer, and a transaction is all or nothing
    // even if the process is killed (NORMAL sync is durable against that).
    conn.pragma_update(None, "journal_mode", "WAL").at(path)?;
    conn.pragma_update(None, "synchronous", "NORMAL").at(path)?;
    conn.busy_timeout(std::time::Duration::from_secs(30))
        .at(path)?;
    Ok(())
}

/// A new, empty store at `path` (which must not exist).
pub fn create(path: &Path, meta: &[(&str, String)]) -> Result<Connection, StoreError> {
    let conn = Connection::open(path).at(path)?;
    tune(&conn, path)?;
    conn.execute_batch(SCHEMA).at(path)?;
    conn.execute(
        "INSERT INTO schema_version (version) VALUES (?1)",
        params![SCHEMA_VERSION],
    )
    .at(path)?;
    for (k, v) in meta {
        conn.execute(
            "INSERT INTO meta (key, value) VALUES (?1, ?2)",
            params![k, v],
        )
        .at(path)?;
    }
    Ok(conn)
}

/// Opens an existing store, checking that it is one, of this schema version.
pub fn open(path: &Path, read_only: bool) -> Result<Connection, StoreError> {
    if !path.is_file() {
        return Err(StoreError::bad(path, "no such store"));
    }
    let flags = if read_only {
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX
    } else {
        OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX
    };
    let conn = Connection::open_with_flags(path, flags).at(path)?;
    let version: Option<i64> = conn
        .query_row("SELECT version FROM schema_version", [], |r| r.get(0))
        .optional()
        .map_err(|e| StoreError::bad(path, format!("not a dtzoo trajectory store ({e})")))?;
    match version {
        Some(SCHEMA_VERSION) => {}
        Some(v) => {
            return Err(StoreError::bad(
                path,
                format!(
                    "written by store schema version {v}; this dtzoo reads version {SCHEMA_VERSION}"
                ),
            ));
        }
        None => {
            return Err(StoreError::bad(
                path,
                "not a dtzoo trajectory store (no schema version)",
            ));
        }
    }
    if !read_only {
        tune(&conn, path)?;
    }
    Ok(conn)
}

/// A value of the `meta` table.
pub fn meta(conn: &Connection, path: &Path, key: &str) -> Result<Option<String>, StoreError> {
    conn.query_row("SELECT value FROM meta WHERE key = ?1", params![key], |r| {
        r.get(0)
    })
    .optional()
    .at(path)
}

/// A required numeric `meta` value.
pub fn meta_usize(conn: &Connection, path: &Path, key: &str) -> Result<usize, StoreError> {
    meta(conn, path, key)?
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| StoreError::bad(path, format!("meta `{key}` is missing or not a number")))
}
