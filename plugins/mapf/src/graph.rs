//! A grid as solvers want it: free cells numbered 0.., neighbour lists, distances.

use crate::grid::Grid;
use crate::pos::Pos;
use std::collections::VecDeque;

/// The free cells of a grid and their 4-neighbours, numbered densely for array-indexed
/// solver state. Neighbours are listed in action order (up, down, left, right).
#[derive(Debug, Clone)]
pub struct CellGraph {
    width: u16,
    /// Grid index → cell id, or `NONE` for obstacles.
    ids: Vec<u32>,
    positions: Vec<Pos>,
    /// Neighbours of cell c: `adjacency[offsets[c]..offsets[c + 1]]`.
    offsets: Vec<u32>,
    adjacency: Vec<u32>,
}

impl CellGraph {
    pub const NONE: u32 = u32::MAX;

    pub fn new(grid: &Grid) -> CellGraph {
        let mut ids = vec![Self::NONE; grid.cells()];
        let positions: Vec<Pos> = grid.free_cells().collect();
        for (id, &p) in positions.iter().enumerate() {
            ids[grid.index(p)] = id as u32;
        }
        let mut offsets = Vec::with_capacity(positions.len() + 1);
        let mut adjacency = Vec::with_capacity(positions.len() * 4);
        offsets.push(0);
        for &p in &positions {
            adjacency.extend(grid.neighbours(p).map(|q| ids[grid.index(q)]));
            offsets.push(adjacency.len() as u32);
        }
        CellGraph {
            width: grid.width(),
            ids,
            positions,
            offsets,
            adjacency,
        }
    }

    /// Number of free cells.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The id of a free cell, `None` for obstacles and cells off the map.
    pub fn id(&self, p: Pos) -> Option<u32> {
        if p.col >= self.width {
            return None;
        }
        let i = usize::from(p.row) * usize::from(self.width) + usize::from(p.col);
        self.ids.get(i).copied().filter(|&id| id != Self::NONE)
    }

    pub fn pos(&self, id: u32) -> Pos {
        self.positions[id as usize]
    }

    #[inline]
    pub fn neighbours(&self, id: u32) -> &[u32] {
        let (a, b) = (self.offsets[id as usize], self.offsets[id as usize + 1]);
        &self.adjacency[a as usize..b as usize]
    }

    pub fn degree(&self, id: u32) -> usize {
        self.neighbours(id).len()
    }

    /// Breadth-first distances from every cell to `target` (`u32::MAX`: unreachable).
    pub fn distances_to(&self, target: u32) -> Vec<u32> {
        let mut dist = vec![u32::MAX; self.len()];
        let mut queue = VecDeque::with_capacity(self.len());
        dist[target as usize] = 0;
        queue.push_back(target);
        while let Some(c) = queue.pop_front() {
            let d = dist[c as usize] + 1;
            for &n in self.neighbours(c) {
                if dist[n as usize] == u32::MAX {
                    dist[n as usize] = d;
                    queue.push_back(n);
                }
            }
        }
        dist
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_free_cells_and_links_neighbours() {
        let g = Grid::from_rows(&["..#", "...", "#.."]).unwrap();
        let cg = CellGraph::new(&g);
        assert_eq!(cg.len(), 7);
        let centre = cg.id(Pos::new(1, 1)).unwrap();
        let around: Vec<Pos> = cg.neighbours(centre).iter().map(|&c| cg.pos(c)).collect();
        assert_eq!(
            around,
            vec![
                Pos::new(0, 1),
                Pos::new(2, 1),
                Pos::new(1, 0),
                Pos::new(1, 2)
            ]
        );
        assert_eq!(cg.id(Pos::new(0, 2)), None);
        let d = cg.distances_to(cg.id(Pos::new(2, 2)).unwrap());
        assert_eq!(d[cg.id(Pos::new(0, 0)).unwrap() as usize], 4);
    }
}

/// An instance as solvers hold it: its cell graph, starts and goals as cell ids, and
/// every agent's distances to its goal.
#[derive(Debug, Clone)]
pub struct Problem {
    pub graph: CellGraph,
    pub starts: Vec<u32>,
    pub goals: Vec<u32>,
    /// `dist[i][c]`: moves from cell c to agent i's goal.
    pub dist: Vec<Vec<u32>>,
}

impl Problem {
    pub fn new(instance: &crate::Instance) -> Problem {
        let graph = CellGraph::new(instance.grid());
        let id = |p: &Pos| graph.id(*p).expect("instances start and end on free cells");
        let starts: Vec<u32> = instance.starts().iter().map(id).collect();
        let goals: Vec<u32> = instance.goals().iter().map(id).collect();
        let dist = goals.iter().map(|&g| graph.distances_to(g)).collect();
        Problem {
            graph,
            starts,
            goals,
            dist,
        }
    }

    /// Cell paths as positions, each without its trailing waits (an agent stays on its
    /// last cell anyway).
    pub fn positions(&self, paths: impl IntoIterator<Item = Vec<u32>>) -> Vec<Vec<Pos>> {
        paths
            .into_iter()
            .map(|mut path| {
                trim_trailing_waits(&mut path);
                path.into_iter().map(|c| self.pos(c)).collect()
            })
            .collect()
    }

    pub fn pos(&self, cell: u32) -> Pos {
        self.graph.pos(cell)
    }

    /// The solution made of cell paths, with its standard costs.
    pub fn solution(
        &self,
        expert: &str,
        paths: impl IntoIterator<Item = Vec<u32>>,
        runtime_ms: f64,
    ) -> crate::Solution {
        let goals: Vec<Pos> = self.goals.iter().map(|&g| self.pos(g)).collect();
        crate::Solution::from_paths(expert, self.positions(paths), &goals, runtime_ms)
    }
}

/// Drops repeats of the last cell from the end of a path.
pub fn trim_trailing_waits<T: PartialEq>(path: &mut Vec<T>) {
    while path.len() > 1 && path[path.len() - 2] == path[path.len() - 1] {
        path.pop();
    }
}
