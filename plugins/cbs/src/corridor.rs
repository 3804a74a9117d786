//! Corridor reasoning (Li et al. 2020). Two agents that meet head-on inside a corridor
//! (a chain of cells with two neighbours each) collide at every time a vertex split
//! moves the meeting to, one step at a time. The split instead keeps one agent off its
//! exit until the other could have crossed the whole corridor.
//!
//! Sound for any paths. Let the corridor hold k cells between its ends e1 and e2, agent
//! 1 cross it from e1 to e2 and agent 2 the other way, neither start inside it. Child 1
//! keeps agent 1 off e2 up to T1 = min(b1 − 1, d2(e1) + k), child 2 agent 2 off e1 up
//! to T2 = min(b2 − 1, d1(e2) + k), where dX(e) is agent X's distance from its start to
//! e and bX its distance there with the corridor removed. Suppose two conflict-free
//! paths break both, agent 1 arriving on e2 first at τ1 ≤ T1 and agent 2 on e1 first at
//! τ2 ≤ T2. Since τ1 < b1, agent 1 came through the corridor: it was last on e1 at
//! some σ1 and inside in between; likewise agent 2 from e2 at σ2. Two agents crossing a
//! chain the opposite ways at overlapping times meet on a cell or swap on an edge, so
//! τ1 ≤ σ2 or τ2 ≤ σ1. In the first case τ2 ≥ σ2 + k + 1 ≥ τ1 + k + 1, which is at
//! least d1(e2) + k + 1 > T2, a contradiction; the second is the same. So every pair of
//! conflict-free paths keeps at least one of the two constraints.

use crate::conflict::{Conflict, Place};
use crate::paths::{Path, at};
use dtzoo_mapf::CellGraph;
use dtzoo_mapf::hash::FastMap;
use std::collections::VecDeque;

/// A corridor split: agent `a` off `a_exit` up to `a_until`, or agent `b` off
/// `b_exit` up to `b_until`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Corridor {
    pub a_exit: u32,
    pub a_until: u32,
    pub b_exit: u32,
    pub b_until: u32,
}

/// The corridor through `cell`: its cells and its two ends, or `None` where `cell` has
/// not two neighbours or the chain closes on itself.
fn corridor_through(graph: &CellGraph, cell: u32) -> Option<(Vec<u32>, [u32; 2])> {
    if graph.degree(cell) != 2 {
        return None;
    }
    let mut cells = vec![cell];
    let mut ends = [0; 2];
    for (side, end) in ends.iter_mut().enumerate() {
        let (mut prev, mut here) = (cell, graph.neighbours(cell)[side]);
        while graph.degree(here) == 2 {
            if here == cell {
                return None; // a ring of two-neighbour cells has no ends
            }
            cells.push(here);
            let next = graph.neighbours(here);
            let step = if next[0] == prev { next[1] } else { next[0] };
            (prev, here) = (here, step);
        }
        *end = here;
    }
    (ends[0] != ends[1]).then_some((cells, ends))
}

/// Breadth-first distances between cells around corridors, kept per search: the same
/// starts meet the same corridors node after node.
#[derive(Debug, Default)]
pub struct Distances(FastMap<(u32, u32, u32), Option<u32>>);

impl Distances {
    /// The distance from `from` to `to` that never enters `blocked` (a corridor's cells,
    /// or none).
    fn get(&mut self, graph: &CellGraph, from: u32, to: u32, blocked: &[u32]) -> Option<u32> {
        // A corridor is known by its least cell.
        let id = blocked.iter().copied().min().unwrap_or(u32::MAX);
        *self
            .0
            .entry((from, to, id))
            .or_insert_with(|| distance(graph, from, to, blocked))
    }
}

/// Breadth-first distance from `from` to `to` that never enters `blocked` cells.
fn distance(graph: &CellGraph, from: u32, to: u32, blocked: &[u32]) -> Option<u32> {
    let mut dist = vec![u32::MAX; graph.len()];
    let mut queue = VecDeque::new();
    dist[from as usize] = 0;
    queue.push_back(from);
    while let Some(c) = queue.pop_front() {
        if c == to {
            return Some(dist[c as usize]);
        }
        for &n in graph.neighbours(c) {
            if dist[n as usize] == u32::MAX && !blocked.contains(&n) {
                dist[n as usize] = dist[c as usize] + 1;
                queue.push_back(n);
            }
        }
    }
    None
}

/// Where `path` was before it entered `cells` and where it leaves them, around a time
/// it is inside; `None` if it starts or ends inside.
fn crossing(path: &Path, t: usize, cells: &[u32]) -> Option<(u32, usize, u32, usize)> {
    let inside = |s: usize| cells.contains(&at(path, s));
    let entered = (0..t).rev().find(|&s| !inside(s))?;
    let left = (t + 1..path.len()).find(|&s| !inside(s))?;
    Some((path[entered], entered, path[left], left))
}

/// The corridor conflict behind vertex or edge conflict `c`, when its agents cross a
/// corridor the opposite ways from starts outside it and both children cut the
/// current paths.
pub fn find(
    graph: &CellGraph,
    distances: &mut Distances,
    paths: &[std::rc::Rc<Path>],
    c: &Conflict,
) -> Option<Place> {
    let t = c.t as usize;
    // A cell of the conflict inside a corridor, and when each agent is on it.
    let (cell, ta, tb) = match c.place {
        Place::Vertex { cell } => (cell, t, t),
        Place::Edge { to, .. } if graph.degree(to) == 2 => (to, t, t - 1),
        Place::Edge { from, .. } => (from, t - 1, t),
        _ => return None,
    };
    let (cells, _) = corridor_through(graph, cell)?;
    let (pa, pb) = (&paths[c.a as usize], &paths[c.b as usize]);
    if cells.contains(&pa[0]) || cells.contains(&pb[0]) {
        return None;
    }
    let (a_in, _, a_exit, a_left) = crossing(pa, ta, &cells)?;
    let (b_in, _, b_exit, b_left) = crossing(pb, tb, &cells)?;
    if a_in == a_exit || (b_in, b_exit) != (a_exit, a_in) {
        return None; // not head-on
    }
    let k = cells.len() as u32;
    let mut until = |start: u32, exit: u32, other_start: u32, other_exit: u32| {
        // A start on its exit leaves nothing to forbid.
        let around = distances
            .get(graph, start, exit, &cells)
            .unwrap_or(u32::MAX);
        let other = distances.get(graph, other_start, other_exit, &[])?;
        Some(around.checked_sub(1)?.min(other + k))
    };
    let a_until = until(pa[0], a_exit, pb[0], b_exit)?;
    let b_until = until(pb[0], b_exit, pa[0], a_exit)?;
    // Both children must forbid the path they replan, or the split could repeat.
    if a_left as u32 > a_until || b_left as u32 > b_until {
        return None;
    }
    Some(Place::Corridor(Corridor {
        a_exit,
        a_until,
        b_exit,
        b_until,
    }))
}
