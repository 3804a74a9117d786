//! What a model is made of: the `[model]` table of a variant.

use super::dt::ACTIONS;
use serde::{Deserialize, Serialize};

/// How one step's (P, F, F) observation becomes a token.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoder {
    /// Two 3×3 convolutions (the second with stride 2), then a linear layer: the paper's.
    Conv,
    /// One linear layer over the flattened planes: the original DT's state encoder.
    Linear,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    #[serde(default = "default_encoder")]
    pub encoder: Encoder,
    /// Width of every token.
    #[serde(default = "default_d_model")]
    pub d_model: usize,
    #[serde(default = "default_layers")]
    pub layers: usize,
    #[serde(default = "default_heads")]
    pub heads: usize,
    /// Steps per sequence (K); the transformer sees 3K tokens.
    #[serde(default = "default_context")]
    pub context: usize,
    /// Observation window (F).
    #[serde(default = "default_obs_size")]
    pub obs_size: usize,
    /// Planes per step: the paper's four, those and the four shortest-path heuristic
    /// planes, or those and eleven intent planes (a variant names them `observation =
    /// "paper"`, `"heuristic"` or `"intent"`).
    #[serde(
        rename = "observation",
        default = "default_planes",
        with = "plane_names",
        skip_serializing_if = "is_paper"
    )]
    pub planes: usize,
    /// Timesteps with their own embedding; later steps share the last one.
    #[serde(default = "default_max_timestep")]
    pub max_timestep: usize,
    #[serde(default)]
    pub dropout: f64,
    /// Returns-to-go are divided by this before their token.
    #[serde(default = "default_rtg_scale")]
    pub rtg_scale: f64,
}

/// The paper's planes per step (agents, own goal, other goals, obstacles).
pub const PAPER_PLANES: usize = 4;
/// With the four heuristic planes.
pub const HEURISTIC_PLANES: usize = 8;
/// With those and the eleven intent planes (cost-to-go values, neighbours' intent).
pub const INTENT_PLANES: usize = 19;

fn is_paper(planes: &usize) -> bool {
    *planes == PAPER_PLANES
}
fn default_planes() -> usize {
    PAPER_PLANES
}

/// A variant's names for its plane counts.
mod plane_names {
    use super::{HEURISTIC_PLANES, INTENT_PLANES, PAPER_PLANES};
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(planes: &usize, s: S) -> Result<S::Ok, S::Error> {
        match *planes {
            PAPER_PLANES => s.serialize_str("paper"),
            HEURISTIC_PLANES => s.serialize_str("heuristic"),
            INTENT_PLANES => s.serialize_str("intent"),
            n => s.serialize_u64(n as u64),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
        match String::deserialize(d)?.as_str() {
            "paper" => Ok(PAPER_PLANES),
            "heuristic" => Ok(HEURISTIC_PLANES),
            "intent" => Ok(INTENT_PLANES),
            other => Err(D::Error::custom(format!(
                "unknown observation `{other}` (paper, heuristic, intent)"
            ))),
        }
    }
}
fn default_encoder() -> Encoder {
    Encoder::Conv
}
fn default_d_model() -> usize {
    128
}
fn default_layers() -> usize {
    6
}
fn default_heads() -> usize {
    8
}
fn default_context() -> usize {
    50
}
fn default_obs_size() -> usize {
    10
}
fn default_max_timestep() -> usize {
    512
}
fn default_rtg_scale() -> f64 {
    20.0
}

impl Default for ModelConfig {
    /// The paper's size: d = 128, 6 layers, 8 heads, K = 50, conv encoder.
    fn default() -> Self {
        ModelConfig {
            encoder: default_encoder(),
            d_model: default_d_model(),
            layers: default_layers(),
            heads: default_heads(),
            context: default_context(),
            obs_size: default_obs_size(),
            planes: PAPER_PLANES,
            max_timestep: default_max_timestep(),
            dropout: 0.0,
            rtg_scale: default_rtg_scale(),
        }
    }
}

impl ModelConfig {
    /// Why this configuration cannot be built, if it cannot.
    pub fn check(&self) -> Result<(), String> {
        if self.d_model == 0 || self.layers == 0 || self.heads == 0 || self.context == 0 {
            return Err("d_model, layers, heads and context must be positive".into());
        }
        if !self.d_model.is_multiple_of(self.heads) {
            return Err(format!(
                "d_model {} is not a multiple of heads {}",
                self.d_model, self.heads
            ));
        }
        if !(1..=63).contains(&self.obs_size) {
            return Err(format!("obs_size {} is outside 1..=63", self.obs_size));
        }
        if self.max_timestep == 0 {
            return Err("max_timestep must be positive".into());
        }
        if !(self.rtg_scale.is_finite() && self.rtg_scale > 0.0) {
            return Err(format!("rtg_scale {} must be positive", self.rtg_scale));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(format!("dropout {} is outside [0, 1)", self.dropout));
        }
        if self.context > MAX_CONTEXT {
            return Err(format!(
                "context {} is above {MAX_CONTEXT} steps",
                self.context
            ));
        }
        let params = self.params();
        if params > MAX_PARAMS {
            return Err(format!(
                "{params} parameters, above the {MAX_PARAMS} this dtzoo builds"
            ));
        }
        Ok(())
    }

    /// The model's parameter count, from its sizes alone (what building it would
    /// allocate), saturating rather than overflowing for absurd sizes.
    pub fn params(&self) -> u128 {
        let (d, f, p) = (
            self.d_model as u128,
            self.obs_size as u128,
            self.planes as u128,
        );
        let linear = |i: u128, o: u128| i.saturating_mul(o).saturating_add(o);
        let encoder = match self.encoder {
            Encoder::Conv => {
                let reduced = f.saturating_sub(1) / 2 + 1;
                linear(p * 9, 16) + linear(16 * 9, 32) + linear(32 * reduced * reduced, d)
            }
            Encoder::Linear => linear(p * f * f, d),
        };
        let actions = ACTIONS as u128;
        let norm = 2 * d;
        let block =
            2 * norm + linear(d, 3 * d) + linear(d, d) + linear(d, 4 * d) + linear(4 * d, d);
        let embeddings = linear(1, d) + actions * d + (self.max_timestep as u128).saturating_mul(d);
        encoder
            .saturating_add(embeddings)
            .saturating_add(2 * norm)
            .saturating_add(block.saturating_mul(self.layers as u128))
            .saturating_add(linear(d, actions))
    }
}

/// The longest context a model may have: its attention reads 3K tokens.
pub const MAX_CONTEXT: usize = 1024;
/// The largest model this dtzoo builds (4 GiB of f32 weights): a card or variant that
/// asks for more is refused before anything is allocated.
pub const MAX_PARAMS: u128 = 1 << 30;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::DecisionTransformer;
    use burn::module::Module;
    use burn::tensor::Device;

    /// The count from the sizes is what building the model allocates, for both
    /// encoders and every observation, so the bound on it bounds the allocation.
    #[test]
    fn the_parameter_count_from_the_sizes_is_the_built_models() {
        let device = Device::flex();
        for (encoder, planes, d, layers, obs, t) in [
            (Encoder::Conv, PAPER_PLANES, 16, 1, 10, 64),
            (Encoder::Conv, INTENT_PLANES, 32, 2, 11, 128),
            (Encoder::Linear, HEURISTIC_PLANES, 24, 3, 7, 512),
            (Encoder::Conv, HEURISTIC_PLANES, 8, 1, 1, 1),
        ] {
            let config = ModelConfig {
                encoder,
                planes,
                d_model: d,
                layers,
                heads: 2,
                obs_size: obs,
                max_timestep: t,
                ..ModelConfig::default()
            };
            let built = DecisionTransformer::new(&config, &device).num_params();
            assert_eq!(config.params(), built as u128, "{config:?}");
        }
    }

    #[test]
    fn sizes_past_the_bounds_are_refused_before_building() {
        let huge = ModelConfig {
            d_model: 1 << 20,
            heads: 1,
            ..ModelConfig::default()
        };
        assert!(huge.check().unwrap_err().contains("parameters"));
        let absurd = ModelConfig {
            d_model: usize::MAX / 2 + 1,
            layers: usize::MAX,
            heads: 1,
            max_timestep: usize::MAX,
            ..ModelConfig::default()
        };
        assert!(absurd.check().is_err());
        let long = ModelConfig {
            context: MAX_CONTEXT + 1,
            ..ModelConfig::default()
        };
        assert!(long.check().unwrap_err().contains("context"));
        assert!(ModelConfig::default().check().is_ok());
    }
}
