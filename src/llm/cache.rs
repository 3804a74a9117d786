//! Responses kept in SQLite (`DATA/llm-cache.db`), keyed by the SHA-256 of the request
//! (model, messages, temperature): a rerun of the same queries sends nothing.

use rusqlite::{Connection, OptionalExtension, params};
use sha2::{Digest, Sha256};
use std::path::Path;
use std::sync::Mutex;

/// A stored reply.
#[derive(Debug, Clone, PartialEq)]
pub struct Cached {
    pub text: String,
    pub prompt_tokens: u64,
    pub completion_tokens: u64,
}

/// The cache's columns, in order.
const COLUMNS: [&str; 7] = [
    "key",
    "model",
    "request",
    "response",
    "prompt_tokens",
    "completion_tokens",
    "created",
];

/// A cache file that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("{}: {problem}", path.display())]
pub struct CacheError {
    pub path: std::path::PathBuf,
    pub problem: String,
}

pub struct ResponseCache {
    conn: Mutex<Connection>,
}

/// The key of a request body.
pub fn key(request: &str) -> String {
    let digest = Sha256::digest(request.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

impl ResponseCache {
    /// Opens (creating if needed) the cache at `path`; a database that holds anything
    /// but this cache's table is refused, untouched.
    pub fn open(path: &Path) -> Result<ResponseCache, CacheError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            let _ = std::fs::create_dir_all(dir);
        }
        let at = |e: rusqlite::Error| CacheError {
            path: path.to_path_buf(),
            problem: e.to_string(),
        };
        let conn = Connection::open(path).map_err(at)?;
        conn.busy_timeout(crate::sqlite::BUSY_TIMEOUT).map_err(at)?;
        let tables = crate::sqlite::tables(&conn).map_err(at)?;
        let columns = crate::sqlite::columns(&conn, "responses").map_err(at)?;
        let foreign = match tables.as_slice() {
            [] => false,
            [one] if one == "responses" => columns != COLUMNS,
            _ => true,
        };
        if foreign {
            return Err(CacheError {
                path: path.to_path_buf(),
                problem: format!(
                    "not a dtzoo LLM cache (tables {}; `responses` with columns {})",
                    tables.join(", "),
                    columns.join(", ")
                ),
            });
        }
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(at)?;
        conn.execute_batch(
            "CREATE TABLE IF NOT EXISTS responses (
                key TEXT PRIMARY KEY,
                model TEXT NOT NULL,
                request TEXT NOT NULL,
                response TEXT NOT NULL,
                prompt_tokens INTEGER NOT NULL,
                completion_tokens INTEGER NOT NULL,
                created TEXT NOT NULL DEFAULT (datetime('now'))
            )",
        )
        .map_err(at)?;
        Ok(ResponseCache {
            conn: Mutex::new(conn),
        })
    }

    /// The reply stored for exactly this request.
    pub fn get(&self, request: &str) -> Option<Cached> {
        let conn = self.conn.lock().ok()?;
        conn.query_row(
            "SELECT request, response, prompt_tokens, completion_tokens FROM responses WHERE key = ?1",
            [key(request)],
            |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    Cached {
                        text: r.get(1)?,
                        prompt_tokens: r.get::<_, i64>(2)? as u64,
                        completion_tokens: r.get::<_, i64>(3)? as u64,
                    },
                ))
            },
        )
        .optional()
        .ok()
        .flatten()
        .filter(|(stored, _)| stored == request)
        .map(|(_, c)| c)
    }

    pub fn put(&self, model: &str, request: &str, reply: &Cached) -> rusqlite::Result<()> {
        let conn = self
            .conn
            .lock()
            .map_err(|_| rusqlite::Error::InvalidQuery)?;
        conn.execute(
            "INSERT OR REPLACE INTO responses (key, model, request, response, prompt_tokens, completion_tokens)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            params![
                key(request),
                model,
                request,
                reply.text,
                reply.prompt_tokens as i64,
                reply.completion_tokens as i64
            ],
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stored_reply_comes_back_for_the_same_request_only() {
        let dir = tempfile::tempdir().unwrap();
        let cache = ResponseCache::open(&dir.path().join("c.db")).unwrap();
        let reply = Cached {
            text: "ok".into(),
            prompt_tokens: 10,
            completion_tokens: 2,
        };
        cache.put("m", "{\"a\":1}", &reply).unwrap();
        assert_eq!(cache.get("{\"a\":1}"), Some(reply));
        assert_eq!(cache.get("{\"a\":2}"), None);
    }
}
