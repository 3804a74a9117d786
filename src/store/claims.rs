//! Which instances a `collect` is solving, so that a second `collect` on the same store
//! (without `--shard`) takes others instead of solving the same ones. A claim names its
//! process; a claim whose process is gone (on this machine), or older than the lease
//! (from another machine sharing the folder), is taken over.

use super::schema::{Context, StoreError};
use rusqlite::{Connection, OptionalExtension, params};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

const TABLE: &str = "CREATE TABLE IF NOT EXISTS claims (
    key TEXT PRIMARY KEY,
    owner TEXT NOT NULL,
    claimed_at INTEGER NOT NULL
)";

/// The claims of one process on one store.
pub(super) struct Claims {
    conn: Mutex<Connection>,
    path: PathBuf,
    owner: Owner,
    /// Seconds after which another machine's claim is taken over.
    lease: i64,
}

impl Claims {
    /// Opens the store's claims (creating their table); `lease_s` bounds how long a
    /// claim from another machine holds.
    pub fn open(path: &Path, lease_s: f64) -> Result<Claims, StoreError> {
        let conn = super::schema::open(path, false)?;
        conn.execute_batch(TABLE).at(path)?;
        Ok(Claims {
            conn: Mutex::new(conn),
            path: path.to_path_buf(),
            owner: Owner::me(),
            lease: lease_s.ceil() as i64,
        })
    }

    /// Whether this process should solve `key`: not stored yet, and not claimed by a
    /// live process. Claims it if so.
    pub fn take(&self, key: &str) -> Result<bool, StoreError> {
        let mut conn = self.conn.lock().unwrap_or_else(|e| e.into_inner());
        let tx = conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
            .at(&self.path)?;
        let stored: Option<i64> = tx
            .query_row("SELECT 1 FROM instances WHERE key = ?1", [key], |r| {
                r.get(0)
            })
            .optional()
            .at(&self.path)?;
        if stored.is_some() {
            return Ok(false);
        }
        let claim: Option<(String, i64)> = tx
            .query_row(
                "SELECT owner, claimed_at FROM claims WHERE key = ?1",
                [key],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()
            .at(&self.path)?;
        let now = now_s();
        if let Some((owner, at)) = claim {
            let mine = owner == self.owner.0;
            if !mine && Owner(owner).alive(now - at, self.lease) {
                return Ok(false);
            }
        }
        tx.execute(
            "INSERT INTO claims (key, owner, claimed_at) VALUES (?1, ?2, ?3)
             ON CONFLICT (key) DO UPDATE SET owner = excluded.owner, claimed_at = excluded.claimed_at",
            params![key, self.owner.0, now],
        )
        .at(&self.path)?;
        tx.commit().at(&self.path)?;
        Ok(true)
    }

    /// Drops this process's claims (those it wrote go with their instance's write).
    pub fn release(&self) -> Result<(), StoreError> {
        let conn = self.conn.lock().unwrap_or_else(|e| e.into_inner());
        conn.execute("DELETE FROM claims WHERE owner = ?1", [&self.owner.0])
            .at(&self.path)?;
        Ok(())
    }
}

/// Drops `key`'s claim inside the transaction that writes its instance (the table is
/// there: [`Claims::open`] made it before anything was solved).
pub(super) fn settle(tx: &rusqlite::Transaction<'_>, key: &str) -> rusqlite::Result<()> {
    tx.execute("DELETE FROM claims WHERE key = ?1", [key])?;
    Ok(())
}

/// `host:pid:start`, where start is the process's start time (so a later process with
/// the same pid is not taken for it).
#[derive(Debug, Clone, PartialEq)]
struct Owner(String);

impl Owner {
    fn me() -> Owner {
        let pid = std::process::id();
        Owner(format!("{}:{pid}:{}", host(), start_of(pid).unwrap_or(0)))
    }

    /// Whether the process behind this claim may still be solving it: on this machine,
    /// whether it runs; from another, whether the claim is younger than the lease.
    fn alive(&self, age_s: i64, lease_s: i64) -> bool {
        let mut parts = self.0.rsplitn(3, ':');
        let (start, pid, host_name) = (parts.next(), parts.next(), parts.next());
        let pid = pid.and_then(|p| p.parse::<u32>().ok());
        match (host_name, pid, start.and_then(|s| s.parse::<u64>().ok())) {
            (Some(h), Some(pid), Some(start)) if h == host() && start > 0 => {
                start_of(pid) == Some(start)
            }
            _ => age_s < lease_s,
        }
    }
}

/// This machine's name, read once.
fn host() -> &'static str {
    static HOST: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    HOST.get_or_init(|| {
        std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map(|h| h.trim().to_string())
            .unwrap_or_else(|_| "unknown".into())
    })
}

/// A process's start time in clock ticks since boot (`/proc/PID/stat`, field 22), where
/// the system says.
fn start_of(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) may hold spaces: count from its closing parenthesis.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

fn now_s() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_is_alive_and_a_gone_one_is_not() {
        let me = Owner::me();
        assert!(me.alive(1_000_000, 10), "{me:?}");
        // A pid that cannot be running (above Linux's pid_max), on this machine.
        let gone = Owner(format!("{}:4194305:12345", host()));
        assert!(!gone.alive(0, 10));
        // Another machine's claim holds for its lease only.
        let far = Owner("elsewhere:1:99".into());
        assert!(far.alive(5, 10));
        assert!(!far.alive(11, 10));
    }

    #[test]
    fn a_live_claim_is_not_taken_and_a_stale_one_is() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.db");
        let conn = Connection::open(&path).unwrap();
        conn.execute_batch(&format!(
            "CREATE TABLE schema_version (version INTEGER NOT NULL);
             INSERT INTO schema_version VALUES ({});
             CREATE TABLE instances (key TEXT PRIMARY KEY);",
            super::super::schema::SCHEMA_VERSION
        ))
        .unwrap();
        conn.execute_batch(TABLE).unwrap();
        let claims = Claims::open(&path, 60.0).unwrap();
        assert!(claims.take("a").unwrap(), "free");
        assert!(claims.take("a").unwrap(), "its own");
        conn.execute(
            "INSERT INTO claims VALUES ('b', ?1, ?2)",
            params![
                format!("{}:1:{}", host(), start_of(1).unwrap_or(1)),
                now_s()
            ],
        )
        .unwrap();
        if start_of(1).is_some() {
            assert!(!claims.take("b").unwrap(), "held by a live process (pid 1)");
        }
        conn.execute(
            "INSERT INTO claims VALUES ('c', ?1, ?2)",
            params![format!("{}:4194305:7", host()), now_s()],
        )
        .unwrap();
        assert!(claims.take("c").unwrap(), "its process is gone");
        conn.execute("INSERT INTO instances VALUES ('d')", [])
            .unwrap();
        assert!(!claims.take("d").unwrap(), "stored already");
        claims.release().unwrap();
        let left: i64 = conn
            .query_row("SELECT count(*) FROM claims", [], |r| r.get(0))
            .unwrap();
        assert_eq!(
            left,
            i64::from(start_of(1).is_some()),
            "only pid 1's claim is left"
        );
    }
}
