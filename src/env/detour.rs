//! The way round: an agent's shortest way to its goal when the agents it sees are
//! walls, as heuristic planes and a distance.
//!
//! The heuristic planes point along the map's shortest path, which an agent stuck
//! behind others (a head-on in a corridor, a jam at a gap) keeps pushing along. A
//! [`Detour`] searches again with the cells of the agents in the agent's window closed
//! (its goal stays open, also where someone stands on it), so the planes point round
//! them where a way round exists. Only what the agent sees goes in: the map, which the
//! heuristic planes already use, and the agents in its window. One scratch grid, field
//! and queue serve every call: planning allocates nothing.

use super::heuristic::{descending, write_window};
use dtzoo_mapf::{DistanceField, Grid, Pos};
use std::collections::VecDeque;

/// Scratch space for the way round, for the agents of one map.
#[derive(Debug, Clone)]
pub struct Detour {
    grid: Grid,
    /// The cells closed for the last plan (free on the map).
    closed: Vec<Pos>,
    field: DistanceField,
    queue: VecDeque<Pos>,
}

impl Detour {
    pub fn new(grid: &Grid) -> Detour {
        let mut queue = VecDeque::with_capacity(grid.cells());
        let mut field = DistanceField::new(grid, Pos::new(0, 0));
        field.refill(grid, Pos::new(0, 0), &mut queue);
        Detour {
            grid: grid.clone(),
            closed: Vec::new(),
            field,
            queue,
        }
    }

    /// The distance from `from` to `goal` with the cells of `agents` inside the F×F
    /// window around `from` (`size` = F, placed as the observer places it) closed,
    /// `from` and `goal` excepted; `None` where they close every way. The planes of
    /// [`Detour::write`] then follow this way.
    pub fn plan(&mut self, goal: Pos, from: Pos, agents: &[Pos], size: usize) -> Option<u32> {
        for &p in &self.closed {
            self.grid.set_blocked(p, false);
        }
        self.closed.clear();
        let lo = -((size as i32 - 1) / 2);
        let hi = lo + size as i32 - 1;
        for &q in agents {
            let dr = i32::from(q.row) - i32::from(from.row);
            let dc = i32::from(q.col) - i32::from(from.col);
            let seen = (lo..=hi).contains(&dr) && (lo..=hi).contains(&dc);
            if seen && q != from && q != goal && self.grid.is_free(q) {
                self.grid.set_blocked(q, true);
                self.closed.push(q);
            }
        }
        self.field.refill(&self.grid, goal, &mut self.queue);
        self.field.get(from)
    }

    /// The heuristic planes of the last plan for the window around `pos` (4 × F rows,
    /// as [`super::Descent::write`] writes them): closed cells set no bit.
    pub fn write(&self, pos: Pos, size: usize, out: &mut [u64]) {
        let dims = (self.grid.height(), self.grid.width());
        write_window(pos, size, dims, out, |p| {
            descending(&self.grid, &self.field, p)
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Descent;

    /// A loop round a block of walls: the short way from (1, 0) to (1, 4) runs along
    /// row 1, the long way over row 0 (or under row 2 it is closed).
    fn ring() -> Grid {
        Grid::from_rows(&[".....", ".....", "#####"]).unwrap()
    }

    #[test]
    fn an_agent_in_the_way_sends_the_planes_round_it() {
        let grid = Grid::from_rows(&[".....", ".###.", "....."]).unwrap();
        let mut detour = Detour::new(&grid);
        let (from, goal) = (Pos::new(2, 1), Pos::new(2, 4));
        // Nobody in the way: the map's own distance, and Descent's planes.
        assert_eq!(detour.plan(goal, from, &[from], 5), Some(3));
        let (mut a, mut b) = (vec![0u64; 4 * 5], vec![0u64; 4 * 5]);
        detour.write(from, 5, &mut a);
        Descent::new(&grid, goal).write(from, 5, &mut b);
        assert_eq!(a, b);
        // An agent at (2, 2), right of it: the way round goes up, over row 0.
        assert_eq!(detour.plan(goal, from, &[from, Pos::new(2, 2)], 5), Some(9));
        detour.write(from, 5, &mut a);
        let centre = 2; // the window's centre row and column for F = 5
        let (up, right) = (&a[0..5], &a[15..20]);
        assert_eq!(right[centre] >> centre & 1, 0, "not into the agent");
        assert_eq!(
            (a[5 + centre] >> centre & 1, a[10 + centre] >> centre & 1),
            (0, 1),
            "left, towards the way up"
        );
        assert_eq!(up[centre] >> centre & 1, 0);
        // Planned again without it, the cell opens again.
        assert_eq!(detour.plan(goal, from, &[from], 5), Some(3));
    }

    #[test]
    fn only_agents_in_the_window_close_cells_and_the_goal_stays_open() {
        let grid = ring();
        let mut detour = Detour::new(&grid);
        let (from, goal) = (Pos::new(1, 0), Pos::new(1, 4));
        // F = 3 sees columns -1..=1 of it: an agent at (1, 3) is out of sight.
        assert_eq!(detour.plan(goal, from, &[Pos::new(1, 3)], 3), Some(4));
        // At (1, 1) it is seen: over row 0.
        assert_eq!(detour.plan(goal, from, &[Pos::new(1, 1)], 3), Some(6));
        // An agent standing on the goal does not close it.
        assert_eq!(detour.plan(goal, from, &[goal], 10), Some(4));
        // Agents at (0, 1) and (1, 1) close every way.
        let wall = [Pos::new(0, 1), Pos::new(1, 1)];
        assert_eq!(detour.plan(goal, from, &wall, 3), None);
        let mut out = vec![0u64; 4 * 3];
        detour.write(from, 3, &mut out);
        assert!(out.iter().all(|&r| r == 0), "no way, no planes");
    }
}
