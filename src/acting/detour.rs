//! Lever: an agent that has stalled reads its way round the agents it sees
//! (`--detour-after`, with `--detour-penalty`, `--detour-narrow` and `--detour-memory`).

use super::value::After;
use clap::Args;
use serde::{Deserialize, Serialize};

/// The moves more that an agent in the way costs a detouring agent, by default.
pub const DEFAULT_PENALTY: u32 = crate::env::DEFAULT_DETOUR_PENALTY;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetourOptions {
    /// An agent off its goal that has not come closer to it for N steps reads its
    /// heuristic planes (and --target replan its return-to-go) from its cheapest way to
    /// its goal when each agent it sees costs --detour-penalty moves more; `off`
    /// [paper: off].
    #[arg(long, value_name = "N", required = false)]
    pub detour_after: After,
    /// The moves more that an agent in the way costs a detouring agent [default: 8].
    #[arg(long, value_name = "P", required = false)]
    pub detour_penalty: u32,
    /// With --detour-after: an agent seen on a cell with at most two free neighbours (a
    /// corridor, a dead end: it cannot step aside) costs M times --detour-penalty; `off`
    /// [paper: off].
    #[arg(long, value_name = "M", required = false)]
    pub detour_narrow: After,
    /// With --detour-after: a detouring agent remembers the cells where it saw an agent
    /// stand still for K steps, and goes round them out of sight too, until it sees
    /// such a cell empty or comes closer to its goal; `off` [paper: off].
    #[arg(long, value_name = "K", required = false)]
    pub detour_memory: After,
}

impl Default for DetourOptions {
    fn default() -> Self {
        DetourOptions {
            detour_after: After::OFF,
            detour_penalty: DEFAULT_PENALTY,
            detour_narrow: After::OFF,
            detour_memory: After::OFF,
        }
    }
}

impl DetourOptions {
    pub fn check(&self) -> Result<(), String> {
        if !self.detour_after.is_on() && (self.detour_narrow.is_on() || self.detour_memory.is_on())
        {
            return Err("--detour-narrow and --detour-memory refine --detour-after".into());
        }
        Ok(())
    }
}
