//! `dtzoo compare`: runs side by side (terminal or Markdown), POGEMA's published
//! baselines as extra rows, the paper's plots; `--variants A,B --suite S ...` evaluates
//! what is missing first, a table for each suite (the paper's reward-scheme comparison
//! is `dtzoo compare --variants base,bonus --suite pogema-random --suite pogema-mazes
//! --suite dynamic`). Runs joined with `+` make one column, so a model is compared over
//! several suites at once, episode by episode.

use super::eval::{ActingArgs, evaluate_model, run_store, stored_options};
use super::run_group::RunGroup;
use super::{Failure, Output, input, output};
use crate::eval::paired::paired;
use crate::eval::report::{self, Column};
use crate::eval::suite::SuiteSpec;
use crate::eval::{plot, published};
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
            .latest(&model, &suite.to_string(), &options.to_json())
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
                )?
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
    let store = run_store(data_dir)?;
    let mut columns = Vec::new();
    // The plot's legend: model, preset and run, the flags left to the table.
    let mut short = Vec::new();
    let mut dynamic = Vec::new();
    let mut pogema = None;
    let mut suites = Vec::new();
    let mut pairs = Vec::new();
    let mut first_episodes: Option<Vec<_>> = None;
    for group in ids {
        let joined = group.join(&store).map_err(|e| input(anyhow!(e)))?;
        let info = &joined.runs[0];
        if let Some(first) = &first_episodes
            && group != &ids[0]
            && let Some(p) = paired(first, &joined.episodes)
        {
            pairs.push((group, p));
        }
        let options = stored_options(info)?;
        let label = format!("{} {} ({})", info.model, options.label(), group.name());
        short.push(format!(
            "{} {} ({})",
            info.model,
            options.preset,
            group.name()
        ));
        // Published rows are per suite: only beside a run of one POGEMA suite.
        if let [one] = joined.runs.as_slice()
            && one.pogema.is_some()
        {
            pogema = one.pogema.clone();
        }
        let rows = report::dynamic_rows(&joined.episodes);
        if !rows.is_empty() {
            dynamic.push((label.clone(), rows));
        }
        let (rows, all) = report::by_agents(&joined.episodes);
        columns.push(Column {
            label,
            setting: Some(options.acting.setting()),
            rows,
            all: Some(all),
        });
        suites.push(
            joined
                .runs
                .iter()
                .map(|r| r.suite.as_str())
                .collect::<Vec<_>>()
                .join("+"),
        );
        if first_episodes.is_none() {
            first_episodes = Some(joined.episodes);
        }
    }
    let mut baseline_cols = Vec::new();
    if let Some(kind) = pogema.as_ref().filter(|_| !args.no_baselines) {
        let mut b = published::published_baselines();
        if let Some(path) = &args.baselines {
            b.extend(published::read_baselines(path).map_err(|e| input(anyhow!(e)))?);
        }
        baseline_cols = published::baseline_columns(&b, kind);
    }
    let all: Vec<Column> = columns.iter().chain(&baseline_cols).cloned().collect();
    if let Some(path) = plot_file {
        suites.dedup();
        // The legend says each line's setting, so that like is read beside like.
        let named = |label: &str, c: &Column| match c.setting {
            Some(setting) => format!("{label} · {setting}"),
            None => label.to_string(),
        };
        let runs = columns.iter().zip(&short).map(|(c, label)| plot::Series {
            label: named(label, c),
            rows: &c.rows,
            published: false,
        });
        let published = baseline_cols.iter().map(|c| plot::Series {
            label: named(&c.label, c),
            rows: &c.rows,
            published: true,
        });
        let series: Vec<plot::Series> = runs.chain(published).collect();
        plot::write(
            path,
            &format!("dtzoo compare: {}", suites.join(", ")),
            &series,
        )
        .map_err(|e| Failure::Work(anyhow!(e)))?;
    }
    let value = json!({
        "runs": ids,
        "columns": columns,
        "baselines": baseline_cols,
        "dynamic": dynamic.iter().map(|(l, rows)| json!({"label": l, "rows": rows})).collect::<Vec<_>>(),
        "plot": plot_file,
        "paired": pairs.iter().map(|(group, p)| json!({"run": group, "against": &ids[0], "comparison": p})).collect::<Vec<_>>(),
    });
    let text = {
        let mut t = report::comparison_table(&all, args.markdown);
        if !dynamic.is_empty() {
            // The paper's Table 2: the runs' goal-change cells side by side.
            t += "\ngoal changes (MS: makespan, SR: success rate, CR: collision rate)\n";
            if dynamic.len() > 1 {
                for (i, (label, _)) in dynamic.iter().enumerate() {
                    t += &format!("{}: {label}\n", char::from(b'A' + (i % 26) as u8));
                }
            }
            let rows: Vec<&[report::DynamicRow]> =
                dynamic.iter().map(|(_, r)| r.as_slice()).collect();
            t += &report::dynamic_table(&rows, args.markdown);
        }
        if !pairs.is_empty() {
            let against = ids[0].name();
            t += &format!("\nepisode by episode against {against} (the same episodes):\n");
            for (group, p) in &pairs {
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
    };
    Ok((value, text))
}
