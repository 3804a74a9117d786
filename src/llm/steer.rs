//! Who takes over from the DT for a few steps, and when: an LLM through the client and
//! its cache, or an expert's plan of the current state (the oracle, an upper bound
//! that needs no network).

use super::cache::ResponseCache;
use super::client::{ChatClient, LlmError};
use super::parse::parse_answer;
use super::prompt::{Prompts, State};
use crate::runs::Tally;
use dtzoo_mapf::expert::{Budget, Expert};
use dtzoo_mapf::{Action, Grid, Instance, Pos};

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use thiserror::Error;

/// When the LLM acts (the contract: book/src/architecture.md): in episodes without goal changes, for `steps` steps
/// from step `after` if any agent is off its goal then (`after` = None: half the
/// episode's budget); in episodes with goal changes, for `steps` steps from each change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Takeover {
    pub after: Option<u32>,
    pub steps: u32,
}

impl Takeover {
    /// The step of a static episode at which the LLM may take over.
    pub fn static_step(&self, max_steps: u32) -> u32 {
        self.after
            .unwrap_or(max_steps / 2)
            .min(max_steps.saturating_sub(1))
    }
}

/// One episode's state to act in.
#[derive(Debug, Clone, Copy)]
pub struct Query<'a> {
    pub grid: &'a Grid,
    pub positions: &'a [Pos],
    pub goals: &'a [Pos],
    pub step: u32,
}

/// What came back for one query: an action per agent (`None`: keep the DT's).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Answer {
    pub actions: Vec<Option<Action>>,
    pub tally: Tally,
}

#[derive(Debug, Clone, Error, PartialEq)]
pub enum SteerError {
    /// Nothing later can succeed (a refused key, an unreachable server): stop the run.
    #[error("{0}")]
    Fatal(String),
}

pub trait Steer: Sync {
    /// An answer per query, in order.
    fn steer(&self, queries: &[Query<'_>]) -> Result<Vec<Answer>, SteerError>;
}

/// An expert's plan from a state (positions, goals on `grid`): the next cell of every
/// agent, and the plan's sum of costs. What the oracle answers and what mining explains.
pub fn plan_next(
    expert: &dyn Expert,
    grid: &Grid,
    positions: &[Pos],
    goals: &[Pos],
    budget_s: f64,
) -> Result<(Vec<Pos>, u64), String> {
    let inst = Instance::new(
        "state",
        grid.clone(),
        positions.to_vec(),
        goals.to_vec(),
        (grid.cells() as u32 * 4).max(256),
    )
    .map_err(|e| e.to_string())?;
    let plan = expert
        .solve(&inst, &Budget::seconds(budget_s))
        .map_err(|e| format!("{} found no plan: {e}", expert.name()))?;
    let next = (0..positions.len())
        .map(|i| plan.at(i, 1).unwrap_or(positions[i]))
        .collect();
    Ok((next, plan.soc))
}

/// Plans of LaCAM (or any expert) from the current state; the first step of each plan.
pub struct OracleSteer {
    expert: Arc<dyn Expert>,
    budget_s: f64,
}

impl OracleSteer {
    pub fn new(expert: Arc<dyn Expert>, budget_s: f64) -> OracleSteer {
        OracleSteer { expert, budget_s }
    }

    fn one(&self, q: &Query<'_>) -> Answer {
        let n = q.positions.len();
        let actions: Vec<Option<Action>> = match plan_next(
            self.expert.as_ref(),
            q.grid,
            q.positions,
            q.goals,
            self.budget_s,
        ) {
            Ok((next, _)) => q
                .positions
                .iter()
                .zip(next)
                .map(|(p, n)| p.action_to(n))
                .collect(),
            Err(_) => vec![None; n],
        };
        let fallbacks = actions.iter().filter(|a| a.is_none()).count() as u64;
        Answer {
            actions,
            tally: Tally {
                llm_calls: 1,
                llm_fallbacks: fallbacks,
                llm_errors: u64::from(fallbacks == n as u64),
                ..Tally::default()
            },
        }
    }
}

impl Steer for OracleSteer {
    fn steer(&self, queries: &[Query<'_>]) -> Result<Vec<Answer>, SteerError> {
        Ok(queries.iter().map(|q| self.one(q)).collect())
    }
}

/// An OpenAI-compatible model, its prompts, and the response cache.
pub struct LlmSteer {
    runtime: tokio::runtime::Runtime,
    client: ChatClient,
    prompts: Prompts,
    cache: ResponseCache,
    warned: AtomicBool,
}

impl LlmSteer {
    pub fn new(
        client: ChatClient,
        prompts: Prompts,
        cache: ResponseCache,
    ) -> std::io::Result<LlmSteer> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        Ok(LlmSteer {
            runtime,
            client,
            prompts,
            cache,
            warned: AtomicBool::new(false),
        })
    }

    fn warn_once(&self, e: &LlmError) {
        if !self.warned.swap(true, Ordering::Relaxed) {
            eprintln!(
                "warning: {e}; the DT's actions stand for that query (counted in llm_errors; further warnings silenced)"
            );
        }
    }
}

impl Steer for LlmSteer {
    fn steer(&self, queries: &[Query<'_>]) -> Result<Vec<Answer>, SteerError> {
        let mut answers = vec![Answer::default(); queries.len()];
        let mut misses = Vec::new();
        for (i, q) in queries.iter().enumerate() {
            let n = q.positions.len();
            let state = State {
                grid: q.grid,
                positions: q.positions,
                goals: q.goals,
                step: q.step,
            };
            let messages = self
                .prompts
                .messages(&state)
                .map_err(|e| SteerError::Fatal(e.to_string()))?;
            let body = self.client.body(&messages);
            let request = body.to_string();
            answers[i].tally.llm_calls = 1;
            match self.cache.get(&request) {
                Some(reply) => {
                    let parsed = parse_answer(&reply.text, n);
                    answers[i].actions = parsed.actions;
                    answers[i].tally.llm_cached = 1;
                    answers[i].tally.llm_fallbacks = parsed.problems as u64;
                    answers[i].tally.llm_prompt_tokens = reply.prompt_tokens;
                    answers[i].tally.llm_completion_tokens = reply.completion_tokens;
                }
                None => misses.push((i, n, body, request)),
            }
        }
        if misses.is_empty() {
            return Ok(answers);
        }
        let client = &self.client;
        let replies = self.runtime.block_on(async {
            let mut set = tokio::task::JoinSet::new();
            for (slot, (i, _, body, _)) in misses.iter().enumerate() {
                let (client, body, i) = (client.clone(), body.clone(), *i);
                set.spawn(async move { (slot, i, client.complete(&body).await) });
            }
            let mut out = Vec::new();
            while let Some(r) = set.join_next().await {
                if let Ok(r) = r {
                    out.push(r);
                }
            }
            out
        });
        for (slot, i, reply) in replies {
            let (_, n, _, request) = &misses[slot];
            match reply {
                Ok(reply) => {
                    let _ = self.cache.put(&client.config().model, request, &reply);
                    let parsed = parse_answer(&reply.text, *n);
                    answers[i].actions = parsed.actions;
                    answers[i].tally.llm_fallbacks = parsed.problems as u64;
                    answers[i].tally.llm_prompt_tokens = reply.prompt_tokens;
                    answers[i].tally.llm_completion_tokens = reply.completion_tokens;
                }
                Err(e) if e.is_fatal() => return Err(SteerError::Fatal(e.to_string())),
                Err(e) => {
                    self.warn_once(&e);
                    answers[i].actions = vec![None; *n];
                    answers[i].tally.llm_fallbacks = *n as u64;
                    answers[i].tally.llm_errors = 1;
                }
            }
        }
        Ok(answers)
    }
}
