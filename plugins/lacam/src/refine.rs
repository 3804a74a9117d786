//! Improving a plan by large neighbourhood search (MAPF-LNS, Li et al. 2021), as
//! LaCAM3 does once LaCAM has a plan: take out the paths of a few agents, plan them
//! again one by one around everyone else's (space-time A*), and keep the result if
//! the sum of costs went down. Neighbourhoods alternate between the most delayed
//! agent with those in its way, and agents around a random crossing.

use dtzoo_mapf::hash::FastMap;
use dtzoo_mapf::rand::Rng;
use dtzoo_mapf::rand::seq::{IndexedRandom, SliceRandom};
use dtzoo_mapf::{CellGraph, Clock};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Cells by time; an agent stays on its last cell.
pub type Path = Vec<u32>;

fn at(path: &[u32], t: usize) -> u32 {
    path[t.min(path.len() - 1)]
}

fn cost(path: &[u32]) -> u64 {
    (path.len() - 1) as u64
}

/// Where the kept agents are: who is on a cell at a time, and from when an agent
/// stays on its goal for good.
struct Reservations {
    cells: FastMap<(u32, u32), u32>,
    parked: FastMap<u32, u32>,
    /// The last time any kept path is on a cell.
    last_visit: FastMap<u32, u32>,
}

impl Reservations {
    fn new(paths: &[Path], skip: &[bool]) -> Reservations {
        let mut r = Reservations {
            cells: FastMap::default(),
            parked: FastMap::default(),
            last_visit: FastMap::default(),
        };
        for (i, p) in paths.iter().enumerate() {
            if !skip[i] {
                r.add(i as u32, p);
            }
        }
        r
    }

    fn add(&mut self, agent: u32, path: &[u32]) {
        for (t, &c) in path.iter().enumerate() {
            self.cells.insert((c, t as u32), agent);
            let lv = self.last_visit.entry(c).or_insert(0);
            *lv = (*lv).max(t as u32);
        }
        self.parked
            .insert(path[path.len() - 1], path.len() as u32 - 1);
    }

    /// Whether moving `from` → `to`, arriving at `t`, meets a kept agent.
    fn blocked(&self, paths: &[Path], from: u32, to: u32, t: u32) -> bool {
        if self.cells.contains_key(&(to, t))
            || self.parked.get(&to).is_some_and(|&since| t >= since)
        {
            return true;
        }
        // A swap: someone on `to` at t - 1 who is on `from` at t.
        from != to
            && self
                .cells
                .get(&(to, t - 1))
                .is_some_and(|&a| at(&paths[a as usize], t as usize) == from)
    }
}

#[allow(clippy::too_many_arguments)]
/// Space-time A* for one agent around the reservations; `None` if no path is found
/// within `horizon` steps.
fn plan_one(
    graph: &CellGraph,
    dist: &[u32],
    start: u32,
    goal: u32,
    res: &Reservations,
    paths: &[Path],
    horizon: u32,
    clock: &Clock,
) -> Option<Path> {
    let settle = res.last_visit.get(&goal).map_or(0, |&t| t + 1);
    let h = |c: u32, t: u32| dist[c as usize].max(settle.saturating_sub(t));
    let mut parent: FastMap<(u32, u32), u32> = FastMap::default();
    let mut open = BinaryHeap::new();
    parent.insert((start, 0), u32::MAX);
    open.push(Reverse((h(start, 0), Reverse(0u32), start)));
    let mut expanded = 0u32;
    while let Some(Reverse((_, Reverse(t), c))) = open.pop() {
        expanded += 1;
        if expanded.is_multiple_of(1024) && clock.timed_out() {
            return None;
        }
        if c == goal && t >= settle {
            let mut path = vec![c];
            let (mut cell, mut time) = (c, t);
            while time > 0 {
                cell = parent[&(cell, time)];
                time -= 1;
                path.push(cell);
            }
            path.reverse();
            return Some(path);
        }
        if t >= horizon {
            continue;
        }
        for &n in graph.neighbours(c).iter().chain(std::iter::once(&c)) {
            let t2 = t + 1;
            if parent.contains_key(&(n, t2)) || res.blocked(paths, c, n, t2) {
                continue;
            }
            parent.insert((n, t2), c);
            open.push(Reverse((t2 + h(n, t2), Reverse(t2), n)));
        }
    }
    None
}

pub struct Refiner<'a> {
    pub graph: &'a CellGraph,
    pub dist: &'a [Vec<u32>],
    pub starts: &'a [u32],
    pub goals: &'a [u32],
    pub neighbourhood: usize,
}

impl Refiner<'_> {
    /// Improves `paths` (valid, without trailing waits on the goal) until `clock` runs
    /// out. A neighbourhood's new paths are kept when they cost no more than the old.
    pub fn run(&self, paths: &mut [Path], clock: &Clock, rng: &mut impl Rng) {
        let n = paths.len();
        if n < 2 {
            return;
        }
        let size = self.neighbourhood.min(n);
        let mut chosen = vec![false; n];
        let mut picked = Vec::with_capacity(size);
        let mut round = 0u64;
        while !clock.timed_out() {
            round += 1;
            picked.clear();
            if round.is_multiple_of(2) {
                self.delayed_agent(paths, size, rng, &mut picked);
            } else {
                self.around_a_crossing(paths, size, rng, &mut picked);
            }
            if picked.len() < 2 {
                picked.clear();
                let mut all: Vec<usize> = (0..n).collect();
                all.shuffle(rng);
                picked.extend_from_slice(&all[..size]);
            }
            picked.shuffle(rng);
            let old: u64 = picked.iter().map(|&a| cost(&paths[a])).sum();
            let horizon =
                paths.iter().map(|p| p.len()).max().unwrap_or(0) as u32 + self.graph.len() as u32;
            let backup: Vec<Path> = picked
                .iter()
                .map(|&a| std::mem::take(&mut paths[a]))
                .collect();
            for &a in &picked {
                chosen[a] = true;
            }
            let mut res = Reservations::new(paths, &chosen);
            let mut new = 0;
            let mut complete = true;
            for &a in &picked {
                match plan_one(
                    self.graph,
                    &self.dist[a],
                    self.starts[a],
                    self.goals[a],
                    &res,
                    paths,
                    horizon,
                    clock,
                ) {
                    Some(p) if new + cost(&p) <= old => {
                        new += cost(&p);
                        res.add(a as u32, &p);
                        paths[a] = p;
                    }
                    _ => {
                        complete = false;
                        break;
                    }
                }
            }
            if !complete {
                for (&a, old_path) in picked.iter().zip(backup) {
                    paths[a] = old_path;
                }
            }
            for &a in &picked {
                chosen[a] = false;
            }
        }
    }

    /// One of the most delayed agents (against its shortest path), and agents whose
    /// paths enter the cells it could use at its current cost.
    fn delayed_agent(&self, paths: &[Path], size: usize, rng: &mut impl Rng, out: &mut Vec<usize>) {
        let delay = |i: usize| cost(&paths[i]) - u64::from(self.dist[i][self.starts[i] as usize]);
        let mut delayed: Vec<usize> = (0..paths.len()).filter(|&i| delay(i) > 0).collect();
        if delayed.is_empty() {
            return;
        }
        delayed.sort_by_key(|&i| Reverse(delay(i)));
        let a = delayed[rng.random_range(0..delayed.len().min(4) as u32) as usize];
        out.push(a);
        let from_start = self.graph.distances_to(self.starts[a]);
        let budget = cost(&paths[a]);
        let usable = |c: u32| {
            u64::from(from_start[c as usize]) + u64::from(self.dist[a][c as usize]) <= budget
        };
        let mut others: Vec<usize> = (0..paths.len())
            .filter(|&j| j != a && paths[j].iter().any(|&c| usable(c)))
            .collect();
        others.shuffle(rng);
        out.extend(others.into_iter().take(size - 1));
    }

    /// Agents that pass near a random cell with three or more neighbours.
    fn around_a_crossing(
        &self,
        paths: &[Path],
        size: usize,
        rng: &mut impl Rng,
        out: &mut Vec<usize>,
    ) {
        let crossings: Vec<u32> = (0..self.graph.len() as u32)
            .filter(|&c| self.graph.degree(c) >= 3)
            .collect();
        let Some(&centre) = crossings.choose(rng) else {
            return;
        };
        let mut near = vec![centre];
        let mut k = 0;
        while k < near.len() && near.len() < 4 * size {
            for &n in self.graph.neighbours(near[k]) {
                if !near.contains(&n) {
                    near.push(n);
                }
            }
            k += 1;
        }
        let mut agents: Vec<usize> = (0..paths.len())
            .filter(|&i| paths[i].iter().any(|c| near.contains(c)))
            .collect();
        agents.shuffle(rng);
        out.extend(agents.into_iter().take(size));
    }
}
