//! Lever: an agent resting on its goal beside an agent that is off its own steps aside
//! (`--yield-after`).

use super::lever::{Lever, Streak, Turn};
use super::pick::{aside, is_crowded};
use super::value::After;
use super::{Acting, LeverOptions};
use clap::Args;
use dtzoo_mapf::Action;
use dtzoo_mapf::Instance;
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

/// The rule: an agent crowded on its goal for `yield_after` steps in a row steps aside
/// (a move sampled at `aside`).
pub struct Yielding {
    crowded: Streak,
    aside: f32,
}

impl LeverOptions for YieldOptions {
    fn draws(&self) -> bool {
        self.yield_after.is_on()
    }

    fn steps_aside(&self) -> bool {
        self.yield_after.is_on()
    }

    fn lever(&self, acting: &Acting, instance: &Instance) -> Option<Box<dyn Lever>> {
        let after = self.yield_after.get()?;
        Some(Box::new(Yielding {
            crowded: Streak::new(after, instance.agents()),
            aside: acting.unstick.unstick_temperature,
        }))
    }
}

impl Lever for Yielding {
    fn observe(&mut self, turn: &Turn<'_>) {
        self.crowded.track(turn.agent, is_crowded(&turn.view));
    }

    fn decide(&mut self, turn: &mut Turn<'_>) -> Option<Action> {
        if !self.crowded.reached(turn.agent) {
            return None;
        }
        self.crowded.reset(turn.agent);
        Some(aside(turn.logits, &turn.view, self.aside, turn.rng))
    }
}
