//! Lever: an agent resting on its goal beside an agent that is off its own steps aside
//! (`--yield-after`).

use super::value::After;
use clap::Args;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct YieldOptions {
    /// An agent that has rested on its goal for N steps with an agent beside it that
    /// stands on no goal it sees steps aside once (a move sampled at
    /// --unstick-temperature into a free cell, seeded by --seed); `off` [paper: off].
    #[arg(long, value_name = "N", required = false)]
    pub yield_after: After,
}
