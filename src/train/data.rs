//! What a training run reads: its stores opened as its variant reads them (split,
//! returns, observation, waits kept), the store mixed into every batch, and each step's
//! batch in the run's seeded order, which any program (the Python package among them)
//! can read as the trainer does.

use super::trainer::TrainError;
use crate::store::{
    self, Chunk, ChunkStarts, GoalWaitsKept, ReadOptions, Split, StoreError, TrajectoryStore,
};
use crate::zoo::Variant;
use crate::zoo::checkpoint::MixCard;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// A second store (relabelled states) and the share of each batch drawn from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Mix {
    pub db: PathBuf,
    pub ratio: f64,
}

impl Mix {
    /// Chunks of a batch of `batch` drawn from the mixed-in store (at least one, and
    /// at least one left for the main store).
    pub fn take(&self, batch: usize) -> usize {
        ((self.ratio * batch as f64).round() as usize).clamp(1, batch.saturating_sub(1).max(1))
    }
}

/// The store's identity: a content hash of its trajectories (not its path).
pub fn store_fingerprint(db: &Path) -> Result<String, StoreError> {
    store::fingerprint(db)
}

/// The chunk indices of step `step`: consecutive slices of one seeded permutation per
/// epoch, so that any step's batch is known without replaying the ones before it.
fn batch_indices(
    seed: u64,
    n: usize,
    batch: usize,
    step: usize,
    perm: &mut (u64, usize, Vec<usize>),
) -> Vec<usize> {
    let mut out = Vec::with_capacity(batch);
    let mut pos = step * batch;
    while out.len() < batch {
        let epoch = pos / n;
        if (perm.0, perm.1, perm.2.len()) != (seed, epoch, n) {
            perm.2 = (0..n).collect();
            perm.2.shuffle(&mut ChaCha8Rng::seed_from_u64(
                seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ epoch as u64,
            ));
            (perm.0, perm.1) = (seed, epoch);
        }
        out.push(perm.2[pos % n]);
        pos += 1;
    }
    out
}

pub(super) fn read_chunks(
    store: &TrajectoryStore,
    indices: &[usize],
) -> Result<Vec<Chunk>, StoreError> {
    indices.iter().map(|&i| store.get(i)).collect()
}

pub(super) fn same_window(
    store: &TrajectoryStore,
    db: &Path,
    v: &Variant,
) -> Result<(), TrainError> {
    if store.obs_size() == v.model.obs_size {
        return Ok(());
    }
    Err(TrainError::Input(format!(
        "{}: observations are {1}x{1}, variant `{2}` reads {3}x{3}",
        db.display(),
        store.obs_size(),
        v.name,
        v.model.obs_size
    )))
}

/// The stores a run reads: training and validation chunks, and the mixed-in store.
pub struct TrainingData {
    pub(super) train: TrajectoryStore,
    pub(super) val: TrajectoryStore,
    pub(super) fingerprint: String,
    pub(super) mix: Option<Mixed>,
}

/// The store mixed into every batch, its card, and the chunks it gives each batch.
pub(super) struct Mixed {
    pub(super) store: TrajectoryStore,
    pub(super) card: MixCard,
    pub(super) take: usize,
}

/// How a variant reads its stores: its chunk length, reward scheme, return conventions
/// and observation.
pub fn read_options(v: &Variant, split: Split) -> ReadOptions {
    ReadOptions {
        context: Some(v.model.context),
        scheme: v.reward,
        on_goal: v.on_goal_return,
        off_goal: v.off_goal_return,
        split,
        observation: v.observation(),
        // Validation reads every step, cut as usual, so that variants compare on one
        // measure.
        goal_waits_kept: match split {
            Split::Validation { .. } => GoalWaitsKept::ALL,
            _ => v.goal_waits_kept,
        },
        chunk_starts: match split {
            Split::Validation { .. } => ChunkStarts::Aligned,
            _ => v.chunk_starts,
        },
    }
}

/// How a variant reads the store mixed into its batches: as its main store, with the
/// return conventions of its `[mix]` table where it has them.
pub fn mix_read_options(v: &Variant) -> ReadOptions {
    let main = read_options(v, Split::All);
    ReadOptions {
        on_goal: v.mix.on_goal_return.unwrap_or(main.on_goal),
        off_goal: v.mix.off_goal_return.unwrap_or(main.off_goal),
        ..main
    }
}

impl TrainingData {
    /// `db` (and `mix`) as a run of `v` reads them.
    pub fn open(v: &Variant, db: &Path, mix: Option<&Mix>) -> Result<TrainingData, TrainError> {
        let read = |split| read_options(v, split);
        let validation = v.validation;
        let train = TrajectoryStore::open(db, read(Split::Train { validation }))?;
        let val = TrajectoryStore::open(db, read(Split::Validation { validation }))?;
        if train.is_empty() {
            return Err(TrainError::Input(format!(
                "{}: no training chunks (is it empty?)",
                db.display()
            )));
        }
        same_window(&train, db, v)?;
        let mix = match mix {
            None if !v.mix.is_same() => {
                return Err(TrainError::Input(format!(
                    "variant `{}` says how a mixed-in store is read ([mix]), and no --mix was given",
                    v.name
                )));
            }
            None => None,
            Some(m) => Some(Mixed::open(m, mix_read_options(v), v)?),
        };
        Ok(TrainingData {
            train,
            val,
            fingerprint: store_fingerprint(db)?,
            mix,
        })
    }

    /// The training split of the main store.
    pub fn train(&self) -> &TrajectoryStore {
        &self.train
    }

    /// The validation split of the main store (read with every step a target).
    pub fn validation(&self) -> &TrajectoryStore {
        &self.val
    }

    /// The store mixed into every batch, and how many chunks of each batch it gives.
    pub fn mixed(&self) -> Option<(&TrajectoryStore, usize)> {
        self.mix.as_ref().map(|m| (&m.store, m.take))
    }

    /// The main store's fingerprint.
    pub fn fingerprint(&self) -> &str {
        &self.fingerprint
    }

    /// Step `step`'s batch of a run of `v`: the main store's chunks, then the mixed-in
    /// store's, in the run's seeded order (`order` only saves the shuffles).
    pub fn batch(
        &self,
        v: &Variant,
        step: usize,
        order: &mut BatchOrder,
    ) -> Result<Vec<Chunk>, StoreError> {
        let main = v.batch_size - self.mix.as_ref().map_or(0, |m| m.take);
        let indices = batch_indices(v.seed, self.train.len(), main, step, &mut order.main);
        let mut chunks = read_chunks(&self.train, &indices)?;
        if let Some(m) = &self.mix {
            let seed = v.seed ^ 0x6d69_7865_645f_696e; // its own order
            let indices = batch_indices(seed, m.store.len(), m.take, step, &mut order.mix);
            chunks.extend(read_chunks(&m.store, &indices)?);
        }
        Ok(chunks)
    }
}

impl Mixed {
    fn open(m: &Mix, read: ReadOptions, v: &Variant) -> Result<Mixed, TrainError> {
        if !(m.ratio > 0.0 && m.ratio < 1.0) {
            return Err(TrainError::Input(format!(
                "a mix ratio of {} is outside (0, 1)",
                m.ratio
            )));
        }
        let store = TrajectoryStore::open(&m.db, read)?;
        if store.is_empty() {
            return Err(TrainError::Input(format!(
                "{}: no chunks to mix in (is it empty?)",
                m.db.display()
            )));
        }
        same_window(&store, &m.db, v)?;
        let card = MixCard {
            store: m.db.display().to_string(),
            store_fingerprint: store_fingerprint(&m.db)?,
            ratio: m.ratio,
        };
        Ok(Mixed {
            store,
            card,
            take: m.take(v.batch_size),
        })
    }
}

/// Where each store's shuffled order stands (see [`batch_indices`]): a cache, so that
/// consecutive steps shuffle each epoch once.
pub struct BatchOrder {
    main: (u64, usize, Vec<usize>),
    mix: (u64, usize, Vec<usize>),
}

impl Default for BatchOrder {
    fn default() -> Self {
        BatchOrder {
            main: (0, usize::MAX, Vec::new()),
            mix: (0, usize::MAX, Vec::new()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{OffGoalReturn, OnGoalReturn};

    #[test]
    fn the_mixed_in_store_takes_the_mix_tables_returns_and_the_rest_from_the_variant() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("zoo/variants");
        let plain = Variant::find(&dir, "medium-heuristic").unwrap();
        assert_eq!(mix_read_options(&plain), read_options(&plain, Split::All));
        let mut told = plain.clone();
        told.on_goal_return = OnGoalReturn::Rest;
        told.mix.off_goal_return = Some(OffGoalReturn::Replan(5.0));
        let mix = mix_read_options(&told);
        assert_eq!(
            mix.on_goal,
            OnGoalReturn::Rest,
            "the variant's, the table has none"
        );
        assert_eq!(mix.off_goal, OffGoalReturn::Replan(5.0));
        assert_eq!(
            read_options(&told, Split::All).off_goal,
            OffGoalReturn::Earned
        );
        told.mix.on_goal_return = Some(OnGoalReturn::Earned);
        assert_eq!(mix_read_options(&told).on_goal, OnGoalReturn::Earned);
        assert_eq!(mix.context, Some(plain.model.context));
        assert_eq!(mix.observation, plain.observation());
        assert_eq!(mix.split, Split::All);
    }

    #[test]
    fn batches_cover_each_epoch_once_and_any_step_is_reproducible() {
        let mut perm = (0, usize::MAX, Vec::new());
        let mut seen: Vec<usize> = (0..10)
            .flat_map(|s| batch_indices(3, 40, 4, s, &mut perm))
            .collect();
        seen.sort();
        assert_eq!(seen, (0..40).collect::<Vec<_>>());
        let later = batch_indices(3, 40, 4, 17, &mut perm);
        let mut fresh = (0, usize::MAX, Vec::new());
        assert_eq!(batch_indices(3, 40, 4, 17, &mut fresh), later);
        assert_ne!(
            batch_indices(4, 40, 4, 17, &mut fresh),
            later,
            "another seed, another order"
        );
    }
}
