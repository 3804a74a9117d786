//! Evaluating a model: its agents on a suite, every episode into the run store, fresh
//! or resumed; and a stored run's report.

use super::{ApiError, Workspace, steerer};
use crate::acting::{Acting, Llm, PAPER, Preset, RunOptions};
use crate::disk::DiskError;
use crate::eval::report::{self, DynamicRow, Row};
use crate::eval::suite::{self, SuiteSpec};
use crate::runs::{Episode, NewRun, RunInfo, RunStatus, RunStore, RunsError, Tally};
use crate::train::Backend;
use crate::zoo::{Entry, Registry, checkpoint};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// A model as a request names it: a zoo model, or a checkpoint folder (RUN/best, ...).
#[derive(Debug, Clone)]
pub enum ModelRef {
    Zoo(Box<Entry>),
    Checkpoint(PathBuf),
}

/// The model `name` names: a checkpoint folder where it is one, else a zoo model.
pub fn model(workspace: &Workspace, name: &str) -> Result<ModelRef, ApiError> {
    if Path::new(name).join(checkpoint::CARD_FILE).is_file() {
        return Ok(ModelRef::Checkpoint(PathBuf::from(name)));
    }
    let zoo = workspace
        .zoo_dir()
        .map_err(|e| workspace.unpack_failure(e))?;
    let registry = Registry::open(&zoo, &workspace.data).map_err(ApiError::request)?;
    let entry = registry.get(name).map_err(ApiError::request)?;
    Ok(ModelRef::Zoo(Box::new(entry.clone())))
}

impl ModelRef {
    /// The checkpoint folder.
    pub fn dir(&self) -> &Path {
        match self {
            ModelRef::Zoo(entry) => &entry.path,
            ModelRef::Checkpoint(dir) => dir,
        }
    }

    /// The preset `name`, or the card's recommended one; a checkpoint folder has only
    /// the paper's.
    pub fn preset(&self, name: Option<&str>) -> Result<(String, Preset), ApiError> {
        match self {
            ModelRef::Zoo(entry) => {
                let name = name.unwrap_or(entry.default_preset());
                let preset = entry.preset(name).map_err(ApiError::request)?;
                Ok((name.to_string(), preset))
            }
            ModelRef::Checkpoint(_) if name.is_none_or(|n| n == PAPER) => {
                Ok((PAPER.to_string(), Preset::paper()))
            }
            ModelRef::Checkpoint(dir) => Err(ApiError::request(format!(
                "`{}` is a checkpoint folder: its only preset is `{PAPER}` (zoo models have their card's)",
                dir.display()
            ))),
        }
    }
}

/// How `model` acts: its preset `preset` (else the card's recommended one) changed by
/// `edit`, checked, on the first `limit` instances of a suite (0: all).
pub fn run_options(
    model: &ModelRef,
    preset: Option<&str>,
    edit: impl FnOnce(&Acting) -> Result<Acting, String>,
    limit: usize,
) -> Result<RunOptions, ApiError> {
    let (name, preset) = model.preset(preset)?;
    let acting = edit(&preset.options).map_err(ApiError::request)?;
    acting.check().map_err(ApiError::request)?;
    Ok(RunOptions::new(&name, &preset.options, &acting, limit))
}

/// What to evaluate.
#[derive(Debug, Clone)]
pub struct EvalRequest {
    /// The model as named (a zoo name or a checkpoint folder): the run store keeps it.
    pub model: String,
    pub suite: SuiteSpec,
    pub options: RunOptions,
    /// Episodes of one agent count played together as one batch.
    pub wave: usize,
    pub backend: Backend,
}

/// A new run, or the missing episodes of a stored one (whose request this must be).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    Fresh,
    Resume(i64),
}

/// What a long evaluation tells as it goes; `()` tells nothing.
pub trait Progress: Sync {
    /// The run has `episodes` left to play.
    fn begin(&self, _run: i64, _episodes: usize) {}
    /// `episodes` more are stored.
    fn advance(&self, _episodes: usize) {}
}

impl Progress for () {}

/// Plays `request` (or the rest of a stored run), storing every wave of episodes as it
/// ends; returns the run's id. A Ctrl-C stops it after the wave in flight.
pub fn evaluate(
    workspace: &Workspace,
    request: &EvalRequest,
    start: Start,
    progress: &dyn Progress,
) -> Result<i64, ApiError> {
    let dir = model(workspace, &request.model)?.dir().to_path_buf();
    let device = request.backend.device().map_err(ApiError::request)?;
    let (model, card) = checkpoint::load(&dir, None, &device).map_err(ApiError::request)?;
    let mut suite = suite::resolve(&request.suite).map_err(ApiError::request)?;
    let options = &request.options;
    if options.limit > 0 {
        suite.instances.truncate(options.limit);
    }
    let steer = steerer(&options.acting.takeover, workspace)?;
    let mut store = RunStore::open(&workspace.runs_db()).map_err(ApiError::request)?;
    let mine: Vec<usize> = (0..suite.instances.len())
        .filter(|&i| options.shard.is_none_or(|s| s.takes(i)))
        .collect();
    let (run, todo) = open_run(
        &store,
        request,
        &suite,
        &dir,
        &card.variant.name,
        mine,
        start,
    )?;
    progress.begin(run, todo.len());
    let started = Instant::now();
    let store_lock = Mutex::new(&mut store);
    // A full disk or read-only folder, kept typed across the rollout's string errors.
    let disk: Mutex<Option<DiskError>> = Mutex::new(None);
    let on_wave = |episodes: &[Episode]| -> Result<(), String> {
        let mut s = store_lock
            .lock()
            .map_err(|_| "run store lock".to_string())?;
        s.put(run, &suite.instances, episodes).map_err(|e| {
            let text = e.to_string();
            if let (RunsError::Disk(d), Ok(mut slot)) = (e, disk.lock()) {
                *slot = Some(d);
            }
            text
        })?;
        crate::fault::point("eval:wave");
        progress.advance(episodes.len());
        Ok(())
    };
    let played = crate::eval::evaluate(
        &suite.instances,
        &todo,
        &model,
        &device,
        &card.variant.model,
        card.variant.reward,
        &options.acting,
        request.wave,
        steer.as_deref(),
        &on_wave,
    );
    let disk = disk.into_inner().ok().flatten();
    close_run(&mut store, run, started, played.map(drop), disk)
}

/// Marks the run done, or stopped (by Ctrl-C, or a full disk if it still takes that
/// much), so that the same command goes on with it; a failure says how to resume.
fn close_run(
    store: &mut RunStore,
    run: i64,
    started: Instant,
    played: Result<(), String>,
    disk: Option<DiskError>,
) -> Result<i64, ApiError> {
    if let Err(e) = played {
        let resume = format!("(or `dtzoo eval --resume {run}`)");
        return Err(match disk {
            Some(d) => {
                let _ = store.stop(run, started.elapsed().as_secs_f64());
                ApiError::request(format!("run {run}: {d} {resume}"))
            }
            None => ApiError::work(format!("run {run}: {e} {resume}")),
        });
    }
    if crate::interrupt::requested() {
        store
            .stop(run, started.elapsed().as_secs_f64())
            .map_err(ApiError::work)?;
        return Err(ApiError::Interrupted {
            what: super::Stopped::Run(run),
        });
    }
    store
        .finish(run, started.elapsed().as_secs_f64())
        .map_err(ApiError::work)?;
    Ok(run)
}

/// The run to play into and the episodes it lacks: the one `start` names, else a run of
/// the same model, suite and options that Ctrl-C stopped (the same command again goes
/// on with it, as for `collect` and `train`), else a new one.
fn open_run(
    store: &RunStore,
    request: &EvalRequest,
    suite: &suite::Suite,
    dir: &Path,
    variant: &str,
    mine: Vec<usize>,
    start: Start,
) -> Result<(i64, Vec<usize>), ApiError> {
    let options = request.options.to_json();
    let start = match start {
        Start::Fresh => store
            .newest(&request.model, &suite.name, &options, RunStatus::Stopped)
            .map_err(ApiError::request)?
            .map_or(Start::Fresh, Start::Resume),
        resume => resume,
    };
    match start {
        Start::Resume(id) => {
            store.restart(id).map_err(ApiError::request)?;
            let done = store.done_episodes(id).map_err(ApiError::request)?;
            let todo = mine.into_iter().filter(|i| done.binary_search(i).is_err());
            Ok((id, todo.collect()))
        }
        Start::Fresh => {
            let new = NewRun {
                model: &request.model,
                checkpoint: &dir.display().to_string(),
                variant,
                suite: &suite.name,
                pogema: suite.pogema.as_deref(),
                options: &options,
                episodes: mine.len(),
            };
            Ok((store.create(&new).map_err(ApiError::request)?, mine))
        }
    }
}

/// A stored run's figures: over all its episodes, by agent count, the goal changes'
/// table, and the LLM's part.
#[derive(Debug, Serialize)]
pub struct EvalReport {
    pub run: i64,
    pub model: String,
    pub suite: String,
    pub episodes: usize,
    #[serde(rename = "CSR")]
    pub csr: f64,
    #[serde(rename = "CSR_95")]
    pub csr_95: Option<[f64; 2]>,
    #[serde(rename = "ISR")]
    pub isr: Option<f64>,
    #[serde(rename = "SoC")]
    pub soc: f64,
    pub makespan: f64,
    #[serde(rename = "CR")]
    pub cr: Option<f64>,
    pub by_agents: Vec<Row>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub dynamic: Vec<DynamicRow>,
    /// The preset, the flags that changed it, and the options played.
    pub options: RunOptions,
    pub seconds: f64,
    /// The LLM's part, summed over the episodes.
    #[serde(flatten)]
    pub llm: Tally,
    pub llm_tokens: u64,
    /// What the tokens cost at --llm-price (0 for the oracle).
    pub llm_cost_usd: f64,
}

/// The report of run `run` of the workspace's run store.
pub fn report(workspace: &Workspace, run: i64) -> Result<EvalReport, ApiError> {
    let store = RunStore::open(&workspace.runs_db()).map_err(ApiError::request)?;
    let info = store.run(run).map_err(ApiError::request)?;
    report_of(&store, &info)
}

/// The report of a run of `store`.
pub(crate) fn report_of(store: &RunStore, info: &RunInfo) -> Result<EvalReport, ApiError> {
    let episodes = store.episodes(info.id).map_err(ApiError::request)?;
    let (rows, all) = report::by_agents(&episodes);
    let mut llm = Tally::default();
    for e in &episodes {
        llm.add(&e.llm);
    }
    let options = RunOptions::from_json(&info.options)
        .map_err(|e| ApiError::request(format!("run {}: {e}", info.id)))?;
    let t = &options.acting.takeover;
    let cost = match t.llm {
        Llm::Openai => t
            .llm_price
            .cost(llm.llm_prompt_tokens, llm.llm_completion_tokens),
        Llm::None | Llm::Oracle => 0.0,
    };
    Ok(EvalReport {
        run: info.id,
        model: info.model.clone(),
        suite: info.suite.clone(),
        episodes: all.episodes,
        csr: all.csr,
        csr_95: all.csr_95,
        isr: all.isr,
        soc: all.soc,
        makespan: all.makespan,
        cr: all.cr,
        by_agents: rows,
        dynamic: report::dynamic_rows(&episodes),
        options,
        seconds: info.seconds,
        llm_tokens: llm.tokens(),
        llm,
        llm_cost_usd: cost,
    })
}
