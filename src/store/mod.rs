//! The SQLite trajectory store: recipes, collection, and reading chunks for training.

mod admin;
mod check;
mod chunk;
mod claims;
mod collect;
mod dataset;
mod digest;
pub mod recipe;
mod record;
mod relabel;
mod schema;

pub use admin::{MergeReport, StoreStats, fingerprint, merge, stats};
pub use check::{CheckReport, check};
pub use chunk::{Chunk, ChunkStarts, GoalWaitsKept, ReadOptions, Split, TrajectoryStore};
pub use collect::{CollectOptions, CollectReport, collect};
pub use dataset::{ChunkDataset, DtBatch, DtBatcher};
pub use recipe::{Recipe, RecipeError};
pub use record::{Episode, Trajectory, record};
pub use relabel::{OWN, Planner, RELABEL, RelabelOptions, RelabelReport, relabel};
pub use schema::{SCHEMA_VERSION, StoreError};
