//! `dtzoo quickstart`: the whole pipeline on the CI-sized defaults, in minutes. It runs
//! the same commands a user would: collect `datasets/tiny.toml` with LaCAM, train the
//! `tiny` variant, evaluate it and the shipped model (its card's presets: the paper's
//! agents, the recommended one, and shielded) on a built-in suite, compare.

use super::zoo::ZooFolder;
use super::{Cli, Failure, Output, input, run as run_command};
use anyhow::anyhow;
use clap::{Args, Parser};
use std::path::Path;

#[derive(Debug, Args)]
pub struct QuickstartArgs {
    /// The suite both models play.
    #[arg(long, default_value = "random-10")]
    suite: String,
    #[command(flatten)]
    zoo: ZooFolder,
    /// Print one JSON document (the comparison's).
    #[arg(long)]
    json: bool,
}

fn step(data_dir: &Path, args: &[&str]) -> Result<Output, Failure> {
    let mut argv = vec!["dtzoo", "--data-dir"];
    let dir = data_dir.to_string_lossy().to_string();
    argv.push(&dir);
    argv.extend_from_slice(args);
    eprintln!("==> dtzoo {}", args.join(" "));
    let cli = Cli::try_parse_from(&argv).map_err(|e| input(anyhow!("{e}")))?;
    run_command(cli).map_err(Failure::resumed_by_rerun)
}

fn run_id(out: &Output) -> Result<String, Failure> {
    match out {
        Output::Json(v) => v
            .get("run")
            .and_then(|r| r.as_i64())
            .map(|r| r.to_string())
            .ok_or_else(|| Failure::Work(anyhow!("eval reported no run"))),
        _ => Err(Failure::Work(anyhow!("eval reported no run"))),
    }
}

pub fn run(args: QuickstartArgs, data_dir: &Path) -> Result<Output, Failure> {
    let started = std::time::Instant::now();
    // The zoo folder only where one was given: the children read the shipped one too.
    let zoo: Vec<String> = match args.zoo.given() {
        Some(dir) => vec!["--zoo".into(), dir.to_string_lossy().into_owned()],
        None => Vec::new(),
    };
    let zoo: Vec<&str> = zoo.iter().map(String::as_str).collect();
    // The shipped recipe, from any folder (collect falls back to it).
    let recipe = "datasets/tiny.toml";
    let db = data_dir.join("stores").join("tiny.db");
    let db = db.to_string_lossy().to_string();
    let collected = step(
        data_dir,
        &[
            "collect", "--recipe", recipe, "--expert", "lacam", "--db", &db,
        ],
    )?;
    eprintln!("{collected}");
    let trained = step(
        data_dir,
        &[
            "train",
            "--variant",
            "tiny",
            "--db",
            &db,
            "--name",
            "quickstart-tiny",
            "--force",
        ]
        .into_iter()
        .chain(zoo.iter().copied())
        .collect::<Vec<_>>(),
    )?;
    eprintln!("{trained}");
    let mut runs = Vec::new();
    // The shipped model as the paper's agents act, with its card's recommended preset
    // (no --acting), and shielded: all three from its card.
    for (model, acting) in [
        ("quickstart-tiny", &[][..]),
        ("small", &["--acting", "paper"][..]),
        ("small", &[][..]),
        ("small", &["--acting", "shielded"][..]),
    ] {
        let mut eval = vec!["eval", "--model", model, "--suite", &args.suite, "--json"];
        eval.extend_from_slice(&zoo);
        eval.extend_from_slice(acting);
        runs.push(run_id(&step(data_dir, &eval)?)?);
    }
    let dir = data_dir.join("quickstart");
    std::fs::create_dir_all(&dir).map_err(|e| Failure::Work(anyhow!("{}: {e}", dir.display())))?;
    let plot = dir.join("compare.svg").to_string_lossy().into_owned();
    let mut compare = vec!["compare", "--plot", &plot];
    compare.extend(runs.iter().map(String::as_str));
    compare.extend_from_slice(&zoo);
    if args.json {
        compare.push("--json");
    }
    let out = step(data_dir, &compare)?;
    eprintln!(
        "quickstart done in {:.0} s: `dtzoo render --run {} --episode 0 --out episode.svg` draws an episode",
        started.elapsed().as_secs_f64(),
        runs[2]
    );
    Ok(out)
}
