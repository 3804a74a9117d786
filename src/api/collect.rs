//! Collecting expert data: a recipe's instances solved by an expert into a trajectory
//! store (resumable), or a run's states solved again (DAgger's relabelling).

use super::{ApiError, Stopped, Workspace};
use crate::experts::Registry;
use crate::shard::Shard;
use crate::store::{
    self, CollectOptions, CollectReport, Planner, Recipe, RelabelOptions, RelabelReport, StoreError,
};
use dtzoo_mapf::Expert;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What to collect from a recipe.
#[derive(Debug, Clone)]
pub struct CollectRequest {
    /// A recipe file, or a shipped recipe by name or path (`paper`, `datasets/small.toml`).
    pub recipe: PathBuf,
    /// `NAME`, `NAME:key=value,...` or `cmd:/path/to/solver`.
    pub expert: String,
    /// The store [default: the workspace's store of the recipe].
    pub db: Option<PathBuf>,
    /// Instances solved at once [default: the cores this process may use].
    pub jobs: Option<usize>,
    /// Seconds per instance, instead of the recipe's.
    pub time_limit: Option<f64>,
    /// Budget checks per instance, instead of the recipe's.
    pub work_limit: Option<u64>,
    /// Only this part of the recipe's instances.
    pub shard: Option<Shard>,
    /// Start the store again if it holds another recipe or expert.
    pub force: bool,
    pub progress: bool,
}

/// Solves the recipe's instances that the store lacks into it.
pub fn collect(workspace: &Workspace, request: &CollectRequest) -> Result<CollectReport, ApiError> {
    check_time_limit(request.time_limit)?;
    let expert = expert(workspace, &request.expert)?;
    let path = crate::shipped::resolve(&request.recipe, "datasets", "toml")
        .map_err(|e| workspace.unpack_failure(e))?;
    if !path.exists() {
        return Err(ApiError::request(format!(
            "{}: no such recipe (shipped: {}; or a recipe file)",
            path.display(),
            shipped_recipes().join(", ")
        )));
    }
    let recipe = Recipe::read(&path).map_err(ApiError::request)?;
    let options = CollectOptions {
        db: request
            .db
            .clone()
            .unwrap_or_else(|| workspace.store(&recipe.name)),
        expert: request.expert.clone(),
        jobs: jobs(request.jobs),
        time_limit: request.time_limit,
        work_limit: request.work_limit,
        shard: request.shard,
        force: request.force,
        progress: request.progress,
    };
    store::collect(&recipe, expert.as_ref(), &options).map_err(failure)
}

/// The names of the shipped recipes (`datasets/NAME.toml`).
fn shipped_recipes() -> Vec<String> {
    crate::shipped::files_under("datasets")
        .filter_map(|(path, _)| path.strip_prefix("datasets/")?.strip_suffix(".toml"))
        .filter(|name| !name.contains('/'))
        .map(str::to_string)
        .collect()
}

/// What to relabel: the states a run's agents reached, solved again.
#[derive(Debug, Clone)]
pub struct RelabelRequest {
    pub run: i64,
    /// An expert as for [`CollectRequest`], or `own`: the run's own successful episodes.
    pub expert: String,
    /// The store [default: `DATA/stores/relabel.db`].
    pub db: Option<PathBuf>,
    /// A state every N steps [default: the run's model's context K].
    pub every: Option<u32>,
    /// At most this many states.
    pub limit: Option<usize>,
    /// Also the states of episodes that succeeded.
    pub successes: bool,
    pub jobs: Option<usize>,
    pub time_limit: Option<f64>,
    pub work_limit: Option<u64>,
    pub progress: bool,
}

/// A relabelling's report, and what it had to assume (a run whose model's card is gone).
#[derive(Debug)]
pub struct Relabelled {
    pub report: RelabelReport,
    pub every: u32,
    pub note: Option<String>,
}

/// Solves the states of the run again into the relabelled store.
pub fn relabel(workspace: &Workspace, request: &RelabelRequest) -> Result<Relabelled, ApiError> {
    check_time_limit(request.time_limit)?;
    let expert = (request.expert != store::OWN)
        .then(|| expert(workspace, &request.expert))
        .transpose()?;
    let planner = expert.as_deref().map_or(Planner::Own, Planner::Expert);
    let runs = crate::runs::RunStore::open(&workspace.runs_db()).map_err(ApiError::request)?;
    let info = runs.run(request.run).map_err(ApiError::request)?;
    // The run's model gives the window and, by default, the spacing of the states.
    let card = crate::zoo::checkpoint::read_card(Path::new(&info.checkpoint));
    let (obs_size, context, note) = match card {
        Ok(c) => (c.variant.model.obs_size, c.variant.model.context, None),
        Err(e) => {
            let size = crate::env::DEFAULT_SIZE;
            let note = format!("{e}: relabelling with a {size}x{size} window and K = 50");
            (size, 50, Some(note))
        }
    };
    let every = request.every.unwrap_or(context as u32);
    if every == 0 {
        return Err(ApiError::request("--every must be at least 1"));
    }
    let options = RelabelOptions {
        db: request
            .db
            .clone()
            .unwrap_or_else(|| workspace.store("relabel")),
        run: request.run,
        expert: request.expert.clone(),
        every,
        limit: request.limit,
        successes: request.successes,
        jobs: jobs(request.jobs),
        time_limit: request.time_limit.unwrap_or(1.0),
        work_limit: request.work_limit,
        obs_size,
        context,
        progress: request.progress,
    };
    let report = store::relabel(&runs, planner, &options).map_err(failure)?;
    Ok(Relabelled {
        report,
        every,
        note,
    })
}

fn check_time_limit(limit: Option<f64>) -> Result<(), ApiError> {
    match limit.filter(|t| !(*t > 0.0 && t.is_finite())) {
        Some(t) => Err(ApiError::request(format!(
            "--time-limit {t} must be a positive number of seconds"
        ))),
        None => Ok(()),
    }
}

/// The jobs asked for, or the cores this process may use (a CPU set included).
fn jobs(given: Option<usize>) -> usize {
    given
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// The expert `name` names (`own` is no expert: it is for relabelling only).
fn expert(workspace: &Workspace, name: &str) -> Result<Arc<dyn Expert>, ApiError> {
    if name == store::OWN {
        return Err(ApiError::request(format!(
            "--expert {}: a run's own episodes, for --from-run only",
            store::OWN
        )));
    }
    Registry::load(&workspace.plugins)
        .map_err(ApiError::request)?
        .get(name)
        .map_err(ApiError::request)
}

/// Bad or foreign files are the request's fault, SQLite failing while writing the work's.
fn failure(e: StoreError) -> ApiError {
    match e {
        StoreError::Bad { .. } | StoreError::Disk(_) => ApiError::request(e),
        StoreError::Sqlite { .. } => ApiError::work(e),
        StoreError::Interrupted { path } => ApiError::Interrupted {
            what: Stopped::Collection { db: path },
        },
    }
}
