//! The run store (`DATA/runs.db`, SQLite): every evaluation run, its episodes' metrics,
//! each agent's outcome, and each episode's instance and full action log, so that any
//! episode (failures above all) can be replayed, rendered and mined.
//!
//! - `runs`: id, model, checkpoint, variant, suite, pogema (random/mazes or null),
//!   options (JSON), status (running, stopped by Ctrl-C, done), episodes, seconds,
//!   created.
//! - `episodes`: (run, episode) → instance name, agents, width, height, density,
//!   changed (agents with a goal change), CSR, ISR, SoC, makespan, ep_length,
//!   collisions, CR, the instance JSON, actions (one byte per agent and step), the
//!   LLM's counts (calls, cached, fallbacks, errors, tokens) and the steered steps.
//! - `agents`: (run, episode, agent) → solved, solve_time, start/final distance,
//!   collisions.

use super::episode::{AgentOutcome, Episode, Tally};
use crate::env::EpisodeMetrics;
use crate::env::{OnTarget, StepEvent, World};
use dtzoo_mapf::format::json::{instance_to_string, parse_instance};
use dtzoo_mapf::{Action, Instance, Pos};
use rusqlite::{Connection, OptionalExtension, params};
use std::path::{Path, PathBuf};
use thiserror::Error;

pub const RUNS_SCHEMA_VERSION: i64 = 2;

const RUNS: &str = "
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY,
    model TEXT NOT NULL,
    checkpoint TEXT NOT NULL,
    variant TEXT NOT NULL,
    suite TEXT NOT NULL,
    pogema TEXT,
    options TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('running', 'stopped', 'done')),
    episodes INTEGER NOT NULL,
    seconds REAL NOT NULL DEFAULT 0,
    created TEXT NOT NULL DEFAULT (datetime('now'))
);
";

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS episodes (
    run INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    episode INTEGER NOT NULL,
    instance TEXT NOT NULL,
    agents INTEGER NOT NULL,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    density REAL NOT NULL,
    changed INTEGER NOT NULL,
    csr REAL NOT NULL,
    isr REAL NOT NULL,
    soc INTEGER NOT NULL,
    makespan INTEGER NOT NULL,
    ep_length INTEGER NOT NULL,
    collisions INTEGER NOT NULL,
    cr REAL,
    instance_json TEXT NOT NULL,
    actions BLOB NOT NULL,
    llm_calls INTEGER NOT NULL DEFAULT 0,
    llm_cached INTEGER NOT NULL DEFAULT 0,
    llm_fallbacks INTEGER NOT NULL DEFAULT 0,
    llm_errors INTEGER NOT NULL DEFAULT 0,
    llm_prompt_tokens INTEGER NOT NULL DEFAULT 0,
    llm_completion_tokens INTEGER NOT NULL DEFAULT 0,
    steered TEXT NOT NULL DEFAULT '[]',
    PRIMARY KEY (run, episode)
);
CREATE TABLE IF NOT EXISTS agents (
    run INTEGER NOT NULL,
    episode INTEGER NOT NULL,
    agent INTEGER NOT NULL,
    solved INTEGER NOT NULL,
    solve_time INTEGER NOT NULL,
    start_distance INTEGER,
    final_distance INTEGER,
    collisions INTEGER NOT NULL,
    PRIMARY KEY (run, episode, agent)
);
";

/// Version 1 to 2: runs may be `stopped` (by Ctrl-C, to resume). SQLite changes a
/// CHECK only by rebuilding the table: the new one is made aside, the rows move, and it
/// takes the old one's name, so the episodes' foreign key names it. Foreign keys are
/// off meanwhile, so that dropping the old table takes no episodes with it.
fn migrate_1_to_2(tx: &rusqlite::Transaction<'_>) -> rusqlite::Result<()> {
    tx.execute_batch(&RUNS.replace("IF NOT EXISTS runs (", "runs_v2 ("))?;
    tx.execute_batch(
        "INSERT INTO runs_v2 SELECT * FROM runs;
         DROP TABLE runs;
         ALTER TABLE runs_v2 RENAME TO runs;
         UPDATE schema_version SET version = 2;",
    )
}

#[derive(Debug, Error)]
pub enum RunsError {
    #[error("{}: {source}", path.display())]
    Sqlite {
        path: PathBuf,
        source: rusqlite::Error,
    },
    #[error("{}: {problem}", path.display())]
    Bad { path: PathBuf, problem: String },
    #[error("no run {0} in the run store (`dtzoo runs` lists them)")]
    NoRun(i64),
    #[error("run {run} has no episode {episode}")]
    NoEpisode { run: i64, episode: usize },
    /// No room or no permission to write; the failed transaction left nothing behind.
    #[error(transparent)]
    Disk(#[from] crate::disk::DiskError),
}

impl RunsError {
    /// An SQLite failure on the run store `path`: a full disk or a read-only folder told
    /// apart from the rest.
    pub fn sqlite(path: &Path, source: rusqlite::Error) -> RunsError {
        match crate::disk::DiskError::sqlite(path, &source) {
            Some(disk) => RunsError::Disk(disk),
            None => RunsError::Sqlite {
                path: path.to_path_buf(),
                source,
            },
        }
    }
}

/// What a run was: the model, the suite, how the agents acted.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunInfo {
    pub id: i64,
    pub model: String,
    pub checkpoint: String,
    pub variant: String,
    pub suite: String,
    pub pogema: Option<String>,
    pub options: serde_json::Value,
    pub status: String,
    pub episodes: usize,
    pub seconds: f64,
    pub created: String,
}

/// One stored episode's figures (what reports group).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeRow {
    pub episode: usize,
    pub instance: String,
    pub agents: usize,
    pub width: u16,
    pub height: u16,
    pub density: f64,
    pub changed: usize,
    #[serde(flatten)]
    pub metrics: EpisodeMetrics,
    #[serde(flatten)]
    pub llm: Tally,
}

/// What a new run is.
#[derive(Debug, Clone)]
pub struct NewRun<'a> {
    pub model: &'a str,
    pub checkpoint: &'a str,
    pub variant: &'a str,
    pub suite: &'a str,
    pub pogema: Option<&'a str>,
    pub options: &'a serde_json::Value,
    pub episodes: usize,
}

/// Where a run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Being played, or its process was killed.
    Running,
    /// Stopped by Ctrl-C after a whole wave: `eval --resume` (or the same command) goes on.
    Stopped,
    Done,
}

impl RunStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Running => "running",
            RunStatus::Stopped => "stopped",
            RunStatus::Done => "done",
        }
    }
}

pub struct RunStore {
    pub(super) conn: Connection,
    pub(super) path: PathBuf,
}

impl RunStore {
    /// Opens (creating if needed) the run store at `path`.
    pub fn open(path: &Path) -> Result<RunStore, RunsError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| RunsError::Bad {
                path: dir.to_path_buf(),
                problem: e.to_string(),
            })?;
        }
        let at = |source| RunsError::sqlite(path, source);
        let mut conn = Connection::open(path).map_err(at)?;
        // Several `eval` processes may share the store: each waits for the other's
        // transaction instead of failing on a lock.
        conn.busy_timeout(crate::sqlite::BUSY_TIMEOUT).map_err(at)?;
        let bad = |problem: String| RunsError::Bad {
            path: path.to_path_buf(),
            problem,
        };
        // Off while a migration may rebuild a table (it cannot change in a transaction).
        conn.pragma_update(None, "foreign_keys", "OFF")
            .map_err(at)?;
        let tx = conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
            .map_err(at)?;
        // Nothing is written to a database that is not a run store of this version.
        let tables = crate::sqlite::tables(&tx).map_err(at)?;
        if !tables.is_empty() {
            if !tables.iter().any(|t| t == "schema_version") {
                return Err(bad(format!(
                    "not a dtzoo run store (it holds the tables {})",
                    tables.join(", ")
                )));
            }
            let version: Option<i64> = tx
                .query_row("SELECT version FROM schema_version", [], |r| r.get(0))
                .optional()
                .map_err(at)?;
            if version == Some(1) {
                migrate_1_to_2(&tx).map_err(at)?;
            } else if version != Some(RUNS_SCHEMA_VERSION) {
                return Err(bad(format!(
                    "run store schema version {}, this dtzoo reads {RUNS_SCHEMA_VERSION}",
                    version.map_or("none".into(), |v| v.to_string())
                )));
            }
        }
        tx.execute_batch(RUNS).map_err(at)?;
        tx.execute_batch(SCHEMA).map_err(at)?;
        if tables.is_empty() {
            tx.execute(
                "INSERT INTO schema_version VALUES (?1)",
                [RUNS_SCHEMA_VERSION],
            )
            .map_err(at)?;
        }
        tx.commit().map_err(at)?;
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(at)?;
        conn.pragma_update(None, "foreign_keys", "ON").map_err(at)?;
        Ok(RunStore {
            conn,
            path: path.to_path_buf(),
        })
    }

    pub(super) fn at<T>(&self, r: rusqlite::Result<T>) -> Result<T, RunsError> {
        r.map_err(|source| RunsError::sqlite(&self.path, source))
    }

    /// A new run, `running` until [`RunStore::finish`].
    pub fn create(&self, run: &NewRun<'_>) -> Result<i64, RunsError> {
        self.at(insert_run(&self.conn, run, "running", 0.0))
    }

    /// Stores played episodes (one transaction: a killed run keeps whole episodes).
    pub fn put(
        &mut self,
        run: i64,
        suite: &[Instance],
        episodes: &[Episode],
    ) -> Result<(), RunsError> {
        self.write(|tx| put_episodes(tx, run, suite, episodes))
    }

    /// Runs `work` in one immediate transaction, committed if it succeeds.
    pub(super) fn write<T>(
        &mut self,
        work: impl FnOnce(&rusqlite::Transaction<'_>) -> rusqlite::Result<T>,
    ) -> Result<T, RunsError> {
        let path = self.path.clone();
        let at = |source| RunsError::sqlite(&path, source);
        let tx = self
            .conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
            .map_err(at)?;
        let out = work(&tx).map_err(at)?;
        tx.commit().map_err(at)?;
        Ok(out)
    }

    /// Marks a run stopped by Ctrl-C after its last whole wave, with the wall time so
    /// far: resumable (`eval --resume`), and found again by [`RunStore::stopped`].
    pub fn stop(&self, run: i64, seconds: f64) -> Result<(), RunsError> {
        self.at(self.conn.execute(
            "UPDATE runs SET status = 'stopped', seconds = seconds + ?2 WHERE id = ?1",
            params![run, seconds],
        ))?;
        Ok(())
    }

    /// Marks a run running again (resumed).
    pub fn restart(&self, run: i64) -> Result<(), RunsError> {
        self.at(self.conn.execute(
            "UPDATE runs SET status = 'running' WHERE id = ?1 AND status = 'stopped'",
            params![run],
        ))?;
        Ok(())
    }

    /// Marks a run done, with its wall time.
    pub fn finish(&self, run: i64, seconds: f64) -> Result<(), RunsError> {
        self.at(self.conn.execute(
            "UPDATE runs SET status = 'done', seconds = seconds + ?2 WHERE id = ?1",
            params![run, seconds],
        ))?;
        Ok(())
    }

    pub fn run(&self, id: i64) -> Result<RunInfo, RunsError> {
        self.at(
            self.conn
                .query_row(
                    "SELECT id, model, checkpoint, variant, suite, pogema, options, status, episodes, seconds, created
                     FROM runs WHERE id = ?1",
                    [id],
                    run_info,
                )
                .optional(),
        )?
        .ok_or(RunsError::NoRun(id))
    }

    /// Every run, oldest first.
    pub fn runs(&self) -> Result<Vec<RunInfo>, RunsError> {
        let mut stmt = self.at(self.conn.prepare(
            "SELECT id, model, checkpoint, variant, suite, pogema, options, status, episodes, seconds, created
             FROM runs ORDER BY id",
        ))?;
        let rows = self.at(stmt.query_map([], run_info))?;
        let mut out = Vec::new();
        for r in rows {
            out.push(self.at(r)?);
        }
        Ok(out)
    }

    /// The newest run of `model` on `suite` with these options in `status`: a done one
    /// for `compare` to show, a stopped one for a rerun to go on with.
    pub fn newest(
        &self,
        model: &str,
        suite: &str,
        options: &serde_json::Value,
        status: RunStatus,
    ) -> Result<Option<i64>, RunsError> {
        self.at(
            self.conn
                .query_row(
                    "SELECT id FROM runs WHERE model = ?1 AND suite = ?2 AND options = ?3 AND status = ?4
                     ORDER BY id DESC LIMIT 1",
                    params![model, suite, options.to_string(), status.as_str()],
                    |r| r.get(0),
                )
                .optional(),
        )
    }

    /// Episode indices already stored for a run (to resume it).
    pub fn done_episodes(&self, run: i64) -> Result<Vec<usize>, RunsError> {
        let mut stmt = self.at(self
            .conn
            .prepare("SELECT episode FROM episodes WHERE run = ?1 ORDER BY episode"))?;
        let rows = self.at(stmt.query_map([run], |r| r.get::<_, i64>(0)))?;
        let mut out = Vec::new();
        for r in rows {
            out.push(self.at(r)? as usize);
        }
        Ok(out)
    }

    /// A run's episodes, in suite order.
    pub fn episodes(&self, run: i64) -> Result<Vec<EpisodeRow>, RunsError> {
        let mut stmt = self.at(self.conn.prepare(
            "SELECT episode, instance, agents, width, height, density, changed, csr, isr, soc,
                    makespan, ep_length, collisions, cr, llm_calls, llm_cached, llm_fallbacks,
                    llm_errors, llm_prompt_tokens, llm_completion_tokens
             FROM episodes WHERE run = ?1 ORDER BY episode",
        ))?;
        let rows = self.at(stmt.query_map([run], |r| {
            let agents = r.get::<_, i64>(2)? as usize;
            Ok(EpisodeRow {
                episode: r.get::<_, i64>(0)? as usize,
                instance: r.get(1)?,
                agents,
                width: r.get(3)?,
                height: r.get(4)?,
                density: r.get(5)?,
                changed: r.get::<_, i64>(6)? as usize,
                metrics: EpisodeMetrics {
                    csr: r.get(7)?,
                    isr: r.get(8)?,
                    soc: r.get::<_, i64>(9)? as u64,
                    makespan: r.get::<_, i64>(10)? as u64,
                    ep_length: r.get(11)?,
                    collisions: r.get::<_, i64>(12)? as u64,
                    collision_rate: r.get(13)?,
                },
                llm: Tally {
                    llm_calls: r.get::<_, i64>(14)? as u64,
                    llm_cached: r.get::<_, i64>(15)? as u64,
                    llm_fallbacks: r.get::<_, i64>(16)? as u64,
                    llm_errors: r.get::<_, i64>(17)? as u64,
                    llm_prompt_tokens: r.get::<_, i64>(18)? as u64,
                    llm_completion_tokens: r.get::<_, i64>(19)? as u64,
                },
            })
        }))?;
        let mut out = Vec::new();
        for r in rows {
            out.push(self.at(r)?);
        }
        Ok(out)
    }

    /// One episode's instance and joint actions (one `Vec` of agent actions per step).
    pub fn replay(&self, run: i64, episode: usize) -> Result<(Instance, Vec<Vec<u8>>), RunsError> {
        self.run(run)?;
        let row: Option<(String, Vec<u8>, i64)> = self.at(
            self.conn
                .query_row(
                    "SELECT instance_json, actions, agents FROM episodes WHERE run = ?1 AND episode = ?2",
                    params![run, episode as i64],
                    |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
                )
                .optional(),
        )?;
        let (text, actions, agents) = row.ok_or(RunsError::NoEpisode { run, episode })?;
        let instance = parse_instance(&text, "episode").map_err(|e| RunsError::Bad {
            path: self.path.clone(),
            problem: format!("run {run} episode {episode}: {e}"),
        })?;
        let steps = actions
            .chunks(agents.max(1) as usize)
            .map(<[u8]>::to_vec)
            .collect();
        Ok((instance, steps))
    }

    /// The steps of one episode at which the LLM take-over chose the actions.
    pub fn steered(&self, run: i64, episode: usize) -> Result<Vec<u32>, RunsError> {
        let text: Option<String> = self.at(self
            .conn
            .query_row(
                "SELECT steered FROM episodes WHERE run = ?1 AND episode = ?2",
                params![run, episode as i64],
                |r| r.get(0),
            )
            .optional())?;
        let text = text.ok_or(RunsError::NoEpisode { run, episode })?;
        serde_json::from_str(&text).map_err(|e| RunsError::Bad {
            path: self.path.clone(),
            problem: format!("run {run} episode {episode}: steered steps: {e}"),
        })
    }

    /// Each agent's outcome in one episode.
    pub fn outcomes(&self, run: i64, episode: usize) -> Result<Vec<AgentOutcome>, RunsError> {
        let mut stmt = self.at(self.conn.prepare(
            "SELECT solved, solve_time, start_distance, final_distance, collisions
             FROM agents WHERE run = ?1 AND episode = ?2 ORDER BY agent",
        ))?;
        let rows = self.at(stmt.query_map(params![run, episode as i64], |r| {
            Ok(AgentOutcome {
                solved: r.get(0)?,
                solve_time: r.get::<_, i64>(1)? as u64,
                start_distance: r.get(2)?,
                final_distance: r.get(3)?,
                collisions: r.get(4)?,
            })
        }))?;
        let mut out = Vec::new();
        for r in rows {
            out.push(self.at(r)?);
        }
        Ok(out)
    }
}

/// A new row of `runs`; its id.
pub(super) fn insert_run(
    conn: &Connection,
    run: &NewRun<'_>,
    status: &str,
    seconds: f64,
) -> rusqlite::Result<i64> {
    conn.execute(
        "INSERT INTO runs (model, checkpoint, variant, suite, pogema, options, status, episodes, seconds)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
        params![
            run.model,
            run.checkpoint,
            run.variant,
            run.suite,
            run.pogema,
            run.options.to_string(),
            status,
            run.episodes as i64,
            seconds
        ],
    )?;
    Ok(conn.last_insert_rowid())
}

/// The rows of played episodes and their agents.
fn put_episodes(
    tx: &rusqlite::Transaction<'_>,
    run: i64,
    suite: &[Instance],
    episodes: &[Episode],
) -> rusqlite::Result<()> {
    for e in episodes {
        let inst = &suite[e.index];
        let changed = {
            let mut who: Vec<u32> = inst.goal_changes().iter().map(|c| c.agent.0).collect();
            who.sort_unstable();
            who.dedup();
            who.len()
        };
        let m = &e.metrics;
        tx.execute(
            "INSERT OR REPLACE INTO episodes VALUES
             (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17,
              ?18, ?19, ?20, ?21, ?22, ?23, ?24)",
            params![
                run,
                e.index as i64,
                e.instance,
                e.agents as i64,
                inst.grid().width(),
                inst.grid().height(),
                inst.grid().density(),
                changed as i64,
                m.csr,
                m.isr,
                m.soc as i64,
                m.makespan as i64,
                m.ep_length,
                m.collisions as i64,
                m.collision_rate,
                instance_to_string(inst),
                e.actions,
                e.llm.llm_calls as i64,
                e.llm.llm_cached as i64,
                e.llm.llm_fallbacks as i64,
                e.llm.llm_errors as i64,
                e.llm.llm_prompt_tokens as i64,
                e.llm.llm_completion_tokens as i64,
                serde_json::to_string(&e.steered).unwrap_or_else(|_| "[]".into()),
            ],
        )?;
        for (i, o) in e.outcomes.iter().enumerate() {
            tx.execute(
                "INSERT OR REPLACE INTO agents VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
                params![
                    run,
                    e.index as i64,
                    i as i64,
                    o.solved,
                    o.solve_time as i64,
                    o.start_distance,
                    o.final_distance,
                    o.collisions
                ],
            )?;
        }
    }
    Ok(())
}

fn run_info(r: &rusqlite::Row<'_>) -> rusqlite::Result<RunInfo> {
    let options: String = r.get(6)?;
    Ok(RunInfo {
        id: r.get(0)?,
        model: r.get(1)?,
        checkpoint: r.get(2)?,
        variant: r.get(3)?,
        suite: r.get(4)?,
        pogema: r.get(5)?,
        options: serde_json::from_str(&options).unwrap_or(serde_json::Value::Null),
        status: r.get(7)?,
        episodes: r.get::<_, i64>(8)? as usize,
        seconds: r.get(9)?,
        created: r.get(10)?,
    })
}

/// Where an episode stood after some step: every agent's cell and goal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReplayState {
    /// Steps played (at most the one asked for: an episode may end earlier).
    pub step: u32,
    pub positions: Vec<Pos>,
    pub goals: Vec<Pos>,
}

/// Replays a stored episode's joint actions (as [`RunStore::replay`] gives them) and
/// returns its state after each of `steps` (ascending), one pass for all of them. A
/// step past the episode's end gives its last state.
pub fn replay_states(instance: &Instance, actions: &[Vec<u8>], steps: &[u32]) -> Vec<ReplayState> {
    let mut world = World::new(instance, OnTarget::Nothing);
    let mut events = vec![StepEvent::default(); instance.agents()];
    let mut joint = vec![Action::Wait; instance.agents()];
    let mut out = Vec::with_capacity(steps.len());
    let mut played = actions.iter();
    for &at in steps {
        while world.steps() < at && !world.is_done() {
            let Some(step) = played.next() else { break };
            for (slot, &a) in joint.iter_mut().zip(step) {
                *slot = Action::from_index(a).unwrap_or(Action::Wait);
            }
            if world.step(&joint, &mut events).is_err() {
                break;
            }
        }
        out.push(ReplayState {
            step: world.steps(),
            positions: world.positions().to_vec(),
            goals: world.goals().to_vec(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::Grid;

    /// A store of schema version 1 (runs could not be `stopped`), as older releases
    /// made it: one run and its episode.
    fn version_1(path: &Path) {
        let store = RunStore::open(path).unwrap();
        let options = serde_json::json!({});
        let run = NewRun {
            model: "m",
            checkpoint: "c",
            variant: "v",
            suite: "s",
            pogema: None,
            options: &options,
            episodes: 1,
        };
        let id = store.create(&run).unwrap();
        store.conn.execute(
            "INSERT INTO episodes (run, episode, instance, agents, width, height, density, changed, csr, isr, soc,
                                   makespan, ep_length, collisions, instance_json, actions)
             VALUES (?1, 0, 'i', 1, 1, 1, 0, 0, 1, 1, 1, 1, 1, 0, '{}', x'00')",
            [id],
        ).unwrap();
        store
            .conn
            .pragma_update(None, "foreign_keys", "OFF")
            .unwrap();
        let old = RUNS
            .replace("'stopped', ", "")
            .replace("IF NOT EXISTS runs (", "runs_v1 (");
        store
            .conn
            .execute_batch(&format!(
                "BEGIN; {old} INSERT INTO runs_v1 SELECT * FROM runs; DROP TABLE runs;
             ALTER TABLE runs_v1 RENAME TO runs; UPDATE schema_version SET version = 1; COMMIT;"
            ))
            .unwrap();
    }

    #[test]
    fn a_store_of_version_1_keeps_its_runs_and_episodes_and_learns_to_stop() {
        let dir = tempfile::TempDir::new().unwrap();
        let path = dir.path().join("runs.db");
        version_1(&path);
        let store = RunStore::open(&path).unwrap();
        let count = |sql: &str| -> i64 { store.conn.query_row(sql, [], |r| r.get(0)).unwrap() };
        assert_eq!(count("SELECT version FROM schema_version"), 2);
        assert_eq!(
            (
                count("SELECT count(*) FROM runs"),
                count("SELECT count(*) FROM episodes")
            ),
            (1, 1)
        );
        store.stop(1, 2.5).unwrap();
        let options = serde_json::json!({});
        assert_eq!(
            store
                .newest("m", "s", &options, RunStatus::Stopped)
                .unwrap(),
            Some(1)
        );
        store.restart(1).unwrap();
        assert_eq!(store.run(1).unwrap().status, "running");
        // The episodes still belong to their run: deleting it takes them.
        store
            .conn
            .execute("DELETE FROM runs WHERE id = 1", [])
            .unwrap();
        assert_eq!(count("SELECT count(*) FROM episodes"), 0);
    }

    #[test]
    fn replayed_states_are_where_the_actions_put_the_agents() {
        let grid = Grid::from_rows(&["....", "...."]).unwrap();
        let starts = vec![Pos::new(0, 0), Pos::new(1, 3)];
        let goals = vec![Pos::new(0, 3), Pos::new(1, 0)];
        let instance = Instance::new("r", grid, starts.clone(), goals.clone(), 8).unwrap();
        let (right, left) = (Action::Right.index(), Action::Left.index());
        let actions = vec![vec![right, left]; 3];
        let states = replay_states(&instance, &actions, &[0, 1, 3, 7]);
        let at = |s: &ReplayState| (s.step, s.positions.clone());
        assert_eq!(at(&states[0]), (0, starts));
        assert_eq!(at(&states[1]), (1, vec![Pos::new(0, 1), Pos::new(1, 2)]));
        assert_eq!(at(&states[2]), (3, goals.clone()));
        // Past the episode's end (every agent home after 3 steps): its last state.
        assert_eq!(at(&states[3]), (3, goals.clone()));
        assert!(states.iter().all(|s| s.goals == goals));
    }
}
