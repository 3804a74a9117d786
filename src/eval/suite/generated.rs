//! `random-N` and `maze-N`: maps dtzoo generates (16 seeds for each of 4, 8, 16, 32
//! agents, those that fit in a sixth of the cells).

use super::SuiteSpec;
use dtzoo_mapf::Instance;
use dtzoo_mapf::generate::{self, GenSpec, MapKind};

/// The agent counts of the generated suites.
pub const AGENTS: [usize; 4] = [4, 8, 16, 32];
/// Seeds (maps) per agent count.
pub const MAPS: usize = 16;

/// A step budget for an N×N map: POGEMA's 128 up to 32, then four steps a row.
pub fn budget(size: u16) -> u32 {
    128.max(4 * u32::from(size))
}

/// Density 0.2 (random) or 0.3 walls (maze), seeds 0.., as `spec` picks.
pub fn instances(kind: MapKind, size: u16, spec: &SuiteSpec) -> Vec<Instance> {
    let cells = usize::from(size) * usize::from(size);
    let (label, density) = match kind {
        MapKind::Random => ("random", 0.2),
        MapKind::Maze => ("maze", 0.3),
    };
    let mut out = Vec::new();
    for agents in spec.counts(&AGENTS).into_iter().filter(|&a| a * 6 <= cells) {
        for seed in 0..spec.maps.unwrap_or(MAPS) as u64 {
            let gen_spec = GenSpec {
                kind,
                width: size,
                height: size,
                density,
                agents,
                seed,
                max_steps: budget(size),
            };
            let name = format!("{label}-{size}-a{agents}-s{seed}");
            if let Ok(i) = generate::instance(&gen_spec, name) {
                out.push(i);
            }
        }
    }
    out
}
