//! Causal softmax as one operation with its own backward pass.
//!
//! Attention's weights are `softmax(scores)` over each query's row with the keys after
//! the query hidden. Built from burn's element-wise operations, that is a bias, a row
//! maximum, a subtraction, `exp`, a sum and a division over the `[B, H, T, T]` scores,
//! each a pass over memory, and on burn-flex 0.22 a scalar `exp` on one thread that the
//! autodiff graph evaluates twice (its backward recomputes it). As one operation:
//!
//! - forward, per row: exponentials of the visible scores only (a causal row of query i
//!   has i + 1), vectorised, rows split across threads; zeros for the hidden keys;
//! - backward, per row: `dS = P ⊙ (dP − Σ P ⊙ dP)` from the stored probabilities.
//!
//! Only burn-flex runs these kernels; [`causal_softmax`] uses burn's own operations on
//! the other backends. The tests check both against that composition.

use super::kernels::{exp, lanes, simd, writable};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind, unary};
use burn::backend::flex::FlexTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, backend_extension, tensor::FloatTensor};
use burn::tensor::activation::softmax;
use burn::tensor::{DType, Device, Tensor};
use rayon::prelude::*;

/// Softmax over the last dimension of `[B, H, T, T]` scores, key j hidden from query i
/// when j > i (its weight is 0).
pub fn causal_softmax(scores: Tensor<4>) -> Tensor<4> {
    if scores.device().inner() == Device::flex() && scores.dtype() == DType::F32 {
        Tensor::from_dispatch(<Dispatch as CausalSoftmaxOps>::causal_softmax(
            scores.into_dispatch(),
        ))
    } else {
        let [_, _, t, keys] = scores.dims();
        let hidden = Tensor::<2, burn::tensor::Bool>::tril_mask([t, keys], 0, &scores.device())
            .unsqueeze::<4>();
        softmax(scores.mask_fill(hidden, f32::NEG_INFINITY), 3)
    }
}

#[backend_extension(Flex, Autodiff)]
pub trait CausalSoftmaxOps: Backend {
    /// See [`causal_softmax`].
    fn causal_softmax(scores: FloatTensor<Self>) -> FloatTensor<Self>;
    /// The gradient of the scores from the probabilities and their gradient.
    fn causal_softmax_backward(
        probs: FloatTensor<Self>,
        grad: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

impl CausalSoftmaxOps for Flex {
    fn causal_softmax(scores: FlexTensor) -> FlexTensor {
        // In place: the scores are not needed again (the backward uses the output).
        let mut out = writable(scores);
        let t = *out.layout().shape().last().expect("a 4-d tensor");
        let n = out.layout().num_elements();
        rows(&mut out.storage_mut::<f32>()[..n], t, |_, query, row| {
            forward_row(row, query)
        });
        out
    }

    fn causal_softmax_backward(probs: FlexTensor, grad: FlexTensor) -> FlexTensor {
        let probs = writable(probs);
        let mut out = writable(grad);
        let t = *out.layout().shape().last().expect("a 4-d tensor");
        let n = out.layout().num_elements();
        let p = &probs.storage::<f32>()[..n];
        rows(&mut out.storage_mut::<f32>()[..n], t, |row, query, g| {
            backward_row(&p[row * t..(row + 1) * t], query, g)
        });
        out
    }
}

impl<B: Backend + CausalSoftmaxOps, C: CheckpointStrategy> CausalSoftmaxOps for Autodiff<B, C> {
    fn causal_softmax(scores: FloatTensor<Self>) -> FloatTensor<Self> {
        #[derive(Debug)]
        struct CausalSoftmax;

        impl<B: Backend + CausalSoftmaxOps> Backward<B, 1> for CausalSoftmax {
            // The probabilities: the backward needs them, not the scores.
            type State = B::FloatTensorPrimitive;

            fn backward(
                self,
                ops: Ops<Self::State, 1>,
                grads: &mut Gradients,
                _checkpointer: &mut Checkpointer,
            ) {
                let probs = ops.state;
                unary::<B, _>(ops.parents, ops.node, grads, |grad| {
                    B::causal_softmax_backward(probs, grad)
                });
            }
        }

        match CausalSoftmax
            .prepare::<C>([scores.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let probs = B::causal_softmax(scores.into_primitive());
                prep.finish(probs.clone(), probs)
            }
            OpsKind::UnTracked(prep) => prep.finish(B::causal_softmax(scores.into_primitive())),
        }
    }

    fn causal_softmax_backward(
        _probs: FloatTensor<Self>,
        _grad: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        unreachable!("the backward runs on the inner backend")
    }
}

/// Runs `f(row, query, out_row)` over the rows of `out` (`t` values each; the query is
/// the row's index within its `T × T` matrix), in parallel blocks of rows.
fn rows(out: &mut [f32], t: usize, f: impl Fn(usize, usize, &mut [f32]) + Sync) {
    const ROWS_PER_TASK: usize = 64;
    out.par_chunks_mut(t * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(block, chunk)| {
            for (i, y) in chunk.chunks_mut(t).enumerate() {
                let row = block * ROWS_PER_TASK + i;
                f(row, row % t, y);
            }
        });
}

/// Softmax of `row[..=query]` in place, zeros after.
pub(super) fn forward_row(row: &mut [f32], query: usize) {
    simd::dispatch(
        #[inline(always)]
        || {
            let (seen, hidden) = row.split_at_mut(query + 1);
            let max = lanes(seen, f32::NEG_INFINITY, |m, v| m.max(v), f32::max);
            for e in seen.iter_mut() {
                *e = exp(*e - max);
            }
            let inv = 1.0 / lanes(seen, 0.0, |s, v| s + v, |a, b| a + b);
            seen.iter_mut().for_each(|e| *e *= inv);
            hidden.fill(0.0);
        },
    )
}

/// The scores' gradient from the probabilities `p` and, in place, their gradient `g`.
pub(super) fn backward_row(p: &[f32], query: usize, g: &mut [f32]) {
    simd::dispatch(
        #[inline(always)]
        || {
            let (seen, hidden) = g.split_at_mut(query + 1);
            let p = &p[..=query];
            let dot = dot(p, seen);
            for (g, &p) in seen.iter_mut().zip(p) {
                *g = p * (*g - dot);
            }
            hidden.fill(0.0);
        },
    )
}

/// Σ aᵢ bᵢ in eight lanes.
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    acc.iter().sum::<f32>() + ra.iter().zip(rb).map(|(x, y)| x * y).sum::<f32>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Distribution, TensorData, Tolerance};

    fn reference(scores: Tensor<4>) -> Tensor<4> {
        let [_, _, t, keys] = scores.dims();
        let hidden = Tensor::<2, burn::tensor::Bool>::tril_mask([t, keys], 0, &scores.device())
            .unsqueeze::<4>();
        softmax(scores.mask_fill(hidden, f32::NEG_INFINITY), 3)
    }

    #[test]
    fn the_forward_is_softmax_with_the_later_keys_hidden() {
        let device = Device::flex();
        let scores = Tensor::<4>::random([2, 3, 17, 17], Distribution::Normal(0.0, 4.0), &device);
        let got = causal_softmax(scores.clone());
        got.into_data()
            .assert_approx_eq::<f32>(&reference(scores).into_data(), Tolerance::absolute(1e-6));
    }

    #[test]
    fn the_gradient_is_that_of_softmax_with_the_later_keys_hidden() {
        let device = Device::flex().autodiff();
        let data = Tensor::<4>::random(
            [2, 2, 9, 9],
            Distribution::Normal(0.0, 3.0),
            &Device::flex(),
        )
        .into_data();
        let weights = Tensor::<4>::random([2, 2, 9, 9], Distribution::Normal(0.0, 1.0), &device);
        let grad = |f: fn(Tensor<4>) -> Tensor<4>| -> TensorData {
            let x = Tensor::<4>::from_data(data.clone(), &device).require_grad();
            let g = (f(x.clone()) * weights.clone()).sum().backward();
            x.grad(&g).expect("a gradient").into_data()
        };
        grad(causal_softmax).assert_approx_eq::<f32>(&grad(reference), Tolerance::absolute(1e-6));
    }
}
