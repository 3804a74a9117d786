//! Reports: a run's figures by agent count (the paper's CSR, ISR, SoC, makespan, CR),
//! the dynamic protocol's table, and tables of several runs side by side (terminal or
//! Markdown).

use crate::acting::Setting;
use crate::runs::EpisodeRow;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Means over a group of episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub agents: usize,
    pub episodes: usize,
    #[serde(rename = "CSR")]
    pub csr: f64,
    /// The 95 % Wilson score interval of the CSR over these episodes (none for a
    /// published row, whose episodes are not here).
    #[serde(rename = "CSR_95")]
    pub csr_95: Option<[f64; 2]>,
    #[serde(rename = "ISR")]
    pub isr: Option<f64>,
    #[serde(rename = "SoC")]
    pub soc: f64,
    pub makespan: f64,
    /// Mean collision rate over the successful episodes (none: no success).
    #[serde(rename = "CR")]
    pub cr: Option<f64>,
}

/// The 95 % Wilson score interval of a success rate `p` observed over `n` trials
/// (`[0, 1]` when there are none): what the rate could be, given that many episodes.
pub fn wilson(p: f64, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (z, n) = (1.96_f64, n as f64);
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    // At 0 or 1 the bound on that side is exact (rounding would leave it a hair inside).
    let lo = if p <= 0.0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let hi = if p >= 1.0 {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    [lo, hi]
}

/// An interval as the tables print it.
pub fn interval(ci: Option<[f64; 2]>) -> String {
    ci.map_or("-".into(), |[lo, hi]| format!("{lo:.3}–{hi:.3}"))
}

impl Row {
    /// The means of `episodes` (all of `agents` agents, or `agents` = 0 for a mix).
    pub fn of(agents: usize, episodes: &[&EpisodeRow]) -> Row {
        let n = episodes.len().max(1) as f64;
        let mean = |f: &dyn Fn(&EpisodeRow) -> f64| episodes.iter().map(|e| f(e)).sum::<f64>() / n;
        let rates: Vec<f64> = episodes
            .iter()
            .filter_map(|e| e.metrics.collision_rate)
            .collect();
        let csr = mean(&|e| e.metrics.csr);
        Row {
            agents,
            episodes: episodes.len(),
            csr,
            csr_95: Some(wilson(csr, episodes.len())),
            isr: Some(mean(&|e| e.metrics.isr)),
            soc: mean(&|e| e.metrics.soc as f64),
            makespan: mean(&|e| e.metrics.makespan as f64),
            cr: (!rates.is_empty()).then(|| rates.iter().sum::<f64>() / rates.len() as f64),
        }
    }
}

/// A run's rows by agent count, and the means over all its episodes.
pub fn by_agents(episodes: &[EpisodeRow]) -> (Vec<Row>, Row) {
    let mut groups: BTreeMap<usize, Vec<&EpisodeRow>> = BTreeMap::new();
    for e in episodes {
        groups.entry(e.agents).or_default().push(e);
    }
    let rows = groups.iter().map(|(&a, es)| Row::of(a, es)).collect();
    let all: Vec<&EpisodeRow> = episodes.iter().collect();
    (rows, Row::of(0, &all))
}

/// The paper's Table 2 cell: one map size and agent count, one share of changed goals.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DynamicRow {
    pub size: u16,
    pub agents: usize,
    /// "1/4" or "1/2" (or "k/n" for other shares).
    pub changed: String,
    pub episodes: usize,
    /// Mean makespan.
    #[serde(rename = "MS")]
    pub ms: f64,
    /// Success rate (CSR).
    #[serde(rename = "SR")]
    pub sr: f64,
    #[serde(rename = "CR")]
    pub cr: Option<f64>,
}

fn share(changed: usize, agents: usize) -> String {
    match (changed * 4 == agents, changed * 2 == agents) {
        (true, _) => "1/4".into(),
        (_, true) => "1/2".into(),
        _ => format!("{changed}/{agents}"),
    }
}

/// The dynamic protocol's cells (episodes with goal changes only), by map size, agent
/// count and changed share, densities pooled.
pub fn dynamic_rows(episodes: &[EpisodeRow]) -> Vec<DynamicRow> {
    let mut groups: BTreeMap<(u16, usize, String), Vec<&EpisodeRow>> = BTreeMap::new();
    for e in episodes.iter().filter(|e| e.changed > 0) {
        groups
            .entry((e.width, e.agents, share(e.changed, e.agents)))
            .or_default()
            .push(e);
    }
    groups
        .into_iter()
        .map(|((size, agents, changed), es)| {
            let r = Row::of(agents, &es);
            DynamicRow {
                size,
                agents,
                changed,
                episodes: r.episodes,
                ms: r.makespan,
                sr: r.csr,
                cr: r.cr,
            }
        })
        .collect()
}

/// The dynamic table as the paper lays it out: a line per (size, agents), MS, SR, CR
/// for a quarter and for a half of the goals changed. With several runs (the paper's DT
/// and DT + LLM) each metric gets a column per run, headed by the run's letter (A, B,
/// ...), the runs side by side.
pub fn dynamic_table(runs: &[&[DynamicRow]], markdown: bool) -> String {
    type Cells<'a> = Vec<[Option<&'a DynamicRow>; 2]>;
    let mut lines: BTreeMap<(u16, usize), Cells<'_>> = BTreeMap::new();
    for (run, rows) in runs.iter().enumerate() {
        for r in rows.iter() {
            let slot = match r.changed.as_str() {
                "1/4" => 0,
                "1/2" => 1,
                _ => continue,
            };
            lines
                .entry((r.size, r.agents))
                .or_insert_with(|| vec![[None, None]; runs.len()])[run][slot] = Some(r);
        }
    }
    let letter = |run: usize| match runs.len() {
        1 => String::new(),
        _ => format!(" {}", char::from(b'A' + (run % 26) as u8)),
    };
    let mut header = vec!["size".to_string(), "agents".to_string()];
    for share in ["1/4", "1/2"] {
        // The episodes of each cell beside its rates: a rate from 12 episodes reads as one.
        header.push(format!("n {share}"));
        for metric in ["MS", "SR", "CR"] {
            header.extend((0..runs.len()).map(|run| format!("{metric} {share}{}", letter(run))));
        }
    }
    let body: Vec<Vec<String>> = lines
        .iter()
        .map(|(&(size, agents), cells)| {
            let mut line = vec![format!("{size}×{size}"), agents.to_string()];
            for slot in 0..2 {
                let cell: Vec<Option<&DynamicRow>> = cells.iter().map(|c| c[slot]).collect();
                line.push(episodes_of(&cell));
                let each = |f: &dyn Fn(&DynamicRow) -> String| {
                    cell.iter()
                        .map(|c| c.map_or("-".into(), f))
                        .collect::<Vec<_>>()
                };
                line.extend(each(&|r| format!("{:.1}", r.ms)));
                line.extend(each(&|r| format!("{:.2}", r.sr)));
                line.extend(each(&|r| r.cr.map_or("-".into(), |v| format!("{v:.3}"))));
            }
            line
        })
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    table(&header, &body, markdown)
}

/// A cell's episodes: one count where the runs agree, each run's otherwise.
fn episodes_of(cell: &[Option<&DynamicRow>]) -> String {
    let mut counts: Vec<usize> = cell.iter().map(|c| c.map_or(0, |r| r.episodes)).collect();
    let all: Vec<String> = counts.iter().map(usize::to_string).collect();
    counts.dedup();
    match counts.len() {
        1 => all[0].clone(),
        _ => all.join("/"),
    }
}

/// A table: aligned columns for the terminal, or a Markdown table; the first column is
/// left-aligned, the others (figures) right-aligned.
pub fn table(header: &[&str], body: &[Vec<String>], markdown: bool) -> String {
    table_left(header, body, markdown, 1)
}

/// [`table`] with the first `left` columns left-aligned.
pub fn table_left(header: &[&str], body: &[Vec<String>], markdown: bool, left: usize) -> String {
    table_aligned(header, body, markdown, |i| i < left)
}

/// [`table`] with the columns `is_left` names left-aligned, the others right-aligned.
pub fn table_aligned(
    header: &[&str],
    body: &[Vec<String>],
    markdown: bool,
    is_left: impl Fn(usize) -> bool,
) -> String {
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for line in body {
        for (w, cell) in width.iter_mut().zip(line) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    let pad = |cell: &str, w: usize, left: bool| {
        let n = w.saturating_sub(cell.chars().count());
        if left {
            format!("{cell}{}", " ".repeat(n))
        } else {
            format!("{}{cell}", " ".repeat(n))
        }
    };
    let write_line = |out: &mut String, cells: Vec<String>| {
        if markdown {
            let _ = writeln!(out, "| {} |", cells.join(" | "));
        } else {
            let _ = writeln!(out, "{}", cells.join("  ").trim_end());
        }
    };
    write_line(
        &mut out,
        header
            .iter()
            .enumerate()
            .map(|(i, h)| pad(h, width[i], is_left(i)))
            .collect(),
    );
    if markdown {
        let rule: Vec<String> = width
            .iter()
            .enumerate()
            .map(|(i, &w)| {
                if is_left(i) {
                    "-".repeat(w.max(3))
                } else {
                    format!("{}:", "-".repeat(w.max(3) - 1))
                }
            })
            .collect();
        write_line(&mut out, rule);
    }
    for line in body {
        write_line(
            &mut out,
            line.iter()
                .enumerate()
                .map(|(i, c)| pad(c, width[i], is_left(i)))
                .collect(),
        );
    }
    out
}

/// A column of a comparison: a run (or a published algorithm) and its rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Column {
    pub label: String,
    /// What its agents share when they act, where known.
    pub setting: Option<Setting>,
    pub rows: Vec<Row>,
    /// The means over all its episodes (a run's; a published column has none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub all: Option<Row>,
}

/// Runs and baselines side by side: a line per (agent count, entry), CSR, ISR, SoC,
/// makespan, CR; then a line `all` for each column with its means over all episodes.
pub fn comparison_table(columns: &[Column], markdown: bool) -> String {
    let mut agents: Vec<usize> = columns
        .iter()
        .flat_map(|c| c.rows.iter().map(|r| r.agents))
        .collect();
    agents.sort_unstable();
    agents.dedup();
    let line = |agents: String, c: &Column, r: &Row| {
        vec![
            agents,
            c.label.clone(),
            c.setting.map_or("-", Setting::name).to_string(),
            r.episodes.to_string(),
            format!("{:.3}", r.csr),
            interval(r.csr_95),
            r.isr.map_or("-".into(), |v| format!("{v:.3}")),
            format!("{:.1}", r.soc),
            format!("{:.1}", r.makespan),
            r.cr.map_or("-".into(), |v| format!("{v:.3}")),
        ]
    };
    let mut body = Vec::new();
    for a in agents {
        for c in columns {
            if let Some(r) = c.rows.iter().find(|r| r.agents == a) {
                body.push(line(a.to_string(), c, r));
            }
        }
    }
    for c in columns {
        if let Some(r) = &c.all {
            body.push(line("all".into(), c, r));
        }
    }
    table_left(
        &[
            "agents", "model", "setting", "episodes", "CSR", "CSR 95 %", "ISR", "SoC", "makespan",
            "CR",
        ],
        &body,
        markdown,
        3,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_intervals_are_the_textbook_ones() {
        let close =
            |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4;
        // Half of 128 episodes: ±0.085, not the ±0.044 of one standard error.
        assert!(
            close(wilson(0.5, 128), [0.4147, 0.5853]),
            "{:?}",
            wilson(0.5, 128)
        );
        // None of 10: up to 0.278; all of 10: from 0.722.
        assert!(
            close(wilson(0.0, 10), [0.0, 0.2775]),
            "{:?}",
            wilson(0.0, 10)
        );
        assert!(
            close(wilson(1.0, 10), [0.7225, 1.0]),
            "{:?}",
            wilson(1.0, 10)
        );
        // A perfect or a null rate keeps its own end exactly: 1.0 is inside 128 of 128.
        assert_eq!(wilson(1.0, 128)[1], 1.0);
        assert_eq!(wilson(0.0, 128)[0], 0.0);
        assert_eq!(wilson(0.3, 0), [0.0, 1.0]);
        assert_eq!(interval(Some([0.25, 0.5])), "0.250–0.500");
        assert_eq!(interval(None), "-");
    }
    use crate::env::EpisodeMetrics;

    fn episode(agents: usize, changed: usize, success: bool, makespan: u64) -> EpisodeRow {
        EpisodeRow {
            episode: 0,
            instance: "e".into(),
            agents,
            width: 20,
            height: 20,
            density: 0.1,
            changed,
            llm: crate::runs::Tally::default(),
            metrics: EpisodeMetrics::new(
                if success { agents } else { agents - 1 },
                agents,
                makespan * agents as u64,
                makespan,
                makespan as u32,
                if success { 4 } else { 9 },
            ),
        }
    }

    #[test]
    fn rows_average_by_agent_count_and_collision_rates_over_successes() {
        let es = vec![
            episode(8, 0, true, 20),
            episode(8, 0, false, 40),
            episode(16, 0, true, 10),
        ];
        let (rows, all) = by_agents(&es);
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].agents, rows[0].episodes, rows[0].csr), (8, 2, 0.5));
        assert_eq!(rows[0].makespan, 30.0);
        assert_eq!(
            rows[0].cr,
            Some(4.0 / 20.0),
            "the failed episode is not counted"
        );
        assert_eq!(all.episodes, 3);
        let text = comparison_table(
            &[Column {
                label: "m".into(),
                setting: Some(Setting::Neighbours),
                rows,
                all: None,
            }],
            true,
        );
        insta::assert_snapshot!(text);
    }

    #[test]
    fn a_run_column_ends_with_its_means_over_all_episodes() {
        let es = vec![episode(8, 0, true, 30), episode(16, 0, false, 128)];
        let (rows, all) = by_agents(&es);
        let run = Column {
            label: "run".into(),
            setting: Some(Setting::Decentralised),
            rows: rows.clone(),
            all: Some(all),
        };
        let published = Column {
            label: "published".into(),
            setting: None,
            rows,
            all: None,
        };
        let text = comparison_table(&[run, published], false);
        let last: Vec<&str> = text.lines().last().unwrap().split_whitespace().collect();
        // Two episodes, one solved: CSR 0.5 over both counts, and only the run has it.
        assert_eq!(
            &last[..5],
            ["all", "run", "decentralised", "2", "0.500"],
            "{text}"
        );
        assert_eq!(text.matches("all").count(), 1, "{text}");
    }

    #[test]
    fn the_dynamic_table_has_a_line_per_size_and_agents() {
        let es = vec![
            episode(8, 2, true, 30),
            episode(8, 4, false, 128),
            episode(16, 4, true, 50),
            episode(8, 0, true, 10),
        ];
        let rows = dynamic_rows(&es);
        assert_eq!(rows.len(), 3, "the static episode is left out");
        insta::assert_snapshot!(dynamic_table(&[&rows], false));
        // Two runs side by side: a column per run for each metric; a cell one run
        // lacks is `-`, its episodes 0.
        let other = dynamic_rows(&es[..2]);
        insta::assert_snapshot!("side_by_side", dynamic_table(&[&rows, &other], false));
    }
}
