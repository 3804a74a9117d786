//! The training loop: AdamW with warm-up and cosine decay on chunks of a store,
//! validation on held-out instances, resumable checkpoints and a JSON-lines log.

use super::backend::Backend;
use super::data::{BatchOrder, Mix, TrainingData, read_chunks};
use super::snapshot::{CommitError, Snapshots};
use crate::disk::{DiskError, Trouble};
use crate::model::{DecisionTransformer, Input};
use crate::store::{Chunk, DtBatch, DtBatcher, StoreError, TrajectoryStore};
use crate::zoo::checkpoint::{self, CARD_FORMAT, CARD_VERSION, Card, CheckpointError};
use crate::zoo::{Entry, TrainingFigures, Variant};
use crate::{fault, interrupt};
use burn::data::dataloader::batcher::Batcher;
use burn::grad_clipping::GradientClippingConfig;
use burn::module::Module;
use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::Device;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum TrainError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Checkpoint(CheckpointError),
    /// A write that failed for want of room or permission; the last checkpoint is whole,
    /// and `resume` says whether there is one (then `--resume` goes on from it; else the
    /// same command starts the run again).
    #[error("{disk}{}", if *resume { " (add --resume: it goes on from the last checkpoint)" } else { "" })]
    Disk { disk: DiskError, resume: bool },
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
    let problem = e.to_string();
    match Trouble::of_message(&problem) {
        Some(trouble) => TrainError::Disk {
            disk: DiskError::new(path, trouble),
            resume: false,
        },
        None => TrainError::Io {
            path: path.to_path_buf(),
            problem,
        },
    }
}

impl From<CheckpointError> for TrainError {
    fn from(e: CheckpointError) -> TrainError {
        match Trouble::of_message(&e.problem) {
            Some(trouble) => TrainError::Disk {
                disk: DiskError::new(&e.path, trouble),
                resume: false,
            },
            None => TrainError::Checkpoint(e),
        }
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
    /// Where a new run starts (a resumed one goes on from its own checkpoint).
    pub origin: Origin,
}

/// Where a new run's training starts.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Origin {
    /// New weights.
    #[default]
    Scratch,
    /// Another checkpoint's weights (same model shape), at step 0 with a new optimiser.
    Weights(PathBuf),
    /// Another run's checkpoint as it stood: weights, optimiser and step, so the
    /// learning rate and the data order go on as that run's would. The variant may read
    /// its data otherwise (an ablation that shares the first steps); its model,
    /// optimiser, batch, steps and seed must be that run's.
    Branch(PathBuf),
}

impl Origin {
    fn weights(&self) -> Option<String> {
        match self {
            Origin::Weights(dir) => Some(dir.display().to_string()),
            _ => None,
        }
    }

    fn branch(&self) -> Option<String> {
        match self {
            Origin::Branch(dir) => Some(dir.display().to_string()),
            _ => None,
        }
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

impl RunState {
    /// The state a branch starts from: the parent's step and time, its own log and best.
    fn branched(self) -> RunState {
        RunState {
            best_val_loss: None,
            best_step: None,
            log_bytes: 0,
            ..self
        }
    }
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

impl Window {
    /// One optimiser step's loss, correct predictions and real steps.
    fn add(&mut self, loss: f64, correct: i64, steps: usize) {
        self.loss += loss;
        self.correct += correct;
        self.steps += steps;
        self.n += 1;
    }

    /// The log's training line for the window that ends at `step` and lasted `took`.
    fn line(&self, step: usize, lr: f64, batch: usize, took: Duration, seconds: f64) -> LogLine {
        LogLine::Train {
            step,
            loss: self.loss / self.n as f64,
            accuracy: self.correct as f64 / self.steps.max(1) as f64,
            lr,
            samples_per_s: (self.n * batch) as f64 / took.as_secs_f64().max(1e-9),
            seconds,
        }
    }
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

/// Steps of `chunks` that are not padding.
fn real_steps(chunks: &[Chunk]) -> usize {
    chunks
        .iter()
        .map(|c| c.mask.iter().filter(|&&m| m).count())
        .sum()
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

impl TrainSummary {
    /// The zoo's entry for this finished run, registered as `name`.
    pub fn zoo_entry(&self, name: &str, card: &Card) -> Entry {
        let summary = self;
        let training = TrainingFigures {
            backend: summary.backend.clone(),
            batch_size: summary.batch_size,
            steps: summary.steps,
            initial_loss: summary.initial_loss,
            final_loss: summary.final_loss,
            final_val_loss: summary.final_val_loss,
            final_val_accuracy: summary.final_val_accuracy,
            best_val_loss: summary.best_val_loss,
            best_step: summary.best_step,
            samples_per_s: summary.samples_per_s,
            seconds: summary.seconds,
        };
        Entry {
            name: name.to_string(),
            variant: card.variant.name.clone(),
            path: summary.checkpoint.clone(),
            shipped: false,
            params: card.params,
            store: Some(card.store.clone()),
            store_fingerprint: card.store_fingerprint.clone(),
            data: None,
            training: Some(training),
            recommended: None,
            acting: BTreeMap::new(),
        }
    }
}

/// Makes the run's folder ready: the checkpoint `--resume` continues from, or a fresh
/// folder (an earlier run removed with `--force`, or one that stopped before its
/// first checkpoint).
fn prepare_run_dir(
    opts: &TrainOptions,
    snapshots: &Snapshots,
) -> Result<Option<PathBuf>, TrainError> {
    let ckpt_dir = opts.run_dir.join("checkpoint");
    if opts.run_dir.exists() && !opts.resume {
        let resumable = resumable(snapshots, &ckpt_dir)?.is_some();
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
        match resumable(snapshots, &ckpt_dir)? {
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
    Ok(from)
}

/// The model, the optimiser and the run's state at its start: from the checkpoint
/// `from` (which must be of this variant, store, mix and origin), or as the options'
/// [`Origin`] says.
fn start(
    opts: &TrainOptions,
    data: &TrainingData,
    from: Option<&Path>,
    device: &Device,
) -> Result<(DecisionTransformer, ModuleOptimizer, RunState), TrainError> {
    let v = &opts.variant;
    let Some(ckpt) = from else {
        return match &opts.origin {
            Origin::Scratch => Ok((
                DecisionTransformer::new(&v.model, device),
                optimizer(v),
                RunState::default(),
            )),
            Origin::Weights(dir) => Ok((
                checkpoint::load(dir, Some(v), device)?.0,
                optimizer(v),
                RunState::default(),
            )),
            Origin::Branch(dir) => {
                let (model, card, optim, state) = load_run(dir, v, device)?;
                same_data(&card, data).map_err(|what| branch_error(dir, &what))?;
                same_course(&card.variant, v).map_err(|what| branch_error(dir, &what))?;
                Ok((model, optim, state.branched()))
            }
        };
    };
    let (model, card, optim, state) = load_run(ckpt, v, device)?;
    let other = |what: &str| {
        Err(TrainError::Input(format!(
            "{}: the run was {what}; `--force` to start again",
            ckpt.display()
        )))
    };
    if card.variant != *v {
        return other(&variant_change(&card.variant, v));
    }
    if let Err(what) = same_data(&card, data) {
        return other(&what);
    }
    if card.init != opts.origin.weights() || card.branch != opts.origin.branch() {
        return other("started with another --init or --branch");
    }
    Ok((model, optim, state))
}

/// How the variant a run was started with differs from `v`, in the flags that would
/// make them one where a flag is all it is.
fn variant_change(was: &Variant, v: &Variant) -> String {
    let only = |f: fn(&mut Variant)| {
        let (mut a, mut b) = (was.clone(), v.clone());
        f(&mut a);
        f(&mut b);
        a == b
    };
    if was.steps != v.steps && only(|x| x.steps = 0) {
        format!("started for {} steps, not {} (--steps)", was.steps, v.steps)
    } else if was.seed != v.seed && only(|x| x.seed = 0) {
        format!("started with seed {}, not {} (--seed)", was.seed, v.seed)
    } else {
        format!("started with another `{}` variant", v.name)
    }
}

/// A checkpoint's weights, card, optimiser and run state.
fn load_run(
    ckpt: &Path,
    v: &Variant,
    device: &Device,
) -> Result<(DecisionTransformer, Card, ModuleOptimizer, RunState), TrainError> {
    let (model, card) = checkpoint::load(ckpt, Some(v), device)?;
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
    Ok((model, card, optim, state))
}

/// Whether the checkpoint was trained on this run's store and mix; what differs if not.
fn same_data(card: &Card, data: &TrainingData) -> Result<(), String> {
    if card.store_fingerprint != data.fingerprint {
        return Err(format!("trained on another store ({})", card.store));
    }
    if card.mix != data.mix.as_ref().map(|m| m.card.clone()) {
        return Err("started with another --mix".into());
    }
    Ok(())
}

/// Whether a branch of `parent` as `v` goes on along the same schedule and data order.
fn same_course(parent: &Variant, v: &Variant) -> Result<(), String> {
    let same = parent.optim == v.optim
        && (parent.batch_size, parent.steps, parent.seed) == (v.batch_size, v.steps, v.seed)
        && parent.validation == v.validation;
    match same {
        true => Ok(()),
        false => Err(format!(
            "trained as `{}`, whose optimiser, batch, steps, seed or validation share differ from `{}`'s",
            parent.name, v.name
        )),
    }
}

fn branch_error(dir: &Path, what: &str) -> TrainError {
    TrainError::Input(format!("{}: cannot branch from it: {what}", dir.display()))
}

/// The run's JSON-lines log, cut to the lines of the steps its checkpoint holds.
struct Log {
    file: std::fs::File,
    path: PathBuf,
}

impl Log {
    fn open(path: PathBuf, state: &RunState) -> Result<Log, TrainError> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| io(&path, e))?;
        file.set_len(state.log_bytes).map_err(|e| io(&path, e))?;
        Ok(Log { file, path })
    }

    /// Appends `line`; the log's length after it.
    fn write(&mut self, line: &LogLine) -> Result<u64, TrainError> {
        let text = serde_json::to_string(line).map_err(|e| io(&self.path, e))?;
        writeln!(self.file, "{text}").map_err(|e| io(&self.path, e))?;
        self.file.flush().map_err(|e| io(&self.path, e))?;
        self.file
            .metadata()
            .map(|m| m.len())
            .map_err(|e| io(&self.path, e))
    }
}

/// The progress bar of a run of `total` steps, at `at`.
fn progress(show: bool, total: usize, at: usize) -> ProgressBar {
    let bar = if show {
        ProgressBar::new(total as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} train {bar:30} {pos}/{len} steps  {msg}  [{elapsed_precise} < {eta_precise}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(at as u64);
    bar
}

/// A run in progress: what it reads, where it writes, where it stands.
struct Session<'a> {
    opts: &'a TrainOptions,
    data: &'a TrainingData,
    snapshots: Snapshots,
    log: Log,
    state: RunState,
    params: usize,
    /// The device without autodiff, for validation.
    plain: Device,
    bar: ProgressBar,
    started: Instant,
    seconds_before: f64,
    window_start: Instant,
}

impl Session<'_> {
    /// The card of the model at `step`.
    fn card(&self, step: usize) -> Card {
        Card {
            format: CARD_FORMAT.into(),
            version: CARD_VERSION,
            variant: self.opts.variant.clone(),
            params: self.params,
            step,
            store: self.opts.db.display().to_string(),
            store_fingerprint: self.data.fingerprint.clone(),
            mix: self.data.mix.as_ref().map(|m| m.card.clone()),
            init: self.opts.origin.weights(),
            branch: self.opts.origin.branch(),
        }
    }

    /// Seconds trained, this invocation's and the ones before.
    fn seconds(&self) -> f64 {
        self.seconds_before + self.started.elapsed().as_secs_f64()
    }

    /// Logs the window of training steps that ends at `done`.
    fn log_window(&mut self, done: usize, lr: f64) -> Result<(), TrainError> {
        let w = std::mem::take(&mut self.state.window);
        let took = self.window_start.elapsed();
        let line = w.line(done, lr, self.opts.variant.batch_size, took, self.seconds());
        if let LogLine::Train {
            loss,
            samples_per_s,
            ..
        } = &line
        {
            self.state.last_loss = Some(*loss);
            self.bar
                .set_message(format!("loss {loss:.4}  {samples_per_s:.0} samples/s"));
        }
        self.state.log_bytes = self.log.write(&line)?;
        self.window_start = Instant::now();
        Ok(())
    }

    /// Validates the model at `done`, and keeps it in `RUN/best` if it is the best yet.
    fn validate(&mut self, model: &DecisionTransformer, done: usize) -> Result<(), TrainError> {
        let v = &self.opts.variant;
        let plain_model = model.valid();
        let (loss, accuracy) = evaluate(
            &plain_model,
            &self.data.val,
            v.batch_size,
            v.eval_chunks,
            &self.plain,
        )?;
        self.state.last_val = Some((loss, accuracy));
        let line = LogLine::Validation {
            step: done,
            loss,
            accuracy,
            seconds: self.seconds(),
        };
        self.state.log_bytes = self.log.write(&line)?;
        if self.state.best_val_loss.is_none_or(|b| loss < b) {
            self.state.best_val_loss = Some(loss);
            self.state.best_step = Some(done);
            let best = self.opts.run_dir.join("best");
            checkpoint::save(&best, &plain_model, &self.card(done))?;
        }
        self.window_start = Instant::now();
        Ok(())
    }

    /// Checkpoints the run at `done` (a new generation: see [`checkpoint_all`]).
    fn checkpoint(
        &mut self,
        model: &DecisionTransformer,
        optim: &ModuleOptimizer,
        done: usize,
    ) -> Result<(), TrainError> {
        self.state.step = done;
        self.state.seconds = self.seconds();
        let card = self.card(done);
        checkpoint_all(&self.snapshots, model, optim, &card, &self.state)?;
        self.draw_curves();
        self.window_start = Instant::now();
        Ok(())
    }

    /// Redraws `RUN/curves.svg` from the log so far. A figure that cannot be drawn
    /// does not stop the training: it says so and goes on.
    fn draw_curves(&self) {
        let dir = &self.opts.run_dir;
        let label = dir
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let drawn = super::curves::Curve::read(&label, dir).and_then(|c| {
            let title = format!("training {label} ({})", self.opts.variant.name);
            super::curves::write(&dir.join(super::curves::FILE), &title, &[c])
        });
        if let Err(e) = drawn {
            self.bar
                .suspend(|| eprintln!("warning: training curves not drawn: {e}"));
        }
    }
}

/// Trains `opts.variant` on `opts.db`; returns the summary and leaves the final model
/// in `RUN/final` (and the best by validation loss in `RUN/best`).
pub fn train(opts: &TrainOptions) -> Result<TrainSummary, TrainError> {
    run(opts).map_err(|e| match e {
        TrainError::Disk { disk, .. } => {
            let ckpt_dir = opts.run_dir.join("checkpoint");
            let snapshots = Snapshots::new(ckpt_dir.clone());
            let resume = matches!(resumable(&snapshots, &ckpt_dir), Ok(Some(_)));
            TrainError::Disk { disk, resume }
        }
        e => e,
    })
}

fn run(opts: &TrainOptions) -> Result<TrainSummary, TrainError> {
    let v = &opts.variant;
    let data = TrainingData::open(&opts.variant, &opts.db, opts.mix.as_ref())?;
    let plain = opts.backend.device().map_err(TrainError::Input)?;
    let device = plain.clone().autodiff();
    let snapshots = Snapshots::new(opts.run_dir.join("checkpoint"));
    let from = prepare_run_dir(opts, &snapshots)?;
    device.seed(v.seed);
    let (mut model, mut optim, state) = start(opts, &data, from.as_deref(), &device)?;
    let (total, start_step) = (v.steps, state.step);
    let mut s = Session {
        opts,
        data: &data,
        snapshots,
        log: Log::open(opts.run_dir.join("log.jsonl"), &state)?,
        params: model.num_params(),
        plain,
        bar: progress(opts.progress, total, start_step),
        started: Instant::now(),
        seconds_before: state.seconds,
        window_start: Instant::now(),
        state,
    };
    let mut order = BatchOrder::default();
    const LOG_EVERY: usize = 10;
    for step in start_step..total {
        let chunks = data.batch(v, step, &mut order)?;
        let real = real_steps(&chunks);
        let (inp, mask) = input(DtBatcher.batch(chunks, &device));
        let (loss, correct) = model.loss(inp, mask);
        let loss_value = f64::from(loss.clone().into_scalar::<f32>());
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        let lr = v.optim.lr_at(step, total);
        model = optim.step(lr, model, grads);
        s.state.initial_loss.get_or_insert(loss_value);
        let correct = correct.into_scalar::<i64>();
        s.state.window.add(loss_value, correct, real);
        let done = step + 1;
        s.bar.set_position(done as u64);
        if done % LOG_EVERY == 0 || done == total {
            s.log_window(done, lr)?;
        }
        if (done % v.eval_every == 0 || done == total) && !data.val.is_empty() {
            s.validate(&model, done)?;
        }
        let stop = interrupt::requested();
        if done % v.checkpoint_every == 0 || done == total || stop {
            s.checkpoint(&model, &optim, done)?;
        }
        if stop && done < total {
            s.bar.finish_and_clear();
            return Err(TrainError::Interrupted { step: done });
        }
        fault::point("train:step");
    }
    s.bar.finish_and_clear();
    s.draw_curves();
    let final_dir = opts.run_dir.join("final");
    checkpoint::save(&final_dir, &model.valid(), &s.card(total))?;
    let steps_run = total - start_step;
    // The run's time at its checkpoint of the last step: the same whether this
    // invocation trained or found the run done (resumed to register it again).
    let seconds = s.state.seconds;
    Ok(summary(&s, steps_run, seconds, final_dir))
}

/// What the run did.
fn summary(s: &Session<'_>, steps_run: usize, seconds: f64, checkpoint: PathBuf) -> TrainSummary {
    let (opts, data, state, params) = (s.opts, s.data, &s.state, s.params);
    let v = &opts.variant;
    TrainSummary {
        model: opts
            .run_dir
            .file_name()
            .map_or_else(|| v.name.clone(), |n| n.to_string_lossy().into_owned()),
        variant: v.name.clone(),
        backend: opts.backend.to_string(),
        steps: v.steps,
        steps_run,
        batch_size: v.batch_size,
        params,
        initial_loss: state.initial_loss.unwrap_or(f64::NAN),
        final_loss: state.last_loss.unwrap_or(f64::NAN),
        final_val_loss: state.last_val.map(|x| x.0),
        final_val_accuracy: state.last_val.map(|x| x.1),
        best_val_loss: state.best_val_loss,
        best_step: state.best_step,
        // Over the whole run, every invocation: a resumed run (or one resumed when
        // already done, to register it again) keeps the rate it trained at.
        samples_per_s: (v.steps * v.batch_size) as f64 / seconds.max(1e-9),
        seconds,
        train_chunks: data.train.len(),
        val_chunks: data.val.len(),
        mix_chunks: data.mix.as_ref().map(|m| m.store.len()),
        mix_per_batch: data.mix.as_ref().map(|m| m.take),
        peak_rss_mb: crate::memory::peak_rss_mb(),
        checkpoint,
        store: opts.db.clone(),
        store_fingerprint: data.fingerprint.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A write that fails for want of room becomes a disk error (burn's recorder gives
    /// its I/O error as text), and its words say `--resume` only where a checkpoint is.
    #[test]
    fn a_full_disk_is_told_apart_and_says_how_to_go_on() {
        let path = Path::new("data/runs/train/m/checkpoint/step-1/model.bpk.tmp");
        let full = io(
            path,
            format!("recorder: {}", std::io::Error::from_raw_os_error(28)),
        );
        let TrainError::Disk { disk, resume } = full else {
            panic!("{full:?}");
        };
        assert_eq!(disk.trouble, Trouble::Full);
        assert!(!resume);
        let other = io(path, std::io::Error::from_raw_os_error(2));
        assert!(matches!(other, TrainError::Io { .. }), "{other:?}");
        let with = |resume| {
            TrainError::Disk {
                disk: disk.clone(),
                resume,
            }
            .to_string()
        };
        assert!(with(true).contains("--resume") && !with(false).contains("--resume"));
    }
}
