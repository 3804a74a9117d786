//! `dtzoo env ...`

use super::{Failure, Output, input, output};
use crate::env::bench::{self, BenchSpec};
use crate::env::{OnTarget, replay};
use anyhow::anyhow;
use clap::{Args, Subcommand};
use dtzoo_mapf::format::json;
use serde_json::json;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Debug, Subcommand)]
pub enum EnvCommand {
    /// Play a joint-action file on an instance under POGEMA's soft collision rules.
    ///
    /// Prints every position (one entry per step, the starts included), POGEMA's
    /// metrics and every cancelled move. The episode ends when all agents stand on
    /// their goals, at max_steps, or when the actions run out.
    Replay(ReplayArgs),
    /// Time the simulator on one core (step only, and step plus observations).
    Bench(BenchArgs),
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Instance JSON.
    #[arg(long)]
    instance: PathBuf,
    /// Actions JSON: {"actions": [[a_agent0, a_agent1, ...], ...]}.
    #[arg(long)]
    actions: PathBuf,
    /// What an agent does on its goal: nothing (stays) or finish (leaves the grid).
    #[arg(long, default_value = "nothing")]
    on_target: OnTarget,
    /// Print one JSON document: positions, metrics, collisions.
    #[arg(long)]
    json: bool,
}

/// The generated episode a bench plays: what `env bench` and `zoo bench` share.
#[derive(Debug, Args)]
pub struct BenchInstance {
    /// Number of agents.
    #[arg(long, default_value_t = 64)]
    agents: usize,
    /// Side of the square random map.
    #[arg(long, default_value_t = 20)]
    size: u16,
    /// Share of obstacle cells.
    #[arg(long, default_value_t = 0.2)]
    density: f64,
    /// Seed of the map and the placement (and of `env bench`'s recorded actions).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Each goal within this Manhattan distance of its start, as MAPF-GPT-DDG places
    /// its million agents [default: anywhere in the map's largest component].
    #[arg(long, value_name = "D")]
    goals_within: Option<u16>,
}

impl BenchInstance {
    /// The bench's spec (its timing fields at their defaults), checked.
    pub(crate) fn spec(&self) -> Result<BenchSpec, Failure> {
        if !(0.0..1.0).contains(&self.density) {
            return Err(input(anyhow!("--density {} is not in 0..1", self.density)));
        }
        if self.agents == 0 || self.size == 0 {
            return Err(input(anyhow!("--agents and --size must be at least 1")));
        }
        Ok(BenchSpec {
            agents: self.agents,
            size: self.size,
            density: self.density,
            seed: self.seed,
            goals_within: self.goals_within,
            ..BenchSpec::default()
        })
    }
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    instance: BenchInstance,
    /// Joint actions per timed pass.
    #[arg(long, default_value_t = 10_000)]
    steps: usize,
    /// Observation window side.
    #[arg(long, default_value_t = crate::env::DEFAULT_SIZE)]
    obs_size: usize,
    /// Least time spent timing each loop, in seconds.
    #[arg(long, default_value_t = 0.5)]
    min_time: f64,
    /// Print one JSON document with the rates.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: EnvCommand) -> Result<Output, Failure> {
    match cmd {
        EnvCommand::Replay(a) => replay_cmd(a),
        EnvCommand::Bench(a) => bench_cmd(a),
    }
}

fn replay_cmd(a: ReplayArgs) -> Result<Output, Failure> {
    let instance = json::read_instance(&a.instance).map_err(input)?;
    let actions = json::read_actions(&a.actions, instance.agents()).map_err(input)?;
    let r = replay::replay(&instance, &actions, a.on_target);
    if r.unused_actions > 0 {
        eprintln!(
            "note: the episode ended after {} steps; {} actions were not played",
            r.positions.len() - 1,
            r.unused_actions
        );
    }
    let positions: Vec<serde_json::Value> = r
        .positions
        .iter()
        .map(|p| json::positions_value(p))
        .collect();
    let report = json!({
        "instance": instance.name(),
        "on_target": a.on_target.to_string(),
        "steps": r.positions.len() - 1,
        "positions": positions,
        "metrics": r.metrics,
        "collisions": r.collisions,
        "blocked": r.blocked,
        "unused_actions": r.unused_actions,
        "stopped_early": r.stopped_early,
    });
    if a.json {
        return Ok(Output::CompactJson(report));
    }
    let m = r.metrics;
    let ended = if r.stopped_early {
        " (stopped: the actions ran out)"
    } else {
        ""
    };
    Ok(Output::Text(format!(
        "{}: {} steps{ended}, CSR {}, ISR {:.3}, SoC {}, makespan {}, {} collisions, {} moves into walls",
        instance.name(),
        m.ep_length,
        m.csr,
        m.isr,
        m.soc,
        m.makespan,
        m.collisions,
        r.blocked
    )))
}

fn bench_cmd(a: BenchArgs) -> Result<Output, Failure> {
    if a.steps == 0 {
        return Err(input(anyhow!("--steps must be at least 1")));
    }
    let spec = BenchSpec {
        steps: a.steps,
        obs_size: a.obs_size,
        min_time: Duration::from_secs_f64(a.min_time.max(0.0)),
        ..a.instance.spec()?
    };
    let r = bench::run(&spec).map_err(input)?;
    output(a.json, &r, || {
        let memory = r
            .peak_rss_mb
            .map_or(String::new(), |mb| format!(", peak memory {mb:.0} MB"));
        format!(
            "{} agents on {}x{} ({:.0} % obstacles), one core:\n  step only:          {:>12.0} agent-steps/s ({:.0} ns per joint step)\n  step + observation: {:>12.0} agent-steps/s ({:.0} ns per joint step, F = {})\n  set-up: map and placement {:.3} s, simulator {:.3} s{memory}",
            r.agents,
            r.size,
            r.size,
            100.0 * r.obstacle_share,
            r.agent_steps_per_s,
            r.ns_per_step,
            r.agent_steps_per_s_with_obs,
            r.ns_per_step_with_obs,
            r.obs_size,
            r.instance_s,
            r.setup_s
        )
    })
}
