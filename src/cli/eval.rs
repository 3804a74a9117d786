//! `dtzoo eval`: a zoo model's agents on a suite, every episode into the run store.

use super::zoo::ZooFolder;
use super::{Failure, Output, input, output};
use crate::acting::{Acting, Llm, Overrides, PAPER, Preset, RunOptions, TakeoverOptions};
use crate::eval::evaluate;
use crate::eval::report::{self, Row};
use crate::eval::suite::{self, SuiteSpec};
use crate::llm::cache::ResponseCache;
use crate::llm::prompt::Prompts;
use crate::llm::{ChatClient, ClientConfig, LlmSteer, OracleSteer, Steer};
use crate::runs::Tally;
use crate::runs::{NewRun, RunInfo, RunStore};
use crate::shard::Shard;
use crate::train::Backend;
use crate::zoo::checkpoint;
use crate::zoo::{Entry, Registry};
use anyhow::anyhow;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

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
    backend: String,
    #[command(flatten)]
    pub(crate) zoo: ZooFolder,
}

impl ActingArgs {
    /// How `model` acts: its preset (`--acting`, else its card's recommended one) with
    /// the flags given over it.
    pub(crate) fn run_options(&self, model: &str, data_dir: &Path) -> Result<RunOptions, Failure> {
        let entry = self.zoo_entry(model, data_dir)?;
        let name = match (&self.acting, &entry) {
            (Some(name), _) => name.clone(),
            (None, Some(e)) => e.default_preset().to_string(),
            (None, None) => PAPER.to_string(),
        };
        let preset = match &entry {
            Some(e) => e.preset(&name).map_err(input)?,
            None if name == PAPER => Preset::paper(),
            None => {
                return Err(input(anyhow!(
                    "`{model}` is a checkpoint folder: its only preset is `{PAPER}` (zoo models have their card's)"
                )));
            }
        };
        let acting = self.flags.over(&preset.options).map_err(input)?;
        acting.check().map_err(|e| input(anyhow!(e)))?;
        Ok(RunOptions::new(&name, &preset.options, &acting, self.limit))
    }

    /// `model`'s zoo entry; none where it names a checkpoint folder.
    fn zoo_entry(&self, model: &str, data_dir: &Path) -> Result<Option<Entry>, Failure> {
        if Path::new(model).join(checkpoint::CARD_FILE).is_file() {
            return Ok(None);
        }
        let registry = Registry::open(&self.zoo.dir(data_dir)?, data_dir).map_err(input)?;
        Ok(Some(registry.get(model).map_err(input)?.clone()))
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

/// The steerer `takeover` names (none for `none`).
fn steerer(takeover: &TakeoverOptions, data_dir: &Path) -> Result<Option<Box<dyn Steer>>, Failure> {
    match takeover.llm {
        Llm::None => Ok(None),
        Llm::Oracle => {
            let expert = crate::experts::Registry::load(Path::new("plugins"))
                .map_err(input)?
                .get("lacam-first")
                .map_err(input)?;
            Ok(Some(Box::new(OracleSteer::new(expert, 1.0))))
        }
        Llm::Openai => {
            let t = takeover;
            let config = ClientConfig {
                base_url: t.llm_base_url.clone(),
                model: t.llm_model.clone(),
                key: std::env::var("OPENAI_API_KEY")
                    .ok()
                    .filter(|k| !k.is_empty())
                    .map(crate::llm::ApiKey::new),
                timeout: Duration::from_secs_f64(t.llm_timeout),
                retries: t.llm_retries,
                backoff: Duration::from_secs_f64(t.llm_backoff),
                concurrency: t.llm_concurrency as usize,
                temperature: 0.0,
                max_prompt_tokens: t.llm_max_prompt_tokens,
            };
            let client = ChatClient::new(config).map_err(input)?;
            let prompts = Prompts::load(&t.prompts).map_err(input)?;
            let cache = ResponseCache::open(&data_dir.join("llm-cache.db")).map_err(input)?;
            let steer =
                LlmSteer::new(client, prompts, cache).map_err(|e| Failure::Work(e.into()))?;
            Ok(Some(Box::new(steer)))
        }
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

/// What `eval --json` prints.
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
    pub dynamic: Vec<report::DynamicRow>,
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

/// The run store of a data folder.
pub(crate) fn run_store(data_dir: &Path) -> Result<RunStore, Failure> {
    RunStore::open(&data_dir.join("runs.db")).map_err(input)
}

/// The report of a stored run.
pub(crate) fn report_of(store: &RunStore, info: &RunInfo) -> Result<EvalReport, Failure> {
    let episodes = store.episodes(info.id).map_err(input)?;
    let (rows, all) = report::by_agents(&episodes);
    let mut llm = Tally::default();
    for e in &episodes {
        llm.add(&e.llm);
    }
    let options = stored_options(info)?;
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

/// Evaluates `model` on `suite_name` as `options` say (or resumes run `resume`, whose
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
    let checkpoint_dir = match args.zoo_entry(model_name, data_dir)? {
        Some(entry) => entry.path,
        None => PathBuf::from(model_name),
    };
    let backend: Backend = args
        .backend
        .parse()
        .map_err(|e: String| input(anyhow!(e)))?;
    let device = backend.device().map_err(|e| input(anyhow!(e)))?;
    let (model, card) = checkpoint::load(&checkpoint_dir, None, &device).map_err(input)?;
    let mut suite = suite::resolve(suite_spec).map_err(input)?;
    if options.limit > 0 {
        suite.instances.truncate(options.limit);
    }
    let steer = steerer(&options.acting.takeover, data_dir)?;
    let mut store = run_store(data_dir)?;
    let mine: Vec<usize> = (0..suite.instances.len())
        .filter(|&i| options.shard.is_none_or(|s| s.takes(i)))
        .collect();
    let (run, todo) = match resume {
        Some(id) => {
            let done = store.done_episodes(id).map_err(input)?;
            let todo: Vec<usize> = mine
                .into_iter()
                .filter(|i| done.binary_search(i).is_err())
                .collect();
            (id, todo)
        }
        None => {
            let id = store
                .create(&NewRun {
                    model: model_name,
                    checkpoint: &checkpoint_dir.display().to_string(),
                    variant: &card.variant.name,
                    suite: &suite.name,
                    pogema: suite.pogema.as_deref(),
                    options: &options.to_json(),
                    episodes: mine.len(),
                })
                .map_err(input)?;
            (id, mine)
        }
    };
    let bar = if !quiet && std::io::stderr().is_terminal() {
        ProgressBar::new(todo.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {bar:30} {pos}/{len} episodes ({per_sec}, eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("run {run}: {model_name} on {suite_spec}"));
    let started = std::time::Instant::now();
    let config = card.variant.model.clone();
    let instances = suite.instances.clone();
    let store_lock = Mutex::new(&mut store);
    let on_wave = |episodes: &[crate::runs::Episode]| -> Result<(), String> {
        let mut s = store_lock
            .lock()
            .map_err(|_| "run store lock".to_string())?;
        s.put(run, &instances, episodes)
            .map_err(|e| e.to_string())?;
        crate::fault::point("eval:wave");
        bar.inc(episodes.len() as u64);
        Ok(())
    };
    evaluate(
        &suite.instances,
        &todo,
        &model,
        &device,
        &config,
        card.variant.reward,
        &options.acting,
        args.wave,
        steer.as_deref(),
        &on_wave,
    )
    .map_err(|e| {
        Failure::Work(anyhow!(
            "run {run}: {e} (resume with `dtzoo eval --resume {run}`)"
        ))
    })?;
    bar.finish_and_clear();
    if crate::interrupt::requested() {
        let data = if data_dir == Path::new("data") {
            String::new()
        } else {
            format!(
                " --data-dir {}",
                crate::interrupt::quote(&data_dir.display().to_string())
            )
        };
        return Err(Failure::Interrupted {
            resume: format!("dtzoo{data} eval --resume {run}"),
        });
    }
    store
        .finish(run, started.elapsed().as_secs_f64())
        .map_err(|e| Failure::Work(e.into()))?;
    Ok(run)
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
        "run {}: {} ({}) on {} ({} episodes, {:.1} s)\n",
        r.run,
        r.model,
        r.options.label(),
        r.suite,
        r.episodes,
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
    let store = run_store(data_dir)?;
    let info = store.run(id).map_err(input)?;
    let report = report_of(&store, &info)?;
    output(args.json, &report, || report_text(&report))
}
