//! The high level: best-first search over constraint trees (Sharon et al. 2015), with
//! the improvements of ICBS and CBSH: cardinal conflicts are split first, a child that
//! costs no more but has fewer conflicts is taken into its parent instead of
//! branching (bypass), and nodes are ordered by cost plus an admissible heuristic (CG,
//! or WDG: see `wdg`). As in CBSH2-RTC, a child is classified and its heuristic
//! computed only when it is first popped; until then its parent's f bounds it.

use crate::conflict::{self, Class, Conflict, Place};
use crate::constraint::{Constraint, Constraints};
use crate::corridor;
use crate::heuristic::{self, Heuristic};
use crate::low_level;
use crate::mdd::Mdd;
use crate::paths::{ConflictTable, Path, at, cost};
use crate::rectangle;
use crate::wdg;
use dtzoo_mapf::hash::FastMap;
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
    pub heuristic: Heuristic,
    /// Target reasoning (Li et al. 2020): a conflict on a goal after its agent settled
    /// there splits by whether that agent arrives later or the other keeps off for good.
    pub target: bool,
    /// Rectangle reasoning (Li et al. 2019): a vertex conflict inside a rectangle both
    /// agents cross splits by a barrier on each agent (see `rectangle`).
    pub rectangle: bool,
    /// Corridor reasoning (Li et al. 2020): agents meeting head-on in a corridor split
    /// by which one waits until the other could have crossed it (see `corridor`).
    pub corridor: bool,
    /// Disjoint splitting (Li et al. 2019): a vertex conflict splits into "the agent is
    /// on the cell then, and every other agent off it" and "it is off it".
    pub disjoint: bool,
}

struct Node {
    parent: u32,
    /// The constraints this node adds to its parent's.
    added: Vec<Constraint>,
    paths: Vec<Rc<Path>>,
    mdds: Vec<Rc<OnceCell<Mdd>>>,
    conflicts: Vec<Conflict>,
    cost: u64,
    /// A lower bound on the extra cost of its subtree: its parent's f less its cost
    /// until it is evaluated, then also its own heuristic.
    h: u64,
    /// Whether its conflicts are classified and `h` computed (on its first pop).
    evaluated: bool,
}

const ROOT: u32 = u32::MAX;

/// How a search ended, short of an error.
enum Outcome {
    Solved(Vec<Rc<Path>>),
    /// Past its node limit, with a lower bound on the least cost.
    GaveUp {
        bound: u64,
    },
}

enum Expansion {
    /// The node's children (none when the constraints leave no path).
    Children(Vec<u32>),
    /// A child as cheap and with fewer conflicts was taken into the node.
    Bypassed,
}

pub struct Search<'a> {
    graph: &'a CellGraph,
    dist: Vec<&'a [u32]>,
    starts: Vec<u32>,
    goals: Vec<u32>,
    /// Constraints on each agent that hold at every node (a pair's sub-search starts
    /// under the constraints of the node it estimates).
    base: Vec<Vec<Constraint>>,
    options: Options,
    /// A sub-search's own node limit: past it, it gives up with a bound.
    node_limit: Option<u64>,
    nodes: Vec<Node>,
    pairs: wdg::Cache,
    distances: corridor::Distances,
    pub generated: u64,
}

impl<'a> Search<'a> {
    pub fn new(
        graph: &'a CellGraph,
        dist: &'a [Vec<u32>],
        starts: &[u32],
        goals: &[u32],
        options: Options,
    ) -> Self {
        Search {
            graph,
            dist: dist.iter().map(Vec::as_slice).collect(),
            starts: starts.to_vec(),
            goals: goals.to_vec(),
            base: vec![Vec::new(); starts.len()],
            options,
            node_limit: None,
            nodes: Vec::new(),
            pairs: wdg::Cache::default(),
            distances: corridor::Distances::default(),
            generated: 0,
        }
    }

    /// The two-agent search of `key`'s pair under its constraints, renumbered 0 and 1,
    /// that gives up after `node_limit` nodes.
    fn pair(&self, key: &wdg::Key, node_limit: u64) -> Search<'a> {
        let [ca, cb] = key.constraints();
        let renumbered = |list: &[Constraint], to: u32| -> Vec<Constraint> {
            list.iter().map(|c| c.for_agent(to)).collect()
        };
        let (a, b) = (key.pair().0 as usize, key.pair().1 as usize);
        Search {
            graph: self.graph,
            dist: vec![self.dist[a], self.dist[b]],
            starts: vec![self.starts[a], self.starts[b]],
            goals: vec![self.goals[a], self.goals[b]],
            base: vec![renumbered(ca, 0), renumbered(cb, 1)],
            options: Options {
                heuristic: Heuristic::Cg,
                ..self.options
            },
            node_limit: Some(node_limit),
            nodes: Vec::new(),
            pairs: wdg::Cache::default(),
            distances: corridor::Distances::default(),
            generated: 0,
        }
    }

    /// Every constraint on `agent` at node `id`: the tree's above it and the base's,
    /// with (`visits`) or without the other agents' visits that keep it off their cells.
    fn constraint_list(&self, mut id: u32, agent: u32, visits: bool) -> Vec<Constraint> {
        let mut list = self.base[agent as usize].clone();
        while id != ROOT {
            let node = &self.nodes[id as usize];
            for &c in &node.added {
                if c.agent() == agent || visits {
                    list.extend(on(agent, c, &self.goals));
                }
            }
            id = node.parent;
        }
        list
    }

    /// The constraints on `agent` at node `id` (and above it), plus those of `extra`
    /// on it.
    fn constraints(&self, id: u32, agent: u32, extra: &[Constraint]) -> Constraints {
        let list = self.constraint_list(id, agent, true);
        let extra = extra.iter().filter_map(|&c| on(agent, c, &self.goals));
        Constraints::new(self.goals[agent as usize], list.into_iter().chain(extra))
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
            self.dist[a],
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
            let constraints = self.constraints(id, agent, &[]);
            let len = node.paths[a].len() - 1;
            Mdd::new(
                self.graph,
                self.dist[a],
                self.starts[a],
                self.goals[a],
                len,
                &constraints,
            )
        })
    }

    /// Finds node `id`'s conflicts, unclassified: all that bypass and the goal test need.
    fn detect(&mut self, id: u32) {
        let node = &self.nodes[id as usize];
        let mut conflicts = conflict::find(&node.paths, self.graph.len());
        if self.options.target {
            conflict::mark_targets(&mut conflicts, &node.paths, &self.goals);
        }
        let node = &mut self.nodes[id as usize];
        node.conflicts = conflicts;
        node.evaluated = false;
    }

    /// Classifies node `id`'s conflicts and raises its heuristic. Done on a node's first
    /// pop, as CBSH2-RTC does, so the nodes never expanded cost no diagrams or pair
    /// searches.
    fn evaluate(&mut self, id: u32, clock: &Clock) -> Result<(), SolveError> {
        let mut conflicts = std::mem::take(&mut self.nodes[id as usize].conflicts);
        let node = &self.nodes[id as usize];
        let options = self.options;
        if options.cardinal_first || options.heuristic != Heuristic::None || options.rectangle {
            for c in &mut conflicts {
                let (ma, mb) = (self.mdd(node, id, c.a), self.mdd(node, id, c.b));
                conflict::classify(c, ma, mb);
            }
        }
        // Corridors need no diagrams: they apply whether or not conflicts are classified.
        if options.corridor {
            let mut distances = std::mem::take(&mut self.distances);
            let mut constraints: FastMap<u32, Constraints> = FastMap::default();
            let mut arrival = |agent: u32, to: u32, not_from: Option<u32>, cap: u32| {
                let start = self.starts[agent as usize];
                let k = constraints
                    .entry(agent)
                    .or_insert_with(|| self.constraints(id, agent, &[]));
                let dist = distances.to(self.graph, to, not_from);
                // Unconstrained, the distance is the graph's.
                if k.is_empty() {
                    let d = dist[start as usize];
                    (d != u32::MAX).then(|| d.min(cap))
                } else {
                    corridor::arrival(self.graph, start, to, not_from, k, dist, cap)
                }
            };
            for c in &mut conflicts {
                if let Some(place) = corridor::find(self.graph, &node.paths, c, &mut arrival) {
                    c.place = place; // as hard as the conflict it stands for
                }
            }
            self.distances = distances;
        }
        // Rectangles replace what is left of the vertex conflicts (classified above).
        if options.rectangle {
            for c in conflicts.iter_mut().filter(|c| c.class != Class::Cardinal) {
                let (ma, mb) = (self.mdd(node, id, c.a), self.mdd(node, id, c.b));
                if let Some((place, class)) = rectangle::find(self.graph, &node.paths, c, ma, mb) {
                    (c.place, c.class) = (place, class);
                }
            }
        }
        let h = match self.options.heuristic {
            Heuristic::None => 0,
            Heuristic::Cg => heuristic::cg(&conflicts),
            Heuristic::Wdg => self.wdg(id, &conflicts, clock)?,
        };
        let node = &mut self.nodes[id as usize];
        node.conflicts = conflicts;
        node.h = node.h.max(h);
        node.evaluated = true;
        Ok(())
    }

    /// The WDG heuristic of node `id`: each conflicting pair's extra cost, from its
    /// own two-agent search or the cache of them, then the edge-weighted vertex cover.
    fn wdg(&mut self, id: u32, conflicts: &[Conflict], clock: &Clock) -> Result<u64, SolveError> {
        // One edge a pair: its weight is what its hardest conflict's class proves.
        let mut pairs: Vec<&Conflict> = Vec::with_capacity(conflicts.len());
        for c in conflicts {
            match pairs.iter_mut().find(|p| (p.a, p.b) == (c.a, c.b)) {
                Some(p) if c.class < p.class => *p = c,
                Some(_) => {}
                None => pairs.push(c),
            }
        }
        let mut edges = Vec::with_capacity(pairs.len());
        for c in pairs {
            // Without the third agents' visits a pair's problem is looser, so its least
            // cost is still a lower bound, and a visit leaves the other pairs' keys alone.
            let key = wdg::Key::new(
                (c.a, c.b),
                self.constraint_list(id, c.a, false),
                self.constraint_list(id, c.b, false),
            );
            let pair = match self.pairs.get(&key) {
                Some(pair) => pair,
                None => {
                    let mut sub = self.pair(&key, wdg::PAIR_NODES);
                    // The pair's corridors are the node's: it shares their distances.
                    sub.distances = std::mem::take(&mut self.distances);
                    let pair = sub.solve_pair(clock);
                    self.distances = sub.distances;
                    let pair = pair?;
                    self.pairs.put(key, pair);
                    pair
                }
            };
            // The extra cost over this node's two paths, or what `c`'s class proves.
            let node = &self.nodes[id as usize];
            let now = cost(&node.paths[c.a as usize]) + cost(&node.paths[c.b as usize]);
            let weight = match pair {
                wdg::Pair::Cost(least) => least.saturating_sub(now),
                wdg::Pair::GaveUp { bound } => bound
                    .saturating_sub(now)
                    .max(u64::from(c.class == Class::Cardinal)),
                wdg::Pair::Unsolvable => wdg::UNSOLVABLE,
            };
            edges.push((c.a, c.b, weight));
        }
        Ok(wdg::cover(&edges))
    }

    /// This two-agent search's outcome, for WDG.
    fn solve_pair(&mut self, clock: &Clock) -> Result<wdg::Pair, SolveError> {
        match self.search(clock) {
            Ok(Outcome::Solved(paths)) => Ok(wdg::Pair::Cost(paths.iter().map(|p| cost(p)).sum())),
            Ok(Outcome::GaveUp { bound }) => Ok(wdg::Pair::GaveUp { bound }),
            Err(SolveError::Unsolvable(_)) => Ok(wdg::Pair::Unsolvable),
            Err(e) => Err(e),
        }
    }

    /// The conflict to split on: cardinal before semi-cardinal before the rest, then
    /// target before corridor before rectangle before the plain ones (the reasoned
    /// splits cut more), then the earliest.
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
                    c.place.rank(),
                    c.t,
                    c.a,
                    c.b,
                )
            })
            .expect("a node with conflicts")
    }

    /// An optimal set of paths, or why there is none within the budget.
    pub fn run(&mut self, clock: &Clock) -> Result<Vec<Rc<Path>>, SolveError> {
        match self.search(clock)? {
            Outcome::Solved(paths) => Ok(paths),
            Outcome::GaveUp { .. } => Err(SolveError::Unsolvable("gave up".into())),
        }
    }

    /// [`Search::run`], or a lower bound on the cost past the search's own node limit.
    fn search(&mut self, clock: &Clock) -> Result<Outcome, SolveError> {
        let n = self.starts.len();
        let mut paths: Vec<Rc<Path>> = Vec::with_capacity(n);
        for agent in 0..n as u32 {
            let base = self.constraints(ROOT, agent, &[]);
            let path = self.replan(agent, &base, &paths, clock)?.ok_or_else(|| {
                SolveError::Unsolvable(format!("agent {agent} cannot reach its goal"))
            })?;
            paths.push(Rc::new(path));
        }
        self.nodes.push(Node {
            parent: ROOT,
            added: Vec::new(),
            cost: paths.iter().map(|p| cost(p)).sum(),
            mdds: (0..n).map(|_| Rc::new(OnceCell::new())).collect(),
            paths,
            conflicts: Vec::new(),
            h: 0,
            evaluated: false,
        });
        self.detect(0);
        let mut open = BinaryHeap::new();
        let root = &self.nodes[0];
        open.push(Reverse((root.cost, root.conflicts.len(), 0u32)));
        while let Some(Reverse((f, _, id))) = open.pop() {
            match self.node_limit {
                // The least f in the queue bounds every solution below it.
                Some(limit) if self.generated > limit => return Ok(Outcome::GaveUp { bound: f }),
                Some(_) if clock.timed_out() => return Err(clock.timeout()),
                Some(_) => {}
                None => clock.check(self.generated)?,
            }
            if self.nodes[id as usize].conflicts.is_empty() {
                return Ok(Outcome::Solved(self.nodes[id as usize].paths.clone()));
            }
            if !self.nodes[id as usize].evaluated {
                // Back to the queue at its evaluated f: it may no longer be the least.
                self.evaluate(id, clock)?;
                let node = &self.nodes[id as usize];
                open.push(Reverse((node.cost + node.h, node.conflicts.len(), id)));
                continue;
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

    /// The agent of vertex conflict `c` that a disjoint split puts on the cell: one
    /// with no other way at that time, if there is one.
    fn positive(&self, id: u32, c: &Conflict) -> Option<u32> {
        let Place::Vertex { cell } = c.place else {
            return None;
        };
        if !self.options.disjoint {
            return None;
        }
        let node = &self.nodes[id as usize];
        let forced = |x: u32| self.mdd(node, id, x).single(c.t as usize) == Some(cell);
        Some(if !forced(c.a) && forced(c.b) {
            c.b
        } else {
            c.a
        })
    }

    /// Splits node `id` on its chosen conflict, or improves the node by bypass.
    /// (One node's expansion: the bypass, then both children, each replanned and
    /// costed, in CBS's order.)
    fn expand(&mut self, id: u32, clock: &Clock) -> Result<Expansion, SolveError> {
        let node = &self.nodes[id as usize];
        let c = self.choose(node);
        let positive = self.positive(id, &c);
        let mut children = Vec::with_capacity(2);
        'child: for (agent, added) in split(&c, self.graph, &self.starts, positive) {
            let node = &self.nodes[id as usize];
            let (mut paths, mut total) = (node.paths.clone(), node.cost);
            let parent_f = node.cost + node.h;
            let mut mdds = node.mdds.clone();
            // The agent the split constrains, then any other that a visit keeps off its
            // cell or an agent settled on its goal keeps off that goal.
            let mut replanned = vec![agent];
            for k in &added {
                let others = (0..paths.len() as u32).filter(|&x| x != k.agent() && x != agent);
                match *k {
                    Constraint::Visit { cell, t, .. } => replanned
                        .extend(others.filter(|&x| at(&paths[x as usize], t as usize) == cell)),
                    // Settled by t, its agent keeps every other off its goal from t on.
                    Constraint::Finished { agent: s, t } => {
                        let goal = self.goals[s as usize];
                        replanned.extend(others.filter(|&x| {
                            paths[x as usize]
                                .iter()
                                .skip(t as usize)
                                .any(|&v| v == goal)
                        }))
                    }
                    _ => {}
                }
            }
            for &x in &replanned {
                let constraints = self.constraints(id, x, &added);
                let Some(path) = self.replan(x, &constraints, &paths, clock)? else {
                    continue 'child;
                };
                total = total - cost(&paths[x as usize]) + cost(&path);
                paths[x as usize] = Rc::new(path);
                mdds[x as usize] = Rc::new(OnceCell::new());
            }
            self.generated += 1;
            for c in &added {
                mdds[c.agent() as usize] = Rc::new(OnceCell::new());
                // Another agent's diagram is shared with the parent and the sibling:
                // it is kept only if built and not narrowed by what `c` bars it from.
                for x in 0..mdds.len() as u32 {
                    let Some(k) = on(x, *c, &self.goals).filter(|_| x != c.agent()) else {
                        continue;
                    };
                    if mdds[x as usize].get().is_none_or(|m| m.meets(k)) {
                        mdds[x as usize] = Rc::new(OnceCell::new());
                    }
                }
            }
            let child_id = self.nodes.len() as u32;
            self.nodes.push(Node {
                parent: id,
                added,
                cost: total,
                paths,
                mdds,
                conflicts: Vec::new(),
                h: parent_f.saturating_sub(total),
                evaluated: false,
            });
            self.detect(child_id);
            let (child, parent) = (&self.nodes[child_id as usize], &self.nodes[id as usize]);
            if self.options.bypass
                && child.cost == parent.cost
                && child.conflicts.len() < parent.conflicts.len()
            {
                // The child's paths obey the parent's constraints too: the parent takes
                // them, and is judged again under its own constraints.
                let child = self.nodes.pop().expect("the child just pushed");
                // Its diagrams fit the parent too: the child, never evaluated, built none
                // under its own constraints, and kept only the parent's untouched ones.
                let parent = &mut self.nodes[id as usize];
                parent.paths = child.paths;
                parent.mdds = child.mdds;
                // Its h still bounds its subtree: the same constraints, the same cost.
                self.detect(id);
                return Ok(Expansion::Bypassed);
            }
            children.push(child_id);
        }
        Ok(Expansion::Children(children))
    }
}

/// `c` as a constraint on `agent`, if it is one: a visit by another agent keeps it off
/// the cell then, and another settled on its goal by t keeps it off that goal from t on.
fn on(agent: u32, c: Constraint, goals: &[u32]) -> Option<Constraint> {
    match c {
        _ if c.agent() == agent => Some(c),
        Constraint::Visit { cell, t, .. } => Some(Constraint::Vertex { agent, cell, t }),
        Constraint::Finished { agent: s, t } => Some(Constraint::Barred {
            agent,
            cell: goals[s as usize],
            t,
        }),
        _ => None,
    }
}

/// The two children of a split on `c`: the agent each replans and the constraints each
/// adds. `positive`: the agent a disjoint split of a vertex conflict puts on its cell.
/// (One arm per kind of conflict, each a few lines: the table of CBS's splits.)
fn split(
    c: &Conflict,
    graph: &CellGraph,
    starts: &[u32],
    positive: Option<u32>,
) -> [(u32, Vec<Constraint>); 2] {
    let (a, b, t) = (c.a, c.b, c.t);
    // Disjoint: the positive child replans the other agent, kept off the cell.
    if let (Place::Vertex { cell }, Some(p)) = (c.place, positive) {
        let q = if p == a { b } else { a };
        return [
            (q, vec![Constraint::Visit { agent: p, cell, t }]),
            (p, vec![Constraint::Vertex { agent: p, cell, t }]),
        ];
    }
    let barrier = |agent: u32, r: &rectangle::Rectangle, across_columns: bool| {
        rectangle::barrier(graph, starts[agent as usize], r, across_columns)
            .into_iter()
            .map(|(cell, t)| Constraint::Vertex { agent, cell, t })
            .collect()
    };
    match c.place {
        Place::Corridor(k) => [
            (
                a,
                vec![Constraint::Until {
                    agent: a,
                    cell: k.a_exit,
                    t: k.a_until,
                }],
            ),
            (
                b,
                vec![Constraint::Until {
                    agent: b,
                    cell: k.b_exit,
                    t: k.b_until,
                }],
            ),
        ],
        Place::Rectangle(r) => [
            (a, barrier(a, &r, r.a_across_columns)),
            (b, barrier(b, &r, !r.a_across_columns)),
        ],
        Place::Vertex { cell } => [
            (a, vec![Constraint::Vertex { agent: a, cell, t }]),
            (b, vec![Constraint::Vertex { agent: b, cell, t }]),
        ],
        Place::Edge { from, to } => [
            (
                a,
                vec![Constraint::Edge {
                    agent: a,
                    from,
                    cell: to,
                    t,
                }],
            ),
            (
                b,
                vec![Constraint::Edge {
                    agent: b,
                    from: to,
                    cell: from,
                    t,
                }],
            ),
        ],
        // The settled agent arrives for good after t, or it is on its goal from t on
        // and the other keeps off the cell from t on.
        Place::Target { cell, settled } => {
            let other = if settled == a { b } else { a };
            [
                (settled, vec![Constraint::Unfinished { agent: settled, t }]),
                (
                    other,
                    vec![
                        Constraint::Barred {
                            agent: other,
                            cell,
                            t,
                        },
                        Constraint::Finished { agent: settled, t },
                    ],
                ),
            ]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_settled_agent_keeps_every_other_off_its_goal() {
        let goals = [7, 9, 4];
        let finished = Constraint::Finished { agent: 0, t: 3 };
        assert_eq!(on(0, finished, &goals), Some(finished));
        for agent in [1, 2] {
            let barred = Constraint::Barred {
                agent,
                cell: 7,
                t: 3,
            };
            assert_eq!(on(agent, finished, &goals), Some(barred));
        }
        // A vertex constraint stays its own agent's.
        assert_eq!(
            on(
                1,
                Constraint::Vertex {
                    agent: 0,
                    cell: 7,
                    t: 3
                },
                &goals
            ),
            None
        );
    }
}
