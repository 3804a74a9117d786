//! Conflicts between two agents' paths, and how hard each one is.

use crate::corridor::Corridor;
use crate::mdd::Mdd;
use crate::paths::{Path, at};
use crate::rectangle::Rectangle;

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

impl Place {
    /// The order splits are preferred in among conflicts of one class.
    pub fn rank(&self) -> u8 {
        match self {
            Place::Target { .. } => 0,
            Place::Corridor(_) => 1,
            Place::Rectangle(_) => 2,
            Place::Vertex { .. } | Place::Edge { .. } => 3,
        }
    }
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

const NONE: u32 = u32::MAX;

/// Every conflict of every pair of agents, by time (unclassified): a pair's later
/// conflicts may be harder than its first, and the split takes the hardest.
pub fn find(paths: &[std::rc::Rc<Path>], cells: usize) -> Vec<Conflict> {
    let horizon = paths.iter().map(|p| p.len()).max().unwrap_or(0);
    // The agents on each cell at t and at t − 1, as lists threaded through `next`.
    let (mut head, mut next) = (vec![NONE; cells], vec![NONE; paths.len()]);
    let (mut head_before, mut next_before) = (vec![NONE; cells], vec![NONE; paths.len()]);
    let mut out = Vec::new();
    for t in 0..horizon {
        for (i, p) in paths.iter().enumerate() {
            let c = at(p, t) as usize;
            let mut j = head[c];
            while j != NONE {
                out.push(Conflict {
                    a: j.min(i as u32),
                    b: j.max(i as u32),
                    t: t as u32,
                    place: Place::Vertex { cell: c as u32 },
                    class: Class::NonCardinal,
                });
                j = next[j as usize];
            }
            (next[i], head[c]) = (head[c], i as u32);
        }
        if t > 0 {
            for (i, p) in paths.iter().enumerate() {
                let (u, v) = (at(p, t - 1), at(p, t));
                let mut j = if u == v {
                    NONE
                } else {
                    head_before[v as usize]
                };
                while j != NONE {
                    if (i as u32) < j && at(&paths[j as usize], t) == u {
                        out.push(Conflict {
                            a: i as u32,
                            b: j,
                            t: t as u32,
                            place: Place::Edge { from: u, to: v },
                            class: Class::NonCardinal,
                        });
                    }
                    j = next_before[j as usize];
                }
            }
            for p in paths.iter() {
                head_before[at(p, t - 1) as usize] = NONE;
            }
        }
        std::mem::swap(&mut head, &mut head_before);
        std::mem::swap(&mut next, &mut next_before);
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::rc::Rc;

    /// The conflicts found, by time and then by pair.
    fn places(paths: &[&[u32]]) -> Vec<(u32, u32, u32, Place)> {
        let paths: Vec<Rc<Path>> = paths.iter().map(|p| Rc::new(p.to_vec())).collect();
        let mut found: Vec<_> = find(&paths, 16)
            .into_iter()
            .map(|c| (c.a, c.b, c.t, c.place))
            .collect();
        found.sort_by_key(|&(a, b, t, _)| (t, a, b));
        found
    }

    #[test]
    fn finds_every_conflict_of_every_pair() {
        // Three agents on cell 5 at t = 1: every pair; then 0 and 1 meet again on 7.
        let found = places(&[&[0, 5, 7], &[1, 5, 6, 7], &[2, 5, 3]]);
        let vertex = |cell| Place::Vertex { cell };
        assert_eq!(
            found,
            [
                (0, 1, 1, vertex(5)),
                (0, 2, 1, vertex(5)),
                (1, 2, 1, vertex(5)),
                (0, 1, 3, vertex(7))
            ]
        );
        // A swap on the edge 1-2, found once, and agent 1 later on agent 0's goal.
        let found = places(&[&[1, 2], &[2, 1, 0, 2]]);
        assert_eq!(
            found,
            [
                (0, 1, 1, Place::Edge { from: 1, to: 2 }),
                (0, 1, 3, vertex(2))
            ]
        );
    }
}
