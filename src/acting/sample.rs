//! Lever: sample each action from the model's distribution (`--sample`) instead of
//! taking the most likely.

use super::lever::{Lever, Turn};
use super::value::positive;
use super::{Acting, LeverOptions};
use clap::{ArgAction, Args};
use dtzoo_mapf::Instance;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SampleOptions {
    /// Sample actions from the model's distribution (seeded by --seed) instead of
    /// taking the most likely [paper: false].
    #[arg(long, required = false, action = ArgAction::Set, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL")]
    pub sample: bool,
    /// Softmax temperature for --sample [paper: 1].
    #[arg(long, required = false, value_parser = positive)]
    pub temperature: f32,
}

impl Default for SampleOptions {
    fn default() -> Self {
        SampleOptions {
            sample: false,
            temperature: 1.0,
        }
    }
}

impl SampleOptions {
    /// The temperature actions are sampled at, if they are.
    pub fn temperature(&self) -> Option<f32> {
        self.sample.then_some(self.temperature)
    }
}

/// The rule: every agent samples at the temperature.
pub struct Sampling(f32);

impl LeverOptions for SampleOptions {
    fn draws(&self) -> bool {
        self.sample
    }

    fn canonical(&self) -> Self {
        if self.sample { *self } else { Self::default() }
    }

    fn lever(&self, _: &Acting, _: &Instance) -> Option<Box<dyn Lever>> {

        self.sample
            .then(|| Box::new(Sampling(self.temperature)) as Box<dyn Lever>)
    }
}

impl Lever for Sampling {
    fn shape(&self, turn: &mut Turn<'_>) {
        turn.pick.temperature = Some(self.0);
    }
}
