//! Evaluation: Decision Transformer agents acting in the simulator, each from its own
//! observation window and history; suites of instances; the run store; reports and
//! renders.

pub mod plot;
mod policy;
pub mod render;
pub mod report;
mod rollout;
pub mod runs;
pub mod shield;
pub mod steps;
pub mod suite;

pub use policy::{
    Choice, Clock, DetourRule, DtPolicy, Target, Window, shortest_path_return, shortest_path_target,
};
pub use rollout::{AgentOutcome, Episode, Rules, evaluate, play_wave};
pub use runs::{ReplayState, RunInfo, RunStore, RunsError, replay_states};
pub use shield::{Ranked, Shield};
pub use suite::Suite;
