//! Paths as the high level keeps them, and the table of where the other agents are.

use dtzoo_mapf::hash::FastMap;

/// Cells by time; the agent stays on the last cell after the path ends.
pub type Path = Vec<u32>;

#[inline]
pub fn at(path: &[u32], t: usize) -> u32 {
    path[t.min(path.len() - 1)]
}

/// The cost of a path in the standard convention: its length in moves, the final
/// stay excluded (paths are kept without trailing waits on the goal).
pub fn cost(path: &[u32]) -> u64 {
    (path.len() - 1) as u64
}

/// Where the other agents are: counts of agents per (cell, time), moves per
/// (from, to, time), and the cells where agents stay for good from some time on.
/// The low level breaks ties between equally short paths by fewest conflicts with it.
#[derive(Debug, Default)]
pub struct ConflictTable {
    cells: FastMap<(u32, u32), u16>,
    moves: FastMap<(u32, u32, u32), u16>,
    parked: FastMap<u32, u32>,
}

impl ConflictTable {
    pub fn new<'a>(paths: impl Iterator<Item = &'a Path>) -> ConflictTable {
        let paths: Vec<&Path> = paths.collect();
        // Sized once: growing the maps cost as much as filling them.
        let entries = paths.iter().map(|p| p.len()).sum();
        let mut table = ConflictTable {
            cells: FastMap::with_capacity_and_hasher(entries, Default::default()),
            moves: FastMap::with_capacity_and_hasher(entries, Default::default()),
            parked: FastMap::with_capacity_and_hasher(paths.len(), Default::default()),
        };
        for path in paths {
            for t in 0..path.len() {
                *table.cells.entry((path[t], t as u32)).or_default() += 1;
                if t > 0 && path[t - 1] != path[t] {
                    *table
                        .moves
                        .entry((path[t - 1], path[t], t as u32))
                        .or_default() += 1;
                }
            }
            let last = path.len() as u32 - 1;
            let e = table.parked.entry(path[last as usize]).or_insert(last);
            *e = (*e).min(last);
        }
        table
    }

    /// Conflicts of moving from `from` to `to`, arriving at `t`.
    #[inline]
    pub fn conflicts(&self, from: u32, to: u32, t: u32) -> u32 {
        if self.cells.is_empty() && self.parked.is_empty() {
            return 0;
        }
        let mut n = u32::from(self.cells.get(&(to, t)).copied().unwrap_or(0));
        if self.parked.get(&to).is_some_and(|&since| t > since) {
            n += 1;
        }
        if from != to {
            n += u32::from(self.moves.get(&(to, from, t)).copied().unwrap_or(0));
        }
        n
    }
}
