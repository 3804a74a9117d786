//! Comparing runs: each group of runs one column of its episodes by agent count, the
//! published rows of its POGEMA suite beside them, the goal-change tables, and each
//! column against the first episode by episode.

use super::{ApiError, Workspace};
use crate::acting::RunOptions;
use crate::eval::paired::{Paired, paired};
use crate::eval::published;
use crate::eval::report::{self, Column, DynamicRow};
use crate::runs::{EpisodeRow, RunGroup, RunStore};
use std::path::PathBuf;

/// Which published rows go beside runs of a POGEMA suite.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Baselines {
    /// The rows that ship with dtzoo.
    #[default]
    Shipped,
    /// Those and the rows of a file of the same columns.
    ShippedAnd(PathBuf),
    /// None.
    Off,
}

/// Runs side by side.
#[derive(Debug)]
pub struct Comparison {
    /// A column a group, in the order given; each with its line over all episodes.
    pub columns: Vec<Column>,
    /// A short name a column (model, preset and runs), for a plot's legend.
    pub short: Vec<String>,
    /// The suites of each column (`pogema-random+pogema-mazes`), in the columns' order.
    pub suites: Vec<String>,
    /// The published rows of the one POGEMA suite of a single-run column, if any.
    pub baselines: Vec<Column>,
    /// The goal-change tables of the columns that have goal changes, by label.
    pub dynamic: Vec<(String, Vec<DynamicRow>)>,
    /// Each later group against the first, where they hold the same episodes.
    pub paired: Vec<(RunGroup, Paired)>,
}

/// The groups `groups` (at least one) side by side, with the published rows `baselines`
/// asks for.
pub fn compare(
    workspace: &Workspace,
    groups: &[RunGroup],
    baselines: &Baselines,
) -> Result<Comparison, ApiError> {
    let store = RunStore::open(&workspace.runs_db()).map_err(ApiError::request)?;
    let mut out = Comparison {
        columns: Vec::new(),
        short: Vec::new(),
        suites: Vec::new(),
        baselines: Vec::new(),
        dynamic: Vec::new(),
        paired: Vec::new(),
    };
    let mut pogema = None;
    let mut first: Option<Vec<EpisodeRow>> = None;
    for group in groups {
        let joined = group.join(&store).map_err(ApiError::request)?;
        let info = &joined.runs[0];
        if let Some(first) = &first
            && group != &groups[0]
            && let Some(p) = paired(first, &joined.episodes)
        {
            out.paired.push((group.clone(), p));
        }
        let options = RunOptions::from_json(&info.options)
            .map_err(|e| ApiError::request(format!("run {}: {e}", info.id)))?;
        let label = format!("{} {} ({})", info.model, options.label(), group.name());
        let short = format!("{} {} ({})", info.model, options.preset, group.name());
        // Published rows are per suite: only beside a run of one POGEMA suite.
        if let [one] = joined.runs.as_slice()
            && one.pogema.is_some()
        {
            pogema = one.pogema.clone();
        }
        let rows = report::dynamic_rows(&joined.episodes);
        if !rows.is_empty() {
            out.dynamic.push((label.clone(), rows));
        }
        let (rows, all) = report::by_agents(&joined.episodes);
        out.columns.push(Column {
            label,
            setting: Some(options.acting.setting()),
            rows,
            all: Some(all),
        });
        out.short.push(short);
        let suites: Vec<&str> = joined.runs.iter().map(|r| r.suite.as_str()).collect();
        out.suites.push(suites.join("+"));
        if first.is_none() {
            first = Some(joined.episodes);
        }
    }
    if let Some(suite) = pogema {
        out.baselines = baseline_columns(baselines, &suite)?;
    }
    Ok(out)
}

/// The published columns of `suite` that `baselines` asks for.
fn baseline_columns(baselines: &Baselines, suite: &str) -> Result<Vec<Column>, ApiError> {
    let mut rows = match baselines {
        Baselines::Off => return Ok(Vec::new()),
        Baselines::Shipped | Baselines::ShippedAnd(_) => published::published_baselines(),
    };
    if let Baselines::ShippedAnd(path) = baselines {
        rows.extend(published::read_baselines(path).map_err(ApiError::request)?);
    }
    Ok(published::baseline_columns(&rows, suite))
}
