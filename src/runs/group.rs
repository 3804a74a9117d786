//! A column of `dtzoo compare`: one run, or runs of one model with one set of acting
//! options on different suites joined with `+` (`71+72`), their episodes pooled, so that
//! a model is compared over a whole benchmark (POGEMA's two suites) or development set.

use super::{EpisodeRow, RunInfo, RunStore, RunsError};
use serde::{Serialize, Serializer};
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// Run ids, at least one and none twice.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunGroup(Vec<i64>);

#[derive(Debug, Error)]
pub enum GroupError {
    #[error("`{0}` is not a run id, nor run ids joined with `+` (e.g. 71+72)")]
    Syntax(String),
    #[error("run {0} is given twice in `{1}`")]
    Repeated(i64, String),
    #[error(transparent)]
    Runs(#[from] RunsError),
    #[error(
        "runs {0}: joined runs must be one model with one set of acting options, and run {1}'s {2} differs from run {3}'s"
    )]
    Mixed(RunGroup, i64, &'static str, i64),
    #[error("runs {0}: runs {1} and {2} are both on {3}; joined runs are on different suites")]
    SameSuite(RunGroup, i64, i64, String),
}

/// A group's runs, ordered by suite so that two groups over the same suites pair episode
/// by episode, and their episodes in that order.
#[derive(Debug)]
pub struct Joined {
    pub runs: Vec<RunInfo>,
    pub episodes: Vec<EpisodeRow>,
}

impl RunGroup {
    pub fn single(id: i64) -> RunGroup {
        RunGroup(vec![id])
    }

    /// Runs joined in this order; `None` if empty or an id repeats.
    pub fn joined(ids: Vec<i64>) -> Option<RunGroup> {
        (!ids.is_empty() && repeated(&ids).is_none()).then_some(RunGroup(ids))
    }

    /// `run 71`, or `runs 71+72`.
    pub fn name(&self) -> String {
        match self.0.as_slice() {
            [one] => format!("run {one}"),
            _ => format!("runs {self}"),
        }
    }

    /// The runs and their episodes, checked to be one model and options on different
    /// suites.
    pub fn join(&self, store: &RunStore) -> Result<Joined, GroupError> {
        let mut runs = self
            .0
            .iter()
            .map(|&id| store.run(id))
            .collect::<Result<Vec<_>, _>>()?;
        runs.sort_by(|a, b| a.suite.cmp(&b.suite));
        let first = &runs[0];
        for r in &runs[1..] {
            let differs = [
                ("model", r.model != first.model),
                ("checkpoint", r.checkpoint != first.checkpoint),
                ("acting options", r.options != first.options),
            ];
            if let Some((what, _)) = differs.iter().find(|(_, d)| *d) {
                return Err(GroupError::Mixed(self.clone(), r.id, what, first.id));
            }
        }
        if let Some(w) = runs.windows(2).find(|w| w[0].suite == w[1].suite) {
            return Err(GroupError::SameSuite(
                self.clone(),
                w[0].id,
                w[1].id,
                w[0].suite.clone(),
            ));
        }
        let mut episodes = Vec::new();
        for r in &runs {
            episodes.extend(store.episodes(r.id)?);
        }
        Ok(Joined { runs, episodes })
    }
}

/// The first id that comes again.
fn repeated(ids: &[i64]) -> Option<i64> {
    (1..ids.len()).find_map(|i| ids[..i].contains(&ids[i]).then_some(ids[i]))
}

impl FromStr for RunGroup {
    type Err = GroupError;

    fn from_str(s: &str) -> Result<RunGroup, GroupError> {
        let ids = s
            .split('+')
            .map(|p| p.trim().parse::<i64>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| GroupError::Syntax(s.to_string()))?;
        // `split` yields at least one part, so `ids` is never empty here.
        match repeated(&ids) {
            Some(id) => Err(GroupError::Repeated(id, s.to_string())),
            None => Ok(RunGroup(ids)),
        }
    }
}

impl fmt::Display for RunGroup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ids: Vec<String> = self.0.iter().map(i64::to_string).collect();
        f.write_str(&ids.join("+"))
    }
}

/// A run's id as a number, a group's as a list.
impl Serialize for RunGroup {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.0.as_slice() {
            [one] => s.serialize_i64(*one),
            ids => ids.serialize(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_one_run_or_several_joined() {
        assert_eq!("71".parse::<RunGroup>().unwrap(), RunGroup::single(71));
        let g: RunGroup = "71+72".parse().unwrap();
        assert_eq!(g, RunGroup::joined(vec![71, 72]).unwrap());
        assert_eq!(
            (g.to_string(), g.name()),
            ("71+72".into(), "runs 71+72".into())
        );
        assert_eq!(RunGroup::single(3).name(), "run 3");
        for bad in ["", "+", "71+", "a", "71+x", "1.5"] {
            assert!(
                matches!(bad.parse::<RunGroup>(), Err(GroupError::Syntax(_))),
                "{bad}"
            );
        }
        assert!(matches!(
            "4+5+4".parse::<RunGroup>(),
            Err(GroupError::Repeated(4, _))
        ));
    }

    #[test]
    fn serialises_a_run_as_its_id_and_a_group_as_a_list() {
        let one = serde_json::to_value(RunGroup::single(7)).unwrap();
        let two = serde_json::to_value(RunGroup::joined(vec![7, 8]).unwrap()).unwrap();
        assert_eq!(
            (one, two),
            (serde_json::json!(7), serde_json::json!([7, 8]))
        );
        assert!(RunGroup::joined(vec![]).is_none());
    }
}
