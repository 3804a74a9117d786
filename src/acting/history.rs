//! Lever: what an agent's history keeps when its K steps are full (`--window`), and
//! which timesteps it carries (`--clock`, the capped clock among them).

use super::LeverOptions;
use super::value::text_serde;
use clap::Args;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HistoryOptions {
    /// What a full history of K steps keeps: `chunked` (nothing: histories restart
    /// every K steps, as training's chunks do; incremental), `half` (the last K/2),
    /// `sliding` (the last K-1: the whole context recomputed every step) or `last:N`
    /// (at most the last N steps; `last:1`: the present step alone) [paper: chunked].
    #[arg(long, required = false)]
    pub window: Window,
    /// The timesteps a history carries: `episode` (the episode's step, the paper's),
    /// `history` (the step within the agent's current history, so every history reads
    /// as an episode's start, as most of training's chunks are) or `cap:N` (the
    /// episode's step, held at N from step N on) [paper: episode].
    #[arg(long, required = false)]
    pub clock: Clock,
}

/// No rule of its own: the policy keeps and stamps its histories as these say.
impl LeverOptions for HistoryOptions {}

/// What an agent's history keeps when its K steps are full.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Window {
    /// The last K − 1 steps: every prediction sees K steps (the whole context is
    /// recomputed at each step from then on).
    Sliding,
    /// Nothing: a new history every K steps, as training cuts trajectories into chunks
    /// of K (each step costs its new tokens only).
    #[default]
    Chunked,
    /// The last K/2 steps: histories of K/2..K steps, recomputed every K/2 steps.
    Half,
    /// Histories of at most N steps (N < K): once N are held, the last N − 1 are kept,
    /// so every prediction sees the last N steps; `last:1` acts on the present step
    /// alone, as a policy with no memory does.
    Last(usize),
}

impl Window {
    /// The steps a history holds when it is full, in a context of `k`.
    pub fn capacity(self, k: usize) -> usize {
        match self {
            Window::Last(n) => n.clamp(1, k),
            _ => k,
        }
    }

    /// Steps kept when a history of `k` steps (its capacity) is full.
    pub fn keep(self, k: usize) -> usize {
        match self {
            Window::Sliding | Window::Last(_) => k - 1,
            Window::Chunked => 0,
            Window::Half => k / 2,
        }
    }
}

impl FromStr for Window {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "sliding" => Ok(Window::Sliding),
            "chunked" => Ok(Window::Chunked),
            "half" => Ok(Window::Half),
            _ => match s.strip_prefix("last:").map(str::parse::<usize>) {
                Some(Ok(n)) if n >= 1 => Ok(Window::Last(n)),
                _ => Err(format!(
                    "unknown window `{s}` (chunked, half, sliding, last:N with N >= 1)"
                )),
            },
        }
    }
}

impl fmt::Display for Window {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Window::Sliding => f.write_str("sliding"),
            Window::Chunked => f.write_str("chunked"),
            Window::Half => f.write_str("half"),
            Window::Last(n) => write!(f, "last:{n}"),
        }
    }
}

/// Which timestep each history step carries into the model's timestep embedding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Clock {
    /// The step of the episode (the paper's): beyond the expert episodes' lengths the
    /// embeddings are ones training rarely or never saw.
    #[default]
    Episode,
    /// The step within the agent's current history (0 where it starts): every new
    /// history reads as the start of an episode from the state the agent is in, as
    /// training's first chunks do.
    History,
    /// The step of the episode, held at N once it gets there: late steps read like the
    /// last step that the expert episodes of training reach.
    Capped(usize),
}

impl FromStr for Clock {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let unknown = || format!("unknown clock `{s}` (episode, history, cap:N)");
        match s {
            "episode" => Ok(Clock::Episode),
            "history" => Ok(Clock::History),
            _ => match s.strip_prefix("cap:").map(str::parse::<usize>) {
                Some(Ok(n)) => Ok(Clock::Capped(n)),
                _ => Err(unknown()),
            },
        }
    }
}

impl fmt::Display for Clock {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Clock::Episode => f.write_str("episode"),
            Clock::History => f.write_str("history"),
            Clock::Capped(n) => write!(f, "cap:{n}"),
        }
    }
}

text_serde!(Window, Clock);
