//! Map and instance generators, deterministic for a seed on every platform (ChaCha8).

mod maze;
pub mod numpy;
mod placement;
mod pogema;
mod random;
mod ranks;

pub use maze::maze_grid;
pub use placement::{PlacementError, place_agents, place_agents_near};
pub use pogema::{Marks, pogema_marked_placement, pogema_placement, pogema_random_grid};
pub use random::random_grid;

use crate::grid::Grid;
use crate::instance::Instance;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The kind of map to generate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapKind {
    /// Independent obstacles with probability `density` (POGEMA's random maps).
    Random,
    /// Corridors one cell wide between walls, with loops (POGEMA's Mazes maps);
    /// `density` is the target share of wall cells.
    Maze,
}

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct GenSpec {
    pub kind: MapKind,
    pub width: u16,
    pub height: u16,
    pub density: f64,
    pub agents: usize,
    pub seed: u64,
    pub max_steps: u32,
}

/// The generator's random source for a seed: one stream for the map, one for placement,
/// so that a map does not change with the number of agents placed on it.
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// The grid of a spec.
pub fn grid(spec: &GenSpec) -> Grid {
    let mut map_rng = rng(spec.seed, 0);
    match spec.kind {
        MapKind::Random => random_grid(spec.width, spec.height, spec.density, &mut map_rng),
        MapKind::Maze => maze_grid(spec.width, spec.height, spec.density, &mut map_rng),
    }
}

/// A whole instance: the map, then starts and goals placed on it.
pub fn instance(spec: &GenSpec, name: impl Into<String>) -> Result<Instance, PlacementError> {
    let grid = grid(spec);
    let mut place_rng = rng(spec.seed, 1);
    let (starts, goals) = place_agents(&grid, spec.agents, &mut place_rng)?;
    Instance::new(name, grid, starts, goals, spec.max_steps).map_err(PlacementError::Invalid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::json::instance_to_string;

    fn spec(kind: MapKind, seed: u64) -> GenSpec {
        GenSpec {
            kind,
            width: 17,
            height: 11,
            density: 0.3,
            agents: 12,
            seed,
            max_steps: 64,
        }
    }

    #[test]
    fn same_seed_same_instance() {
        for kind in [MapKind::Random, MapKind::Maze] {
            let a = instance(&spec(kind, 7), "a").unwrap();
            let b = instance(&spec(kind, 7), "a").unwrap();
            let c = instance(&spec(kind, 8), "a").unwrap();
            assert_eq!(a, b);
            assert_ne!(a, c);
            assert_eq!((a.grid().width(), a.grid().height()), (17, 11));
        }
    }

    /// Pins the generator's output: a change here changes every recipe's data.
    #[test]
    fn generator_output_is_pinned() {
        let mut s = spec(MapKind::Random, 42);
        s.width = 8;
        s.height = 5;
        s.agents = 2;
        let text = instance_to_string(&instance(&s, "pin").unwrap());
        let grid: Vec<&str> = text
            .lines()
            .skip(3)
            .take(5)
            .map(|l| l.trim().trim_matches(&['"', ','][..]))
            .collect();
        assert_eq!(
            grid,
            include_str!("pinned-random-42.txt")
                .lines()
                .collect::<Vec<_>>()
        );
    }
}
