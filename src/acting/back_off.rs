//! Lever: an agent whose most likely move keeps leading into another agent backs off
//! (`--back-off-after`).

use super::value::After;
use clap::Args;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BackOffOptions {
    /// An agent off its goal whose most likely move has led into a cell where it sees
    /// an agent for N steps in a row backs off with probability 1/2 a step (a move
    /// sampled at --unstick-temperature into a free cell, seeded by --seed); `off`
    /// [paper: off].
    #[arg(long, value_name = "N", required = false)]
    pub back_off_after: After,
}
