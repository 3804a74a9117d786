//! What a played episode is, as the run store keeps it: its metrics, each agent's
//! outcome, every joint action, and the LLM's part.

use crate::env::EpisodeMetrics;
use serde::Serialize;

/// One agent at the end of an episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AgentOutcome {
    /// On its goal at the end.
    pub solved: bool,
    /// The step (counting the first as 1) from which it stayed on its goal, or the
    /// episode's length.
    pub solve_time: u64,
    /// Shortest-path distance from its start to its (first) goal.
    pub start_distance: Option<u32>,
    /// Shortest-path distance from where it ended to its (last) goal.
    pub final_distance: Option<u32>,
    /// Its moves cancelled by other agents.
    pub collisions: u32,
}

/// One played episode: its metrics, each agent's outcome and every joint action.
#[derive(Debug, Clone, Serialize)]
pub struct Episode {
    /// The instance's index in the suite.
    pub index: usize,
    pub instance: String,
    pub agents: usize,
    #[serde(flatten)]
    pub metrics: EpisodeMetrics,
    #[serde(skip)]
    pub outcomes: Vec<AgentOutcome>,
    /// `actions[t * agents + i]`: agent i's action index at step t.
    #[serde(skip)]
    pub actions: Vec<u8>,
    /// The LLM's part (zero without one).
    #[serde(skip)]
    pub llm: Tally,
    /// Steps at which the LLM (or the oracle) chose the actions.
    #[serde(skip)]
    pub steered: Vec<u32>,
}

/// Counts of a run's (or an episode's) LLM use.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Tally {
    /// Queries asked (one per steered step of an episode).
    pub llm_calls: u64,
    /// Of those, answered from the cache (nothing sent).
    pub llm_cached: u64,
    /// Agent actions that fell back to the DT's (unknown agent, illegal action, no
    /// answer, an error).
    pub llm_fallbacks: u64,
    /// Queries that failed (after retries) and fell back entirely.
    pub llm_errors: u64,
    pub llm_prompt_tokens: u64,
    pub llm_completion_tokens: u64,
}

impl Tally {
    pub fn add(&mut self, o: &Tally) {
        self.llm_calls += o.llm_calls;
        self.llm_cached += o.llm_cached;
        self.llm_fallbacks += o.llm_fallbacks;
        self.llm_errors += o.llm_errors;
        self.llm_prompt_tokens += o.llm_prompt_tokens;
        self.llm_completion_tokens += o.llm_completion_tokens;
    }

    pub fn tokens(&self) -> u64 {
        self.llm_prompt_tokens + self.llm_completion_tokens
    }
}
