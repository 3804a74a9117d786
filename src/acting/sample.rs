//! Lever: sample each action from the model's distribution (`--sample`) instead of
//! taking the most likely.

use super::value::positive;
use clap::{ArgAction, Args};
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
