//! Evaluation suites: a folder of instance files, generated built-ins, POGEMA's
//! benchmark (exported by `shared/tools/pogema_export.py` into a folder the user gives),
//! and the paper's dynamic protocol (goals that change during the episode).

use dtzoo_mapf::distance::Components;
use dtzoo_mapf::format::json::read_instance;
use dtzoo_mapf::generate::{self, GenSpec, MapKind};
use dtzoo_mapf::{AgentId, GoalChange, Instance, Pos};
use rand::seq::SliceRandom;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SuiteError {
    #[error("{0}: {1}")]
    Folder(PathBuf, String),
    #[error("{0}: no instance files (*.json)")]
    Empty(PathBuf),
    #[error("{0}")]
    Instance(String),
    #[error(
        "suite `{0}` needs the POGEMA instances: export them with shared/tools/pogema_export.py into DIR/random and DIR/mazes and pass --pogema DIR (or DTZOO_POGEMA)"
    )]
    NoPogema(String),
    #[error(
        "unknown suite `{0}`: a folder of instance files, random-N, maze-N, pogema-random, pogema-mazes or dynamic"
    )]
    Unknown(String),
}

/// A named set of instances.
#[derive(Debug, Clone)]
pub struct Suite {
    /// What the user named (a built-in's name, or the folder as given).
    pub name: String,
    /// `random` or `mazes` when these are POGEMA's benchmark maps: published baselines
    /// exist for them.
    pub pogema: Option<String>,
    pub instances: Vec<Instance>,
}

/// The agent counts of POGEMA's benchmark.
pub const POGEMA_AGENTS: [usize; 6] = [8, 16, 24, 32, 48, 64];

/// Reads every `*.json` of `dir`, in name order.
pub fn read_folder(dir: &Path) -> Result<Vec<Instance>, SuiteError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| SuiteError::Folder(dir.to_path_buf(), e.to_string()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(SuiteError::Empty(dir.to_path_buf()));
    }
    files
        .iter()
        .map(|f| read_instance(f).map_err(|e| SuiteError::Instance(e.to_string())))
        .collect()
}

/// The suite `name`: an existing folder, or a built-in.
pub fn resolve(name: &str, pogema_dir: Option<&Path>) -> Result<Suite, SuiteError> {
    let path = Path::new(name);
    if path.is_dir() {
        return Ok(Suite {
            name: name.to_string(),
            pogema: None,
            instances: read_folder(path)?,
        });
    }
    if let Some(which) = name.strip_prefix("pogema-") {
        if which != "random" && which != "mazes" {
            return Err(SuiteError::Unknown(name.to_string()));
        }
        let dir = pogema_dir.ok_or_else(|| SuiteError::NoPogema(name.to_string()))?;
        let folder = dir.join(which);
        if !folder.is_dir() {
            return Err(SuiteError::NoPogema(name.to_string()));
        }
        return Ok(Suite {
            name: name.to_string(),
            pogema: Some(which.to_string()),
            instances: read_folder(&folder)?,
        });
    }
    let instances = if name == "dynamic" {
        dynamic()
    } else if let Some((kind, size)) = name.split_once('-') {
        let kind = match kind {
            "random" => MapKind::Random,
            "maze" => MapKind::Maze,
            _ => return Err(SuiteError::Unknown(name.to_string())),
        };
        let size: u16 = size
            .parse()
            .ok()
            .filter(|s| (8..=256).contains(s))
            .ok_or_else(|| SuiteError::Unknown(name.to_string()))?;
        generated(kind, size)
    } else {
        return Err(SuiteError::Unknown(name.to_string()));
    };
    Ok(Suite {
        name: name.to_string(),
        pogema: None,
        instances,
    })
}

/// A step budget for an N×N map: POGEMA's 128 up to 32, then four steps a row.
fn budget(size: u16) -> u32 {
    128.max(4 * u32::from(size))
}

/// `random-N` / `maze-N`: 16 maps for each of 4, 8, 16, 32 agents (those that fit in a
/// sixth of the cells), density 0.2 (random) or 0.3 walls (maze), seeds 0..16.
fn generated(kind: MapKind, size: u16) -> Vec<Instance> {
    let cells = usize::from(size) * usize::from(size);
    let (label, density) = match kind {
        MapKind::Random => ("random", 0.2),
        MapKind::Maze => ("maze", 0.3),
    };
    let mut out = Vec::new();
    for agents in [4, 8, 16, 32].into_iter().filter(|&a| a * 6 <= cells) {
        for seed in 0..16u64 {
            let spec = GenSpec {
                kind,
                width: size,
                height: size,
                density,
                agents,
                seed,
                max_steps: budget(size),
            };
            if let Ok(i) = generate::instance(&spec, format!("{label}-{size}-a{agents}-s{seed}")) {
                out.push(i);
            }
        }
    }
    out
}

/// The paper's dynamic protocol: 20×20, 40×40 and 80×80 random maps (densities 0, 0.1,
/// 0.2), 8, 16, 32 and 64 agents; a quarter or a half of the agents (drawn by the
/// seed) get a new goal at step 15, 30 or 50 (by map size), drawn among the free cells
/// of the map's largest component that are nobody's goal. Four maps per combination:
/// 288 episodes; budgets 128, 256 and 512 steps.
pub fn dynamic() -> Vec<Instance> {
    let mut out = Vec::new();
    for (size, change_at, steps) in [(20u16, 15u32, 128u32), (40, 30, 256), (80, 50, 512)] {
        for density in [0.0, 0.1, 0.2] {
            for agents in [8usize, 16, 32, 64] {
                for (quarters, label) in [(1usize, "q1-4"), (2, "q1-2")] {
                    for m in 0..4u64 {
                        let seed = 1000 * u64::from(size) + 100 * (density * 10.0) as u64 + m;
                        let spec = GenSpec {
                            kind: MapKind::Random,
                            width: size,
                            height: size,
                            density,
                            agents,
                            seed,
                            max_steps: steps,
                        };
                        let name = format!("dynamic-{size}-d{density}-a{agents}-{label}-m{m}");
                        let Ok(base) = generate::instance(&spec, name.clone()) else {
                            continue;
                        };
                        let changed = agents * quarters / 4;
                        if let Some(i) = with_changes(&base, changed, change_at, seed) {
                            out.push(i);
                        }
                    }
                }
            }
        }
    }
    out
}

/// `base` with `changed` agents (drawn by `seed`) given new goals at step `at`.
fn with_changes(base: &Instance, changed: usize, at: u32, seed: u64) -> Option<Instance> {
    let grid = base.grid();
    let components = Components::new(grid);
    let home = components.of(base.starts()[0]);
    let mut rng = generate::rng(seed, 2);
    let mut who: Vec<usize> = (0..base.agents()).collect();
    who.shuffle(&mut rng);
    who.truncate(changed);
    who.sort_unstable();
    let mut taken: Vec<Pos> = base.goals().to_vec();
    let mut cells: Vec<Pos> = grid
        .free_cells()
        .filter(|&p| components.of(p) == home && !taken.contains(&p))
        .collect();
    cells.shuffle(&mut rng);
    let mut changes = Vec::with_capacity(changed);
    for &a in &who {
        let goal = cells.pop()?;
        taken.push(goal);
        changes.push(GoalChange {
            step: at,
            agent: AgentId(a as u32),
            goal,
        });
    }
    Instance::with_goal_changes(
        base.name(),
        grid.clone(),
        base.starts().to_vec(),
        base.goals().to_vec(),
        base.max_steps(),
        changes,
    )
    .ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::format::json::instance_to_string;

    #[test]
    fn built_in_suites_are_the_same_every_time() {
        let a = resolve("random-12", None).unwrap();
        let b = resolve("random-12", None).unwrap();
        assert_eq!(
            a.instances.len(),
            16 * 3,
            "4, 8 and 16 agents fit a 12×12 map"
        );
        for (x, y) in a.instances.iter().zip(&b.instances) {
            assert_eq!(instance_to_string(x), instance_to_string(y));
        }
        assert!(!resolve("maze-16", None).unwrap().instances.is_empty());
        assert!(matches!(
            resolve("random-x", None),
            Err(SuiteError::Unknown(_))
        ));
        assert!(matches!(
            resolve("pogema-random", None),
            Err(SuiteError::NoPogema(_))
        ));
    }

    #[test]
    fn the_dynamic_suite_changes_a_quarter_or_a_half_of_the_goals() {
        let suite = dynamic();
        assert_eq!(suite.len(), 3 * 3 * 4 * 2 * 4);
        for i in &suite {
            let n = i.agents();
            let changes = i.goal_changes();
            let quarter = i.name().contains("q1-4");
            assert_eq!(
                changes.len(),
                if quarter { n / 4 } else { n / 2 },
                "{}",
                i.name()
            );
            let at = match i.grid().width() {
                20 => 15,
                40 => 30,
                _ => 50,
            };
            assert!(changes.iter().all(|c| c.step == at));
            // New goals are free, distinct, and nobody's first goal.
            let mut all: Vec<Pos> = i.goals().to_vec();
            all.extend(changes.iter().map(|c| c.goal));
            let before = all.len();
            all.sort_unstable();
            all.dedup();
            assert_eq!(all.len(), before, "{}", i.name());
        }
    }
}
