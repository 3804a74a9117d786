//! Recursive M* with operator decomposition (Wagner & Choset 2015; Ferner et al. 2013).
//!
//! A planner for a set of agents searches their joint states, but expands only a few
//! successors of each: agents outside the vertex's collision set follow their own
//! shortest paths; each group of the collision set follows the optimal plan of a
//! sub-planner for just that group (the recursive part); only where the whole set is
//! coupled are all joint moves tried, one agent at a time (operator decomposition).
//! A collision between agents adds them to the collision set of the vertex it was
//! reached from and, backwards, of every vertex that leads there, which re-opens
//! them with more successors. With the heuristic inflated by ε the plan costs at most
//! ε times the optimum; with ε = 1 it is optimal.

use crate::collision::CollisionSet;
use crate::joint::{AgentInfo, Joint, Move, heuristic, individual, moves};
use dtzoo_mapf::hash::FastMap;
use dtzoo_mapf::{CellGraph, Clock, SolveError};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

const NONE: u32 = u32::MAX;
/// Fixed-point scale of f = g + ε·h.
const SCALE: f64 = 1024.0;

struct Vertex {
    joint: Joint,
    /// Cost and parent in the search of `epoch` (stale otherwise).
    g: u64,
    back: u32,
    epoch: u32,
    collisions: CollisionSet,
    /// Vertices from which this one was reached.
    back_set: Vec<u32>,
    version: u32,
}

/// A planner's graph, kept from one search of its group to the next: the collision
/// sets learnt (and the edges they travel back along) hold whatever the start.
#[derive(Default)]
struct Graph {
    vertices: Vec<Vertex>,
    index: FastMap<Joint, u32>,
    epoch: u32,
}

/// What identifies an intermediate state of operator decomposition.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct OdKey {
    cells: Box<[u32]>,
    done: u64,
    next: u32,
    coupled: u64,
    swaps: Box<[(u32, u32)]>,
}

/// A partly decided joint move: agents before `next` have chosen.
struct OdNode {
    base: u32,
    /// The base's cost when this node was made (`g` counts from it).
    base_g: u64,
    /// Agents with every move; the others follow their own shortest paths.
    coupled: u64,
    next: usize,
    cells: Box<[u32]>,
    done: u64,
    g: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Entry {
    Vertex {
        id: u32,
        version: u32,
    },
    Od {
        id: u32,
    },
    /// A vertex from which an earlier plan is known: its f is exact.
    Known {
        id: u32,
        version: u32,
    },
}

/// What is known of a group's joint state from earlier searches.
#[derive(Debug, Clone)]
enum Known {
    /// No plan from there (one of the group is done in another's way).
    Dead,
    /// The next state on a plan from there, and that plan's cost to go.
    Plan { next: Joint, cost_to_go: u64 },
}

/// A plan: joint states with their cost so far.
type Plan = Vec<(Joint, u64)>;

/// Shared by all planners of one solve.
pub struct Context<'a> {
    pub graph: &'a CellGraph,
    pub goals: &'a [u32],
    pub dist: &'a [Vec<u32>],
    pub epsilon: f64,
    pub clock: &'a Clock,
    /// Memory bound on the joint states kept by all planners together, in bytes.
    pub max_bytes: usize,
    stored_bytes: usize,
    /// rM*: collision groups smaller than the planner follow sub-planners. Off: plain
    /// ODM*, every coupled agent tries every move.
    pub recursive: bool,
    pub expansions: u64,
    /// Give up after this many expansions (one round of a portfolio).
    pub max_expansions: u64,
    /// For each group of agents (global ids, sorted): the next joint state of its own
    /// plan from each joint state on a plan found so far.
    policies: FastMap<Box<[u32]>, FastMap<Joint, Known>>,
    graphs: FastMap<Box<[u32]>, Graph>,
}

impl<'a> Context<'a> {
    pub fn new(
        graph: &'a CellGraph,
        goals: &'a [u32],
        dist: &'a [Vec<u32>],
        epsilon: f64,
        clock: &'a Clock,
    ) -> Self {
        Context {
            graph,
            goals,
            dist,
            epsilon,
            clock,
            max_bytes: 4 << 30,
            stored_bytes: 0,
            recursive: true,
            expansions: 0,
            max_expansions: u64::MAX,
            policies: FastMap::default(),
            graphs: FastMap::default(),
        }
    }

    /// The next joint state of `group` from `from` on the group's own plan, `None` if
    /// it has none from there.
    fn policy(&mut self, group: &[u32], from: &Joint) -> Result<Option<Joint>, SolveError> {
        match self.policies.get(group).and_then(|p| p.get(from)) {
            Some(Known::Dead) => return Ok(None),
            Some(Known::Plan { next, .. }) => return Ok(Some(next.clone())),
            None => {}
        }
        if self.walled_in(group, from) {
            self.policies
                .entry(group.into())
                .or_default()
                .insert(from.clone(), Known::Dead);
            return Ok(None);
        }
        match self.search(group, from.clone())? {
            None => {
                self.policies
                    .entry(group.into())
                    .or_default()
                    .insert(from.clone(), Known::Dead);
                Ok(None)
            }
            Some(plan) => Ok(Some(
                plan.get(1).map_or_else(|| from.clone(), |p| p.0.clone()),
            )),
        }
    }

    /// Whether an agent of the group not done is cut off from its goal by the cells
    /// of the agents that are: then the group has no plan from `from` (a quick test
    /// that saves searching every state around).
    fn walled_in(&self, group: &[u32], from: &Joint) -> bool {
        if from.done == 0 {
            return false;
        }
        let walls: Vec<u32> = (0..group.len())
            .filter(|&k| from.is_done(k))
            .map(|k| from.cells[k])
            .collect();
        (0..group.len()).filter(|&k| !from.is_done(k)).any(|k| {
            let goal = self.goals[group[k] as usize];
            if walls.contains(&goal) {
                return true;
            }
            let mut seen = vec![false; self.graph.len()];
            let mut stack = vec![from.cells[k]];
            seen[from.cells[k] as usize] = true;
            while let Some(c) = stack.pop() {
                if c == goal {
                    return false;
                }
                for &n in self.graph.neighbours(c) {
                    if !seen[n as usize] && !walls.contains(&n) {
                        seen[n as usize] = true;
                        stack.push(n);
                    }
                }
            }
            true
        })
    }

    /// Remembers a plan of `group` (ending with all done) for later queries: the next
    /// state and the cost to go of each state on it, up to the first state already
    /// known, whose continuation it joins.
    fn record(&mut self, group: &[u32], plan: &Plan) {
        let table = self.policies.entry(group.into()).or_default();
        let joined = plan
            .iter()
            .position(|(j, _)| matches!(table.get(j), Some(Known::Plan { .. })))
            .map(|k| match &table[&plan[k].0] {
                Known::Plan { cost_to_go, .. } => (k, plan[k].1 + cost_to_go),
                Known::Dead => unreachable!("matched a plan"),
            });
        let (end, total) = joined.unwrap_or((plan.len(), plan.last().map_or(0, |p| p.1)));
        for i in 0..end {
            let next = plan
                .get(i + 1)
                .map_or_else(|| plan[i].0.clone(), |p| p.0.clone());
            table.insert(
                plan[i].0.clone(),
                Known::Plan {
                    next,
                    cost_to_go: total - plan[i].1,
                },
            );
        }
    }

    /// The cost to go from a state of `group` known from an earlier plan.
    fn known_cost(&self, group: &[u32], joint: &Joint) -> Option<u64> {
        match self.policies.get(group)?.get(joint)? {
            Known::Plan { cost_to_go, .. } => Some(*cost_to_go),
            Known::Dead => None,
        }
    }

    /// The known plan of `group` from `joint` on, as far as the cache goes (to the end).
    fn continuation(&self, group: &[u32], joint: &Joint, g: u64) -> Plan {
        let mut out = Vec::new();
        let mut at = joint.clone();
        let mut cost = g;
        let table = &self.policies[group];
        while let Some(Known::Plan { next, cost_to_go }) = table.get(&at) {
            if *next == at {
                break;
            }
            let step = cost_to_go - self.known_cost(group, next).unwrap_or(0);
            cost += step;
            out.push((next.clone(), cost));
            at = next.clone();
        }
        out
    }

    /// A plan (joint states with their cost so far, `start` first) for `agents`
    /// (global ids, sorted) alone, until all are done; `None` when there is none.
    pub fn search(&mut self, agents: &[u32], start: Joint) -> Result<Option<Plan>, SolveError> {
        let plan = Planner::new(self, agents).run(start)?;
        if let Some(plan) = &plan {
            self.record(agents, plan);
        }
        Ok(plan)
    }
}

struct Planner<'c, 'a> {
    ctx: &'c mut Context<'a>,
    agents: Vec<u32>,
    infos: Vec<AgentInfo<'a>>,
    all: u64,
    vertices: Vec<Vertex>,
    index: FastMap<Joint, u32>,
    epoch: u32,
    od: Vec<OdNode>,
    od_seen: FastMap<OdKey, u64>,
    open: BinaryHeap<Reverse<(u64, u64, Entry)>>,
    scratch: Vec<Move>,
}

impl<'c, 'a> Planner<'c, 'a> {
    fn new(ctx: &'c mut Context<'a>, agents: &[u32]) -> Self {
        let (goals, dist): (&'a [u32], &'a [Vec<u32>]) = (ctx.goals, ctx.dist);
        let infos = agents
            .iter()
            .map(|&a| AgentInfo {
                goal: goals[a as usize],
                dist: &dist[a as usize],
            })
            .collect();
        let k = agents.len();
        let graph = ctx.graphs.remove(agents).unwrap_or_default();
        Planner {
            ctx,
            agents: agents.to_vec(),
            infos,
            all: if k == 64 { u64::MAX } else { (1u64 << k) - 1 },
            vertices: graph.vertices,
            index: graph.index,
            epoch: graph.epoch + 1,
            od: Vec::new(),
            od_seen: FastMap::default(),
            open: BinaryHeap::new(),
            scratch: Vec::with_capacity(5),
        }
    }

    fn f(&self, g: u64, h: u64) -> u64 {
        (g as f64 * SCALE + (self.ctx.epsilon * SCALE).round() * h as f64) as u64
    }

    /// Counts memory kept; fails when the solve's bound is passed.
    fn charge(&mut self, bytes: usize) -> Result<(), SolveError> {
        self.ctx.stored_bytes += bytes;
        if self.ctx.stored_bytes >= self.ctx.max_bytes {
            return Err(SolveError::Failed(format!(
                "ODrM* ran out of memory ({} MB of joint states, planning {} agents together)",
                self.ctx.stored_bytes >> 20,
                self.agents.len()
            )));
        }
        Ok(())
    }

    fn vertex(&mut self, joint: Joint) -> Result<u32, SolveError> {
        if let Some(&id) = self.index.get(&joint) {
            return Ok(id);
        }
        // A vertex, its index entry and a few back pointers, roughly.
        self.charge(2 * 4 * joint.cells.len() + 160)?;
        let id = self.vertices.len() as u32;
        self.index.insert(joint.clone(), id);
        self.vertices.push(Vertex {
            joint,
            g: u64::MAX,
            back: NONE,
            epoch: self.epoch,
            collisions: CollisionSet::default(),
            back_set: Vec::new(),
            version: 0,
        });
        Ok(id)
    }

    /// The cost of a vertex in this search (`u64::MAX`: not reached yet).
    fn g(&self, id: u32) -> u64 {
        let v = &self.vertices[id as usize];
        if v.epoch == self.epoch { v.g } else { u64::MAX }
    }

    fn reach(&mut self, id: u32, g: u64, back: u32) {
        let epoch = self.epoch;
        let v = &mut self.vertices[id as usize];
        (v.g, v.back, v.epoch) = (g, back, epoch);
        v.version += 1;
    }

    /// The members of a collision group, their global ids, and their part of `joint`.
    fn subgroup(&self, group: u64, joint: &Joint) -> (Vec<usize>, Vec<u32>, Joint) {
        let members: Vec<usize> = (0..self.agents.len())
            .filter(|&k| group >> k & 1 == 1)
            .collect();
        let ids = members.iter().map(|&k| self.agents[k]).collect();
        let sub = Joint {
            cells: members.iter().map(|&k| joint.cells[k]).collect(),
            done: members
                .iter()
                .enumerate()
                .fold(0, |m, (j, &k)| m | (u64::from(joint.is_done(k)) << j)),
        };
        (members, ids, sub)
    }

    fn push_vertex(&mut self, id: u32) {
        let v = &self.vertices[id as usize];
        let h = heuristic(&self.infos, &v.joint);
        let key = (
            self.f(v.g, h),
            u64::MAX - v.g,
            Entry::Vertex {
                id,
                version: v.version,
            },
        );
        self.open.push(Reverse(key));
        if let Some(rest) = self.ctx.known_cost(&self.agents, &v.joint) {
            let f = ((v.g + rest) as f64 * SCALE) as u64;
            self.open.push(Reverse((
                f,
                u64::MAX - v.g,
                Entry::Known {
                    id,
                    version: v.version,
                },
            )));
        }
    }

    fn run(mut self, start: Joint) -> Result<Option<Plan>, SolveError> {
        let result = self.search(start);
        let graph = Graph {
            vertices: std::mem::take(&mut self.vertices),
            index: std::mem::take(&mut self.index),
            epoch: self.epoch,
        };
        self.ctx.graphs.insert(self.agents.as_slice().into(), graph);
        result
    }

    fn search(&mut self, start: Joint) -> Result<Option<Plan>, SolveError> {
        let s = self.vertex(start)?;
        self.reach(s, 0, NONE);
        self.push_vertex(s);
        while let Some(Reverse((_, _, entry))) = self.open.pop() {
            self.ctx.expansions += 1;
            if self.ctx.expansions > self.ctx.max_expansions {
                return Err(SolveError::NodeLimit {
                    limit: self.ctx.max_expansions,
                });
            }
            if self.ctx.expansions.is_multiple_of(256) {
                self.ctx.clock.check(self.ctx.expansions)?;
            }
            match entry {
                Entry::Vertex { id, version } => {
                    let v = &self.vertices[id as usize];
                    if v.version != version || v.epoch != self.epoch {
                        continue;
                    }
                    if v.joint.done == self.all {
                        return Ok(Some(self.path(id)));
                    }
                    self.expand(id)?;
                }
                Entry::Od { id } => self.expand_od(id)?,
                Entry::Known { id, version } => {
                    let v = &self.vertices[id as usize];
                    if v.version == version && v.epoch == self.epoch {
                        let mut plan = self.path(id);
                        plan.extend(self.ctx.continuation(&self.agents, &v.joint, v.g));
                        return Ok(Some(plan));
                    }
                }
            }
        }
        Ok(None)
    }

    fn path(&self, mut id: u32) -> Plan {
        let mut out = Vec::new();
        while id != NONE {
            let v = &self.vertices[id as usize];
            out.push((v.joint.clone(), v.g));
            id = v.back;
        }
        out.reverse();
        out
    }

    /// The successors of a vertex under its collision set.
    fn expand(&mut self, id: u32) -> Result<(), SolveError> {
        let collisions = self.vertices[id as usize].collisions.clone();
        let joint = self.vertices[id as usize].joint.clone();
        let coupled = collisions.agents();
        let everyone = collisions.groups().contains(&self.all);
        if everyone || !self.ctx.recursive && coupled != 0 {
            // Every joint move of the coupled agents, one agent at a time.
            let g = self.vertices[id as usize].g;
            let od = OdNode {
                base: id,
                base_g: g,
                coupled,
                next: 0,
                cells: joint.cells.clone(),
                done: joint.done,
                g,
            };
            return self.decompose(od);
        }
        let mut next = joint.clone();
        let mut cost = 0;
        let mut steps = Vec::with_capacity(collisions.groups().len());
        for &group in collisions.groups() {
            let (members, ids, sub) = self.subgroup(group, &joint);
            let Some(step) = self.ctx.policy(&ids, &sub)? else {
                // The group cannot finish from here (one of it is done in the way of
                // another): a dead end; the collision went back to earlier vertices.
                return Ok(());
            };
            steps.push((members, step));
        }
        for (members, step) in steps {
            for (j, &k) in members.iter().enumerate() {
                next.cells[k] = step.cells[j];
                if step.is_done(j) {
                    next.done |= 1 << k;
                }
                if !joint.is_done(k) && !step.is_done(j) {
                    cost += 1;
                }
            }
        }
        let coupled = collisions.agents();
        for k in (0..self.agents.len()).filter(|&k| coupled >> k & 1 == 0) {
            let m = individual(
                self.ctx.graph,
                &self.infos[k],
                joint.cells[k],
                joint.is_done(k),
            );
            next.cells[k] = m.cell;
            if m.done {
                next.done |= 1 << k;
            }
            cost += m.cost;
        }
        self.transition(id, next, cost)
    }

    /// Operator decomposition: agent `od.next` chooses each of its moves that does not
    /// collide with the agents that chose before it.
    fn decompose(&mut self, od: OdNode) -> Result<(), SolveError> {
        let k = od.next;
        let base = self.vertices[od.base as usize].joint.cells.clone();
        let (from, was_done) = (base[k], self.vertices[od.base as usize].joint.is_done(k));
        let mut options = std::mem::take(&mut self.scratch);
        if od.coupled >> k & 1 == 1 {
            moves(self.ctx.graph, &self.infos[k], from, was_done, &mut options);
        } else {
            options.clear();
            options.push(individual(self.ctx.graph, &self.infos[k], from, was_done));
        }
        for m in options.iter().copied() {
            let clash = (0..k).find(|&j| {
                od.cells[j] == m.cell
                    || (od.cells[j] == from && base[j] == m.cell && m.cell != from)
            });
            if let Some(j) = clash {
                // A collision: the pair is coupled from the base on (nothing new when it
                // already is), and this move is not taken.
                let mut pair = CollisionSet::default();
                pair.add(1 << k | 1 << j);
                self.backprop(od.base, pair);
                continue;
            }
            let mut cells = od.cells.clone();
            cells[k] = m.cell;
            let done = if m.done { od.done | 1 << k } else { od.done };
            let g = od.g + m.cost;
            if k + 1 == self.agents.len() {
                let cost = g - od.base_g;
                self.transition(od.base, Joint { cells, done }, cost)?;
            } else {
                // Standley's duplicate detection for intermediate states: the same
                // partial move reached more cheaply before is not searched again. The
                // key keeps what a later agent's swap test needs: where an agent that
                // moved onto a cell still occupied came from.
                let swaps: Box<[(u32, u32)]> = (0..=k)
                    .filter(|&j| base[k + 1..].contains(&cells[j]))
                    .map(|j| (j as u32, base[j]))
                    .collect();
                let key = OdKey {
                    cells: cells.clone(),
                    done,
                    next: k as u32 + 1,
                    coupled: od.coupled,
                    swaps,
                };
                match self.od_seen.get(&key) {
                    Some(&seen) if seen <= g => continue,
                    _ => {
                        self.od_seen.insert(key, g);
                    }
                }
                self.charge(3 * 4 * cells.len() + 120)?;
                let partial = Joint { cells, done };
                let h = heuristic(&self.infos, &partial);
                let id = self.od.len() as u32;
                self.open
                    .push(Reverse((self.f(g, h), u64::MAX - g, Entry::Od { id })));
                self.od.push(OdNode {
                    base: od.base,
                    base_g: od.base_g,
                    coupled: od.coupled,
                    next: k + 1,
                    cells: partial.cells,
                    done: partial.done,
                    g,
                });
            }
        }
        self.scratch = options;
        Ok(())
    }

    fn expand_od(&mut self, id: u32) -> Result<(), SolveError> {
        let node = &self.od[id as usize];
        let od = OdNode {
            base: node.base,
            base_g: node.base_g,
            coupled: node.coupled,
            next: node.next,
            cells: node.cells.clone(),
            done: node.done,
            g: node.g,
        };
        self.decompose(od)
    }

    /// `from` → `to` at `cost`: collisions grow collision sets backwards; a clean move
    /// may lower `to`'s cost.
    fn transition(&mut self, from: u32, to: Joint, cost: u64) -> Result<(), SolveError> {
        let clashes = collisions(&self.vertices[from as usize].joint, &to);
        let id = self.vertex(to)?;
        if !self.vertices[id as usize].back_set.contains(&from) {
            self.vertices[id as usize].back_set.push(from);
        }
        let mut set = clashes.clone();
        set.merge(&self.vertices[id as usize].collisions);
        self.backprop(from, set);
        if clashes.is_empty() {
            let g = self.g(from) + cost;
            if g < self.g(id) {
                self.reach(id, g, from);
                self.push_vertex(id);
            }
        }
        Ok(())
    }

    /// Adds `set` to the collision set of `id` and of everything that leads to it,
    /// re-opening each vertex whose set grew.
    fn backprop(&mut self, id: u32, set: CollisionSet) {
        let mut stack = vec![(id, set)];
        while let Some((v, set)) = stack.pop() {
            if set.is_within(&self.vertices[v as usize].collisions) {
                continue;
            }
            let vertex = &mut self.vertices[v as usize];
            vertex.collisions.merge(&set);
            vertex.version += 1;
            if self.g(v) != u64::MAX {
                self.push_vertex(v);
            }
            let grown = self.vertices[v as usize].collisions.clone();
            for &m in &self.vertices[v as usize].back_set {
                stack.push((m, grown.clone()));
            }
        }
    }
}

/// The agents of a joint move that collide, as groups: two on one cell, or two
/// trading cells.
fn collisions(from: &Joint, to: &Joint) -> CollisionSet {
    let mut set = CollisionSet::default();
    let n = to.cells.len();
    if n <= 12 {
        for i in 0..n {
            for j in i + 1..n {
                let vertex = to.cells[i] == to.cells[j];
                let swap = from.cells[i] == to.cells[j]
                    && from.cells[j] == to.cells[i]
                    && from.cells[i] != to.cells[i];
                if vertex || swap {
                    set.add(1 << i | 1 << j);
                }
            }
        }
        return set;
    }
    let mut arriving: FastMap<u32, usize> = FastMap::default();
    let mut origin: FastMap<u32, usize> = FastMap::default();
    for i in 0..n {
        match arriving.get(&to.cells[i]) {
            Some(&j) => set.add(1 << i | 1 << j),
            None => {
                arriving.insert(to.cells[i], i);
            }
        }
        origin.insert(from.cells[i], i);
    }
    for i in 0..n {
        if from.cells[i] == to.cells[i] {
            continue;
        }
        if let Some(&j) = origin.get(&to.cells[i])
            && j > i
            && to.cells[j] == from.cells[i]
        {
            set.add(1 << i | 1 << j);
        }
    }
    set
}
