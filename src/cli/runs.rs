//! `dtzoo runs` (the run store's runs) and `dtzoo render` (an episode as an animated SVG).

use super::eval::run_store;
use super::{Failure, Output, input, output};
use crate::eval::render;
use anyhow::anyhow;
use clap::Args;
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct RunsArgs {
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

pub fn list(args: RunsArgs, data_dir: &Path) -> Result<Output, Failure> {
    let store = run_store(data_dir)?;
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
                    r.options.to_string(),
                ]
            })
            .collect();
        crate::eval::report::table(
            &[
                "run", "model", "suite", "episodes", "status", "seconds", "options",
            ],
            &body,
            false,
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
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

pub fn render(args: RenderArgs, data_dir: &Path) -> Result<Output, Failure> {
    let store = run_store(data_dir)?;
    let (instance, actions) = store.replay(args.run, args.episode).map_err(input)?;
    let trace = render::trace(&instance, &actions).map_err(|e| Failure::Work(anyhow!(e)))?;
    let title = format!(
        "run {} episode {}: {}",
        args.run,
        args.episode,
        instance.name()
    );
    std::fs::write(&args.out, render::svg(&instance, &trace, &title))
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
