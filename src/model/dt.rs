//! The Decision Transformer in one file, nanoGPT-style: an observation encoder,
//! pre-norm transformer blocks with causal self-attention, and the model that
//! interleaves (return-to-go, observation, action) tokens per step.

use super::config::{Encoder, ModelConfig};
use super::{gelu, layer_norm};
use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{
    Dropout, DropoutConfig, Embedding, EmbeddingConfig, LayerNorm, LayerNormConfig, Linear,
    LinearConfig, PaddingConfig2d,
};
use burn::tensor::activation::{log_softmax, relu, softmax};
use burn::tensor::{Bool, Device, Int, Tensor};

/// Number of actions (wait, up, down, left, right).
pub const ACTIONS: usize = 5;

/// One step's (P, F, F) planes (P = 4, or 8 with the heuristic planes) → a d-wide token.
#[derive(Module, Debug)]
pub struct ObsEncoder {
    conv1: Option<Conv2d>,
    conv2: Option<Conv2d>,
    linear: Linear,
}

impl ObsEncoder {
    pub fn new(config: &ModelConfig, device: &Device) -> ObsEncoder {
        let (f, planes) = (config.obs_size, config.planes);
        match config.encoder {
            Encoder::Conv => {
                let reduced = (f - 1) / 2 + 1;
                ObsEncoder {
                    conv1: Some(
                        Conv2dConfig::new([planes, 16], [3, 3])
                            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                            .init(device),
                    ),
                    conv2: Some(
                        Conv2dConfig::new([16, 32], [3, 3])
                            .with_stride([2, 2])
                            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                            .init(device),
                    ),
                    linear: LinearConfig::new(32 * reduced * reduced, config.d_model).init(device),
                }
            }
            Encoder::Linear => ObsEncoder {
                conv1: None,
                conv2: None,
                linear: LinearConfig::new(planes * f * f, config.d_model).init(device),
            },
        }
    }

    /// `[N, P·F·F]` → `[N, d]`.
    pub fn forward(&self, x: Tensor<2>, obs_size: usize) -> Tensor<2> {
        let [n, len] = x.dims();
        match (&self.conv1, &self.conv2) {
            (Some(c1), Some(c2)) => {
                let x = x.reshape([n, len / (obs_size * obs_size), obs_size, obs_size]);
                let x = relu(c2.forward(relu(c1.forward(x))));
                relu(self.linear.forward(x.flatten::<2>(1, 3)))
            }
            _ => relu(self.linear.forward(x)),
        }
    }
}

/// Causal multi-head self-attention with one fused q/k/v projection.
#[derive(Module, Debug)]
pub struct Attention {
    qkv: Linear,
    proj: Linear,
    heads: usize,
}

impl Attention {
    pub fn new(d: usize, heads: usize, device: &Device) -> Attention {
        Attention {
            qkv: LinearConfig::new(d, 3 * d).init(device),
            proj: LinearConfig::new(d, d).init(device),
            heads,
        }
    }

    /// `[B·T, d]` (B sequences of T tokens, flattened) → `[B·T, d]`; token t of a
    /// sequence sees its tokens 0..=t.
    pub fn forward(&self, x: Tensor<2>, b: usize) -> Tensor<2> {
        let y = super::causal_self_attention(self.qkv.forward(x), b, self.heads);
        self.proj.forward(y)
    }

    /// [`Attention::forward`] for `m` new tokens after the `past` ones (see [`Kv`]):
    /// new token i sees the past and new tokens 0..=i. Returns the output (of the last
    /// new token only when `last_only`, `[B, 1, d]`) and the keys and values of all
    /// the tokens so far.
    pub fn forward_cached(
        &self,
        x: Tensor<3>,
        past: Option<Kv>,
        capacity: usize,
        last_only: bool,
    ) -> (Tensor<3>, Kv) {
        let [b, m, d] = x.dims();
        let h = self.heads;
        let qkv = self
            .qkv
            .forward(x)
            .reshape([b, m, 3, h, d / h])
            .permute([2, 0, 3, 1, 4]);
        let part = |i: usize| qkv.clone().narrow(0, i, 1).reshape([b, h, m, d / h]);
        let (q, k, v) = (part(0), part(1), part(2));
        // The queries whose outputs are wanted: new tokens `from..m`.
        let from = if last_only { m - 1 } else { 0 };
        let q = if last_only { q.narrow(2, m - 1, 1) } else { q };
        let (keys_before, kv) = match past {
            None => {
                let kv = if capacity > m {
                    // A buffer the next steps write into in place.
                    let zeros = || Tensor::<4>::zeros([b, h, capacity, d / h], &q.device());
                    let range = [0..b, 0..h, 0..m, 0..d / h];
                    Kv {
                        k: zeros().slice_assign(range.clone(), k),
                        v: zeros().slice_assign(range, v),
                        len: m,
                    }
                } else {
                    Kv { k, v, len: m }
                };
                (0, kv)
            }
            Some(Kv {
                k: pk,
                v: pv,
                len: t,
            }) if t + m <= pk.dims()[2] => {
                let range = [0..b, 0..h, t..t + m, 0..d / h];
                let (kb, vb) = (pk.slice_assign(range.clone(), k), pv.slice_assign(range, v));
                (
                    t,
                    Kv {
                        k: kb,
                        v: vb,
                        len: t + m,
                    },
                )
            }
            Some(Kv {
                k: pk,
                v: pv,
                len: t,
            }) => {
                let (pk, pv) = (pk.narrow(2, 0, t), pv.narrow(2, 0, t));
                let (k, v) = (Tensor::cat(vec![pk, k], 2), Tensor::cat(vec![pv, v], 2));
                (t, Kv { k, v, len: t + m })
            }
        };
        // Attend over the slots in use only (views into the buffers: the matmuls read
        // them in place, where burn-flex's fused attention would first copy them whole;
        // and burn-tch 0.22.1's fused attention reads an explicit mask the wrong way
        // round, see the tests).
        let keys = kv.len;
        let (ku, vu) = (
            kv.k.clone().narrow(2, 0, keys),
            kv.v.clone().narrow(2, 0, keys),
        );
        let y = attend(q, ku, vu, keys_before + from);
        let rows = m - from;
        (
            self.proj.forward(y.swap_dims(1, 2).reshape([b, rows, d])),
            kv,
        )
    }
}

/// Softmax attention of queries `q` `[B, H, m, d/h]` over `k`, `v` `[B, H, keys, d/h]`
/// (views of any layout), query i seeing keys 0..=`first` + i: the causal rule for
/// queries that are the tokens from index `first` on.
fn attend(q: Tensor<4>, k: Tensor<4>, v: Tensor<4>, first: usize) -> Tensor<4> {
    let [_, _, m, dh] = q.dims();
    let keys = k.dims()[2];
    let scores = q
        .matmul(k.swap_dims(2, 3))
        .mul_scalar(1.0 / (dh as f64).sqrt());
    // A single query (the last token) sees every key: nothing to hide.
    let scores = if m > 1 {
        let bias = causal_bias(m, keys, first, &scores.device());
        scores + bias
    } else {
        scores
    };
    softmax(scores, 3).matmul(v)
}

/// `[1, 1, m, keys]`: 0 where query i may see key j (j ≤ `first` + i), −∞ elsewhere.
fn causal_bias(m: usize, keys: usize, first: usize, device: &Device) -> Tensor<4> {
    let hidden: Vec<f32> = (0..m)
        .flat_map(|i| {
            (0..keys).map(move |j| {
                if j > first + i {
                    f32::NEG_INFINITY
                } else {
                    0.0
                }
            })
        })
        .collect();
    Tensor::from_data(
        burn::tensor::TensorData::new(hidden, [1, 1, m, keys]),
        device,
    )
}

/// One layer's keys and values `[B, H, slots, d/h]`, of which the first `len` tokens
/// are real: a buffer allocated once per history, written in place at each step.
#[derive(Debug, Clone)]
pub struct Kv {
    pub k: Tensor<4>,
    pub v: Tensor<4>,
    pub len: usize,
}

/// A pre-norm transformer block: x + attn(ln(x)), then x + mlp(ln(x)).
#[derive(Module, Debug)]
pub struct Block {
    ln1: LayerNorm,
    attn: Attention,
    ln2: LayerNorm,
    fc: Linear,
    fc_out: Linear,
    dropout: Dropout,
}

impl Block {
    pub fn new(config: &ModelConfig, device: &Device) -> Block {
        let d = config.d_model;
        Block {
            ln1: LayerNormConfig::new(d).init(device),
            attn: Attention::new(d, config.heads, device),
            ln2: LayerNormConfig::new(d).init(device),
            fc: LinearConfig::new(d, 4 * d).init(device),
            fc_out: LinearConfig::new(4 * d, d).init(device),
            dropout: DropoutConfig::new(config.dropout).init(),
        }
    }

    /// `[B·T, d]` → `[B·T, d]` for `b` sequences. The per-token layers see one matrix
    /// of all the batch's tokens: on burn-flex a `[B, T, d]` input would make each
    /// linear layer, and its weight's gradient, B small products instead of one.
    pub fn forward(&self, x: Tensor<2>, b: usize) -> Tensor<2> {
        let a = self.attn.forward(layer_norm(&self.ln1, x.clone()), b);
        let x = x + self.dropout.forward(a);
        let m = self
            .fc_out
            .forward(gelu(self.fc.forward(layer_norm(&self.ln2, x.clone()))));
        x + self.dropout.forward(m)
    }

    /// [`Block::forward`] for new tokens after cached ones (see
    /// [`Attention::forward_cached`]).
    /// With `last_only`, the output is the last token's only (`[B, 1, d]`).
    pub fn forward_cached(
        &self,
        x: Tensor<3>,
        past: Option<Kv>,
        capacity: usize,
        last_only: bool,
    ) -> (Tensor<3>, Kv) {
        let (a, kv) =
            self.attn
                .forward_cached(self.ln1.forward(x.clone()), past, capacity, last_only);
        let m = x.dims()[1];
        let x = if last_only { x.narrow(1, m - 1, 1) } else { x } + a;
        let m = self
            .fc_out
            .forward(gelu(self.fc.forward(self.ln2.forward(x.clone()))));
        (x + m, kv)
    }
}

/// The keys and values of every layer for the tokens an agent's model has seen:
/// acting step by step costs the new tokens only, not the whole context again.
#[derive(Debug, Clone, Default)]
pub struct KvCache {
    layers: Vec<Kv>,
    /// Token slots a new buffer gets (0: grow by concatenation instead).
    capacity: usize,
}

impl KvCache {
    /// A cache whose buffers hold `tokens` tokens (3K − 1 for a history of K steps):
    /// each step then writes its keys and values in place instead of copying the past.
    pub fn with_capacity(tokens: usize) -> KvCache {
        KvCache {
            layers: Vec::new(),
            capacity: tokens,
        }
    }

    /// Tokens cached (0 when empty).
    pub fn tokens(&self) -> usize {
        self.layers.first().map_or(0, |kv| kv.len)
    }

    pub fn is_empty(&self) -> bool {
        self.layers.is_empty()
    }

    pub fn clear(&mut self) {
        self.layers.clear();
    }

    /// The caches of consecutive groups of sequences (of histories of one length) as
    /// one, in their order.
    pub fn cat(parts: Vec<KvCache>) -> KvCache {
        let capacity = parts.first().map_or(0, |p| p.capacity);
        let layers = parts.first().map_or(0, |p| p.layers.len());
        let mut columns: Vec<Vec<Kv>> = (0..layers).map(|_| Vec::new()).collect();
        for part in parts {
            for (column, kv) in columns.iter_mut().zip(part.layers) {
                column.push(kv);
            }
        }
        let layers = columns
            .into_iter()
            .map(|kvs| {
                let len = kvs[0].len;
                let (k, v): (Vec<_>, Vec<_>) = kvs.into_iter().map(|kv| (kv.k, kv.v)).unzip();
                Kv {
                    k: Tensor::cat(k, 0),
                    v: Tensor::cat(v, 0),
                    len,
                }
            })
            .collect();
        KvCache { layers, capacity }
    }

    /// Keeps the sequences (rows of the batch) at `rows`, in that order.
    pub fn select(&mut self, rows: Tensor<1, Int>) {
        for kv in &mut self.layers {
            kv.k = kv.k.clone().select(0, rows.clone());
            kv.v = kv.v.clone().select(0, rows.clone());
        }
    }
}

/// What the model reads: B sequences of K steps.
#[derive(Debug, Clone)]
pub struct Input {
    /// `[B, K, 4·F·F]`, 0/1.
    pub observations: Tensor<3>,
    /// `[B, K, 1]`, unscaled.
    pub returns_to_go: Tensor<3>,
    /// `[B, K]`: the action taken at each step (its token follows the observation's,
    /// so the prediction at step t never sees action t).
    pub actions: Tensor<2, Int>,
    /// `[B, K]`: each step's index in its episode.
    pub timesteps: Tensor<2, Int>,
}

#[derive(Module, Debug)]
pub struct DecisionTransformer {
    encoder: ObsEncoder,
    embed_rtg: Linear,
    embed_action: Embedding,
    embed_timestep: Embedding,
    ln_in: LayerNorm,
    dropout: Dropout,
    blocks: Vec<Block>,
    ln_out: LayerNorm,
    head: Linear,
    obs_size: usize,
    max_timestep: usize,
    rtg_scale: f64,
}

impl DecisionTransformer {
    pub fn new(config: &ModelConfig, device: &Device) -> DecisionTransformer {
        let d = config.d_model;
        DecisionTransformer {
            encoder: ObsEncoder::new(config, device),
            embed_rtg: LinearConfig::new(1, d).init(device),
            embed_action: EmbeddingConfig::new(ACTIONS, d).init(device),
            embed_timestep: EmbeddingConfig::new(config.max_timestep, d).init(device),
            ln_in: LayerNormConfig::new(d).init(device),
            dropout: DropoutConfig::new(config.dropout).init(),
            blocks: (0..config.layers)
                .map(|_| Block::new(config, device))
                .collect(),
            ln_out: LayerNormConfig::new(d).init(device),
            head: LinearConfig::new(d, ACTIONS).init(device),
            obs_size: config.obs_size,
            max_timestep: config.max_timestep,
            rtg_scale: config.rtg_scale,
        }
    }

    /// The interleaved tokens `[B, 3K, d]` (R_0, s_0, a_0, R_1, ...), each plus its
    /// step's timestep embedding.
    fn embed(&self, input: Input) -> Tensor<3> {
        let [b, k, n] = input.observations.dims();
        let time = self
            .embed_timestep
            .forward(input.timesteps.clamp_max(self.max_timestep as i64 - 1));
        let obs = self
            .encoder
            .forward(input.observations.reshape([b * k, n]), self.obs_size);
        let d = obs.dims()[1];
        let obs = obs.reshape([b, k, d]);
        let rtg = self
            .embed_rtg
            .forward(input.returns_to_go.div_scalar(self.rtg_scale));
        let act = self.embed_action.forward(input.actions);
        // [B, K, 3, d] → [B, 3K, d]
        Tensor::stack::<4>(vec![rtg + time.clone(), obs + time.clone(), act + time], 2).reshape([
            b,
            3 * k,
            d,
        ])
    }

    /// The three new tokens of an acting step, `[B, 3, d]`: from `input`'s two steps,
    /// the first step's action token, then the second's return-to-go and observation
    /// (what [`DecisionTransformer::embed`] gives at indices 2..5, without encoding the
    /// first step's observation again).
    fn embed_step(&self, input: Input) -> Tensor<3> {
        let [b, _, n] = input.observations.dims();
        let time = self
            .embed_timestep
            .forward(input.timesteps.clamp_max(self.max_timestep as i64 - 1));
        let (t0, t1) = (time.clone().narrow(1, 0, 1), time.narrow(1, 1, 1));
        let obs = self.encoder.forward(
            input.observations.narrow(1, 1, 1).reshape([b, n]),
            self.obs_size,
        );
        let d = obs.dims()[1];
        let obs = obs.reshape([b, 1, d]);
        let rtg = self.embed_rtg.forward(
            input
                .returns_to_go
                .narrow(1, 1, 1)
                .div_scalar(self.rtg_scale),
        );
        let act = self.embed_action.forward(input.actions.narrow(1, 0, 1));
        Tensor::cat(vec![act + t0, rtg + t1.clone(), obs + t1], 1)
    }

    /// Action logits `[B, K, 5]`, read from each step's observation token.
    pub fn forward(&self, input: Input) -> Tensor<3> {
        let [b, k, _] = input.observations.dims();
        let tokens = self.embed(input);
        let [_, t, d] = tokens.dims();
        let tokens = tokens.reshape([b * t, d]);
        let mut x = self.dropout.forward(layer_norm(&self.ln_in, tokens));
        for block in &self.blocks {
            x = block.forward(x, b);
        }
        let x = layer_norm(&self.ln_out, x)
            .reshape([b, k, 3, d])
            .narrow(2, 1, 1)
            .reshape([b * k, d]);
        let logits = self.head.forward(x);
        let actions = logits.dims()[1];
        logits.reshape([b, k, actions])
    }

    /// Acting incrementally: the action logits `[B, 5]` at the last step of `input`,
    /// whose tokens from index `first` on are new (the earlier ones are in `cache`,
    /// which gains the new ones). The last step's action token is not used.
    ///
    /// With an empty cache, `first` = 0 (a whole history); after a step, `input` holds
    /// that step and the new one and `first` = 2: the new tokens are the last action,
    /// the new return-to-go and observation. Exactly [`DecisionTransformer::forward`]
    /// on the whole history (a test checks it).
    pub fn forward_step(&self, input: Input, first: usize, cache: &mut KvCache) -> Tensor<2> {
        let steps = input.observations.dims()[1];
        let tokens = if first == 2 && steps == 2 {
            self.embed_step(input)
        } else {
            let tokens = self.embed(input);
            let t = tokens.dims()[1];
            tokens.narrow(1, first, t - 1 - first)
        };
        let [b, _, d] = tokens.dims();
        let mut x = self.ln_in.forward(tokens);
        let past = std::mem::take(&mut cache.layers);
        let mut past = past.into_iter().map(Some).collect::<Vec<_>>();
        past.resize(self.blocks.len(), None);
        let layers = self.blocks.len();
        for (l, (block, p)) in self.blocks.iter().zip(past).enumerate() {
            // The last layer's outputs are read at the observation token only.
            let (y, kv) = block.forward_cached(x, p, cache.capacity, l + 1 == layers);
            x = y;
            cache.layers.push(kv);
        }
        let last = self.ln_out.forward(x).reshape([b, d]);
        self.head.forward(last)
    }
    /// Mean cross-entropy over the real (`mask` true) steps, and how many of them the
    /// arg-max action got right.
    pub fn loss(&self, input: Input, mask: Tensor<2, Bool>) -> (Tensor<1>, Tensor<1, Int>) {
        let targets = input.actions.clone();
        let logits = self.forward(input);
        let correct = logits
            .clone()
            .argmax(2)
            .squeeze_dim::<2>(2)
            .equal(targets.clone())
            .bool_and(mask.clone())
            .int()
            .sum();
        let picked = log_softmax(logits, 2)
            .gather(2, targets.unsqueeze_dim(2))
            .squeeze_dim::<2>(2);
        let mask = mask.float();
        let loss = -(picked * mask.clone()).sum() / mask.sum().clamp_min(1.0);
        (loss, correct)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    fn tiny() -> ModelConfig {
        ModelConfig {
            d_model: 16,
            layers: 2,
            heads: 2,
            context: 6,
            max_timestep: 32,
            ..ModelConfig::default()
        }
    }

    fn input(c: &ModelConfig, seed: u64, device: &Device) -> Input {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (b, k, n) = (3, c.context, c.planes * c.obs_size * c.obs_size);
        let obs: Vec<f32> = (0..b * k * n)
            .map(|_| f32::from(rng.random_bool(0.3)))
            .collect();
        let rtg: Vec<f32> = (0..b * k).map(|_| rng.random_range(-30.0..20.0)).collect();
        let act: Vec<i64> = (0..b * k).map(|_| rng.random_range(0..5)).collect();
        let time: Vec<i64> = (0..b * k).map(|i| (i % k) as i64).collect();
        Input {
            observations: Tensor::from_data(TensorData::new(obs, [b, k, n]), device),
            returns_to_go: Tensor::from_data(TensorData::new(rtg, [b, k, 1]), device),
            actions: Tensor::from_data(TensorData::new(act, [b, k]), device),
            timesteps: Tensor::from_data(TensorData::new(time, [b, k]), device),
        }
    }

    fn values(t: Tensor<3>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn the_paper_size_and_the_variants_count_their_parameters() {
        let device = Device::flex();
        let paper = DecisionTransformer::new(&ModelConfig::default(), &device).num_params();
        // d = 128, 6 layers, K = 50: the paper's "about 1.3 M".
        assert_eq!(paper, 1_364_981);
        let linear = ModelConfig {
            encoder: Encoder::Linear,
            ..ModelConfig::default()
        };
        assert_eq!(
            DecisionTransformer::new(&linear, &device).num_params(),
            1_308_549
        );
    }

    #[test]
    fn a_step_never_sees_its_own_action_or_anything_later() {
        let device = Device::flex();
        let c = tiny();
        let model = DecisionTransformer::new(&c, &device);
        let a = input(&c, 1, &device);
        let mut b = a.clone();
        // Change step 3's action and everything of steps 4 and 5.
        let other = input(&c, 2, &device);
        b.actions = b
            .actions
            .slice_assign([0..3, 3..6], other.actions.clone().slice([0..3, 3..6]));
        b.observations = b
            .observations
            .slice_assign([0..3, 4..6], other.observations.clone().slice([0..3, 4..6]));
        b.returns_to_go = b.returns_to_go.slice_assign(
            [0..3, 4..6],
            other.returns_to_go.clone().slice([0..3, 4..6]),
        );
        let (la, lb) = (model.forward(a), model.forward(b));
        let before = |t: Tensor<3>| values(t.slice([0..3, 0..4]));
        assert_eq!(
            before(la.clone()),
            before(lb.clone()),
            "steps 0..=3 do not change"
        );
        assert_ne!(
            values(la.slice([0..3, 4..6])),
            values(lb.slice([0..3, 4..6])),
            "steps 4, 5 do"
        );
    }

    /// Feeding a history step by step through the cache predicts, at every step, what
    /// the whole-sequence forward predicts there.
    #[test]
    fn acting_through_the_cache_is_the_whole_sequence_forward() {
        cached_steps_match_the_whole_forward(Device::flex());
    }

    /// The same on LibTorch (`cargo test --features tch`): burn-tch 0.22.1 hands an
    /// explicit attention mask to PyTorch, whose boolean masks mean the opposite of
    /// burn's, so the cached path must not go through the fused attention.
    #[cfg(feature = "tch")]
    #[test]
    #[allow(deprecated)]
    fn acting_through_the_cache_is_the_whole_sequence_forward_on_libtorch() {
        cached_steps_match_the_whole_forward(Device::libtorch());
    }

    fn cached_steps_match_the_whole_forward(device: Device) {
        let c = tiny();
        let model = DecisionTransformer::new(&c, &device);
        let a = input(&c, 5, &device);
        let whole = values(model.forward(a.clone()));
        let steps = |from: usize, to: usize| Input {
            observations: a.observations.clone().slice([0..3, from..to]),
            returns_to_go: a.returns_to_go.clone().slice([0..3, from..to]),
            actions: a.actions.clone().slice([0..3, from..to]),
            timesteps: a.timesteps.clone().slice([0..3, from..to]),
        };
        let close = |x: &[f32], y: &[f32]| x.iter().zip(y).all(|(p, q)| (p - q).abs() < 1e-4);
        let at = |t: usize| -> Vec<f32> {
            (0..3)
                .flat_map(|b| whole[(b * c.context + t) * ACTIONS..][..ACTIONS].to_vec())
                .collect()
        };
        for capacity in [0, 3 * c.context - 1] {
            let mut cache = KvCache::with_capacity(capacity);
            let first = model.forward_step(steps(0, 1), 0, &mut cache);
            assert!(close(
                &first.into_data().try_to_vec::<f32>().unwrap(),
                &at(0)
            ));
            for t in 1..c.context {
                let got = model.forward_step(steps(t - 1, t + 1), 2, &mut cache);
                assert_eq!(cache.tokens(), 3 * t + 2);
                let got = got.into_data().try_to_vec::<f32>().unwrap();
                assert!(close(&got, &at(t)), "step {t}: {got:?} vs {:?}", at(t));
            }
        }
        // A prefill of four steps at once, then one more step.
        let mut cache = KvCache::with_capacity(3 * c.context - 1);
        let got = model.forward_step(steps(0, 4), 0, &mut cache);
        assert!(close(&got.into_data().try_to_vec::<f32>().unwrap(), &at(3)));
        let got = model.forward_step(steps(3, 5), 2, &mut cache);
        assert!(close(&got.into_data().try_to_vec::<f32>().unwrap(), &at(4)));
        // Dropping a row keeps the others' histories.
        let rows = || Tensor::<1, Int>::from_data(TensorData::new(vec![2i64, 0], [2]), &device);
        cache.select(rows());
        let s = steps(4, 6);
        let got = model.forward_step(
            Input {
                observations: s.observations.select(0, rows()),
                returns_to_go: s.returns_to_go.select(0, rows()),
                actions: s.actions.select(0, rows()),
                timesteps: s.timesteps.select(0, rows()),
            },
            2,
            &mut cache,
        );
        let want: Vec<f32> = [2usize, 0]
            .iter()
            .flat_map(|&b| whole[(b * c.context + 5) * ACTIONS..][..ACTIONS].to_vec())
            .collect();
        assert!(close(&got.into_data().try_to_vec::<f32>().unwrap(), &want));
    }

    #[test]
    fn the_loss_ignores_padded_steps() {
        let device = Device::flex();
        let c = tiny();
        let model = DecisionTransformer::new(&c, &device);
        let a = input(&c, 3, &device);
        let mut b = a.clone();
        let other = input(&c, 4, &device);
        b.actions = b
            .actions
            .slice_assign([0..3, 4..6], other.actions.slice([0..3, 4..6]));
        let mask: Vec<bool> = (0..3 * c.context).map(|i| i % c.context < 4).collect();
        let mask =
            || Tensor::<2, Bool>::from_data(TensorData::new(mask.clone(), [3, c.context]), &device);
        let (loss_a, right_a) = model.loss(a, mask());
        let (loss_b, right_b) = model.loss(b, mask());
        assert_eq!(loss_a.into_scalar::<f32>(), loss_b.into_scalar::<f32>());
        assert_eq!(right_a.into_scalar::<i64>(), right_b.into_scalar::<i64>());
    }
}
