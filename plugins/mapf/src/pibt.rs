//! PIBT (priority inheritance with backtracking, Okumura et al., 2022): one step of
//! every agent on a [`CellGraph`], without vertex or swap conflicts. Agents decide in
//! the caller's order; an agent that wants a cell where another stands lends it its
//! priority, and the other must move first (or the first tries its next cell).
//!
//! With `swap` on, LaCAM3's swap operation: when one agent can only get past another
//! in a corridor by swapping, it backs off and pulls the other into the cell it leaves,
//! which plain PIBT cannot resolve.
//!
//! What differs between users is behind [`Preferences`]: LaCAM ranks an agent's cells
//! by distance with random tie-breaks; the collision shield by the DT's ranking of its
//! actions. One scratch space serves every step: a step allocates nothing.

use crate::CellGraph;

const NONE: u32 = u32::MAX;

/// Which agent decides, where it stands, and who pushes it (the agent whose move made
/// it decide now), if anyone does.
#[derive(Debug, Clone, Copy)]
pub struct Ask {
    pub agent: u32,
    pub here: u32,
    pub pusher: Option<u32>,
}

/// What a user of PIBT decides for itself.
pub trait Preferences {
    /// The asked agent's candidate next cells (among its neighbours and where it
    /// stands), best first, written into `out`; how many.
    fn candidates(&mut self, graph: &CellGraph, ask: Ask, out: &mut [u32; 5]) -> usize;
    /// The candidates reordered for backing off, when `i` must swap.
    fn back_off(&self, i: u32, candidates: &mut [u32]);
    /// Moves from `cell` to agent `i`'s goal.
    fn dist(&self, i: u32, cell: u32) -> u32;
    /// Agent `i`'s goal cell.
    fn goal(&self, i: u32) -> u32;
}

/// One step's decisions, and the scratch space they are made in.
#[derive(Debug, Clone)]
pub struct Pibt {
    swap: bool,
    /// Per cell: the agent standing there now, the agent that will stand there next.
    now: Vec<u32>,
    next_at: Vec<u32>,
    /// Per agent: the cell it will stand on next.
    next: Vec<u32>,
    /// Cells written in this step, to clear `now` and `next_at` cheaply.
    touched: Vec<u32>,
}

impl Pibt {
    /// For `agents` agents on a graph of `cells` cells; with the swap operation if `swap`.
    pub fn new(cells: usize, agents: usize, swap: bool) -> Pibt {
        Pibt {
            swap,
            now: vec![NONE; cells],
            next_at: vec![NONE; cells],
            next: vec![NONE; agents],
            touched: Vec::with_capacity(2 * agents),
        }
    }

    /// Starts a step with agent i at `from[i]`: nobody has decided.
    pub fn begin(&mut self, from: &[u32]) {
        for &c in &self.touched {
            self.now[c as usize] = NONE;
            self.next_at[c as usize] = NONE;
        }
        self.touched.clear();
        for (i, &c) in from.iter().enumerate() {
            self.now[c as usize] = i as u32;
            self.touched.push(c);
        }
        self.next.fill(NONE);
    }

    /// Fixes agent `i`'s next cell to `v` (LaCAM's constraints); false where another
    /// agent has it already or it would swap with one.
    pub fn constrain(&mut self, i: u32, v: u32, from: &[u32]) -> bool {
        if self.next_at[v as usize] != NONE {
            return false;
        }
        let j = self.now[v as usize];
        if j != NONE && j != i && self.next[j as usize] == from[i as usize] {
            return false;
        }
        self.reserve(i, v);
        true
    }

    /// Whether agent `i` has its next cell.
    pub fn is_decided(&self, i: u32) -> bool {
        self.next[i as usize] != NONE
    }

    /// Each agent's next cell.
    pub fn next(&self) -> &[u32] {
        &self.next
    }

    /// Agent `i` (and every agent it pushes) decides; false when it has to stay where
    /// it is and cannot.
    pub fn plan(
        &mut self,
        graph: &CellGraph,
        i: u32,
        from: &[u32],
        prefs: &mut impl Preferences,
    ) -> bool {
        self.plan_pushed(graph, i, None, from, prefs)
    }

    #[inline]
    fn reserve(&mut self, agent: u32, cell: u32) {
        self.next[agent as usize] = cell;
        self.next_at[cell as usize] = agent;
        self.touched.push(cell);
    }

    fn plan_pushed(
        &mut self,
        graph: &CellGraph,
        i: u32,
        pusher: Option<u32>,
        from: &[u32],
        prefs: &mut impl Preferences,
    ) -> bool {
        let here = from[i as usize];
        let mut cells = [here; 5];
        let ask = Ask {
            agent: i,
            here,
            pusher,
        };
        let k = prefs.candidates(graph, ask, &mut cells);
        let cells = &mut cells[..k];
        let swapper = match cells.first() {
            Some(&best) if self.swap => self.swap_partner(graph, i, best, from, prefs),
            _ => NONE,
        };
        if swapper != NONE {
            prefs.back_off(i, cells);
        }
        for (idx, &u) in cells.iter().enumerate() {
            if self.next_at[u as usize] != NONE {
                continue; // taken for the next step
            }
            let j = self.now[u as usize];
            if j != NONE && j != i && self.next[j as usize] == here {
                continue; // a swap with j
            }
            self.reserve(i, u);
            // j stands where i goes and has not decided: it moves first, or i tries on.
            if j != NONE
                && j != i
                && self.next[j as usize] == NONE
                && !self.plan_pushed(graph, j, Some(i), from, prefs)
            {
                continue;
            }
            // With the swap operation, pull the partner into the cell being left.
            if idx == 0
                && swapper != NONE
                && self.next[swapper as usize] == NONE
                && self.next_at[here as usize] == NONE
            {
                self.reserve(swapper, here);
            }
            return true;
        }
        // Nothing left: i stays (a pusher that reserved this cell tries on).
        self.reserve(i, here);
        false
    }

    /// The agent that `i` should swap with, if a swap is both needed and possible,
    /// when `i` wants `best`.
    fn swap_partner(
        &self,
        graph: &CellGraph,
        i: u32,
        best: u32,
        from: &[u32],
        prefs: &impl Preferences,
    ) -> u32 {
        let here = from[i as usize];
        if best == here {
            return NONE;
        }
        // i wants the cell of j, who has not decided: do they block each other?
        let j = self.now[best as usize];
        if j != NONE
            && self.next[j as usize] == NONE
            && self.swap_required(graph, i, j, here, best, prefs)
            && self.swap_possible(graph, best, here, prefs)
        {
            return j;
        }
        // i is in the way of a neighbour k that wants to come through: clear it.
        for &u in graph.neighbours(here) {
            let k = self.now[u as usize];
            if k == NONE || best == from[k as usize] {
                continue;
            }
            if self.swap_required(graph, k, i, here, best, prefs)
                && self.swap_possible(graph, best, here, prefs)
            {
                return k;
            }
        }
        NONE
    }

    /// The one way on from `at` coming from `prev` in a corridor, not counting `prev`
    /// nor dead ends held by agents resting on their goals: `Ok(next)` if exactly one,
    /// `Err(count)` otherwise.
    fn corridor_exit(
        &self,
        graph: &CellGraph,
        at: u32,
        prev: u32,
        prefs: &impl Preferences,
    ) -> Result<u32, usize> {
        let mut count = 0;
        let mut exit = NONE;
        for &u in graph.neighbours(at) {
            let a = self.now[u as usize];
            let parked = graph.degree(u) == 1 && a != NONE && prefs.goal(a) == u;
            if u != prev && !parked {
                count += 1;
                exit = u;
            }
        }
        if count == 1 { Ok(exit) } else { Err(count) }
    }

    /// Pushing `puller` (at `v_puller`) ahead of `pusher` (at `v_pusher`) down the
    /// corridor never lets the pusher through: they must swap.
    fn swap_required(
        &self,
        graph: &CellGraph,
        pusher: u32,
        puller: u32,
        v_pusher: u32,
        v_puller: u32,
        prefs: &impl Preferences,
    ) -> bool {
        let d = |agent: u32, c: u32| prefs.dist(agent, c);
        let (mut a, mut b) = (v_pusher, v_puller);
        while d(pusher, b) < d(pusher, a) {
            match self.corridor_exit(graph, b, a, prefs) {
                Ok(next) => {
                    a = b;
                    b = next;
                }
                Err(0) => break, // a dead end: the puller cannot be pushed further
                Err(_) => return false, // a junction: the puller can step aside
            }
        }
        d(puller, a) < d(puller, b) && (d(pusher, a) == 0 || d(pusher, b) < d(pusher, a))
    }

    /// Somewhere down the corridor from `v_puller` away from `v_pusher` there is room to
    /// turn round.
    fn swap_possible(
        &self,
        graph: &CellGraph,
        v_pusher: u32,
        v_puller: u32,
        prefs: &impl Preferences,
    ) -> bool {
        let (start, mut a, mut b) = (v_pusher, v_pusher, v_puller);
        while b != start {
            match self.corridor_exit(graph, b, a, prefs) {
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
