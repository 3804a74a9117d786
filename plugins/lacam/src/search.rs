//! LaCAM* (Okumura, AAAI 2023 and IJCAI 2023): a depth-first search over
//! configurations in which each node's successors are generated lazily by PIBT under
//! constraints that a per-node breadth-first tree adds one agent at a time. It is
//! complete: every constraint of every node is eventually tried. Once a goal
//! configuration is found it keeps going (the anytime part): nodes that cannot beat
//! the best plan are dropped, and a shorter way into a known configuration is
//! propagated Dijkstra-style to everything reached from it.
//!
//! Costs here are LaCAM*'s "sum of loss": a step costs one for every agent that is not
//! staying on its goal. The plan's standard sum of costs is computed afterwards.

use crate::pibt::Pibt;
use crate::scatter::Scatter;
use dtzoo_mapf::hash::FastMap;
use dtzoo_mapf::rand::Rng;
use dtzoo_mapf::rand::seq::SliceRandom;
use dtzoo_mapf::{CellGraph, Clock, SolveError};
use std::collections::VecDeque;

/// A low-level node: "agent `who` goes to `cell`", on top of its parent's constraints.
#[derive(Debug, Clone, Copy)]
struct Constraint {
    parent: u32,
    who: u32,
    cell: u32,
    depth: u32,
}

const ROOT: u32 = u32::MAX;

struct Node {
    config: Box<[u32]>,
    parent: u32,
    g: u64,
    h: u64,
    priorities: Box<[f32]>,
    order: Box<[u32]>,
    /// Constraints still to try, breadth first.
    tree: VecDeque<u32>,
    /// Nodes reached from this one (LaCAM*'s graph of configurations).
    successors: Vec<u32>,
}

pub struct Outcome {
    /// Configurations from the starts to the goals.
    pub configs: Vec<Box<[u32]>>,
}

pub struct Search<'a> {
    graph: &'a CellGraph,
    dist: &'a [Vec<u32>],
    goals: &'a [u32],
    pibt: Pibt<'a>,
    nodes: Vec<Node>,
    constraints: Vec<Constraint>,
    explored: FastMap<Box<[u32]>, u32>,
    open: Vec<u32>,
    max_nodes: usize,
    restart_rate: f64,
    reinsert_known: bool,
    max_iterations: u64,
    good_enough: u64,
    patience: Option<Clock>,
}

/// Why a run ended without a plan.
pub enum NoPlan {
    /// Its share of iterations is used up: try again another way.
    Slice,
    Failed(SolveError),
}

impl<'a> Search<'a> {
    pub fn new(
        graph: &'a CellGraph,
        dist: &'a [Vec<u32>],
        goals: &'a [u32],
        swap: bool,
        scatter: Option<&'a Scatter>,
        max_nodes: usize,
    ) -> Search<'a> {
        Search {
            graph,
            dist,
            goals,
            pibt: Pibt::new(graph, dist, goals, swap, scatter),
            nodes: Vec::new(),
            constraints: Vec::new(),
            explored: FastMap::default(),
            open: Vec::new(),
            max_nodes,
            restart_rate: 0.0,
            reinsert_known: true,
            max_iterations: u64::MAX,
            good_enough: u64::MAX,
            patience: None,
        }
    }

    /// Chance of a restart from the root instead of a return to a known node.
    pub fn with_restarts(mut self, rate: f64) -> Self {
        self.restart_rate = rate;
        self
    }

    /// Keep improving past the `refine` clock, up to `patience`, while the plan costs
    /// more than `good_enough`.
    pub fn with_patience(mut self, good_enough: u64, patience: Clock) -> Self {
        self.good_enough = good_enough;
        self.patience = Some(patience);
        self
    }

    /// Before the first plan: return to known nodes (LaCAM*, `true`) or skip them
    /// (LaCAM); and give up without a plan after this many iterations.
    pub fn with_style(mut self, reinsert_known: bool, max_iterations: u64) -> Self {
        self.reinsert_known = reinsert_known;
        self.max_iterations = max_iterations;
        self
    }

    fn heuristic(&self, config: &[u32]) -> u64 {
        config
            .iter()
            .enumerate()
            .map(|(i, &c)| u64::from(self.dist[i][c as usize]))
            .sum()
    }

    /// Sum of loss of one step.
    fn edge_cost(&self, from: &[u32], to: &[u32]) -> u64 {
        from.iter()
            .zip(to)
            .zip(self.goals)
            .filter(|((a, b), g)| !(a == g && b == g))
            .count() as u64
    }

    fn add_node(&mut self, config: Box<[u32]>, parent: u32) -> u32 {
        let n = config.len();
        let priorities: Box<[f32]> = if parent == ROOT {
            let cells = self.graph.len() as f32;
            (0..n)
                .map(|i| self.dist[i][config[i] as usize] as f32 / cells)
                .collect()
        } else {
            let p = &self.nodes[parent as usize].priorities;
            (0..n)
                .map(|i| {
                    if config[i] != self.goals[i] {
                        p[i] + 1.0
                    } else {
                        p[i] - p[i].floor()
                    }
                })
                .collect()
        };
        let mut order: Box<[u32]> = (0..n as u32).collect();
        order.sort_by(|&a, &b| priorities[b as usize].total_cmp(&priorities[a as usize]));
        let (g, h) = if parent == ROOT {
            (0, self.heuristic(&config))
        } else {
            let pn = &self.nodes[parent as usize];
            (
                pn.g + self.edge_cost(&pn.config, &config),
                self.heuristic(&config),
            )
        };
        let root_constraint = self.constraints.len() as u32;
        self.constraints.push(Constraint {
            parent: ROOT,
            who: 0,
            cell: 0,
            depth: 0,
        });
        let id = self.nodes.len() as u32;
        self.explored.insert(config.clone(), id);
        self.nodes.push(Node {
            config,
            parent,
            g,
            h,
            priorities,
            order,
            tree: VecDeque::from([root_constraint]),
            successors: Vec::new(),
        });
        id
    }

    /// Runs until the search space is exhausted, the first plan (`anytime` off), or
    /// the clocks: `clock` bounds the whole run, `refine` the improvement of a plan once
    /// there is one.
    /// (One search loop, as lacam3's own: every branch reads and writes the open list,
    /// the explored table and both clocks, so it stays one function.)
    pub fn run(
        &mut self,
        starts: &[u32],
        anytime: bool,
        clock: &Clock,
        refine: &Clock,
        rng: &mut impl Rng,
    ) -> Result<Outcome, NoPlan> {
        let n = starts.len();
        let start = self.add_node(starts.into(), ROOT);
        self.open.push(start);
        let mut best: Option<u32> = None;
        let mut next = Vec::with_capacity(n);
        let mut fixed: Vec<(u32, u32)> = Vec::with_capacity(n);
        let mut cells = [0u32; 5];
        let mut iterations: u64 = 0;
        let mut exhausted = false;
        loop {
            iterations += 1;
            if iterations.is_multiple_of(32)
                && (clock.timed_out()
                    || best.is_some_and(|b| {
                        // A plan far from the lower bound is worth more of LaCAM*'s
                        // rewiring (it shortens plans of thousands of steps that LNS
                        // cannot), up to the `patience` clock.
                        let poor = self.nodes[b as usize].g > self.good_enough;
                        refine.timed_out() && !poor
                            || self.patience.as_ref().is_none_or(Clock::timed_out)
                    }))
            {
                break;
            }
            if self.nodes.len() >= self.max_nodes
                || best.is_none() && iterations > self.max_iterations
            {
                break;
            }
            let Some(&top) = self.open.last() else {
                exhausted = true;
                break;
            };
            let node = &self.nodes[top as usize];
            if let Some(b) = best
                && node.g + node.h >= self.nodes[b as usize].g
            {
                self.open.pop();
                continue;
            }
            if best.is_none() && *node.config == *self.goals {
                best = Some(top);
                if !anytime {
                    break;
                }
                self.open.pop();
                continue;
            }
            let Some(cid) = self.nodes[top as usize].tree.pop_front() else {
                self.open.pop();
                continue;
            };
            let c = self.constraints[cid as usize];
            if (c.depth as usize) < n {
                let node = &self.nodes[top as usize];
                let who = node.order[c.depth as usize];
                let here = node.config[who as usize];
                let around = self.graph.neighbours(here);
                let k = around.len() + 1;
                cells[..around.len()].copy_from_slice(around);
                cells[around.len()] = here;
                cells[..k].shuffle(rng);
                for &cell in &cells[..k] {
                    let child = self.constraints.len() as u32;
                    self.constraints.push(Constraint {
                        parent: cid,
                        who,
                        cell,
                        depth: c.depth + 1,
                    });
                    self.nodes[top as usize].tree.push_back(child);
                }
            }
            fixed.clear();
            let mut at = cid;
            while at != ROOT {
                let k = self.constraints[at as usize];
                if k.depth > 0 {
                    fixed.push((k.who, k.cell));
                }
                at = k.parent;
            }
            fixed.reverse();
            let node = &self.nodes[top as usize];
            if !self
                .pibt
                .step(&node.config, &fixed, &node.order, rng, &mut next)
            {
                continue;
            }
            if let Some(&known) = self.explored.get(next.as_slice()) {
                self.link(top, known);
                // Back on the stack (LaCAM*), now and then replaced by a restart from the
                // root; or, before the first plan in the `skip` style, not at all (LaCAM):
                // the node stays on top and tries its next constraint, which gets the
                // search out of a region that it would otherwise circle in.
                if best.is_some() || self.reinsert_known {
                    let again = if rng.random::<f64>() < self.restart_rate {
                        start
                    } else {
                        known
                    };
                    self.open.push(again);
                }
            } else {
                let child = self.add_node(next.as_slice().into(), top);
                self.nodes[top as usize].successors.push(child);
                if *self.nodes[child as usize].config == *self.goals {
                    match best {
                        Some(b) if self.nodes[b as usize].g <= self.nodes[child as usize].g => {}
                        _ => {
                            best = Some(child);
                            if !anytime {
                                break;
                            }
                        }
                    }
                    continue;
                }
                self.open.push(child);
            }
        }
        let Some(goal) = best else {
            return Err(if exhausted {
                NoPlan::Failed(SolveError::Unsolvable(
                    "LaCAM explored every configuration".into(),
                ))
            } else if clock.timed_out() {
                NoPlan::Failed(clock.timeout())
            } else {
                NoPlan::Slice // the iterations or the memory of this run are used up
            });
        };
        let mut configs = Vec::new();
        let mut at = goal;
        while at != ROOT {
            configs.push(self.nodes[at as usize].config.clone());
            at = self.nodes[at as usize].parent;
        }
        configs.reverse();
        Ok(Outcome { configs })
    }

    /// Records that `to` is reached from `from`; if that is a shorter way, rewrites
    /// the costs and parents of everything reached from `to` (Dijkstra).
    fn link(&mut self, from: u32, to: u32) {
        if !self.nodes[from as usize].successors.contains(&to) {
            self.nodes[from as usize].successors.push(to);
        }
        let mut queue = VecDeque::from([from]);
        while let Some(u) = queue.pop_front() {
            for k in 0..self.nodes[u as usize].successors.len() {
                let v = self.nodes[u as usize].successors[k];
                let g = self.nodes[u as usize].g
                    + self.edge_cost(
                        &self.nodes[u as usize].config,
                        &self.nodes[v as usize].config,
                    );
                if g < self.nodes[v as usize].g {
                    self.nodes[v as usize].g = g;
                    self.nodes[v as usize].parent = u;
                    queue.push_back(v);
                }
            }
        }
    }
}
