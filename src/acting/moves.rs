//! Who proposes each agent's moves (`--moves`): the model, or a shortest-path
//! follower with no model at all, so that a preset's rules can be measured around a
//! policy that knows nothing but its heuristic planes (how much the DT itself adds).

use super::LeverOptions;
use super::value::text_serde;
use clap::Args;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MovesOptions {
    /// Who proposes each agent's moves: `dt` (the model's logits) or `shortest-path`
    /// (no model: a move its heuristic planes mark as one step closer, ties broken by a
    /// hash of the step and the agent, else a wait; detours bend it as they bend the
    /// DT's planes), the baseline for the levers [paper: dt].
    #[arg(long, required = false)]
    pub moves: Proposer,
}

/// No rule of its own: the rollout asks the proposer for every agent's logits.
impl LeverOptions for MovesOptions {}

/// Where the logits the levers act on come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Proposer {
    /// The Decision Transformer.
    #[default]
    Dt,
    /// The heuristic planes alone, read at the agent's own cell.
    ShortestPath,
}

impl FromStr for Proposer {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "dt" => Ok(Proposer::Dt),
            "shortest-path" => Ok(Proposer::ShortestPath),
            _ => Err(format!("unknown proposer `{s}` (dt, shortest-path)")),
        }
    }
}

impl fmt::Display for Proposer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Proposer::Dt => "dt",
            Proposer::ShortestPath => "shortest-path",
        })
    }
}

text_serde!(Proposer);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proposers_parse_and_print_as_given() {
        for text in ["dt", "shortest-path"] {
            assert_eq!(text.parse::<Proposer>().unwrap().to_string(), text);
        }
        assert!("shortest".parse::<Proposer>().is_err());
    }
}
