//! `dtzoo store check`: SQLite's own integrity and foreign-key checks, then dtzoo's
//! invariants: every trajectory belongs to an instance it fits, its blobs agree with
//! its length and digest, and every solved instance's stored steps replay through the
//! simulator to the observations, events and arrival that were recorded.

use super::digest;
use super::schema::{self, Context, StoreError};
use crate::env::{Observation, Observations, Observer, OnTarget, StepEvent, World};
use dtzoo_mapf::Action;
use dtzoo_mapf::format::json::parse_instance;
use rusqlite::{Connection, params};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Problems listed at most; the count says how many there were.
const LISTED: usize = 50;

#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    pub db: PathBuf,
    pub schema_version: i64,
    pub instances: u64,
    pub trajectories: u64,
    /// Solved instances whose steps were replayed.
    pub replayed: u64,
    pub fingerprint: Option<String>,
    /// How many problems were found, and the first of them.
    pub problem_count: usize,
    pub problems: Vec<String>,
}

impl CheckReport {
    pub fn ok(&self) -> bool {
        self.problem_count == 0
    }

    fn problem(&mut self, what: String) {
        self.problem_count += 1;
        if self.problems.len() < LISTED {
            self.problems.push(what);
        }
    }
}

/// One stored trajectory, as read back.
struct Stored {
    agent: usize,
    length: usize,
    actions: Vec<u8>,
    events: Vec<u8>,
    observations: Vec<u8>,
    digest: Option<Vec<u8>>,
}

pub fn check(path: &Path) -> Result<CheckReport, StoreError> {
    let conn = schema::open(path, true)?;
    let mut r = CheckReport {
        db: path.to_path_buf(),
        schema_version: schema::SCHEMA_VERSION,
        instances: 0,
        trajectories: 0,
        replayed: 0,
        fingerprint: None,
        problem_count: 0,
        problems: Vec::new(),
    };
    sqlite_checks(&conn, path, &mut r)?;
    let obs_size = schema::meta_usize(&conn, path, "obs_size")?;
    schema::meta_usize(&conn, path, "context")?;
    let (first_step, join) = schema::first_step_sql(&conn, path)?;
    // Untrimmed, every agent of a solved instance has a trajectory of the episode's length.
    let trimmed = schema::meta(&conn, path, "trim_after_arrival")?.as_deref() != Some("false");
    let mut stmt = conn
        .prepare(&format!(
            "SELECT i.id, i.key, i.agents, i.status, i.steps, i.success, i.instance, {first_step}
             FROM instances i {join} ORDER BY i.id"
        ))
        .at(path)?;
    let mut rows = stmt.query([]).at(path)?;
    while let Some(row) = rows.next().at(path)? {
        r.instances += 1;
        let row = InstanceRow {
            id: row.get(0).at(path)?,
            key: row.get(1).at(path)?,
            agents: row.get(2).at(path)?,
            status: row.get(3).at(path)?,
            steps: row.get(4).at(path)?,
            success: row.get(5).at(path)?,
            instance: row.get(6).at(path)?,
            first_step: row.get(7).at(path)?,
        };
        let trajectories = read_trajectories(&conn, path, row.id)?;
        r.trajectories += trajectories.len() as u64;
        check_instance(&row, &trajectories, obs_size, trimmed, &mut r);
    }
    drop(rows);
    match digest::fingerprint(&conn, path) {
        Ok(f) => r.fingerprint = Some(f),
        Err(e) => r.problem(format!("no fingerprint: {e}")),
    }
    Ok(r)
}

/// One instance's row, as read back.
struct InstanceRow {
    id: i64,
    key: String,
    agents: i64,
    status: String,
    steps: i64,
    success: bool,
    instance: String,
    first_step: u32,
}

/// One instance's checks: a failed one has no trajectories; a solved one's blobs have
/// their sizes and digests, its trajectories the episode's length (untrimmed, one per
/// agent), and they replay to the success its row records.
fn check_instance(
    row: &InstanceRow,
    trajectories: &[Stored],
    obs_size: usize,
    trimmed: bool,
    r: &mut CheckReport,
) {
    let (key, agents, steps) = (&row.key, row.agents, row.steps);
    let at = format!("instance {key:?}");
    if row.status != "solved" {
        if !trajectories.is_empty() {
            r.problem(format!(
                "{at}: failed, yet it has {} trajectories",
                trajectories.len()
            ));
        }
        return;
    }
    for t in trajectories {
        check_blobs(key, row.first_step, obs_size, agents, t, r);
        if t.length as i64 > steps || (!trimmed && t.length as i64 != steps) {
            r.problem(format!(
                "{at}, agent {}: {} steps in an episode of {steps}",
                t.agent, t.length
            ));
        }
    }
    if !trimmed && steps > 0 && trajectories.len() as i64 != agents {
        r.problem(format!(
            "{at}: {} trajectories for {agents} agents",
            trajectories.len()
        ));
    }
    let parsed = match parse_instance(&row.instance, key) {
        Ok(i) => i,
        Err(e) => {
            r.problem(format!("{at}: its instance does not parse: {e}"));
            return;
        }
    };
    if parsed.agents() as i64 != agents {
        r.problem(format!(
            "{at}: {agents} agents in its row, {} in its instance",
            parsed.agents()
        ));
        return;
    }
    match replay(&parsed, obs_size, trajectories, steps as u32) {
        Ok(solved) if solved == row.success => r.replayed += 1,
        Ok(solved) => r.problem(format!(
            "{at}: replayed, every agent on its goal is {solved}, the row says {}",
            row.success
        )),
        Err(why) => r.problem(format!("{at}: {why}")),
    }
}

/// `PRAGMA integrity_check` and `PRAGMA foreign_key_check`.
fn sqlite_checks(conn: &Connection, path: &Path, r: &mut CheckReport) -> Result<(), StoreError> {
    let mut stmt = conn.prepare("PRAGMA integrity_check").at(path)?;
    let lines: Vec<String> = stmt
        .query_map([], |row| row.get(0))
        .at(path)?
        .collect::<Result<_, _>>()
        .at(path)?;
    for line in lines.into_iter().filter(|l| l != "ok") {
        r.problem(format!("SQLite integrity: {line}"));
    }
    let mut stmt = conn.prepare("PRAGMA foreign_key_check").at(path)?;
    let orphans: Vec<(String, i64, String)> = stmt
        .query_map([], |row| Ok((row.get(0)?, row.get(1)?, row.get(2)?)))
        .at(path)?
        .collect::<Result<_, _>>()
        .at(path)?;
    for (table, rowid, parent) in orphans {
        r.problem(format!("{table} row {rowid}: no {parent} row it refers to"));
    }
    Ok(())
}

fn read_trajectories(conn: &Connection, path: &Path, id: i64) -> Result<Vec<Stored>, StoreError> {
    let mut stmt = conn
        .prepare_cached(
            "SELECT agent, length, actions, events, observations, digest FROM trajectories
             WHERE instance_id = ?1 ORDER BY agent",
        )
        .at(path)?;
    stmt.query_map(params![id], |row| {
        Ok(Stored {
            agent: row.get::<_, i64>(0)? as usize,
            length: row.get::<_, i64>(1)? as usize,
            actions: row.get(2)?,
            events: row.get(3)?,
            observations: row.get(4)?,
            digest: row.get(5)?,
        })
    })
    .at(path)?
    .collect::<Result<_, _>>()
    .at(path)
}

/// A trajectory's blobs against its length, its agent against the instance, its digest.
fn check_blobs(
    key: &str,
    first_step: u32,
    obs_size: usize,
    agents: i64,
    t: &Stored,
    r: &mut CheckReport,
) {
    let at = format!("instance {key:?}, agent {}", t.agent);
    if t.agent as i64 >= agents {
        r.problem(format!("{at}: the instance has {agents} agents"));
    }
    let packed = Observation::packed_len(obs_size);
    if t.actions.len() != t.length
        || t.events.len() != t.length
        || t.observations.len() != t.length * packed
    {
        r.problem(format!(
            "{at}: length {} with {} actions, {} events and {} observation bytes ({packed} a step)",
            t.length,
            t.actions.len(),
            t.events.len(),
            t.observations.len()
        ));
    }
    let want = digest::trajectory(&digest::Parts {
        key,
        first_step,
        agent: t.agent as u32,
        actions: &t.actions,
        events: &t.events,
        observations: &t.observations,
    });
    if t.digest.as_deref() != Some(&want[..]) {
        r.problem(format!("{at}: its digest is not that of its contents"));
    }
}

/// Plays the stored actions (an agent waits past the end of its trimmed trajectory,
/// where it stands on its goal) and compares what the simulator does with what was
/// recorded; returns whether every agent ends on its goal.
fn replay(
    instance: &dtzoo_mapf::Instance,
    obs_size: usize,
    trajectories: &[Stored],
    steps: u32,
) -> Result<bool, String> {
    let n = instance.agents();
    let mut of_agent: Vec<Option<&Stored>> = vec![None; n];
    for t in trajectories.iter().filter(|t| t.agent < n) {
        of_agent[t.agent] = Some(t);
    }
    let mut world = World::new(instance, OnTarget::Nothing);
    let mut observer = Observer::new(instance.grid(), obs_size).map_err(|e| e.to_string())?;
    let mut obs = Observations::new(n, obs_size);
    let mut events = vec![StepEvent::default(); n];
    let mut joint = vec![Action::Wait; n];
    let packed = Observation::packed_len(obs_size);
    let mut bytes = Vec::with_capacity(packed);
    for t in 0..steps as usize {
        if world.is_done() {
            return Err(format!(
                "the episode ends after {t} steps, the row says {steps}"
            ));
        }
        observer.observe_all(&world, &mut obs);
        for (i, slot) in joint.iter_mut().enumerate() {
            *slot = match of_agent[i].and_then(|tr| tr.actions.get(t)) {
                None => Action::Wait,
                Some(&a) => Action::from_index(a)
                    .ok_or_else(|| format!("agent {i}: action {a} at step {t} is no action"))?,
            };
        }
        world.step(&joint, &mut events).map_err(|e| e.to_string())?;
        for (i, tr) in of_agent.iter().enumerate() {
            let Some(tr) = tr.filter(|tr| t < tr.length.min(tr.actions.len())) else {
                continue;
            };
            bytes.clear();
            obs.agent(i).pack_into(&mut bytes);
            if tr.observations.get(t * packed..(t + 1) * packed) != Some(&bytes[..]) {
                return Err(format!(
                    "agent {i}: the observation at step {t} is not what the simulator shows"
                ));
            }
            if tr.events.get(t) != Some(&events[i].bits()) {
                return Err(format!(
                    "agent {i}: the event at step {t} is not what the simulator did"
                ));
            }
        }
    }
    Ok(world.metrics().success())
}
