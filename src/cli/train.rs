//! `dtzoo train`

use super::zoo::ZooFolder;
use super::{Failure, Output, failure, output};
use crate::api::{self, OriginRef, TrainRequest, TrainStart, VariantRef};
use crate::train::{Backend, Mix};
use clap::Args;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// A variant of zoo/variants (base, bonus, linear, tiny, small, ...) or a .toml file.
    #[arg(long)]
    variant: String,
    /// Store to train on [default: DATA_DIR/stores/RECIPE.db, RECIPE from the variant].
    #[arg(long)]
    db: Option<PathBuf>,
    /// Training steps, instead of the variant's.
    #[arg(long)]
    steps: Option<usize>,
    /// The seed of the weights' start and of the data's order, instead of the
    /// variant's: a second seed of a comparison, everything else equal.
    #[arg(long)]
    seed: Option<u64>,
    /// The model's name in the zoo [default: the variant's name].
    #[arg(long)]
    name: Option<String>,
    /// flex (pure-Rust CPU), tch / tch-cuda (LibTorch; --features tch), cuda (--features cuda).
    #[arg(long, default_value = "flex")]
    backend: Backend,
    /// Continue the run from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Start the run again if one of this name exists.
    #[arg(long)]
    force: bool,
    /// Mix a second store into every batch: relabelled states (`collect --from-run`).
    #[arg(long, value_name = "STORE")]
    mix: Option<PathBuf>,
    /// The share of each batch drawn from --mix.
    #[arg(long, requires = "mix", default_value_t = 0.25, value_name = "R")]
    mix_ratio: f64,
    /// Start from a model's weights (a zoo name or a checkpoint folder; same model shape)
    /// instead of from scratch: a DAgger round fine-tunes the last round's model.
    #[arg(long, value_name = "MODEL")]
    init: Option<String>,
    /// Go on from another run's checkpoint as it stood (weights, optimiser, step and so
    /// learning rate and data order) under this variant: an ablation that shares that
    /// run's first steps. Same model, optimiser, batch, steps and seed.
    #[arg(long, value_name = "CHECKPOINT", conflicts_with = "init")]
    branch: Option<PathBuf>,
    /// Give the trained model this zoo model's acting presets and its recommended one
    /// (without their figures, measured on the other model) [default: the paper's only].
    #[arg(long, value_name = "MODEL")]
    acting_from: Option<String>,
    /// Folder of variants.
    #[command(flatten)]
    zoo: ZooFolder,
    /// Print one JSON document: model, variant, steps, losses, samples/s, params, ...
    #[arg(long)]
    json: bool,
}

pub fn run(args: TrainArgs, data_dir: &Path) -> Result<Output, Failure> {
    let start = match (args.resume, args.force) {
        (true, _) => TrainStart::Resume,
        (false, true) => TrainStart::Restart,
        (false, false) => TrainStart::Fresh,
    };
    let request = TrainRequest {
        variant: VariantRef::parse(&args.variant),
        db: args.db.clone(),
        steps: args.steps,
        seed: args.seed,
        name: args.name.clone(),
        backend: args.backend,
        start,
        mix: args.mix.as_ref().map(|db| Mix {
            db: db.clone(),
            ratio: args.mix_ratio,
        }),
        origin: match (&args.init, &args.branch) {
            (Some(m), _) => OriginRef::Weights(m.clone()),
            (None, Some(dir)) => OriginRef::Branch(dir.clone()),
            (None, None) => OriginRef::Scratch,
        },
        acting_from: args.acting_from.clone(),
        progress: std::io::stderr().is_terminal(),
    };
    let trained =
        api::train(&args.zoo.workspace(data_dir), &request).map_err(|e| failure(e, data_dir))?;
    if let Some(note) = &trained.note {
        eprintln!("note: {note}");
    }
    let summary = trained.summary;
    output(args.json, &summary, || {
        let val = summary
            .final_val_loss
            .map_or("n/a".into(), |v| format!("{v:.4}"));
        format!(
            "trained `{}` (variant {}, {} parameters) for {} steps on {}\n  loss {:.4} -> {:.4}, validation {val}, {:.1} samples/s on {}\n  checkpoint {}",
            summary.model,
            summary.variant,
            summary.params,
            summary.steps,
            summary.store.display(),
            summary.initial_loss,
            summary.final_loss,
            summary.samples_per_s,
            summary.backend,
            summary.checkpoint.display()
        )
    })
}
