//! Evaluation suites: a folder of instance files or of MovingAI scenarios, generated
//! built-ins, POGEMA's benchmark (built in, placed as POGEMA places it), and the
//! paper's dynamic protocol (goals that change during the episode).

pub mod dynamic;
pub mod generated;
pub mod movingai;
pub mod pogema;
mod spec;

pub use spec::SuiteSpec;

use dtzoo_mapf::Instance;
use dtzoo_mapf::format::json::read_instance;
use dtzoo_mapf::generate::MapKind;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SuiteError {
    #[error("{0}: {1}")]
    Folder(PathBuf, String),
    #[error("{0}: no instance files (*.json) and no MovingAI scenarios (*.scen)")]
    Empty(PathBuf),
    #[error("{0}")]
    Instance(String),
    #[error("suite `{0}`: {1}")]
    Pick(String, String),
    #[error(
        "unknown suite `{0}`: a folder of instance files or MovingAI scenarios, random-N, maze-N, pogema-random, pogema-mazes, pogema-warehouse, pogema-movingai, pogema-puzzles or dynamic (each with :N maps and :aN,M agents)"
    )]
    Unknown(String),
}

/// A named set of instances.
#[derive(Debug, Clone)]
pub struct Suite {
    /// What the user named (a built-in's name, or the folder as given).
    pub name: String,
    /// The POGEMA suite's name (`random`, `mazes`, `warehouse`, `movingai`, `puzzles`)
    /// when these are POGEMA's benchmark instances: published baselines exist for them.
    pub pogema: Option<String>,
    pub instances: Vec<Instance>,
}

/// Reads every `*.json` of `dir`, in name order.
pub fn read_folder(dir: &Path) -> Result<Vec<Instance>, SuiteError> {
    let files = files(dir, "json")?;
    if files.is_empty() {
        return Err(SuiteError::Empty(dir.to_path_buf()));
    }
    files
        .iter()
        .map(|f| read_instance(f).map_err(|e| SuiteError::Instance(e.to_string())))
        .collect()
}

fn files(dir: &Path, extension: &str) -> Result<Vec<PathBuf>, SuiteError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| SuiteError::Folder(dir.to_path_buf(), e.to_string()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == extension))
        .collect();
    files.sort();
    Ok(files)
}

/// The suite `spec` names: an existing folder, or a built-in.
pub fn resolve(spec: &SuiteSpec) -> Result<Suite, SuiteError> {
    let name = spec.to_string();
    let unknown = || SuiteError::Unknown(spec.base.clone());
    let mut pogema_name = None;
    let path = Path::new(&spec.base);
    let instances = if path.is_dir() {
        if !files(path, "scen")?.is_empty() {
            movingai::instances(path, spec)?
        } else if spec.maps.is_some() {
            let why = "a folder of instance files takes agent counts (`:aN`) only".to_string();
            return Err(SuiteError::Pick(name, why));
        } else {
            let all = read_folder(path)?;
            all.into_iter().filter(|i| spec.wants(i.agents())).collect()
        }
    } else if let Some(which) = pogema::Which::from_suite(&spec.base) {
        pogema_name = Some(which.name().to_string());
        pogema::instances(which, spec)?
    } else if spec.base == "dynamic" {
        dynamic::instances(spec)
    } else {
        let (kind, size) = spec.base.split_once('-').ok_or_else(unknown)?;
        let kind = match kind {
            "random" => MapKind::Random,
            "maze" => MapKind::Maze,
            _ => return Err(unknown()),
        };
        let size: u16 = size
            .parse()
            .ok()
            .filter(|s| (8..=256).contains(s))
            .ok_or_else(unknown)?;
        generated::instances(kind, size, spec)
    };
    if instances.is_empty() {
        return Err(SuiteError::Pick(
            name,
            "no instance has the agent counts asked for".into(),
        ));
    }
    Ok(Suite {
        name,
        pogema: pogema_name,
        instances,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::Pos;
    use dtzoo_mapf::format::json::instance_to_string;

    fn suite(name: &str) -> Result<Suite, SuiteError> {
        resolve(&name.parse().map_err(SuiteError::Instance)?)
    }

    #[test]
    fn built_in_suites_are_the_same_every_time() {
        let a = suite("random-12").unwrap();
        let b = suite("random-12").unwrap();
        assert_eq!(
            a.instances.len(),
            16 * 3,
            "4, 8 and 16 agents fit a 12×12 map"
        );
        for (x, y) in a.instances.iter().zip(&b.instances) {
            assert_eq!(instance_to_string(x), instance_to_string(y));
        }
        assert!(!suite("maze-16").unwrap().instances.is_empty());
        assert!(matches!(suite("random-x"), Err(SuiteError::Unknown(_))));
        let pogema = suite("pogema-random:a32").unwrap();
        assert_eq!(pogema.instances.len(), 128);
        assert_eq!(pogema.pogema.as_deref(), Some("random"));
        assert_eq!(suite("random-12:2:a4,8").unwrap().instances.len(), 4);
        assert!(matches!(suite("random-12:a5"), Err(SuiteError::Pick(..))));
    }

    #[test]
    fn the_dynamic_suite_changes_a_quarter_or_a_half_of_the_goals() {
        let small = suite("dynamic:4").unwrap().instances;
        assert_eq!(small.len(), 3 * 3 * 4 * 2 * 4);
        let full = suite("dynamic").unwrap().instances;
        assert_eq!(
            full.len(),
            2 * 720,
            "the paper's 720 environments per fraction"
        );
        // The first four maps of each combination are `dynamic:4`'s.
        let names: Vec<&str> = full.iter().map(|i| i.name()).collect();
        assert!(small.iter().all(|i| names.contains(&i.name())));
        for i in &full {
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
