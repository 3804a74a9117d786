//! Breadth-first distances and connected components of a grid.

use crate::grid::Grid;
use crate::pos::Pos;
use std::collections::VecDeque;

/// Shortest-path distances (in moves) from every cell to one target cell.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DistanceField {
    target: Pos,
    width: u16,
    dist: Vec<u32>,
}

impl DistanceField {
    /// Unreachable cells, obstacles included, have this distance.
    pub const UNREACHABLE: u32 = u32::MAX;

    /// Distances to `target` by breadth-first search over the free cells.
    pub fn new(grid: &Grid, target: Pos) -> DistanceField {
        let mut dist = vec![Self::UNREACHABLE; grid.cells()];
        if grid.is_free(target) {
            let mut queue = VecDeque::with_capacity(grid.cells().min(1 << 16));
            dist[grid.index(target)] = 0;
            queue.push_back(target);
            while let Some(p) = queue.pop_front() {
                let d = dist[grid.index(p)] + 1;
                for q in grid.neighbours(p) {
                    let slot = &mut dist[grid.index(q)];
                    if *slot == Self::UNREACHABLE {
                        *slot = d;
                        queue.push_back(q);
                    }
                }
            }
        }
        DistanceField {
            target,
            width: grid.width(),
            dist,
        }
    }

    pub fn target(&self) -> Pos {
        self.target
    }

    /// Moves from `p` to the target, `None` when unreachable or off the map.
    #[inline]
    pub fn get(&self, p: Pos) -> Option<u32> {
        if p.col >= self.width {
            return None;
        }
        let i = usize::from(p.row) * usize::from(self.width) + usize::from(p.col);
        self.dist
            .get(i)
            .copied()
            .filter(|&d| d != Self::UNREACHABLE)
    }
}

/// Labels of the connected components of the free cells.
#[derive(Debug, Clone)]
pub struct Components {
    width: u16,
    label: Vec<u32>,
    sizes: Vec<usize>,
}

impl Components {
    const NONE: u32 = u32::MAX;

    pub fn new(grid: &Grid) -> Components {
        let mut label = vec![Self::NONE; grid.cells()];
        let mut sizes = Vec::new();
        let mut queue = VecDeque::new();
        for start in grid.free_cells() {
            if label[grid.index(start)] != Self::NONE {
                continue;
            }
            let id = sizes.len() as u32;
            let mut size = 0;
            label[grid.index(start)] = id;
            queue.push_back(start);
            while let Some(p) = queue.pop_front() {
                size += 1;
                for q in grid.neighbours(p) {
                    let slot = &mut label[grid.index(q)];
                    if *slot == Self::NONE {
                        *slot = id;
                        queue.push_back(q);
                    }
                }
            }
            sizes.push(size);
        }
        Components {
            width: grid.width(),
            label,
            sizes,
        }
    }

    /// The component of a free cell, `None` for obstacles and cells off the map.
    pub fn of(&self, p: Pos) -> Option<u32> {
        if p.col >= self.width {
            return None;
        }
        let i = usize::from(p.row) * usize::from(self.width) + usize::from(p.col);
        self.label.get(i).copied().filter(|&l| l != Self::NONE)
    }

    /// Whether a path of free cells joins `a` and `b`.
    pub fn connected(&self, a: Pos, b: Pos) -> bool {
        matches!((self.of(a), self.of(b)), (Some(x), Some(y)) if x == y)
    }

    /// Number of free cells in component `id`.
    pub fn size(&self, id: u32) -> usize {
        self.sizes.get(id as usize).copied().unwrap_or(0)
    }

    pub fn count(&self) -> usize {
        self.sizes.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_go_around_walls() {
        let g = Grid::from_rows(&["...", "##.", "..."]).unwrap();
        let d = DistanceField::new(&g, Pos::new(2, 0));
        assert_eq!(d.get(Pos::new(2, 0)), Some(0));
        assert_eq!(d.get(Pos::new(0, 0)), Some(6));
        assert_eq!(d.get(Pos::new(1, 0)), None);
        assert_eq!(d.get(Pos::new(9, 9)), None);
    }

    #[test]
    fn components_split_by_walls() {
        let g = Grid::from_rows(&["..#..", "..#..", "..#.."]).unwrap();
        let c = Components::new(&g);
        assert_eq!(c.count(), 2);
        assert!(c.connected(Pos::new(0, 0), Pos::new(2, 1)));
        assert!(!c.connected(Pos::new(0, 0), Pos::new(0, 3)));
        assert!(!c.connected(Pos::new(0, 2), Pos::new(0, 2)));
        assert_eq!(c.size(c.of(Pos::new(0, 4)).unwrap()), 6);
    }
}
