//! Lever: an agent off its goal that has not come closer to it for N steps samples its
//! actions until it does (`--unstick-after`); `--unstick-temperature` is also the
//! temperature of every move sampled to step aside (yielding, backing off).

use super::value::{After, positive};
use clap::Args;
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
