//! Rectangle reasoning (Li et al. 2019) on 4-connected grids. Two agents that both
//! move Manhattan-optimally from their starts into a rectangle, one across its columns
//! and the other across its rows, collide whatever shortest paths they take inside it,
//! so a vertex split only moves the collision. The split bars each agent from the
//! rectangle's far side at the times a Manhattan-optimal path from its start would be
//! there.
//!
//! Sound for any paths, not only shortest ones: an agent on its barrier at the
//! barrier's time got there Manhattan-optimally from its start (it is there at time 0),
//! so it crossed the rectangle; a left-right and a top-bottom 4-connected crossing share
//! a cell, which both reach at their distance from their start; and the two starts are
//! equally far from the rectangle's near corner, so they are on it at the same time.
//! Every pair of conflict-free paths thus keeps off at least one of the two barriers.
//! Only the start is used as the rectangle's entry (the plain "R" variant), because
//! only it is on every path of every descendant.

use crate::conflict::{Class, Conflict, Place};
use crate::mdd::Mdd;
use crate::paths::{Path, at};
use dtzoo_mapf::{CellGraph, Pos};

/// The rectangle's two corners and which of the conflict's agents crosses its columns;
/// the other crosses its rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rectangle {
    /// The corner nearest the starts.
    pub near: u32,
    /// The opposite corner.
    pub far: u32,
    /// Whether agent `a` crosses the columns (and `b` the rows).
    pub a_across_columns: bool,
}

/// How many later points of each agent's path are tried as its rectangle's far end.
const FAR_CANDIDATES: usize = 4;

fn manhattan(p: Pos, q: Pos) -> u32 {
    u32::from(p.row.abs_diff(q.row)) + u32::from(p.col.abs_diff(q.col))
}

/// The last time up to which `path` has moved Manhattan-optimally from its start.
fn monotone_until(graph: &CellGraph, path: &Path) -> usize {
    let start = graph.pos(path[0]);
    (1..path.len())
        .take_while(|&t| manhattan(start, graph.pos(path[t])) as usize == t)
        .last()
        .unwrap_or(0)
}

/// The barrier of the agent starting at `start` that crosses `r`'s columns (`across_columns`)
/// or rows: the cells of the far column (or row) inside the rectangle, each with the
/// time a Manhattan-optimal path from the start reaches it. Obstacles are left out.
pub fn barrier(
    graph: &CellGraph,
    start: u32,
    r: &Rectangle,
    across_columns: bool,
) -> Vec<(u32, u32)> {
    let (s, near, far) = (graph.pos(start), graph.pos(r.near), graph.pos(r.far));
    let cell = |i: u16| {
        if across_columns {
            Pos::new(i, far.col)
        } else {
            Pos::new(far.row, i)
        }
    };
    let (from, to) = if across_columns {
        (near.row.min(far.row), near.row.max(far.row))
    } else {
        (near.col.min(far.col), near.col.max(far.col))
    };
    (from..=to)
        .filter_map(|i| {
            let p = cell(i);
            graph.id(p).map(|id| (id, manhattan(s, p)))
        })
        .collect()
}

fn on_barrier(path: &Path, barrier: &[(u32, u32)]) -> bool {
    barrier
        .iter()
        .any(|&(cell, t)| at(path, t as usize) == cell)
}

/// The coordinate further along `dir` (+1 or -1), or nearer with `nearer`.
fn along(dir: i32, p: u16, q: u16, nearer: bool) -> u16 {
    if (dir > 0) != nearer {
        p.max(q)
    } else {
        p.min(q)
    }
}

fn sign(from: u16, to: u16) -> i32 {
    (i32::from(to) - i32::from(from)).signum()
}

/// The best rectangle conflict behind vertex conflict `c`, with its class, when one is
/// harder than `c` itself; `mdd_a` and `mdd_b` are the agents' diagrams.
/// (One search over the pairs of rectangle corners, with its geometry inline, as in
/// Li et al.'s description.)
pub fn find(
    graph: &CellGraph,
    paths: &[std::rc::Rc<Path>],
    c: &Conflict,
    mdd_a: &Mdd,
    mdd_b: &Mdd,
) -> Option<(Place, Class)> {
    let Place::Vertex { .. } = c.place else {
        return None;
    };
    let (pa, pb) = (&paths[c.a as usize], &paths[c.b as usize]);
    let (ea, eb) = (monotone_until(graph, pa), monotone_until(graph, pb));
    let t = c.t as usize;
    if ea < t || eb < t {
        return None;
    }
    let (sa, sb) = (graph.pos(pa[0]), graph.pos(pb[0]));
    let (ga, gb) = (graph.pos(pa[ea]), graph.pos(pb[eb]));
    // Both move the same way along each axis, and along both.
    let dir = |a: i32, b: i32| if a * b < 0 { None } else { Some(a + b) };
    let dr = dir(sign(sa.row, ga.row), sign(sb.row, gb.row))?.signum();
    let dc = dir(sign(sa.col, ga.col), sign(sb.col, gb.col))?.signum();
    if dr == 0 || dc == 0 {
        return None;
    }
    let near = Pos::new(
        along(dr, sa.row, sb.row, false),
        along(dc, sa.col, sb.col, false),
    );
    // The agent across the columns enters from the near row, the other from the near
    // column, and both reach the near corner at the same time.
    let a_across_columns = if sa.row == near.row && sb.col == near.col {
        true
    } else if sb.row == near.row && sa.col == near.col {
        false
    } else {
        return None;
    };
    if manhattan(sa, near) != manhattan(sb, near) {
        return None;
    }
    let near_id = graph.id(near)?;
    let candidates = |e: usize| (t..=e).rev().take(FAR_CANDIDATES).collect::<Vec<_>>();
    let mut best: Option<(Class, u32, Rectangle)> = None;
    for &fa in &candidates(ea) {
        for &fb in &candidates(eb) {
            let (qa, qb) = (graph.pos(pa[fa]), graph.pos(pb[fb]));
            let far = Pos::new(
                along(dr, qa.row, qb.row, true),
                along(dc, qa.col, qb.col, true),
            );
            if far.row == near.row
                || far.col == near.col
                || sign(near.row, far.row) != dr
                || sign(near.col, far.col) != dc
            {
                continue;
            }
            let Some(far_id) = graph.id(far) else {
                continue;
            };
            let r = Rectangle {
                near: near_id,
                far: far_id,
                a_across_columns,
            };
            let ba = barrier(graph, pa[0], &r, a_across_columns);
            let bb = barrier(graph, pb[0], &r, !a_across_columns);
            if !on_barrier(pa, &ba) || !on_barrier(pb, &bb) {
                continue; // a child would keep the parent's path
            }
            let class = match (!mdd_a.avoids(graph, &ba), !mdd_b.avoids(graph, &bb)) {
                (true, true) => Class::Cardinal,
                (true, false) | (false, true) => Class::SemiCardinal,
                (false, false) => Class::NonCardinal,
            };
            let area = u32::from(near.row.abs_diff(far.row) + 1)
                * u32::from(near.col.abs_diff(far.col) + 1);
            if best.is_none_or(|(k, s, _)| {
                (class, std::cmp::Reverse(area)) < (k, std::cmp::Reverse(s))
            }) {
                best = Some((class, area, r));
            }
        }
    }
    let (class, _, r) = best?;
    (class < c.class).then_some((Place::Rectangle(r), class))
}
