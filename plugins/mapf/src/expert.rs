//! The one interface every expert implements, and the budget it solves within.

use crate::instance::Instance;
use crate::solution::Solution;
use crate::validate::ValidationError;
use std::fmt;
use std::time::{Duration, Instant};
use thiserror::Error;

/// What an expert promises about the plans it returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Guarantee {
    /// Minimal sum of costs (standard convention), when it returns a plan.
    Optimal,
    /// Sum of costs at most `factor` × the optimum.
    BoundedSuboptimal { factor: f64 },
    /// Finds a plan whenever one exists, given enough time; no bound on its cost.
    Complete,
    /// Finds a plan for all but some hard instances, and tells when it gives up.
    Incomplete,
    /// Unknown (an external command): trust its plans only after validation.
    Unknown,
}

impl fmt::Display for Guarantee {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Guarantee::Optimal => f.write_str("optimal"),
            Guarantee::BoundedSuboptimal { factor } => {
                write!(f, "bounded-suboptimal (w = {factor})")
            }
            Guarantee::Complete => f.write_str("complete"),
            Guarantee::Incomplete => f.write_str("incomplete"),
            Guarantee::Unknown => f.write_str("unknown"),
        }
    }
}

/// Limits on one solve: wall time and search nodes (high-level nodes or expansions,
/// as each expert counts them). `None` is no limit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Budget {
    pub time_limit: Option<Duration>,
    pub node_limit: Option<u64>,
}

impl Budget {
    pub fn time(limit: Duration) -> Budget {
        Budget {
            time_limit: Some(limit),
            node_limit: None,
        }
    }

    pub fn seconds(secs: f64) -> Budget {
        Budget::time(Duration::from_secs_f64(secs))
    }

    /// Starts the clock.
    pub fn start(&self) -> Clock {
        let start = Instant::now();
        Clock {
            start,
            end: self.time_limit.map(|t| start + t),
            budget: *self,
        }
    }
}

/// A running budget.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    start: Instant,
    end: Option<Instant>,
    budget: Budget,
}

impl Clock {
    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }

    pub fn elapsed_ms(&self) -> f64 {
        self.elapsed().as_secs_f64() * 1e3
    }

    /// A clock for part of the work: it runs out after `share` from now, or when this
    /// one does, whichever is first.
    pub fn share(&self, share: Duration) -> Clock {
        let end = Instant::now() + share;
        Clock {
            end: Some(self.end.map_or(end, |e| e.min(end))),
            ..*self
        }
    }

    /// Time left, `None` when unlimited.
    pub fn remaining(&self) -> Option<Duration> {
        self.end
            .map(|e| e.saturating_duration_since(Instant::now()))
    }

    pub fn timed_out(&self) -> bool {
        self.end.is_some_and(|e| Instant::now() >= e)
    }

    /// `Err` when the time is up or `nodes` passed the node limit.
    pub fn check(&self, nodes: u64) -> Result<(), SolveError> {
        if let Some(limit) = self.budget.node_limit.filter(|&l| nodes > l) {
            return Err(SolveError::NodeLimit { limit });
        }
        if self.timed_out() {
            return Err(self.timeout());
        }
        Ok(())
    }

    /// The time-limit failure for this budget.
    pub fn timeout(&self) -> SolveError {
        SolveError::TimeLimit {
            limit: self.budget.time_limit.unwrap_or_default(),
        }
    }
}

/// Why an expert returned no plan.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolveError {
    #[error("no plan within the time limit of {:.3} s", limit.as_secs_f64())]
    TimeLimit { limit: Duration },
    #[error("no plan within the node limit of {limit}")]
    NodeLimit { limit: u64 },
    #[error("the instance has no solution: {0}")]
    Unsolvable(String),
    #[error("{0}")]
    Unsupported(String),
    /// An external command crashed, printed something that is not a plan, ...
    #[error("{0}")]
    Failed(String),
    #[error("the plan is invalid: {0}")]
    InvalidPlan(ValidationError),
}

impl SolveError {
    /// Budget exhaustion (time or nodes), as opposed to a failure of the expert.
    pub fn is_budget(&self) -> bool {
        matches!(
            self,
            SolveError::TimeLimit { .. } | SolveError::NodeLimit { .. }
        )
    }
}

/// A MAPF solver that dtzoo can collect expert data with.
pub trait Expert: Send + Sync {
    /// The registry name (`lacam`, `cbs`, ...).
    fn name(&self) -> &str;
    /// One line for `dtzoo expert list`.
    fn description(&self) -> String;
    fn guarantee(&self) -> Guarantee;
    /// A plan for `instance` (fixed goals: goal changes are the simulator's business)
    /// within `budget`, or why there is none. The registry validates every plan.
    fn solve(&self, instance: &Instance, budget: &Budget) -> Result<Solution, SolveError>;
}

/// Fails for instances with goal changes, which an expert's single plan cannot follow.
pub fn require_static(expert: &str, instance: &Instance) -> Result<(), SolveError> {
    if instance.goal_changes().is_empty() {
        Ok(())
    } else {
        Err(SolveError::Unsupported(format!(
            "{expert} plans for fixed goals; {} has goal changes (solve each stretch between changes)",
            instance.name()
        )))
    }
}
