//! Evaluation: Decision Transformer agents acting in the simulator, each from its own
//! observation window and history.

mod policy;
mod rollout;

pub use policy::{DtPolicy, Target};
pub use rollout::{EpisodeReport, rollout};
