//! An async client for OpenAI chat completions (`POST {base_url}/chat/completions`):
//! time-outs, retries with jittered exponential back-off on 429 and 5xx (honouring
//! Retry-After), a concurrency limit, token counts, JSON mode where the server has it.

use super::cache::Cached;
use super::prompt::Messages;
use super::retry;
use rand::{Rng, SeedableRng};
use serde_json::{Value, json};
use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, SystemTime};
use thiserror::Error;
use tokio::sync::Semaphore;

pub const OPENAI: &str = "https://api.openai.com/v1";

/// An API key: sent in the Authorization header and nowhere else; it prints as
/// `[redacted]`, so no log, report or error can carry it.
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKey(String);

impl ApiKey {
    pub fn new(key: String) -> ApiKey {
        ApiKey(key)
    }

    fn expose(&self) -> &str {
        &self.0
    }
}

impl fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("[redacted]")
    }
}

#[derive(Debug, Clone)]
pub struct ClientConfig {
    pub base_url: String,
    pub model: String,
    pub key: Option<ApiKey>,
    pub timeout: Duration,
    /// Retries after the first attempt (429, 5xx, time-outs, connection errors).
    pub retries: u32,
    /// The first back-off; doubled at each retry (capped at 30 s), jittered.
    pub backoff: Duration,
    pub concurrency: usize,
    pub temperature: f32,
    /// Prompts estimated above this many tokens (4 characters a token) are not sent.
    pub max_prompt_tokens: usize,
}

impl Default for ClientConfig {
    fn default() -> Self {
        ClientConfig {
            base_url: OPENAI.into(),
            model: "gpt-4o".into(),
            key: None,
            timeout: Duration::from_secs(60),
            retries: 5,
            backoff: Duration::from_millis(500),
            concurrency: 8,
            temperature: 0.0,
            max_prompt_tokens: 120_000,
        }
    }
}

#[derive(Debug, Clone, Error, PartialEq)]
pub enum LlmError {
    #[error(
        "no API key: set OPENAI_API_KEY (or give --llm-base-url for a local OpenAI-compatible server)"
    )]
    NoKey,
    #[error("{url}: the server refused the key ({status}): {body}")]
    Unauthorized {
        url: String,
        status: u16,
        body: String,
    },
    #[error("{url}: unreachable after {attempts} attempts: {last}")]
    Unreachable {
        url: String,
        attempts: u32,
        last: String,
    },
    #[error("the prompt is about {estimated} tokens, over the limit of {limit}")]
    ContextTooLong { estimated: usize, limit: usize },
    #[error("{url}: HTTP {status} after {attempts} attempts: {body}")]
    Http {
        url: String,
        status: u16,
        attempts: u32,
        body: String,
    },
    #[error("{url}: an answer without a message: {body}")]
    BadReply { url: String, body: String },
}

impl LlmError {
    /// Errors after which no later request can succeed: the run stops.
    pub fn is_fatal(&self) -> bool {
        matches!(
            self,
            LlmError::NoKey | LlmError::Unauthorized { .. } | LlmError::Unreachable { .. }
        )
    }
}

#[derive(Clone)]
pub struct ChatClient {
    http: reqwest::Client,
    config: ClientConfig,
    limit: Arc<Semaphore>,
    /// Whether requests ask for `response_format: json_object`: until a server
    /// refuses the field once.
    json_mode: Arc<AtomicBool>,
}

impl ChatClient {
    /// Refuses the official API without a key (a local server needs none).
    pub fn new(config: ClientConfig) -> Result<ChatClient, LlmError> {
        if config.key.is_none() && config.base_url.starts_with(OPENAI) {
            return Err(LlmError::NoKey);
        }
        let http = reqwest::Client::builder()
            .timeout(config.timeout)
            .build()
            .map_err(|e| LlmError::Unreachable {
                url: config.base_url.clone(),
                attempts: 0,
                last: e.to_string(),
            })?;
        Ok(ChatClient {
            http,
            limit: Arc::new(Semaphore::new(config.concurrency.max(1))),
            json_mode: Arc::new(AtomicBool::new(true)),
            config,
        })
    }

    pub fn config(&self) -> &ClientConfig {
        &self.config
    }

    /// Whether requests still ask for JSON mode.
    pub fn json_mode(&self) -> bool {
        self.json_mode.load(Ordering::Relaxed)
    }

    /// The request body for `messages` (what the cache keys on: the JSON mode is added
    /// when sending, so a reply cached with or without it serves both).
    pub fn body(&self, messages: &Messages) -> Value {
        json!({
            "model": self.config.model,
            "temperature": self.config.temperature,
            "messages": messages.iter().map(|(role, content)| json!({"role": role, "content": content})).collect::<Vec<_>>(),
        })
    }

    /// Sends `body` (from [`ChatClient::body`]), retrying what is worth retrying.
    pub async fn complete(&self, body: &Value) -> Result<Cached, LlmError> {
        let estimated = self.prompt_tokens(body)?;
        let _permit = self
            .limit
            .acquire()
            .await
            .map_err(|e| LlmError::Unreachable {
                url: self.config.base_url.clone(),
                attempts: 0,
                last: e.to_string(),
            })?;
        let url = format!(
            "{}/chat/completions",
            self.config.base_url.trim_end_matches('/')
        );
        let attempts = self.config.retries + 1;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(clock_seed());
        let (mut last_status, mut last) = (None, String::new());
        let mut attempt = 0;
        while attempt < attempts {
            attempt += 1;
            let after = match self.attempt(&url, body, estimated, attempt).await {
                Attempt::Done(result) => return result,
                Attempt::WithoutJsonMode => {
                    // Not the request's fault: the same again without the field, and no
                    // later request asks for it.
                    self.json_mode.store(false, Ordering::Relaxed);
                    attempt -= 1;
                    continue;
                }
                Attempt::Retry {
                    status,
                    body,
                    after,
                } => {
                    (last_status, last) = (status, body);
                    after
                }
            };
            if attempt < attempts {
                let wait = after
                    .unwrap_or_else(|| retry::backoff(self.config.backoff, attempt, rng.random()));
                tokio::time::sleep(wait).await;
            }
        }
        Err(match last_status {
            Some(status) => LlmError::Http {
                url,
                status,
                attempts,
                body: last,
            },
            None => LlmError::Unreachable {
                url,
                attempts,
                last,
            },
        })
    }

    /// The prompt's size in tokens (four characters a token), refused over the limit.
    fn prompt_tokens(&self, body: &Value) -> Result<usize, LlmError> {
        let messages = body["messages"].as_array().map_or(&[][..], Vec::as_slice);
        let text_len: usize = messages
            .iter()
            .map(|x| x["content"].as_str().map_or(0, str::len))
            .sum();
        let estimated = text_len / 4;
        if estimated > self.config.max_prompt_tokens {
            return Err(LlmError::ContextTooLong {
                estimated,
                limit: self.config.max_prompt_tokens,
            });
        }
        Ok(estimated)
    }

    /// One request and what its answer means.
    async fn attempt(&self, url: &str, body: &Value, estimated: usize, attempt: u32) -> Attempt {
        let json_mode = self.json_mode();
        let mut sent = body.clone();
        if json_mode {
            sent["response_format"] = json!({"type": "json_object"});
        }
        let mut req = self.http.post(url).json(&sent);
        if let Some(key) = &self.config.key {
            req = req.bearer_auth(key.expose());
        }
        let resp = match req.send().await {
            Ok(resp) => resp,
            Err(e) => {
                return Attempt::Retry {
                    status: None,
                    body: e.without_url().to_string(),
                    after: None,
                };
            }
        };
        let status = resp.status().as_u16();
        let after = resp
            .headers()
            .get(reqwest::header::RETRY_AFTER)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| retry::retry_after(v, SystemTime::now()));
        let text = match read_capped(resp, MAX_REPLY_BYTES).await {
            Ok(text) => text,
            Err(body) => {
                let url = url.to_string();
                return Attempt::Done(Err(LlmError::BadReply { url, body }));
            }
        };
        let url = url.to_string();
        let body = short(&text);
        let failed = |e| Attempt::Done(Err(e));
        match status {
            200..=299 => Attempt::Done(parse_reply(&url, &text)),
            401 | 403 => failed(LlmError::Unauthorized { url, status, body }),
            400 | 422 if json_mode && rejects_json_mode(&text) => Attempt::WithoutJsonMode,
            400 | 413 if text.contains("context_length") || text.contains("maximum context") => {
                failed(LlmError::ContextTooLong {
                    estimated,
                    limit: self.config.max_prompt_tokens,
                })
            }
            429 | 500..=599 => Attempt::Retry {
                status: Some(status),
                body,
                after,
            },
            _ => failed(LlmError::Http {
                url,
                status,
                attempts: attempt,
                body,
            }),
        }
    }
}

/// What one request came to.
enum Attempt {
    /// A reply, or a failure that no retry mends.
    Done(Result<Cached, LlmError>),
    /// The server has no JSON mode: the same request again without it.
    WithoutJsonMode,
    /// Worth another try: the status (`None`: no answer), what came back, and when the
    /// server asked to be tried again.
    Retry {
        status: Option<u16>,
        body: String,
        after: Option<Duration>,
    },
}

/// The largest reply read: a chat completion of a few steps' moves is kilobytes, so a
/// larger one is refused before it fills the memory.
const MAX_REPLY_BYTES: usize = 4 << 20;

/// The reply's body as text (lossy UTF-8; a body that breaks off reads as empty, so
/// its status decides), refused past `limit` bytes.
async fn read_capped(mut resp: reqwest::Response, limit: usize) -> Result<String, String> {
    let mut bytes = Vec::new();
    loop {
        match resp.chunk().await {
            Ok(Some(chunk)) if bytes.len() + chunk.len() > limit => {
                return Err(format!("a reply of more than {} MB, not read", limit >> 20));
            }
            Ok(Some(chunk)) => bytes.extend_from_slice(&chunk),
            Ok(None) => return Ok(String::from_utf8_lossy(&bytes).into_owned()),
            Err(_) => return Ok(String::new()),
        }
    }
}

/// Whether a 400 or 422 answer says that the server has no `response_format`.
fn rejects_json_mode(text: &str) -> bool {
    text.contains("response_format") || text.contains("json_object")
}

/// A seed for the jitter that differs between processes and calls.
fn clock_seed() -> u64 {
    SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
        ^ u64::from(std::process::id()).rotate_left(32)
}

fn short(text: &str) -> String {
    text.chars().take(300).collect()
}

fn parse_reply(url: &str, text: &str) -> Result<Cached, LlmError> {
    let bad = || LlmError::BadReply {
        url: url.to_string(),
        body: short(text),
    };
    let v: Value = serde_json::from_str(text).map_err(|_| bad())?;
    let content = v["choices"][0]["message"]["content"]
        .as_str()
        .ok_or_else(bad)?
        .to_string();
    Ok(Cached {
        text: content,
        prompt_tokens: v["usage"]["prompt_tokens"].as_u64().unwrap_or(0),
        completion_tokens: v["usage"]["completion_tokens"].as_u64().unwrap_or(0),
    })
}
