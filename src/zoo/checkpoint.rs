//! A checkpoint on disk: a folder with the weights (`model.bpk`, burnpack) and a card
//! (`card.json`) that says which variant and model configuration they belong to, so
//! that loading checks before it reads tensors.

use super::variant::Variant;
use crate::model::DecisionTransformer;
use burn::module::Module;
use burn::tensor::Device;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

pub const CARD_FORMAT: &str = "dtzoo-checkpoint";
pub const CARD_VERSION: u32 = 1;
pub const MODEL_FILE: &str = "model.bpk";
pub const CARD_FILE: &str = "card.json";

#[derive(Debug, Error)]
#[error("{}: {problem}", path.display())]
pub struct CheckpointError {
    pub path: PathBuf,
    pub problem: String,
}

fn bad(path: &Path, problem: impl Into<String>) -> CheckpointError {
    CheckpointError {
        path: path.to_path_buf(),
        problem: problem.into(),
    }
}

/// What a checkpoint is, beside its weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Card {
    pub format: String,
    pub version: u32,
    /// The variant it was trained as (the whole of it, so the model can be rebuilt).
    pub variant: Variant,
    pub params: usize,
    /// Training steps done.
    pub step: usize,
    /// The store it was trained on: its file and fingerprint.
    pub store: String,
    pub store_fingerprint: String,
    /// A second store mixed into every batch (relabelled states), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mix: Option<MixCard>,
    /// The checkpoint whose weights training started from, if not from scratch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<String>,
    /// The checkpoint of another run this one branched from (`train --branch`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub branch: Option<String>,
}

/// The mixed-in store of a [`Card`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixCard {
    pub store: String,
    pub store_fingerprint: String,
    /// The share of each batch drawn from it.
    pub ratio: f64,
}

/// Writes weights and card into `dir` (created), replacing what was there only once
/// both are complete. The old card goes first and the new one comes last, so a kill
/// in between leaves a folder without a card (refused by name on loading, and written
/// again when a resumed training gets there), never weights beside another's card.
pub fn save(dir: &Path, model: &DecisionTransformer, card: &Card) -> Result<(), CheckpointError> {
    std::fs::create_dir_all(dir).map_err(|e| bad(dir, e.to_string()))?;
    let tmp_model = dir.join(format!("{MODEL_FILE}.tmp"));
    model
        .clone()
        .save_file(&tmp_model)
        .map_err(|e| bad(&tmp_model, e.to_string()))?;
    let tmp_card = dir.join(format!("{CARD_FILE}.tmp"));
    let text = serde_json::to_string_pretty(card).map_err(|e| bad(&tmp_card, e.to_string()))?;
    std::fs::write(&tmp_card, text).map_err(|e| bad(&tmp_card, e.to_string()))?;
    let card_path = dir.join(CARD_FILE);
    if card_path.exists() {
        std::fs::remove_file(&card_path).map_err(|e| bad(&card_path, e.to_string()))?;
    }
    std::fs::rename(&tmp_model, dir.join(MODEL_FILE)).map_err(|e| bad(dir, e.to_string()))?;
    crate::fault::point("card:weights");
    std::fs::rename(&tmp_card, &card_path).map_err(|e| bad(dir, e.to_string()))?;
    Ok(())
}

pub fn read_card(dir: &Path) -> Result<Card, CheckpointError> {
    let path = dir.join(CARD_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| bad(&path, e.to_string()))?;
    Card::parse(&text, &path)
}

impl Card {
    /// A card's text (`path` names it in errors): its format and version, a variant
    /// that passes its check, and a parameter count that its model has.
    pub fn parse(text: &str, path: &Path) -> Result<Card, CheckpointError> {
        let card: Card = serde_json::from_str(text)
            .map_err(|e| bad(path, format!("not a checkpoint card: {e}")))?;
        if card.format != CARD_FORMAT || card.version != CARD_VERSION {
            return Err(bad(
                path,
                format!(
                    "a {} v{} card; this dtzoo reads {CARD_FORMAT} v{CARD_VERSION}",
                    card.format, card.version
                ),
            ));
        }
        card.variant.check().map_err(|p| bad(path, p))?;
        let params = card.variant.model.params();
        if params != card.params as u128 {
            return Err(bad(
                path,
                format!(
                    "says {} parameters where its model has {params}",
                    card.params
                ),
            ));
        }
        Ok(card)
    }
}

/// Loads a checkpoint. With `expect`, refuses one whose model differs from that
/// variant's (another size, encoder or context).
pub fn load(
    dir: &Path,
    expect: Option<&Variant>,
    device: &Device,
) -> Result<(DecisionTransformer, Card), CheckpointError> {
    let card = read_card(dir)?;
    if let Some(v) = expect
        && v.model != card.variant.model
    {
        return Err(bad(
            dir,
            format!(
                "a checkpoint of variant `{}` whose model differs from variant `{}`'s",
                card.variant.name, v.name
            ),
        ));
    }
    let path = dir.join(MODEL_FILE);
    if !path.is_file() {
        return Err(bad(&path, "no such file"));
    }
    let model = DecisionTransformer::new(&card.variant.model, device)
        .try_load_file(&path)
        .map_err(|e| {
            bad(
                &path,
                format!(
                    "cannot be read as the weights of variant `{}`: {e}",
                    card.variant.name
                ),
            )
        })?;
    Ok((model, card))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Input;
    use burn::tensor::{Tensor, TensorData};

    fn variant(d: usize) -> Variant {
        let mut v: Variant = toml::from_str("name = \"t\"\n").unwrap();
        v.model.d_model = d;
        v.model.layers = 1;
        v.model.heads = 2;
        v.model.context = 4;
        v
    }

    fn card(v: &Variant, params: usize) -> Card {
        Card {
            format: CARD_FORMAT.into(),
            version: CARD_VERSION,
            variant: v.clone(),
            params,
            step: 0,
            store: "s.db".into(),
            store_fingerprint: "0".into(),
            mix: None,
            init: None,
            branch: None,
        }
    }

    #[test]
    fn a_saved_model_loads_to_the_same_predictions_and_foreign_files_say_why() {
        let device = Device::flex();
        let dir = tempfile::tempdir().unwrap();
        let v = variant(16);
        let model = DecisionTransformer::new(&v.model, &device);
        save(dir.path(), &model, &card(&v, model.num_params())).unwrap();
        let (loaded, c) = load(dir.path(), Some(&v), &device).unwrap();
        assert_eq!(c.variant, v);
        let n = 4 * 10 * 10;
        let obs: Vec<f32> = (0..2 * 4 * n)
            .map(|i| ((i * 7) % 3 == 0) as u8 as f32)
            .collect();
        let input = Input {
            observations: Tensor::from_data(TensorData::new(obs, [2, 4, n]), &device),
            returns_to_go: Tensor::from_data(TensorData::new(vec![-3.0f32; 8], [2, 4, 1]), &device),
            actions: Tensor::from_data(
                TensorData::new(vec![1i64, 2, 3, 4, 0, 1, 2, 3], [2, 4]),
                &device,
            ),
            timesteps: Tensor::from_data(
                TensorData::new(vec![0i64, 1, 2, 3, 4, 5, 6, 7], [2, 4]),
                &device,
            ),
        };
        let a: Vec<f32> = model
            .forward(input.clone())
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let b: Vec<f32> = loaded
            .forward(input)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(a, b);

        // Another variant's model: refused before reading tensors.
        let other = variant(32);
        let err = load(dir.path(), Some(&other), &device)
            .unwrap_err()
            .to_string();
        assert!(err.contains("differs"), "{err}");
        // A card that lies about the model: the weights do not fit.
        let lying = dir.path().join("lying");
        std::fs::create_dir_all(&lying).unwrap();
        std::fs::copy(dir.path().join(MODEL_FILE), lying.join(MODEL_FILE)).unwrap();
        std::fs::write(
            lying.join(CARD_FILE),
            serde_json::to_string(&card(&other, other.model.params() as usize)).unwrap(),
        )
        .unwrap();
        let err = load(&lying, None, &device).unwrap_err().to_string();
        assert!(err.contains("cannot be read as the weights"), "{err}");
        // A card whose count is not its model's: refused before anything is built.
        std::fs::write(
            lying.join(CARD_FILE),
            serde_json::to_string(&card(&other, 1)).unwrap(),
        )
        .unwrap();
        let err = load(&lying, None, &device).unwrap_err().to_string();
        assert!(err.contains("says 1 parameters"), "{err}");
        // Truncated weights, garbage card, missing files.
        let bytes = std::fs::read(dir.path().join(MODEL_FILE)).unwrap();
        std::fs::write(dir.path().join(MODEL_FILE), &bytes[..bytes.len() / 2]).unwrap();
        let err = load(dir.path(), None, &device).unwrap_err().to_string();
        assert!(err.contains("model.bpk"), "{err}");
        std::fs::write(dir.path().join(CARD_FILE), "{ not json").unwrap();
        assert!(
            load(dir.path(), None, &device)
                .unwrap_err()
                .to_string()
                .contains("not a checkpoint card")
        );
        assert!(
            load(&dir.path().join("nowhere"), None, &device)
                .unwrap_err()
                .to_string()
                .contains("card.json")
        );
    }
}
