//! An independent check of a solution against its instance: the rules of classical MAPF.

use crate::instance::Instance;
use crate::pos::Pos;
use crate::solution::{Costs, Solution};
use std::collections::HashMap;
use thiserror::Error;

/// The first thing wrong with a solution.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ValidationError {
    #[error("{paths} paths for {agents} agents")]
    PathCount { paths: usize, agents: usize },
    #[error("agent {agent} has an empty path")]
    EmptyPath { agent: usize },
    #[error("agent {agent} starts at {at}, its start is {start}")]
    WrongStart { agent: usize, at: Pos, start: Pos },
    #[error("agent {agent} ends at {at}, its goal is {goal}")]
    WrongGoal { agent: usize, at: Pos, goal: Pos },
    #[error("agent {agent} at t={t} is on a blocked or outside cell {at}")]
    Blocked { agent: usize, t: usize, at: Pos },
    #[error("agent {agent} jumps from {from} to {to} at t={t}")]
    Jump {
        agent: usize,
        t: usize,
        from: Pos,
        to: Pos,
    },
    #[error("agents {first} and {second} are both at {at} at t={t} (vertex conflict)")]
    Vertex {
        first: usize,
        second: usize,
        t: usize,
        at: Pos,
    },
    #[error("agents {first} and {second} swap {a} and {b} at t={t} (edge conflict)")]
    Swap {
        first: usize,
        second: usize,
        t: usize,
        a: Pos,
        b: Pos,
    },
    #[error("reported soc {reported}, but the paths cost {actual}")]
    Soc { reported: u64, actual: u64 },
    #[error("reported makespan {reported}, but the paths give {actual}")]
    Makespan { reported: u64, actual: u64 },
    #[error("the instance has goal changes; a plan is checked against fixed goals only")]
    GoalChanges,
}

/// Checks every rule and returns the recomputed costs.
/// (The rulebook in order, one short check per rule over one pass of the plan: it
/// stays one function so that it reads as the rules do.)
pub fn validate(instance: &Instance, solution: &Solution) -> Result<Costs, ValidationError> {
    if !instance.goal_changes().is_empty() {
        return Err(ValidationError::GoalChanges);
    }
    let grid = instance.grid();
    let paths = &solution.paths;
    if paths.len() != instance.agents() {
        return Err(ValidationError::PathCount {
            paths: paths.len(),
            agents: instance.agents(),
        });
    }
    for (agent, path) in paths.iter().enumerate() {
        let (Some(&first), Some(&last)) = (path.first(), path.last()) else {
            return Err(ValidationError::EmptyPath { agent });
        };
        let (start, goal) = (instance.starts()[agent], instance.goals()[agent]);
        if first != start {
            return Err(ValidationError::WrongStart {
                agent,
                at: first,
                start,
            });
        }
        if last != goal {
            return Err(ValidationError::WrongGoal {
                agent,
                at: last,
                goal,
            });
        }
        for (t, &at) in path.iter().enumerate() {
            if grid.is_blocked(at) {
                return Err(ValidationError::Blocked { agent, t, at });
            }
            if t > 0 && path[t - 1].manhattan(at) > 1 {
                return Err(ValidationError::Jump {
                    agent,
                    t,
                    from: path[t - 1],
                    to: at,
                });
            }
        }
    }
    let horizon = solution.horizon();
    let mut cells: HashMap<Pos, usize> = HashMap::with_capacity(paths.len());
    let mut moves: HashMap<(Pos, Pos), usize> = HashMap::with_capacity(paths.len());
    for t in 0..=horizon {
        cells.clear();
        moves.clear();
        for agent in 0..paths.len() {
            let at = solution.at(agent, t).expect("paths are non-empty");
            if let Some(first) = cells.insert(at, agent) {
                return Err(ValidationError::Vertex {
                    first,
                    second: agent,
                    t,
                    at,
                });
            }
            if t > 0 {
                let from = solution.at(agent, t - 1).expect("paths are non-empty");
                if from != at {
                    if let Some(&first) = moves.get(&(at, from)) {
                        return Err(ValidationError::Swap {
                            first,
                            second: agent,
                            t,
                            a: from,
                            b: at,
                        });
                    }
                    moves.insert((from, at), agent);
                }
            }
        }
    }
    let costs = Costs::of(paths, instance.goals());
    if solution.soc != costs.soc {
        return Err(ValidationError::Soc {
            reported: solution.soc,
            actual: costs.soc,
        });
    }
    if solution.makespan != costs.makespan {
        return Err(ValidationError::Makespan {
            reported: solution.makespan,
            actual: costs.makespan,
        });
    }
    Ok(costs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    fn p(r: u16, c: u16) -> Pos {
        Pos::new(r, c)
    }

    fn corridor() -> Instance {
        let grid = Grid::from_rows(&["....", ".#.."]).unwrap();
        Instance::new(
            "c",
            grid,
            vec![p(0, 0), p(0, 3)],
            vec![p(0, 3), p(1, 0)],
            20,
        )
        .unwrap()
    }

    fn solution(paths: Vec<Vec<Pos>>) -> Solution {
        Solution::from_paths("test", paths, corridor().goals(), 0.0)
    }

    #[test]
    fn accepts_a_plan_that_steps_aside() {
        // Agent 1 dodges down into (1,3), (1,2) and comes back once agent 0 has passed.
        let a0 = vec![p(0, 0), p(0, 1), p(0, 2), p(0, 3)];
        let a1 = vec![
            p(0, 3),
            p(1, 3),
            p(1, 2),
            p(1, 2),
            p(0, 2),
            p(0, 1),
            p(0, 0),
            p(1, 0),
        ];
        let s = solution(vec![a0, a1]);
        assert_eq!(
            validate(&corridor(), &s),
            Ok(Costs {
                soc: 10,
                makespan: 7
            })
        );
    }

    #[test]
    fn finds_each_kind_of_error() {
        let inst = corridor();
        let check = |paths| validate(&inst, &solution(paths));
        let a1 = vec![
            p(0, 3),
            p(1, 3),
            p(1, 2),
            p(1, 2),
            p(0, 2),
            p(0, 1),
            p(0, 0),
            p(1, 0),
        ];
        assert!(matches!(
            check(vec![vec![p(0, 0)]]),
            Err(ValidationError::PathCount { .. })
        ));
        assert!(matches!(
            check(vec![vec![p(0, 1), p(0, 3)], a1.clone()]),
            Err(ValidationError::WrongStart { .. })
        ));
        assert!(matches!(
            check(vec![vec![p(0, 0), p(0, 1)], a1.clone()]),
            Err(ValidationError::WrongGoal { .. })
        ));
        assert!(matches!(
            check(vec![vec![p(0, 0), p(0, 3)], a1.clone()]),
            Err(ValidationError::Jump { .. })
        ));
        assert!(matches!(
            check(vec![
                vec![p(0, 0), p(1, 0), p(1, 1), p(0, 1), p(0, 2), p(0, 3)],
                a1.clone()
            ]),
            Err(ValidationError::Blocked { .. })
        ));
        // Straight at each other: they swap between (0,1) and (0,2).
        let head_on0 = vec![p(0, 0), p(0, 1), p(0, 2), p(0, 3)];
        let head_on1 = vec![p(0, 3), p(0, 2), p(0, 1), p(0, 0), p(1, 0)];
        assert!(matches!(
            check(vec![head_on0.clone(), head_on1]),
            Err(ValidationError::Swap { .. })
        ));
        // Both reach (0,2) at t=4.
        let late = vec![p(0, 0), p(0, 1), p(0, 1), p(0, 1), p(0, 2), p(0, 3)];
        assert!(matches!(
            check(vec![late, a1.clone()]),
            Err(ValidationError::Vertex { t: 4, .. })
        ));
        let mut s = solution(vec![vec![p(0, 0), p(0, 1), p(0, 2), p(0, 3)], a1]);
        s.soc += 1;
        assert!(matches!(
            validate(&inst, &s),
            Err(ValidationError::Soc { .. })
        ));
    }

    #[test]
    fn a_finished_agent_still_blocks_its_cell() {
        let grid = Grid::from_rows(&["..."]).unwrap();
        let inst =
            Instance::new("f", grid, vec![p(0, 0), p(0, 2)], vec![p(0, 1), p(0, 0)], 9).unwrap();
        let s = Solution::from_paths(
            "t",
            vec![
                vec![p(0, 0), p(0, 1)],
                vec![p(0, 2), p(0, 2), p(0, 1), p(0, 0)],
            ],
            inst.goals(),
            0.0,
        );
        assert!(matches!(
            validate(&inst, &s),
            Err(ValidationError::Vertex {
                first: 0,
                second: 1,
                t: 2,
                ..
            })
        ));
    }
}
