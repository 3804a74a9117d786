//! `dtzoo map ...`

use super::{Failure, Output, input, output};
use anyhow::anyhow;
use clap::{Args, Subcommand, ValueEnum};
use dtzoo_mapf::format::{json, movingai};
use dtzoo_mapf::generate::{self, GenSpec, MapKind};
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum MapCommand {
    /// Generate an instance: a random or maze map with starts and goals placed on it.
    ///
    /// Writes instance JSON (`--out X.json`) or a MovingAI map and scenario
    /// (`--out X.map` writes X.map and X.scen). The same arguments give the same
    /// instance on every platform.
    Gen(GenArgs),
    /// Check an instance file and, if given, a solution for it (dtzoo-mapf's validator).
    ///
    /// Exit 0 when valid, 1 when the solution breaks a rule, 2 when a file is unreadable
    /// or the instance itself is invalid.
    Validate(ValidateArgs),
}

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Instance JSON.
    #[arg(long)]
    instance: PathBuf,
    /// Solution JSON: {"paths": [[[r,c], ...] per agent], "soc": int, "makespan": int, ...}.
    #[arg(long)]
    solution: Option<PathBuf>,
    /// Print one JSON document: valid, problem, soc, makespan.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Kind {
    /// Each cell an obstacle with probability --density (POGEMA's random maps).
    Random,
    /// Corridors between one-cell walls, with loops (POGEMA's Mazes); --density is the wall share.
    Maze,
}

#[derive(Debug, Args)]
pub struct GenArgs {
    #[arg(long, value_enum, default_value = "random")]
    kind: Kind,
    /// Width and height of a square map.
    #[arg(long, required_unless_present_all = ["width", "height"])]
    size: Option<u16>,
    /// Width (columns), with --height, for a map that is not square.
    #[arg(long, requires = "height", conflicts_with = "size")]
    width: Option<u16>,
    /// Height (rows), with --width.
    #[arg(long, requires = "width", conflicts_with = "size")]
    height: Option<u16>,
    /// Share of obstacle cells, 0 to 1 [default: 0.2 for random, 0.3 for maze, the
    /// averages of POGEMA's Random and Mazes benchmark maps].
    #[arg(long)]
    density: Option<f64>,
    /// Number of agents (distinct starts, distinct goals, each goal reachable).
    #[arg(long)]
    agents: usize,
    /// Random seed: the same seed gives the same instance on every platform.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The episode's step budget written into the instance.
    #[arg(long, default_value_t = 128)]
    max_steps: u32,
    /// The instance's name (default: the file's stem).
    #[arg(long)]
    name: Option<String>,
    /// Output file: .json (instance JSON) or .map (MovingAI .map + .scen).
    #[arg(long)]
    out: PathBuf,
    /// Print one JSON document describing what was written.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: MapCommand) -> Result<Output, Failure> {
    match cmd {
        MapCommand::Gen(args) => gen_map(args),
        MapCommand::Validate(args) => validate(args),
    }
}

fn validate(a: ValidateArgs) -> Result<Output, Failure> {
    let instance = json::read_instance(&a.instance).map_err(input)?;
    let Some(path) = &a.solution else {
        let report =
            json!({"valid": true, "instance": instance.name(), "agents": instance.agents()});
        return output(a.json, &report, || {
            format!("ok: {} ({} agents)", instance.name(), instance.agents())
        });
    };
    let solution = json::read_solution(path).map_err(input)?;
    match dtzoo_mapf::validate(&instance, &solution) {
        Ok(costs) => {
            let report = json!({"valid": true, "soc": costs.soc, "makespan": costs.makespan});
            output(a.json, &report, || {
                format!("ok soc={} makespan={}", costs.soc, costs.makespan)
            })
        }
        Err(problem) => {
            let error = anyhow!("{}: invalid: {problem}", path.display());
            if a.json {
                let report = json!({"valid": false, "problem": problem.to_string()});
                Err(Failure::Reported(Output::Json(report), error))
            } else {
                Err(Failure::Work(error))
            }
        }
    }
}

/// What `map gen` is asked for, checked: the generator's spec and the extension
/// (`json` or `map`) that says what to write.
fn gen_spec(a: &GenArgs) -> Result<(GenSpec, &str), Failure> {
    let (width, height) = match (a.size, a.width, a.height) {
        (Some(s), _, _) => (s, s),
        (None, Some(w), Some(h)) => (w, h),
        _ => return Err(input(anyhow!("give --size, or --width and --height"))),
    };
    if width == 0 || height == 0 {
        return Err(input(anyhow!(
            "the map must have at least one row and one column"
        )));
    }
    let density = a.density.unwrap_or(match a.kind {
        Kind::Random => 0.2,
        Kind::Maze => 0.3,
    });
    if !(0.0..=1.0).contains(&density) {
        return Err(input(anyhow!("--density {density} is not in 0..1")));
    }
    if a.agents == 0 {
        return Err(input(anyhow!("--agents must be at least 1")));
    }
    let ext = a.out.extension().and_then(|e| e.to_str()).unwrap_or("");
    if !matches!(ext, "json" | "map") {
        return Err(input(anyhow!(
            "{}: write .json (instance) or .map (MovingAI map + scenario)",
            a.out.display()
        )));
    }
    let spec = GenSpec {
        kind: match a.kind {
            Kind::Random => MapKind::Random,
            Kind::Maze => MapKind::Maze,
        },
        width,
        height,
        density,
        agents: a.agents,
        seed: a.seed,
        max_steps: a.max_steps,
    };
    Ok((spec, ext))
}

fn gen_map(a: GenArgs) -> Result<Output, Failure> {
    let (spec, ext) = gen_spec(&a)?;
    let stem = a
        .out
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("instance")
        .to_string();
    let name = a.name.clone().unwrap_or(stem);
    let instance = generate::instance(&spec, name).map_err(input)?;
    let written = if ext == "json" {
        json::write_instance(&a.out, &instance).map_err(input)?;
        vec![a.out.clone()]
    } else {
        movingai::write_map_and_scen(&a.out, &instance).map_err(input)?;
        vec![a.out.clone(), a.out.with_extension("scen")]
    };
    let grid = instance.grid();
    let report = json!({
        "name": instance.name(),
        "files": written,
        "width": grid.width(),
        "height": grid.height(),
        "agents": instance.agents(),
        "obstacles": grid.obstacle_count(),
        "density": grid.density(),
        "seed": a.seed,
    });
    output(a.json, &report, || {
        format!(
            "wrote {} ({}x{}, {} agents, {:.1} % obstacles)",
            written
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(" and "),
            grid.width(),
            grid.height(),
            instance.agents(),
            100.0 * grid.density()
        )
    })
}
