//! Training: variants, backends, checkpoints and the loop.

mod backend;
pub mod curves;
mod data;
mod snapshot;
mod trainer;

pub use backend::Backend;
pub use data::{BatchOrder, Mix, TrainingData, mix_read_options, read_options, store_fingerprint};
pub use trainer::{Origin, TrainError, TrainOptions, TrainSummary, evaluate, train};
