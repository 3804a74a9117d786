//! Space-utilisation paths (SUO: Han and Yu, ICRA 2022), as LaCAM3 guides PIBT with
//! them. Each agent gets a path at most `MARGIN` moves longer than its shortest that
//! crosses the other agents' paths as little as possible; agents are replanned in a
//! random order, round after round, until the crossings stop falling. PIBT then tries
//! the next cell of an agent's path first, which spreads the agents over the map
//! instead of sending them all down the same shortest corridors.

use dtzoo_mapf::hash::FastMap;
use dtzoo_mapf::rand::Rng;
use dtzoo_mapf::rand::seq::SliceRandom;
use dtzoo_mapf::{CellGraph, Clock};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// How much longer than its shortest an agent's path may be (LaCAM3's default).
pub const MARGIN: u32 = 10;

/// Each agent's next cell from every cell of its path.
#[derive(Debug, Default)]
pub struct Scatter {
    next: Vec<FastMap<u32, u32>>,
}

impl Scatter {
    /// The paths of agents from `starts` to `goals` (`dist[i]`: distances to agent i's
    /// goal), planned until the crossings stop falling or `clock` runs out.
    pub fn new(
        graph: &CellGraph,
        dist: &[Vec<u32>],
        starts: &[u32],
        goals: &[u32],
        clock: &Clock,
        rng: &mut impl Rng,
    ) -> Scatter {
        let n = starts.len();
        let mut paths: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut table = Crossings::default();
        let mut order: Vec<usize> = (0..n).collect();
        let mut router = Router::new(graph.len());
        'rounds: for round in 0.. {
            let before = table.crossings;
            order.shuffle(rng);
            for &i in &order {
                if clock.timed_out() {
                    break 'rounds;
                }
                table.remove(&paths[i]);
                let bound = dist[i][starts[i] as usize] + MARGIN;
                let ends = (starts[i], goals[i]);
                if let Some(path) = router.route(graph, &dist[i], ends, bound, &table) {
                    paths[i] = path;
                }
                table.add(&paths[i]);
            }
            if table.crossings == 0 || (round >= 1 && table.crossings >= before) {
                break;
            }
        }
        let next = paths
            .iter()
            .map(|path| path.windows(2).map(|w| (w[0], w[1])).collect())
            .collect();
        Scatter { next }
    }

    /// Where agent `agent`'s path goes from `cell`, if the path passes it.
    #[inline]
    pub fn next(&self, agent: u32, cell: u32) -> Option<u32> {
        self.next
            .get(agent as usize)
            .and_then(|m| m.get(&cell).copied())
    }
}

/// The agents' paths by cell and time, and how often they cross: two on one cell at
/// once, a swap, or one passing a cell where another's path has ended.
#[derive(Debug, Default)]
struct Crossings {
    on: FastMap<(u32, u32), u32>,
    /// Moves (from, to) arriving at t.
    moves: FastMap<(u32, u32, u32), u32>,
    /// The times paths end on each cell.
    ends: FastMap<u32, Vec<u32>>,
    /// The longest path seen, in moves.
    horizon: u32,
    crossings: u64,
}

impl Crossings {
    /// Crossings of moving from `from` to `to`, arriving at `t`.
    fn cost(&self, from: u32, to: u32, t: u32) -> u32 {
        let count = |n: Option<&u32>| n.copied().unwrap_or(0);
        let parked = self
            .ends
            .get(&to)
            .map_or(0, |ends| ends.iter().filter(|&&e| t > e).count() as u32);
        count(self.on.get(&(to, t))) + count(self.moves.get(&(to, from, t))) + parked
    }

    /// The crossings of `path` with the paths in the table.
    fn of(&self, path: &[u32]) -> u64 {
        let Some(&last) = path.last() else {
            return 0;
        };
        let moves = (1..path.len()).map(|t| self.cost(path[t - 1], path[t], t as u32));
        let end = path.len() as u32 - 1;
        let after = (end + 1..=self.horizon).map(|t| self.on.get(&(last, t)).copied().unwrap_or(0));
        moves.chain(after).map(u64::from).sum()
    }

    fn add(&mut self, path: &[u32]) {
        self.crossings += self.of(path);
        for (t, &c) in path.iter().enumerate() {
            *self.on.entry((c, t as u32)).or_default() += 1;
            if t > 0 {
                *self.moves.entry((path[t - 1], c, t as u32)).or_default() += 1;
            }
        }
        if let Some(&last) = path.last() {
            let end = path.len() as u32 - 1;
            self.ends.entry(last).or_default().push(end);
            self.horizon = self.horizon.max(end);
        }
    }

    fn remove(&mut self, path: &[u32]) {
        let Some(&last) = path.last() else {
            return;
        };
        let less = |n: &mut u32| *n -= 1;
        for (t, &c) in path.iter().enumerate() {
            self.on.entry((c, t as u32)).and_modify(less);
            if t > 0 {
                self.moves
                    .entry((path[t - 1], c, t as u32))
                    .and_modify(less);
            }
        }
        let end = path.len() as u32 - 1;
        if let Some(ends) = self.ends.get_mut(&last)
            && let Some(k) = ends.iter().position(|&e| e == end)
        {
            ends.swap_remove(k);
        }
        self.crossings -= self.of(path);
    }
}

/// Single-agent searches over cells, reusing their buffers from agent to agent.
struct Router {
    /// Each cell's parent once closed; `OPEN` until then.
    parent: Vec<u32>,
    closed: Vec<u32>,
    queue: BinaryHeap<Reverse<Entry>>,
}

/// A queued cell: (crossings, f, cell, g, parent), smallest first.
type Entry = (u32, u32, u32, u32, u32);

const OPEN: u32 = u32::MAX;
const START: u32 = u32::MAX - 1;

impl Router {
    fn new(cells: usize) -> Router {
        Router {
            parent: vec![OPEN; cells],
            closed: Vec::new(),
            queue: BinaryHeap::new(),
        }
    }

    /// A path from `start` to `goal` of at most `bound` moves that never revisits a
    /// cell, with the fewest crossings, then the fewest moves.
    fn route(
        &mut self,
        graph: &CellGraph,
        dist: &[u32],
        (start, goal): (u32, u32),
        bound: u32,
        table: &Crossings,
    ) -> Option<Vec<u32>> {
        for c in self.closed.drain(..) {
            self.parent[c as usize] = OPEN;
        }
        self.queue.clear();
        self.queue
            .push(Reverse((0, dist[start as usize], start, 0, START)));
        while let Some(Reverse((crossings, _, cell, g, from))) = self.queue.pop() {
            if self.parent[cell as usize] != OPEN {
                continue;
            }
            self.parent[cell as usize] = from;
            self.closed.push(cell);
            if cell == goal {
                let mut path = vec![cell];
                let mut at = from;
                while at != START {
                    path.push(at);
                    at = self.parent[at as usize];
                }
                path.reverse();
                return Some(path);
            }
            for &to in graph.neighbours(cell) {
                let d = dist[to as usize];
                if to != start && self.parent[to as usize] == OPEN && g + 1 + d <= bound {
                    let c = crossings + table.cost(cell, to, g + 1);
                    self.queue.push(Reverse((c, g + 1 + d, to, g + 1, cell)));
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::rand::SeedableRng;
    use dtzoo_mapf::rand_chacha::ChaCha8Rng;
    use dtzoo_mapf::{Budget, Grid, Instance, Pos, Problem};

    #[test]
    fn agents_head_on_take_different_rows() {
        // Swapping ends of a 2×5 room: on shortest paths both use the top row and meet;
        // with the other's path in the table one of them goes round by the bottom row.
        let grid = Grid::from_rows(&[".....", "....."]).unwrap();
        let p = |r, c| Pos::new(r, c);
        let inst = Instance::new(
            "two",
            grid,
            vec![p(0, 0), p(0, 4)],
            vec![p(0, 4), p(0, 0)],
            32,
        )
        .unwrap();
        let problem = Problem::new(&inst);
        let clock = Budget::seconds(1.0).start();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let (g, d) = (&problem.graph, &problem.dist);
        let s = Scatter::new(g, d, &problem.starts, &problem.goals, &clock, &mut rng);
        // Follow each agent's path from its start to its goal.
        let mut paths = Vec::new();
        for i in 0..2u32 {
            let mut path = vec![problem.starts[i as usize]];
            while let Some(c) = s.next(i, *path.last().unwrap()) {
                path.push(c);
            }
            assert_eq!(path.last(), Some(&problem.goals[i as usize]));
            paths.push(path);
        }
        let mut table = Crossings::default();
        table.add(&paths[0]);
        assert_eq!(table.of(&paths[1]), 0, "{paths:?}");
        assert_eq!(paths.iter().map(|p| p.len() - 1).sum::<usize>(), 4 + 6);
        // The table counts crossings: following another is none, head on is a swap.
        let top: Vec<u32> = (0..4).map(|c| g.id(p(0, c)).unwrap()).collect();
        let mut ahead = Crossings::default();
        ahead.add(&[top[1], top[2], top[3]]);
        assert_eq!(ahead.of(&[top[0], top[1], top[2]]), 0, "following");
        assert_eq!(ahead.of(&[top[3], top[2], top[1]]), 1, "head on");
    }
}
