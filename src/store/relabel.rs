//! `dtzoo collect --from-run RUN`: DAgger-style relabelling. The states the DT's own
//! agents reached in an evaluation run (failed episodes first) are solved again by an
//! expert, and the expert's steps from each state go into a store of their own, marked
//! as relabelled (`recipe_name = relabel`, each instance keyed by run, episode and
//! step). `dtzoo train --mix` then mixes them into training at a chosen ratio.
//!
//! Each state keeps its step in the episode (the `offsets` table), so its chunks carry
//! the timesteps the DT saw there. States are taken every `every` steps (by default
//! the model's context, where a chunked history starts afresh, so a relabelled chunk
//! is exactly what the acting DT reads at that point), from step `every` on, while
//! some agent is off its goal. Like `collect`, one transaction per state: a killed run
//! loses at most the states in flight, and the same command resumes.
//!
//! With the expert [`OWN`] the run's own successful episodes are stored instead, whole,
//! as the DT's agents (with their acting options) played them: self-imitation data,
//! decided from each agent's own window.

use super::claims::Claims;
use super::collect::{Batch, Outcome, first_line, lease_s, solve_all, stored_keys};
use super::record::record;
use super::schema::{self, Context, StoreError};
use crate::experts::solve_checked;
use crate::runs::{RunStore, replay_states};
use dtzoo_mapf::format::json::instance_to_string;
use dtzoo_mapf::{Budget, Expert, Instance, Solution};
use rusqlite::Connection;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// The recipe name of a relabelled store.
pub const RELABEL: &str = "relabel";

/// The expert name that stores a run's own successful episodes (self-imitation).
pub const OWN: &str = "own";

/// What plans the stored steps: an expert from each chosen state, or ([`OWN`]) the
/// run's own agents, whose successful episodes are stored as they were played.
#[derive(Clone, Copy)]
pub enum Planner<'a> {
    Expert(&'a dyn Expert),
    Own,
}

#[derive(Debug, Clone)]
pub struct RelabelOptions {
    pub db: PathBuf,
    pub run: i64,
    /// The expert as named on the command line.
    pub expert: String,
    /// A state every this many steps.
    pub every: u32,
    /// At most this many states (failed episodes' first).
    pub limit: Option<usize>,
    /// Also the states of episodes that succeeded (after the failed ones).
    pub successes: bool,
    pub jobs: usize,
    pub time_limit: f64,
    pub work_limit: Option<u64>,
    pub obs_size: usize,
    pub context: usize,
    pub progress: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct RelabelReport {
    pub db: PathBuf,
    pub run: i64,
    pub expert: String,
    pub episodes: usize,
    pub failed_episodes: usize,
    /// States chosen (this run's, whether new or already in the store).
    pub states: usize,
    pub resumed: usize,
    pub solved: usize,
    /// States the expert found no plan for within the time limit.
    pub failed: usize,
    pub trajectories: usize,
    pub seconds: f64,
}

/// One chosen state: the instance that starts there, and with [`OWN`] the episode's
/// own paths from it.
struct State {
    key: String,
    first_step: u32,
    instance: Instance,
    own: Option<Solution>,
}

fn prepare(opts: &RelabelOptions, max_steps: u32) -> Result<Connection, StoreError> {
    let path = opts.db.as_path();
    let conn = if path.exists() {
        let conn = schema::open(path, false)?;
        for (key, want) in [
            ("recipe_name", RELABEL.to_string()),
            ("expert", opts.expert.clone()),
            ("obs_size", opts.obs_size.to_string()),
        ] {
            let have = schema::meta(&conn, path, key)?.unwrap_or_default();
            if have != want {
                return Err(StoreError::bad(
                    path,
                    format!(
                        "holds {key} {:?}, not {want:?}: relabel into another store",
                        first_line(&have)
                    ),
                ));
            }
        }
        conn
    } else {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| StoreError::bad(dir, e.to_string()))?;
        }
        schema::create(
            path,
            &[
                ("recipe_name", RELABEL.to_string()),
                (
                    "recipe",
                    "states of evaluation runs solved again by an expert (dtzoo collect --from-run)"
                        .to_string(),
                ),
                ("expert", opts.expert.clone()),
                ("context", opts.context.to_string()),
                ("obs_size", opts.obs_size.to_string()),
                ("max_steps", max_steps.to_string()),
                ("trim_after_arrival", "false".to_string()),
                ("dtzoo_version", env!("CARGO_PKG_VERSION").to_string()),
            ],
        )?
    };
    conn.execute_batch(schema::OFFSETS).at(path)?;
    // The largest episode budget of any run relabelled into it.
    let stored = schema::meta_usize(&conn, path, "max_steps")? as u32;
    if max_steps > stored {
        conn.execute(
            "UPDATE meta SET value = ?1 WHERE key = 'max_steps'",
            [max_steps.to_string()],
        )
        .at(path)?;
    }
    conn.execute(
        "INSERT OR IGNORE INTO meta (key, value) VALUES (?1, ?2)",
        [format!("from_run_{}", opts.run), opts.expert.clone()],
    )
    .at(path)?;
    Ok(conn)
}

/// The states of `run` to relabel, failed episodes first.
fn choose(
    runs: &RunStore,
    opts: &RelabelOptions,
) -> Result<(Vec<State>, usize, usize), StoreError> {
    let bad = |e: crate::runs::RunsError| StoreError::bad(&opts.db, e.to_string());
    let mut rows = runs.episodes(opts.run).map_err(bad)?;
    let episodes = rows.len();
    rows.sort_by_key(|r| (r.metrics.success(), r.episode));
    let failed = rows.iter().filter(|r| !r.metrics.success()).count();
    let every = opts.every.max(1);
    let mut states = Vec::new();
    for row in rows {
        if row.metrics.success() && !opts.successes {
            break;
        }
        if opts.limit.is_some_and(|l| states.len() >= l) {
            break;
        }
        let (instance, actions) = runs.replay(opts.run, row.episode).map_err(bad)?;
        let steps: Vec<u32> = (1..)
            .map(|k| k * every)
            .take_while(|&t| t < row.metrics.ep_length)
            .collect();
        for s in replay_states(&instance, &actions, &steps) {
            if s.positions == s.goals || opts.limit.is_some_and(|l| states.len() >= l) {
                continue;
            }
            let key = format!("run{}/ep{}/t{}", opts.run, row.episode, s.step);
            // The episode's whole budget: the expert's way home from here may be longer
            // than what the episode had left.
            let made = Instance::new(
                &key,
                instance.grid().clone(),
                s.positions,
                s.goals,
                instance.max_steps(),
            )
            .map_err(|e| StoreError::bad(&opts.db, format!("{key}: {e}")))?;
            states.push(State {
                key,
                first_step: s.step,
                instance: made,
                own: None,
            });
        }
    }
    Ok((states, episodes, failed))
}

/// The successful episodes of `opts.run` without goal changes, each as one state at
/// its start with the paths its agents took (moves the simulator cancelled are waits).
fn choose_own(
    runs: &RunStore,
    opts: &RelabelOptions,
) -> Result<(Vec<State>, usize, usize), StoreError> {
    let bad = |e: crate::runs::RunsError| StoreError::bad(&opts.db, e.to_string());
    let rows = runs.episodes(opts.run).map_err(bad)?;
    let failed = rows.iter().filter(|r| !r.metrics.success()).count();
    let mut states = Vec::new();
    for row in rows
        .iter()
        .filter(|r| r.metrics.success() && r.changed == 0)
    {
        if opts.limit.is_some_and(|l| states.len() >= l) {
            break;
        }
        let (instance, actions) = runs.replay(opts.run, row.episode).map_err(bad)?;
        let steps: Vec<u32> = (0..=row.metrics.ep_length).collect();
        let mut paths = vec![Vec::with_capacity(steps.len()); instance.agents()];
        for s in replay_states(&instance, &actions, &steps) {
            for (path, &p) in paths.iter_mut().zip(&s.positions) {
                path.push(p);
            }
        }
        let key = format!("run{}/ep{}/own", opts.run, row.episode);
        let made = Instance::new(
            &key,
            instance.grid().clone(),
            instance.starts().to_vec(),
            instance.goals().to_vec(),
            instance.max_steps(),
        )
        .map_err(|e| StoreError::bad(&opts.db, format!("{key}: {e}")))?;
        let own = Solution::from_paths(OWN, paths, instance.goals(), 0.0);
        states.push(State {
            key,
            first_step: 0,
            instance: made,
            own: Some(own),
        });
    }
    Ok((states, rows.len(), failed))
}

fn solve(state: &State, planner: Planner<'_>, budget: &Budget, obs_size: usize) -> Outcome {
    let inst = &state.instance;
    let plan = match planner {
        Planner::Own => (state.own.clone()).ok_or_else(|| "no episode to replay".to_string()),
        Planner::Expert(expert) => solve_checked(expert, inst, budget).map_err(|e| e.to_string()),
    };
    let result = plan.and_then(|sol| record(inst, &sol, obs_size, false).map(|ep| (sol, ep)));
    Outcome {
        key: state.key.clone(),
        name: state.key.clone(),
        width: inst.grid().width(),
        height: inst.grid().height(),
        agents: inst.agents(),
        obstacles: inst.grid().obstacle_count(),
        instance: instance_to_string(inst),
        first_step: state.first_step,
        result,
    }
}

/// Relabels the states of `opts.run` (in `runs`) with an expert into `opts.db`, or
/// with [`Planner::Own`] stores the run's own successful episodes there.
pub fn relabel(
    runs: &RunStore,
    planner: Planner<'_>,
    opts: &RelabelOptions,
) -> Result<RelabelReport, StoreError> {
    let started = Instant::now();
    let (states, episodes, failed_episodes) = match planner {
        Planner::Expert(_) => choose(runs, opts)?,
        Planner::Own => choose_own(runs, opts)?,
    };
    let max_steps = states
        .iter()
        .map(|s| s.first_step + s.instance.max_steps())
        .max()
        .unwrap_or(1);
    let mut conn = prepare(opts, max_steps)?;
    let path = opts.db.as_path();
    let done = stored_keys(&conn, path)?;
    let todo: Vec<&State> = states.iter().filter(|s| !done.contains(&s.key)).collect();
    let resumed = states.len() - todo.len();
    let budget = Budget {
        work_limit: opts.work_limit,
        ..Budget::seconds(opts.time_limit)
    };
    let claims = Claims::open(path, lease_s(opts.time_limit))?;
    let batch = Batch {
        todo: &todo,
        noun: "states",
        key: |s: &&State| s.key.as_str(),
    };
    let w = solve_all(
        &mut conn,
        path,
        &opts.expert,
        (opts.jobs, opts.progress),
        batch,
        &claims,
        |state| solve(state, planner, &budget, opts.obs_size),
    )?;
    Ok(RelabelReport {
        db: opts.db.clone(),
        run: opts.run,
        expert: opts.expert.clone(),
        episodes,
        failed_episodes,
        states: states.len(),
        resumed: resumed + w.elsewhere,
        solved: w.solved,
        failed: w.failed,
        trajectories: w.trajectories,
        seconds: started.elapsed().as_secs_f64(),
    })
}
