//! `dtzoo eval`: a zoo model's agents on a folder of instances.

use super::{Failure, Output, input, output};
use crate::eval::{DtPolicy, EpisodeReport, Target, rollout};
use crate::train::{Backend, checkpoint};
use crate::zoo::Registry;
use anyhow::anyhow;
use clap::Args;
use dtzoo_mapf::format::json::read_instance;
use indicatif::ProgressBar;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A model of the zoo (`dtzoo zoo list`), or a checkpoint folder (RUN/best, ...).
    #[arg(long)]
    model: String,
    /// A folder of instance files (*.json), e.g. from shared/tools/pogema_export.py.
    #[arg(long)]
    suite: PathBuf,
    /// Each agent's starting return-to-go: a number, `auto` (what its own shortest path
    /// would earn: 20 - 0.3 (d - 1)), or `replan` (that, from where it stands, every step).
    #[arg(long, default_value = "auto")]
    target: String,
    /// At most this many instances (in name order; 0: all).
    #[arg(long, default_value_t = 0)]
    limit: usize,
    /// Acting option: never choose a move into an obstacle the agent sees (the paper's
    /// agents may).
    #[arg(long)]
    mask_walls: bool,
    /// flex, tch, tch-cuda or cuda (those compiled in).
    #[arg(long, default_value = "flex")]
    backend: String,
    /// The repository's zoo folder.
    #[arg(long, env = "DTZOO_ZOO", hide_env_values = true, default_value = "zoo")]
    zoo: PathBuf,
    /// Print one JSON document: by agent count and per episode.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Serialize)]
struct Row {
    agents: usize,
    episodes: usize,
    #[serde(rename = "CSR")]
    csr: f64,
    #[serde(rename = "ISR")]
    isr: f64,
    #[serde(rename = "SoC")]
    soc: f64,
    makespan: f64,
    collisions: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    model: String,
    suite: PathBuf,
    target: String,
    rows: Vec<Row>,
    episodes: Vec<EpisodeReport>,
    seconds: f64,
}

fn instances(dir: &Path, limit: usize) -> Result<Vec<PathBuf>, Failure> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| input(anyhow!("{}: {e}", dir.display())))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    if limit > 0 {
        files.truncate(limit);
    }
    if files.is_empty() {
        return Err(input(anyhow!(
            "{}: no instance files (*.json)",
            dir.display()
        )));
    }
    Ok(files)
}

pub fn run(args: EvalArgs, data_dir: &Path) -> Result<Output, Failure> {
    let path = Path::new(&args.model);
    let checkpoint_dir = if path.join(checkpoint::CARD_FILE).is_file() {
        path.to_path_buf()
    } else {
        let registry = Registry::open(&args.zoo, data_dir).map_err(input)?;
        registry.get(&args.model).map_err(input)?.path.clone()
    };
    let backend: Backend = args
        .backend
        .parse()
        .map_err(|e: String| input(anyhow!(e)))?;
    let device = backend.device().map_err(|e| input(anyhow!(e)))?;
    let (model, card) = checkpoint::load(&checkpoint_dir, None, &device).map_err(input)?;
    let files = instances(&args.suite, args.limit)?;
    let config = card.variant.model.clone();
    let target = match args.target.as_str() {
        "auto" => Target::ShortestPath,
        "replan" => Target::Replan,
        v => Target::Fixed(
            v.parse()
                .map_err(|_| input(anyhow!("--target `{v}`: a number or `auto`")))?,
        ),
    };
    let mut policy = DtPolicy::new(model, device, &config, card.variant.reward, 0.0)
        .with_mask_walls(args.mask_walls);
    let started = std::time::Instant::now();
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::new(files.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    let mut episodes = Vec::with_capacity(files.len());
    for f in &files {
        let inst = read_instance(f).map_err(input)?;
        episodes.push(
            rollout(&inst, &mut policy, target, config.obs_size)
                .map_err(|e| Failure::Work(anyhow!("{}: {e}", f.display())))?,
        );
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mut groups: BTreeMap<usize, Vec<&EpisodeReport>> = BTreeMap::new();
    for e in &episodes {
        groups.entry(e.agents).or_default().push(e);
    }
    let rows: Vec<Row> = groups
        .iter()
        .map(|(&agents, es)| {
            let m = |f: &dyn Fn(&EpisodeReport) -> f64| {
                es.iter().map(|e| f(e)).sum::<f64>() / es.len() as f64
            };
            Row {
                agents,
                episodes: es.len(),
                csr: m(&|e| e.metrics.csr),
                isr: m(&|e| e.metrics.isr),
                soc: m(&|e| e.metrics.soc as f64),
                makespan: m(&|e| e.metrics.makespan as f64),
                collisions: m(&|e| e.metrics.collisions as f64),
            }
        })
        .collect();
    let report = Report {
        model: args.model.clone(),
        suite: args.suite.clone(),
        target: args.target.clone(),
        rows,
        episodes,
        seconds: started.elapsed().as_secs_f64(),
    };
    output(args.json, &report, || {
        let mut t = format!(
            "{} on {} ({:.1} s)\n{:>6} {:>8} {:>6} {:>6} {:>8} {:>8} {:>10}\n",
            report.model,
            report.suite.display(),
            report.seconds,
            "agents",
            "episodes",
            "CSR",
            "ISR",
            "SoC",
            "makespan",
            "collisions"
        );
        for r in &report.rows {
            t += &format!(
                "{:>6} {:>8} {:>6.3} {:>6.3} {:>8.1} {:>8.1} {:>10.1}\n",
                r.agents, r.episodes, r.csr, r.isr, r.soc, r.makespan, r.collisions
            );
        }
        t
    })
}
