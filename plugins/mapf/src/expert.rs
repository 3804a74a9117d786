//! The one interface every expert implements, and the budget it solves within.

use crate::instance::Instance;
use crate::solution::Solution;
use crate::validate::ValidationError;
use std::cell::Cell;
use std::fmt;
use std::rc::Rc;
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

/// Limits on one solve: wall time, search nodes (high-level nodes or expansions, as
/// each expert counts them) and work. `None` is no limit.
///
/// Work is the number of times the solver looks at its budget (about once per 32 LaCAM
/// iterations, per LNS neighbourhood, per scatter route, per 1,024 low-level expansions):
/// a budget of work gives the same plan on any machine, however fast or loaded, where a
/// time limit does not.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Budget {
    pub time_limit: Option<Duration>,
    pub node_limit: Option<u64>,
    pub work_limit: Option<u64>,
}

impl Budget {
    pub fn time(limit: Duration) -> Budget {
        Budget {
            time_limit: Some(limit),
            ..Budget::default()
        }
    }

    pub fn seconds(secs: f64) -> Budget {
        Budget::time(Duration::from_secs_f64(secs))
    }

    /// `work` budget checks, with `secs` of wall time as a safety net.
    pub fn work(work: u64, secs: f64) -> Budget {
        Budget {
            work_limit: Some(work),
            ..Budget::seconds(secs)
        }
    }

    /// Whether the solve has an end other than its nodes: what anytime solvers improve
    /// their plan until.
    pub fn is_limited(&self) -> bool {
        self.time_limit.is_some() || self.work_limit.is_some()
    }

    /// Starts the clock.
    pub fn start(&self) -> Clock {
        let start = Instant::now();
        Clock {
            start,
            end: self.time_limit.map(|t| start + t),
            work_end: self.work_limit,
            work: Rc::default(),
            budget: *self,
        }
    }
}

/// The work a solve has done, shared by a clock and the shares made from it.
#[derive(Debug, Default)]
struct Work {
    checks: Cell<u64>,
    /// The wall clock ended a check: the plan depends on the machine's speed.
    stopped_by_time: Cell<bool>,
}

/// A running budget.
#[derive(Debug, Clone)]
pub struct Clock {
    start: Instant,
    end: Option<Instant>,
    work_end: Option<u64>,
    work: Rc<Work>,
    budget: Budget,
}

impl Clock {
    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }

    pub fn elapsed_ms(&self) -> f64 {
        self.elapsed().as_secs_f64() * 1e3
    }

    /// A clock for part of the work: it runs out after `fraction` (0 to 1) of what is
    /// left of this one, in time and in work.
    pub fn share(&self, fraction: f64) -> Clock {
        let fraction = fraction.clamp(0.0, 1.0);
        let now = Instant::now();
        let done = self.work.checks.get();
        Clock {
            end: self
                .end
                .map(|e| now + e.saturating_duration_since(now).mul_f64(fraction)),
            work_end: self
                .work_end
                .map(|e| done + (e.saturating_sub(done) as f64 * fraction) as u64),
            ..self.clone()
        }
    }

    /// Whether this clock has an end other than nodes.
    pub fn is_limited(&self) -> bool {
        self.end.is_some() || self.work_end.is_some()
    }

    /// One budget check: counts one unit of work, then says whether the work or the time
    /// is used up.
    pub fn timed_out(&self) -> bool {
        let checks = self.work.checks.get() + 1;
        self.work.checks.set(checks);
        if self.work_end.is_some_and(|e| checks > e) {
            return true;
        }
        if self.end.is_some_and(|e| Instant::now() >= e) {
            self.work.stopped_by_time.set(true);
            return true;
        }
        false
    }

    /// Whether the wall clock ended a check in this solve (the work limit did not):
    /// another machine may give another plan.
    pub fn stopped_by_time(&self) -> bool {
        self.work.stopped_by_time.get()
    }

    /// The budget checks so far.
    pub fn work_done(&self) -> u64 {
        self.work.checks.get()
    }

    /// `Err` when the time or the work is up or `nodes` passed the node limit.
    pub fn check(&self, nodes: u64) -> Result<(), SolveError> {
        if let Some(limit) = self.budget.node_limit.filter(|&l| nodes > l) {
            return Err(SolveError::NodeLimit { limit });
        }
        if self.timed_out() {
            return Err(self.timeout());
        }
        Ok(())
    }

    /// The failure for a used-up budget: the work limit's when the work is up, else the
    /// time limit's.
    pub fn timeout(&self) -> SolveError {
        match self.budget.work_limit {
            Some(limit) if !self.stopped_by_time() => SolveError::WorkLimit { limit },
            _ => SolveError::TimeLimit {
                limit: self.budget.time_limit.unwrap_or_default(),
            },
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
    #[error("no plan within the work limit of {limit} budget checks")]
    WorkLimit { limit: u64 },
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
            SolveError::TimeLimit { .. }
                | SolveError::NodeLimit { .. }
                | SolveError::WorkLimit { .. }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_work_budget_ends_after_its_checks_and_shares_split_what_is_left() {
        let clock = Budget::work(10, 3600.0).start();
        for _ in 0..4 {
            assert!(!clock.timed_out());
        }
        // Half of the 6 checks left; the share's checks count for the whole too.
        let half = clock.share(0.5);
        assert_eq!((0..4).filter(|_| !half.timed_out()).count(), 3);
        assert_eq!(clock.work_done(), 8);
        assert!(!clock.timed_out() && !clock.timed_out());
        assert!(clock.timed_out());
        assert!(!clock.stopped_by_time());
        assert_eq!(clock.timeout(), SolveError::WorkLimit { limit: 10 });
    }

    #[test]
    fn the_clock_ending_a_work_budget_is_recorded() {
        let clock = Budget::work(1_000_000, 0.0).start();
        assert!(clock.timed_out());
        assert!(clock.stopped_by_time());
        assert!(matches!(clock.timeout(), SolveError::TimeLimit { .. }));
        // Without limits nothing ends, and a share of nothing is nothing.
        let free = Budget::default().start();
        assert!(!free.is_limited() && !free.share(0.5).is_limited());
        assert!(!free.timed_out());
    }
}
