//! The published results of POGEMA's benchmark (`datasets/pogema/`, embedded): each
//! algorithm's CSR, ISR, SoC and makespan per suite and agent count, and each
//! algorithm's setting (what its agents share), so that `compare` sets them beside runs.

use super::report::{Column, Row, wilson};
use crate::acting::Setting;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use thiserror::Error;

const PUBLISHED: &str = include_str!("../../datasets/pogema/published-baselines.csv");
const SETTINGS: &str = include_str!("../../datasets/pogema/settings.csv");

/// A baselines file that cannot be read, named with its line.
#[derive(Debug, Error)]
#[error("{source_name}{}: {problem}", line.map_or(String::new(), |l| format!(" line {l}")))]
pub struct BaselinesError {
    source_name: String,
    line: Option<usize>,
    problem: String,
}

/// One published result: an algorithm on a suite at one agent count.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Baseline {
    pub suite: String,
    pub algorithm: String,
    pub agents: usize,
    /// Instances the figures are means over.
    pub instances: usize,
    #[serde(rename = "CSR")]
    pub csr: f64,
    #[serde(rename = "ISR")]
    pub isr: Option<f64>,
    #[serde(rename = "SoC")]
    pub soc: f64,
    pub makespan: f64,
    /// Where the figures come from.
    pub source: Option<String>,
    /// What the algorithm's agents share, where known.
    pub setting: Option<Setting>,
}

/// The published rows that ship with dtzoo, each with its algorithm's setting.
pub fn published_baselines() -> Vec<Baseline> {
    let shipped = "datasets/pogema/published-baselines.csv";
    parse_baselines(PUBLISHED, shipped)
        .expect("the shipped baselines parse (a unit test reads them)")
}

/// Reads a baselines file of the shipped form (or the older one without ISR and source:
/// `suite,algorithm,num_agents,maps,CSR,SoC,makespan`); columns are found by name.
pub fn read_baselines(path: &Path) -> Result<Vec<Baseline>, BaselinesError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| BaselinesError {
        source_name: name.clone(),
        line: None,
        problem: e.to_string(),
    })?;
    parse_baselines(&text, &name)
}

/// The shipped setting of each algorithm.
fn settings() -> BTreeMap<&'static str, Setting> {
    SETTINGS
        .lines()
        .skip(1)
        .filter_map(|line| {
            let mut f = line.splitn(3, ',');
            let algorithm = f.next()?;
            let setting = f
                .next()?
                .parse()
                .expect("the shipped settings parse (tested)");
            Some((algorithm, setting))
        })
        .collect()
}

/// Parses baselines text; `source` names it in errors.
fn parse_baselines(text: &str, source: &str) -> Result<Vec<Baseline>, BaselinesError> {
    let fail = |line: usize, problem: String| BaselinesError {
        source_name: source.to_string(),
        line: Some(line),
        problem,
    };
    let mut lines = text.lines().enumerate();
    let header: Vec<&str> = match lines.next() {
        Some((_, h)) => h.split(',').map(str::trim).collect(),
        None => return Err(fail(1, "empty: expected a header line".into())),
    };
    let find = |names: &[&str]| header.iter().position(|h| names.contains(h));
    let need = |names: &[&str]| {
        find(names).ok_or_else(|| fail(1, format!("no column {} in the header", names[0])))
    };
    let [suite, algorithm, agents, instances, csr, soc, makespan] = [
        need(&["suite"])?,
        need(&["algorithm"])?,
        need(&["num_agents"])?,
        need(&["instances", "maps"])?,
        need(&["CSR"])?,
        need(&["SoC"])?,
        need(&["makespan"])?,
    ];
    let (isr, from, setting) = (find(&["ISR"]), find(&["source"]), find(&["setting"]));
    let shipped = settings();
    let mut out = Vec::new();
    for (n, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != header.len() {
            let problem = format!("{} fields, the header has {}", f.len(), header.len());
            return Err(fail(n + 1, problem));
        }
        let number = |i: usize| -> Result<f64, BaselinesError> {
            f[i].parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| fail(n + 1, format!("{}: not a figure: {:?}", header[i], f[i])))
        };
        let count = |i: usize| -> Result<usize, BaselinesError> {
            f[i].parse()
                .map_err(|_| fail(n + 1, format!("{}: not a count: {:?}", header[i], f[i])))
        };
        let setting = match setting {
            Some(i) => Some(f[i].parse().map_err(|e| fail(n + 1, e))?),
            None => shipped.get(f[algorithm]).copied(),
        };
        out.push(Baseline {
            suite: f[suite].to_string(),
            algorithm: f[algorithm].to_string(),
            agents: count(agents)?,
            instances: count(instances)?,
            csr: number(csr)?,
            isr: isr.map(number).transpose()?,
            soc: number(soc)?,
            makespan: number(makespan)?,
            source: from.map(|i| f[i].to_string()),
            setting,
        });
    }
    Ok(out)
}

/// Published baselines of `suite` as comparison columns, an algorithm each.
pub fn baseline_columns(baselines: &[Baseline], suite: &str) -> Vec<Column> {
    let mut by_algo: BTreeMap<&str, (Option<Setting>, Vec<Row>)> = BTreeMap::new();
    for b in baselines.iter().filter(|b| b.suite == suite) {
        let entry = by_algo.entry(&b.algorithm).or_default();
        entry.0 = entry.0.or(b.setting);
        entry.1.push(Row {
            agents: b.agents,
            episodes: b.instances,
            csr: b.csr,
            csr_95: Some(wilson(b.csr, b.instances)),
            isr: b.isr,
            soc: b.soc,
            makespan: b.makespan,
            cr: None,
        });
    }
    by_algo
        .into_iter()
        .map(|(a, (setting, rows))| Column {
            label: format!("{a} (published)"),
            setting,
            rows,
            all: None,
        })
        .collect()
}

/// The mean CSR of each algorithm over `suites` (each count of each suite weighs the
/// same), as the README's table gives it.
pub fn mean_csr(baselines: &[Baseline], suites: &[&str]) -> BTreeMap<String, f64> {
    let mut sums: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for b in baselines
        .iter()
        .filter(|b| suites.contains(&b.suite.as_str()))
    {
        let s = sums.entry(b.algorithm.clone()).or_default();
        s.0 += b.csr;
        s.1 += 1;
    }
    sums.into_iter()
        .map(|(a, (sum, n))| (a, sum / n as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_rows_cover_every_suite_and_setting() {
        let b = published_baselines();
        for (suite, counts) in [
            ("random", 6),
            ("mazes", 6),
            ("warehouse", 6),
            ("movingai", 4),
        ] {
            let cols = baseline_columns(&b, suite);
            for algorithm in ["LaCAM", "SCRIMP", "DCC", "MAMBA", "EPH", "MAPF-GPT-2M"] {
                let c = cols
                    .iter()
                    .find(|c| c.label == format!("{algorithm} (published)"))
                    .unwrap_or_else(|| panic!("{algorithm} on {suite}"));
                assert_eq!(c.rows.len(), counts, "{algorithm} on {suite}");
            }
        }
        assert_eq!(baseline_columns(&b, "puzzles").len(), 4);
        assert!(
            b.iter().all(|r| r.setting.is_some() && r.isr.is_some()),
            "every row known"
        );
        let row = |suite: &str, algorithm: &str, agents: usize| {
            b.iter()
                .find(|r| r.suite == suite && r.algorithm == algorithm && r.agents == agents)
                .unwrap()
        };
        // The current rows (pogema-benchmark c5dd4fd), not the superseded 9c311ee ones.
        assert_eq!(row("random", "SCRIMP", 64).csr, 0.6953);
        assert_eq!(
            row("random", "SCRIMP", 64).setting,
            Some(Setting::Neighbours)
        );
        assert_eq!(
            row("random", "MAPF-GPT-2M", 64).setting,
            Some(Setting::Decentralised)
        );
        assert_eq!(row("mazes", "LaCAM", 8).setting, Some(Setting::Centralised));
        let means = mean_csr(&b, &["random", "mazes"]);
        assert!((means["MAPF-GPT-2M"] - 0.8216).abs() < 5e-5, "{means:?}");
        assert!((means["SCRIMP"] - 0.7637).abs() < 5e-5, "{means:?}");
    }

    /// The README's headline table: each published row's random, mazes and mean CSR
    /// are the embedded file's, to three places.
    #[test]
    fn the_readme_quotes_the_embedded_rows() {
        let readme = include_str!("../../README.md");
        let b = published_baselines();
        let random = mean_csr(&b, &["random"]);
        let mazes = mean_csr(&b, &["mazes"]);
        let both = mean_csr(&b, &["random", "mazes"]);
        let mut seen = 0;
        for line in readme.lines().filter(|l| l.contains(" (published) |")) {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let algorithm = cells[1].trim_end_matches(" (published)");
            let quoted: Vec<f64> = cells[3..6].iter().map(|c| c.parse().unwrap()).collect();
            let file = [random[algorithm], mazes[algorithm], both[algorithm]];
            for (q, f) in quoted.iter().zip(file) {
                assert!((q - f).abs() < 5e-4, "README: {line}\nthe file: {file:?}");
            }
            let setting = b.iter().find(|r| r.algorithm == algorithm).unwrap().setting;
            assert_eq!(Some(cells[2]), setting.map(Setting::name), "{line}");
            seen += 1;
        }
        assert_eq!(
            seen, 8,
            "every published algorithm of random and mazes has its row"
        );
    }

    #[test]
    fn files_are_read_by_their_header() {
        let old =
            "suite,algorithm,num_agents,maps,CSR,SoC,makespan\nrandom,Mine,8,128,0.5,100,20\n";
        let rows = parse_baselines(old, "f.csv").unwrap();
        assert_eq!(
            (rows[0].instances, rows[0].isr, rows[0].setting),
            (128, None, None)
        );
        let told = "algorithm,suite,num_agents,instances,CSR,SoC,makespan,setting\nSCRIMP,mazes,8,4,1,1,1,centralised\n";
        assert_eq!(
            parse_baselines(told, "f.csv").unwrap()[0].setting,
            Some(Setting::Centralised)
        );
        let known =
            "suite,algorithm,num_agents,maps,CSR,SoC,makespan\nrandom,DCC,8,128,0.5,100,20\n";
        assert_eq!(
            parse_baselines(known, "f").unwrap()[0].setting,
            Some(Setting::Neighbours)
        );
        for (text, says) in [
            ("h\nrandom,X,8", "f.csv line 1: no column suite"),
            (
                "suite,algorithm,num_agents,maps,CSR,SoC,makespan\nrandom,X,8",
                "f.csv line 2: 3 fields",
            ),
            (
                "suite,algorithm,num_agents,maps,CSR,SoC,makespan\nrandom,X,8,1,NaN,1,1",
                "line 2: CSR",
            ),
            (
                "suite,algorithm,num_agents,maps,CSR,SoC,makespan\nrandom,X,-8,1,1,1,1",
                "num_agents",
            ),
            (
                "suite,algorithm,num_agents,maps,CSR,SoC,makespan,setting\nr,X,8,1,1,1,1,talks",
                "unknown setting",
            ),
            ("", "f.csv line 1: empty"),
        ] {
            let e = parse_baselines(text, "f.csv").unwrap_err().to_string();
            assert!(e.contains(says), "{text:?}: {e}");
        }
    }
}
