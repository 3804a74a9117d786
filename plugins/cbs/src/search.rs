//! The high level: best-first search over constraint trees (Sharon et al. 2015), with
//! the improvements of ICBS and CBSH: cardinal conflicts are split first, a child that
//! costs no more but has fewer conflicts is taken into its parent instead of
//! branching (bypass), and nodes are ordered by cost plus the CG heuristic.

use crate::conflict::{self, Class, Conflict, Place};
use crate::constraint::{Constraint, Constraints};
use crate::heuristic;
use crate::low_level;
use crate::mdd::Mdd;
use crate::paths::{ConflictTable, Path, cost};
use dtzoo_mapf::{CellGraph, Clock, SolveError};
use std::cell::OnceCell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::rc::Rc;

/// What the search may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    pub cardinal_first: bool,
    pub bypass: bool,
    pub heuristic: bool,
}

struct Node {
    parent: u32,
    constraint: Option<Constraint>,
    paths: Vec<Rc<Path>>,
    mdds: Vec<Rc<OnceCell<Mdd>>>,
    conflicts: Vec<Conflict>,
    cost: u64,
    h: u64,
}

const ROOT: u32 = u32::MAX;

enum Expansion {
    /// The node's children (none when the constraints leave no path).
    Children(Vec<u32>),
    /// A child as cheap and with fewer conflicts was taken into the node.
    Bypassed,
}

pub struct Search<'a> {
    graph: &'a CellGraph,
    dist: &'a [Vec<u32>],
    starts: &'a [u32],
    goals: &'a [u32],
    options: Options,
    nodes: Vec<Node>,
    pub generated: u64,
}

impl<'a> Search<'a> {
    pub fn new(
        graph: &'a CellGraph,
        dist: &'a [Vec<u32>],
        starts: &'a [u32],
        goals: &'a [u32],
        options: Options,
    ) -> Self {
        Search {
            graph,
            dist,
            starts,
            goals,
            options,
            nodes: Vec::new(),
            generated: 0,
        }
    }

    /// The constraints on `agent` at node `id` (and above it), plus `extra`.
    fn constraints(&self, mut id: u32, agent: u32, extra: Option<Constraint>) -> Constraints {
        let mut list: Vec<Constraint> = extra.into_iter().collect();
        while id != ROOT {
            let node = &self.nodes[id as usize];
            if let Some(c) = node.constraint.filter(|c| c.agent() == agent) {
                list.push(c);
            }
            id = node.parent;
        }
        Constraints::new(self.goals[agent as usize], list.into_iter())
    }

    fn replan(
        &self,
        agent: u32,
        constraints: &Constraints,
        paths: &[Rc<Path>],
        clock: &Clock,
    ) -> Result<Option<Path>, SolveError> {
        let others = paths
            .iter()
            .enumerate()
            .filter(|&(i, _)| i as u32 != agent)
            .map(|(_, p)| p.as_ref());
        let table = ConflictTable::new(others);
        let a = agent as usize;
        low_level::plan(
            self.graph,
            &self.dist[a],
            self.starts[a],
            self.goals[a],
            constraints,
            &table,
            clock,
        )
    }

    fn mdd<'n>(&self, node: &'n Node, id: u32, agent: u32) -> &'n Mdd {
        node.mdds[agent as usize].get_or_init(|| {
            let a = agent as usize;
            let constraints = self.constraints(id, agent, None);
            let len = node.paths[a].len() - 1;
            Mdd::new(
                self.graph,
                &self.dist[a],
                self.starts[a],
                self.goals[a],
                len,
                &constraints,
            )
        })
    }

    /// Finds node `id`'s conflicts, classifies them when cardinality matters, and sets
    /// its heuristic.
    fn evaluate(&mut self, id: u32) {
        let node = &self.nodes[id as usize];
        let mut conflicts = conflict::find(&node.paths, self.graph.len());
        if self.options.cardinal_first || self.options.heuristic {
            for c in &mut conflicts {
                let (ma, mb) = (self.mdd(node, id, c.a), self.mdd(node, id, c.b));
                conflict::classify(c, ma, mb);
            }
        }
        let h = if self.options.heuristic {
            heuristic::cg(&conflicts)
        } else {
            0
        };
        let node = &mut self.nodes[id as usize];
        node.conflicts = conflicts;
        node.h = h;
    }

    /// The conflict to split on: cardinal before semi-cardinal before the rest, then
    /// the earliest.
    fn choose(&self, node: &Node) -> Conflict {
        *node
            .conflicts
            .iter()
            .min_by_key(|c| {
                (
                    if self.options.cardinal_first {
                        c.class
                    } else {
                        Class::NonCardinal
                    },
                    c.t,
                    c.a,
                    c.b,
                )
            })
            .expect("a node with conflicts")
    }

    /// An optimal set of paths, or why there is none within the budget.
    pub fn run(&mut self, clock: &Clock) -> Result<Vec<Rc<Path>>, SolveError> {
        let n = self.starts.len();
        let mut paths: Vec<Rc<Path>> = Vec::with_capacity(n);
        for agent in 0..n as u32 {
            let none = Constraints::new(self.goals[agent as usize], std::iter::empty());
            let path = self.replan(agent, &none, &paths, clock)?.ok_or_else(|| {
                SolveError::Unsolvable(format!("agent {agent} cannot reach its goal"))
            })?;
            paths.push(Rc::new(path));
        }
        self.nodes.push(Node {
            parent: ROOT,
            constraint: None,
            cost: paths.iter().map(|p| cost(p)).sum(),
            mdds: (0..n).map(|_| Rc::new(OnceCell::new())).collect(),
            paths,
            conflicts: Vec::new(),
            h: 0,
        });
        self.evaluate(0);
        let mut open = BinaryHeap::new();
        let root = &self.nodes[0];
        open.push(Reverse((root.cost + root.h, root.conflicts.len(), 0u32)));
        while let Some(Reverse((_, _, id))) = open.pop() {
            clock.check(self.generated)?;
            if self.nodes[id as usize].conflicts.is_empty() {
                return Ok(self.nodes[id as usize].paths.clone());
            }
            match self.expand(id, clock)? {
                Expansion::Children(children) => {
                    for child in children {
                        let node = &self.nodes[child as usize];
                        open.push(Reverse((node.cost + node.h, node.conflicts.len(), child)));
                    }
                }
                Expansion::Bypassed => {
                    // The node took a better child's paths: back to the queue.
                    let node = &self.nodes[id as usize];
                    open.push(Reverse((node.cost + node.h, node.conflicts.len(), id)));
                }
            }
        }
        Err(SolveError::Unsolvable(
            "the constraint tree is exhausted".into(),
        ))
    }

    /// Splits node `id` on its chosen conflict, or improves the node by bypass.
    fn expand(&mut self, id: u32, clock: &Clock) -> Result<Expansion, SolveError> {
        let node = &self.nodes[id as usize];
        let c = self.choose(node);
        let split = match c.place {
            Place::Vertex { cell } => [
                Constraint::Vertex {
                    agent: c.a,
                    cell,
                    t: c.t,
                },
                Constraint::Vertex {
                    agent: c.b,
                    cell,
                    t: c.t,
                },
            ],
            Place::Edge { from, to } => [
                Constraint::Edge {
                    agent: c.a,
                    from,
                    cell: to,
                    t: c.t,
                },
                Constraint::Edge {
                    agent: c.b,
                    from: to,
                    cell: from,
                    t: c.t,
                },
            ],
        };
        let mut children = Vec::with_capacity(2);
        for constraint in split {
            let agent = constraint.agent();
            let constraints = self.constraints(id, agent, Some(constraint));
            let node = &self.nodes[id as usize];
            let Some(path) = self.replan(agent, &constraints, &node.paths, clock)? else {
                continue;
            };
            self.generated += 1;
            let mut paths = node.paths.clone();
            let old = cost(&paths[agent as usize]);
            let new = cost(&path);
            paths[agent as usize] = Rc::new(path);
            let mut mdds = node.mdds.clone();
            mdds[agent as usize] = Rc::new(OnceCell::new());
            let child_id = self.nodes.len() as u32;
            self.nodes.push(Node {
                parent: id,
                constraint: Some(constraint),
                cost: node.cost - old + new,
                paths,
                mdds,
                conflicts: Vec::new(),
                h: 0,
            });
            self.evaluate(child_id);
            let (child, parent) = (&self.nodes[child_id as usize], &self.nodes[id as usize]);
            if self.options.bypass
                && child.cost == parent.cost
                && child.conflicts.len() < parent.conflicts.len()
            {
                // The child's paths obey the parent's constraints too: the parent takes
                // them, and is judged again under its own constraints.
                let child = self.nodes.pop().expect("the child just pushed");
                let parent = &mut self.nodes[id as usize];
                parent.paths = child.paths;
                parent.mdds = child.mdds;
                parent.mdds[agent as usize] = Rc::new(OnceCell::new());
                self.evaluate(id);
                return Ok(Expansion::Bypassed);
            }
            children.push(child_id);
        }
        Ok(Expansion::Children(children))
    }
}
