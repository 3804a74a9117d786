//! The training loop: AdamW with warm-up and cosine decay on chunks of a store,
//! validation on held-out instances, resumable checkpoints and a JSON-lines log.

use super::backend::Backend;
use super::checkpoint::{self, CARD_FORMAT, CARD_VERSION, Card, CheckpointError, MixCard};
use super::snapshot::{CommitError, Snapshots};
use super::variant::Variant;
use crate::model::{DecisionTransformer, Input};
use crate::store::{
    self, Chunk, DtBatch, DtBatcher, ReadOptions, Split, StoreError, TrajectoryStore,
};
use crate::{fault, interrupt};
use burn::data::dataloader::batcher::Batcher;
use burn::grad_clipping::GradientClippingConfig;
use burn::module::Module;
use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::Device;
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum TrainError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// Bad input that is not a file's: an empty split, a run that exists.
    #[error("{0}")]
    Input(String),
    #[error("{}: {problem}", path.display())]
    Io { path: PathBuf, problem: String },
    /// Stopped by Ctrl-C after checkpointing `step`.
    #[error("interrupted at step {step}, checkpointed")]
    Interrupted { step: usize },
}

fn io(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Io {
        path: path.to_path_buf(),
        problem: e.to_string(),
    }
}

#[derive(Debug, Clone)]
pub struct TrainOptions {
    pub variant: Variant,
    pub db: PathBuf,
    /// The run's folder: checkpoint/, final/, best/, log.jsonl.
    pub run_dir: PathBuf,
    pub backend: Backend,
    /// Continue from the run's last checkpoint.
    pub resume: bool,
    /// Start the run again if its folder holds one.
    pub force: bool,
    pub progress: bool,
    /// A second store (relabelled states) and the share of each batch drawn from it.
    pub mix: Option<Mix>,
    /// Start from this checkpoint's weights (same model shape) instead of from scratch.
    pub init: Option<PathBuf>,
}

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

/// What `dtzoo train --json` prints.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainSummary {
    pub model: String,
    pub variant: String,
    pub backend: String,
    pub steps: usize,
    /// Steps this invocation ran (fewer than `steps` after `--resume`).
    pub steps_run: usize,
    pub batch_size: usize,
    pub params: usize,
    pub initial_loss: f64,
    pub final_loss: f64,
    pub final_val_loss: Option<f64>,
    pub final_val_accuracy: Option<f64>,
    pub best_val_loss: Option<f64>,
    pub best_step: Option<usize>,
    pub samples_per_s: f64,
    pub seconds: f64,
    pub train_chunks: usize,
    pub val_chunks: usize,
    /// Chunks of the mixed-in store, and how many of each batch came from it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mix_chunks: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mix_per_batch: Option<usize>,
    pub peak_rss_mb: Option<f64>,
    pub checkpoint: PathBuf,
    pub store: PathBuf,
    pub store_fingerprint: String,
}

/// Where a run stands, saved with each checkpoint.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct RunState {
    step: usize,
    initial_loss: Option<f64>,
    /// Mean training loss over the last logging window.
    last_loss: Option<f64>,
    best_val_loss: Option<f64>,
    best_step: Option<usize>,
    last_val: Option<(f64, f64)>,
    /// Bytes of log.jsonl that belong to the steps up to `step`.
    log_bytes: u64,
    /// Seconds spent training so far (all invocations).
    seconds: f64,
    /// The logging window in progress (a checkpoint on Ctrl-C falls inside one).
    #[serde(default)]
    window: Window,
}

/// Sums over the steps since the last training line of the log.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct Window {
    loss: f64,
    correct: i64,
    /// Real (not padded) steps predicted.
    steps: usize,
    /// Optimiser steps.
    n: usize,
}

/// One line of log.jsonl.
#[derive(Debug, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum LogLine {
    Train {
        step: usize,
        loss: f64,
        accuracy: f64,
        lr: f64,
        samples_per_s: f64,
        seconds: f64,
    },
    Validation {
        step: usize,
        loss: f64,
        accuracy: f64,
        seconds: f64,
    },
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

/// Steps of `chunks` that are not padding.
fn real_steps(chunks: &[Chunk]) -> usize {
    chunks
        .iter()
        .map(|c| c.mask.iter().filter(|&&m| m).count())
        .sum()
}

fn read_chunks(store: &TrajectoryStore, indices: &[usize]) -> Result<Vec<Chunk>, StoreError> {
    indices.iter().map(|&i| store.get(i)).collect()
}

fn input(batch: DtBatch) -> (Input, burn::tensor::Tensor<2, burn::tensor::Bool>) {
    let input = Input {
        observations: batch.observations,
        returns_to_go: batch.returns_to_go,
        actions: batch.actions,
        timesteps: batch.timesteps,
    };
    (input, batch.mask)
}

/// Mean loss and accuracy over (at most `limit`) chunks of `store`, weighted by real steps.
pub fn evaluate(
    model: &DecisionTransformer,
    store: &TrajectoryStore,
    batch: usize,
    limit: usize,
    device: &Device,
) -> Result<(f64, f64), StoreError> {
    let n = store.len().min(limit);
    // A fixed stride through the split, so every evaluation reads the same chunks.
    let stride = (store.len() / n.max(1)).max(1);
    let indices: Vec<usize> = (0..n).map(|i| i * stride).collect();
    let (mut loss_sum, mut correct, mut steps) = (0.0, 0i64, 0usize);
    for part in indices.chunks(batch) {
        let chunks = read_chunks(store, part)?;
        let real = real_steps(&chunks);
        let (inp, mask) = input(DtBatcher.batch(chunks, device));
        let (loss, right) = model.loss(inp, mask);
        loss_sum += f64::from(loss.into_scalar::<f32>()) * real as f64;
        correct += right.into_scalar::<i64>();
        steps += real;
    }
    let steps = steps.max(1) as f64;
    Ok((loss_sum / steps, correct as f64 / steps))
}

/// Peak resident memory of this process (Linux), in MB.
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn save_state(dir: &Path, state: &RunState) -> Result<(), TrainError> {
    let path = dir.join("state.json");
    let tmp = dir.join("state.json.tmp");
    std::fs::write(
        &tmp,
        serde_json::to_string_pretty(state).map_err(|e| io(&tmp, e))?,
    )
    .map_err(|e| io(&tmp, e))?;
    std::fs::rename(&tmp, &path).map_err(|e| io(&path, e))
}

/// Saves weights, optimiser and state as a new generation of `snapshots`, so that
/// `--resume` continues exactly here (see [`Snapshots`] for why a kill cannot hurt).
fn checkpoint_all(
    snapshots: &Snapshots,
    model: &DecisionTransformer,
    optim: &ModuleOptimizer,
    card: &Card,
    state: &RunState,
) -> Result<(), TrainError> {
    let written = snapshots.commit(state.step, |dir: &Path| -> Result<(), TrainError> {
        checkpoint::save(dir, &model.valid(), card)?;
        fault::point("checkpoint:weights");
        let optim_path = dir.join("optim.bpk");
        optim.save(&optim_path).map_err(|e| io(&optim_path, e))?;
        fault::point("checkpoint:optimizer");
        save_state(dir, state)
    });
    match written {
        Ok(_) => Ok(()),
        Err(CommitError::Write(e)) => Err(e),
        Err(CommitError::Io { path, source }) => Err(io(&path, source)),
    }
}

/// The checkpoint `--resume` continues from: the newest generation, or a checkpoint
/// folder of dtzoo before generations (its files directly in `RUN/checkpoint`).
fn resumable(snapshots: &Snapshots, ckpt_dir: &Path) -> Result<Option<PathBuf>, TrainError> {
    let latest = snapshots.latest().map_err(|e| io(ckpt_dir, e))?;
    Ok(latest.map(|(_, dir)| dir).or_else(|| {
        ckpt_dir
            .join("state.json")
            .is_file()
            .then(|| ckpt_dir.to_path_buf())
    }))
}

fn optimizer(v: &Variant) -> ModuleOptimizer {
    AdamWConfig::new()
        .with_weight_decay(v.optim.weight_decay as f32)
        .with_grad_clipping(Some(GradientClippingConfig::Norm(v.optim.grad_clip as f32)))
        .init()
}

/// Refuses a store whose observation window is not the variant's.
fn same_window(store: &TrajectoryStore, db: &Path, v: &Variant) -> Result<(), TrainError> {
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

/// Trains `opts.variant` on `opts.db`; returns the summary and leaves the final model
/// in `RUN/final` (and the best by validation loss in `RUN/best`).
pub fn train(opts: &TrainOptions) -> Result<TrainSummary, TrainError> {
    let v = &opts.variant;
    let read = |split| ReadOptions {
        context: Some(v.model.context),
        scheme: v.reward,
        split,
        observation: v.model.observation,
    };
    let train_store = TrajectoryStore::open(
        &opts.db,
        read(Split::Train {
            validation: v.validation,
        }),
    )?;
    let val_store = TrajectoryStore::open(
        &opts.db,
        read(Split::Validation {
            validation: v.validation,
        }),
    )?;
    if train_store.is_empty() {
        return Err(TrainError::Input(format!(
            "{}: no training chunks (is it empty?)",
            opts.db.display()
        )));
    }
    same_window(&train_store, &opts.db, v)?;
    let fingerprint = store_fingerprint(&opts.db)?;
    let mix = match &opts.mix {
        None => None,
        Some(m) => {
            if !(m.ratio > 0.0 && m.ratio < 1.0) {
                return Err(TrainError::Input(format!(
                    "a mix ratio of {} is outside (0, 1)",
                    m.ratio
                )));
            }
            let store = TrajectoryStore::open(&m.db, read(Split::All))?;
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
            Some((store, card, m.take(v.batch_size)))
        }
    };
    let mix_card = mix.as_ref().map(|(_, c, _)| c.clone());
    let init = opts.init.as_ref().map(|p| p.display().to_string());
    let plain = opts.backend.device().map_err(TrainError::Input)?;
    let device = plain.clone().autodiff();
    let ckpt_dir = opts.run_dir.join("checkpoint");
    let log_path = opts.run_dir.join("log.jsonl");

    let snapshots = Snapshots::new(ckpt_dir.clone());
    if opts.run_dir.exists() && !opts.resume {
        let resumable = resumable(&snapshots, &ckpt_dir)?.is_some();
        if !opts.force && resumable {
            return Err(TrainError::Input(format!(
                "{} holds a run already: `--resume` to continue it, `--force` to start again",
                opts.run_dir.display()
            )));
        }
        if !resumable {
            eprintln!(
                "note: {} stopped before its first checkpoint; starting it again",
                opts.run_dir.display()
            );
        }
        std::fs::remove_dir_all(&opts.run_dir).map_err(|e| io(&opts.run_dir, e))?;
    }
    let from = if opts.resume {
        match resumable(&snapshots, &ckpt_dir)? {
            Some(dir) => Some(dir),
            None => {
                return Err(TrainError::Input(format!(
                    "{}: no checkpoint to resume from (the run stopped before its first); start it again without --resume",
                    opts.run_dir.display()
                )));
            }
        }
    } else {
        None
    };
    std::fs::create_dir_all(&opts.run_dir).map_err(|e| io(&opts.run_dir, e))?;

    device.seed(v.seed);
    let (mut model, mut optim, mut state) = if let Some(ckpt) = &from {
        let (model, card) = checkpoint::load(ckpt, Some(v), &device)?;
        if card.variant != *v {
            return Err(TrainError::Input(format!(
                "{}: the run was started with another `{}` variant; `--force` to start again",
                ckpt.display(),
                v.name
            )));
        }
        if card.store_fingerprint != fingerprint {
            return Err(TrainError::Input(format!(
                "{}: the run was trained on another store ({}); `--force` to start again",
                ckpt.display(),
                card.store
            )));
        }
        if card.mix != mix_card || card.init != init {
            return Err(TrainError::Input(format!(
                "{}: the run was started with another --mix or --init; `--force` to start again",
                ckpt.display()
            )));
        }
        // A damaged file of the checkpoint is bad input (exit 2), named.
        let damaged = |path: &Path, e: &dyn std::fmt::Display| CheckpointError {
            path: path.to_path_buf(),
            problem: format!("cannot be resumed from: {e}"),
        };
        let optim_path = ckpt.join("optim.bpk");
        let optim = optimizer(v)
            .load(&optim_path)
            .map_err(|e| damaged(&optim_path, &e))?;
        let state_path = ckpt.join("state.json");
        let text = std::fs::read_to_string(&state_path).map_err(|e| damaged(&state_path, &e))?;
        let state: RunState = serde_json::from_str(&text).map_err(|e| damaged(&state_path, &e))?;
        (model, optim, state)
    } else {
        let model = match &opts.init {
            None => DecisionTransformer::new(&v.model, &device),
            Some(dir) => checkpoint::load(dir, Some(v), &device)?.0,
        };
        (model, optimizer(v), RunState::default())
    };
    // The log keeps exactly the lines of the steps the checkpoint holds.
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(|e| io(&log_path, e))?;
    log.set_len(state.log_bytes).map_err(|e| io(&log_path, e))?;

    let params = model.num_params();
    let card = |step: usize| Card {
        format: CARD_FORMAT.into(),
        version: CARD_VERSION,
        variant: v.clone(),
        params,
        step,
        store: opts.db.display().to_string(),
        store_fingerprint: fingerprint.clone(),
        mix: mix_card.clone(),
        init: init.clone(),
    };
    let total = v.steps;
    let start_step = state.step;
    let bar = if opts.progress {
        ProgressBar::new(total as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} train {bar:30} {pos}/{len} steps  {msg}  [{elapsed_precise} < {eta_precise}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(start_step as u64);
    let mut perm = (0, usize::MAX, Vec::new());
    let mut mix_perm = (0, usize::MAX, Vec::new());
    let main_per_batch = v.batch_size - mix.as_ref().map_or(0, |m| m.2);
    let started = Instant::now();
    let seconds_before = state.seconds;
    let mut window_start = Instant::now();
    const LOG_EVERY: usize = 10;
    let write_line = |log: &mut std::fs::File, line: &LogLine| -> Result<u64, TrainError> {
        let text = serde_json::to_string(line).map_err(|e| io(&log_path, e))?;
        writeln!(log, "{text}").map_err(|e| io(&log_path, e))?;
        log.flush().map_err(|e| io(&log_path, e))?;
        log.metadata()
            .map(|m| m.len())
            .map_err(|e| io(&log_path, e))
    };

    for step in start_step..total {
        let indices = batch_indices(v.seed, train_store.len(), main_per_batch, step, &mut perm);
        let mut chunks = read_chunks(&train_store, &indices)?;
        if let Some((store, _, take)) = &mix {
            let seed = v.seed ^ 0x6d69_7865_645f_696e; // its own order
            let indices = batch_indices(seed, store.len(), *take, step, &mut mix_perm);
            chunks.extend(read_chunks(store, &indices)?);
        }
        let real = real_steps(&chunks);
        let (inp, mask) = input(DtBatcher.batch(chunks, &device));
        let (loss, correct) = model.loss(inp, mask);
        let loss_value = f64::from(loss.clone().into_scalar::<f32>());
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        let lr = v.optim.lr_at(step, total);
        model = optim.step(lr, model, grads);
        if state.initial_loss.is_none() {
            state.initial_loss = Some(loss_value);
        }
        let w = &mut state.window;
        w.loss += loss_value;
        w.correct += correct.into_scalar::<i64>();
        w.steps += real;
        w.n += 1;
        let done = step + 1;
        bar.set_position(done as u64);

        if done % LOG_EVERY == 0 || done == total {
            let secs = window_start.elapsed().as_secs_f64();
            let w = std::mem::take(&mut state.window);
            let rate = (w.n * v.batch_size) as f64 / secs.max(1e-9);
            let mean = w.loss / w.n as f64;
            state.last_loss = Some(mean);
            state.log_bytes = write_line(
                &mut log,
                &LogLine::Train {
                    step: done,
                    loss: mean,
                    accuracy: w.correct as f64 / w.steps.max(1) as f64,
                    lr,
                    samples_per_s: rate,
                    seconds: seconds_before + started.elapsed().as_secs_f64(),
                },
            )?;
            bar.set_message(format!("loss {mean:.4}  {rate:.0} samples/s"));
            window_start = Instant::now();
        }
        if (done % v.eval_every == 0 || done == total) && !val_store.is_empty() {
            let plain_model = model.valid();
            let (val_loss, val_acc) = evaluate(
                &plain_model,
                &val_store,
                v.batch_size,
                v.eval_chunks,
                &plain,
            )?;
            state.last_val = Some((val_loss, val_acc));
            state.log_bytes = write_line(
                &mut log,
                &LogLine::Validation {
                    step: done,
                    loss: val_loss,
                    accuracy: val_acc,
                    seconds: seconds_before + started.elapsed().as_secs_f64(),
                },
            )?;
            if state.best_val_loss.is_none_or(|b| val_loss < b) {
                state.best_val_loss = Some(val_loss);
                state.best_step = Some(done);
                checkpoint::save(&opts.run_dir.join("best"), &plain_model, &card(done))?;
            }
            window_start = Instant::now();
        }
        let stop = interrupt::requested();
        if done % v.checkpoint_every == 0 || done == total || stop {
            state.step = done;
            state.seconds = seconds_before + started.elapsed().as_secs_f64();
            checkpoint_all(&snapshots, &model, &optim, &card(done), &state)?;
            window_start = Instant::now();
        }
        if stop && done < total {
            bar.finish_and_clear();
            return Err(TrainError::Interrupted { step: done });
        }
        fault::point("train:step");
    }
    bar.finish_and_clear();
    let final_dir = opts.run_dir.join("final");
    checkpoint::save(&final_dir, &model.valid(), &card(total))?;
    let run_seconds = started.elapsed().as_secs_f64();
    let steps_run = total - start_step;
    Ok(TrainSummary {
        model: opts
            .run_dir
            .file_name()
            .map_or_else(|| v.name.clone(), |n| n.to_string_lossy().into_owned()),
        variant: v.name.clone(),
        backend: opts.backend.to_string(),
        steps: total,
        steps_run,
        batch_size: v.batch_size,
        params,
        initial_loss: state.initial_loss.unwrap_or(f64::NAN),
        final_loss: state.last_loss.unwrap_or(f64::NAN),
        final_val_loss: state.last_val.map(|x| x.0),
        final_val_accuracy: state.last_val.map(|x| x.1),
        best_val_loss: state.best_val_loss,
        best_step: state.best_step,
        samples_per_s: (steps_run * v.batch_size) as f64 / run_seconds.max(1e-9),
        seconds: seconds_before + run_seconds,
        train_chunks: train_store.len(),
        val_chunks: val_store.len(),
        mix_chunks: mix.as_ref().map(|m| m.0.len()),
        mix_per_batch: mix.as_ref().map(|m| m.2),
        peak_rss_mb: peak_rss_mb(),
        checkpoint: final_dir,
        store: opts.db.clone(),
        store_fingerprint: fingerprint,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
