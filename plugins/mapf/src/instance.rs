//! A MAPF instance: a grid, one start and one goal per agent, a step budget, and
//! optionally goals that change during the episode. Only valid instances exist.

use crate::distance::Components;
use crate::grid::Grid;
use crate::hash::FastHasher;
use crate::pos::{AgentId, Pos};
use std::collections::HashMap;
use std::hash::Hasher;
use thiserror::Error;

/// The step budget used where a format has none (MovingAI) or a file leaves it out.
pub const DEFAULT_MAX_STEPS: u32 = 128;

/// At `step` (after that many steps were played), `agent`'s goal becomes `goal`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct GoalChange {
    pub step: u32,
    pub agent: AgentId,
    pub goal: Pos,
}

/// Why an instance is not valid.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum InstanceError {
    #[error("the instance has no agents")]
    NoAgents,
    #[error("{starts} starts but {goals} goals")]
    CountMismatch { starts: usize, goals: usize },
    #[error("{what} of agent {agent} at [{row}, {col}] is outside the {width}x{height} map")]
    OutOfBounds {
        what: &'static str,
        agent: usize,
        row: i64,
        col: i64,
        width: u16,
        height: u16,
    },
    #[error("{what} of agent {agent} at {pos} is on an obstacle")]
    OnObstacle {
        what: &'static str,
        agent: usize,
        pos: Pos,
    },
    #[error("agents {first} and {second} have the same {what} {pos}")]
    Shared {
        what: &'static str,
        first: usize,
        second: usize,
        pos: Pos,
    },
    #[error("the goal {goal} of agent {agent} cannot be reached from its start {start}")]
    Unreachable { agent: usize, start: Pos, goal: Pos },
    #[error("max_steps must be at least 1")]
    NoSteps,
    #[error("goal change {index}: agent {agent} does not exist ({agents} agents)")]
    ChangeAgent {
        index: usize,
        agent: usize,
        agents: usize,
    },
    #[error("goal change {index}: step {step} is not in 1..{max_steps} (max_steps)")]
    ChangeStep {
        index: usize,
        step: u32,
        max_steps: u32,
    },
    #[error("goal changes {first} and {second} both change agent {agent} at step {step}")]
    ChangeTwice {
        first: usize,
        second: usize,
        agent: usize,
        step: u32,
    },
}

/// A valid MAPF instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Instance {
    name: String,
    grid: Grid,
    starts: Vec<Pos>,
    goals: Vec<Pos>,
    max_steps: u32,
    goal_changes: Vec<GoalChange>,
}

impl Instance {
    /// Checks and builds an instance: positions on free cells of the map, distinct
    /// starts, distinct goals at every moment, every goal reachable from its start.
    pub fn new(
        name: impl Into<String>,
        grid: Grid,
        starts: Vec<Pos>,
        goals: Vec<Pos>,
        max_steps: u32,
    ) -> Result<Instance, InstanceError> {
        Instance::with_goal_changes(name, grid, starts, goals, max_steps, Vec::new())
    }

    /// As [`Instance::new`], with a schedule of goal changes (any order; kept sorted by step).
    pub fn with_goal_changes(
        name: impl Into<String>,
        grid: Grid,
        starts: Vec<Pos>,
        goals: Vec<Pos>,
        max_steps: u32,
        mut goal_changes: Vec<GoalChange>,
    ) -> Result<Instance, InstanceError> {
        if starts.len() != goals.len() {
            return Err(InstanceError::CountMismatch {
                starts: starts.len(),
                goals: goals.len(),
            });
        }
        if starts.is_empty() {
            return Err(InstanceError::NoAgents);
        }
        if max_steps == 0 {
            return Err(InstanceError::NoSteps);
        }
        check_cells(&grid, "start", starts.iter().copied().enumerate())?;
        check_cells(&grid, "goal", goals.iter().copied().enumerate())?;
        check_distinct("start", starts.iter().copied().enumerate())?;
        check_distinct("goal", goals.iter().copied().enumerate())?;
        let components = Components::new(&grid);
        for (agent, (&start, &goal)) in starts.iter().zip(&goals).enumerate() {
            if !components.connected(start, goal) {
                return Err(InstanceError::Unreachable { agent, start, goal });
            }
        }
        check_changes(
            &grid,
            &components,
            &starts,
            &goals,
            max_steps,
            &goal_changes,
        )?;
        goal_changes.sort_by_key(|c| (c.step, c.agent));
        Ok(Instance {
            name: name.into(),
            grid,
            starts,
            goals,
            max_steps,
            goal_changes,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    pub fn starts(&self) -> &[Pos] {
        &self.starts
    }

    /// The goals at step 0.
    pub fn goals(&self) -> &[Pos] {
        &self.goals
    }

    pub fn max_steps(&self) -> u32 {
        self.max_steps
    }

    /// Goal changes, sorted by step then agent.
    pub fn goal_changes(&self) -> &[GoalChange] {
        &self.goal_changes
    }

    pub fn agents(&self) -> usize {
        self.starts.len()
    }

    /// A hash of what the instance is (map, starts, goals, step budget, goal changes;
    /// not its name), the same on every machine and in every release: what seeds an
    /// episode's randomness, so that an instance plays alike in any suite.
    pub fn content_hash(&self) -> u64 {
        let mut h = FastHasher::default();
        let pos =
            |h: &mut FastHasher, p: Pos| h.write_u64(u64::from(p.row) << 16 | u64::from(p.col));
        h.write_u64(u64::from(self.grid.width()) << 16 | u64::from(self.grid.height()));
        for i in 0..self.grid.cells() {
            h.write_u64(u64::from(self.grid.is_blocked(self.grid.pos(i))));
        }
        for (&s, &g) in self.starts.iter().zip(&self.goals) {
            pos(&mut h, s);
            pos(&mut h, g);
        }
        h.write_u64(u64::from(self.max_steps));
        for c in &self.goal_changes {
            h.write_u64(u64::from(c.step) << 32 | u64::from(c.agent.0));
            pos(&mut h, c.goal);
        }
        h.write_u64(self.starts.len() as u64);
        h.finish()
    }

    /// The same instance under another name.
    pub fn renamed(mut self, name: impl Into<String>) -> Instance {
        self.name = name.into();
        self
    }

    /// The same instance with another step budget.
    pub fn with_max_steps(mut self, max_steps: u32) -> Result<Instance, InstanceError> {
        if max_steps == 0 {
            return Err(InstanceError::NoSteps);
        }
        if let Some((index, c)) = self
            .goal_changes
            .iter()
            .enumerate()
            .find(|(_, c)| c.step >= max_steps)
        {
            return Err(InstanceError::ChangeStep {
                index,
                step: c.step,
                max_steps,
            });
        }
        self.max_steps = max_steps;
        Ok(self)
    }
}

fn check_cells(
    grid: &Grid,
    what: &'static str,
    cells: impl Iterator<Item = (usize, Pos)>,
) -> Result<(), InstanceError> {
    for (agent, pos) in cells {
        if !grid.contains(pos) {
            return Err(InstanceError::OutOfBounds {
                what,
                agent,
                row: i64::from(pos.row),
                col: i64::from(pos.col),
                width: grid.width(),
                height: grid.height(),
            });
        }
        if grid.is_blocked(pos) {
            return Err(InstanceError::OnObstacle { what, agent, pos });
        }
    }
    Ok(())
}

fn check_distinct(
    what: &'static str,
    cells: impl Iterator<Item = (usize, Pos)>,
) -> Result<(), InstanceError> {
    let mut seen = HashMap::new();
    for (agent, pos) in cells {
        if let Some(first) = seen.insert(pos, agent) {
            return Err(InstanceError::Shared {
                what,
                first,
                second: agent,
                pos,
            });
        }
    }
    Ok(())
}

/// Goal changes name real agents, happen within the budget, once per agent and step,
/// to reachable free cells, and never give two agents one goal at the same time.
fn check_changes(
    grid: &Grid,
    components: &Components,
    starts: &[Pos],
    goals: &[Pos],
    max_steps: u32,
    changes: &[GoalChange],
) -> Result<(), InstanceError> {
    if changes.is_empty() {
        return Ok(());
    }
    let mut order: Vec<usize> = (0..changes.len()).collect();
    order.sort_by_key(|&i| (changes[i].step, changes[i].agent));
    for pair in order.windows(2) {
        let (a, b) = (changes[pair[0]], changes[pair[1]]);
        if a.step == b.step && a.agent == b.agent {
            return Err(InstanceError::ChangeTwice {
                first: pair[0].min(pair[1]),
                second: pair[0].max(pair[1]),
                agent: a.agent.index(),
                step: a.step,
            });
        }
    }
    for (index, c) in changes.iter().enumerate() {
        let agent = c.agent.index();
        if agent >= starts.len() {
            return Err(InstanceError::ChangeAgent {
                index,
                agent,
                agents: starts.len(),
            });
        }
        if c.step == 0 || c.step >= max_steps {
            return Err(InstanceError::ChangeStep {
                index,
                step: c.step,
                max_steps,
            });
        }
        check_cells(grid, "changed goal", std::iter::once((agent, c.goal)))?;
        if !components.connected(starts[agent], c.goal) {
            return Err(InstanceError::Unreachable {
                agent,
                start: starts[agent],
                goal: c.goal,
            });
        }
    }
    // Replay the schedule: goals must stay distinct after each step's changes.
    let mut current = goals.to_vec();
    let mut k = 0;
    while k < order.len() {
        let step = changes[order[k]].step;
        while k < order.len() && changes[order[k]].step == step {
            let c = changes[order[k]];
            current[c.agent.index()] = c.goal;
            k += 1;
        }
        check_distinct(
            "goal (after the changes at that step)",
            current.iter().copied().enumerate(),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid::from_rows(&["...#", "...#", "##.#", "...."]).unwrap()
    }

    fn p(r: u16, c: u16) -> Pos {
        Pos::new(r, c)
    }

    #[test]
    fn accepts_a_valid_instance() {
        let inst = Instance::new(
            "ok",
            grid(),
            vec![p(0, 0), p(3, 3)],
            vec![p(3, 0), p(0, 1)],
            10,
        )
        .unwrap();
        assert_eq!(inst.agents(), 2);
    }

    #[test]
    fn the_content_hash_is_what_the_instance_is_and_stays_put() {
        let make = |starts, goals, steps| Instance::new("a", grid(), starts, goals, steps).unwrap();
        let a = make(vec![p(0, 0), p(3, 3)], vec![p(3, 0), p(0, 1)], 10);
        assert_eq!(a.content_hash(), a.clone().renamed("b").content_hash());
        let others = [
            make(vec![p(0, 1), p(3, 3)], vec![p(3, 0), p(0, 1)], 10),
            make(vec![p(0, 0), p(3, 3)], vec![p(3, 0), p(0, 2)], 10),
            make(vec![p(0, 0), p(3, 3)], vec![p(3, 0), p(0, 1)], 11),
            make(vec![p(3, 3), p(0, 0)], vec![p(0, 1), p(3, 0)], 10),
        ];
        for o in &others {
            assert_ne!(a.content_hash(), o.content_hash(), "{o:?}");
        }
        let mut g = grid();
        g.set_blocked(p(3, 0), true);
        let walled = Instance::new("a", g, vec![p(0, 0)], vec![p(0, 1)], 10).unwrap();
        let open = Instance::new("a", grid(), vec![p(0, 0)], vec![p(0, 1)], 10).unwrap();
        assert_ne!(walled.content_hash(), open.content_hash());
        // Episodes are seeded by it: a change here changes every sampled evaluation.
        assert_eq!(a.content_hash(), 13_771_686_980_791_341_689);
    }

    #[test]
    fn rejects_what_cannot_be_played() {
        let e = |starts, goals| Instance::new("x", grid(), starts, goals, 10).unwrap_err();
        assert!(matches!(
            e(vec![p(0, 3)], vec![p(0, 0)]),
            InstanceError::OnObstacle { what: "start", .. }
        ));
        assert!(matches!(
            e(vec![p(0, 0)], vec![p(9, 0)]),
            InstanceError::OutOfBounds { what: "goal", .. }
        ));
        assert!(matches!(
            e(vec![p(0, 0), p(0, 0)], vec![p(1, 1), p(1, 2)]),
            InstanceError::Shared { what: "start", .. }
        ));
        assert!(matches!(e(vec![], vec![]), InstanceError::NoAgents));
        assert!(matches!(
            e(vec![p(0, 0)], vec![]),
            InstanceError::CountMismatch { .. }
        ));
        let walled = Grid::from_rows(&["..#.."]).unwrap();
        assert!(matches!(
            Instance::new("x", walled, vec![p(0, 0)], vec![p(0, 4)], 5),
            Err(InstanceError::Unreachable { agent: 0, .. })
        ));
    }

    #[test]
    fn checks_goal_changes() {
        let change = |step, agent, goal| GoalChange {
            step,
            agent: AgentId(agent),
            goal,
        };
        let make = |changes| {
            Instance::with_goal_changes(
                "x",
                grid(),
                vec![p(0, 0), p(3, 3)],
                vec![p(3, 0), p(0, 1)],
                10,
                changes,
            )
        };
        assert!(make(vec![change(5, 1, p(1, 1)), change(3, 0, p(2, 2))]).is_ok());
        assert_eq!(
            make(vec![change(5, 1, p(1, 1))]).unwrap().goal_changes()[0].step,
            5
        );
        assert!(matches!(
            make(vec![change(5, 2, p(1, 1))]),
            Err(InstanceError::ChangeAgent { .. })
        ));
        assert!(matches!(
            make(vec![change(10, 0, p(1, 1))]),
            Err(InstanceError::ChangeStep { .. })
        ));
        assert!(matches!(
            make(vec![change(0, 0, p(1, 1))]),
            Err(InstanceError::ChangeStep { .. })
        ));
        assert!(matches!(
            make(vec![change(4, 0, p(0, 1))]),
            Err(InstanceError::Shared { .. })
        ));
        assert!(matches!(
            make(vec![change(4, 0, p(1, 1)), change(4, 0, p(1, 2))]),
            Err(InstanceError::ChangeTwice { .. })
        ));
        // Two agents may trade goals at one step.
        assert!(make(vec![change(4, 0, p(0, 1)), change(4, 1, p(3, 0))]).is_ok());
    }
}
