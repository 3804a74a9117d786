//! Conflicts between two agents' paths, and how hard each one is.

use crate::corridor::Corridor;
use crate::mdd::Mdd;
use crate::paths::{Path, at};
use crate::rectangle::Rectangle;
use dtzoo_mapf::hash::FastSet;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// Both on `cell` at time t.
    Vertex { cell: u32 },
    /// Agent `a` moves `from` → `to` while `b` moves `to` → `from`, arriving at t.
    Edge { from: u32, to: u32 },
    /// Both on `cell` at time t, where agent `settled` has arrived on its goal for good
    /// (a vertex conflict that target reasoning splits by that agent's arrival time).
    Target { cell: u32, settled: u32 },
    /// A vertex conflict inside a rectangle that both agents cross (see `rectangle`).
    Rectangle(Rectangle),
    /// A vertex or edge conflict inside a corridor both cross head-on (see `corridor`).
    Corridor(Corridor),
}

/// How a conflict's two children change the cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Class {
    /// Both children cost more: resolving it raises the node's cost.
    Cardinal = 0,
    /// One child costs more.
    SemiCardinal = 1,
    NonCardinal = 2,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Conflict {
    pub a: u32,
    pub b: u32,
    pub t: u32,
    pub place: Place,
    pub class: Class,
}

/// The earliest conflict of every pair of agents that has one (unclassified).
pub fn find(paths: &[std::rc::Rc<Path>], cells: usize) -> Vec<Conflict> {
    let horizon = paths.iter().map(|p| p.len()).max().unwrap_or(0);
    let mut now = vec![u32::MAX; cells];
    let mut before = vec![u32::MAX; cells];
    let mut seen: FastSet<(u32, u32)> = FastSet::default();
    let mut out = Vec::new();
    for t in 0..horizon {
        for (i, p) in paths.iter().enumerate() {
            let c = at(p, t) as usize;
            let j = now[c];
            if j != u32::MAX {
                let (a, b) = (j.min(i as u32), j.max(i as u32));
                if seen.insert((a, b)) {
                    out.push(Conflict {
                        a,
                        b,
                        t: t as u32,
                        place: Place::Vertex { cell: c as u32 },
                        class: Class::NonCardinal,
                    });
                }
            } else {
                now[c] = i as u32;
            }
        }
        if t > 0 {
            for (i, p) in paths.iter().enumerate() {
                let (u, v) = (at(p, t - 1), at(p, t));
                if u == v {
                    continue;
                }
                let j = before[v as usize];
                let swapped = j != u32::MAX && j != i as u32 && at(&paths[j as usize], t) == u;
                if swapped && (i as u32) < j && seen.insert((i as u32, j)) {
                    out.push(Conflict {
                        a: i as u32,
                        b: j,
                        t: t as u32,
                        place: Place::Edge { from: u, to: v },
                        class: Class::NonCardinal,
                    });
                }
            }
        }
        for p in paths.iter() {
            before[at(p, t.saturating_sub(1)) as usize] = u32::MAX;
        }
        for (i, p) in paths.iter().enumerate() {
            let c = at(p, t) as usize;
            if now[c] == i as u32 {
                now[c] = u32::MAX;
            }
            before[c] = i as u32;
        }
    }
    out
}

/// Turns the vertex conflicts on an agent's goal after it has settled there into target
/// conflicts.
pub fn mark_targets(conflicts: &mut [Conflict], paths: &[std::rc::Rc<Path>], goals: &[u32]) {
    for c in conflicts {
        let Place::Vertex { cell } = c.place else {
            continue;
        };
        let settled = [c.a, c.b].into_iter().find(|&x| {
            let path = &paths[x as usize];
            goals[x as usize] == cell && c.t as usize + 1 >= path.len()
        });
        if let Some(settled) = settled {
            c.place = Place::Target { cell, settled };
        }
    }
}

/// Whether the agent of `mdd` cannot avoid the conflict's place without a longer path.
fn forced(mdd: &Mdd, t: u32, place: Place, side_a: bool) -> bool {
    let t = t as usize;
    match place {
        Place::Vertex { cell } => mdd.single(t) == Some(cell),
        Place::Edge { from, to } => {
            let (u, v) = if side_a { (from, to) } else { (to, from) };
            mdd.single(t - 1) == Some(u) && mdd.single(t) == Some(v)
        }
        Place::Target { .. } | Place::Rectangle(_) | Place::Corridor(_) => {
            unreachable!("target, rectangle and corridor conflicts are classified apart")
        }
    }
}

pub fn classify(c: &mut Conflict, mdd_a: &Mdd, mdd_b: &Mdd) {
    let (fa, fb) = match c.place {
        // The settled agent must arrive later: always longer. The other must keep off
        // the goal from t on: longer when all its shortest paths are there at some time.
        Place::Target { cell, settled } if settled == c.a => {
            (true, mdd_b.always_on_from(c.t, cell))
        }
        Place::Target { cell, .. } => (mdd_a.always_on_from(c.t, cell), true),
        _ => (
            forced(mdd_a, c.t, c.place, true),
            forced(mdd_b, c.t, c.place, false),
        ),
    };
    c.class = match (fa, fb) {
        (true, true) => Class::Cardinal,
        (true, false) | (false, true) => Class::SemiCardinal,
        (false, false) => Class::NonCardinal,
    };
}
