//! The store's SQLite schema, and opening a file as a store.
//!
//! - `schema_version(version)`: one row; a store of another version is refused.
//! - `meta(key, value)`: recipe (name and text), expert, context K, observation size.
//! - `instances`: one row per recipe instance, solved or failed (with its reason).
//! - `trajectories`: one row per agent of a solved instance: its actions, step events
//!   and packed observations as blobs, one entry per step, and their SHA-256 (`digest`,
//!   see [`super::digest`]), the digests also in an index of their own, so that the
//!   fingerprint reads a few MB instead of every row's blobs.
//!
//! Version 1 had no `digest`; opening such a store adds the column and fills it, in
//! one transaction, and marks the store version 2.

use rusqlite::{Connection, OpenFlags, OptionalExtension, params};
use std::path::{Path, PathBuf};
use thiserror::Error;

pub const SCHEMA_VERSION: i64 = 2;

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
    digest BLOB NOT NULL,
    UNIQUE (instance_id, agent)
);
CREATE INDEX trajectories_digest ON trajectories (instance_id, agent, digest);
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

/// The SQL of an instance's first step: its column (the instances' alias is `i`) and
/// the join that brings it, or `0` and no join in a store without offsets.
pub fn first_step_sql(
    conn: &Connection,
    path: &Path,
) -> Result<(&'static str, &'static str), StoreError> {
    Ok(if has_offsets(conn, path)? {
        (
            "coalesce(o.first_step, 0)",
            "LEFT JOIN offsets o ON o.instance_id = i.id",
        )
    } else {
        ("0", "")
    })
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
    /// Stopped by Ctrl-C; every transaction that began has ended.
    #[error("{}: interrupted", path.display())]
    Interrupted { path: PathBuf },
    /// No room or no permission to write; the failed transaction left nothing behind.
    #[error(transparent)]
    Disk(#[from] crate::disk::DiskError),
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
        self.map_err(
            |source| match crate::disk::DiskError::sqlite(path, &source) {
                Some(disk) => StoreError::Disk(disk),
                None => StoreError::Sqlite {
                    path: path.to_path_buf(),
                    source,
                },
            },
        )
    }
}

fn tune(conn: &Connection, path: &Path) -> Result<(), StoreError> {
    // Another process may hold the store (two `collect`s on one file): wait for it.
    conn.busy_timeout(crate::sqlite::BUSY_TIMEOUT).at(path)?;
    // WAL: a reader never waits for the writer, and a transaction is all or nothing
    // even if the process is killed (NORMAL sync is durable against that).
    conn.pragma_update(None, "journal_mode", "WAL").at(path)?;
    conn.pragma_update(None, "synchronous", "NORMAL").at(path)?;
    conn.pragma_update(None, "foreign_keys", "ON").at(path)?;
    Ok(())
}

/// A new store at `path` with `meta`. It is made whole under a temporary name and
/// linked into place, so no process ever opens a store half made; where another
/// process linked its store first (two `collect`s started at once), that store is
/// opened instead and its meta is left as it is, for the caller to compare.
pub fn create(path: &Path, meta: &[(&str, String)]) -> Result<Connection, StoreError> {
    let tmp = PathBuf::from(format!("{}.new-{}", path.display(), std::process::id()));
    let fail = |e: std::io::Error| StoreError::bad(path, e.to_string());
    remove_files(&tmp)?;
    let made = fill_new(&tmp, meta).and_then(|()| match std::fs::hard_link(&tmp, path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
        // A file system without hard links: a rename, which only this race could clobber.
        Err(_) if !path.exists() => std::fs::rename(&tmp, path).map_err(fail),
        Err(e) => Err(fail(e)),
    });
    remove_files(&tmp)?;
    made?;
    open(path, false)
}

/// Writes the schema and `meta` into a new file and closes it (WAL folded in).
fn fill_new(path: &Path, meta: &[(&str, String)]) -> Result<(), StoreError> {
    let mut conn = Connection::open(path).at(path)?;
    tune(&conn, path)?;
    let tx = conn.transaction().at(path)?;
    tx.execute_batch(SCHEMA).at(path)?;
    tx.execute(
        "INSERT INTO schema_version (version) VALUES (?1)",
        params![SCHEMA_VERSION],
    )
    .at(path)?;
    for (k, v) in meta {
        tx.execute(
            "INSERT INTO meta (key, value) VALUES (?1, ?2)",
            params![k, v],
        )
        .at(path)?;
    }
    tx.commit().at(path)?;
    conn.close().map_err(|(_, source)| StoreError::Sqlite {
        path: path.to_path_buf(),
        source,
    })
}

/// Removes a store file and its WAL and shared-memory files, where they exist.
pub fn remove_files(path: &Path) -> Result<(), StoreError> {
    for suffix in ["", "-wal", "-shm"] {
        let p = PathBuf::from(format!("{}{suffix}", path.display()));
        match std::fs::remove_file(&p) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(StoreError::bad(&p, e.to_string()));
            }
            _ => {}
        }
    }
    Ok(())
}

/// Opens an existing store, checking that it is one, of this schema version (an older
/// version is migrated first, which needs write access).
pub fn open(path: &Path, read_only: bool) -> Result<Connection, StoreError> {
    if !path.is_file() {
        return Err(StoreError::bad(path, "no such store"));
    }
    if version(&connect(path, true)?, path)? < SCHEMA_VERSION {
        migrate(path)?;
    }
    let conn = connect(path, read_only)?;
    match version(&conn, path)? {
        SCHEMA_VERSION => {}
        v => {
            return Err(StoreError::bad(
                path,
                format!(
                    "written by store schema version {v}; this dtzoo reads version {SCHEMA_VERSION}"
                ),
            ));
        }
    }
    if read_only {
        conn.pragma_update(None, "foreign_keys", "ON").at(path)?;
    } else {
        tune(&conn, path)?;
    }
    Ok(conn)
}

fn connect(path: &Path, read_only: bool) -> Result<Connection, StoreError> {
    let flags = if read_only {
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX
    } else {
        OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX
    };
    Connection::open_with_flags(path, flags).at(path)
}

fn version(conn: &Connection, path: &Path) -> Result<i64, StoreError> {
    conn.query_row("SELECT version FROM schema_version", [], |r| r.get(0))
        .optional()
        .map_err(|e| StoreError::bad(path, format!("not a dtzoo trajectory store ({e})")))?
        .ok_or_else(|| StoreError::bad(path, "not a dtzoo trajectory store (no schema version)"))
}

/// Brings a store of an older schema version to this one, in one transaction (a second
/// process that migrates at the same time waits, then finds nothing to do).
fn migrate(path: &Path) -> Result<(), StoreError> {
    let mut conn = connect(path, false).map_err(|e| {
        StoreError::bad(
            path,
            format!("an older store schema; migrating it needs write access ({e})"),
        )
    })?;
    tune(&conn, path)?;
    let tx = conn
        .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
        .at(path)?;
    if version(&tx, path)? == 1 {
        tx.execute_batch("ALTER TABLE trajectories ADD COLUMN digest BLOB;")
            .at(path)?;
        super::digest::fill(&tx, path)?;
        tx.execute_batch(
            "CREATE INDEX trajectories_digest ON trajectories (instance_id, agent, digest);",
        )
        .at(path)?;
        tx.execute("UPDATE schema_version SET version = 2", [])
            .at(path)?;
    }
    tx.commit().at(path)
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
