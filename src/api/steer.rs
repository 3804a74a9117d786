//! Who takes over from the DT: the steerer a run's take-over options name.

use super::{ApiError, Workspace};
use crate::acting::{Llm, TakeoverOptions};
use crate::llm::cache::ResponseCache;
use crate::llm::prompt::Prompts;
use crate::llm::{ApiKey, ChatClient, ClientConfig, LlmSteer, OracleSteer, Steer};
use std::time::Duration;

/// The expert the oracle asks for the current state's plan, and its seconds a plan.
pub const ORACLE_EXPERT: &str = "lacam-first";
pub const ORACLE_SECONDS: f64 = 1.0;
/// The LLM answers greedily, so that a cached answer is the answer.
pub const LLM_TEMPERATURE: f32 = 0.0;

/// The steerer `takeover` names (none for `none`); an OpenAI-compatible client reads its
/// key from `OPENAI_API_KEY` and caches answers in the workspace.
pub fn steerer(
    takeover: &TakeoverOptions,
    workspace: &Workspace,
) -> Result<Option<Box<dyn Steer>>, ApiError> {
    match takeover.llm {
        Llm::None => Ok(None),
        Llm::Oracle => {
            let expert = crate::experts::Registry::load(&workspace.plugins)
                .map_err(ApiError::request)?
                .get(ORACLE_EXPERT)
                .map_err(ApiError::request)?;
            Ok(Some(Box::new(OracleSteer::new(expert, ORACLE_SECONDS))))
        }
        Llm::Openai => {
            let t = takeover;
            let config = ClientConfig {
                base_url: t.llm_base_url.clone(),
                model: t.llm_model.clone(),
                key: std::env::var("OPENAI_API_KEY")
                    .ok()
                    .filter(|k| !k.is_empty())
                    .map(ApiKey::new),
                timeout: Duration::from_secs_f64(t.llm_timeout),
                retries: t.llm_retries,
                backoff: Duration::from_secs_f64(t.llm_backoff),
                concurrency: t.llm_concurrency as usize,
                temperature: LLM_TEMPERATURE,
                max_prompt_tokens: t.llm_max_prompt_tokens,
            };
            let client = ChatClient::new(config).map_err(ApiError::request)?;
            let prompts = Prompts::load(&t.prompts).map_err(ApiError::request)?;
            let cache = ResponseCache::open(&workspace.llm_cache()).map_err(ApiError::request)?;
            let steer = LlmSteer::new(client, prompts, cache).map_err(ApiError::work)?;
            Ok(Some(Box::new(steer)))
        }
    }
}
