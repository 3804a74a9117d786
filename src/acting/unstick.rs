//! Lever: an agent off its goal that has not come closer to it for N steps samples its
//! actions until it does (`--unstick-after`); `--unstick-temperature` is also the
//! temperature of every move sampled to step aside (yielding, backing off).

use super::lever::{Lever, Turn};
use super::value::{After, positive};
use super::{Acting, LeverOptions};
use clap::Args;
use dtzoo_mapf::Instance;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UnstickOptions {
    /// An agent off its goal that has not come closer to it for N steps samples its
    /// actions (at --unstick-temperature, seeded by --seed) until it does; `off`
    /// [paper: off].
    #[arg(long, value_name = "N", required = false)]
    pub unstick_after: After,
    /// Softmax temperature of --unstick-after, --yield-after and --back-off-after
    /// [paper: 1].
    #[arg(long, required = false, value_parser = positive)]
    pub unstick_temperature: f32,
}

impl Default for UnstickOptions {
    fn default() -> Self {
        UnstickOptions {
            unstick_after: After::OFF,
            unstick_temperature: 1.0,
        }
    }
}

/// The rule: an agent stalled for `after` steps samples at `temperature`.
pub struct Unstick {
    after: u32,
    temperature: f32,
}

impl LeverOptions for UnstickOptions {
    fn draws(&self) -> bool {
        self.unstick_after.is_on()
    }

    fn steps_aside(&self) -> bool {
        self.unstick_after.is_on()
    }

    fn lever(&self, _: &Acting, _: &Instance) -> Option<Box<dyn Lever>> {

        let after = self.unstick_after.get()?;
        Some(Box::new(Unstick {
            after,
            temperature: self.unstick_temperature,
        }))
    }
}

impl Lever for Unstick {
    fn shape(&self, turn: &mut Turn<'_>) {
        if turn.stalled >= self.after {
            turn.pick.temperature = Some(self.temperature);
        }
    }
}
