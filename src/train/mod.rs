//! Training: variants, backends, checkpoints and the loop.

mod backend;
pub mod checkpoint;
mod snapshot;
mod trainer;
mod variant;

pub use backend::Backend;
pub use checkpoint::{Card, CheckpointError};
pub use trainer::{
    Mix, TrainError, TrainOptions, TrainSummary, evaluate, peak_rss_mb, store_fingerprint, train,
};
pub use variant::{OptimConfig, Variant, VariantError};
