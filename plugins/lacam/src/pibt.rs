//! PIBT (Okumura et al.) as LaCAM's configuration generator: given where every agent
//! is and the moves that some agents are constrained to, one next configuration in
//! which every agent moves at most one cell, without vertex or swap conflicts, or
//! `None`. Agents decide in priority order; an agent that wants an occupied cell lends
//! its priority to the occupant, which must then move first.
//!
//! With `swap` on, the swap operation of LaCAM2/3 is used: when two agents face each
//! other in a corridor and one must pass the other, the follower pulls the leader
//! into its cell instead of pushing into it, which plain PIBT cannot resolve.

use dtzoo_mapf::CellGraph;
use dtzoo_mapf::rand::Rng;

const NONE: u32 = u32::MAX;

pub struct Pibt<'a> {
    graph: &'a CellGraph,
    /// `dist[i][c]`: moves from cell c to agent i's goal.
    dist: &'a [Vec<u32>],
    goals: &'a [u32],
    swap: bool,
    occupied_now: Vec<u32>,
    occupied_next: Vec<u32>,
    next: Vec<u32>,
    /// Cells touched by the last call, to clear the occupancy tables cheaply.
    touched: Vec<u32>,
}

impl<'a> Pibt<'a> {
    pub fn new(
        graph: &'a CellGraph,
        dist: &'a [Vec<u32>],
        goals: &'a [u32],
        swap: bool,
    ) -> Pibt<'a> {
        let n = goals.len();
        Pibt {
            graph,
            dist,
            goals,
            swap,
            occupied_now: vec![NONE; graph.len()],
            occupied_next: vec![NONE; graph.len()],
            next: vec![NONE; n],
            touched: Vec::with_capacity(2 * n),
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
        self.clear();
        for (i, &c) in from.iter().enumerate() {
            self.occupied_now[c as usize] = i as u32;
            self.touched.push(c);
        }
        self.next.fill(NONE);
        for &(i, v) in constraints {
            if self.occupied_next[v as usize] != NONE {
                return false;
            }
            let j = self.occupied_now[v as usize];
            if j != NONE && j != i && self.next[j as usize] == from[i as usize] {
                return false;
            }
            self.reserve(i, v);
        }
        for &i in order {
            if self.next[i as usize] == NONE && !self.plan(i, from, rng) {
                return false;
            }
        }
        out.clear();
        out.extend_from_slice(&self.next);
        true
    }

    fn clear(&mut self) {
        for &c in &self.touched {
            self.occupied_now[c as usize] = NONE;
            self.occupied_next[c as usize] = NONE;
        }
        self.touched.clear();
    }

    #[inline]
    fn reserve(&mut self, agent: u32, cell: u32) {
        self.next[agent as usize] = cell;
        self.occupied_next[cell as usize] = agent;
        self.touched.push(cell);
    }

    #[inline]
    fn d(&self, agent: u32, cell: u32) -> u32 {
        self.dist[agent as usize][cell as usize]
    }

    /// Plans agent `i`'s next cell; false when it has to stay and cannot.
    fn plan(&mut self, i: u32, from: &[u32], rng: &mut impl Rng) -> bool {
        let here = from[i as usize];
        let neighbours = self.graph.neighbours(here);
        let k = neighbours.len() + 1;
        let mut cands = [(0.0f32, 0u32); 5];
        for (slot, &c) in cands
            .iter_mut()
            .zip(neighbours.iter().chain(std::iter::once(&here)))
        {
            *slot = (self.d(i, c) as f32 + rng.random::<f32>(), c);
        }
        cands[..k].sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let swapper = if self.swap {
            self.swap_partner(i, cands[0].1, from)
        } else {
            NONE
        };
        if swapper != NONE {
            cands[..k].reverse();
        }
        for (idx, &(_, u)) in cands[..k].iter().enumerate() {
            if self.occupied_next[u as usize] != NONE {
                continue;
            }
            let j = self.occupied_now[u as usize];
            if j != NONE && self.next[j as usize] == here {
                continue; // would swap with j
            }
            self.reserve(i, u);
            if j != NONE && u != here && self.next[j as usize] == NONE && !self.plan(j, from, rng) {
                continue;
            }
            // With the swap operation, pull the partner into the cell being left.
            if idx == 0
                && swapper != NONE
                && self.next[swapper as usize] == NONE
                && self.occupied_next[here as usize] == NONE
            {
                self.reserve(swapper, here);
            }
            return true;
        }
        self.reserve(i, here);
        false
    }

    /// The agent that `i` should swap with, if a swap is both needed and possible.
    fn swap_partner(&self, i: u32, best: u32, from: &[u32]) -> u32 {
        let here = from[i as usize];
        if best == here {
            return NONE;
        }
        // i wants the cell of j, who has not decided: do they block each other?
        let j = self.occupied_now[best as usize];
        if j != NONE
            && self.next[j as usize] == NONE
            && self.swap_required(i, j, here, best)
            && self.swap_possible(best, here)
        {
            return j;
        }
        // i is in the way of a neighbour k that wants to come through: clear it.
        for &u in self.graph.neighbours(here) {
            let k = self.occupied_now[u as usize];
            if k == NONE || best == from[k as usize] {
                continue;
            }
            if self.swap_required(k, i, here, best) && self.swap_possible(best, here) {
                return k;
            }
        }
        NONE
    }

    /// The one way on from `at` coming from `prev` in a corridor, not counting `prev`
    /// nor dead ends held by agents parked on their goals: `Ok(next)` if exactly one,
    /// `Err(count)` otherwise.
    fn corridor_exit(&self, at: u32, prev: u32) -> Result<u32, usize> {
        let mut count = 0;
        let mut exit = NONE;
        for &u in self.graph.neighbours(at) {
            let a = self.occupied_now[u as usize];
            let parked = self.graph.degree(u) == 1 && a != NONE && self.goals[a as usize] == u;
            if u != prev && !parked {
                count += 1;
                exit = u;
            }
        }
        if count == 1 { Ok(exit) } else { Err(count) }
    }

    /// Pushing `puller` (at `v_puller`) ahead of `pusher` (at `v_pusher`) down the
    /// corridor never lets the pusher through: they must swap.
    fn swap_required(&self, pusher: u32, puller: u32, v_pusher: u32, v_puller: u32) -> bool {
        let (mut a, mut b) = (v_pusher, v_puller);
        while self.d(pusher, b) < self.d(pusher, a) {
            match self.corridor_exit(b, a) {
                Ok(next) => {
                    a = b;
                    b = next;
                }
                Err(0) => break, // a dead end: the puller cannot be pushed further
                Err(_) => return false, // a junction: the puller can step aside
            }
        }
        self.d(puller, a) < self.d(puller, b)
            && (self.d(pusher, a) == 0 || self.d(pusher, b) < self.d(pusher, a))
    }

    /// Somewhere down the corridor from `v_puller` away from `v_pusher` there is room to
    /// turn round.
    fn swap_possible(&self, v_pusher: u32, v_puller: u32) -> bool {
        let (start, mut a, mut b) = (v_pusher, v_pusher, v_puller);
        while b != start {
            match self.corridor_exit(b, a) {
                Ok(next) => {
                    a = b;
                    b = next;
                }
                Err(0) => return false,
                Err(_) => return true,
            }
        }
        false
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
        let mut pibt = Pibt::new(&p.graph, &p.dist, &p.goals, true);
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
