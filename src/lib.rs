//! dtzoo: learned multi-agent path finding.
//!
//! The pipeline: instances → expert plans → a trajectory store → Decision Transformer
//! training → a zoo of checkpoints → evaluation with an LLM fallback. Programs call
//! [`api`] (typed requests in, typed results out); the command line ([`cli`]) parses
//! flags into those calls. The simulator is [`env`]; the MAPF core is the crate
//! [`dtzoo_mapf`].

pub mod acting;
pub mod allocator;
pub mod api;
pub mod cli;
pub mod disk;
pub mod env;
pub mod eval;
pub mod experts;
pub mod fault;
pub mod figure;
pub mod interrupt;
pub mod llm;
pub mod memory;
pub mod mine;
pub mod model;
pub mod runs;
pub mod shard;
pub mod shipped;
pub mod sqlite;
pub mod store;
pub mod toml_error;
pub mod train;
pub mod zoo;
