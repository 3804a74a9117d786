//! Reading a store for training: every agent's trajectory is cut into chunks of K
//! steps (the last one zero-padded, with a mask), indexed so that chunk i can be read
//! on its own without loading the store. Rewards and returns-to-go are computed when
//! read, from the stored events and the chosen reward scheme.

use super::schema::{self, Context, StoreError};
use crate::env::{Observation, RewardScheme, StepEvent, returns_to_go, unpack_f32};
use dtzoo_mapf::hash::FastHasher;
use rusqlite::{Connection, params};
use std::hash::Hasher;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Which instances to read: the split is by instance, never by chunk, so that no map
/// of the validation set is seen in training.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Split {
    All,
    /// Instances outside the validation share.
    Train {
        validation: f64,
    },
    /// A deterministic share of the instances (by their key).
    Validation {
        validation: f64,
    },
}

impl Split {
    fn keeps(self, key: &str) -> bool {
        let in_validation = |share: f64| {
            let mut h = FastHasher::default();
            h.write(key.as_bytes());
            ((h.finish() % 10_000) as f64) < share * 10_000.0
        };
        match self {
            Split::All => true,
            Split::Train { validation } => !in_validation(validation),
            Split::Validation { validation } => in_validation(validation),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadOptions {
    /// Chunk length; the store's `context` when `None`.
    pub context: Option<usize>,
    pub scheme: RewardScheme,
    pub split: Split,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            context: None,
            scheme: RewardScheme::Standard,
            split: Split::All,
        }
    }
}

/// K steps of one agent's trajectory, as the Decision Transformer reads them.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    /// `[K, 4, F, F]`, 0/1.
    pub observations: Vec<f32>,
    /// `[K]`, 0..4 (0 where padded).
    pub actions: Vec<i64>,
    /// `[K]`: the return-to-go at each step.
    pub returns_to_go: Vec<f32>,
    /// `[K]`: the step's index in the episode.
    pub timesteps: Vec<i64>,
    /// `[K]`: true on real steps, false on padding.
    pub mask: Vec<bool>,
}

struct Entry {
    id: i64,
    length: u32,
    success: bool,
    /// Index of this trajectory's first chunk.
    first_chunk: u64,
}

/// A store opened for reading chunks. Safe to share between data-loading threads: it
/// keeps a few read-only connections and hands them out in turn.
pub struct TrajectoryStore {
    path: PathBuf,
    connections: Vec<Mutex<Connection>>,
    next: AtomicUsize,
    context: usize,
    obs_size: usize,
    max_steps: u32,
    scheme: RewardScheme,
    entries: Vec<Entry>,
    chunks: u64,
}

impl TrajectoryStore {
    pub fn open(path: &Path, options: ReadOptions) -> Result<TrajectoryStore, StoreError> {
        let conn = schema::open(path, true)?;
        let stored_context = schema::meta_usize(&conn, path, "context")?;
        let context = options.context.unwrap_or(stored_context);
        if context == 0 {
            return Err(StoreError::bad(path, "a context of 0 steps"));
        }
        let obs_size = schema::meta_usize(&conn, path, "obs_size")?;
        let max_steps = schema::meta_usize(&conn, path, "max_steps")? as u32;
        let mut entries = Vec::new();
        let mut chunks = 0u64;
        {
            let mut stmt = conn
                .prepare(
                    "SELECT t.id, t.length, i.key, i.success FROM trajectories t
                     JOIN instances i ON t.instance_id = i.id ORDER BY t.id",
                )
                .at(path)?;
            let rows = stmt
                .query_map([], |r| {
                    Ok((
                        r.get::<_, i64>(0)?,
                        r.get::<_, u32>(1)?,
                        r.get::<_, String>(2)?,
                        r.get::<_, bool>(3)?,
                    ))
                })
                .at(path)?;
            for row in rows {
                let (id, length, key, success) = row.at(path)?;
                if length == 0 || !options.split.keeps(&key) {
                    continue;
                }
                entries.push(Entry {
                    id,
                    length,
                    success,
                    first_chunk: chunks,
                });
                chunks += u64::from(length).div_ceil(context as u64);
            }
        }
        let readers = std::thread::available_parallelism()
            .map_or(2, |n| n.get())
            .clamp(1, 8);
        let mut connections = vec![Mutex::new(conn)];
        for _ in 1..readers {
            connections.push(Mutex::new(schema::open(path, true)?));
        }
        Ok(TrajectoryStore {
            path: path.to_path_buf(),
            connections,
            next: AtomicUsize::new(0),
            context,
            obs_size,
            max_steps,
            scheme: options.scheme,
            entries,
            chunks,
        })
    }

    /// Number of chunks.
    pub fn len(&self) -> usize {
        self.chunks as usize
    }

    pub fn is_empty(&self) -> bool {
        self.chunks == 0
    }

    pub fn context(&self) -> usize {
        self.context
    }

    pub fn obs_size(&self) -> usize {
        self.obs_size
    }

    /// Floats of one step's observation (4 × F × F).
    pub fn obs_len(&self) -> usize {
        crate::env::PLANES * self.obs_size * self.obs_size
    }

    /// The episode step budget of the recipe (the largest timestep + 1).
    pub fn max_steps(&self) -> u32 {
        self.max_steps
    }

    pub fn trajectories(&self) -> usize {
        self.entries.len()
    }

    /// Chunk `index` (0..len).
    pub fn get(&self, index: usize) -> Result<Chunk, StoreError> {
        let i = index as u64;
        if i >= self.chunks {
            return Err(StoreError::bad(
                &self.path,
                format!("chunk {index} of {}", self.chunks),
            ));
        }
        let e = &self.entries[self.entries.partition_point(|e| e.first_chunk <= i) - 1];
        let start = ((i - e.first_chunk) as usize) * self.context;
        let slot = self.next.fetch_add(1, Ordering::Relaxed) % self.connections.len();
        let conn = self.connections[slot]
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        let (actions, events, observations): (Vec<u8>, Vec<u8>, Vec<u8>) = conn
            .query_row(
                "SELECT actions, events, observations FROM trajectories WHERE id = ?1",
                params![e.id],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .at(&self.path)?;
        drop(conn);
        let len = e.length as usize;
        let bytes = Observation::packed_len(self.obs_size);
        if actions.len() != len || events.len() != len || observations.len() != len * bytes {
            return Err(StoreError::bad(
                &self.path,
                format!("trajectory {} has blobs of the wrong size", e.id),
            ));
        }
        let events: Vec<StepEvent> = events.into_iter().map(StepEvent::from_bits).collect();
        let mut rewards = vec![0.0; len];
        self.scheme.rewards(&events, e.success, &mut rewards);
        let mut rtg = vec![0.0; len];
        returns_to_go(&rewards, &mut rtg);
        let (k, n) = (self.context, self.obs_len());
        let mut chunk = Chunk {
            observations: vec![0.0; k * n],
            actions: vec![0; k],
            returns_to_go: vec![0.0; k],
            timesteps: vec![0; k],
            mask: vec![false; k],
        };
        for (j, t) in (start..len.min(start + k)).enumerate() {
            unpack_f32(
                &observations[t * bytes..(t + 1) * bytes],
                self.obs_size,
                &mut chunk.observations[j * n..(j + 1) * n],
            );
            chunk.actions[j] = i64::from(actions[t]);
            chunk.returns_to_go[j] = rtg[t];
            chunk.timesteps[j] = t as i64;
            chunk.mask[j] = true;
        }
        Ok(chunk)
    }
}
