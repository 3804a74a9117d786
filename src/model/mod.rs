//! The Decision Transformer (the contract: book/src/architecture.md): return-to-go, observation and action tokens,
//! a causal transformer, the action read from the observation token.

mod config;
mod dt;
mod fused_attention;
mod gelu;
mod kernels;
mod norm;
mod softmax;

pub use config::{Encoder, HEURISTIC_PLANES, INTENT_PLANES, ModelConfig, PAPER_PLANES};
pub use dt::{ACTIONS, Attention, Block, DecisionTransformer, Input, Kv, KvCache, ObsEncoder};
pub use fused_attention::causal_self_attention;
pub use gelu::gelu;
pub use norm::layer_norm;

/// A small untrained model on the CPU (width 16, two heads, timesteps below 64) with
/// `layers` blocks and a context of `context` steps, for tests.
#[cfg(test)]
pub(crate) fn untrained(
    layers: usize,
    context: usize,
) -> (burn::tensor::Device, ModelConfig, DecisionTransformer) {
    let device = burn::tensor::Device::flex();
    let config = ModelConfig {
        d_model: 16,
        layers,
        heads: 2,
        context,
        max_timestep: 64,
        ..ModelConfig::default()
    };
    let model = DecisionTransformer::new(&config, &device);
    (device, config, model)
}
