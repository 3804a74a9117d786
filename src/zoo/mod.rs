//! The zoo: a registry of trained checkpoints. Two files hold it: `zoo/registry.toml`
//! in the repository (the shipped models, read-only) and `DATA/zoo/registry.toml` (what
//! `dtzoo train` registers). A name is unique across both.

pub mod checkpoint;
mod registry;
mod variant;

pub use checkpoint::{Card, CheckpointError};
pub use registry::{
    DataSource, Entry, Registry, TrainingFigures, ZooError, parse as parse_registry,
};
pub use variant::{MixReading, OptimConfig, Variant, VariantError};
