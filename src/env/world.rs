//! The grid world: agents, goals, goal changes, the step, and metric bookkeeping.

use super::events::{Cancel, StepEvent};
use super::metrics::EpisodeMetrics;
use super::soft::{BLOCKED, EMPTY, SoftCollision};
use dtzoo_mapf::{Action, GoalChange, Grid, Instance, Pos};
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// What happens to an agent on its goal (POGEMA's `on_target`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OnTarget {
    /// It stays and may leave again; the episode ends when all stand on their goals.
    #[default]
    Nothing,
    /// It leaves the grid when it reaches its goal.
    Finish,
}

impl FromStr for OnTarget {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "nothing" => Ok(OnTarget::Nothing),
            "finish" => Ok(OnTarget::Finish),
            _ => Err(format!("unknown on_target {s:?} (nothing, finish)")),
        }
    }
}

impl fmt::Display for OnTarget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            OnTarget::Nothing => "nothing",
            OnTarget::Finish => "finish",
        })
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum StepError {
    #[error("{got} actions for {agents} agents")]
    ActionCount { got: usize, agents: usize },
    #[error("the episode is over")]
    Over,
}

/// No arrival yet (see `solved_since`).
const UNSOLVED: u32 = u32::MAX;

/// One episode of an instance under POGEMA's soft collision rules.
#[derive(Debug, Clone)]
pub struct World {
    grid: Grid,
    starts: Vec<Pos>,
    initial_goals: Vec<Pos>,
    changes: Vec<GoalChange>,
    max_steps: u32,
    on_target: OnTarget,

    positions: Vec<Pos>,
    cells: Vec<u32>,
    goals: Vec<Pos>,
    active: Vec<bool>,
    occupant: Vec<u32>,
    step: u32,
    next_change: usize,
    done: bool,
    collisions: u64,
    /// The 0-based step from which the agent has stood on its goal without a break
    /// (POGEMA's solve time); for `finish`, the step it left the grid.
    solved_since: Vec<u32>,

    resolver: SoftCollision,
    target: Vec<u32>,
    cancel: Vec<Option<Cancel>>,
    moved: Vec<bool>,
}

impl World {
    pub fn new(instance: &Instance, on_target: OnTarget) -> World {
        let grid = instance.grid().clone();
        let n = instance.agents();
        let cells = grid.cells();
        let mut world = World {
            resolver: SoftCollision::new(cells, n),
            starts: instance.starts().to_vec(),
            initial_goals: instance.goals().to_vec(),
            changes: instance.goal_changes().to_vec(),
            max_steps: instance.max_steps(),
            on_target,
            positions: Vec::with_capacity(n),
            cells: vec![0; n],
            goals: Vec::with_capacity(n),
            active: vec![true; n],
            occupant: vec![EMPTY; cells],
            step: 0,
            next_change: 0,
            done: false,
            collisions: 0,
            solved_since: vec![UNSOLVED; n],
            target: vec![0; n],
            cancel: vec![None; n],
            moved: vec![false; n],
            grid,
        };
        world.reset();
        world
    }

    /// Back to step 0 with the starts and initial goals.
    pub fn reset(&mut self) {
        self.occupant.fill(EMPTY);
        self.positions.clear();
        self.positions.extend_from_slice(&self.starts);
        self.goals.clear();
        self.goals.extend_from_slice(&self.initial_goals);
        for (i, &p) in self.starts.iter().enumerate() {
            let c = self.grid.index(p) as u32;
            self.cells[i] = c;
            self.occupant[c as usize] = i as u32;
        }
        self.active.fill(true);
        self.solved_since.fill(UNSOLVED);
        self.step = 0;
        self.next_change = 0;
        self.done = false;
        self.collisions = 0;
    }

    /// Plays one joint action; writes each agent's [`StepEvent`] into `events`.
    /// Returns whether the episode is over after this step.
    pub fn step(
        &mut self,
        actions: &[Action],
        events: &mut [StepEvent],
    ) -> Result<bool, StepError> {
        let n = self.positions.len();
        if actions.len() != n || events.len() != n {
            return Err(StepError::ActionCount {
                got: actions.len(),
                agents: n,
            });
        }
        if self.done {
            return Err(StepError::Over);
        }
        for i in 0..n {
            self.target[i] = match self.grid.step(self.positions[i], actions[i]) {
                Some(q) => self.grid.index(q) as u32,
                None => BLOCKED,
            };
        }
        self.resolver.resolve(
            &self.cells,
            &self.active,
            &self.occupant,
            &mut self.target,
            &mut self.cancel,
        );
        // Vacate first, then occupy: in a rotating cycle every cell changes hands.
        for i in 0..n {
            self.moved[i] = self.active[i] && self.target[i] != self.cells[i];
            if self.moved[i] {
                self.occupant[self.cells[i] as usize] = EMPTY;
            }
        }
        for i in 0..n {
            if self.moved[i] {
                self.cells[i] = self.target[i];
                self.positions[i] = self.grid.pos(self.target[i] as usize);
                self.occupant[self.target[i] as usize] = i as u32;
            }
        }
        let step0 = self.step; // POGEMA counts steps from 0 in its metrics
        self.step += 1;
        let changes_pending = self.next_change < self.changes.len();
        self.done = self.step >= self.max_steps || !changes_pending && self.all_on_goal();
        for i in 0..n {
            if !self.active[i] {
                events[i] = StepEvent::left_grid();
                continue;
            }
            let on_goal = self.positions[i] == self.goals[i];
            let cancel = self.cancel[i];
            if cancel.is_some_and(Cancel::is_collision) {
                self.collisions += 1;
            }
            events[i] = StepEvent::new(self.moved[i], on_goal, cancel);
            if on_goal {
                if self.solved_since[i] == UNSOLVED {
                    self.solved_since[i] = step0;
                }
                if self.on_target == OnTarget::Finish {
                    self.active[i] = false;
                    self.occupant[self.cells[i] as usize] = EMPTY;
                }
            } else if !self.done {
                self.solved_since[i] = UNSOLVED;
            }
            // POGEMA's quirk, kept for agreement with its published figures: an agent
            // that leaves its goal in the very last step keeps its earlier solve time.
        }
        if !self.done {
            self.apply_goal_changes();
        }
        Ok(self.done)
    }

    /// Goal changes scheduled for the step just played. The new goal counts from the
    /// next step on: an agent already standing on it has not yet reached it.
    fn apply_goal_changes(&mut self) {
        while let Some(c) = self
            .changes
            .get(self.next_change)
            .filter(|c| c.step <= self.step)
        {
            let a = c.agent.index();
            if self.active[a] && self.goals[a] != c.goal {
                self.goals[a] = c.goal;
                self.solved_since[a] = UNSOLVED;
            }
            self.next_change += 1;
        }
    }

    /// Every agent on its goal after the moves of this step (or gone from the grid).
    fn all_on_goal(&self) -> bool {
        self.positions
            .iter()
            .zip(&self.goals)
            .zip(&self.active)
            .all(|((p, g), &active)| !active || p == g)
    }

    /// Ends the episode now (a replay that ran out of actions, an evaluation budget).
    pub fn stop(&mut self) {
        self.done = true;
    }

    /// The metrics of the episode so far, as POGEMA reports them when it ends now.
    pub fn metrics(&self) -> EpisodeMetrics {
        let n = self.positions.len();
        let ep_length = self.step;
        let solved = self
            .positions
            .iter()
            .zip(&self.goals)
            .zip(&self.active)
            .filter(|((p, g), active)| match self.on_target {
                OnTarget::Nothing => p == g,
                OnTarget::Finish => !**active,
            })
            .count();
        let times = self.solved_since.iter().map(|&s| match s {
            UNSOLVED => u64::from(ep_length),
            s => u64::from(s) + 1,
        });
        let (soc, makespan) = times.fold((0, 0), |(soc, mk), t| (soc + t, mk.max(t)));
        EpisodeMetrics::new(solved, n, soc, makespan, ep_length, self.collisions)
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    pub fn positions(&self) -> &[Pos] {
        &self.positions
    }

    /// Current goals (after any goal change so far).
    pub fn goals(&self) -> &[Pos] {
        &self.goals
    }

    /// The agent on cell `p`, if any (agents that left the grid stand nowhere).
    pub fn agent_at(&self, p: Pos) -> Option<usize> {
        let a = *self.occupant.get(self.grid.index(p))?;
        (a != EMPTY).then_some(a as usize)
    }

    /// Agents still on the grid (all of them unless `on_target = finish`).
    pub fn active(&self) -> &[bool] {
        &self.active
    }

    pub fn agents(&self) -> usize {
        self.positions.len()
    }

    /// Steps played.
    pub fn steps(&self) -> u32 {
        self.step
    }

    pub fn max_steps(&self) -> u32 {
        self.max_steps
    }

    pub fn is_done(&self) -> bool {
        self.done
    }

    pub fn on_target(&self) -> OnTarget {
        self.on_target
    }

    /// The step (counting the first as 1) from which agent `i` has stood on its goal
    /// without a break; `None` while it is off its goal.
    pub fn solve_time(&self, i: usize) -> Option<u64> {
        match self.solved_since[i] {
            UNSOLVED => None,
            s => Some(u64::from(s) + 1),
        }
    }

    /// Collisions among agents so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }
}
