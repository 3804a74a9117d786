//! `dtzoo compare`: runs side by side (terminal or Markdown), POGEMA's published
//! baselines as extra rows, the paper's plots; `--variants A,B --suite S ...` evaluates
//! what is missing first, a table for each suite (the paper's reward-scheme comparison
//! is `dtzoo compare --variants base,bonus --suite pogema-random --suite pogema-mazes
//! --suite dynamic`). Runs joined with `+` make one column, so a model is compared over
//! several suites at once, episode by episode.

use super::eval::{ActingArgs, evaluate_model, run_store};
use super::{Failure, Output, failure, input, output};
use crate::api::{self, Baselines, Comparison};
use crate::eval::plot;
use crate::eval::report::{self, Column};
use crate::eval::suite::SuiteSpec;
use crate::runs::{RunGroup, RunStatus};
use crate::zoo::Registry;
use anyhow::anyhow;
use clap::Args;
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Run ids (`dtzoo runs` lists them); ids joined with `+` (`71+72`: one model's
    /// runs on different suites) make one column of their episodes, paired with the
    /// first column's over the same suites.
    runs: Vec<RunGroup>,
    /// Zoo variants (or model names) to compare on each --suite: each variant's model,
    /// with its newest run on the suite with the same acting options, evaluated now if
    /// none.
    #[arg(long, value_delimiter = ',', requires = "suite")]
    variants: Vec<String>,
    /// A suite for --variants; give it again for more (a table for each).
    #[arg(long, requires = "variants")]
    suite: Vec<SuiteSpec>,
    /// More published rows for POGEMA suites, beside the shipped ones (LaCAM, SCRIMP,
    /// DCC, EPH, MAMBA, MAPF-GPT): a CSV with the columns suite, algorithm, num_agents,
    /// instances (or maps), CSR, SoC, makespan, and optionally ISR, source, setting.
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
    if let Some(twice) = (1..args.suite.len()).find(|&i| args.suite[..i].contains(&args.suite[i])) {
        return Err(input(anyhow!(
            "--suite {} is given twice: each suite gets one table",
            args.suite[twice]
        )));
    }
    if args.suite.len() > 1 && !args.runs.is_empty() {
        return Err(input(anyhow!(
            "run ids go with one --suite at most: each suite gets its own table"
        )));
    }
    if args.suite.len() <= 1 {
        let mut ids = args.runs.clone();
        if let Some(suite) = args.suite.first() {
            let runs = variant_runs(&args, suite, data_dir)?;
            ids.extend(runs.into_iter().map(RunGroup::single));
        }
        if ids.is_empty() {
            return Err(input(anyhow!("give run ids, or --variants A,B --suite S")));
        }
        let (value, text) = compare(&args, &ids, args.plot.as_deref(), data_dir)?;
        return output(args.json, &value, || text);
    }
    let mut values = Vec::new();
    let mut texts = Vec::new();
    let mut per_variant: Vec<Vec<i64>> = vec![Vec::new(); args.variants.len()];
    for suite in &args.suite {
        let ids = variant_runs(&args, suite, data_dir)?;
        for (runs, id) in per_variant.iter_mut().zip(&ids) {
            runs.push(*id);
        }
        let ids: Vec<RunGroup> = ids.into_iter().map(RunGroup::single).collect();
        let plot = args.plot.as_deref().map(|p| per_suite(p, suite));
        let (value, text) = compare(&args, &ids, plot.as_deref(), data_dir)?;
        values.push(json!({ "suite": suite.to_string(), "comparison": value }));
        texts.push(format!("== {suite} ==\n{text}"));
    }
    // Each variant's runs joined: the suites as one, episode by episode.
    let joined: Vec<RunGroup> = per_variant
        .into_iter()
        .map(|ids| {
            RunGroup::joined(ids).ok_or_else(|| {
                Failure::Work(anyhow!("a variant's runs on different suites repeat"))
            })
        })
        .collect::<Result<_, _>>()?;
    let (all, text) = compare(&args, &joined, None, data_dir)?;
    texts.push(format!(
        "== all suites, each model's runs joined ==\n{text}"
    ));
    output(
        args.json,
        json!({ "suites": values, "joined": all }),
        || texts.join("\n"),
    )
}

/// `FILE.svg` for one of several suites: `FILE-SUITE.svg`.
fn per_suite(plot: &Path, suite: &SuiteSpec) -> PathBuf {
    let name: String = suite
        .to_string()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let stem = plot
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let file = match plot.extension() {
        Some(ext) => format!("{stem}-{name}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{name}"),
    };
    plot.with_file_name(file)
}

/// Each variant's newest run on `suite` with the acting options given, evaluated now
/// where there is none.
fn variant_runs(
    args: &CompareArgs,
    suite: &SuiteSpec,
    data_dir: &Path,
) -> Result<Vec<i64>, Failure> {
    let registry = Registry::open(&args.acting.zoo.dir(data_dir)?, data_dir).map_err(input)?;
    let mut ids = Vec::new();
    for v in &args.variants {
        let model = model_of(&registry, v)?;
        let options = args.acting.run_options(&model, data_dir)?;
        let found = run_store(data_dir)?
            .newest(
                &model,
                &suite.to_string(),
                &options.to_json(),
                RunStatus::Done,
            )
            .map_err(input)?;
        let id = match found {
            Some(id) => id,
            None => {
                eprintln!("evaluating {model} on {suite}");
                evaluate_model(
                    &model,
                    suite,
                    &options,
                    None,
                    &args.acting,
                    data_dir,
                    args.json,
                )
                .map_err(Failure::resumed_by_rerun)?
            }
        };
        ids.push(id);
    }
    Ok(ids)
}

/// The runs `ids` side by side (each group one column of its runs' episodes): the JSON
/// document and the text.
fn compare(
    args: &CompareArgs,
    ids: &[RunGroup],
    plot_file: Option<&Path>,
    data_dir: &Path,
) -> Result<(serde_json::Value, String), Failure> {
    let baselines = match (&args.baselines, args.no_baselines) {
        (_, true) => Baselines::Off,
        (Some(path), false) => Baselines::ShippedAnd(path.clone()),
        (None, false) => Baselines::Shipped,
    };
    let workspace = args.acting.workspace(data_dir);
    let c = api::compare(&workspace, ids, &baselines).map_err(|e| failure(e, data_dir))?;
    if let Some(path) = plot_file {
        plot_comparison(&c, path)?;
    }
    let value = json!({
        "runs": ids,
        "columns": c.columns,
        "baselines": c.baselines,
        "dynamic": c.dynamic.iter().map(|(l, rows)| json!({"label": l, "rows": rows})).collect::<Vec<_>>(),
        "plot": plot_file,
        "paired": c.paired.iter().map(|(group, p)| json!({"run": group, "against": &ids[0], "comparison": p})).collect::<Vec<_>>(),
    });
    Ok((
        value,
        comparison_text(&c, &ids[0], plot_file, args.markdown),
    ))
}

/// The comparison's plots, each line's legend with its setting so that like is read
/// beside like.
fn plot_comparison(c: &Comparison, path: &Path) -> Result<(), Failure> {
    // Dashes mark the published lines, so their legend drops "(published)".
    let named = |label: &str, col: &Column| {
        let label = label.trim_end_matches(" (published)");
        match col.setting {
            Some(setting) => format!("{label} · {setting}"),
            None => label.to_string(),
        }
    };
    let runs = c
        .columns
        .iter()
        .zip(&c.short)
        .map(|(col, label)| plot::Series {
            label: named(label, col),
            rows: &col.rows,
            published: false,
        });
    let published = c.baselines.iter().map(|col| plot::Series {
        label: named(&col.label, col),
        rows: &col.rows,
        published: true,
    });
    let series: Vec<plot::Series> = runs.chain(published).collect();
    let mut suites = c.suites.clone();
    suites.dedup();
    let title = format!("dtzoo compare: {}", suites.join(", "));
    plot::write(path, &title, &series).map_err(|e| Failure::Work(anyhow!(e)))
}

/// The comparison as text: the table, the goal-change tables, the pairs.
fn comparison_text(
    c: &Comparison,
    first: &RunGroup,
    plot_file: Option<&Path>,
    markdown: bool,
) -> String {
    let all: Vec<Column> = c.columns.iter().chain(&c.baselines).cloned().collect();
    let mut t = report::comparison_table(&all, markdown);
    if !c.dynamic.is_empty() {
        // The paper's Table 2: the runs' goal-change cells side by side.
        t += "\ngoal changes (MS: makespan, SR: success rate, CR: collision rate)\n";
        if c.dynamic.len() > 1 {
            for (i, (label, _)) in c.dynamic.iter().enumerate() {
                t += &format!("{}: {label}\n", char::from(b'A' + (i % 26) as u8));
            }
        }
        let rows: Vec<&[report::DynamicRow]> =
            c.dynamic.iter().map(|(_, r)| r.as_slice()).collect();
        t += &report::dynamic_table(&rows, markdown);
    }
    if !c.paired.is_empty() {
        let against = first.name();
        t += &format!("\nepisode by episode against {against} (the same episodes):\n");
        for (group, p) in &c.paired {
            let name = group.name();
            t += &format!(
                "  {name}: CSR {:+.3} (95 % {:+.3} to {:+.3}); {} episodes solved by {against} alone, {} by {name} alone, of {}\n",
                p.difference,
                p.difference_95[0],
                p.difference_95[1],
                p.first_only,
                p.second_only,
                p.episodes
            );
        }
    }
    if let Some(p) = plot_file {
        t += &format!("\nplot: {}\n", p.display());
    }
    t
}
