//! Evaluation: Decision Transformer agents acting in the simulator, each from its own
//! observation window and history; suites of instances; the run store; reports and
//! renders.

pub mod plot;
mod policy;
pub mod render;
pub mod report;
mod rollout;
pub mod runs;
pub mod steps;
pub mod suite;

pub use policy::{DtPolicy, Seen};
pub use rollout::{AgentOutcome, Episode, evaluate, play_wave};
pub use runs::{ReplayState, RunInfo, RunStore, RunsError, replay_states};
pub use suite::Suite;
