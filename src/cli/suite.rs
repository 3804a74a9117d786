//! `dtzoo suite export`: any suite as files for other tools.

use super::{Failure, Output, input, output};
use crate::eval::suite::{self, SuiteSpec};
use anyhow::anyhow;
use clap::{Args, Subcommand, ValueEnum};
use dtzoo_mapf::format::{json, movingai};
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum SuiteCommand {
    /// Write a suite's instances into a folder: OUT/NAME.json (dtzoo's instance JSON,
    /// which a folder suite reads back), or OUT/NAME.map and OUT/NAME.scen.
    Export(ExportArgs),
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Format {
    /// One instance JSON file each: name, grid, starts, goals, max_steps, goal changes.
    Json,
    /// A MovingAI map and scenario each (goal changes and step budgets are left out).
    Movingai,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Any suite `eval --suite` takes (pogema-random, dynamic:4, random-16:a8, a folder).
    suite: SuiteSpec,
    /// The folder to write into (created).
    #[arg(long)]
    out: PathBuf,
    #[arg(long, value_enum, default_value = "json")]
    format: Format,
    /// Print one JSON document: the suite, the folder, the files written.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: SuiteCommand) -> Result<Output, Failure> {
    let SuiteCommand::Export(args) = cmd;
    let suite = suite::resolve(&args.suite).map_err(input)?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Failure::Work(anyhow!("{}: {e}", args.out.display())))?;
    for instance in &suite.instances {
        let written = match args.format {
            Format::Json => json::write_instance(
                &args.out.join(format!("{}.json", instance.name())),
                instance,
            ),
            Format::Movingai => movingai::write_map_and_scen(
                &args.out.join(format!("{}.map", instance.name())),
                instance,
            ),
        };
        written.map_err(|e| Failure::Work(e.into()))?;
    }
    let n = suite.instances.len();
    let value = json!({"suite": suite.name, "out": args.out, "instances": n});
    output(args.json, &value, || {
        format!(
            "wrote {n} instances of {} to {}",
            suite.name,
            args.out.display()
        )
    })
}
