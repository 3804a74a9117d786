//! PIBT as LaCAM's configuration generator: given where every agent is and the moves
//! that some agents are constrained to, one next configuration in which every agent
//! moves at most one cell, without vertex or swap conflicts, or `None`. The step itself
//! is dtzoo-mapf's [`dtzoo_mapf::pibt`]; LaCAM ranks each agent's cells by distance to
//! its goal, ties broken at random, and backs off the other way round when it swaps.
//! With space-utilisation paths (`scatter`) an agent on its path tries its path's next
//! cell first.

use crate::scatter::Scatter;
use dtzoo_mapf::CellGraph;
use dtzoo_mapf::pibt::{self, Ask, Preferences};
use dtzoo_mapf::rand::Rng;

pub struct Pibt<'a> {
    graph: &'a CellGraph,
    /// `dist[i][c]`: moves from cell c to agent i's goal.
    dist: &'a [Vec<u32>],
    goals: &'a [u32],
    scatter: Option<&'a Scatter>,
    step: pibt::Pibt,
}

/// The scatter path's next cell, then distance, ties at random.
struct ByDistance<'a, R> {
    dist: &'a [Vec<u32>],
    goals: &'a [u32],
    scatter: Option<&'a Scatter>,
    rng: &'a mut R,
}

impl<R: Rng> Preferences for ByDistance<'_, R> {
    #[inline]
    fn candidates(&mut self, graph: &CellGraph, ask: Ask, out: &mut [u32; 5]) -> usize {
        let (i, here) = (ask.agent, ask.here);
        let neighbours = graph.neighbours(here);
        let k = neighbours.len() + 1;
        let first = self.scatter.and_then(|s| s.next(i, here));
        let mut cands = [(0.0f32, 0u32); 5];
        for (slot, &c) in cands
            .iter_mut()
            .zip(neighbours.iter().chain(std::iter::once(&here)))
        {
            let rank = self.dist(i, c) as f32 + self.rng.random::<f32>();
            *slot = (if first == Some(c) { -1.0 } else { rank }, c);
        }
        cands[..k].sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        for (o, c) in out.iter_mut().zip(&cands[..k]) {
            *o = c.1;
        }
        k
    }

    #[inline]
    fn back_off(&self, _i: u32, candidates: &mut [u32]) {
        candidates.reverse();
    }

    #[inline]
    fn dist(&self, i: u32, cell: u32) -> u32 {
        self.dist[i as usize][cell as usize]
    }

    #[inline]
    fn goal(&self, i: u32) -> u32 {
        self.goals[i as usize]
    }
}

impl<'a> Pibt<'a> {
    pub fn new(
        graph: &'a CellGraph,
        dist: &'a [Vec<u32>],
        goals: &'a [u32],
        swap: bool,
        scatter: Option<&'a Scatter>,
    ) -> Pibt<'a> {
        Pibt {
            graph,
            dist,
            goals,
            scatter,
            step: pibt::Pibt::new(graph.len(), goals.len(), swap),
        }
    }

    /// The next configuration from `from`, with `constraints` (agent, cell) applied
    /// first and the other agents deciding in `order`. Writes it into `out`.
    pub fn step(
        &mut self,
        from: &[u32],
        constraints: &[(u32, u32)],
        order: &[u32],
        rng: &mut impl Rng,
        out: &mut Vec<u32>,
    ) -> bool {
        self.step.begin(from);
        for &(i, v) in constraints {
            if !self.step.constrain(i, v, from) {
                return false;
            }
        }
        let mut prefs = ByDistance {
            dist: self.dist,
            goals: self.goals,
            scatter: self.scatter,
            rng,
        };
        for &i in order {
            if !self.step.is_decided(i) && !self.step.plan(self.graph, i, from, &mut prefs) {
                return false;
            }
        }
        out.clear();
        out.extend_from_slice(self.step.next());
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::rand::SeedableRng;
    use dtzoo_mapf::rand_chacha::ChaCha8Rng;
    use dtzoo_mapf::{Grid, Instance, Pos, Problem};

    #[test]
    fn the_swap_pulls_the_partner_also_when_backing_off_into_a_free_cell() {
        // Agent 0 rests on its goal in the mouth of a dead end; agent 1, below it, has
        // its goal at the end. Pushing 0 deeper never lets 1 through, so 1 backs off
        // (every cell it can back into is free) and pulls 0 out into its cell.
        let grid = Grid::from_rows(&["#.#", "#.#", "...", "..."]).unwrap();
        let inst = Instance::new(
            "dead end",
            grid,
            vec![Pos::new(1, 1), Pos::new(2, 1)],
            vec![Pos::new(1, 1), Pos::new(0, 1)],
            16,
        )
        .unwrap();
        let p = Problem::new(&inst);
        let mut pibt = Pibt::new(&p.graph, &p.dist, &p.goals, true, None);
        let mut next = Vec::new();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert!(pibt.step(&p.starts, &[], &[1, 0], &mut rng, &mut next));
        assert_eq!(
            next[0], p.starts[1],
            "agent 0 is pulled into agent 1's cell"
        );
        assert_ne!(next[1], p.starts[0]);
        assert_ne!(next[1], p.starts[1], "agent 1 backs off");
    }
}
