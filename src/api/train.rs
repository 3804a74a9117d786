//! Training a variant into the zoo: the variant, the store and the model's name
//! resolved against the workspace, the run trained (fresh or resumed), the model
//! registered.

use super::{ApiError, Workspace};
use crate::store::StoreError;
use crate::train::{self, Backend, Mix, Origin, TrainError, TrainOptions, TrainSummary};
use crate::zoo::{Registry, Variant, checkpoint};
use std::path::{Path, PathBuf};

/// A variant as a request names it: a file, or a name of the zoo's variants.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VariantRef {
    File(PathBuf),
    Named(String),
}

impl VariantRef {
    /// A `.toml` path names a file; anything else a variant of the zoo.
    pub fn parse(text: &str) -> VariantRef {
        if text.ends_with(".toml") {
            VariantRef::File(PathBuf::from(text))
        } else {
            VariantRef::Named(text.to_string())
        }
    }
}

/// Where a training starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TrainStart {
    /// A new run; refused if one of this name exists.
    #[default]
    Fresh,
    /// The run's last checkpoint.
    Resume,
    /// A new run in place of an existing one.
    Restart,
}

/// What to train.
#[derive(Debug, Clone)]
pub struct TrainRequest {
    pub variant: VariantRef,
    /// The store [default: the workspace's store of the variant's recipe].
    pub db: Option<PathBuf>,
    /// Steps and seed instead of the variant's.
    pub steps: Option<usize>,
    pub seed: Option<u64>,
    /// The model's name in the zoo [default: the variant's, `-trained` after a
    /// shipped model's].
    pub name: Option<String>,
    pub backend: Backend,
    pub start: TrainStart,
    /// A second store mixed into every batch.
    pub mix: Option<Mix>,
    /// Where a new run starts: new weights, a zoo model's (or checkpoint folder's), or
    /// another run's checkpoint as it stood.
    pub origin: OriginRef,
    /// A zoo model whose acting presets the trained one gets.
    pub acting_from: Option<String>,
    /// Show a progress bar on the terminal.
    pub progress: bool,
}

/// Where a new run starts, as the user names it.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum OriginRef {
    #[default]
    Scratch,
    /// A zoo model or a checkpoint folder whose weights it starts from (`--init`).
    Weights(String),
    /// A checkpoint folder of another run it goes on from (`--branch`).
    Branch(PathBuf),
}

/// A trained, registered model.
#[derive(Debug)]
pub struct Trained {
    pub name: String,
    pub summary: TrainSummary,
    /// Said when the name was chosen for the user (a shipped model's variant).
    pub note: Option<String>,
}

/// Trains `request` and registers the model in the workspace's zoo.
pub fn train(workspace: &Workspace, request: &TrainRequest) -> Result<Trained, ApiError> {
    let zoo = workspace
        .zoo_dir()
        .map_err(|e| workspace.unpack_failure(e))?;
    let variant = variant(request, &zoo)?;
    let mut registry = Registry::open(&zoo, &workspace.data).map_err(ApiError::request)?;
    let (name, note) = model_name(request, &variant, &registry)?;
    let db = request
        .db
        .clone()
        .unwrap_or_else(|| workspace.store(&variant.recipe));
    if !db.is_file() {
        return Err(ApiError::request(format!(
            "{}: no such store (make it with `dtzoo collect --recipe datasets/{}.toml --expert lacam`)",
            db.display(),
            variant.recipe
        )));
    }
    if let Some(m) = &request.mix
        && !m.db.is_file()
    {
        return Err(ApiError::request(format!(
            "{}: no such store",
            m.db.display()
        )));
    }
    let origin = match &request.origin {
        OriginRef::Scratch => Origin::Scratch,
        OriginRef::Weights(m) if Path::new(m).is_dir() => Origin::Weights(PathBuf::from(m)),
        OriginRef::Weights(m) => {
            Origin::Weights(registry.get(m).map_err(ApiError::request)?.path.clone())
        }
        OriginRef::Branch(dir) if dir.is_dir() => Origin::Branch(dir.clone()),
        OriginRef::Branch(dir) => {
            return Err(ApiError::request(format!(
                "{}: no such checkpoint folder",
                dir.display()
            )));
        }
    };
    let presets = match &request.acting_from {
        Some(m) => Some(registry.get(m).map_err(ApiError::request)?.clone()),
        None => None,
    };
    let options = TrainOptions {
        variant,
        db,
        mix: request.mix.clone(),
        origin,
        run_dir: workspace.training_run(&name),
        backend: request.backend,
        resume: request.start == TrainStart::Resume,
        force: request.start == TrainStart::Restart,
        progress: request.progress,
    };
    let summary = train::train(&options).map_err(|e| failure(e, &name))?;
    let card = checkpoint::read_card(&summary.checkpoint).map_err(ApiError::work)?;
    let mut entry = summary.zoo_entry(&name, &card);
    if let Some(other) = &presets {
        entry.take_presets(other);
    }
    registry.put(entry).map_err(ApiError::work)?;
    Ok(Trained {
        name,
        summary,
        note,
    })
}

/// The variant the request names, with its steps and seed.
fn variant(request: &TrainRequest, zoo: &Path) -> Result<Variant, ApiError> {
    let mut variant = match &request.variant {
        VariantRef::File(path) => Variant::read(path),
        VariantRef::Named(name) => Variant::find(&zoo.join("variants"), name),
    }
    .map_err(ApiError::request)?;
    if let Some(steps) = request.steps {
        if steps == 0 {
            return Err(ApiError::request("--steps must be positive"));
        }
        variant.steps = steps;
    }
    if let Some(seed) = request.seed {
        variant.seed = seed;
    }
    Ok(variant)
}

/// The model's name in the zoo, and a note where it was chosen for the user.
fn model_name(
    request: &TrainRequest,
    variant: &Variant,
    registry: &Registry,
) -> Result<(String, Option<String>), ApiError> {
    let (name, note) = match &request.name {
        Some(name) => (name.clone(), None),
        // A variant that is also a shipped model's name (small) trains as NAME-trained.
        None if registry.is_shipped(&variant.name) => {
            let n = format!("{}-trained", variant.name);
            let note = format!(
                "`{}` is a shipped model; this one is registered as `{n}` (--name to choose)",
                variant.name
            );
            (n, Some(note))
        }
        None => (variant.name.clone(), None),
    };
    let allowed = |c: char| c.is_ascii_alphanumeric() || "-_.".contains(c);
    if name.is_empty() || !name.chars().all(allowed) {
        return Err(ApiError::request(format!(
            "--name `{name}`: use letters, digits, '-', '_' and '.'"
        )));
    }
    if registry.is_shipped(&name) {
        return Err(ApiError::request(format!(
            "`{name}` is a shipped model's name: pick another with --name"
        )));
    }
    Ok((name, note))
}

/// A training's failure by its kind.
fn failure(e: TrainError, name: &str) -> ApiError {
    match e {
        TrainError::Interrupted { step } => ApiError::Interrupted {
            what: super::Stopped::Training {
                name: name.to_string(),
                step,
            },
        },
        TrainError::Io { .. } | TrainError::Store(StoreError::Sqlite { .. }) => ApiError::work(e),
        // A full disk or a read-only folder is the machine's state: exit 2, as for
        // every command, with what to do.
        e @ TrainError::Disk { .. } => ApiError::request(e),
        e => ApiError::request(e),
    }
}
