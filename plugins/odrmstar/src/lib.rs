//! dtzoo-odrmstar: ODrM*, M* with operator decomposition and recursive collision sets
//! (Wagner & Choset 2015; Ferner, Wagner & Choset 2013), as PRIMAL and SCRIMP use it
//! for expert data, with the inflation factor ε: plans cost at most ε × the optimum
//! (ε = 1: optimal).
//!
//! Unlike the reference od_mstar3, costs here are the standard sum of costs: waiting on
//! a goal is free only when the agent stays there to the end (see `joint`), so that
//! ODrM* with ε = 1 agrees with CBS on every instance.

mod collision;
mod joint;
mod mstar;

use dtzoo_mapf::expert::require_static;
use dtzoo_mapf::options::{Configure, OptionError, parse};
use dtzoo_mapf::{Budget, Expert, Guarantee, Instance, Problem, Solution, SolveError};
use joint::Joint;
use mstar::Context;

#[derive(Debug, Clone)]
pub struct OdrMstar {
    /// Heuristic inflation, at least 1.
    pub epsilon: f64,
    pub mode: Mode,
}

/// How collision sets are expanded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// rM*: each collision group smaller than the planner follows a sub-planner's plan.
    Recursive,
    /// ODM*: every coupled agent tries every move, by operator decomposition.
    Flat,
    /// Rounds of each in turn, with doubling expansion budgets, until one finds the
    /// plan: rM* is far faster on most instances, ODM* on some dense ones.
    Portfolio,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "recursive" => Ok(Mode::Recursive),
            "flat" => Ok(Mode::Flat),
            "portfolio" => Ok(Mode::Portfolio),
            _ => Err(format!("unknown mode {s:?} (recursive, flat, portfolio)")),
        }
    }
}

impl Configure for OdrMstar {
    fn keys(&self) -> &'static str {
        "eps=F (at least 1; 1 is optimal), mode=portfolio|recursive|flat"
    }

    fn set(&mut self, key: &str, value: &str) -> Result<(), OptionError> {
        match key {
            "eps" => {
                let eps: f64 = parse(key, value)?;
                if eps.is_nan() || eps < 1.0 {
                    return Err(OptionError::Bad {
                        key: key.to_string(),
                        value: value.to_string(),
                        why: "must be at least 1".into(),
                    });
                }
                self.epsilon = eps;
            }
            "mode" => self.mode = parse(key, value)?,
            _ => return Err(OptionError::Unknown(key.to_string())),
        }
        Ok(())
    }
}

impl Default for OdrMstar {
    fn default() -> Self {
        OdrMstar {
            epsilon: 1.0,
            mode: Mode::Portfolio,
        }
    }
}

/// Expansions of a portfolio's first rounds.
const FIRST_ROUND: u64 = 20_000;

/// Most agents one solve takes (collision sets are 64-bit masks).
pub const MAX_AGENTS: usize = 64;

impl Expert for OdrMstar {
    fn name(&self) -> &str {
        "odrmstar"
    }

    fn description(&self) -> String {
        format!(
            "ODrM* (Wagner & Choset): M* with operator decomposition and recursive collision sets, epsilon = {}",
            self.epsilon
        )
    }

    fn guarantee(&self) -> Guarantee {
        if self.epsilon == 1.0 {
            Guarantee::Optimal
        } else {
            Guarantee::BoundedSuboptimal {
                factor: self.epsilon,
            }
        }
    }

    fn solve(&self, instance: &Instance, budget: &Budget) -> Result<Solution, SolveError> {
        let clock = budget.start();
        require_static(self.name(), instance)?;
        if self.epsilon.is_nan() || self.epsilon < 1.0 {
            return Err(SolveError::Unsupported(format!(
                "epsilon {} must be at least 1",
                self.epsilon
            )));
        }
        let n = instance.agents();
        if n > MAX_AGENTS {
            return Err(SolveError::Unsupported(format!(
                "ODrM* takes at most {MAX_AGENTS} agents, not {n}"
            )));
        }
        let problem = Problem::new(instance);
        let (graph, goals, dist) = (&problem.graph, &problem.goals, &problem.dist);
        let start = Joint {
            cells: problem.starts.clone().into(),
            done: 0,
        };
        let agents: Vec<u32> = (0..n as u32).collect();
        let plan = 'rounds: {
            for round in 0u32.. {
                let (recursive, limit) = match self.mode {
                    Mode::Recursive => (true, u64::MAX),
                    Mode::Flat => (false, u64::MAX),
                    Mode::Portfolio => {
                        (round.is_multiple_of(2), FIRST_ROUND << (round / 2).min(40))
                    }
                };
                let mut ctx = Context::new(graph, goals, dist, self.epsilon, &clock);
                ctx.recursive = recursive;
                ctx.max_expansions = limit;
                match ctx.search(&agents, start.clone()) {
                    Ok(Some(plan)) => break 'rounds plan,
                    Ok(None) => {
                        return Err(SolveError::Unsolvable(
                            "ODrM* searched every joint state it could reach".into(),
                        ));
                    }
                    // This round's share is used up (or its memory): the other kind next.
                    Err(SolveError::NodeLimit { .. }) if limit != u64::MAX => continue,
                    Err(SolveError::Failed(_))
                        if self.mode == Mode::Portfolio && !clock.timed_out() =>
                    {
                        continue;
                    }
                    Err(e) => return Err(e),
                }
            }
            unreachable!("rounds end with a plan or a failure")
        };
        let paths = (0..n).map(|k| plan.iter().map(|(j, _)| j.cells[k]).collect());
        Ok(problem.solution(self.name(), paths, 0.0).with_clock(&clock))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::{Grid, Pos, validate};

    #[test]
    fn leaves_its_goal_when_it_must() {
        let p = |v: &[(u16, u16)]| v.iter().map(|&(r, c)| Pos::new(r, c)).collect();
        let i = Instance::new(
            "t",
            Grid::from_rows(&["....", "#.##"]).unwrap(),
            p(&[(0, 1), (0, 3)]),
            p(&[(0, 1), (0, 0)]),
            64,
        )
        .unwrap();
        let s = OdrMstar::default()
            .solve(&i, &Budget::seconds(5.0))
            .unwrap();
        validate(&i, &s).unwrap();
        assert_eq!(s.soc, 6);
    }
}
