//! Variants (`zoo/variants/NAME.toml`): everything that makes one trained model differ
//! from another — encoder, reward scheme, context, size, optimiser, schedule, seed.

use crate::env::{ObsKind, OffGoalReturn, OnGoalReturn, RewardScheme};
use crate::model::ModelConfig;
use crate::store::{ChunkStarts, GoalWaitsKept};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
#[error("{}: {problem}", path.display())]
pub struct VariantError {
    pub path: PathBuf,
    pub problem: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimConfig {
    /// Peak learning rate (after warm-up).
    #[serde(default = "default_lr")]
    pub lr: f64,
    /// The cosine decay ends at `lr * min_lr_ratio`.
    #[serde(default = "default_min_lr_ratio")]
    pub min_lr_ratio: f64,
    #[serde(default = "default_warmup")]
    pub warmup_steps: usize,
    #[serde(default = "default_weight_decay")]
    pub weight_decay: f64,
    /// Gradients are scaled to at most this L2 norm.
    #[serde(default = "default_grad_clip")]
    pub grad_clip: f64,
}

fn default_lr() -> f64 {
    6e-4
}
fn default_min_lr_ratio() -> f64 {
    0.1
}
fn default_warmup() -> usize {
    100
}
fn default_weight_decay() -> f64 {
    0.1
}
fn default_grad_clip() -> f64 {
    1.0
}

impl Default for OptimConfig {
    fn default() -> Self {
        OptimConfig {
            lr: default_lr(),
            min_lr_ratio: default_min_lr_ratio(),
            warmup_steps: default_warmup(),
            weight_decay: default_weight_decay(),
            grad_clip: default_grad_clip(),
        }
    }
}

impl OptimConfig {
    /// Linear warm-up to `lr`, then cosine decay to `lr * min_lr_ratio` at `total`.
    pub fn lr_at(&self, step: usize, total: usize) -> f64 {
        if step < self.warmup_steps {
            return self.lr * (step + 1) as f64 / self.warmup_steps as f64;
        }
        let span = total.saturating_sub(self.warmup_steps).max(1);
        let progress = ((step - self.warmup_steps) as f64 / span as f64).min(1.0);
        let min = self.lr * self.min_lr_ratio;
        min + 0.5 * (self.lr - min) * (1.0 + (std::f64::consts::PI * progress).cos())
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// The recipe whose store it trains on by default (`data/stores/RECIPE.db`).
    #[serde(default = "default_recipe")]
    pub recipe: String,
    #[serde(default)]
    pub reward: RewardScheme,
    /// The returns-to-go it learns on its goal: `earned` (the data's) or `rest` (0).
    #[serde(default)]
    pub on_goal_return: OnGoalReturn,
    /// The returns-to-go it learns off its goal: `earned` (the data's) or
    /// `{ replan = R }` (what `--target replan --target-offset R` will tell it).
    #[serde(default)]
    pub off_goal_return: OffGoalReturn,
    /// The share of the steps waiting on the agent's goal that the loss learns from
    /// (in training, not validation; the mixed-in store too): 1 keeps them all.
    #[serde(default, skip_serializing_if = "GoalWaitsKept::is_all")]
    pub goal_waits_kept: GoalWaitsKept,
    /// Where its trajectories are cut into chunks in training: `aligned` (0, K, 2K…)
    /// or `shifted` (an offset of each trajectory's own), for a short memory.
    #[serde(default, skip_serializing_if = "ChunkStarts::is_aligned")]
    pub chunk_starts: ChunkStarts,
    /// How the store mixed into every batch (`train --mix`) is read, where it differs.
    #[serde(default, skip_serializing_if = "MixReading::is_same")]
    pub mix: MixReading,
    #[serde(default)]
    pub model: ModelConfig,
    #[serde(default)]
    pub optim: OptimConfig,
    #[serde(default = "default_batch")]
    pub batch_size: usize,
    #[serde(default = "default_steps")]
    pub steps: usize,
    #[serde(default)]
    pub seed: u64,
    /// Share of the store's instances held out for validation.
    #[serde(default = "default_validation")]
    pub validation: f64,
    /// Validation loss every this many steps (and at the end).
    #[serde(default = "default_eval_every")]
    pub eval_every: usize,
    /// Chunks read for one validation loss (at most; all when the split is smaller).
    #[serde(default = "default_eval_chunks")]
    pub eval_chunks: usize,
    /// A resumable checkpoint every this many steps (and at the end).
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: usize,
}

/// The return conventions of the mixed-in store, each the main store's when absent: the
/// preset's own episodes can be read with the returns their agents were told while
/// LaCAM's plans keep the returns they earned.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixReading {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub on_goal_return: Option<OnGoalReturn>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub off_goal_return: Option<OffGoalReturn>,
}

impl MixReading {
    /// Reads the mixed-in store as the main one.
    pub fn is_same(&self) -> bool {
        *self == MixReading::default()
    }
}

fn default_recipe() -> String {
    "small".into()
}
fn default_batch() -> usize {
    32
}
fn default_steps() -> usize {
    10_000
}
fn default_validation() -> f64 {
    0.1
}
fn default_eval_every() -> usize {
    500
}
fn default_eval_chunks() -> usize {
    512
}
fn default_checkpoint_every() -> usize {
    500
}

/// Variants extend at most this deep (deeper is taken for a cycle).
const MAX_EXTENDS: usize = 8;

/// The TOML table of the variant at `path`, its `extends` chain merged in.
fn extended_table(path: &Path, depth: usize) -> Result<toml::Table, VariantError> {
    let bad = |problem: String| VariantError {
        path: path.to_path_buf(),
        problem,
    };
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let mut table: toml::Table =
        toml::from_str(&text).map_err(|e| bad(crate::toml_error::describe(&text, &e)))?;
    let base = match table.remove("extends") {
        None => return Ok(table),
        Some(toml::Value::String(base)) => base,
        Some(other) => {
            return Err(bad(format!(
                "extends: the name of a variant in the same folder, not {other}"
            )));
        }
    };
    if !table.contains_key("name") {
        return Err(bad(
            "a variant that extends another names itself (`name`)".into()
        ));
    }
    if depth >= MAX_EXTENDS {
        return Err(bad(format!(
            "extends: a chain longer than {MAX_EXTENDS} (a cycle?)"
        )));
    }
    let base_path = path.with_file_name(format!("{base}.toml"));
    if !base_path.is_file() {
        return Err(bad(format!("extends: no variant `{base}` beside it")));
    }
    let mut merged = extended_table(&base_path, depth + 1)?;
    overlay(&mut merged, table);
    Ok(merged)
}

/// `over`'s values in place of `base`'s; tables in both are merged the same way.
fn overlay(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => overlay(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

impl Variant {
    /// What its agents observe: the paper's planes, or those and the derived ones.
    pub fn observation(&self) -> ObsKind {
        ObsKind::of_planes(self.model.planes).unwrap_or_default()
    }

    /// Reads `DIR/NAME.toml`, or the file itself when `name` is a path to one.
    pub fn find(dir: &Path, name: &str) -> Result<Variant, VariantError> {
        let path = if name.ends_with(".toml") {
            PathBuf::from(name)
        } else {
            dir.join(format!("{name}.toml"))
        };
        if !path.is_file() {
            let known = Variant::names(dir).join(", ");
            return Err(VariantError {
                path,
                problem: format!("no such variant (known: {known})"),
            });
        }
        Variant::read(&path)
    }

    /// Reads the variant at `path`; one that `extends = "BASE"` is `BASE.toml` of the
    /// same folder with its own values over the base's (tables merged key by key).
    pub fn read(path: &Path) -> Result<Variant, VariantError> {
        let bad = |problem: String| VariantError {
            path: path.to_path_buf(),
            problem,
        };
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        if !text.contains("extends") {
            return Variant::parse(&text, path);
        }
        let table = extended_table(path, 0)?;
        if !table.contains_key("name") {
            return Err(bad(
                "a variant that extends another names itself (`name`)".into()
            ));
        }
        let v: Variant = toml::Value::Table(table)
            .try_into()
            .map_err(|e| bad(format!("{e}")))?;
        v.check().map_err(bad)?;
        Ok(v)
    }

    /// Parses and checks a variant's text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Variant, VariantError> {
        let bad = |problem: String| VariantError {
            path: path.to_path_buf(),
            problem,
        };
        let v: Variant =
            toml::from_str(text).map_err(|e| bad(crate::toml_error::describe(text, &e)))?;
        v.check().map_err(bad)?;
        Ok(v)
    }

    /// The variants of `dir`, by name.
    pub fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| {
                e.path()
                    .file_stem()
                    .filter(|_| e.path().extension().is_some_and(|x| x == "toml"))
                    .map(|s| s.to_string_lossy().into_owned())
            })
            .collect();
        names.sort();
        names
    }

    pub fn check(&self) -> Result<(), String> {
        self.model.check()?;
        if ObsKind::of_planes(self.model.planes).is_none() {
            return Err(format!("no observation has {} planes", self.model.planes));
        }
        let o = &self.optim;
        let lr_ok = o.lr > 0.0 && o.lr.is_finite() && (0.0..=1.0).contains(&o.min_lr_ratio);
        if !lr_ok || o.weight_decay < 0.0 || o.grad_clip <= 0.0 {
            return Err(
                "optim: lr > 0, 0 <= min_lr_ratio <= 1, weight_decay >= 0, grad_clip > 0".into(),
            );
        }
        if self.batch_size == 0
            || self.steps == 0
            || self.eval_every == 0
            || self.checkpoint_every == 0
            || self.eval_chunks == 0
        {
            return Err(
                "batch_size, steps, eval_every, eval_chunks and checkpoint_every must be positive"
                    .into(),
            );
        }
        check_off_goal("off_goal_return", self.off_goal_return)?;
        if let Some(off) = self.mix.off_goal_return {
            check_off_goal("mix.off_goal_return", off)?;
        }
        if !(0.0..1.0).contains(&self.validation) {
            return Err(format!("validation {} is outside [0, 1)", self.validation));
        }
        Ok(())
    }
}

fn check_off_goal(field: &str, off: OffGoalReturn) -> Result<(), String> {
    match off {
        OffGoalReturn::Replan(r) if !r.is_finite() => {
            Err(format!("{field}: replan = {r} is not a number"))
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A variant that extends another is the base with its own values over it, tables
    /// merged key by key, through a chain; a cycle, a missing base or name is named.
    #[test]
    fn a_variant_extends_another_key_by_key() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, text: &str| {
            std::fs::write(dir.path().join(format!("{name}.toml")), text).unwrap()
        };
        write(
            "base",
            "name = \"base\"\nrecipe = \"small\"\nsteps = 100\n[model]\nd_model = 32\nheads = 2\n[optim]\nlr = 1e-3\n",
        );
        write(
            "child",
            "extends = \"base\"\nname = \"child\"\nsteps = 50\n[model]\nheads = 4\n",
        );
        write(
            "grandchild",
            "extends = \"child\"\nname = \"grandchild\"\n[optim]\nwarmup_steps = 7\n",
        );
        write(
            "full",
            "name = \"grandchild\"\nrecipe = \"small\"\nsteps = 50\n[model]\nd_model = 32\nheads = 4\n[optim]\nlr = 1e-3\nwarmup_steps = 7\n",
        );
        let read = |name: &str| Variant::find(dir.path(), name);
        assert_eq!(read("grandchild").unwrap(), read("full").unwrap());
        assert_eq!(read("child").unwrap().model.d_model, 32);
        write("a", "extends = \"b\"\nname = \"a\"\n");
        write("b", "extends = \"a\"\nname = \"b\"\n");
        assert!(read("a").unwrap_err().problem.contains("cycle"));
        write("orphan", "extends = \"nowhere\"\nname = \"orphan\"\n");
        assert!(
            read("orphan")
                .unwrap_err()
                .problem
                .contains("no variant `nowhere`")
        );
        write("nameless", "extends = \"base\"\nsteps = 3\n");
        assert!(
            read("nameless")
                .unwrap_err()
                .problem
                .contains("names itself")
        );
    }

    /// The model's plane counts are the simulator's kinds of observation.
    #[test]
    fn the_models_plane_counts_are_the_simulators_observations() {
        use crate::model::{HEURISTIC_PLANES, INTENT_PLANES, PAPER_PLANES};
        assert_eq!(ObsKind::Paper.planes(), PAPER_PLANES);
        assert_eq!(ObsKind::Heuristic.planes(), HEURISTIC_PLANES);
        assert_eq!(ObsKind::Intent.planes(), INTENT_PLANES);
        assert_eq!(ObsKind::of_planes(7), None);
    }

    #[test]
    fn the_schedule_warms_up_then_decays_to_its_floor() {
        let o = OptimConfig {
            lr: 1.0,
            min_lr_ratio: 0.1,
            warmup_steps: 10,
            ..OptimConfig::default()
        };
        assert!((o.lr_at(0, 100) - 0.1).abs() < 1e-12);
        assert!((o.lr_at(9, 100) - 1.0).abs() < 1e-12);
        assert!((o.lr_at(10, 100) - 1.0).abs() < 1e-12);
        assert!((o.lr_at(55, 100) - 0.55).abs() < 1e-12);
        assert!((o.lr_at(100, 100) - 0.1).abs() < 1e-12);
        assert!((o.lr_at(500, 100) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn shipped_variants_parse_and_bad_ones_say_why() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("zoo/variants");
        let names = Variant::names(&dir);
        assert!(names.len() >= 10, "{names:?}");
        for name in &names {
            let v = Variant::find(&dir, name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(&v.name, name);
        }
        let told = Variant::find(&dir, "medium-replan").unwrap();
        assert_eq!(told.off_goal_return, OffGoalReturn::Replan(5.0));
        assert_eq!(told.on_goal_return, OnGoalReturn::Rest);
        let earned = Variant::find(&dir, "medium-heuristic").unwrap();
        assert_eq!(earned.off_goal_return, OffGoalReturn::Earned);
        assert!(earned.mix.is_same());
        let own_told = Variant::find(&dir, "medium-told").unwrap();
        assert_eq!(own_told.off_goal_return, OffGoalReturn::Earned);
        assert_eq!(own_told.on_goal_return, OnGoalReturn::Earned);
        assert_eq!(
            own_told.mix.off_goal_return,
            Some(OffGoalReturn::Replan(5.0))
        );
        assert_eq!(own_told.mix.on_goal_return, Some(OnGoalReturn::Rest));
        let base = Variant::find(&dir, "base").unwrap();
        assert_eq!(
            base.model,
            ModelConfig::default(),
            "base is the paper's size"
        );
        assert_eq!(base.reward, RewardScheme::Standard);
        assert_eq!(
            Variant::find(&dir, "bonus").unwrap().reward,
            RewardScheme::Bonus
        );
        let err = Variant::find(&dir, "nope").unwrap_err().to_string();
        assert!(
            err.contains("no such variant") && err.contains("base"),
            "{err}"
        );
        let t = tempfile::tempdir().unwrap();
        for (text, problem) in [
            ("name = \"x\"\ncolour = 1\n", "unknown field"),
            (
                "name = \"x\"\n[model]\nd_model = 100\nheads = 8\n",
                "multiple of heads",
            ),
            ("name = \"x\"\nvalidation = 1.5\n", "validation"),
            ("name = \"x\"\nreward = \"gold\"\n", "unknown variant"),
            (
                "name = \"x\"\noff_goal_return = { replan = nan }\n",
                "not a number",
            ),
            (
                "name = \"x\"\noff_goal_return = \"told\"\n",
                "unknown variant",
            ),
            (
                "name = \"x\"\n[mix]\noff_goal_return = { replan = inf }\n",
                "mix.off_goal_return: replan = inf",
            ),
            ("name = \"x\"\n[mix]\nratio = 0.5\n", "unknown field"),
        ] {
            let p = t.path().join("v.toml");
            std::fs::write(&p, text).unwrap();
            let err = Variant::read(&p).unwrap_err().to_string();
            assert!(
                err.contains("v.toml") && err.contains(problem),
                "{text}: {err}"
            );
        }
    }
}
