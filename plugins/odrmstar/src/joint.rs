//! Joint states and one agent's moves under the standard sum of costs.
//!
//! Waiting on a goal is free only if the agent stays there to the end, which a search
//! over positions alone cannot know. So each agent also carries a `done` flag: an agent
//! on its goal may declare itself done, after which it never moves and costs nothing;
//! every agent not done pays 1 a step, wherever it is. A plan's cost is then exactly
//! the standard sum of costs, and the search stays a plain graph search.

use dtzoo_mapf::CellGraph;

/// Positions of a planner's agents and which of them are done (bit k: agent k).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Joint {
    pub cells: Box<[u32]>,
    pub done: u64,
}

impl Joint {
    pub fn is_done(&self, k: usize) -> bool {
        self.done >> k & 1 == 1
    }
}

/// One agent's data for a planner.
pub struct AgentInfo<'a> {
    pub goal: u32,
    pub dist: &'a [u32],
}

/// A move of one agent: its next cell, whether it is then done, and its cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Move {
    pub cell: u32,
    pub done: bool,
    pub cost: u64,
}

/// Every move an agent has from (`cell`, `done`).
pub fn moves(graph: &CellGraph, agent: &AgentInfo, cell: u32, done: bool, out: &mut Vec<Move>) {
    out.clear();
    if done {
        out.push(Move {
            cell,
            done: true,
            cost: 0,
        });
        return;
    }
    if cell == agent.goal {
        out.push(Move {
            cell,
            done: true,
            cost: 0,
        });
    }
    out.push(Move {
        cell,
        done: false,
        cost: 1,
    });
    for &n in graph.neighbours(cell) {
        out.push(Move {
            cell: n,
            done: false,
            cost: 1,
        });
    }
}

/// The agent's move on its own shortest path: toward the goal, then done.
pub fn individual(graph: &CellGraph, agent: &AgentInfo, cell: u32, done: bool) -> Move {
    if done || cell == agent.goal {
        return Move {
            cell,
            done: true,
            cost: 0,
        };
    }
    let d = agent.dist[cell as usize];
    let next = graph
        .neighbours(cell)
        .iter()
        .copied()
        .find(|&n| agent.dist[n as usize] < d)
        .expect("the goal is reachable");
    Move {
        cell: next,
        done: false,
        cost: 1,
    }
}

/// Σ distances of the agents not done: admissible and consistent for these costs.
pub fn heuristic(agents: &[AgentInfo], joint: &Joint) -> u64 {
    agents
        .iter()
        .enumerate()
        .filter(|&(k, _)| !joint.is_done(k))
        .map(|(k, a)| u64::from(a.dist[joint.cells[k] as usize]))
        .sum()
}
