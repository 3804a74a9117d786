//! `dtzoo zoo list|show|remove`

use super::env::BenchInstance;
use super::{Failure, Output, failure, input, output};
use crate::acting::{Acting, Overrides};
use crate::api;
use crate::train::curves::{self, Curve};
use crate::zoo::Registry;
use anyhow::anyhow;
use clap::{Args, Subcommand};
use serde_json::json;
use std::path::{Path, PathBuf};

/// Where the shipped models and the variants are read from.
#[derive(Debug, Clone, Args)]
pub struct ZooFolder {
    /// A zoo folder (registry.toml, model folders, variants/) to read in place of the
    /// zoo that ships inside dtzoo; models trained here (DATA/zoo) are added either way.
    #[arg(
        long,
        global = true,
        env = "DTZOO_ZOO",
        hide_env_values = true,
        value_name = "DIR"
    )]
    zoo: Option<PathBuf>,
}

impl ZooFolder {
    /// The folder given, or the shipped zoo (unpacked into the cache folder).
    pub(crate) fn dir(&self, data_dir: &Path) -> Result<PathBuf, Failure> {
        let workspace = self.workspace(data_dir);
        workspace
            .zoo_dir()
            .map_err(|e| failure(workspace.unpack_failure(e), data_dir))
    }

    /// The library's workspace: `data_dir`, with this zoo folder if one is given.
    pub(crate) fn workspace(&self, data_dir: &Path) -> crate::api::Workspace {
        crate::api::Workspace {
            zoo: self.zoo.clone(),
            ..crate::api::Workspace::new(data_dir)
        }
    }

    /// The folder as given (`None`: the shipped zoo), for a child command's argv.
    pub(crate) fn given(&self) -> Option<&Path> {
        self.zoo.as_deref()
    }
}

#[derive(Debug, Args)]
pub struct ZooArgs {
    #[command(flatten)]
    zoo: ZooFolder,
    #[command(subcommand)]
    command: ZooCommand,
}

#[derive(Debug, Subcommand)]
pub enum ZooCommand {
    /// The models: shipped ones and those trained here.
    List {
        /// Print one JSON document.
        #[arg(long)]
        json: bool,
    },
    /// One model: variant, checkpoint, store, training figures, evaluations.
    Show {
        name: String,
        /// Print one JSON document.
        #[arg(long)]
        json: bool,
        /// Draw the model's training curves (loss, validation loss, accuracy against
        /// steps and minutes) into FILE (.svg, or .png): from its run's log.jsonl.
        #[arg(long, value_name = "FILE")]
        plot: Option<PathBuf>,
        /// With --plot: more models' curves on the same figure (repeat the flag).
        #[arg(long, value_name = "MODEL", requires = "plot")]
        with: Vec<String>,
    },
    /// Forget a trained model and delete its run folder (shipped models stay).
    Remove { name: String },
    /// Time a model's agents on one large generated episode: decisions per second,
    /// where a step's time goes, memory (one core).
    Bench(Box<BenchArgs>),
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// A model of the zoo, or a checkpoint folder.
    name: String,
    /// A preset of the model's card [default: the card's recommended preset].
    #[arg(long, value_name = "PRESET")]
    acting: Option<String>,
    #[command(flatten)]
    flags: Overrides<Acting>,
    #[command(flatten)]
    instance: BenchInstance,
    /// Steps played (the episode's budget).
    #[arg(long, default_value_t = 16)]
    steps: usize,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

pub fn run(args: ZooArgs, data_dir: &Path) -> Result<Output, Failure> {
    if let ZooCommand::Bench(a) = args.command {
        return bench(&args.zoo, &a, data_dir);
    }
    let mut registry = Registry::open(&args.zoo.dir(data_dir)?, data_dir).map_err(input)?;
    match args.command {
        ZooCommand::List { json } => list(&registry, json),
        ZooCommand::Show {
            name,
            json,
            plot,
            with,
        } => show(&registry, &name, json, plot.as_deref(), &with),
        ZooCommand::Remove { name } => remove(&mut registry, &name),
        ZooCommand::Bench(_) => unreachable!("benched above"),
    }
}

/// `zoo bench`: the model's agents on one generated episode, timed.
fn bench(zoo: &ZooFolder, a: &BenchArgs, data_dir: &Path) -> Result<Output, Failure> {
    if a.steps == 0 {
        return Err(input(anyhow!("--steps must be at least 1")));
    }
    let spec = a.instance.spec()?;
    let over = |base: &Acting| a.flags.over(base).map_err(|e| e.to_string());
    let workspace = zoo.workspace(data_dir);
    let r = api::bench_acting(
        &workspace,
        &a.name,
        a.acting.as_deref(),
        over,
        &spec,
        a.steps,
    )
    .map_err(|e| failure(e, data_dir))?;
    output(a.json, &r, || bench_text(&r))
}

fn bench_text(r: &api::ActingBench) -> String {
    let t = &r.times;
    let ms = |s: f64| s * 1e3;
    let split = |s: &crate::eval::bench::StepTimes| {
        format!(
            "model {:.1} ms, observations and levers {:.1} ms, simulator {:.1} ms",
            ms(s.model_s),
            ms(s.observe_and_levers_s),
            ms(s.simulator_s)
        )
    };
    let memory = r.peak_rss_mb.map_or(String::new(), |mb| {
        format!(
            "\n  peak memory {mb:.0} MB ({:.1} KB an agent)",
            mb * 1e3 / t.agents as f64
        )
    });
    format!(
        "{} ({}), {} agents on {}x{}, {} steps, one core:\n  {:.0} decisions/s after the first step\n  a step: {}\n  the first step: {}\n  set-up: map and placement {:.3} s, agents {:.3} s; on their goals at the end: {:.1} %{memory}",
        r.model,
        r.preset,
        t.agents,
        r.size,
        r.size,
        t.steps,
        t.decisions_per_s,
        split(&t.per_step),
        split(&t.first_step),
        r.instance_s,
        t.setup_s,
        100.0 * t.on_goal
    )
}

/// `zoo list`: every model, shipped and trained here.
fn list(registry: &Registry, json: bool) -> Result<Output, Failure> {
    let entries = registry.entries();
    let rows: Vec<_> = entries
        .iter()
        .map(|e| {
            json!({
                "name": e.name, "variant": e.variant, "shipped": e.shipped, "params": e.params,
                "path": e.path, "steps": e.training.as_ref().map(|t| t.steps),
                "best_val_loss": e.training.as_ref().and_then(|t| t.best_val_loss),
            })
        })
        .collect();
    output(json, &rows, || {
        if entries.is_empty() {
            return "the zoo is empty: `dtzoo train --variant tiny` adds a model".into();
        }
        let steps = |e: &crate::zoo::Entry| {
            e.training
                .as_ref()
                .map_or("-".into(), |t| t.steps.to_string())
        };
        // Columns as wide as their longest cell, so long variant names stay aligned.
        let wide = |head: &str, cell: &dyn Fn(&crate::zoo::Entry) -> String| {
            entries
                .iter()
                .map(|e| cell(e).len())
                .fold(head.len(), usize::max)
        };
        let (n, v) = (
            wide("name", &|e| e.name.clone()),
            wide("variant", &|e| e.variant.clone()),
        );
        let mut t = format!(
            "{:<n$}  {:<v$}  {:>9}  {:>7}  {:>6}  {}\n",
            "name", "variant", "params", "shipped", "steps", "checkpoint"
        );
        for e in &entries {
            t += &format!(
                "{:<n$}  {:<v$}  {:>9}  {:>7}  {:>6}  {}\n",
                e.name,
                e.variant,
                e.params,
                if e.shipped { "yes" } else { "no" },
                steps(e),
                e.path.display()
            );
        }
        t
    })
}

/// `zoo show`: one model's card, presets and figures; with `plot`, the training curves
/// of it and `with` drawn into one figure.
fn show(
    registry: &Registry,
    name: &str,
    json: bool,
    plot: Option<&Path>,
    with: &[String],
) -> Result<Output, Failure> {
    if let Some(path) = plot {
        plot_curves(registry, name, with, path)?;
    }
    let mut e = registry.get(name).map_err(input)?.clone();
    e.acting = e.presets();
    output(json, &e, || {
        let mut t = format!(
            "{} (variant {}, {} parameters{})\n  checkpoint {}\n",
            e.name,
            e.variant,
            e.params,
            if e.shipped { ", shipped" } else { "" },
            e.path.display(),
        );
        let fingerprint = &e.store_fingerprint;
        match (&e.data, &e.store) {
            (Some(d), _) => {
                t += &format!(
                    "  data: recipe {}, expert {} (store fingerprint {fingerprint})\n",
                    d.recipe, d.expert
                );
            }
            (None, Some(store)) => t += &format!("  store {store} ({fingerprint})\n"),
            (None, None) => t += &format!("  store fingerprint {fingerprint}\n"),
        }
        if let Some(commands) = e.reproduce() {
            t += &format!("  to make it again: {commands}\n");
        }
        let figures = e
            .training
            .as_ref()
            .and_then(|t| toml::Table::try_from(t).ok());
        for (k, v) in figures.iter().flatten() {
            t += &format!("  {k} = {v}\n");
        }
        t += &format!(
            "acting presets (`dtzoo eval --model {} --acting NAME`; * is played without --acting):\n",
            e.name
        );
        for (name, p) in &e.acting {
            let mark = if name == e.default_preset() { '*' } else { ' ' };
            t += &format!("{mark} {name}: {}\n", p.about);
            let flags = p.flags();
            if !flags.is_empty() {
                t += &format!("    {}\n", flags.join(" "));
            }
            t += &figures_table(&p.eval);
        }
        t
    })
}

/// The training curves of `name` and `with` into one figure at `path`.
fn plot_curves(
    registry: &Registry,
    name: &str,
    with: &[String],
    path: &Path,
) -> Result<(), Failure> {
    let curves = std::iter::once(name)
        .chain(with.iter().map(String::as_str))
        .map(|m| {
            let e = registry.get(m).map_err(input)?;
            Curve::read(m, &e.path).map_err(|p| input(anyhow::anyhow!("model {m}: {p}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let labels: Vec<&str> = curves.iter().map(|c| c.label.as_str()).collect();
    let title = format!("training curves: {}", labels.join(", "));
    curves::write(path, &title, &curves).map_err(|e| Failure::Work(anyhow::anyhow!(e)))
}

/// `zoo remove`: forgets a trained model and deletes its run folder.
fn remove(registry: &mut Registry, name: &str) -> Result<Output, Failure> {
    let e = registry.remove(name).map_err(input)?;
    // The checkpoint is RUN/final: remove the whole run folder when it is one.
    let run = e
        .path
        .parent()
        .filter(|p| p.join("checkpoint").exists() || p.join("log.jsonl").exists());
    if let Some(run) = run {
        std::fs::remove_dir_all(run)
            .map_err(|err| Failure::Work(anyhow::anyhow!("{}: {err}", run.display())))?;
    }
    Ok(Output::Text(format!("removed `{}`", e.name)))
}

/// A preset's figures, one line per suite and agent count.
fn figures_table(eval: &std::collections::BTreeMap<String, crate::acting::Figures>) -> String {
    if eval.is_empty() {
        return String::new();
    }
    let mut t = format!(
        "    {:<22} {:>8} {:>6} {:>6} {:>8}\n",
        "suite", "episodes", "CSR", "ISR", "SoC"
    );
    let mut rows: Vec<_> = eval.iter().collect();
    // pogema-random-a8 before pogema-random-a16.
    rows.sort_by_key(|(k, _)| {
        let (suite, n) = k.rsplit_once("-a").unwrap_or((k.as_str(), ""));
        (suite.to_string(), n.parse::<u32>().unwrap_or(0))
    });
    for (k, f) in rows {
        t += &format!(
            "    {:<22} {:>8} {:>6.3} {:>6} {:>8.1}\n",
            k,
            f.episodes,
            f.csr,
            f.isr.map_or("-".into(), |v| format!("{v:.3}")),
            f.soc
        );
    }
    t
}
