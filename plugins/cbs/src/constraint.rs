//! Constraints on one agent, as the low level sees them.

use dtzoo_mapf::hash::{FastMap, FastSet};

/// "Agent `agent` is not at `cell` at time `t`", "does not move from `from` to `cell`
/// arriving at `t`", target reasoning's three: "is on its goal at every time from `t`
/// on", "arrives on its goal for good after `t`" and "is not at `cell` at any time from
/// `t` on", corridor reasoning's "is not at `cell` at any time up to `t`", and disjoint
/// splitting's positive "is at `cell` at time `t`" (which keeps every other agent off).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Constraint {
    Vertex {
        agent: u32,
        cell: u32,
        t: u32,
    },
    Edge {
        agent: u32,
        from: u32,
        cell: u32,
        t: u32,
    },
    Finished {
        agent: u32,
        t: u32,
    },
    Unfinished {
        agent: u32,
        t: u32,
    },
    Barred {
        agent: u32,
        cell: u32,
        t: u32,
    },
    Until {
        agent: u32,
        cell: u32,
        t: u32,
    },
    Visit {
        agent: u32,
        cell: u32,
        t: u32,
    },
}

impl Constraint {
    pub fn agent(&self) -> u32 {
        match *self {
            Constraint::Vertex { agent, .. }
            | Constraint::Edge { agent, .. }
            | Constraint::Finished { agent, .. }
            | Constraint::Unfinished { agent, .. }
            | Constraint::Barred { agent, .. }
            | Constraint::Until { agent, .. }
            | Constraint::Visit { agent, .. } => agent,
        }
    }

    /// The same constraint on agent `agent` (a sub-search numbers its agents anew).
    pub fn for_agent(self, agent: u32) -> Constraint {
        match self {
            Constraint::Vertex { cell, t, .. } => Constraint::Vertex { agent, cell, t },
            Constraint::Edge { from, cell, t, .. } => Constraint::Edge {
                agent,
                from,
                cell,
                t,
            },
            Constraint::Finished { t, .. } => Constraint::Finished { agent, t },
            Constraint::Unfinished { t, .. } => Constraint::Unfinished { agent, t },
            Constraint::Barred { cell, t, .. } => Constraint::Barred { agent, cell, t },
            Constraint::Until { cell, t, .. } => Constraint::Until { agent, cell, t },
            Constraint::Visit { cell, t, .. } => Constraint::Visit { agent, cell, t },
        }
    }
}

/// One agent's constraints, indexed for the low level.
#[derive(Debug, Clone, Default)]
pub struct Constraints {
    goal: u32,
    vertex: FastSet<(u32, u32)>,
    edge: FastSet<(u32, u32, u32)>,
    /// On the goal at every time from this one on.
    finished: Option<u32>,
    /// Cells barred from a time on, with the earliest such time.
    barred: FastMap<u32, u32>,
    /// Cells kept off up to a time, with the latest such time.
    until: FastMap<u32, u32>,
    /// Where the agent must be, by time.
    visits: FastMap<u32, u32>,
    /// The latest time of any constraint (the low level's time horizon).
    pub last: u32,
    /// The latest vertex constraint on the goal, or time it must not have settled by:
    /// the agent settles after it.
    pub last_on_goal: Option<u32>,
}

impl Constraints {
    /// The times and cells the agent must visit, in time order.
    pub fn visits(&self) -> Vec<(u32, u32)> {
        let mut v: Vec<(u32, u32)> = self.visits.iter().map(|(&t, &c)| (t, c)).collect();
        v.sort_unstable();
        v
    }

    pub fn new(goal: u32, list: impl Iterator<Item = Constraint>) -> Constraints {
        let mut c = Constraints {
            goal,
            ..Constraints::default()
        };
        for k in list {
            match k {
                Constraint::Vertex { cell, t, .. } => {
                    c.vertex.insert((cell, t));
                    c.last = c.last.max(t);
                    if cell == goal {
                        c.last_on_goal = Some(c.last_on_goal.map_or(t, |x| x.max(t)));
                    }
                }
                Constraint::Edge { from, cell, t, .. } => {
                    c.edge.insert((from, cell, t));
                    c.last = c.last.max(t);
                }
                // Both hold at every time from t on, so past t time no longer matters.
                Constraint::Finished { t, .. } => {
                    c.finished = Some(c.finished.map_or(t, |x| x.min(t)));
                    c.last = c.last.max(t);
                }
                Constraint::Unfinished { t, .. } => {
                    c.last_on_goal = Some(c.last_on_goal.map_or(t, |x| x.max(t)));
                    c.last = c.last.max(t);
                }
                Constraint::Barred { cell, t, .. } => {
                    let since = c.barred.entry(cell).or_insert(t);
                    *since = (*since).min(t);
                    c.last = c.last.max(t);
                }
                Constraint::Visit { cell, t, .. } => {
                    c.visits.insert(t, cell);
                    c.last = c.last.max(t);
                }
                Constraint::Until { cell, t, .. } => {
                    let up_to = c.until.entry(cell).or_insert(t);
                    *up_to = (*up_to).max(t);
                    c.last = c.last.max(t);
                    if cell == goal {
                        c.last_on_goal = Some(c.last_on_goal.map_or(t, |x| x.max(t)));
                    }
                }
            }
        }
        c
    }

    /// Whether there is no constraint at all.
    pub fn is_empty(&self) -> bool {
        self.vertex.is_empty()
            && self.edge.is_empty()
            && self.finished.is_none()
            && self.last_on_goal.is_none()
            && self.barred.is_empty()
            && self.until.is_empty()
            && self.visits.is_empty()
    }

    /// Whether moving (or waiting) from `from` to `to`, arriving at `t`, is allowed.
    #[inline]
    pub fn allows(&self, from: u32, to: u32, t: u32) -> bool {
        !self.vertex.contains(&(to, t))
            && (from == to || !self.edge.contains(&(from, to, t)))
            && self.finished.is_none_or(|f| t < f || to == self.goal)
            && (self.barred.is_empty() || self.barred.get(&to).is_none_or(|&since| t < since))
            && (self.until.is_empty() || self.until.get(&to).is_none_or(|&up_to| t > up_to))
            && (self.visits.is_empty() || self.visits.get(&t).is_none_or(|&cell| to == cell))
    }
}
