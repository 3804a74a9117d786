//! The way round: an agent's cheapest way to its goal when each agent it sees costs
//! extra steps, as heuristic planes and a cost.
//!
//! The heuristic planes point along the map's shortest path, which an agent stuck
//! behind others (a head-on in a corridor, a jam at a gap) keeps pushing along. A
//! [`Detour`] searches again (Dijkstra from the goal) with every cell where an agent in
//! the agent's window stands costing `1 + penalty` moves instead of 1: the planes then
//! point round the agents where the way round is at most `penalty` moves longer, and
//! through them (where they may make way) where it is not or where none exists. Only
//! what the agent sees goes in: the map, which the heuristic planes already use, and
//! the agents in its window; its goal costs 1 also where someone stands on it. Two
//! refinements (both off unless asked): an agent on a *narrow* cell, one the map
//! leaves at most two ways out of (a corridor, a dead end), costs `narrow` times the
//! penalty, as it cannot step aside to let anyone by; and the planning agent may pass
//! cells it remembers agents resting on ([`super::Resting`]), seen or not. One scratch
//! space serves every call: planning allocates nothing once warm.

use crate::env::{in_window, window_cells, write_window};
use dtzoo_mapf::{Action, Components, Grid, Pos};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The moves more a seen agent's cell costs unless told otherwise (`eval
/// --detour-penalty`), chosen on the development maps (book/src/levers.md#detours).
pub const DEFAULT_PENALTY: u32 = 8;

/// Scratch space for the way round, for the agents of one map.
#[derive(Debug, Clone)]
pub struct Detour {
    grid: Grid,
    /// Per cell: the moves more it costs where an agent stands there (`penalty`, or
    /// `narrow × penalty` on a cell with at most two free neighbours).
    penalty: Vec<u32>,
    /// Per cell: the moves more it costs in this plan (an agent the planning agent
    /// sees or remembers stands there), else 0.
    extra: Vec<u32>,
    /// The cells marked in `extra` by the last plan.
    marked: Vec<usize>,
    /// Per cell: the cost of its cheapest way to the goal (`u32::MAX`: none).
    cost: Vec<u32>,
    /// The cells the last plan gave a cost.
    touched: Vec<usize>,
    heap: BinaryHeap<Reverse<(u32, u32)>>,
    components: Components,
}

impl Detour {
    /// Scratch space for `grid`, where a seen agent's cell costs `1 + penalty` moves,
    /// `1 + narrow × penalty` on a narrow cell (`None`: as any other).
    pub fn new(grid: &Grid, penalty: u32, narrow: Option<u32>) -> Detour {
        Detour {
            grid: grid.clone(),
            penalty: (0..grid.cells())
                .map(|i| match grid.neighbours(grid.pos(i)).count() {
                    0..=2 => penalty.saturating_mul(narrow.unwrap_or(1)),
                    _ => penalty,
                })
                .collect(),
            extra: vec![0; grid.cells()],
            marked: Vec::new(),
            cost: vec![u32::MAX; grid.cells()],
            touched: Vec::new(),
            heap: BinaryHeap::with_capacity(4 * grid.cells()),
            components: Components::new(grid),
        }
    }

    /// The cost from `from` to `goal` with the cells of `agents` inside the F×F window
    /// around `from` (`size` = F, placed as the observer places it) and the
    /// `remembered` cells (anywhere) costing the penalty more, `from` and `goal`
    /// excepted; `None` only where the map itself cuts `from` off from `goal`.
    /// [`Detour::write`] then follows this way.
    pub fn plan(
        &mut self,
        goal: Pos,
        from: Pos,
        agents: &[Pos],
        remembered: &[Pos],
        size: usize,
    ) -> Option<u32> {
        for &i in &self.marked {
            self.extra[i] = 0;
        }
        self.marked.clear();
        let seen = agents.iter().filter(|&&q| in_window(from, q, size));
        for &q in seen.chain(remembered) {
            if q != from && q != goal && self.grid.is_free(q) {
                let i = self.grid.index(q);
                self.extra[i] = self.penalty[i];
                self.marked.push(i);
            }
        }
        for &i in &self.touched {
            self.cost[i] = u32::MAX;
        }
        self.touched.clear();
        self.heap.clear();
        if !self.grid.is_free(goal) {
            return None;
        }
        // The search stops once every window cell that can reach the goal is settled:
        // the planes read those cells and their neighbours, which any cell still
        // unsettled cannot undercut.
        let home = self.components.of(goal);
        let mut pending = window_cells(from, size, &self.grid)
            .filter(|&q| self.components.of(q) == home)
            .count();
        let g = self.grid.index(goal);
        self.cost[g] = 0;
        self.touched.push(g);
        self.heap.push(Reverse((0, g as u32)));
        while let Some(Reverse((d, u))) = self.heap.pop() {
            let u = u as usize;
            if d > self.cost[u] {
                continue;
            }
            if in_window(from, self.grid.pos(u), size) {
                pending -= 1;
                if pending == 0 {
                    break;
                }
            }
            // Stepping from a neighbour onto u costs u's entry cost.
            let next = d + self.entry(u);
            for p in self.grid.neighbours(self.grid.pos(u)) {
                let i = self.grid.index(p);
                if next < self.cost[i] {
                    if self.cost[i] == u32::MAX {
                        self.touched.push(i);
                    }
                    self.cost[i] = next;
                    self.heap.push(Reverse((next, i as u32)));
                }
            }
        }
        Some(self.cost[self.grid.index(from)]).filter(|&c| c != u32::MAX)
    }

    /// The moves it costs to step onto cell `i`.
    fn entry(&self, i: usize) -> u32 {
        1 + self.extra[i]
    }

    /// The moves from `p` (bit m: `Action::MOVES[m]`) on a cheapest way of the last plan.
    fn descending(&self, p: Pos) -> u8 {
        let c = self.cost[self.grid.index(p)];
        // Obstacles are never reached: their cost stays u32::MAX.
        if c == 0 || c == u32::MAX {
            return 0;
        }
        let mut m = 0;
        for (k, a) in Action::MOVES.into_iter().enumerate() {
            if let Some(q) = self.grid.step(p, a) {
                let j = self.grid.index(q);
                if self.cost[j] != u32::MAX && self.cost[j] + self.entry(j) == c {
                    m |= 1 << k;
                }
            }
        }
        m
    }

    /// The heuristic planes of the last plan for the window around `pos` (4 × F rows,
    /// as [`super::Descent::write`] writes them).
    pub fn write(&self, pos: Pos, size: usize, out: &mut [u64]) {
        let dims = (self.grid.height(), self.grid.width());
        write_window(pos, size, dims, out, |p| self.descending(p));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Descent;

    /// A block of walls in the middle: from (2, 1) to (2, 4) the short way runs along
    /// row 2 (3 moves), the way round over row 0 takes 9.
    fn ring() -> Grid {
        Grid::from_rows(&[".....", ".###.", "....."]).unwrap()
    }

    fn bit(planes: &[u64], plane: usize, size: usize) -> u64 {
        let c = (size - 1) / 2;
        planes[plane * size + c] >> c & 1
    }

    #[test]
    fn with_nobody_in_the_way_it_is_the_maps_shortest_path() {
        let grid = ring();
        let mut detour = Detour::new(&grid, 8, None);
        let (from, goal) = (Pos::new(2, 1), Pos::new(2, 4));
        assert_eq!(detour.plan(goal, from, &[from], &[], 5), Some(3));
        let (mut a, mut b) = (vec![0u64; 4 * 5], vec![0u64; 4 * 5]);
        detour.write(from, 5, &mut a);
        Descent::new(&grid, goal).write(from, 5, &mut b);
        assert_eq!(a, b);
    }

    #[test]
    fn an_agent_in_the_way_sends_the_planes_round_it_when_that_costs_less() {
        let grid = ring();
        let (from, goal, other) = (Pos::new(2, 1), Pos::new(2, 4), Pos::new(2, 2));
        let (up, down, left, right) = (0, 1, 2, 3);
        let mut planes = vec![0u64; 4 * 5];
        // Penalty 8: through it costs 3 + 8 = 11, round it 9: left, towards the way up.
        let mut detour = Detour::new(&grid, 8, None);
        assert_eq!(detour.plan(goal, from, &[from, other], &[], 5), Some(9));
        detour.write(from, 5, &mut planes);
        let moves = [up, down, left, right].map(|m| bit(&planes, m, 5));
        assert_eq!(moves, [0, 0, 1, 0]);
        // Penalty 4: through it costs 7, less than round: right, into it.
        let mut detour = Detour::new(&grid, 4, None);
        assert_eq!(detour.plan(goal, from, &[from, other], &[], 5), Some(7));
        detour.write(from, 5, &mut planes);
        let moves = [up, down, left, right].map(|m| bit(&planes, m, 5));
        assert_eq!(moves, [0, 0, 0, 1]);
        // Planned again without it, the cell costs 1 again.
        assert_eq!(detour.plan(goal, from, &[from], &[], 5), Some(3));
    }

    #[test]
    fn only_agents_in_the_window_count_and_the_goal_costs_one() {
        let grid = Grid::from_rows(&[".....", ".....", "#####"]).unwrap();
        let mut detour = Detour::new(&grid, 8, None);
        let (from, goal) = (Pos::new(1, 0), Pos::new(1, 4));
        // F = 3 sees columns -1..=1 of it: an agent at (1, 3) is out of sight.
        assert_eq!(detour.plan(goal, from, &[Pos::new(1, 3)], &[], 3), Some(4));
        // At (1, 1) it is seen: over row 0, two moves longer.
        assert_eq!(detour.plan(goal, from, &[Pos::new(1, 1)], &[], 3), Some(6));
        // An agent standing on the goal does not make it dearer.
        assert_eq!(detour.plan(goal, from, &[goal], &[], 10), Some(4));
        // Agents at (0, 1) and (1, 1) close both ways: through one of them, 4 + 8.
        let wall = [Pos::new(0, 1), Pos::new(1, 1)];
        assert_eq!(detour.plan(goal, from, &wall, &[], 3), Some(12));
        // Cut off by the map itself: no way.
        assert_eq!(detour.plan(Pos::new(2, 0), from, &[], &[], 3), None);
        let mut out = vec![0u64; 4 * 3];
        detour.write(from, 3, &mut out);
        assert!(out.iter().all(|&r| r == 0), "no way, no planes");
    }

    #[test]
    fn an_agent_on_a_narrow_cell_costs_the_narrow_penalty() {
        let grid = ring();
        let (from, goal, other) = (Pos::new(2, 1), Pos::new(2, 4), Pos::new(2, 2));
        // (2, 2) has two free neighbours: through it 3 + 3 × 4 = 15, round it 9.
        let mut detour = Detour::new(&grid, 4, Some(3));
        assert_eq!(detour.plan(goal, from, &[other], &[], 5), Some(9));
        // Cells with three free neighbours keep the penalty: through one, 4 + 8.
        let open = Grid::from_rows(&[".....", ".....", "#####"]).unwrap();
        let mut detour = Detour::new(&open, 8, Some(3));
        let wall = [Pos::new(0, 1), Pos::new(1, 1)];
        assert_eq!(
            detour.plan(Pos::new(1, 4), Pos::new(1, 0), &wall, &[], 3),
            Some(12)
        );
    }

    #[test]
    fn remembered_cells_count_out_of_sight() {
        let grid = Grid::from_rows(&[".....", ".....", "#####"]).unwrap();
        let mut detour = Detour::new(&grid, 8, None);
        let (from, goal) = (Pos::new(1, 0), Pos::new(1, 4));
        // (1, 3) is out of a 3×3 window's sight, but remembered: over row 0.
        assert_eq!(detour.plan(goal, from, &[], &[Pos::new(1, 3)], 3), Some(6));
        assert_eq!(detour.plan(goal, from, &[], &[], 3), Some(4));
    }
}
