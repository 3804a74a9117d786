//! Multi-valued decision diagrams: every (cell, time) on some shortest path of an agent
//! under its constraints. A level of width one means the agent has no choice there,
//! which is what makes a conflict cardinal.

use crate::constraint::{Constraint, Constraints};
use dtzoo_mapf::CellGraph;
use dtzoo_mapf::hash::FastSet;

#[derive(Debug, Clone)]
pub struct Mdd {
    /// `levels[t]`: the cells the agent may be on at time t, sorted.
    levels: Vec<Vec<u32>>,
    goal: u32,
}

impl Mdd {
    /// The MDD of paths of exactly `cost` moves that end on `goal` for good.
    pub fn new(
        graph: &CellGraph,
        dist: &[u32],
        start: u32,
        goal: u32,
        cost: usize,
        constraints: &Constraints,
    ) -> Mdd {
        let mut levels: Vec<Vec<u32>> = Vec::with_capacity(cost + 1);
        levels.push(vec![start]);
        let mut next = FastSet::default();
        for t in 0..cost {
            next.clear();
            let t2 = t as u32 + 1;
            for &u in &levels[t] {
                for &v in graph.neighbours(u).iter().chain(std::iter::once(&u)) {
                    if t + 1 + dist[v as usize] as usize <= cost && constraints.allows(u, v, t2) {
                        next.insert(v);
                    }
                }
            }
            let mut level: Vec<u32> = next.iter().copied().collect();
            level.sort_unstable();
            levels.push(level);
        }
        levels[cost].retain(|&v| v == goal);
        for t in (0..cost).rev() {
            let (head, tail) = levels.split_at_mut(t + 1);
            let later = &tail[0];
            let t2 = t as u32 + 1;
            head[t].retain(|&u| {
                graph
                    .neighbours(u)
                    .iter()
                    .chain(std::iter::once(&u))
                    .any(|&v| later.binary_search(&v).is_ok() && constraints.allows(u, v, t2))
            });
        }
        Mdd { levels, goal }
    }

    /// Whether every path of the diagram is on `cell` at some time from `t` on (a level
    /// holding `cell` alone); `cell` is not the agent's goal.
    pub fn always_on_from(&self, t: u32, cell: u32) -> bool {
        self.levels
            .iter()
            .skip(t as usize)
            .any(|level| level.len() == 1 && level[0] == cell)
    }

    /// Whether some path of the diagram keeps off every (cell, time) of `barred`
    /// (edge constraints between levels are not rechecked: a yes may be too hopeful,
    /// which only makes a conflict look easier).
    pub fn avoids(&self, graph: &CellGraph, barred: &[(u32, u32)]) -> bool {
        let depth = self.levels.len() - 1;
        if barred
            .iter()
            .any(|&(cell, t)| t as usize > depth && cell == self.goal)
        {
            return false; // every path has settled on the goal by then
        }
        let free = |cell: u32, t: usize| !barred.contains(&(cell, t as u32));
        let mut reach: Vec<u32> = self.levels[0].clone();
        for (t, level) in self.levels.iter().enumerate().skip(1) {
            reach = level
                .iter()
                .copied()
                .filter(|&v| {
                    free(v, t)
                        && reach
                            .iter()
                            .any(|&u| u == v || graph.neighbours(u).contains(&v))
                })
                .collect();
            if reach.is_empty() {
                return false;
            }
        }
        true
    }

    /// Whether some path of the diagram breaks `k` (a vertex or barred constraint; the
    /// others are never laid on a diagram's agent from outside).
    pub fn meets(&self, k: Constraint) -> bool {
        let has = |level: &Vec<u32>, cell: u32| level.binary_search(&cell).is_ok();
        match k {
            Constraint::Vertex { cell, t, .. } => self
                .levels
                .get(t as usize)
                .map_or(cell == self.goal, |level| has(level, cell)),
            Constraint::Barred { cell, t, .. } => {
                cell == self.goal || self.levels.iter().skip(t as usize).any(|l| has(l, cell))
            }
            _ => true,
        }
    }

    /// The only cell at time `t`, if the agent has no choice there.
    pub fn single(&self, t: usize) -> Option<u32> {
        match self.levels.get(t) {
            None => Some(self.goal), // it has settled on its goal
            Some(level) if level.len() == 1 => Some(level[0]),
            Some(_) => None,
        }
    }
}
