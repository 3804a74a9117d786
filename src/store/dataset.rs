//! The store as burn sees it: a `Dataset` of chunks and a `Batcher` that turns chunks
//! into the tensors the Decision Transformer reads.
//!
//! An own `Dataset` over rusqlite, not burn-dataset's `SqliteDataset`: a chunk is a
//! slice of a trajectory whose length K, reward scheme and split are chosen when the
//! store is opened, so one store serves every variant; `SqliteDataset` wants one
//! stored row per item (a table per K and scheme) and reads through a second SQLite
//! engine (turso) beside the rusqlite that writes the store.

use super::chunk::{Chunk, TrajectoryStore};
use burn::data::dataloader::batcher::Batcher;
use burn::data::dataset::{Dataset, DatasetError};
use burn::tensor::{Bool, Device, Int, Tensor, TensorData};
use std::sync::Arc;

/// Chunks of a store, by index.
#[derive(Clone)]
pub struct ChunkDataset {
    store: Arc<TrajectoryStore>,
}

impl ChunkDataset {
    pub fn new(store: Arc<TrajectoryStore>) -> ChunkDataset {
        ChunkDataset { store }
    }

    pub fn store(&self) -> &TrajectoryStore {
        &self.store
    }
}

impl Dataset<Chunk> for ChunkDataset {
    fn get(&self, index: usize) -> Result<Chunk, DatasetError> {
        assert!(
            index < self.store.len(),
            "chunk {index} of {}",
            self.store.len()
        );
        self.store.get(index).map_err(DatasetError::new)
    }

    fn len(&self) -> usize {
        self.store.len()
    }
}

/// A batch of B chunks of K steps.
#[derive(Debug, Clone)]
pub struct DtBatch {
    /// `[B, K, 4·F·F]`.
    pub observations: Tensor<3>,
    /// `[B, K]`.
    pub actions: Tensor<2, Int>,
    /// `[B, K, 1]`.
    pub returns_to_go: Tensor<3>,
    /// `[B, K]`.
    pub timesteps: Tensor<2, Int>,
    /// `[B, K]`: true on real steps.
    pub mask: Tensor<2, Bool>,
}

/// Stacks chunks (all of one K and F) into a [`DtBatch`].
#[derive(Debug, Clone, Copy, Default)]
pub struct DtBatcher;

impl Batcher<Chunk, DtBatch> for DtBatcher {
    fn batch(&self, items: Vec<Chunk>, device: &Device) -> DtBatch {
        let b = items.len();
        let k = items.first().map_or(0, |c| c.actions.len());
        let n = items.first().map_or(0, |c| c.observations.len() / k.max(1));
        let mut obs = Vec::with_capacity(b * k * n);
        let (mut actions, mut rtg, mut steps, mut mask) = (
            Vec::with_capacity(b * k),
            Vec::with_capacity(b * k),
            Vec::with_capacity(b * k),
            Vec::with_capacity(b * k),
        );
        for c in items {
            obs.extend_from_slice(&c.observations);
            actions.extend_from_slice(&c.actions);
            rtg.extend_from_slice(&c.returns_to_go);
            steps.extend_from_slice(&c.timesteps);
            mask.extend_from_slice(&c.mask);
        }
        DtBatch {
            observations: Tensor::from_data(TensorData::new(obs, [b, k, n]), device),
            actions: Tensor::from_data(TensorData::new(actions, [b, k]), device),
            returns_to_go: Tensor::from_data(TensorData::new(rtg, [b, k, 1]), device),
            timesteps: Tensor::from_data(TensorData::new(steps, [b, k]), device),
            mask: Tensor::from_data(TensorData::new(mask, [b, k]), device),
        }
    }
}
