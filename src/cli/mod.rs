//! The command line: clap definitions and the code behind each command. `main.rs` only
//! parses, calls [`run`], prints what comes back and exits with its code.

mod compare;
mod env;
mod eval;
mod expert;
mod map;
mod merge;
mod mine;
mod quickstart;
mod runs;
mod store;
mod suite;
mod train;
mod zoo;

use crate::api::{ApiError, Stopped};
use clap::{Parser, Subcommand};
use std::fmt;
use std::path::Path;

/// dtzoo: learned multi-agent path finding, from expert plans to Decision Transformers.
#[derive(Debug, Parser)]
#[command(name = "dtzoo", version, about, propagate_version = true)]
pub struct Cli {
    /// Where stores, checkpoints and runs go.
    #[arg(
        long,
        global = true,
        env = "DTZOO_DATA",
        hide_env_values = true,
        default_value = "data"
    )]
    pub data_dir: std::path::PathBuf,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Generate maps and instances; check instances and plans.
    #[command(subcommand)]
    Map(map::MapCommand),
    /// The grid-world simulator: replay actions, time it.
    #[command(subcommand)]
    Env(env::EnvCommand),
    /// MAPF solvers that make expert data: list them, solve with them, benchmark them.
    #[command(subcommand)]
    Expert(expert::ExpertCommand),
    /// Solve a recipe's instances with an expert into a trajectory store (resumable).
    Collect(store::CollectArgs),
    /// Trajectory stores: statistics, merging parts.
    #[command(subcommand)]
    Store(store::StoreCommand),
    /// Train a Decision Transformer variant on a store and register it in the zoo.
    Train(train::TrainArgs),
    /// The zoo of trained models: list, show, remove.
    Zoo(zoo::ZooArgs),
    /// A zoo model's agents on a suite: every episode into the run store, CSR, ISR, SoC,
    /// makespan, CR by agent count.
    Eval(eval::EvalArgs),
    /// Suites as files: `dtzoo suite export pogema-random --out DIR`.
    #[command(subcommand)]
    Suite(suite::SuiteCommand),
    /// Runs side by side (with POGEMA's published baselines and plots); --variants A,B
    /// evaluates what is missing.
    Compare(compare::CompareArgs),
    /// The evaluation runs in the run store.
    Runs(runs::RunsArgs),
    /// An episode of a run as an animated SVG.
    Render(runs::RenderArgs),
    /// A run's failures into the prompt's worked examples (prompts/examples).
    Mine(mine::MineArgs),
    /// The whole pipeline in seconds: collect tiny, train tiny, evaluate it and the
    /// shipped model, compare.
    Quickstart(quickstart::QuickstartArgs),
}

/// What a command prints on stdout.
#[derive(Debug)]
pub enum Output {
    /// Exactly one JSON document (`--json`), indented.
    Json(serde_json::Value),
    /// One JSON document on one line: for data-heavy reports (every position of a replay).
    CompactJson(serde_json::Value),
    /// Text for people.
    Text(String),
}

impl fmt::Display for Output {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Output::Json(v) => write!(
                f,
                "{}",
                serde_json::to_string_pretty(v).map_err(|_| fmt::Error)?
            ),
            Output::CompactJson(v) => write!(f, "{v}"),
            Output::Text(t) => f.write_str(t.trim_end()),
        }
    }
}

/// Why a command did not succeed, and its exit code.
#[derive(Debug)]
pub enum Failure {
    /// Bad usage or bad input (exit 2); the message names the file and the problem.
    Input(anyhow::Error),
    /// The work failed (exit 1), e.g. no solution within the time limit.
    Work(anyhow::Error),
    /// The work failed (exit 1) and its report still goes to stdout (`--json`).
    Reported(Output, anyhow::Error),
    /// Stopped by Ctrl-C (exit 130) after the write in flight; `resume` is the command
    /// that goes on from there.
    Interrupted { resume: String },
}

impl Failure {
    pub fn exit_code(&self) -> i32 {
        match self {
            Failure::Input(_) => 2,
            Failure::Work(_) | Failure::Reported(..) => 1,
            Failure::Interrupted { .. } => i32::from(crate::interrupt::EXIT_CODE),
        }
    }

    /// What goes to stderr.
    pub fn message(&self) -> String {
        match self {
            Failure::Input(e) | Failure::Work(e) | Failure::Reported(_, e) => {
                format!("error: {e:#}")
            }
            Failure::Interrupted { resume } => {
                format!("interrupted: what was done is saved; resume with\n  {resume}")
            }
        }
    }

    /// What still goes to stdout.
    pub fn output(&self) -> Option<&Output> {
        match self {
            Failure::Reported(out, _) => Some(out),
            _ => None,
        }
    }
}

impl Failure {
    /// A Ctrl-C inside a command made of others (`compare`, `quickstart`): the same
    /// command again goes on, each part resuming where it stopped.
    pub(crate) fn resumed_by_rerun(self) -> Failure {
        match self {
            Failure::Interrupted { .. } => Failure::Interrupted {
                resume: crate::interrupt::command_line(|_| {}),
            },
            other => other,
        }
    }
}

/// Bad input: `.map_err(input)?`.
pub(crate) fn input(e: impl Into<anyhow::Error>) -> Failure {
    Failure::Input(e.into())
}

/// A library failure as the command line reports it; an interrupted run names the
/// command that resumes it.
pub(crate) fn failure(e: ApiError, data_dir: &Path) -> Failure {
    match e {
        ApiError::Request(e) => Failure::Input(anyhow::anyhow!(e)),
        ApiError::Work(e) => Failure::Work(anyhow::anyhow!(e)),
        ApiError::Interrupted {
            what: Stopped::Run(run),
        } => {
            let data = if data_dir == Path::new("data") {
                String::new()
            } else {
                format!(
                    " --data-dir {}",
                    crate::interrupt::quote(&data_dir.display().to_string())
                )
            };
            Failure::Interrupted {
                resume: format!("dtzoo{data} eval --resume {run}"),
            }
        }
        // The same command line again, resuming.
        // A collection resumes as the same command, less a --force that would start
        // the store again.
        ApiError::Interrupted {
            what: Stopped::Collection { .. },
        } => Failure::Interrupted {
            resume: crate::interrupt::command_line(|args| args.retain(|a| a != "--force")),
        },
        ApiError::Interrupted {
            what: Stopped::Training { .. },
        } => Failure::Interrupted {
            resume: crate::interrupt::command_line(|args| {
                args.retain(|a| a != "--force");
                if !args.iter().any(|a| a == "--resume") {
                    args.push("--resume".into());
                }
            }),
        },
    }
}

pub fn run(cli: Cli) -> Result<Output, Failure> {
    // The commands that stop cleanly on Ctrl-C catch it; the others end at once.
    if matches!(
        cli.command,
        Command::Collect(_)
            | Command::Train(_)
            | Command::Eval(_)
            | Command::Compare(_)
            | Command::Quickstart(_)
    ) {
        crate::interrupt::install();
    }
    match cli.command {
        Command::Map(cmd) => map::run(cmd),
        Command::Env(cmd) => env::run(cmd),
        Command::Expert(cmd) => expert::run(cmd),
        Command::Collect(args) => store::collect(args, &cli.data_dir),
        Command::Store(cmd) => store::run(cmd),
        Command::Train(args) => train::run(args, &cli.data_dir),
        Command::Zoo(args) => zoo::run(args, &cli.data_dir),
        Command::Eval(args) => eval::run(args, &cli.data_dir),
        Command::Compare(args) => compare::run(args, &cli.data_dir),
        Command::Suite(cmd) => suite::run(cmd),
        Command::Runs(args) => runs::run(args, &cli.data_dir),
        Command::Render(args) => runs::render(args, &cli.data_dir),
        Command::Mine(args) => mine::run(args, &cli.data_dir),
        Command::Quickstart(args) => quickstart::run(args, &cli.data_dir),
    }
}

/// JSON when asked, else text.
pub(crate) fn output(
    json: bool,
    value: impl serde::Serialize,
    text: impl FnOnce() -> String,
) -> Result<Output, Failure> {
    if json {
        Ok(Output::Json(
            serde_json::to_value(value).map_err(|e| Failure::Work(e.into()))?,
        ))
    } else {
        Ok(Output::Text(text()))
    }
}
