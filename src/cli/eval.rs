//! `dtzoo eval`: a zoo model's agents on a suite, every episode into the run store.

use super::zoo::ZooFolder;
use super::{Failure, Output, failure, input, output};
use crate::acting::{Acting, Overrides, RunOptions};
use crate::api::{self, ApiError, EvalRequest, Progress, Start, Workspace};
use crate::eval::report;
use crate::eval::suite::SuiteSpec;
use crate::runs::{RunInfo, RunStore};
use crate::shard::Shard;
use crate::train::Backend;
use anyhow::anyhow;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::Path;

pub use crate::api::EvalReport;

/// How to act and where to look: what `eval`, `compare` and `quickstart` share.
#[derive(Debug, Clone, Args)]
pub struct ActingArgs {
    /// A preset of the model's card (`dtzoo zoo show MODEL` lists them; `paper`: the
    /// paper's agents, the most likely action and no lever); the acting flags below
    /// change its values [default: the card's recommended preset].
    #[arg(long, value_name = "PRESET")]
    pub(crate) acting: Option<String>,
    #[command(flatten)]
    flags: Overrides<Acting>,
    /// Episodes of one agent count played together as one batch.
    #[arg(long, default_value_t = 8)]
    wave: usize,
    /// At most this many instances of the suite (in order; 0: all).
    #[arg(long, default_value_t = 0)]
    limit: usize,
    /// flex, tch, tch-cuda or cuda (those compiled in).
    #[arg(long, default_value = "flex")]
    backend: Backend,
    #[command(flatten)]
    pub(crate) zoo: ZooFolder,
}

impl ActingArgs {
    /// Where `model` is read from and runs go.
    pub(crate) fn workspace(&self, data_dir: &Path) -> Workspace {
        self.zoo.workspace(data_dir)
    }

    /// How `model` acts: its preset (`--acting`, else its card's recommended one) with
    /// the flags given over it.
    pub(crate) fn run_options(&self, model: &str, data_dir: &Path) -> Result<RunOptions, Failure> {
        let workspace = self.workspace(data_dir);
        let model = api::model(&workspace, model).map_err(|e| failure(e, data_dir))?;
        let over = |base: &Acting| self.flags.over(base).map_err(|e| e.to_string());
        api::run_options(&model, self.acting.as_deref(), over, self.limit)
            .map_err(|e| failure(e, data_dir))
    }

    /// The request to evaluate `model` on `suite` as `options` say.
    fn request(&self, model: &str, suite: &SuiteSpec, options: &RunOptions) -> EvalRequest {
        EvalRequest {
            model: model.to_string(),
            suite: suite.clone(),
            options: options.clone(),
            wave: self.wave,
            backend: self.backend,
        }
    }

    /// The acting flags given (refused with `--resume`, which plays the run's own).
    fn given(&self) -> Vec<String> {
        let mut given = self.flags.given();
        if self.acting.is_some() {
            given.insert(0, "--acting".into());
        }
        given
    }
}

/// A stored run's options, typed.
pub(crate) fn stored_options(info: &RunInfo) -> Result<RunOptions, Failure> {
    RunOptions::from_json(&info.options).map_err(|e| input(anyhow!("run {}: {e}", info.id)))
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A model of the zoo (`dtzoo zoo list`), or a checkpoint folder (RUN/best, ...).
    #[arg(long, required_unless_present = "resume")]
    model: Option<String>,
    /// A built-in: pogema-random, pogema-mazes, pogema-warehouse, pogema-movingai,
    /// pogema-puzzles (POGEMA's benchmark), dynamic (the
    /// paper's goal changes), random-N, maze-N (N×N maps, 4 to 32 agents); or a folder
    /// of instance files (*.json) or MovingAI maps and scenarios (*.map, *.scen). `:N`
    /// keeps N maps per combination, `:aN,M` these agent counts (pogema-random:a32).
    #[arg(long, required_unless_present = "resume", value_name = "SUITE")]
    suite: Option<SuiteSpec>,
    /// Continue an interrupted run: its model, suite and options, the missing episodes.
    #[arg(long, conflicts_with_all = ["model", "suite"])]
    resume: Option<i64>,
    #[command(flatten)]
    acting: ActingArgs,
    /// K/N: play only the K-th of N disjoint parts of the suite (episodes i with
    /// i mod N = K - 1), e.g. one task of a job array; `dtzoo runs merge` joins the parts.
    #[arg(long, conflicts_with = "resume")]
    shard: Option<Shard>,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

/// The run store of a data folder.
pub(crate) fn run_store(data_dir: &Path) -> Result<RunStore, Failure> {
    RunStore::open(&data_dir.join("runs.db")).map_err(input)
}

/// The report of a stored run (which never stops half-way).
pub(crate) fn report_of(store: &RunStore, info: &RunInfo) -> Result<EvalReport, Failure> {
    api::evaluate::report_of(store, info).map_err(|e| match e {
        ApiError::Work(e) => Failure::Work(anyhow!(e)),
        e => Failure::Input(anyhow!(e)),
    })
}

/// The terminal's progress bar over a run's episodes (hidden off a terminal or quiet).
struct Bar(ProgressBar, String);

impl Progress for Bar {
    fn begin(&self, run: i64, episodes: usize) {
        self.0.set_length(episodes as u64);
        self.0.set_prefix(format!("run {run}: {}", self.1));
    }

    fn advance(&self, episodes: usize) {
        self.0.inc(episodes as u64);
    }
}

/// Evaluates `model` on `suite_spec` as `options` say (or resumes run `resume`, whose
/// options they are), storing every episode; returns the run's id.
pub(crate) fn evaluate_model(
    model_name: &str,
    suite_spec: &SuiteSpec,
    options: &RunOptions,
    resume: Option<i64>,
    args: &ActingArgs,
    data_dir: &Path,
    quiet: bool,
) -> Result<i64, Failure> {
    let bar = if !quiet && std::io::stderr().is_terminal() {
        ProgressBar::new(0)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {bar:30} {pos}/{len} episodes ({per_sec}, eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let progress = Bar(bar, format!("{model_name} on {suite_spec}"));
    let start = resume.map_or(Start::Fresh, Start::Resume);
    let request = args.request(model_name, suite_spec, options);
    let run = api::evaluate(&args.workspace(data_dir), &request, start, &progress)
        .map_err(|e| failure(e, data_dir));
    progress.0.finish_and_clear();
    run
}

/// The text of a run's report.
pub(crate) fn report_text(r: &EvalReport) -> String {
    let body: Vec<Vec<String>> = r
        .by_agents
        .iter()
        .map(|row| {
            vec![
                row.agents.to_string(),
                row.episodes.to_string(),
                format!("{:.3}", row.csr),
                report::interval(row.csr_95),
                row.isr.map_or("-".into(), |v| format!("{v:.3}")),
                format!("{:.1}", row.soc),
                format!("{:.1}", row.makespan),
                row.cr.map_or("-".into(), |v| format!("{v:.3}")),
            ]
        })
        .collect();
    let mut t = format!(
        "run {}: {} ({}) on {} ({} episode{}, {:.1} s)\n",
        r.run,
        r.model,
        r.options.label(),
        r.suite,
        r.episodes,
        if r.episodes == 1 { "" } else { "s" },
        r.seconds
    );
    t += &report::table(
        &[
            "agents", "episodes", "CSR", "CSR 95 %", "ISR", "SoC", "makespan", "CR",
        ],
        &body,
        false,
    );
    if r.llm.llm_calls > 0 {
        t += &format!(
            "\nLLM: {} queries ({} from the cache), {} agent actions fell back to the DT, {} failed queries, {} tokens (${:.2})\n",
            r.llm.llm_calls,
            r.llm.llm_cached,
            r.llm.llm_fallbacks,
            r.llm.llm_errors,
            r.llm_tokens,
            r.llm_cost_usd
        );
    }
    if !r.dynamic.is_empty() {
        t += "\ngoal changes (MS: makespan, SR: success rate, CR: collision rate)\n";
        t += &report::dynamic_table(&[&r.dynamic], false);
    }
    t
}

pub fn run(args: EvalArgs, data_dir: &Path) -> Result<Output, Failure> {
    let (model, suite, options) = match args.resume {
        Some(id) => {
            let given = args.acting.given();
            if !given.is_empty() {
                return Err(input(anyhow!(
                    "--resume plays run {id} as it started; leave out {}",
                    given.join(", ")
                )));
            }
            let info = run_store(data_dir)?.run(id).map_err(input)?;
            let options = stored_options(&info)?;
            let suite: SuiteSpec = info
                .suite
                .parse()
                .map_err(|e: String| input(anyhow!("run {id}: {e}")))?;
            (info.model, suite, options)
        }
        None => {
            let model = args.model.clone().unwrap_or_default();
            let mut options = args.acting.run_options(&model, data_dir)?;
            options.shard = args.shard;
            let suite = args
                .suite
                .clone()
                .ok_or_else(|| input(anyhow!("give --suite")))?;
            (model, suite, options)
        }
    };
    let id = evaluate_model(
        &model,
        &suite,
        &options,
        args.resume,
        &args.acting,
        data_dir,
        args.json,
    )?;
    let report =
        api::report(&args.acting.workspace(data_dir), id).map_err(|e| failure(e, data_dir))?;
    output(args.json, &report, || report_text(&report))
}
