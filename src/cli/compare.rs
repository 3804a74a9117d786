//! `dtzoo compare`: runs side by side (terminal or Markdown), POGEMA's published
//! baselines as extra rows, the paper's plots; `--variants A,B --suite S` evaluates
//! what is missing first (the paper's reward-scheme comparison is
//! `dtzoo compare --variants base,bonus --suite pogema-random`).

use super::eval::{ActingArgs, evaluate_model, report_of, run_store};
use super::{Failure, Output, input, output};
use crate::eval::plot;
use crate::eval::report::{self, Column};
use crate::zoo::Registry;
use anyhow::anyhow;
use clap::Args;
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Run ids (`dtzoo runs` lists them).
    runs: Vec<i64>,
    /// Zoo variants (or model names) to compare on --suite: each variant's model, with
    /// its newest run on the suite with the same acting options, evaluated now if none.
    #[arg(long, value_delimiter = ',', requires = "suite")]
    variants: Vec<String>,
    /// The suite for --variants.
    #[arg(long)]
    suite: Option<String>,
    /// More published rows for POGEMA suites, beside the shipped ones (LaCAM, SCRIMP,
    /// DCC, MAMBA): a CSV of suite,algorithm,num_agents,maps,CSR,SoC,makespan.
    #[arg(long, env = "DTZOO_BASELINES", hide_env_values = true)]
    baselines: Option<PathBuf>,
    /// Leave out the published rows on POGEMA suites.
    #[arg(long, conflicts_with = "baselines")]
    no_baselines: bool,
    /// A Markdown table instead of aligned text.
    #[arg(long)]
    markdown: bool,
    /// Also write the plots (CSR and SoC against agents) to this file: PNG where it
    /// ends in `.png`, SVG otherwise.
    #[arg(long)]
    plot: Option<PathBuf>,
    #[command(flatten)]
    acting: ActingArgs,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

/// The zoo model that stands for `variant`: a model of that name, else the newest one
/// trained from that variant.
fn model_of(registry: &Registry, variant: &str) -> Result<String, Failure> {
    if registry.get(variant).is_ok() {
        return Ok(variant.to_string());
    }
    registry
        .entries()
        .into_iter()
        .rev()
        .find(|e| e.variant == variant)
        .map(|e| e.name.clone())
        .ok_or_else(|| {
            input(anyhow!(
                "no model of variant `{variant}` in the zoo: `dtzoo train --variant {variant}` first"
            ))
        })
}

pub fn run(args: CompareArgs, data_dir: &Path) -> Result<Output, Failure> {
    let mut ids = args.runs.clone();
    if !args.variants.is_empty() {
        let suite = args.suite.clone().unwrap_or_default();
        let registry = Registry::open(&args.acting.zoo, data_dir).map_err(input)?;
        for v in &args.variants {
            let model = model_of(&registry, v)?;
            let options = args.acting_options();
            let found = run_store(data_dir)?
                .latest(&model, &suite, &options)
                .map_err(input)?;
            let id = match found {
                Some(id) => id,
                None => {
                    eprintln!("evaluating {model} on {suite}");
                    evaluate_model(&model, &suite, None, &args.acting, data_dir, args.json)?
                }
            };
            ids.push(id);
        }
    }
    if ids.is_empty() {
        return Err(input(anyhow!("give run ids, or --variants A,B --suite S")));
    }
    let store = run_store(data_dir)?;
    let mut columns = Vec::new();
    let mut dynamic = Vec::new();
    let mut pogema = None;
    let mut reports = Vec::new();
    for &id in &ids {
        let info = store.run(id).map_err(input)?;
        let r = report_of(&store, &info)?;
        let label = format!("{} (run {id}{})", info.model, option_summary(&info.options));
        if info.pogema.is_some() {
            pogema = info.pogema.clone();
        }
        if !r.dynamic.is_empty() {
            dynamic.push((label.clone(), r.dynamic.clone()));
        }
        columns.push(Column {
            label,
            rows: r.by_agents.clone(),
        });
        reports.push(r);
    }
    let mut baseline_cols = Vec::new();
    if let Some(kind) = pogema.as_ref().filter(|_| !args.no_baselines) {
        let mut b = report::published_baselines();
        if let Some(path) = &args.baselines {
            b.extend(report::read_baselines(path).map_err(|e| input(anyhow!(e)))?);
        }
        baseline_cols = report::baseline_columns(&b, kind);
    }
    let all: Vec<Column> = columns.iter().chain(&baseline_cols).cloned().collect();
    if let Some(path) = &args.plot {
        let mut suites: Vec<&str> = reports.iter().map(|r| r.suite.as_str()).collect();
        suites.dedup();
        plot::write(path, &format!("dtzoo compare: {}", suites.join(", ")), &all)
            .map_err(|e| Failure::Work(anyhow!(e)))?;
    }
    let value = json!({
        "runs": ids,
        "columns": columns,
        "baselines": baseline_cols,
        "dynamic": dynamic.iter().map(|(l, rows)| json!({"label": l, "rows": rows})).collect::<Vec<_>>(),
        "plot": args.plot,
    });
    output(args.json, &value, || {
        let mut t = report::comparison_table(&all, args.markdown);
        for (label, rows) in &dynamic {
            t += &format!("\n{label}: goal changes\n");
            t += &report::dynamic_table(rows, args.markdown);
        }
        if let Some(p) = &args.plot {
            t += &format!("\nplot: {}\n", p.display());
        }
        t
    })
}

/// The acting options that tell runs apart, for their labels: the target, and any
/// window, LLM or acting option other than the default.
fn option_summary(o: &serde_json::Value) -> String {
    let mut parts = Vec::new();
    if let Some(t) = o["target"].as_str() {
        match o["target_offset"].as_f64() {
            Some(r) => parts.push(format!("{t} {r:+}")),
            None => parts.push(t.to_string()),
        }
    }
    if let Some(w) = o["window"].as_str().filter(|w| *w != "chunked") {
        parts.push(format!("{w} window"));
    }
    if let Some(c) = o["clock"].as_str().filter(|c| *c != "episode") {
        parts.push(format!("{c} clock"));
    }
    if let Some(s) = o["shield"].as_str() {
        match o["shield_ranking"].as_str() {
            Some(r) => parts.push(format!("{s} shield by {r}")),
            None => parts.push(format!("{s} shield")),
        }
    }
    if let Some(l) = o["llm"].as_str().filter(|l| *l != "none") {
        parts.push(l.to_string());
    }
    if o["mask_walls"] == true {
        parts.push("mask-walls".into());
    }
    if o["sample"] == true {
        parts.push("sampled".into());
    }
    if let Some(n) = o["unstick_after"].as_u64() {
        parts.push(format!("unstick {n}"));
    }
    if let Some(n) = o["yield_after"].as_u64() {
        parts.push(format!("yield {n}"));
    }
    if let Some(n) = o["back_off_after"].as_u64() {
        parts.push(format!("back-off {n}"));
    }
    if let Some(n) = o["detour_after"].as_u64() {
        match o["detour_penalty"].as_u64() {
            Some(p) => parts.push(format!("detour {n} (+{p})")),
            // Runs before the penalty: the agents seen were walls.
            None => parts.push(format!("detour {n} (walls)")),
        }
        if let Some(m) = o["detour_narrow"].as_u64() {
            parts.push(format!("narrow ×{m}"));
        }
        if let Some(k) = o["detour_memory"].as_u64() {
            parts.push(format!("memory {k}"));
        }
    }
    if let Some(t) = o["unstick_temperature"].as_f64().filter(|t| *t != 1.0) {
        parts.push(format!("T {t}"));
    }
    parts.iter().map(|p| format!(", {p}")).collect()
}

impl CompareArgs {
    fn acting_options(&self) -> serde_json::Value {
        self.acting.options()
    }
}
