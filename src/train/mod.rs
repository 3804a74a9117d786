//! Training: variants, backends, checkpoints and the loop.

mod backend;
pub mod curves;
mod snapshot;
mod trainer;

pub use backend::Backend;
pub use trainer::{
    Mix, Origin, TrainError, TrainOptions, TrainSummary, evaluate, mix_read_options, read_options,
    store_fingerprint, train,
};
