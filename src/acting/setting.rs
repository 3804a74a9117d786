//! What the agents know of one another when they act, so that like is set beside like:
//! dtzoo's runs and the published rows each carry one.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// How much the agents share, from least to most (so the most of several levers wins).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Setting {
    /// Each agent acts on its own view, with no messages (MAPF-GPT, the DT alone).
    Decentralised,
    /// Agents exchange messages or push one another (SCRIMP, DCC, dtzoo's shield).
    Neighbours,
    /// One planner sees every agent (LaCAM, an LLM steering all agents).
    Centralised,
}

impl Setting {
    /// The name in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Setting::Decentralised => "decentralised",
            Setting::Neighbours => "neighbours",
            Setting::Centralised => "centralised",
        }
    }
}

impl fmt::Display for Setting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Setting {
    type Err = String;

    fn from_str(s: &str) -> Result<Setting, String> {
        [
            Setting::Decentralised,
            Setting::Neighbours,
            Setting::Centralised,
        ]
        .into_iter()
        .find(|v| v.name() == s)
        .ok_or_else(|| format!("unknown setting {s:?}: decentralised, neighbours or centralised"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_read_back_and_order_by_what_is_shared() {
        for s in [
            Setting::Decentralised,
            Setting::Neighbours,
            Setting::Centralised,
        ] {
            assert_eq!(s.name().parse::<Setting>(), Ok(s));
        }
        assert!("talks".parse::<Setting>().is_err());
        assert!(Setting::Decentralised < Setting::Neighbours);
        assert!(Setting::Neighbours < Setting::Centralised);
    }
}
