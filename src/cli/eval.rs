//! `dtzoo eval`: a zoo model's agents on a suite, every episode into the run store.

use super::{Failure, Output, input, output};
use crate::env::DEFAULT_DETOUR_PENALTY;
use crate::eval::report::{self, Row};
use crate::eval::runs::{NewRun, RunInfo};
use crate::eval::{
    Acting, Choice, Clock, DetourRule, Ranked, RunStore, Shield, Target, Window, evaluate, suite,
};
use crate::llm::cache::ResponseCache;
use crate::llm::prompt::Prompts;
use crate::llm::{ChatClient, ClientConfig, LlmSteer, OracleSteer, Steer, Takeover, Tally};
use crate::train::{Backend, checkpoint};
use crate::zoo::Registry;
use anyhow::anyhow;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use serde_json::json;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

/// How to act and where to look: what `eval`, `compare` and `quickstart` share.
#[derive(Debug, Clone, Args)]
pub struct ActingArgs {
    /// Each agent's starting return-to-go: a number, `auto` (what its own shortest path
    /// would earn: 20 - 0.3 (d - 1), again after a goal change), or `replan` (that,
    /// from where it stands, at every step).
    #[arg(long, default_value = "auto")]
    target: String,
    /// Acting option: added to every `auto` or `replan` return-to-go target of an agent
    /// off its goal (its start, every replanned step, a detour's way, a new goal's):
    /// ask for more than the shortest path earns.
    #[arg(
        long,
        value_name = "R",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    target_offset: f32,
    /// What a full history of K steps keeps: `chunked` (nothing: histories restart
    /// every K steps, as training's chunks do; incremental), `half` (the last K/2) or
    /// `sliding` (the last K-1: the whole context recomputed every step).
    #[arg(long, default_value = "chunked")]
    window: String,
    /// The timesteps a history carries: `episode` (the episode's step, the paper's),
    /// `history` (the step within the agent's current history, so every history reads
    /// as an episode's start, as most of training's chunks are) or `cap:N` (the
    /// episode's step, held at N from step N on).
    #[arg(long, default_value = "episode")]
    clock: String,
    /// Acting option: never choose a move into an obstacle the agent sees (the paper's
    /// agents may).
    #[arg(long)]
    mask_walls: bool,
    /// Sample actions from the model's distribution (seeded by --seed) instead of
    /// taking the most likely.
    #[arg(long)]
    sample: bool,
    /// Softmax temperature for --sample.
    #[arg(long, default_value_t = 1.0)]
    temperature: f32,
    /// Acting option: an agent off its goal that has not come closer to it for N steps
    /// samples its actions (at --unstick-temperature, seeded by --seed) until it does.
    #[arg(long, value_name = "N")]
    unstick_after: Option<u32>,
    /// Acting option: an agent that has rested on its goal for N steps with an agent
    /// beside it that stands on no goal it sees steps aside once (a move sampled at
    /// --unstick-temperature into a free cell, seeded by --seed).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    yield_after: Option<u32>,
    /// Acting option: an agent off its goal whose most likely move has led into a cell
    /// where it sees an agent for N steps in a row backs off with probability 1/2 a
    /// step (a move sampled at --unstick-temperature into a free cell, seeded by --seed).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    back_off_after: Option<u32>,
    /// Acting option: an agent off its goal that has not come closer to it for N steps
    /// reads its heuristic planes (and --target replan its return-to-go) from its
    /// cheapest way to its goal when each agent it sees costs --detour-penalty moves more.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    detour_after: Option<u32>,
    /// The moves more that an agent in the way costs a detouring agent.
    #[arg(long, value_name = "P", default_value_t = DEFAULT_DETOUR_PENALTY)]
    detour_penalty: u32,
    /// With --detour-after: an agent seen on a cell with at most two free neighbours (a
    /// corridor, a dead end: it cannot step aside) costs M times --detour-penalty.
    #[arg(long, value_name = "M", value_parser = clap::value_parser!(u32).range(1..), requires = "detour_after")]
    detour_narrow: Option<u32>,
    /// With --detour-after: a detouring agent remembers the cells where it saw an agent
    /// stand still for K steps, and goes round them out of sight too, until it sees
    /// such a cell empty or comes closer to its goal.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..), requires = "detour_after")]
    detour_memory: Option<u32>,
    /// Softmax temperature of --unstick-after, --yield-after and --back-off-after.
    #[arg(long, default_value_t = 1.0)]
    unstick_temperature: f32,
    /// What the agents' chosen actions pass through before they are played: `none`
    /// (the paper's decentralised agents) or `pibt` (CS-PIBT over each agent's ranking
    /// of its actions, see --shield-ranking; agents decide by priority, the longest off
    /// their goals first, and one that wants a neighbour's cell makes the neighbour
    /// move first: neighbours communicate; no move is cancelled), with `+swap`
    /// (LaCAM3's swap operation in corridors) and/or `+away` (a pushed agent steps out
    /// of its pusher's way first), e.g. `pibt+swap+away`.
    #[arg(long, default_value = "none")]
    shield: String,
    /// With --shield: where an agent's ranking of its actions comes from: `policy` (its
    /// choice, then its logits), `distance` (the distance each action leaves it from
    /// its goal, ties at random, seeded by --seed: the shield without the DT, an
    /// ablation) or `blend:W` (each action's logit less W times the steps it adds to
    /// the distance from its goal).
    #[arg(long, default_value = "policy")]
    shield_ranking: String,
    /// Seed of --sample, --unstick-after, --yield-after and --back-off-after (episode i
    /// uses seed + i).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Episodes of one agent count played together as one batch.
    #[arg(long, default_value_t = 8)]
    wave: usize,
    /// At most this many instances of the suite (in order; 0: all).
    #[arg(long, default_value_t = 0)]
    limit: usize,
    /// The folder holding POGEMA's benchmark instances, `random/` and `mazes/`, as
    /// shared/tools/pogema_export.py writes them (for `pogema-random`, `pogema-mazes`).
    #[arg(long, env = "DTZOO_POGEMA", hide_env_values = true)]
    pub(crate) pogema: Option<PathBuf>,
    /// Who takes over from the DT for a few steps: none, openai (any OpenAI-compatible
    /// server; key in OPENAI_API_KEY), or oracle (LaCAM's plan of the current state).
    #[arg(long, default_value = "none")]
    llm: String,
    /// The model the server runs.
    #[arg(long, default_value = "gpt-4o")]
    llm_model: String,
    /// An OpenAI-compatible server (vLLM, llama.cpp, Ollama: http://127.0.0.1:8000/v1).
    #[arg(long, env = "OPENAI_BASE_URL", hide_env_values = true, default_value = crate::llm::client::OPENAI)]
    llm_base_url: String,
    /// Static episodes: the step at which the LLM takes over if any agent is off its
    /// goal [default: half the episode's budget].
    #[arg(long)]
    llm_after: Option<u32>,
    /// Steps the LLM acts for (from --llm-after, or from each goal change).
    #[arg(long, default_value_t = 5)]
    llm_steps: u32,
    /// Requests in flight at once.
    #[arg(long, default_value_t = 8)]
    llm_concurrency: usize,
    /// Seconds before a request times out.
    #[arg(long, default_value_t = 60.0)]
    llm_timeout: f64,
    /// Retries of a request after 429, 5xx, a time-out or a connection error.
    #[arg(long, default_value_t = 5)]
    llm_retries: u32,
    /// The first back-off in seconds (doubled at each retry; Retry-After wins).
    #[arg(long, default_value_t = 0.5)]
    llm_backoff: f64,
    /// Prompts estimated above this many tokens are not sent (the DT acts instead).
    #[arg(long, default_value_t = 120_000)]
    llm_max_prompt_tokens: usize,
    /// US dollars per million prompt and completion tokens (GPT-4o's by default).
    #[arg(long, num_args = 2, value_names = ["IN", "OUT"], default_values_t = [2.5, 10.0])]
    llm_price: Vec<f64>,
    /// The prompt templates and mined examples.
    #[arg(long, default_value = "prompts")]
    prompts: PathBuf,
    /// flex, tch, tch-cuda or cuda (those compiled in).
    #[arg(long, default_value = "flex")]
    backend: String,
    /// The repository's zoo folder.
    #[arg(long, env = "DTZOO_ZOO", hide_env_values = true, default_value = "zoo")]
    pub(crate) zoo: PathBuf,
}

impl ActingArgs {
    fn acting(&self) -> Result<Acting, Failure> {
        let target = match self.target.as_str() {
            "auto" => Target::ShortestPath,
            "replan" => Target::Replan,
            v => Target::Fixed(
                v.parse()
                    .map_err(|_| input(anyhow!("--target `{v}`: a number, `auto` or `replan`")))?,
            ),
        };
        if !self.target_offset.is_finite() {
            return Err(input(anyhow!("--target-offset must be a number")));
        }
        if self.target_offset != 0.0 && matches!(target, Target::Fixed(_)) {
            return Err(input(anyhow!(
                "--target-offset raises `auto` or `replan` targets, not a fixed --target"
            )));
        }
        let window: Window = self.window.parse().map_err(|e: String| input(anyhow!(e)))?;
        let clock: Clock = self.clock.parse().map_err(|e: String| input(anyhow!(e)))?;
        let shield: Shield = self.shield.parse().map_err(|e: String| input(anyhow!(e)))?;
        let shield_ranking: Ranked = self
            .shield_ranking
            .parse()
            .map_err(|e: String| input(anyhow!(e)))?;
        if shield == Shield::None && shield_ranking != Ranked::Policy {
            return Err(input(anyhow!("--shield-ranking ranks for a --shield")));
        }
        if self.sample && (self.temperature.is_nan() || self.temperature <= 0.0) {
            return Err(input(anyhow!("--temperature must be above 0")));
        }
        Ok(Acting {
            target,
            target_offset: self.target_offset,
            window,
            clock,
            choice: Choice {
                mask_walls: self.mask_walls,
                temperature: self.sample.then_some(self.temperature),
                unstick_after: self.unstick_after,
                yield_after: self.yield_after,
                back_off_after: self.back_off_after,
                detour: self.detour_after.map(|after| DetourRule {
                    after,
                    penalty: self.detour_penalty,
                    narrow: self.detour_narrow,
                    memory: self.detour_memory,
                }),
                unstick_temperature: self.unstick_temperature.max(1e-3),
            },
            shield,
            shield_ranking,
            seed: self.seed,
            wave: self.wave.max(1),
            takeover: Takeover {
                after: self.llm_after,
                steps: self.llm_steps,
            },
        })
    }

    /// Whether an acting option samples stuck agents at --unstick-temperature (seeded).
    fn samples_when_stuck(&self) -> bool {
        self.unstick_after.is_some() || self.yield_after.is_some() || self.back_off_after.is_some()
    }

    /// Whether the run draws from --seed.
    fn is_seeded(&self) -> bool {
        self.sample || self.samples_when_stuck() || self.shield_ranking == "distance"
    }

    /// What the run store keeps as the run's options (runs with equal options compare).
    pub(crate) fn options(&self) -> serde_json::Value {
        let mut options = json!({
            "target": self.target, "window": self.window, "mask_walls": self.mask_walls,
            "sample": self.sample, "temperature": if self.sample { Some(self.temperature) } else { None },
            "seed": if self.is_seeded() { Some(self.seed) } else { None }, "limit": self.limit,
            "unstick_after": self.unstick_after,
            "unstick_temperature": if self.samples_when_stuck() { Some(self.unstick_temperature) } else { None },
            "llm": self.llm,
            "llm_model": if self.llm == "openai" { Some(&self.llm_model) } else { None },
            "llm_price": if self.llm == "openai" { Some(&self.llm_price) } else { None },
            "llm_after": if self.llm == "none" { None } else { self.llm_after },
            "llm_steps": if self.llm == "none" { None } else { Some(self.llm_steps) },
        });
        // Only where they differ from the paper's, so that earlier runs compare equal;
        // in their canonical spelling (values that do not parse are refused before).
        let clock = canonical::<Clock>(&self.clock);
        if clock != "episode" {
            options["clock"] = json!(clock);
        }
        if self.target_offset != 0.0 {
            options["target_offset"] = json!(self.target_offset);
        }
        let shield = canonical::<Shield>(&self.shield);
        if shield != "none" {
            options["shield"] = json!(shield);
        }
        let ranking = canonical::<Ranked>(&self.shield_ranking);
        if ranking != "policy" {
            options["shield_ranking"] = json!(ranking);
        }
        if let Some(n) = self.yield_after {
            options["yield_after"] = json!(n);
        }
        if let Some(n) = self.back_off_after {
            options["back_off_after"] = json!(n);
        }
        if let Some(n) = self.detour_after {
            options["detour_after"] = json!(n);
            options["detour_penalty"] = json!(self.detour_penalty);
            if let Some(m) = self.detour_narrow {
                options["detour_narrow"] = json!(m);
            }
            if let Some(k) = self.detour_memory {
                options["detour_memory"] = json!(k);
            }
        }
        options
    }

    /// The steerer `--llm` names (none for `none`).
    fn steerer(&self, data_dir: &Path) -> Result<Option<Box<dyn Steer>>, Failure> {
        match self.llm.as_str() {
            "none" => Ok(None),
            "oracle" => {
                let expert = crate::experts::Registry::load(Path::new("plugins"))
                    .map_err(input)?
                    .get("lacam-first")
                    .map_err(input)?;
                Ok(Some(Box::new(OracleSteer::new(expert, 1.0))))
            }
            "openai" => {
                let config = ClientConfig {
                    base_url: self.llm_base_url.clone(),
                    model: self.llm_model.clone(),
                    key: std::env::var("OPENAI_API_KEY")
                        .ok()
                        .filter(|k| !k.is_empty())
                        .map(crate::llm::ApiKey::new),
                    timeout: Duration::from_secs_f64(self.llm_timeout.max(0.1)),
                    retries: self.llm_retries,
                    backoff: Duration::from_secs_f64(self.llm_backoff.max(0.0)),
                    concurrency: self.llm_concurrency.max(1),
                    temperature: 0.0,
                    max_prompt_tokens: self.llm_max_prompt_tokens,
                };
                let client = ChatClient::new(config).map_err(input)?;
                let prompts = Prompts::load(&self.prompts).map_err(input)?;
                let cache = ResponseCache::open(&data_dir.join("llm-cache.db")).map_err(input)?;
                let steer =
                    LlmSteer::new(client, prompts, cache).map_err(|e| Failure::Work(e.into()))?;
                Ok(Some(Box::new(steer)))
            }
            other => Err(input(anyhow!("--llm `{other}`: none, openai or oracle"))),
        }
    }
}

/// `value` as its type prints it, or as given where it does not parse.
fn canonical<T: std::str::FromStr + std::fmt::Display>(value: &str) -> String {
    value
        .parse::<T>()
        .map_or_else(|_| value.to_string(), |v| v.to_string())
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A model of the zoo (`dtzoo zoo list`), or a checkpoint folder (RUN/best, ...).
    #[arg(long, required_unless_present = "resume")]
    model: Option<String>,
    /// A folder of instance files (*.json), or a built-in: random-N, maze-N (N×N maps,
    /// 4 to 32 agents), dynamic (the paper's goal changes), pogema-random, pogema-mazes
    /// (with --pogema).
    #[arg(long, required_unless_present = "resume")]
    suite: Option<String>,
    /// Continue an interrupted run: its model, suite and options, the missing episodes.
    #[arg(long, conflicts_with_all = ["model", "suite"])]
    resume: Option<i64>,
    #[command(flatten)]
    acting: ActingArgs,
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
    pub options: serde_json::Value,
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
    let price = |k: usize, d: f64| {
        info.options["llm_price"]
            .get(k)
            .and_then(|v| v.as_f64())
            .unwrap_or(d)
    };
    let cost = if info.options["llm"] == "openai" {
        (llm.llm_prompt_tokens as f64 * price(0, 2.5)
            + llm.llm_completion_tokens as f64 * price(1, 10.0))
            / 1e6
    } else {
        0.0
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
        options: info.options.clone(),
        seconds: info.seconds,
        llm_tokens: llm.tokens(),
        llm,
        llm_cost_usd: cost,
    })
}

/// Evaluates `model` on `suite_name` (or resumes run `resume`), storing every episode;
/// returns the run's id.
pub(crate) fn evaluate_model(
    model_name: &str,
    suite_name: &str,
    resume: Option<i64>,
    args: &ActingArgs,
    data_dir: &Path,
    quiet: bool,
) -> Result<i64, Failure> {
    let acting = args.acting()?;
    let path = Path::new(model_name);
    let checkpoint_dir = if path.join(checkpoint::CARD_FILE).is_file() {
        path.to_path_buf()
    } else {
        let registry = Registry::open(&args.zoo, data_dir).map_err(input)?;
        registry.get(model_name).map_err(input)?.path.clone()
    };
    let backend: Backend = args
        .backend
        .parse()
        .map_err(|e: String| input(anyhow!(e)))?;
    let device = backend.device().map_err(|e| input(anyhow!(e)))?;
    let (model, card) = checkpoint::load(&checkpoint_dir, None, &device).map_err(input)?;
    let mut suite = suite::resolve(suite_name, args.pogema.as_deref()).map_err(input)?;
    if args.limit > 0 {
        suite.instances.truncate(args.limit);
    }
    let steer = args.steerer(data_dir)?;
    let mut store = run_store(data_dir)?;
    let (run, todo) = match resume {
        Some(id) => {
            let done = store.done_episodes(id).map_err(input)?;
            let todo: Vec<usize> = (0..suite.instances.len())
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
                    suite: suite_name,
                    pogema: suite.pogema.as_deref(),
                    options: &args.options(),
                    episodes: suite.instances.len(),
                })
                .map_err(input)?;
            (id, (0..suite.instances.len()).collect())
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
    bar.set_prefix(format!("run {run}: {model_name} on {suite_name}"));
    let started = std::time::Instant::now();
    let config = card.variant.model.clone();
    let instances = suite.instances.clone();
    let store_lock = Mutex::new(&mut store);
    let on_wave = |episodes: &[crate::eval::Episode]| -> Result<(), String> {
        let mut s = store_lock
            .lock()
            .map_err(|_| "run store lock".to_string())?;
        s.put(run, &instances, episodes)
            .map_err(|e| e.to_string())?;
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
        &acting,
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
        "run {}: {} on {} ({} episodes, {:.1} s)\n",
        r.run, r.model, r.suite, r.episodes, r.seconds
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
        t += &report::dynamic_table(&r.dynamic, false);
    }
    t
}

pub fn run(args: EvalArgs, data_dir: &Path) -> Result<Output, Failure> {
    let (model, suite, acting) = match args.resume {
        Some(id) => {
            let info = run_store(data_dir)?.run(id).map_err(input)?;
            let mut acting = args.acting.clone();
            let o = &info.options;
            let text =
                |k: &str, d: &str| o.get(k).and_then(|v| v.as_str()).unwrap_or(d).to_string();
            acting.target = text("target", "auto");
            acting.target_offset = o
                .get("target_offset")
                .and_then(|v| v.as_f64())
                .unwrap_or(0.0) as f32;
            acting.window = text("window", "chunked");
            acting.clock = text("clock", "episode");
            acting.shield = text("shield", "none");
            acting.shield_ranking = text("shield_ranking", "policy");
            acting.mask_walls = o
                .get("mask_walls")
                .and_then(|v| v.as_bool())
                .unwrap_or(false);
            acting.sample = o.get("sample").and_then(|v| v.as_bool()).unwrap_or(false);
            acting.temperature =
                o.get("temperature").and_then(|v| v.as_f64()).unwrap_or(1.0) as f32;
            acting.seed = o.get("seed").and_then(|v| v.as_u64()).unwrap_or(0);
            let steps = |k: &str| o.get(k).and_then(|v| v.as_u64()).map(|v| v as u32);
            acting.unstick_after = steps("unstick_after");
            acting.yield_after = steps("yield_after");
            acting.back_off_after = steps("back_off_after");
            acting.detour_after = steps("detour_after");
            acting.detour_penalty = steps("detour_penalty").unwrap_or(DEFAULT_DETOUR_PENALTY);
            acting.detour_narrow = steps("detour_narrow");
            acting.detour_memory = steps("detour_memory");
            acting.unstick_temperature = o
                .get("unstick_temperature")
                .and_then(|v| v.as_f64())
                .unwrap_or(1.0) as f32;
            acting.limit = o.get("limit").and_then(|v| v.as_u64()).unwrap_or(0) as usize;
            (info.model, info.suite, acting)
        }
        None => (
            args.model.clone().unwrap_or_default(),
            args.suite.clone().unwrap_or_default(),
            args.acting.clone(),
        ),
    };
    let id = evaluate_model(&model, &suite, args.resume, &acting, data_dir, args.json)?;
    let store = run_store(data_dir)?;
    let info = store.run(id).map_err(input)?;
    let report = report_of(&store, &info)?;
    output(args.json, &report, || report_text(&report))
}
