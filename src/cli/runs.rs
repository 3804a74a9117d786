//! `dtzoo runs` (the run store's runs) and `dtzoo render` (an episode as an animated SVG).

use super::eval::run_store;
use super::merge::MergeArgs;
use super::{Failure, Output, input, output};
use crate::acting::RunOptions;
use crate::acting::value::positive;
use crate::eval::{render, steps};
use crate::runs::RunStore;
use anyhow::anyhow;
use clap::{Args, Subcommand};
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct RunsArgs {
    #[command(subcommand)]
    command: Option<RunsCommand>,
    /// Instead of the list: where this run's agent-steps went (resting, closer, away,
    /// waited, cancelled moves), by agent count, failed and solved episodes apart.
    #[arg(long, value_name = "RUN")]
    steps: Option<i64>,
    /// With --steps: a Markdown table.
    #[arg(long, requires = "steps")]
    markdown: bool,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Subcommand)]
pub enum RunsCommand {
    /// Join the parts of a sharded evaluation (`eval --shard K/N` on each task of a job
    /// array, perhaps each in its own data folder) into one run of this data folder.
    Merge(MergeArgs),
}

pub fn run(args: RunsArgs, data_dir: &Path) -> Result<Output, Failure> {
    if let Some(RunsCommand::Merge(merge)) = args.command {
        return super::merge::run(merge, data_dir);
    }
    let store = run_store(data_dir)?;
    if let Some(run) = args.steps {
        return step_uses(&store, run, args.markdown, args.json);
    }
    let runs = store.runs().map_err(input)?;
    output(args.json, &runs, || {
        if runs.is_empty() {
            return "no runs yet: `dtzoo eval --model small --suite random-20` makes one".into();
        }
        let body: Vec<Vec<String>> = runs
            .iter()
            .map(|r| {
                vec![
                    r.id.to_string(),
                    r.model.clone(),
                    r.suite.clone(),
                    r.episodes.to_string(),
                    r.status.clone(),
                    format!("{:.1}", r.seconds),
                    // The preset and the flags that changed it, as `compare` labels runs.
                    RunOptions::from_json(&r.options).map_or_else(|e| e.to_string(), |o| o.label()),
                ]
            })
            .collect();
        // Text columns left, numbers right.
        crate::eval::report::table_aligned(
            &[
                "run", "model", "suite", "episodes", "status", "seconds", "acting",
            ],
            &body,
            false,
            |i| matches!(i, 1 | 2 | 4 | 6),
        )
    })
}

/// `dtzoo runs --steps RUN`: every episode of the run replayed from its action log.
fn step_uses(store: &RunStore, run: i64, markdown: bool, json: bool) -> Result<Output, Failure> {
    let info = store.run(run).map_err(input)?;
    let mut rows = Vec::new();
    for e in store.episodes(run).map_err(input)? {
        let (instance, actions) = store.replay(run, e.episode).map_err(input)?;
        let tally = steps::tally_episode(&instance, &actions)
            .map_err(|why| Failure::Work(anyhow!("run {run} episode {}: {why}", e.episode)))?;
        steps::add_to_rows(&mut rows, e.agents, e.metrics.csr >= 1.0, &tally);
    }
    let value = json!({ "run": run, "model": info.model, "suite": info.suite, "rows": rows });
    output(json, &value, || {
        format!(
            "run {run}: {} on {} (per cent of agent-steps)\n{}",
            info.model,
            info.suite,
            steps::table(&rows, markdown)
        )
    })
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The run (`dtzoo runs`).
    #[arg(long)]
    run: i64,
    /// The episode's index in its suite (`dtzoo eval --json` lists them).
    #[arg(long)]
    episode: usize,
    /// The SVG file to write.
    #[arg(long)]
    out: PathBuf,
    /// Seconds each step shows for (the animation's speed).
    #[arg(long, default_value_t = render::STEP_SECONDS as f32, value_parser = positive)]
    step_seconds: f32,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

pub fn render(args: RenderArgs, data_dir: &Path) -> Result<Output, Failure> {
    let store = run_store(data_dir)?;
    let (instance, actions) = store.replay(args.run, args.episode).map_err(input)?;
    let trace = render::trace(&instance, &actions).map_err(|e| Failure::Work(anyhow!(e)))?;
    let steered = store.steered(args.run, args.episode).map_err(input)?;
    let title = format!(
        "run {} episode {}: {}",
        args.run,
        args.episode,
        instance.name()
    );
    let look = render::Look {
        title: &title,
        step_seconds: f64::from(args.step_seconds),
        steered: &steered,
    };
    std::fs::write(&args.out, render::svg(&instance, &trace, &look))
        .map_err(|e| Failure::Work(anyhow!("{}: {e}", args.out.display())))?;
    let value = json!({
        "run": args.run, "episode": args.episode, "instance": instance.name(),
        "steps": trace.positions.len() - 1, "out": args.out,
    });
    output(args.json, &value, || {
        format!(
            "{}: {} steps of {} ({} agents)",
            args.out.display(),
            trace.positions.len() - 1,
            instance.name(),
            instance.agents()
        )
    })
}
