//! The run store (`DATA/runs.db`): every evaluation run and each of its episodes, to
//! report, compare, replay, render, relabel and mine. It knows the simulator and
//! dtzoo-mapf only: what played the episodes (the rollout, the model, an LLM) is not
//! its business.

mod copy;
mod episode;
mod group;
mod store;

pub use copy::RunRows;
pub use episode::{AgentOutcome, Episode, Tally};
pub use group::{GroupError, Joined, RunGroup};
pub use store::{
    EpisodeRow, NewRun, RUNS_SCHEMA_VERSION, ReplayState, RunInfo, RunStatus, RunStore, RunsError,
    replay_states,
};
