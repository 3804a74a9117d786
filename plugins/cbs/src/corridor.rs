//! Corridor reasoning (Li et al. 2020). Two agents that meet head-on inside a corridor
//! (a chain of cells with two neighbours each) collide at every time a vertex split
//! moves the meeting to, one step at a time. The split instead keeps one agent off its
//! exit until the other could have crossed the whole corridor.
//!
//! Sound for any paths. Number the corridor's line 0 (end e1), 1 to k (its cells) and
//! k + 1 (end e2). Agent 1 must reach e2 and agent 2 e1, agent 1 starting before agent
//! 2 on the line (an end counts for a start outside). Child 1 keeps agent 1 off e2 up
//! to T1 = min(b1 − 1, d2(e1) + k + 1), child 2 agent 2 off e1 up to T2 = min(b2 − 1,
//! d1(e2) + k + 1), where dX(e) is the earliest time agent X can be on e under its
//! constraints at the node and bX the same without the corridor's edge into e (as
//! CBSH2-RTC: bounds that grow with the constraints, so a split on the same corridor
//! deeper in the tree is stronger than its parent's). Suppose two conflict-free paths
//! break both: agent 1 first on e2 at τ1 ≤ T1, agent 2 first on e1 at τ2 ≤ T2. As
//! τ1 < b1, agent 1 arrived along the corridor: since σ1, its last time on e1 (or 0,
//! if it started inside and never was there), it was inside; likewise agent 2 since
//! σ2. Where the two spans overlap, agent 1 begins behind agent 2 on the line and ends
//! ahead of it, so they meet on a cell or swap on an edge. So τ1 < σ2 or τ2 < σ1. In
//! the first case σ2 is a time agent 2 was on e2, and τ2 ≥ σ2 + k + 1 ≥ τ1 + k + 2 ≥
//! d1(e2) + k + 2 > T2, a contradiction; the second is the same. So every pair of
//! conflict-free paths keeps at least one of the two constraints.

use crate::conflict::{Conflict, Place};
use crate::constraint::Constraints;
use crate::paths::{Path, at};
use dtzoo_mapf::CellGraph;
use dtzoo_mapf::hash::{FastMap, FastSet};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

/// A corridor split: agent `a` off `a_exit` up to `a_until`, or agent `b` off
/// `b_exit` up to `b_until`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Corridor {
    pub a_exit: u32,
    pub a_until: u32,
    pub b_exit: u32,
    pub b_until: u32,
}

/// A corridor: its cells in order from the one next to `ends[0]` to the one next to
/// `ends[1]`.
struct Chain {
    cells: Vec<u32>,
    ends: [u32; 2],
}

impl Chain {
    /// The corridor through `cell`, or `None` where `cell` has not two neighbours or
    /// the chain closes on itself.
    fn through(graph: &CellGraph, cell: u32) -> Option<Chain> {
        if graph.degree(cell) != 2 {
            return None;
        }
        let mut sides = [Vec::new(), Vec::new()];
        let mut ends = [0; 2];
        for (side, end) in ends.iter_mut().enumerate() {
            let (mut prev, mut here) = (cell, graph.neighbours(cell)[side]);
            while graph.degree(here) == 2 {
                if here == cell {
                    return None; // a ring of two-neighbour cells has no ends
                }
                sides[side].push(here);
                let next = graph.neighbours(here);
                let step = if next[0] == prev { next[1] } else { next[0] };
                (prev, here) = (here, step);
            }
            *end = here;
        }
        let [mut cells, after] = sides;
        cells.reverse();
        cells.push(cell);
        cells.extend(after);
        (ends[0] != ends[1]).then_some(Chain { cells, ends })
    }

    /// Where `cell` is on the line: 0 and k + 1 for the ends, 1 to k inside.
    fn position(&self, cell: u32) -> Option<usize> {
        if cell == self.ends[0] {
            return Some(0);
        }
        if cell == self.ends[1] {
            return Some(self.cells.len() + 1);
        }
        self.cells.iter().position(|&c| c == cell).map(|i| i + 1)
    }

    /// The corridor's cell next to end `side`: the last step into that end from inside.
    fn next_to(&self, side: usize) -> u32 {
        if side == 0 {
            self.cells[0]
        } else {
            self.cells[self.cells.len() - 1]
        }
    }
}

/// Breadth-first distances to a cell, with or without the step into it from one
/// neighbour (a corridor's last), kept per search: the same exits meet the same
/// corridors node after node.
#[derive(Debug, Default)]
pub struct Distances(FastMap<(u32, u32), Vec<u32>>);

impl Distances {
    /// Every cell's distance to `to`, never stepping onto it from `not_from`; `u32::MAX`
    /// where there is no such way.
    pub fn to(&mut self, graph: &CellGraph, to: u32, not_from: Option<u32>) -> &[u32] {
        let from = not_from.unwrap_or(u32::MAX);
        self.0
            .entry((to, from))
            .or_insert_with(|| distances(graph, to, from))
    }
}

/// Breadth-first distances to `to` that never step from `from` onto it.
fn distances(graph: &CellGraph, to: u32, from: u32) -> Vec<u32> {
    let mut dist = vec![u32::MAX; graph.len()];
    let mut queue = VecDeque::new();
    dist[to as usize] = 0;
    queue.push_back(to);
    while let Some(c) = queue.pop_front() {
        for &n in graph.neighbours(c) {
            if dist[n as usize] == u32::MAX && !(c == to && n == from) {
                dist[n as usize] = dist[c as usize] + 1;
                queue.push_back(n);
            }
        }
    }
    dist
}

/// The earliest time at which an agent from `start` under `constraints` can be on `to`
/// without stepping onto it from `not_from`, or `cap` if that is later; `None` if
/// never. `dist`: the distances to `to` without that step, as A*'s heuristic.
pub fn arrival(
    graph: &CellGraph,
    start: u32,
    to: u32,
    not_from: Option<u32>,
    constraints: &Constraints,
    dist: &[u32],
    cap: u32,
) -> Option<u32> {
    const FAR: u32 = u32::MAX;
    if dist[start as usize] == FAR {
        return None;
    }
    // Past the last constraint time no longer matters: states collapse to `steady`.
    let steady = constraints.last + 1;
    let mut seen: FastSet<(u32, u32)> = FastSet::default();
    let mut open = BinaryHeap::new();
    open.push(Reverse((dist[start as usize], Reverse(0u32), start)));
    seen.insert((start, 0));
    while let Some(Reverse((f, Reverse(t), u))) = open.pop() {
        if f >= cap {
            return Some(cap);
        }
        if u == to {
            return Some(t);
        }
        let t2 = t + 1;
        for &v in graph.neighbours(u).iter().chain(std::iter::once(&u)) {
            let h = dist[v as usize];
            let denied = v == to && not_from == Some(u);
            if h != FAR
                && !denied
                && constraints.allows(u, v, t2)
                && seen.insert((v, t2.min(steady)))
            {
                open.push(Reverse((t2 + h, Reverse(t2), v)));
            }
        }
    }
    None
}

/// How a path is in a chain around a time it is inside: the end it leaves by next
/// (its side) and when, and where on the line its way there began (an end it came in
/// by, or its start inside).
struct Pass {
    exit: usize,
    left: usize,
    from: usize,
}

/// `path`'s pass through `chain` around time `t`; `None` if it ends inside.
fn pass(path: &Path, t: usize, chain: &Chain) -> Option<Pass> {
    let k = chain.cells.len();
    let line = |s: usize| chain.position(at(path, s));
    let inside = |s: usize| line(s).is_some_and(|p| (1..=k).contains(&p));
    let left = (t + 1..path.len()).find(|&s| !inside(s))?;
    let exit = if line(left)? == 0 { 0 } else { 1 };
    let came = (0..t).rev().find(|&s| !inside(s));
    let from = came.map_or(line(0), line)?;
    Some(Pass { exit, left, from })
}

/// The corridor conflict behind vertex or edge conflict `c`, when its agents must pass
/// each other in a corridor to reach the ends they leave it by, and both children cut
/// the current paths. `arrival(agent, to, not_from, cap)`: as [`arrival`], under the
/// agent's constraints at the node.
pub fn find(
    graph: &CellGraph,
    paths: &[std::rc::Rc<Path>],
    c: &Conflict,
    mut arrival: impl FnMut(u32, u32, Option<u32>, u32) -> Option<u32>,
) -> Option<Place> {
    let t = c.t as usize;
    // A cell of the conflict inside a corridor, and when each agent is on it.
    let (cell, ta, tb) = match c.place {
        Place::Vertex { cell } => (cell, t, t),
        Place::Edge { to, .. } if graph.degree(to) == 2 => (to, t, t - 1),
        Place::Edge { from, .. } => (from, t - 1, t),
        _ => return None,
    };
    let chain = Chain::through(graph, cell)?;
    let a = pass(&paths[c.a as usize], ta, &chain)?;
    let b = pass(&paths[c.b as usize], tb, &chain)?;
    // Opposite ways, each starting behind the other: they must pass each other.
    let behind = if a.exit == 1 {
        a.from < b.from
    } else {
        a.from > b.from
    };
    if a.exit == b.exit || !behind {
        return None;
    }
    let k = chain.cells.len() as u32;
    let mut until = |agent: u32, side: usize, other: u32| {
        // The other's current path reaches its exit, so this search ends.
        let other = arrival(other, chain.ends[1 - side], None, u32::MAX)?;
        // Past other + k + 2 the way round no longer sets the bound. A start on its exit
        // leaves nothing to forbid.
        let to = chain.ends[side];
        let around = arrival(agent, to, Some(chain.next_to(side)), other + k + 2);
        Some(
            around
                .unwrap_or(u32::MAX)
                .checked_sub(1)?
                .min(other + k + 1),
        )
    };
    let a_until = until(c.a, a.exit, c.b)?;
    let b_until = until(c.b, b.exit, c.a)?;
    // Both children must forbid the path they replan, or the split could repeat.
    if a.left as u32 > a_until || b.left as u32 > b_until {
        return None;
    }
    Some(Place::Corridor(Corridor {
        a_exit: chain.ends[a.exit],
        a_until,
        b_exit: chain.ends[b.exit],
        b_until,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraint::Constraint;
    use dtzoo_mapf::{Grid, Pos};

    /// A room of two columns on each side of a corridor of 5 cells along row 1.
    fn rooms() -> CellGraph {
        CellGraph::new(&Grid::from_rows(&["..#####..", ".........", "..#####.."]).unwrap())
    }

    fn cell(graph: &CellGraph, r: u16, c: u16) -> u32 {
        graph.id(Pos::new(r, c)).unwrap()
    }

    #[test]
    fn a_chain_runs_in_order_between_its_ends() {
        let g = rooms();
        let chain = Chain::through(&g, cell(&g, 1, 4)).unwrap();
        let row = |c| cell(&g, 1, c);
        assert_eq!(chain.cells, (2..=6).map(row).collect::<Vec<_>>());
        assert_eq!(chain.ends, [row(1), row(7)]);
        assert_eq!(chain.position(row(3)), Some(2));
        assert_eq!((chain.next_to(1), chain.ends[1]), (row(6), row(7)));
        assert!(Chain::through(&g, row(1)).is_none());
    }

    #[test]
    fn arrival_waits_out_constraints_and_keeps_off_the_edge_it_is_denied() {
        let g = rooms();
        let (start, end) = (cell(&g, 1, 0), cell(&g, 1, 7));
        let mut distances = Distances::default();
        let free = Constraints::default();
        let through = distances.to(&g, end, None).to_vec();
        assert_eq!(
            arrival(&g, start, end, None, &free, &through, u32::MAX),
            Some(7)
        );
        // Kept off the corridor's middle at 4 and 5, it waits twice on the way.
        let mid = cell(&g, 1, 4);
        let list = [4, 5].map(|t| Constraint::Vertex {
            agent: 0,
            cell: mid,
            t,
        });
        let held = Constraints::new(end, list.into_iter());
        assert_eq!(
            arrival(&g, start, end, None, &held, &through, u32::MAX),
            Some(9)
        );
        // A cap ends the search early; without the corridor's last edge there is no way.
        assert_eq!(arrival(&g, start, end, None, &held, &through, 8), Some(8));
        let edge = Some(cell(&g, 1, 6));
        let around = distances.to(&g, end, edge).to_vec();
        assert_eq!(
            arrival(&g, start, end, edge, &free, &around, u32::MAX),
            None
        );
    }

    /// The split of the meeting on (1, 4) of agent 0 on `a` and agent 1 on `b`, with
    /// arrival times that say agent 1 reaches (1, 1) at 10 and agent 0 (1, 7) at 6, and
    /// that neither has a way round.
    fn split_of(g: &CellGraph, a: &[u32], b: &[u32], t: u32) -> Option<Place> {
        let paths = [std::rc::Rc::new(a.to_vec()), std::rc::Rc::new(b.to_vec())];
        let c = Conflict {
            a: 0,
            b: 1,
            t,
            place: Place::Vertex {
                cell: cell(g, 1, 4),
            },
            class: crate::conflict::Class::Cardinal,
        };
        let left = cell(g, 1, 1);
        let arrival = |agent: u32, to: u32, not_from: Option<u32>, cap: u32| match not_from {
            None => Some(if (agent, to) == (1, left) { 10 } else { 6 }),
            Some(_) => Some(cap),
        };
        find(g, &paths, &c, arrival)
    }

    #[test]
    fn corridor_bounds_come_from_the_agents_arrival_times() {
        let g = rooms();
        let row = |cols: &mut dyn Iterator<Item = u16>| -> Vec<u32> {
            cols.map(|c| cell(&g, 1, c)).collect()
        };
        let (left, right) = (cell(&g, 1, 1), cell(&g, 1, 7));
        // Agent 0 crosses left to right, agent 1 right to left; they meet on (1, 4).
        let (a, b) = (row(&mut (0..=8)), row(&mut (0..=8).rev()));
        // k = 5: agent 0 off its exit up to 10 + 5 + 1, agent 1 off its own up to 6 + 6.
        let split = Corridor {
            a_exit: right,
            a_until: 16,
            b_exit: left,
            b_until: 12,
        };
        assert_eq!(split_of(&g, &a, &b, 4), Some(Place::Corridor(split)));
        // Starting inside, behind the other, is the same corridor conflict.
        let (a, b) = (row(&mut (3..=8)), row(&mut (0..=5).rev()));
        assert_eq!(split_of(&g, &a, &b, 1), Some(Place::Corridor(split)));
        // Agents going the same way, or starting past each other, need not pass.
        let (a, b) = (
            row(&mut (0..=8)),
            row(&mut [8, 7, 6, 5, 4, 5, 6, 7, 8].into_iter()),
        );
        assert_eq!(split_of(&g, &a, &b, 4), None);
        let (a, b) = (row(&mut (5..=8)), row(&mut (0..=3).rev()));
        assert_eq!(split_of(&g, &a, &b, 1), None);
    }
}
