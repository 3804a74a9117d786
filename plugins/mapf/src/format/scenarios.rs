//! A folder of MovingAI benchmark files: each `.scen` beside the `.map` its lines name.
//! The standard protocol makes one instance per scenario and agent count N: the
//! scenario's first N lines.

use super::movingai::{ScenEntry, check_scen, parse_map, parse_scen};
use super::{FileError, FormatError, read_text};
use crate::grid::Grid;
use crate::instance::Instance;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One `.scen` file with its map, checked against each other.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The scenario file's name without `.scen` (`random-32-32-20-even-1`).
    pub name: String,
    /// The scenario file.
    pub path: PathBuf,
    /// The map file its lines name, as found beside it.
    pub map: PathBuf,
    pub grid: Grid,
    pub entries: Vec<ScenEntry>,
}

impl Scenario {
    /// The instance of the first `agents` lines (named `SCEN-aN`); `None` where the
    /// scenario has fewer lines, an error where those agents share a start or a goal.
    pub fn instance(&self, agents: usize, max_steps: u32) -> Result<Option<Instance>, FileError> {
        let Some(lines) = self.entries.get(..agents) else {
            return Ok(None);
        };
        let starts = lines.iter().map(|e| e.start).collect();
        let goals = lines.iter().map(|e| e.goal).collect();
        let name = format!("{}-a{agents}", self.name);
        Instance::new(name, self.grid.clone(), starts, goals, max_steps)
            .map(Some)
            .map_err(|e| {
                FileError::new(
                    &self.path,
                    FormatError::bad(format_args!("its first {agents} agents"), e),
                )
            })
    }
}

/// Every `.scen` of `dir` (in name order) with its map; an error names the file and line.
pub fn read_scenarios(dir: &Path) -> Result<Vec<Scenario>, FileError> {
    let listing = std::fs::read_dir(dir).map_err(|e| FileError::new(dir, FormatError::Io(e)))?;
    let mut files: Vec<PathBuf> = listing
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "scen"))
        .collect();
    files.sort();
    let mut maps: BTreeMap<PathBuf, Grid> = BTreeMap::new();
    let mut out = Vec::with_capacity(files.len());
    for file in files {
        let entries = parse_scen(&read_text(&file)?).map_err(|e| FileError::new(&file, e))?;
        let first = entries
            .first()
            .ok_or_else(|| FileError::new(&file, FormatError::bad("line 2", "no agent lines")))?;
        let map = map_beside(&file, &first.map);
        if let Some(other) = entries.iter().find(|e| map_beside(&file, &e.map) != map) {
            let problem = format!("names map {:?}, the first line {:?}", other.map, first.map);
            let at = format!("line {}", other.line);
            return Err(FileError::new(&file, FormatError::bad(at, problem)));
        }
        if !maps.contains_key(&map) {
            let grid = parse_map(&read_text(&map)?).map_err(|e| FileError::new(&map, e))?;
            maps.insert(map.clone(), grid);
        }
        let grid = maps[&map].clone();
        check_scen(&grid, &entries).map_err(|e| FileError::new(&file, e))?;
        let name = file
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("scenario")
            .to_string();
        out.push(Scenario {
            name,
            path: file.clone(),
            map,
            grid,
            entries,
        });
    }
    Ok(out)
}

/// The map a scenario names, looked up beside the scenario (benchmark files name it
/// with or without a folder).
fn map_beside(scen: &Path, named: &str) -> PathBuf {
    let base = Path::new(named).file_name().unwrap_or(named.as_ref());
    scen.parent().unwrap_or(Path::new(".")).join(base)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn folder(files: &[(&str, &str)]) -> PathBuf {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("dtzoo-scen-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, text) in files {
            std::fs::write(dir.join(name), text).unwrap();
        }
        dir
    }

    const MAP: &str = "type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n";

    #[test]
    fn a_scenario_gives_its_first_n_agents() {
        let scen = "version 1\n0\tm.map\t4\t3\t0\t0\t3\t2\t5\n0\tmaps/m.map\t4\t3\t3\t0\t0\t2\t5\n";
        let dir = folder(&[("m.map", MAP), ("m-1.scen", scen)]);
        let all = read_scenarios(&dir).unwrap();
        assert_eq!(all.len(), 1);
        let one = all[0].instance(1, 32).unwrap().unwrap();
        assert_eq!(one.name(), "m-1-a1");
        assert_eq!(one.agents(), 1);
        assert_eq!(all[0].instance(2, 32).unwrap().unwrap().agents(), 2);
        assert!(all[0].instance(3, 32).unwrap().is_none());
        std::fs::remove_dir_all(dir).unwrap();
        let twice = "version 1\n0\tm.map\t4\t3\t0\t0\t3\t2\t5\n0\tm.map\t4\t3\t0\t0\t0\t2\t5\n";
        let dir = folder(&[("m.map", MAP), ("twice.scen", twice)]);
        let e = read_scenarios(&dir).unwrap()[0]
            .instance(2, 32)
            .unwrap_err();
        assert!(e.to_string().contains("twice.scen"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_broken_scenario_names_its_file_and_line() {
        let cases = [
            ("versio 1\n", "line 1"),
            (
                "version 1\n0\tm.map\t4\t3\t0\t0\t3\t2\n",
                "line 2: 8 fields",
            ),
            (
                "version 1\nx\tm.map\t4\t3\t0\t0\t3\t2\t5\n",
                "line 2: bucket",
            ),
            (
                "version 1\n\n0\tm.map\t4\t3\t1\t1\t3\t2\t5\n",
                "line 3: the start",
            ),
            (
                "version 1\n0\tm.map\t5\t3\t0\t0\t3\t2\t5\n",
                "line 2: for a 5x3 map",
            ),
        ];
        for (text, expected) in cases {
            let dir = folder(&[("m.map", MAP), ("bad.scen", text)]);
            let e = read_scenarios(&dir).unwrap_err().to_string();
            assert!(e.contains("bad.scen") && e.contains(expected), "{e}");
            std::fs::remove_dir_all(dir).unwrap();
        }
        let dir = folder(&[("bad.scen", "version 1\n0\tgone.map\t4\t3\t0\t0\t3\t2\t5\n")]);
        let e = read_scenarios(&dir).unwrap_err().to_string();
        assert!(e.contains("gone.map"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
