//! Evaluation: Decision Transformer agents acting in the simulator, each from its own
//! observation window and history; suites of instances; the run store; reports and
//! renders.

pub mod bench;
pub mod paired;
pub mod plot;
mod policy;
pub mod published;
pub mod render;
pub mod report;
mod rollout;
mod shortest;
pub mod steps;
pub mod suite;

pub use policy::{DtPolicy, Policy, Seen};
pub use rollout::{Wave, evaluate, play_wave, policy};
pub use shortest::ShortestPath;
pub use suite::Suite;
