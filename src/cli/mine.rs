//! `dtzoo mine`: a run's failures into the prompt's in-context examples.

use super::eval::run_store;
use super::{Failure, Output, input, output};
use crate::llm::prompt::Prompts;
use crate::mine;
use anyhow::anyhow;
use clap::Args;
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct MineArgs {
    /// The run whose failed episodes to mine (`dtzoo runs`).
    #[arg(long)]
    run: i64,
    /// Where the examples go (simple.json, challenging.json); the prompt reads them.
    #[arg(long, default_value = "prompts/examples")]
    out: PathBuf,
    /// The step whose state is mined in episodes without goal changes [default: the
    /// run's --llm-after, else half the budget].
    #[arg(long)]
    after: Option<u32>,
    /// The expert that solves each mined state.
    #[arg(long, default_value = "lacam-first")]
    expert: String,
    /// Seconds the expert may take.
    #[arg(long, default_value_t = 5.0)]
    time_limit: f64,
    /// The prompt templates (the question is rendered with them).
    #[arg(long, default_value = "prompts")]
    prompts: PathBuf,
    /// Where expert plugins are described.
    #[arg(long, default_value = "plugins")]
    plugins: PathBuf,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

pub fn run(args: MineArgs, data_dir: &Path) -> Result<Output, Failure> {
    let store = run_store(data_dir)?;
    let info = store.run(args.run).map_err(input)?;
    let after = args.after.or(super::eval::stored_options(&info)?
        .acting
        .takeover
        .llm_after);
    let expert = crate::experts::Registry::load(&args.plugins)
        .map_err(input)?
        .get(&args.expert)
        .map_err(input)?;
    let prompts = Prompts::load(&args.prompts).map_err(input)?;
    let candidates =
        mine::candidates(&store, args.run, after).map_err(|e| Failure::Work(anyhow!(e)))?;
    let failed = candidates.len();
    if failed == 0 {
        return Err(Failure::Work(anyhow!(
            "run {} has no failed episode with an agent off its goal: nothing to mine",
            args.run
        )));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Failure::Work(anyhow!("{}: {e}", args.out.display())))?;
    let mut files = Vec::new();
    let mut picked = Vec::new();
    for (kind, c) in mine::pick(candidates) {
        let ex = mine::example(
            &kind,
            &c,
            args.run,
            &prompts,
            expert.as_ref(),
            args.time_limit,
        )
        .map_err(|e| Failure::Work(anyhow!(e)))?;
        let path = args.out.join(format!("{kind}.json"));
        let text = serde_json::to_string_pretty(&ex).map_err(|e| Failure::Work(e.into()))?;
        std::fs::write(&path, text + "\n")
            .map_err(|e| Failure::Work(anyhow!("{}: {e}", path.display())))?;
        files.push(path);
        picked.push(json!({"kind": kind, "candidate": c}));
    }
    let value = json!({
        "run": args.run, "failed": failed, "examples": files.len(), "files": files, "picked": picked,
    });
    output(args.json, &value, || {
        let mut t = format!("run {}: {failed} failed states; wrote\n", args.run);
        for (f, p) in files.iter().zip(&picked) {
            let c = &p["candidate"];
            t += &format!(
                "  {} ({}: episode {} {}, step {}, {} of {} agents off goal, {} steps left)\n",
                f.display(),
                p["kind"].as_str().unwrap_or(""),
                c["episode"],
                c["instance"].as_str().unwrap_or(""),
                c["step"],
                c["off_goal"],
                c["agents"],
                c["distance_left"]
            );
        }
        t
    })
}
