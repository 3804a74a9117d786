//! What a store holds, as a hash: each trajectory's SHA-256 is written beside it when it
//! is stored, and the store's fingerprint hashes those digests in (instance, agent)
//! order. Two stores share a fingerprint exactly when they hold the same trajectories,
//! however they were collected or merged, and no `train` rereads the blobs to know it.

use super::schema::{self, Context, StoreError};
use rusqlite::{Connection, params};
use sha2::{Digest, Sha256};
use std::path::Path;

/// The parts of a trajectory that training reads.
pub struct Parts<'a> {
    pub key: &'a str,
    pub first_step: u32,
    pub agent: u32,
    pub actions: &'a [u8],
    pub events: &'a [u8],
    pub observations: &'a [u8],
}

/// A trajectory's digest: its instance's key, the step its instance starts at, the
/// agent and its blobs, each field length-prefixed so that no two differ in one way only.
pub fn trajectory(p: &Parts) -> [u8; 32] {
    let mut h = Sha256::new();
    for field in [p.key.as_bytes(), p.actions, p.events, p.observations] {
        h.update((field.len() as u64).to_le_bytes());
        h.update(field);
    }
    h.update(p.first_step.to_le_bytes());
    h.update(p.agent.to_le_bytes());
    h.finalize().into()
}

/// The store's fingerprint (64 hex digits): its window, context and every trajectory's
/// digest in (instance key, agent) order.
pub fn fingerprint(conn: &Connection, path: &Path) -> Result<String, StoreError> {
    let mut h = Sha256::new();
    h.update(b"dtzoo-store-fingerprint-v2\0");
    for key in ["context", "obs_size"] {
        h.update(schema::meta_usize(conn, path, key)?.to_le_bytes());
    }
    let mut stmt = conn
        .prepare(
            "SELECT t.digest FROM trajectories t JOIN instances i ON i.id = t.instance_id
             ORDER BY i.key, t.agent",
        )
        .at(path)?;
    let mut rows = stmt.query([]).at(path)?;
    while let Some(row) = rows.next().at(path)? {
        let digest: Option<Vec<u8>> = row.get(0).at(path)?;
        match digest {
            Some(d) if d.len() == 32 => h.update(&d),
            _ => return Err(StoreError::bad(path, "a trajectory without its digest")),
        }
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// Fills in the digest of every trajectory (the migration from schema version 1).
pub fn fill(conn: &Connection, path: &Path) -> Result<u64, StoreError> {
    let (first_step, join) = schema::first_step_sql(conn, path)?;
    let sql = format!(
        "SELECT t.id, i.key, {first_step}, t.agent, t.actions, t.events, t.observations
         FROM trajectories t JOIN instances i ON i.id = t.instance_id {join}"
    );
    let mut select = conn.prepare(&sql).at(path)?;
    let mut update = conn
        .prepare("UPDATE trajectories SET digest = ?1 WHERE id = ?2")
        .at(path)?;
    let mut rows = select.query([]).at(path)?;
    let mut n = 0;
    while let Some(r) = rows.next().at(path)? {
        let (id, key, first_step, agent): (i64, String, u32, u32) = (
            r.get(0).at(path)?,
            r.get(1).at(path)?,
            r.get(2).at(path)?,
            r.get(3).at(path)?,
        );
        let blob = |i| {
            r.get_ref(i)
                .and_then(|v| Ok(v.as_blob()?.to_vec()))
                .at(path)
        };
        let (actions, events, observations) = (blob(4)?, blob(5)?, blob(6)?);
        let d = trajectory(&Parts {
            key: &key,
            first_step,
            agent,
            actions: &actions,
            events: &events,
            observations: &observations,
        });
        update.execute(params![&d[..], id]).at(path)?;
        n += 1;
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_moves_the_digest() {
        let base = Parts {
            key: "k",
            first_step: 0,
            agent: 1,
            actions: &[1, 2],
            events: &[0, 0],
            observations: &[7; 4],
        };
        let d = trajectory(&base);
        let changed = [
            trajectory(&Parts { key: "k2", ..base }),
            trajectory(&Parts {
                first_step: 3,
                ..base
            }),
            trajectory(&Parts { agent: 2, ..base }),
            trajectory(&Parts {
                actions: &[1, 3],
                ..base
            }),
            trajectory(&Parts {
                events: &[0, 1],
                ..base
            }),
            trajectory(&Parts {
                observations: &[7; 5],
                ..base
            }),
            // A byte moved from one field to the next.
            trajectory(&Parts {
                actions: &[1],
                events: &[2, 0, 0],
                ..base
            }),
        ];
        for c in changed {
            assert_ne!(c, d);
        }
        assert_eq!(trajectory(&base), d);
    }
}
