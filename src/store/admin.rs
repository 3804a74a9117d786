//! `dtzoo store stats` and `dtzoo store merge`.

use super::schema::{self, Context, StoreError};
use rusqlite::params;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Serialize)]
pub struct StoreStats {
    pub db: PathBuf,
    pub schema_version: i64,
    pub recipe: String,
    pub experts: Vec<String>,
    pub instances: u64,
    pub solved: u64,
    pub failed: u64,
    /// Failed instances by reason (the reason's first words).
    pub failures: BTreeMap<String, u64>,
    /// Solved instances whose search the time limit ended (not a work limit): their
    /// plans depend on the speed of the machine that collected them.
    pub stopped_by_time: u64,
    pub trajectories: u64,
    /// Chunks of `context` steps.
    pub chunks: u64,
    pub context: usize,
    /// Agent-steps.
    pub steps: u64,
    pub obs_size: usize,
    pub bytes: u64,
    /// A content hash of the trajectories ([`super::digest`]).
    pub fingerprint: String,
}

pub fn stats(path: &Path) -> Result<StoreStats, StoreError> {
    let conn = schema::open(path, true)?;
    let context = schema::meta_usize(&conn, path, "context")?;
    let obs_size = schema::meta_usize(&conn, path, "obs_size")?;
    let recipe = schema::meta(&conn, path, "recipe_name")?.unwrap_or_default();
    let count = |sql: &str| -> Result<u64, StoreError> {
        conn.query_row(sql, [], |r| r.get::<_, i64>(0))
            .at(path)
            .map(|v| v as u64)
    };
    let (instances, solved) = (
        count("SELECT COUNT(*) FROM instances")?,
        count("SELECT COUNT(*) FROM instances WHERE status = 'solved'")?,
    );
    let stopped_by_time = conn
        .query_row(
            "SELECT COUNT(*) FROM instances WHERE status = 'solved' AND reason = ?1",
            params![super::collect::STOPPED_BY_TIME],
            |r| r.get::<_, i64>(0),
        )
        .at(path)? as u64;
    let (trajectories, steps, chunks): (i64, i64, i64) = conn
        .query_row(
            "SELECT COUNT(*), COALESCE(SUM(length), 0), COALESCE(SUM((length + ?1 - 1) / ?1), 0) FROM trajectories",
            params![context as i64],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
        )
        .at(path)?;
    let experts = experts(&conn, path)?;
    let failures = failures(&conn, path)?;
    let bytes = ["", "-wal"]
        .iter()
        .filter_map(|s| std::fs::metadata(format!("{}{s}", path.display())).ok())
        .map(|m| m.len())
        .sum();
    Ok(StoreStats {
        db: path.to_path_buf(),
        schema_version: schema::SCHEMA_VERSION,
        recipe,
        experts,
        instances,
        solved,
        failed: instances - solved,
        failures,
        stopped_by_time,
        trajectories: trajectories as u64,
        chunks: chunks as u64,
        context,
        steps: steps as u64,
        obs_size,
        bytes,
        fingerprint: super::digest::fingerprint(&conn, path)?,
    })
}

/// The experts that solved its instances (the recipe's one for an empty store), sorted.
fn experts(conn: &rusqlite::Connection, path: &Path) -> Result<Vec<String>, StoreError> {
    let mut stmt = conn
        .prepare("SELECT DISTINCT expert FROM instances")
        .at(path)?;
    let mut experts: Vec<String> = stmt
        .query_map([], |r| r.get(0))
        .at(path)?
        .collect::<Result<_, _>>()
        .at(path)?;
    if experts.is_empty() {
        experts.extend(schema::meta(conn, path, "expert")?);
    }
    experts.sort();
    Ok(experts)
}

/// Failed instances counted by their reason's first six words.
fn failures(conn: &rusqlite::Connection, path: &Path) -> Result<BTreeMap<String, u64>, StoreError> {
    let mut failures = BTreeMap::new();
    let mut stmt = conn
        .prepare("SELECT reason FROM instances WHERE status = 'failed'")
        .at(path)?;
    for reason in stmt
        .query_map([], |r| r.get::<_, Option<String>>(0))
        .at(path)?
    {
        let reason = reason.at(path)?.unwrap_or_default();
        let head: String = reason
            .split_whitespace()
            .take(6)
            .collect::<Vec<_>>()
            .join(" ");
        *failures.entry(head).or_insert(0) += 1;
    }
    Ok(failures)
}

/// The store's fingerprint: a content hash of its trajectories ([`super::digest`]).
pub fn fingerprint(path: &Path) -> Result<String, StoreError> {
    let conn = schema::open(path, true)?;
    super::digest::fingerprint(&conn, path)
}

#[derive(Debug, Clone, Serialize)]
pub struct MergeReport {
    pub out: PathBuf,
    pub inputs: usize,
    pub instances: u64,
    /// Instances found in more than one input (kept once).
    pub duplicates: u64,
}

/// Meta values that all parts must share.
const SHARED_META: [&str; 6] = [
    "recipe_name",
    "recipe",
    "context",
    "obs_size",
    "max_steps",
    "trim_after_arrival",
];

/// Joins the stores `inputs` (parts of one recipe, e.g. `--shard` runs) into `out`.
pub fn merge(out: &Path, inputs: &[PathBuf], force: bool) -> Result<MergeReport, StoreError> {
    let Some(first) = inputs.first() else {
        return Err(StoreError::bad(out, "no stores to merge"));
    };
    if out.exists() && !force {
        return Err(StoreError::bad(
            out,
            "exists already; give --force to replace it",
        ));
    }
    if inputs.iter().any(|i| i == out) {
        return Err(StoreError::bad(out, "is also one of the inputs"));
    }
    let mut meta: Vec<(&str, String)> = Vec::new();
    let mut experts: Vec<String> = Vec::new();
    {
        let conn = schema::open(first, true)?;
        for key in SHARED_META {
            meta.push((
                key,
                schema::meta(&conn, first, key)?
                    .ok_or_else(|| StoreError::bad(first, format!("no `{key}` in meta")))?,
            ));
        }
    }
    for input in inputs {
        let conn = schema::open(input, true)?;
        if schema::has_offsets(&conn, input)? {
            return Err(StoreError::bad(
                input,
                "a relabelled store (collect --from-run): relabel every run into one store instead",
            ));
        }
        for (key, want) in &meta {
            if schema::meta(&conn, input, key)?.as_deref() != Some(want.as_str()) {
                return Err(StoreError::bad(
                    input,
                    format!(
                        "its `{key}` differs from {}'s: not parts of one recipe",
                        first.display()
                    ),
                ));
            }
        }
        if let Some(e) = schema::meta(&conn, input, "expert")?
            && !experts.contains(&e)
        {
            experts.push(e);
        }
    }
    // Into a file beside `out`, renamed over it once whole: a failed or killed merge
    // leaves `out` as it was.
    let partial = PathBuf::from(format!("{}.partial", out.display()));
    schema::remove_files(&partial)?;
    meta.push(("expert", experts.join(",")));
    meta.push((
        "merged_from",
        inputs
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join("\n"),
    ));
    let (instances, duplicates) = merge_into(&partial, &meta, inputs)?;
    crate::fault::point("merge:partial");
    schema::remove_files(out)?;
    std::fs::rename(&partial, out).map_err(|e| StoreError::bad(out, e.to_string()))?;
    Ok(MergeReport {
        out: out.to_path_buf(),
        inputs: inputs.len(),
        instances,
        duplicates,
    })
}

/// Writes the merged store to `out` and closes it (its WAL folded in); returns its
/// instances and the duplicates left out.
fn merge_into(
    out: &Path,
    meta: &[(&str, String)],
    inputs: &[PathBuf],
) -> Result<(u64, u64), StoreError> {
    let mut conn = schema::create(out, meta)?;
    let mut duplicates = 0;
    for input in inputs {
        conn.execute(
            "ATTACH DATABASE ?1 AS part",
            params![input.display().to_string()],
        )
        .at(out)?;
        let tx = conn.transaction().at(out)?;
        let total: i64 = tx
            .query_row("SELECT COUNT(*) FROM part.instances", [], |r| r.get(0))
            .at(out)?;
        tx.execute_batch(
            "CREATE TEMP TABLE fresh AS SELECT key FROM part.instances WHERE key NOT IN (SELECT key FROM main.instances);
             INSERT INTO main.instances (key, name, width, height, agents, obstacles, status, reason, expert, soc, makespan,
                                         runtime_ms, steps, success, instance)
                 SELECT key, name, width, height, agents, obstacles, status, reason, expert, soc, makespan, runtime_ms, steps,
                        success, instance FROM part.instances WHERE key IN (SELECT key FROM fresh) ORDER BY id;
             INSERT INTO main.trajectories (instance_id, agent, length, actions, events, observations, digest)
                 SELECT m.id, t.agent, t.length, t.actions, t.events, t.observations, t.digest
                 FROM part.trajectories t JOIN part.instances s ON t.instance_id = s.id JOIN main.instances m ON m.key = s.key
                 WHERE s.key IN (SELECT key FROM fresh) ORDER BY t.id;",
        )
        .at(out)?;
        let fresh: i64 = tx
            .query_row("SELECT COUNT(*) FROM fresh", [], |r| r.get(0))
            .at(out)?;
        tx.execute_batch("DROP TABLE fresh;").at(out)?;
        tx.commit().at(out)?;
        conn.execute("DETACH DATABASE part", []).at(out)?;
        duplicates += (total - fresh) as u64;
    }
    let instances: i64 = conn
        .query_row("SELECT COUNT(*) FROM instances", [], |r| r.get(0))
        .at(out)?;
    conn.pragma_update(None, "journal_mode", "DELETE").at(out)?;
    conn.close().map_err(|(_, e)| StoreError::Sqlite {
        path: out.to_path_buf(),
        source: e,
    })?;
    Ok((instances as u64, duplicates))
}
