//! `dtzoo collect` and `dtzoo store ...`

use super::{Failure, Output, failure, input, output};
use crate::api::{self, CollectRequest, RelabelRequest, Workspace};
use crate::shard::Shard;
use crate::store::{self, StoreError};
use anyhow::anyhow;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct CollectArgs {
    /// A recipe file, or a shipped recipe by name or path (paper, datasets/small.toml;
    /// found from any folder).
    #[arg(
        long,
        required_unless_present = "from_run",
        conflicts_with = "from_run"
    )]
    recipe: Option<PathBuf>,
    /// Relabel instead (DAgger): the states the DT reached in this evaluation run
    /// (`dtzoo runs`), failed episodes first, solved again by the expert, into
    /// --db [default: DATA_DIR/stores/relabel.db].
    #[arg(long, value_name = "RUN")]
    from_run: Option<i64>,
    /// With --from-run: a state every N steps [default: the run's model's context K].
    #[arg(long, requires = "from_run", value_name = "N")]
    every: Option<u32>,
    /// With --from-run: at most N states.
    #[arg(long, requires = "from_run", value_name = "N")]
    limit: Option<usize>,
    /// With --from-run: also the states of episodes that succeeded.
    #[arg(long, requires = "from_run")]
    successes: bool,
    /// NAME, NAME:key=value,... or cmd:/path/to/solver; with --from-run also `own`:
    /// the run's own successful episodes, as its agents played them (self-imitation).
    #[arg(long)]
    expert: String,
    /// Store file [default: DATA_DIR/stores/RECIPE.db].
    #[arg(long)]
    db: Option<PathBuf>,
    /// Instances solved at once [default: the cores this process may use].
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Seconds per instance [default: the recipe's time_limit, else 1]; with a work
    /// limit, the safety net.
    #[arg(long)]
    time_limit: Option<f64>,
    /// Budget checks per instance [default: the recipe's work_limit]: a store that is
    /// the same on any machine.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    work_limit: Option<u64>,
    /// K/N: collect only the K-th of N disjoint parts (join them with `store merge`).
    #[arg(long)]
    shard: Option<Shard>,
    /// Start the store again if it holds another recipe or expert.
    #[arg(long)]
    force: bool,
    /// Folder of external-expert manifests (*.toml).
    #[arg(
        long,
        env = "DTZOO_PLUGINS",
        hide_env_values = true,
        default_value = "plugins"
    )]
    plugins: PathBuf,
    /// Print one JSON document: counts, rate and what was skipped.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Subcommand)]
pub enum StoreCommand {
    /// Counts of a store: instances, solved, failed, trajectories, chunks, steps, ...
    Stats(StatsArgs),
    /// Join stores of one recipe (e.g. the parts of a --shard job array).
    Merge(MergeArgs),
    /// Check a store: SQLite's integrity, then every trajectory against its instance,
    /// its digest and a replay through the simulator (exit 1 naming what is wrong).
    Check(CheckArgs),
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    #[arg(long)]
    db: PathBuf,
    /// Print one JSON document: counts, fingerprint and the problems found.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct StatsArgs {
    #[arg(long)]
    db: PathBuf,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The merged store.
    #[arg(long)]
    out: PathBuf,
    /// The parts.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Replace `--out` if it exists.
    #[arg(long)]
    force: bool,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

/// Errors in what the user gave (bad or foreign files) are exit 2, failures of SQLite
/// while writing exit 1.
fn store_failure(e: StoreError) -> Failure {
    match e {
        StoreError::Bad { .. } | StoreError::Disk(_) => Failure::Input(e.into()),
        StoreError::Sqlite { .. } => Failure::Work(e.into()),
        // The same command, less a --force that would start the store again, resumes.
        StoreError::Interrupted { .. } => Failure::Interrupted {
            resume: crate::interrupt::command_line(|args| args.retain(|a| a != "--force")),
        },
    }
}

pub fn collect(a: CollectArgs, data_dir: &Path) -> Result<Output, Failure> {
    let workspace = Workspace {
        plugins: a.plugins.clone(),
        ..Workspace::new(data_dir)
    };
    if let Some(run) = a.from_run {
        return relabel(a, run, &workspace);
    }
    let Some(recipe) = a.recipe.clone() else {
        return Err(input(anyhow!("give --recipe FILE or --from-run RUN")));
    };
    let request = CollectRequest {
        recipe,
        expert: a.expert.clone(),
        db: a.db.clone(),
        jobs: a.jobs,
        time_limit: a.time_limit,
        work_limit: a.work_limit,
        shard: a.shard,
        force: a.force,
        progress: !a.json,
    };
    let r = api::collect(&workspace, &request).map_err(|e| failure(e, data_dir))?;
    for note in &r.skipped {
        eprintln!("note: skipped {note}");
    }
    if r.stopped_by_time > 0 {
        eprintln!(
            "note: the time limit ended {} searches: their plans depend on this machine's speed \
             (a work_limit in the recipe gives the same store on any machine)",
            r.stopped_by_time
        );
    }
    output(a.json, &r, || {
        format!(
            "{}: {} instances ({} already stored), {} solved, {} failed, {} trajectories in {:.1} s ({:.2} instances/s)\nstore: {}",
            r.recipe,
            r.instances,
            r.resumed,
            r.solved,
            r.failed,
            r.trajectories,
            r.seconds,
            r.instances_per_s,
            r.db.display()
        )
    })
}

/// `collect --from-run`: the run's states, solved again, into a relabelled store.
fn relabel(a: CollectArgs, run: i64, workspace: &Workspace) -> Result<Output, Failure> {
    if a.shard.is_some() || a.force {
        return Err(input(anyhow!(
            "--shard and --force are for recipes; relabelled states append to --db"
        )));
    }
    let request = RelabelRequest {
        run,
        expert: a.expert.clone(),
        db: a.db.clone(),
        every: a.every,
        limit: a.limit,
        successes: a.successes,
        jobs: a.jobs,
        time_limit: a.time_limit,
        work_limit: a.work_limit,
        progress: !a.json,
    };
    let done = api::relabel(workspace, &request).map_err(|e| failure(e, &workspace.data))?;
    if let Some(note) = &done.note {
        eprintln!("note: {note}");
    }
    let (r, every) = (done.report, done.every);
    output(a.json, &r, || {
        format!(
            "run {} ({} episodes, {} failed): {} states every {} steps ({} already stored), {} solved, {} unsolved, {} trajectories in {:.1} s\nstore: {}",
            r.run,
            r.episodes,
            r.failed_episodes,
            r.states,
            every,
            r.resumed,
            r.solved,
            r.failed,
            r.trajectories,
            r.seconds,
            r.db.display()
        )
    })
}

pub fn run(cmd: StoreCommand) -> Result<Output, Failure> {
    match cmd {
        StoreCommand::Stats(a) => {
            let s = store::stats(&a.db).map_err(store_failure)?;
            output(a.json, &s, || {
                let mut t = format!(
                    "{}: recipe {}, expert {}\n  instances {} (solved {}, failed {})\n  trajectories {}, agent-steps {}, chunks {} of {} steps\n  observations {}x{}, {:.1} MB\n  fingerprint {}",
                    s.db.display(),
                    s.recipe,
                    s.experts.join(", "),
                    s.instances,
                    s.solved,
                    s.failed,
                    s.trajectories,
                    s.steps,
                    s.chunks,
                    s.context,
                    s.obs_size,
                    s.obs_size,
                    s.bytes as f64 / 1e6,
                    s.fingerprint
                );
                for (why, n) in &s.failures {
                    t += &format!("\n  failed {n}: {why}");
                }
                if s.stopped_by_time > 0 {
                    t += &format!(
                        "\n  stopped by the time limit {}: plans that depend on the machine's speed",
                        s.stopped_by_time
                    );
                }
                t
            })
        }
        StoreCommand::Check(a) => {
            let r = store::check(&a.db).map_err(store_failure)?;
            let out = output(a.json, &r, || {
                format!(
                    "{}: {} instances, {} trajectories, {} replayed; fingerprint {}",
                    r.db.display(),
                    r.instances,
                    r.trajectories,
                    r.replayed,
                    r.fingerprint.as_deref().unwrap_or("none")
                )
            })?;
            if r.ok() {
                return Ok(out);
            }
            let mut why = format!("{}: {} problems", r.db.display(), r.problem_count);
            for p in &r.problems {
                why += &format!("\n  {p}");
            }
            if r.problem_count > r.problems.len() {
                why += &format!("\n  ... and {} more", r.problem_count - r.problems.len());
            }
            Err(Failure::Reported(out, anyhow!(why)))
        }
        StoreCommand::Merge(a) => {
            let r = store::merge(&a.out, &a.inputs, a.force).map_err(store_failure)?;
            output(a.json, &r, || {
                format!(
                    "merged {} stores into {}: {} instances ({} duplicates left out)",
                    r.inputs,
                    r.out.display(),
                    r.instances,
                    r.duplicates
                )
            })
        }
    }
}
