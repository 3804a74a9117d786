//! POGEMA's MAPF benchmark, built in: its five suites' maps (datasets/pogema, embedded)
//! with the agents placed exactly as POGEMA 1.4.0 places them, in the order of the file
//! names `pogema_export.py` writes. Each suite's counts, seeds and step budget are its
//! configuration's (`datasets/pogema/*-config.yaml`).

use super::{SuiteError, SuiteSpec};
use dtzoo_mapf::Instance;
use dtzoo_mapf::format::pogema::parse_maps;
use std::ops::Range;

/// One of POGEMA's suites.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    Random,
    Mazes,
    Warehouse,
    MovingAi,
    Puzzles,
}

impl Which {
    pub const ALL: [Which; 5] = [
        Which::Random,
        Which::Mazes,
        Which::Warehouse,
        Which::MovingAi,
        Which::Puzzles,
    ];

    pub fn from_suite(base: &str) -> Option<Which> {
        Which::ALL.into_iter().find(|w| w.suite() == base)
    }

    /// The name of the published baselines' suite (`random`, `mazes`, …).
    pub fn name(self) -> &'static str {
        match self {
            Which::Random => "random",
            Which::Mazes => "mazes",
            Which::Warehouse => "warehouse",
            Which::MovingAi => "movingai",
            Which::Puzzles => "puzzles",
        }
    }

    /// The built-in suite's name (`pogema-random`, …).
    pub fn suite(self) -> &'static str {
        match self {
            Which::Random => "pogema-random",
            Which::Mazes => "pogema-mazes",
            Which::Warehouse => "pogema-warehouse",
            Which::MovingAi => "pogema-movingai",
            Which::Puzzles => "pogema-puzzles",
        }
    }

    /// The agent counts of the suite's configuration.
    pub fn agents(self) -> &'static [usize] {
        match self {
            Which::Random | Which::Mazes => &[8, 16, 24, 32, 48, 64],
            Which::Warehouse => &[32, 64, 96, 128, 160, 192],
            Which::MovingAi => &[64, 128, 192, 256],
            Which::Puzzles => &[2, 3, 4],
        }
    }

    /// The placement seeds: one (0) for suites of many maps, several for few maps.
    pub fn seeds(self) -> Range<u64> {
        match self {
            Which::Random | Which::Mazes | Which::MovingAi => 0..1,
            Which::Warehouse => 0..128,
            Which::Puzzles => 0..10,
        }
    }

    /// The episode's step budget (`max_episode_steps`).
    pub fn steps(self) -> u32 {
        match self {
            Which::MovingAi => 256,
            _ => 128,
        }
    }

    fn maps_file(self) -> &'static str {
        match self {
            Which::Random => include_str!("../../../datasets/pogema/random-maps.yaml"),
            Which::Mazes => include_str!("../../../datasets/pogema/mazes-maps.yaml"),
            Which::Warehouse => include_str!("../../../datasets/pogema/warehouse-maps.yaml"),
            Which::MovingAi => include_str!("../../../datasets/pogema/movingai-maps.yaml"),
            Which::Puzzles => include_str!("../../../datasets/pogema/puzzles-maps.yaml"),
        }
    }

    /// An instance's name: `pogema_export.py`'s, with `-sSEED` where a suite has seeds.
    fn instance_name(self, map: &str, seed: u64, agents: usize) -> String {
        if self.seeds().end > 1 {
            format!("{map}-s{seed}-a{agents}")
        } else {
            format!("{map}-a{agents}")
        }
    }
}

/// The suite's instances: the first `spec.maps` placements (maps by name, each map's
/// seeds in order), each with the agent counts asked for (all by default).
pub fn instances(which: Which, spec: &SuiteSpec) -> Result<Vec<Instance>, SuiteError> {
    let all = which.agents();
    let counts = spec.counts(all);
    if counts.is_empty()
        || spec
            .agents
            .as_ref()
            .is_some_and(|a| a.len() != counts.len())
    {
        return Err(SuiteError::Pick(
            spec.to_string(),
            format!("{} has {all:?} agents", which.suite()),
        ));
    }
    let mut maps = parse_maps(which.maps_file())
        .map_err(|e| SuiteError::Instance(format!("the embedded POGEMA maps: {e}")))?;
    maps.sort_by(|a, b| a.name.cmp(&b.name));
    let placements = maps
        .iter()
        .flat_map(|map| which.seeds().map(move |seed| (map, seed)))
        .take(spec.maps.unwrap_or(usize::MAX));
    let mut out = Vec::new();
    for (map, seed) in placements {
        for &n in &counts {
            // POGEMA cannot place them either: its exporter skips the pair too.
            let Ok((starts, goals)) = map.place(n, seed) else {
                continue;
            };
            let name = which.instance_name(&map.name, seed, n);
            let instance = Instance::new(name, map.grid.clone(), starts, goals, which.steps())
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
        for (which, maps) in [
            (Which::Random, 128),
            (Which::Mazes, 128),
            (Which::Warehouse, 128),
            (Which::MovingAi, 128),
            (Which::Puzzles, 160),
        ] {
            let all = instances(which, &"x".parse().unwrap()).unwrap();
            assert_eq!(all.len(), maps * which.agents().len(), "{which:?}");
            assert!(all.iter().all(|i| i.max_steps() == which.steps()));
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
        let seeds = instances(Which::Warehouse, &"x:2:a32".parse().unwrap()).unwrap();
        let names: Vec<&str> = seeds.iter().map(|i| i.name()).collect();
        assert_eq!(names, ["wfi_warehouse-s0-a32", "wfi_warehouse-s1-a32"]);
    }

    /// The counts, seeds and budgets above are the shipped configurations' own.
    #[test]
    fn each_suite_is_its_configuration() {
        for which in Which::ALL {
            let text = match which {
                Which::Random => include_str!("../../../datasets/pogema/random-config.yaml"),
                Which::Mazes => include_str!("../../../datasets/pogema/mazes-config.yaml"),
                Which::Warehouse => {
                    include_str!("../../../datasets/pogema/warehouse-config.yaml")
                }
                Which::MovingAi => include_str!("../../../datasets/pogema/movingai-config.yaml"),
                Which::Puzzles => include_str!("../../../datasets/pogema/puzzles-config.yaml"),
            };
            let list = |key: &str| -> Vec<u64> {
                let after = &text[text.find(key).expect(key) + key.len()..];
                let body = &after[after.find('[').unwrap() + 1..after.find(']').unwrap()];
                body.split(',').map(|v| v.trim().parse().unwrap()).collect()
            };
            let agents: Vec<u64> = which.agents().iter().map(|&n| n as u64).collect();
            assert_eq!(list("num_agents:"), agents, "{which:?}");
            let seeds: Vec<u64> = which.seeds().collect();
            if seeds.len() > 1 {
                assert_eq!(list("seed:"), seeds, "{which:?}");
            } else {
                assert!(text.contains("  seed: 0\n"), "{which:?}");
            }
            let steps = format!("max_episode_steps: {}\n", which.steps());
            assert!(text.contains(&steps), "{which:?}");
        }
    }
}
