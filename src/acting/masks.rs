//! Lever: never a move into an obstacle the agent sees (`--mask-walls`; the paper's
//! agents may walk into walls, and the simulator cancels the move).

use clap::{ArgAction, Args};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MaskOptions {
    /// Never choose a move into an obstacle the agent sees (`--mask-walls false` turns
    /// a preset's off) [paper: false].
    #[arg(long, required = false, action = ArgAction::Set, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL")]
    pub mask_walls: bool,
}
