//! A plan: one path per agent, with its sum of costs and makespan.

use crate::expert::Clock;
use crate::pos::Pos;

/// `paths[i][t]` is agent i at time t (t = 0 its start). A path may end early: the agent
/// then stays at its last cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub expert: String,
    pub paths: Vec<Vec<Pos>>,
    pub soc: u64,
    pub makespan: u64,
    pub runtime_ms: f64,
    /// Budget checks the expert made (see [`crate::Budget`]): its cost, the same on
    /// every machine. 0 for plans read from files and external experts.
    pub work: u64,
    /// The wall-clock limit ended the search: another machine may give another plan.
    pub stopped_by_time: bool,
}

impl Solution {
    /// A solution whose costs are computed from its paths and the goals.
    pub fn from_paths(
        expert: impl Into<String>,
        paths: Vec<Vec<Pos>>,
        goals: &[Pos],
        runtime_ms: f64,
    ) -> Solution {
        let costs = Costs::of(&paths, goals);
        Solution {
            expert: expert.into(),
            paths,
            soc: costs.soc,
            makespan: costs.makespan,
            runtime_ms,
            work: 0,
            stopped_by_time: false,
        }
    }

    /// The solution with the run time, work and stop of the solve `clock` timed.
    pub fn with_clock(self, clock: &Clock) -> Solution {
        Solution {
            runtime_ms: clock.elapsed_ms(),
            work: clock.work_done(),
            stopped_by_time: clock.stopped_by_time(),
            ..self
        }
    }

    /// Agent `agent` at time `t`, staying at its last cell after its path ends.
    pub fn at(&self, agent: usize, t: usize) -> Option<Pos> {
        let path = self.paths.get(agent)?;
        path.get(t).or(path.last()).copied()
    }

    /// The longest path's length in steps.
    pub fn horizon(&self) -> usize {
        self.paths
            .iter()
            .map(|p| p.len().saturating_sub(1))
            .max()
            .unwrap_or(0)
    }
}

/// Standard MAPF costs of a set of paths.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Costs {
    /// Σ over agents of the time from which each stays on its goal.
    pub soc: u64,
    /// The largest such time.
    pub makespan: u64,
}

impl Costs {
    /// Costs of paths that end on their goals (a path that does not is charged its length).
    pub fn of(paths: &[Vec<Pos>], goals: &[Pos]) -> Costs {
        let arrivals = paths.iter().zip(goals).map(|(p, &g)| arrival(p, g));
        arrivals.fold(
            Costs {
                soc: 0,
                makespan: 0,
            },
            |c, a| Costs {
                soc: c.soc + a,
                makespan: c.makespan.max(a),
            },
        )
    }
}

/// The time from which `path` stays on `goal` (its length if it ends elsewhere).
pub fn arrival(path: &[Pos], goal: Pos) -> u64 {
    let mut t = path.len().saturating_sub(1);
    if path.last() != Some(&goal) {
        return t as u64;
    }
    while t > 0 && path[t - 1] == goal {
        t -= 1;
    }
    t as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrival_counts_waiting_before_leaving() {
        let g = Pos::new(0, 0);
        let o = Pos::new(0, 1);
        assert_eq!(arrival(&[g], g), 0);
        assert_eq!(arrival(&[g, g, g], g), 0);
        assert_eq!(arrival(&[o, g, g], g), 1);
        assert_eq!(arrival(&[g, o, g, g], g), 2);
        let c = Costs::of(&[vec![o, g], vec![g, o, g]], &[g, g]);
        assert_eq!(
            c,
            Costs {
                soc: 3,
                makespan: 2
            }
        );
    }
}
