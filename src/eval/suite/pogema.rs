//! POGEMA's benchmark, built in: its 128 Random and 128 Mazes maps (datasets/pogema,
//! embedded) with the agents placed exactly as POGEMA 1.4.0 places them (seed 0, 128
//! steps), in the order of the file names `pogema_export.py` writes.

use super::{SuiteError, SuiteSpec};
use dtzoo_mapf::Instance;
use dtzoo_mapf::format::pogema::parse_maps;
use dtzoo_mapf::generate::pogema_placement;

/// The agent counts of POGEMA's benchmark.
pub const AGENTS: [usize; 6] = [8, 16, 24, 32, 48, 64];
/// The placement seed and step budget of POGEMA's benchmark runs.
pub const SEED: u64 = 0;
pub const STEPS: u32 = 128;

/// One of the two suites.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    Random,
    Mazes,
}

impl Which {
    pub fn from_suite(base: &str) -> Option<Which> {
        match base {
            "pogema-random" => Some(Which::Random),
            "pogema-mazes" => Some(Which::Mazes),
            _ => None,
        }
    }

    /// The name of the published baselines' suite (`random`, `mazes`).
    pub fn name(self) -> &'static str {
        match self {
            Which::Random => "random",
            Which::Mazes => "mazes",
        }
    }

    fn maps_file(self) -> &'static str {
        match self {
            Which::Random => include_str!("../../../datasets/pogema/random-maps.yaml"),
            Which::Mazes => include_str!("../../../datasets/pogema/mazes-maps.yaml"),
        }
    }
}

/// The suite's instances: the first `spec.maps` maps by name, each with the agent
/// counts asked for (all six by default).
pub fn instances(which: Which, spec: &SuiteSpec) -> Result<Vec<Instance>, SuiteError> {
    let counts = spec.counts(&AGENTS);
    if counts.is_empty()
        || spec
            .agents
            .as_ref()
            .is_some_and(|a| a.len() != counts.len())
    {
        return Err(SuiteError::Pick(
            spec.to_string(),
            format!("POGEMA's benchmark has {AGENTS:?} agents"),
        ));
    }
    let mut maps = parse_maps(which.maps_file())
        .map_err(|e| SuiteError::Instance(format!("the embedded POGEMA maps: {e}")))?;
    maps.sort_by(|a, b| a.name.cmp(&b.name));
    maps.truncate(spec.maps.unwrap_or(usize::MAX));
    let mut out = Vec::with_capacity(maps.len() * counts.len());
    for map in &maps {
        for &n in &counts {
            // POGEMA cannot place them either: its exporter skips the pair too.
            let Ok((starts, goals)) = pogema_placement(&map.grid, n, SEED) else {
                continue;
            };
            let name = format!("{}-a{n}", map.name);
            let instance = Instance::new(name, map.grid.clone(), starts, goals, STEPS)
                .map_err(|e| SuiteError::Instance(e.to_string()))?;
            out.push(instance);
        }
    }
    // The order of the exported files, so that episode i is the same episode as before.
    out.sort_by(|a, b| a.name().cmp(b.name()));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_whole_benchmark_is_built_in() {
        for which in [Which::Random, Which::Mazes] {
            let all = instances(which, &"x".parse().unwrap()).unwrap();
            assert_eq!(all.len(), 128 * 6, "{which:?}");
            assert!(all.iter().all(|i| i.max_steps() == STEPS));
        }
        let some = instances(Which::Mazes, &"x:3:a8,64".parse().unwrap()).unwrap();
        let names: Vec<&str> = some.iter().map(|i| i.name()).collect();
        assert_eq!(
            names[..2],
            [
                "validation-mazes-seed-000-a64",
                "validation-mazes-seed-000-a8"
            ]
        );
        assert_eq!(some.len(), 6);
        assert!(instances(Which::Random, &"x:a9".parse().unwrap()).is_err());
    }
}
