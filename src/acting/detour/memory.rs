//! What a detouring agent remembers of the agents it has seen at rest.
//!
//! A [`super::Detour`] sends an agent round the agents in its window. Once they are out
//! of sight the way through them looks free again: the agent turns back, sees them
//! again and turns away, and stays at the edge of its window instead of going round.
//! [`Resting`] keeps, per agent, the cells where it saw an agent that had stood still
//! for a few steps (one resting on its goal, one stuck), until it sees such a cell
//! empty or forgets all of them (it came closer to its goal). It holds only what the
//! agent saw: positions in its window, and how long each has stood still, which its
//! own last steps' windows show.

use crate::env::in_window;
use dtzoo_mapf::Pos;

/// Per agent: the cells it remembers agents resting on.
#[derive(Debug, Clone)]
pub struct Resting {
    /// Steps an agent stands still before it is remembered.
    after: u32,
    /// Per agent: the steps it has stood where it stands, and where.
    still: Vec<u32>,
    last: Vec<Pos>,
    /// Per agent: the cells it remembers.
    cells: Vec<Vec<Pos>>,
}

impl Resting {
    /// Agents starting at `starts`, remembering those seen still for `after` steps.
    pub fn new(starts: &[Pos], after: u32) -> Resting {
        Resting {
            after,
            still: vec![0; starts.len()],
            last: starts.to_vec(),
            cells: vec![Vec::new(); starts.len()],
        }
    }

    /// After a step: counts the steps each agent has stood still.
    pub fn track(&mut self, positions: &[Pos]) {
        for ((still, last), &p) in self.still.iter_mut().zip(&mut self.last).zip(positions) {
            if p == *last {
                *still += 1;
            } else {
                (*still, *last) = (0, p);
            }
        }
    }

    /// Agent `i` looks round its F×F window (`size` = F): it forgets the cells it
    /// sees empty and remembers those where it sees an agent that has stood still
    /// for `after` steps.
    pub fn look(&mut self, i: usize, positions: &[Pos], size: usize) {
        let from = positions[i];
        let seen: Vec<usize> = (0..positions.len())
            .filter(|&j| in_window(from, positions[j], size))
            .collect();
        self.look_among(i, positions, &seen, |q| positions.contains(&q), size);
    }

    /// As [`Resting::look`], told which agents stand in the window (`seen`, in
    /// ascending order) and whether a cell holds an agent: the work is the window's,
    /// not every agent's.
    pub fn look_among(
        &mut self,
        i: usize,
        positions: &[Pos],
        seen: &[usize],
        occupied: impl Fn(Pos) -> bool,
        size: usize,
    ) {
        let from = positions[i];
        let cells = &mut self.cells[i];
        cells.retain(|&q| !in_window(from, q, size) || occupied(q));
        for &j in seen {
            let q = positions[j];
            let resting = j != i && self.still[j] >= self.after;
            if resting && !cells.contains(&q) {
                cells.push(q);
            }
        }
    }

    /// Agent `i` forgets every cell.
    pub fn forget(&mut self, i: usize) {
        self.cells[i].clear();
    }

    /// The cells agent `i` remembers agents resting on.
    pub fn cells(&self, i: usize) -> &[Pos] {
        &self.cells[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remembers_agents_seen_still_until_it_sees_their_cells_empty() {
        let (a, b) = (Pos::new(0, 0), Pos::new(0, 2));
        let mut r = Resting::new(&[a, b], 2);
        // b has stood still one step: not yet.
        r.track(&[a, b]);
        r.look(0, &[a, b], 3);
        assert!(r.cells(0).is_empty());
        r.track(&[a, b]);
        // b is out of a 3×3 window's sight at (0, 2), in a 5×5 one's.
        r.look(0, &[a, b], 3);
        assert!(r.cells(0).is_empty());
        r.look(0, &[a, b], 5);
        assert_eq!(r.cells(0), [b]);
        // a walks away: b stays remembered out of sight.
        let far = Pos::new(0, 9);
        r.track(&[far, b]);
        r.look(0, &[far, b], 5);
        assert_eq!(r.cells(0), [b]);
        // b moves off, and a sees its old cell empty: forgotten.
        let (a2, b2) = (Pos::new(0, 1), Pos::new(1, 2));
        r.track(&[a2, b2]);
        r.look(0, &[a2, b2], 5);
        assert!(r.cells(0).is_empty());
    }

    #[test]
    fn forgets_everything_when_told() {
        let (a, b) = (Pos::new(0, 0), Pos::new(0, 1));
        let mut r = Resting::new(&[a, b], 1);
        r.track(&[a, b]);
        r.look(0, &[a, b], 3);
        assert_eq!(r.cells(0), [b]);
        r.forget(0);
        assert!(r.cells(0).is_empty());
    }
}
