//! Lever: an LLM (or LaCAM's oracle) takes over from the DT for a few steps: once in a
//! static episode (`--llm-after`), and from each goal change in a dynamic one.

use super::lever::{Lever, Scene, Stepped};
use super::value::{Price, text_serde};
use super::{Acting, LeverOptions, Setting};
use clap::Args;
use dtzoo_mapf::Instance;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

/// Who takes over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Llm {
    /// Nobody: the DT acts throughout.
    #[default]
    None,
    /// Any OpenAI-compatible server (key in OPENAI_API_KEY).
    Openai,
    /// LaCAM's plan of the current state.
    Oracle,
}

impl FromStr for Llm {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "none" => Ok(Llm::None),
            "openai" => Ok(Llm::Openai),
            "oracle" => Ok(Llm::Oracle),
            _ => Err(format!("--llm `{s}`: none, openai or oracle")),
        }
    }
}

impl fmt::Display for Llm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Llm::None => "none",
            Llm::Openai => "openai",
            Llm::Oracle => "oracle",
        })
    }
}

text_serde!(Llm);

#[derive(Debug, Clone, PartialEq, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TakeoverOptions {
    /// Who takes over from the DT for a few steps: none, openai (any OpenAI-compatible
    /// server; key in OPENAI_API_KEY), or oracle (LaCAM's plan of the current state)
    /// [paper: none].
    #[arg(long, required = false)]
    pub llm: Llm,
    /// The model the server runs [default: gpt-4o].
    #[arg(long, required = false)]
    pub llm_model: String,
    /// An OpenAI-compatible server (vLLM, llama.cpp, Ollama: http://127.0.0.1:8000/v1)
    /// [default: OpenAI's].
    #[arg(
        long,
        required = false,
        env = "OPENAI_BASE_URL",
        hide_env_values = true
    )]
    pub llm_base_url: String,
    /// Static episodes: the step at which the LLM takes over if any agent is off its
    /// goal [default: half the episode's budget].
    #[arg(long, required = false)]
    pub llm_after: Option<u32>,
    /// Steps the LLM acts for (from --llm-after, or from each goal change) [default: 5].
    #[arg(long, required = false)]
    pub llm_steps: u32,
    /// Requests in flight at once [default: 8].
    #[arg(long, required = false, value_parser = clap::value_parser!(u32).range(1..))]
    pub llm_concurrency: u32,
    /// Seconds before a request times out [default: 60].
    #[arg(long, required = false)]
    pub llm_timeout: f64,
    /// Retries of a request after 429, 5xx, a time-out or a connection error [default: 5].
    #[arg(long, required = false)]
    pub llm_retries: u32,
    /// The first back-off in seconds (doubled at each retry; Retry-After wins)
    /// [default: 0.5].
    #[arg(long, required = false)]
    pub llm_backoff: f64,
    /// Prompts estimated above this many tokens are not sent (the DT acts instead)
    /// [default: 120000].
    #[arg(long, required = false)]
    pub llm_max_prompt_tokens: usize,
    /// US dollars per million prompt and completion tokens [default: 2.5,10, GPT-4o's].
    #[arg(long, required = false, value_name = "IN,OUT")]
    pub llm_price: Price,
    /// The prompt templates and mined examples [default: prompts].
    #[arg(long, required = false)]
    pub prompts: PathBuf,
}

impl Default for TakeoverOptions {
    fn default() -> Self {
        TakeoverOptions {
            llm: Llm::None,
            llm_model: "gpt-4o".into(),
            llm_base_url: crate::llm::client::OPENAI.into(),
            llm_after: None,
            llm_steps: 5,
            llm_concurrency: 8,
            llm_timeout: 60.0,
            llm_retries: 5,
            llm_backoff: 0.5,
            llm_max_prompt_tokens: 120_000,
            llm_price: Price::GPT_4O,
            prompts: PathBuf::from("prompts"),
        }
    }
}

impl TakeoverOptions {
    /// When the steerer takes over.
    pub fn takeover(&self) -> crate::llm::Takeover {
        crate::llm::Takeover {
            after: self.llm_after,
            steps: self.llm_steps,
        }
    }
}

/// The rule: the steerer acts for `steps` steps once in a static episode (at `after`,
/// if an agent is off its goal) and from each goal change in a dynamic one.
pub struct TakingOver {
    steps: u32,
    /// The static episode's step of the take-over; none in a dynamic episode.
    at: Option<u32>,
    left: u32,
}

impl LeverOptions for TakeoverOptions {
    fn check(&self) -> Result<(), String> {
        let seconds = |v: f64| v.is_finite() && v >= 0.0;
        if !seconds(self.llm_timeout) || self.llm_timeout < 0.1 || !seconds(self.llm_backoff) {
            return Err("--llm-timeout (at least 0.1) and --llm-backoff are seconds".into());
        }
        Ok(())
    }

    /// The LLM (or the oracle) sees every agent and moves them all.
    fn setting(&self) -> Setting {
        match self.llm {
            Llm::None => Setting::Decentralised,
            _ => Setting::Centralised,
        }
    }

    fn canonical(&self) -> Self {
        match self.llm {
            Llm::None => Self::default(),
            // The oracle calls no server.
            Llm::Oracle => TakeoverOptions {
                llm: Llm::Oracle,
                llm_after: self.llm_after,
                llm_steps: self.llm_steps,
                ..Self::default()
            },
            Llm::Openai => self.clone(),
        }
    }

    fn lever(&self, _: &Acting, instance: &Instance) -> Option<Box<dyn Lever>> {

        if self.llm == Llm::None {
            return None;
        }
        let at = instance
            .goal_changes()
            .is_empty()
            .then(|| self.takeover().static_step(instance.max_steps()));
        Some(Box::new(TakingOver {
            steps: self.llm_steps,
            at,
            left: 0,
        }))
    }
}

impl Lever for TakingOver {
    fn steer(&mut self, scene: &Scene<'_>) -> bool {
        if self.at == Some(scene.step) {
            self.at = None;
            if scene.positions.iter().zip(scene.goals).any(|(p, g)| p != g) {
                self.left = self.steps;
            }
        }
        if self.left == 0 {
            return false;
        }
        self.left -= 1;
        true
    }

    fn stepped(&mut self, ctx: &mut Stepped<'_>) {
        if ctx.new_goal.iter().any(|&n| n) {
            self.left = self.steps;
        }
    }
}
