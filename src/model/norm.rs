//! Layer normalisation as one operation with its own backward pass on burn-flex.
//!
//! burn 0.22 composes `LayerNorm` from a mean, a subtraction, a product, a second mean,
//! a square root, a division, a scale and a shift, each a pass over the `[B·T, d]`
//! activations and most of them on one thread, and autodiff differentiates each; a
//! `base` step runs thirteen of them. Here a row is normalised in one pass, rows split
//! across threads, and the backward is the closed form (`dx = σ⁻¹ (ĝ − mean ĝ − x̂
//! mean(ĝ x̂))` with `ĝ = γ g`). The other backends use burn's `LayerNorm`.

use super::kernels::{f32_tensor, on_flex_f32, simd, writable};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, backend_extension, tensor::FloatTensor};
use burn::nn::LayerNorm;
use burn::tensor::Tensor;
use rayon::prelude::*;

/// The epsilon of every `LayerNorm` in the model (`LayerNormConfig`'s default; the
/// module keeps its own private).
const EPSILON: f32 = 1e-5;

/// `norm.forward(x)` for `[N, d]` rows.
pub fn layer_norm(norm: &LayerNorm, x: Tensor<2>) -> Tensor<2> {
    let beta = norm.beta.as_ref();
    match beta {
        Some(beta) if on_flex_f32(&x) => {
            Tensor::from_dispatch(<Dispatch as LayerNormOps>::row_layer_norm(
                x.into_dispatch(),
                norm.gamma.val().into_dispatch(),
                beta.val().into_dispatch(),
            ))
        }
        _ => norm.forward(x),
    }
}

#[backend_extension(Flex, Autodiff)]
pub trait LayerNormOps: Backend {
    /// `(x − mean) / √(var + ε) · γ + β` over the last dimension of `[N, d]`.
    fn row_layer_norm(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// The backward, on the backend that runs it (outside the dispatch extension: it
/// returns three tensors).
pub trait LayerNormBackward: Backend {
    /// The gradients of `x`, `γ` and `β` from `x`, `γ` and the output's gradient.
    fn row_layer_norm_backward(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        grad: FloatTensor<Self>,
    ) -> [FloatTensor<Self>; 3];
}

const ROWS_PER_TASK: usize = 64;

impl LayerNormOps for Flex {
    fn row_layer_norm(x: FlexTensor, gamma: FlexTensor, beta: FlexTensor) -> FlexTensor {
        let (x, gamma, beta) = (writable(x), writable(gamma), writable(beta));
        let shape = x.layout().shape().clone();
        let d = shape[shape.num_dims() - 1];
        let n = shape.num_elements();
        let input = &x.storage::<f32>()[..n];
        let (gamma, beta) = (&gamma.storage::<f32>()[..d], &beta.storage::<f32>()[..d]);
        let mut out = vec![0.0f32; n];
        out.par_chunks_mut(d * ROWS_PER_TASK)
            .zip(input.par_chunks(d * ROWS_PER_TASK))
            .for_each(|(y, x)| {
                simd::dispatch(
                    #[inline(always)]
                    || {
                        for (y, x) in y.chunks_exact_mut(d).zip(x.chunks_exact(d)) {
                            let (mean, rstd) = moments(x);
                            for (((y, &x), &g), &b) in y.iter_mut().zip(x).zip(gamma).zip(beta) {
                                *y = (x - mean) * rstd * g + b;
                            }
                        }
                    },
                )
            });
        f32_tensor(out, shape)
    }
}

impl LayerNormBackward for Flex {
    fn row_layer_norm_backward(
        x: FlexTensor,
        gamma: FlexTensor,
        grad: FlexTensor,
    ) -> [FlexTensor; 3] {
        let (x, gamma) = (writable(x), writable(gamma));
        // In place: the output's gradient becomes the input's.
        let mut dx = writable(grad);
        let shape = x.layout().shape().clone();
        let d = shape[shape.num_dims() - 1];
        let n = shape.num_elements();
        let input = &x.storage::<f32>()[..n];
        let gamma = &gamma.storage::<f32>()[..d];
        // Each task's partial sums of γ's and β's gradients, added up afterwards.
        let partials: Vec<(Vec<f32>, Vec<f32>)> = dx.storage_mut::<f32>()[..n]
            .par_chunks_mut(d * ROWS_PER_TASK)
            .zip(input.par_chunks(d * ROWS_PER_TASK))
            .map(|(g, x)| {
                let (mut dgamma, mut dbeta) = (vec![0.0f32; d], vec![0.0f32; d]);
                simd::dispatch(
                    #[inline(always)]
                    || {
                        for (g, x) in g.chunks_exact_mut(d).zip(x.chunks_exact(d)) {
                            backward_row(x, gamma, g, &mut dgamma, &mut dbeta);
                        }
                    },
                );
                (dgamma, dbeta)
            })
            .collect();
        let (mut dgamma, mut dbeta) = (vec![0.0f32; d], vec![0.0f32; d]);
        for (pg, pb) in &partials {
            dgamma.iter_mut().zip(pg).for_each(|(a, b)| *a += b);
            dbeta.iter_mut().zip(pb).for_each(|(a, b)| *a += b);
        }
        [dx, f32_tensor(dgamma, [d]), f32_tensor(dbeta, [d])]
    }
}

/// A row's mean and 1 / √(variance + ε) (two passes: no cancellation).
#[inline(always)]
fn moments(x: &[f32]) -> (f32, f32) {
    let d = x.len() as f32;
    let mean = x.iter().sum::<f32>() / d;
    let var = x.iter().map(|&v| (v - mean) * (v - mean)).sum::<f32>() / d;
    (mean, 1.0 / (var + EPSILON).sqrt())
}

/// One row: γ's and β's gradients added to `dgamma`, `dbeta`; `g` (the output's
/// gradient) overwritten with the input's.
#[inline(always)]
fn backward_row(x: &[f32], gamma: &[f32], g: &mut [f32], dgamma: &mut [f32], dbeta: &mut [f32]) {
    let d = x.len() as f32;
    let (mean, rstd) = moments(x);
    let (mut sum_gy, mut sum_gy_xhat) = (0.0f32, 0.0f32);
    for (((&x, &g), &gm), (dg, db)) in x
        .iter()
        .zip(g.iter())
        .zip(gamma)
        .zip(dgamma.iter_mut().zip(dbeta.iter_mut()))
    {
        let xhat = (x - mean) * rstd;
        *dg += g * xhat;
        *db += g;
        sum_gy += g * gm;
        sum_gy_xhat += g * gm * xhat;
    }
    let (mean_gy, mean_gy_xhat) = (sum_gy / d, sum_gy_xhat / d);
    for ((g, &x), &gm) in g.iter_mut().zip(x).zip(gamma) {
        let xhat = (x - mean) * rstd;
        *g = rstd * (*g * gm - mean_gy - xhat * mean_gy_xhat);
    }
}

impl<B: Backend + LayerNormOps + LayerNormBackward, C: CheckpointStrategy> LayerNormOps
    for Autodiff<B, C>
{
    fn row_layer_norm(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        #[derive(Debug)]
        struct RowLayerNorm;

        impl<B: Backend + LayerNormBackward> Backward<B, 3> for RowLayerNorm {
            type State = (B::FloatTensorPrimitive, B::FloatTensorPrimitive);

            fn backward(
                self,
                ops: Ops<Self::State, 3>,
                grads: &mut Gradients,
                _checkpointer: &mut Checkpointer,
            ) {
                let (x, gamma) = ops.state;
                let grad = grads.consume::<B>(&ops.node);
                let parts = B::row_layer_norm_backward(x, gamma, grad);
                for (parent, g) in ops.parents.into_iter().zip(parts) {
                    if let Some(node) = parent {
                        grads.register::<B>(node.id, g);
                    }
                }
            }
        }

        match RowLayerNorm
            .prepare::<C>([x.node(), gamma.node(), beta.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (x, gamma, beta) = (
                    x.into_primitive(),
                    gamma.into_primitive(),
                    beta.into_primitive(),
                );
                let y = B::row_layer_norm(x.clone(), gamma.clone(), beta);
                prep.finish((x, gamma), y)
            }
            OpsKind::UnTracked(prep) => prep.finish(B::row_layer_norm(
                x.into_primitive(),
                gamma.into_primitive(),
                beta.into_primitive(),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::LayerNormConfig;
    use burn::tensor::Device;
    use burn::tensor::{TensorData, Tolerance};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `n` values spread evenly round `mean` with standard deviation `std`, from a
    /// seeded generator: the same every run, whatever else draws from burn's RNG.
    fn spread(rng: &mut ChaCha8Rng, n: usize, mean: f32, std: f32) -> Vec<f32> {
        let half = std * 3f32.sqrt();
        (0..n)
            .map(|_| mean + rng.random_range(-half..half))
            .collect()
    }

    #[test]
    fn the_values_and_gradients_are_burns_layer_norm() {
        let device = Device::flex().autodiff();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut tensor = |shape: Vec<usize>, mean, std| {
            let n = shape.iter().product();
            TensorData::new(spread(&mut rng, n, mean, std), shape)
        };
        let mut norm = LayerNormConfig::new(24).init(&device);
        // Parameters that are not the identity's, so that their gradients matter.
        let (gamma, beta) = (tensor(vec![24], 1.0, 0.5), tensor(vec![24], 0.0, 0.5));
        norm.gamma = norm
            .gamma
            .map(|_| Tensor::from_data(gamma, &device).require_grad());
        norm.beta = norm
            .beta
            .map(|b| b.map(|_| Tensor::from_data(beta, &device).require_grad()));
        let data = tensor(vec![203, 24], 0.5, 2.0);
        let weights = Tensor::<2>::from_data(tensor(vec![203, 24], 0.0, 1.0), &device);
        let run = |f: &dyn Fn(Tensor<2>) -> Tensor<2>| -> [TensorData; 4] {
            let x = Tensor::<2>::from_data(data.clone(), &device).require_grad();
            let y = f(x.clone());
            let g = (y.clone() * weights.clone()).sum().backward();
            let beta = norm.beta.as_ref().expect("a bias").val();
            [
                y.into_data(),
                x.grad(&g).expect("x's gradient").into_data(),
                norm.gamma.val().grad(&g).expect("γ's gradient").into_data(),
                beta.grad(&g).expect("β's gradient").into_data(),
            ]
        };
        let got = run(&|x| layer_norm(&norm, x));
        let want = run(&|x| norm.forward(x));
        // γ's gradients sum 203 rows and reach 40 or more, where f32 rounding alone (in a
        // different order from burn's) differs by more than 2e-5: 2e-5 or 8 ulp
        // (1e-6 relative), whichever is more.
        for (got, want) in got.iter().zip(&want) {
            got.assert_approx_eq::<f32>(want, Tolerance::rel_abs(1e-6, 2e-5));
        }
    }
}
