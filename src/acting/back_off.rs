//! Lever: an agent whose most likely move keeps leading into another agent backs off
//! (`--back-off-after`).

use super::lever::{Lever, Turn};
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

/// The rule: per agent, the steps in a row its most likely move has led into another
/// agent; after `after` of them it backs off with probability ½ (a move sampled at
/// `aside`): a head-on in a corridor ends when one of the two gives way.
pub struct BackingOff {
    after: u32,
    aside: f32,
    blocked: Vec<u32>,
}

impl LeverOptions for BackOffOptions {
    fn draws(&self) -> bool {
        self.back_off_after.is_on()
    }

    fn steps_aside(&self) -> bool {
        self.back_off_after.is_on()
    }

    fn lever(&self, acting: &Acting, instance: &Instance) -> Option<Box<dyn Lever>> {
        let (agents, aside) = (instance.agents(), acting.unstick.unstick_temperature);

        let after = self.back_off_after.get()?;
        Some(Box::new(BackingOff {
            after,
            aside,
            blocked: vec![0; agents],
        }))
    }
}

impl Lever for BackingOff {
    fn observe(&mut self, turn: &Turn<'_>) {
        let b = &mut self.blocked[turn.agent];
        *b = if turn.pick.is_blocked(turn.logits, &turn.view) {
            *b + 1
        } else {
            0
        };
    }

    fn decide(&mut self, turn: &mut Turn<'_>) -> Option<Action> {
        let b = &mut self.blocked[turn.agent];
        if *b < self.after || !turn.rng.random::<bool>() {
            return None;
        }
        *b = 0;
        Some(aside(turn.logits, &turn.view, self.aside, turn.rng))
    }
}
