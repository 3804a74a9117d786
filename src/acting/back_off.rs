//! Lever: an agent whose most likely move keeps leading into another agent backs off
//! (`--back-off-after`).

use super::lever::{Lever, Streak, Turn};
use super::pick::aside;
use super::value::After;
use super::{Acting, LeverOptions};
use clap::Args;
use dtzoo_mapf::Action;
use dtzoo_mapf::Instance;
use rand::Rng;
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

/// The rule: an agent whose most likely move has led into another agent for
/// `back_off_after` steps in a row backs off with probability ½ (a move sampled at
/// `aside`): a head-on in a corridor ends when one of the two gives way.
pub struct BackingOff {
    blocked: Streak,
    aside: f32,
}

impl LeverOptions for BackOffOptions {
    fn draws(&self) -> bool {
        self.back_off_after.is_on()
    }

    fn steps_aside(&self) -> bool {
        self.back_off_after.is_on()
    }

    fn lever(&self, acting: &Acting, instance: &Instance) -> Option<Box<dyn Lever>> {
        let after = self.back_off_after.get()?;
        Some(Box::new(BackingOff {
            blocked: Streak::new(after, instance.agents()),
            aside: acting.unstick.unstick_temperature,
        }))
    }
}

impl Lever for BackingOff {
    fn observe(&mut self, turn: &Turn<'_>) {
        let blocked = turn.pick.is_blocked(turn.logits, &turn.view);
        self.blocked.track(turn.agent, blocked);
    }

    fn decide(&mut self, turn: &mut Turn<'_>) -> Option<Action> {
        // The coin is drawn only once the streak is long enough.
        if !self.blocked.reached(turn.agent) || !turn.rng.random::<bool>() {
            return None;
        }
        self.blocked.reset(turn.agent);
        Some(aside(turn.logits, &turn.view, self.aside, turn.rng))
    }
}
