//! `dtzoo expert ...`

use super::{Failure, Output, input, output};
use crate::experts::{Registry, solve_checked};
use anyhow::anyhow;
use clap::{Args, Subcommand};
use dtzoo_mapf::format::json;
use dtzoo_mapf::{Budget, Expert, Instance, SolveError};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Debug, Subcommand)]
pub enum ExpertCommand {
    /// List the experts: built-in solvers and the external commands of plugins/*.toml.
    List(ListArgs),
    /// Solve one instance; print the solution JSON (validated).
    ///
    /// Exit 1 when the expert finds no plan within the limits (or returns an invalid
    /// one), 2 for a bad instance or an unknown expert.
    Solve(SolveArgs),
    /// Solve every instance of a folder; report success, time and cost per agent count.
    Bench(BenchArgs),
}

#[derive(Debug, Args)]
pub struct PluginArgs {
    /// Folder of external-expert manifests (*.toml).
    #[arg(
        long,
        env = "DTZOO_PLUGINS",
        hide_env_values = true,
        default_value = "plugins"
    )]
    plugins: PathBuf,
}

#[derive(Debug, Args)]
pub struct ListArgs {
    #[command(flatten)]
    plugins: PluginArgs,
    /// Print one JSON document: a list of {name, description, guarantee, kind, options}.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct SolveArgs {
    /// NAME, NAME:key=value,... or cmd:/path/to/solver.
    #[arg(long)]
    expert: String,
    /// Instance JSON.
    #[arg(long)]
    instance: PathBuf,
    #[command(flatten)]
    budget: BudgetArgs,
    /// Also write the solution JSON to this file.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    plugins: PluginArgs,
    /// Print the solution JSON (paths, soc, makespan, runtime_ms; see the book).
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// NAME, NAME:key=value,... or cmd:/path/to/solver.
    #[arg(long)]
    expert: String,
    /// Folder of instance JSON files.
    #[arg(long)]
    instances: PathBuf,
    #[command(flatten)]
    budget: BudgetArgs,
    /// Instances solved at once (1 keeps the timings clean).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Only the first N instances (by file name).
    #[arg(long)]
    limit: Option<usize>,
    /// Write each solution to DIR/NAME.sol.json.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    plugins: PluginArgs,
    /// Print one JSON document: totals, per agent count, and the failures.
    #[arg(long)]
    json: bool,
}

/// One solve's limits.
#[derive(Debug, Args)]
pub struct BudgetArgs {
    /// Seconds per instance; anytime experts (lacam) use all of it to improve their
    /// plan unless a work limit ends it first.
    #[arg(long, default_value_t = 10.0)]
    time_limit: f64,
    /// Budget checks per instance: the same plan on any machine.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    work_limit: Option<u64>,
}

pub fn run(cmd: ExpertCommand) -> Result<Output, Failure> {
    match cmd {
        ExpertCommand::List(a) => list(a),
        ExpertCommand::Solve(a) => solve(a),
        ExpertCommand::Bench(a) => bench(a),
    }
}

fn registry(p: &PluginArgs) -> Result<Registry, Failure> {
    Registry::load(&p.plugins).map_err(input)
}

fn budget(a: &BudgetArgs) -> Result<Budget, Failure> {
    let secs = a.time_limit;
    if !(secs > 0.0 && secs.is_finite()) {
        return Err(input(anyhow!(
            "--time-limit {secs} must be a positive number of seconds"
        )));
    }
    Ok(Budget {
        work_limit: a.work_limit,
        ..Budget::seconds(secs)
    })
}

fn list(a: ListArgs) -> Result<Output, Failure> {
    let entries = registry(&a.plugins)?.entries();
    output(a.json, &entries, || {
        let mut text = String::new();
        for e in &entries {
            text += &format!(
                "{:<14} {:<10} {:<9} {}\n",
                e.name, e.guarantee, e.kind, e.description
            );
        }
        text
    })
}

fn solve(a: SolveArgs) -> Result<Output, Failure> {
    let registry = registry(&a.plugins)?;
    let expert = registry.get(&a.expert).map_err(input)?;
    let budget = budget(&a.budget)?;
    let instance = json::read_instance(&a.instance).map_err(input)?;
    let solution = solve_checked(expert.as_ref(), &instance, &budget)
        .map_err(|e| Failure::Work(anyhow!("{}: {e}", instance.name())))?;
    if let Some(out) = &a.out {
        json::write_solution(out, &solution).map_err(input)?;
    }
    if a.json {
        return Ok(Output::CompactJson(json::solution_value(&solution)));
    }
    Ok(Output::Text(format!(
        "{}: {} solved {} agents, soc {}, makespan {}, {:.1} ms",
        instance.name(),
        solution.expert,
        instance.agents(),
        solution.soc,
        solution.makespan,
        solution.runtime_ms
    )))
}

/// One instance's outcome in a bench.
struct Row {
    name: String,
    agents: usize,
    result: Result<(u64, u64, f64), SolveError>,
}

#[derive(Debug, Serialize)]
struct Group {
    /// The agent count of its instances; none for the total over every count.
    #[serde(skip_serializing_if = "Option::is_none")]
    agents: Option<usize>,
    instances: usize,
    solved: usize,
    success_rate: f64,
    /// Median runtime of the solved instances, in ms.
    median_ms: Option<f64>,
    mean_soc: Option<f64>,
    mean_makespan: Option<f64>,
}

fn instance_files(dir: &Path, limit: Option<usize>) -> Result<Vec<PathBuf>, Failure> {
    let entries = std::fs::read_dir(dir).map_err(|e| input(anyhow!("{}: {e}", dir.display())))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|e| e == "json")
                && !p.to_string_lossy().ends_with(".sol.json")
        })
        .collect();
    files.sort();
    files.truncate(limit.unwrap_or(usize::MAX));
    if files.is_empty() {
        return Err(input(anyhow!(
            "{}: no instance files (*.json)",
            dir.display()
        )));
    }
    Ok(files)
}

fn bench(a: BenchArgs) -> Result<Output, Failure> {
    let registry = registry(&a.plugins)?;
    let expert = registry.get(&a.expert).map_err(input)?;
    let budget = budget(&a.budget)?;
    let files = instance_files(&a.instances, a.limit)?;
    let instances: Vec<Instance> = files
        .iter()
        .map(|f| json::read_instance(f))
        .collect::<Result<_, _>>()
        .map_err(input)?;
    if let Some(out) = &a.out {
        std::fs::create_dir_all(out).map_err(|e| input(anyhow!("{}: {e}", out.display())))?;
    }
    let rows = solve_in_parallel(expert.as_ref(), &instances, &budget, &a);
    let report = bench_report(expert.as_ref(), &a, &rows);
    output(a.json, &report, || bench_text(&report, &a, rows.len()))
}

/// The bench's table: one line per agent count and one for all.
fn bench_text(report: &BenchReport, a: &BenchArgs, instances: usize) -> String {
    let mut t = format!(
        "{} on {} ({} instances, {} s each)\n",
        report.expert,
        a.instances.display(),
        instances,
        a.budget.time_limit
    );
    t += "agents  solved             median ms   mean SoC   mean makespan\n";
    for g in report
        .by_agents
        .iter()
        .chain(std::iter::once(&report.total))
    {
        t += &format!(
            "{:>6}  {:>4}/{:<4} {:>6.1}%  {:>9}  {:>9}  {:>13}\n",
            g.agents.map_or("all".to_string(), |n| n.to_string()),
            g.solved,
            g.instances,
            100.0 * g.success_rate,
            g.median_ms.map_or("-".into(), |v| format!("{v:.2}")),
            g.mean_soc.map_or("-".into(), |v| format!("{v:.1}")),
            g.mean_makespan.map_or("-".into(), |v| format!("{v:.1}")),
        );
    }
    t
}

/// Every instance solved by `a.jobs` threads (each plan validated, and written to
/// `a.out` if given), with a progress bar; rows in the order they finished.
fn solve_in_parallel(
    expert: &dyn Expert,
    instances: &[Instance],
    budget: &Budget,
    a: &BenchArgs,
) -> Vec<Row> {
    let bar = ProgressBar::new(instances.len() as u64).with_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} instances, {msg} [{elapsed} < {eta}]")
            .expect("a valid template"),
    );
    let next = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let rows = Mutex::new(Vec::with_capacity(instances.len()));
    std::thread::scope(|s| {
        for _ in 0..a.jobs.max(1) {
            s.spawn(|| {
                while let Some(inst) = instances.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let result = solve_checked(expert, inst, budget);
                    if let (Ok(sol), Some(out)) = (&result, &a.out) {
                        let _ = json::write_solution(
                            &out.join(format!("{}.sol.json", inst.name())),
                            sol,
                        );
                    }
                    if result.is_err() {
                        failed.fetch_add(1, Ordering::Relaxed);
                    }
                    let row = Row {
                        name: inst.name().to_string(),
                        agents: inst.agents(),
                        result: result.map(|s| (s.soc, s.makespan, s.runtime_ms)),
                    };
                    rows.lock()
                        .expect("no panics while holding the lock")
                        .push(row);
                    bar.set_message(format!("{} failed", failed.load(Ordering::Relaxed)));
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    rows.into_inner().expect("threads are done")
}

#[derive(Debug, Serialize)]
struct BenchFailure {
    instance: String,
    agents: usize,
    error: String,
}

#[derive(Debug, Serialize)]
struct BenchReport {
    expert: String,
    instances_dir: PathBuf,
    time_limit_s: f64,
    jobs: usize,
    /// Every instance together.
    total: Group,
    by_agents: Vec<Group>,
    failures: Vec<BenchFailure>,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[m]
    } else {
        (v[m - 1] + v[m]) / 2.0
    })
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn bench_report(expert: &dyn Expert, a: &BenchArgs, rows: &[Row]) -> BenchReport {
    let mut by_agents: BTreeMap<usize, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        by_agents.entry(r.agents).or_default().push(r);
    }
    let group = |agents: Option<usize>, rows: &[&Row]| {
        let solved: Vec<(u64, u64, f64)> = rows
            .iter()
            .filter_map(|r| r.result.as_ref().ok().copied())
            .collect();
        Group {
            agents,
            instances: rows.len(),
            solved: solved.len(),
            success_rate: solved.len() as f64 / rows.len().max(1) as f64,
            median_ms: median(solved.iter().map(|s| s.2).collect()),
            mean_soc: mean(&solved.iter().map(|s| s.0 as f64).collect::<Vec<_>>()),
            mean_makespan: mean(&solved.iter().map(|s| s.1 as f64).collect::<Vec<_>>()),
        }
    };
    let all: Vec<&Row> = rows.iter().collect();
    BenchReport {
        expert: expert.name().to_string(),
        instances_dir: a.instances.clone(),
        time_limit_s: a.budget.time_limit,
        jobs: a.jobs,
        total: group(None, &all),
        by_agents: by_agents
            .iter()
            .map(|(&n, rows)| group(Some(n), rows))
            .collect(),
        failures: rows
            .iter()
            .filter_map(|r| {
                r.result.as_ref().err().map(|e| BenchFailure {
                    instance: r.name.clone(),
                    agents: r.agents,
                    error: e.to_string(),
                })
            })
            .collect(),
    }
}
