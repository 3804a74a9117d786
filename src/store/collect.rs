//! `dtzoo collect`: solve a recipe's instances in parallel and store what the experts'
//! plans do in the simulator. One transaction per instance: a run killed at any moment
//! loses at most the instances in flight, and rerunning the same command resumes.

use super::claims::{self, Claims};
use super::digest;
use super::recipe::{InstanceSpec, Recipe};
use super::record::{Episode, record};
use super::schema::{self, Context, StoreError};
use crate::experts::solve_checked;
use dtzoo_mapf::format::json::instance_to_string;
use dtzoo_mapf::{Budget, Expert, Solution};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use rusqlite::{Connection, params};
use serde::Serialize;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Instant;

#[derive(Debug, Clone)]
pub struct CollectOptions {
    pub db: PathBuf,
    /// The expert as named on the command line (`lacam`, `odrmstar:eps=2`, ...).
    pub expert: String,
    pub jobs: usize,
    /// Overrides the recipe's time limit per instance.
    pub time_limit: Option<f64>,
    /// Overrides the recipe's work limit per instance.
    pub work_limit: Option<u64>,
    /// Collect only this part's instances.
    pub shard: Option<crate::shard::Shard>,
    /// Start the store again if it holds another recipe or expert.
    pub force: bool,
    pub progress: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct CollectReport {
    pub db: PathBuf,
    pub recipe: String,
    pub expert: String,
    /// Instances of the recipe (of this shard).
    pub instances: usize,
    /// Already in the store: when the run began, or stored meanwhile by another
    /// `collect` on the same store.
    pub resumed: usize,
    pub solved: usize,
    pub failed: usize,
    pub trajectories: usize,
    /// Solved instances whose search the time limit ended, not the work limit: their
    /// plans depend on this machine's speed (all of an anytime expert's without one).
    pub stopped_by_time: usize,
    pub seconds: f64,
    pub instances_per_s: f64,
    /// Combinations of the recipe left out, with why.
    pub skipped: Vec<String>,
}

/// One instance's outcome, ready to be written.
pub(super) struct Outcome {
    pub key: String,
    pub name: String,
    pub width: u16,
    pub height: u16,
    pub agents: usize,
    pub obstacles: usize,
    pub instance: String,
    /// The episode step the instance starts at (relabelled states; 0 for a recipe's).
    pub first_step: u32,
    pub result: Result<(Solution, Episode), String>,
}

/// Opens (or makes) the store for `recipe` and `expert`: a store of another recipe or
/// expert is refused unless `force`, which starts it again.
fn prepare(
    recipe: &Recipe,
    opts: &CollectOptions,
    skipped: &[String],
) -> Result<Connection, StoreError> {
    let path = opts.db.as_path();
    if opts.force {
        schema::remove_files(path)?;
    }
    let conn = if path.exists() {
        schema::open(path, false)?
    } else {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                match crate::disk::DiskError::io(dir, &e) {
                    Some(disk) => StoreError::Disk(disk),
                    None => StoreError::bad(dir, e.to_string()),
                }
            })?;
        }
        schema::create(path, &new_meta(recipe, opts, skipped))?
    };
    // Also where this process made the store: another may have made it just before.
    let same = |key: &str, want: &str| -> Result<(), StoreError> {
        match schema::meta(&conn, path, key)? {
            Some(v) if v == want => Ok(()),
            Some(v) => Err(StoreError::bad(
                path,
                format!(
                    "holds {key} {:?}, not {want:?}; give --force to start it again",
                    first_line(&v)
                ),
            )),
            None => Err(StoreError::bad(
                path,
                format!("has no `{key}` in its meta table"),
            )),
        }
    };
    same("recipe_name", &recipe.name)?;
    same("recipe", &recipe.text)?;
    same("expert", &opts.expert)?;
    Ok(conn)
}

/// The meta table of a new store of `recipe`.
fn new_meta(
    recipe: &Recipe,
    opts: &CollectOptions,
    skipped: &[String],
) -> Vec<(&'static str, String)> {
    let created = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    vec![
        ("recipe_name", recipe.name.clone()),
        ("recipe", recipe.text.clone()),
        ("expert", opts.expert.clone()),
        ("context", recipe.context.to_string()),
        ("obs_size", recipe.obs_size.to_string()),
        ("max_steps", recipe.max_steps.to_string()),
        ("trim_after_arrival", recipe.trim_after_arrival.to_string()),
        (
            "skipped",
            serde_json::to_string(skipped).unwrap_or_default(),
        ),
        ("created_unix", created.to_string()),
        ("dtzoo_version", env!("CARGO_PKG_VERSION").to_string()),
    ]
}

pub(super) fn first_line(s: &str) -> String {
    let line = s.lines().next().unwrap_or("");
    if s.lines().count() > 1 {
        format!("{line} ...")
    } else {
        line.to_string()
    }
}

/// Makes, solves and records one instance.
fn run_one(spec: &InstanceSpec, recipe: &Recipe, expert: &dyn Expert, budget: &Budget) -> Outcome {
    let (instance, result) = match spec.make(recipe.max_steps) {
        Err(why) => (None, Err(format!("cannot make the instance: {why}"))),
        Ok(inst) => {
            let result = solve_checked(expert, &inst, budget)
                .map_err(|e| e.to_string())
                .and_then(|sol| {
                    record(&inst, &sol, recipe.obs_size, recipe.trim_after_arrival)
                        .map(|ep| (sol, ep))
                });
            (Some(inst), result)
        }
    };
    let grid = instance.as_ref().map(|i| i.grid());
    Outcome {
        key: spec.key.clone(),
        name: instance
            .as_ref()
            .map_or_else(|| spec.key.clone(), |i| i.name().to_string()),
        width: grid.map_or(0, |g| g.width()),
        height: grid.map_or(0, |g| g.height()),
        agents: instance.as_ref().map_or(0, |i| i.agents()),
        obstacles: grid.map_or(0, |g| g.obstacle_count()),
        instance: instance
            .as_ref()
            .map(instance_to_string)
            .unwrap_or_default(),
        first_step: 0,
        result,
    }
}

/// What [`write`] did with an outcome.
pub(super) enum Stored {
    /// The instance and this many trajectories.
    Written(usize),
    /// Another process stored the same instance first: nothing was written.
    AlreadyThere,
}

/// The reason a solved instance carries when the wall clock, not the work limit, ended
/// its expert's search.
pub const STOPPED_BY_TIME: &str =
    "the time limit stopped the search: the plan depends on the machine's speed";

/// Writes one instance and its trajectories in one transaction; an instance another
/// process (a second `collect` on the same store) wrote first is left as it is.
pub(super) fn write(
    conn: &mut Connection,
    path: &Path,
    expert: &str,
    o: &Outcome,
) -> Result<Stored, StoreError> {
    let tx = conn
        .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
        .at(path)?;
    let (status, reason, soc, makespan, runtime, steps, success) = match &o.result {
        Ok((sol, ep)) => (
            "solved",
            sol.stopped_by_time.then_some(STOPPED_BY_TIME),
            Some(sol.soc as i64),
            Some(sol.makespan as i64),
            Some(sol.runtime_ms),
            ep.steps,
            ep.success,
        ),
        Err(why) => ("failed", Some(why.as_str()), None, None, None, 0, false),
    };
    let inserted = tx
        .execute(
            "INSERT INTO instances (key, name, width, height, agents, obstacles, status, reason, expert, soc, makespan,
                                runtime_ms, steps, success, instance)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15)
         ON CONFLICT (key) DO NOTHING",
            params![
                o.key, o.name, o.width, o.height, o.agents as i64, o.obstacles as i64, status, reason, expert, soc,
                makespan, runtime, steps, success, o.instance
            ],
        )
        .at(path)?;
    if inserted == 0 {
        return Ok(Stored::AlreadyThere); // the transaction rolls back on drop
    }
    claims::settle(&tx, &o.key).at(path)?;
    let id = tx.last_insert_rowid();
    if o.first_step > 0 {
        tx.execute(
            "INSERT INTO offsets (instance_id, first_step) VALUES (?1, ?2)",
            params![id, o.first_step],
        )
        .at(path)?;
    }
    let mut written = 0;
    if let Ok((_, ep)) = &o.result {
        let mut insert = tx
            .prepare_cached(
                "INSERT INTO trajectories (instance_id, agent, length, actions, events, observations, digest)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            )
            .at(path)?;
        for tr in ep.trajectories.iter().filter(|t| !t.is_empty()) {
            let d = digest::trajectory(&digest::Parts {
                key: &o.key,
                first_step: o.first_step,
                agent: tr.agent,
                actions: &tr.actions,
                events: &tr.events,
                observations: &tr.observations,
            });
            insert
                .execute(params![
                    id,
                    tr.agent,
                    tr.len() as i64,
                    tr.actions,
                    tr.events,
                    tr.observations,
                    &d[..]
                ])
                .at(path)?;
            written += 1;
        }
    }
    tx.commit().at(path)?;
    Ok(Stored::Written(written))
}

/// Keys of the instances a store holds: what a rerun skips.
pub(super) fn stored_keys(conn: &Connection, path: &Path) -> Result<HashSet<String>, StoreError> {
    let mut stmt = conn.prepare("SELECT key FROM instances").at(path)?;
    stmt.query_map([], |r| r.get(0))
        .at(path)?
        .collect::<Result<_, _>>()
        .at(path)
}

/// What [`solve_all`] wrote.
pub(super) struct Written {
    pub solved: usize,
    pub failed: usize,
    pub trajectories: usize,
    /// Solved instances whose search the wall clock ended.
    pub stopped_by_time: usize,
    /// Outcomes another process had stored first (kept as that process wrote them).
    pub elsewhere: usize,
}

/// What [`solve_all`] solves: the items, the word for them on the progress bar, and
/// each one's key in the store.
pub(super) struct Batch<'a, T> {
    pub todo: &'a [T],
    pub noun: &'a str,
    pub key: fn(&T) -> &str,
}

/// Solves the batch on `jobs` threads with `solve` and writes each outcome as it
/// arrives, one transaction each; the first error stops the solving and is returned.
/// Each item is claimed first, so that an item another process is solving is left to
/// it (counted `elsewhere`). The progress bar shows when `progress`.
pub(super) fn solve_all<T: Sync>(
    conn: &mut Connection,
    path: &Path,
    expert: &str,
    (jobs, progress): (usize, bool),
    batch: Batch<'_, T>,
    claims: &Claims,
    solve: impl Fn(&T) -> Outcome + Sync,
) -> Result<Written, StoreError> {
    let result = solve_claimed(conn, path, expert, (jobs, progress), batch, claims, solve);
    let released = claims.release();
    let w = result?;
    released.map(|()| w)
}

fn solve_claimed<T: Sync>(
    conn: &mut Connection,
    path: &Path,
    expert: &str,
    (jobs, progress): (usize, bool),
    Batch { todo, noun, key }: Batch<'_, T>,
    claims: &Claims,
    solve: impl Fn(&T) -> Outcome + Sync,
) -> Result<Written, StoreError> {
    let started = Instant::now();
    let bar = if progress {
        ProgressBar::new(todo.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{bar:30}} {{pos}}/{{len}} {noun}, {{msg}} [{{elapsed}} < {{eta}}]"
        ))
        .expect("a valid template"),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| StoreError::bad(path, e.to_string()))?;
    // None: another process has the item.
    let (tx, rx) = mpsc::sync_channel::<Result<Option<Outcome>, StoreError>>(4 * jobs.max(1));
    let mut w = Written {
        solved: 0,
        failed: 0,
        trajectories: 0,
        stopped_by_time: 0,
        elsewhere: 0,
    };
    let mut write_error = None;
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        s.spawn(|| {
            pool.install(|| {
                todo.par_iter().for_each_with(tx, |tx, item| {
                    if stop.load(Ordering::Relaxed) {
                        return; // the writer stopped on an error
                    }
                    let outcome = claims.take(key(item)).map(|mine| mine.then(|| solve(item)));
                    let _ = tx.send(outcome);
                });
            });
        });
        for outcome in rx {
            // Written here: the trajectories and the outcome; None: another process's.
            let written = outcome.and_then(|o| match o {
                Some(o) => write(conn, path, expert, &o).map(|s| match s {
                    Stored::Written(n) => Some((n, o)),
                    Stored::AlreadyThere => None,
                }),
                None => Ok(None),
            });
            match written {
                Ok(Some((n, outcome))) => {
                    w.trajectories += n;
                    match &outcome.result {
                        Ok((sol, _)) => {
                            w.solved += 1;
                            w.stopped_by_time += usize::from(sol.stopped_by_time);
                        }
                        Err(_) => w.failed += 1,
                    }
                }
                Ok(None) => w.elsewhere += 1,
                Err(e) => {
                    write_error = Some(e);
                    stop.store(true, Ordering::Relaxed);
                    break;
                }
            }
            let done = w.solved + w.failed + w.elsewhere;
            let rate = done as f64 / started.elapsed().as_secs_f64().max(1e-9);
            bar.set_message(format!("{} failed, {rate:.1}/s", w.failed));
            bar.inc(1);
            if crate::interrupt::requested() {
                write_error = Some(StoreError::Interrupted {
                    path: path.to_path_buf(),
                });
                stop.store(true, Ordering::Relaxed);
                break;
            }
        }
    });
    bar.finish_and_clear();
    match write_error {
        Some(e) => Err(e),
        None => Ok(w),
    }
}

/// How long another machine's claim holds: well past what one instance may take.
pub(super) fn lease_s(time_limit_s: f64) -> f64 {
    (10.0 * time_limit_s).max(3600.0)
}

/// Collects `recipe` with `expert` into the store of `opts`.
pub fn collect(
    recipe: &Recipe,
    expert: &dyn Expert,
    opts: &CollectOptions,
) -> Result<CollectReport, StoreError> {
    let started = Instant::now();
    let plan = recipe
        .plan()
        .map_err(|e| StoreError::bad(&opts.db, e.to_string()))?;
    let specs: Vec<InstanceSpec> = plan
        .specs
        .into_iter()
        .enumerate()
        .filter(|(i, _)| opts.shard.is_none_or(|s| s.takes(*i)))
        .map(|(_, s)| s)
        .collect();
    let mut conn = prepare(recipe, opts, &plan.skipped)?;
    let path = opts.db.as_path();
    let done = stored_keys(&conn, path)?;
    let todo: Vec<&InstanceSpec> = specs.iter().filter(|s| !done.contains(&s.key)).collect();
    let resumed = specs.len() - todo.len();
    let budget = recipe.budget(opts.time_limit, opts.work_limit);
    let claims = Claims::open(
        path,
        lease_s(budget.time_limit.map_or(0.0, |t| t.as_secs_f64())),
    )?;
    let batch = Batch {
        todo: &todo,
        noun: "instances",
        key: |s: &&InstanceSpec| s.key.as_str(),
    };
    let w = solve_all(
        &mut conn,
        path,
        &opts.expert,
        (opts.jobs, opts.progress),
        batch,
        &claims,
        |spec| run_one(spec, recipe, expert, &budget),
    )?;
    let (solved, failed, trajectories) = (w.solved, w.failed, w.trajectories);
    let resumed = resumed + w.elsewhere;
    let seconds = started.elapsed().as_secs_f64();
    Ok(CollectReport {
        db: opts.db.clone(),
        recipe: recipe.name.clone(),
        expert: opts.expert.clone(),
        instances: specs.len(),
        resumed,
        solved,
        failed,
        trajectories,
        stopped_by_time: w.stopped_by_time,
        seconds,
        instances_per_s: (solved + failed) as f64 / seconds.max(1e-9),
        skipped: plan.skipped,
    })
}
