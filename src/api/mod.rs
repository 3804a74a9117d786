//! The library's entry points: what the command line (and the Python package) call to
//! do dtzoo's work with typed options and typed results. The CLI parses flags into
//! these requests, calls, and prints what comes back; nothing here prints.

mod agent;
mod bench;
mod collect;
mod compare;
mod error;
pub(crate) mod evaluate;
mod steer;
mod train;
mod workspace;

pub use agent::{ActError, Agent};
pub use bench::{ActingBench, bench_acting};
pub use collect::{CollectRequest, RelabelRequest, Relabelled, collect, relabel};
pub use compare::{Baselines, Comparison, compare};
pub use error::{ApiError, Stopped};
pub use evaluate::{
    EvalReport, EvalRequest, ModelRef, Progress, Start, evaluate, model, report, run_options,
};
pub use steer::{LLM_TEMPERATURE, ORACLE_EXPERT, ORACLE_SECONDS, steerer};
pub use train::{OriginRef, TrainRequest, TrainStart, Trained, VariantRef, train};
pub use workspace::Workspace;
