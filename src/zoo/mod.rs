//! The zoo: a registry of trained checkpoints. Two files hold it: `zoo/registry.toml`
//! in the repository (the shipped models, read-only) and `DATA/zoo/registry.toml` (what
//! `dtzoo train` registers). A name is unique across both.

mod registry;

pub use registry::{Entry, Registry, ZooError};
