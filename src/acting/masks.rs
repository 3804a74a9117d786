//! Lever: never a move into an obstacle the agent sees (`--mask-walls`; the paper's
//! agents may walk into walls, and the simulator cancels the move).

use super::lever::{Lever, Turn};
use super::{Acting, LeverOptions};
use clap::{ArgAction, Args};
use dtzoo_mapf::Instance;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MaskOptions {
    /// Never choose a move into an obstacle the agent sees (`--mask-walls false` turns
    /// a preset's off) [paper: false].
    #[arg(long, required = false, action = ArgAction::Set, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL")]
    pub mask_walls: bool,
}

/// The rule: every pick leaves out the moves into walls the agent sees.
pub struct MaskWalls;

impl LeverOptions for MaskOptions {
    fn lever(&self, _: &Acting, _: &Instance) -> Option<Box<dyn Lever>> {

        self.mask_walls
            .then(|| Box::new(MaskWalls) as Box<dyn Lever>)
    }
}

impl Lever for MaskWalls {
    fn shape(&self, turn: &mut Turn<'_>) {
        turn.pick.mask_walls = true;
    }
}
