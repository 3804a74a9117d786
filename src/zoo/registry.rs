//! Reading, merging and writing the two registry files.

use crate::acting::{PAPER, Preset};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ZooError {
    #[error("{}: {problem}", path.display())]
    File { path: PathBuf, problem: String },
    #[error("no model `{name}` in the zoo (known: {known})")]
    Unknown { name: String, known: String },
    #[error("model `{model}` has no acting preset `{name}` (its presets: {known})")]
    UnknownPreset {
        model: String,
        name: String,
        known: String,
    },
    #[error("`{0}` is a shipped model: it comes inside dtzoo itself and is not removed")]
    Shipped(String),
}

fn file(path: &Path, problem: impl ToString) -> ZooError {
    ZooError::File {
        path: path.to_path_buf(),
        problem: problem.to_string(),
    }
}

/// One checkpoint of the zoo.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    pub name: String,
    pub variant: String,
    /// The checkpoint folder (card.json + model.bpk); relative paths are relative to
    /// the registry file's folder.
    pub path: PathBuf,
    #[serde(default)]
    pub shipped: bool,
    pub params: usize,
    /// The store it was trained on, where it was trained here (a path of that machine).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub store: Option<String>,
    pub store_fingerprint: String,
    /// How that store is made again: the recipe and the expert collected with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data: Option<DataSource>,
    /// How it trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training: Option<TrainingFigures>,
    /// The preset `dtzoo eval --model NAME` plays with no `--acting` (the paper's
    /// agents where the card names none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recommended: Option<String>,
    /// Named acting options, each with the figures measured with it; `paper` is
    /// there whether listed or not.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub acting: BTreeMap<String, Preset>,
}

/// How a model trained: the backend, the schedule, the losses and the speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingFigures {
    pub backend: String,
    pub batch_size: usize,
    pub steps: usize,
    pub initial_loss: f64,
    pub final_loss: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_val_loss: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_val_accuracy: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_val_loss: Option<f64>,
    /// The step of the best validation loss.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_step: Option<usize>,
    pub samples_per_s: f64,
    pub seconds: f64,
}

/// The recipe and expert a store is collected from: `dtzoo collect --recipe R --expert E`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataSource {
    pub recipe: String,
    pub expert: String,
}

impl Entry {
    /// The commands that make this model again from nothing, where its card says how
    /// its data was collected.
    pub fn reproduce(&self) -> Option<String> {
        let d = self.data.as_ref()?;
        let backend = self.training.as_ref().map(|t| &t.backend);
        let backend = backend
            .map(|b| format!(" --backend {b}"))
            .unwrap_or_default();
        Some(format!(
            "dtzoo collect --recipe {} --expert {} && dtzoo train --variant {}{backend}",
            d.recipe, d.expert, self.variant
        ))
    }

    /// The name of the preset played with no `--acting`.
    pub fn default_preset(&self) -> &str {
        self.recommended.as_deref().unwrap_or(PAPER)
    }

    /// The presets, `paper` among them.
    pub fn presets(&self) -> BTreeMap<String, Preset> {
        let mut all = self.acting.clone();
        all.entry(PAPER.to_string()).or_insert_with(Preset::paper);
        all
    }

    /// The preset called `name`.
    pub fn preset(&self, name: &str) -> Result<Preset, ZooError> {
        let mut all = self.presets();
        all.remove(name).ok_or_else(|| ZooError::UnknownPreset {
            model: self.name.clone(),
            name: name.to_string(),
            known: all.keys().cloned().collect::<Vec<_>>().join(", "),
        })
    }

    /// `other`'s presets (without their figures, which were measured on `other`) and
    /// its recommendation, for a model trained here.
    pub fn take_presets(&mut self, other: &Entry) {
        self.acting = other
            .acting
            .iter()
            .map(|(k, p)| {
                let about = format!("{} (from `{}`)", p.about, other.name);
                (
                    k.clone(),
                    Preset {
                        about,
                        options: p.options.clone(),
                        eval: BTreeMap::new(),
                    },
                )
            })
            .collect();
        self.recommended = other.recommended.clone();
    }
}

#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RegistryFile {
    #[serde(default, rename = "model")]
    models: Vec<Entry>,
}

fn read_file(path: &Path, shipped: bool) -> Result<Vec<Entry>, ZooError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(|e| file(path, e))?;
    let mut entries = parse(&text, path)?;
    for e in &mut entries {
        e.shipped = shipped;
    }
    Ok(entries)
}

/// A registry file's text (`path` names it in errors, and its folder is where
/// relative model paths start): every entry with a default preset that resolves and
/// acting options that pass their check.
pub fn parse(text: &str, path: &Path) -> Result<Vec<Entry>, ZooError> {
    let f: RegistryFile =
        toml::from_str(text).map_err(|e| file(path, crate::toml_error::describe(text, &e)))?;
    for m in &f.models {
        m.preset(m.default_preset()).map_err(|e| file(path, e))?;
        for (name, p) in &m.acting {
            p.options
                .check()
                .map_err(|e| file(path, format!("model `{}`, preset `{name}`: {e}", m.name)))?;
        }
    }
    let base = path.parent().unwrap_or(Path::new("."));
    Ok(f.models
        .into_iter()
        .map(|mut e| {
            if e.path.is_relative() {
                e.path = normalise(&base.join(&e.path));
            }
            e
        })
        .collect())
}

/// `a/b/../c` → `a/c`, without touching the file system.
fn normalise(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            std::path::Component::ParentDir if out.file_name().is_some() => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// Both registry files, merged.
#[derive(Debug)]
pub struct Registry {
    data_file: PathBuf,
    shipped: Vec<Entry>,
    trained: Vec<Entry>,
}

impl Registry {
    /// `zoo_dir/registry.toml` (shipped) and `data_dir/zoo/registry.toml` (trained).
    pub fn open(zoo_dir: &Path, data_dir: &Path) -> Result<Registry, ZooError> {
        let shipped_file = zoo_dir.join("registry.toml");
        let data_file = data_dir.join("zoo").join("registry.toml");
        let shipped = read_file(&shipped_file, true)?;
        let trained = read_file(&data_file, false)?;
        Ok(Registry {
            data_file,
            shipped,
            trained,
        })
    }

    /// Shipped models first, then trained ones, each by name.
    pub fn entries(&self) -> Vec<&Entry> {
        let mut s: Vec<&Entry> = self.shipped.iter().collect();
        s.sort_by(|a, b| a.name.cmp(&b.name));
        let mut t: Vec<&Entry> = self
            .trained
            .iter()
            .filter(|e| !self.shipped.iter().any(|s| s.name == e.name))
            .collect();
        t.sort_by(|a, b| a.name.cmp(&b.name));
        s.extend(t);
        s
    }

    pub fn get(&self, name: &str) -> Result<&Entry, ZooError> {
        self.shipped
            .iter()
            .chain(&self.trained)
            .find(|e| e.name == name)
            .ok_or_else(|| self.unknown(name))
    }

    fn unknown(&self, name: &str) -> ZooError {
        let known: Vec<&str> = self.entries().iter().map(|e| e.name.as_str()).collect();
        ZooError::Unknown {
            name: name.to_string(),
            known: known.join(", "),
        }
    }

    /// Whether `name` is taken by a shipped model.
    pub fn is_shipped(&self, name: &str) -> bool {
        self.shipped.iter().any(|e| e.name == name)
    }

    /// Reads the data registry again: a training that ran for an hour must not write
    /// back the registry it read at its start over what other commands did since.
    fn reload(&mut self) -> Result<(), ZooError> {
        self.trained = read_file(&self.data_file, false)?;
        Ok(())
    }

    /// Adds or replaces a trained entry, and writes the data registry.
    pub fn put(&mut self, entry: Entry) -> Result<(), ZooError> {
        if self.is_shipped(&entry.name) {
            return Err(ZooError::Shipped(entry.name));
        }
        self.reload()?;
        self.trained.retain(|e| e.name != entry.name);
        self.trained.push(entry);
        self.write()
    }

    /// Removes a trained entry (and returns it); the caller deletes its files.
    pub fn remove(&mut self, name: &str) -> Result<Entry, ZooError> {
        if self.is_shipped(name) {
            return Err(ZooError::Shipped(name.to_string()));
        }
        self.reload()?;
        let i = self
            .trained
            .iter()
            .position(|e| e.name == name)
            .ok_or_else(|| self.unknown(name))?;
        let e = self.trained.remove(i);
        self.write()?;
        Ok(e)
    }

    fn write(&self) -> Result<(), ZooError> {
        let path = &self.data_file;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| file(dir, e))?;
        }
        let mut models = self.trained.clone();
        models.sort_by(|a, b| a.name.cmp(&b.name));
        // Paths relative to the registry's folder, so the data folder can move.
        let base = path.parent().unwrap_or(Path::new("."));
        for m in &mut models {
            if let Ok(rest) = m.path.strip_prefix(base) {
                m.path = rest.to_path_buf();
            } else if let Some(rest) = base.parent().and_then(|up| m.path.strip_prefix(up).ok()) {
                m.path = Path::new("..").join(rest);
            }
        }
        let text = toml::to_string_pretty(&RegistryFile { models }).map_err(|e| file(path, e))?;
        let tmp = path.with_extension("toml.tmp");
        std::fs::write(
            &tmp,
            format!("# Models trained here (`dtzoo train`); `dtzoo zoo list` shows them.\n{text}"),
        )
        .map_err(|e| file(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| file(path, e))
    }
}
