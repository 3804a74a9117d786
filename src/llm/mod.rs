//! The LLM fallback (the contract: book/src/architecture.md): when the DT's agents fail (static mode) or goals change
//! (dynamic mode), an LLM (GPT-4o or any OpenAI-compatible server) or an expert oracle
//! chooses the joint actions for a few steps. Prompts are templates in `prompts/`
//! with in-context examples mined from the DT's own failures (`dtzoo mine`).

pub mod cache;
pub mod client;
pub mod parse;
pub mod prompt;
mod retry;
pub mod steer;

pub use client::{ApiKey, ChatClient, ClientConfig, LlmError};
pub use steer::{Answer, LlmSteer, OracleSteer, Query, Steer, SteerError, Takeover};
