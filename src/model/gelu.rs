//! GELU, `x Φ(x)` with the exact (erf) normal CDF, as one operation with its own
//! backward pass on burn-flex.
//!
//! burn-flex 0.22 evaluates GELU and its derivative element by element with libm's
//! scalar `erf` and `exp` on one thread: for `base` at batch 32 that was a tenth of a
//! training step (the MLP's `[B·T, 4d]` activations, six layers). Here both run
//! vectorised and split across threads, with an `erf` within 2·10⁻⁷ of libm's. The
//! other backends use burn's own GELU.

use super::kernels::{exp, f32_tensor, on_flex_f32, simd, writable};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind, unary};
use burn::backend::flex::FlexTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, backend_extension, tensor::FloatTensor};
use burn::tensor::Tensor;
use rayon::prelude::*;

/// GELU with the exact normal CDF, as `burn::tensor::activation::gelu`.
pub fn gelu<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    if on_flex_f32(&x) {
        Tensor::from_dispatch(<Dispatch as GeluOps>::exact_gelu(x.into_dispatch()))
    } else {
        burn::tensor::activation::gelu(x)
    }
}

#[backend_extension(Flex, Autodiff)]
pub trait GeluOps: Backend {
    /// See [`gelu`].
    fn exact_gelu(x: FloatTensor<Self>) -> FloatTensor<Self>;
    /// The gradient of the input from the input and the output's gradient.
    fn exact_gelu_backward(x: FloatTensor<Self>, grad: FloatTensor<Self>) -> FloatTensor<Self>;
}

impl GeluOps for Flex {
    fn exact_gelu(x: FlexTensor) -> FlexTensor {
        let x = writable(x);
        let n = x.layout().num_elements();
        let input = &x.storage::<f32>()[..n];
        // Not `FlexTensor::empty`, which copies its zeroed buffer once more to align it.
        let mut out = vec![0.0f32; n];
        blocks(&mut out, |offset, y| {
            let x = &input[offset..offset + y.len()];
            simd::dispatch(
                #[inline(always)]
                || forward_block(x, y),
            )
        });
        f32_tensor(out, x.layout().shape().clone())
    }

    fn exact_gelu_backward(x: FlexTensor, grad: FlexTensor) -> FlexTensor {
        let x = writable(x);
        // In place: the output's gradient is not needed again.
        let mut out = writable(grad);
        let n = out.layout().num_elements();
        let input = &x.storage::<f32>()[..n];
        blocks(&mut out.storage_mut::<f32>()[..n], |offset, g| {
            let x = &input[offset..offset + g.len()];
            simd::dispatch(
                #[inline(always)]
                || backward_block(x, g),
            )
        });
        out
    }
}

impl<B: Backend + GeluOps, C: CheckpointStrategy> GeluOps for Autodiff<B, C> {
    fn exact_gelu(x: FloatTensor<Self>) -> FloatTensor<Self> {
        #[derive(Debug)]
        struct Gelu;

        impl<B: Backend + GeluOps> Backward<B, 1> for Gelu {
            type State = B::FloatTensorPrimitive;

            fn backward(
                self,
                ops: Ops<Self::State, 1>,
                grads: &mut Gradients,
                _checkpointer: &mut Checkpointer,
            ) {
                let input = ops.state;
                unary::<B, _>(ops.parents, ops.node, grads, |grad| {
                    B::exact_gelu_backward(input, grad)
                });
            }
        }

        match Gelu.prepare::<C>([x.node()]).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let input = x.into_primitive();
                prep.finish(input.clone(), B::exact_gelu(input))
            }
            OpsKind::UnTracked(prep) => prep.finish(B::exact_gelu(x.into_primitive())),
        }
    }

    fn exact_gelu_backward(_x: FloatTensor<Self>, _grad: FloatTensor<Self>) -> FloatTensor<Self> {
        unreachable!("the backward runs on the inner backend")
    }
}

// The kernels are `inline(always)` so that each is compiled inside `simd::dispatch`'s
// AVX2 function, not called from it.

#[inline(always)]
fn forward_block(x: &[f32], y: &mut [f32]) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y = 0.5 * x * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2));
    }
}

/// d/dx x Φ(x) = Φ(x) + x φ(x).
#[inline(always)]
fn backward_block(x: &[f32], g: &mut [f32]) {
    const INV_SQRT_2PI: f32 = 0.398_942_3;
    for (g, &x) in g.iter_mut().zip(x) {
        let cdf = 0.5 * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2));
        let pdf = INV_SQRT_2PI * exp(-0.5 * x * x);
        *g *= cdf + x * pdf;
    }
}

/// Runs `f(offset, block)` over `out` in parallel blocks.
fn blocks(out: &mut [f32], f: impl Fn(usize, &mut [f32]) + Sync) {
    const BLOCK: usize = 16 * 1024;
    out.par_chunks_mut(BLOCK)
        .enumerate()
        .for_each(|(i, y)| f(i * BLOCK, y));
}

/// The error function in branch-free arithmetic that compilers vectorise: its Taylor
/// series to x²¹ for |x| < 1 (the terms left are under 10⁻⁸ there), Abramowitz and
/// Stegun 7.1.26 (absolute error under 1.5·10⁻⁷) beyond, where its `1 − …` does not
/// cancel.
#[inline(always)]
fn erf(x: f32) -> f32 {
    const P: f32 = 0.327_591_1;
    const A: [f32; 5] = [
        0.254_829_6,
        -0.284_496_74,
        1.421_413_7,
        -1.453_152_1,
        1.061_405_4,
    ];
    // 2/√π · (−1)ⁿ / (n! (2n + 1)), n = 0..=10.
    const T: [f32; 11] = [
        std::f32::consts::FRAC_2_SQRT_PI,
        -0.376_126_4,
        0.112_837_92,
        -0.026_866_17,
        0.005_223_977,
        -8.548_327e-4,
        1.205_533_1e-4,
        -1.492_565e-5,
        1.646_211_4e-6,
        -1.636_584_5e-7,
        1.480_719_3e-8,
    ];
    let a = x.abs();
    let t = 1.0 / (1.0 + P * a);
    let poly = t * (A[0] + t * (A[1] + t * (A[2] + t * (A[3] + t * A[4]))));
    let far = (1.0 - poly * exp(-a * a)).copysign(x);
    let z = x * x;
    let mut near = T[10];
    for c in T[..10].iter().rev() {
        near = near * z + c;
    }
    let near = x * near;
    if a < 1.0 { near } else { far }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;
    use burn::tensor::{Distribution, TensorData, Tolerance};

    #[test]
    fn erf_is_close_to_libms() {
        // The reference GELU's erf: burn-flex's is libm's.
        let xs: Vec<f32> = (0..=40_000).map(|i| -6.0 + i as f32 * 0.0003).collect();
        let want = Tensor::<1>::from_floats(xs.as_slice(), &Device::flex())
            .erf()
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32 values");
        let worst = xs
            .iter()
            .zip(want)
            .map(|(&x, want)| (erf(x) - want).abs())
            .fold(0.0, f32::max);
        eprintln!("largest error {worst:e}");
        assert!(worst < 2e-7, "largest error {worst:e}");
    }

    #[test]
    fn gelu_and_its_gradient_are_burns() {
        let device = Device::flex().autodiff();
        let data = Tensor::<2>::random([37, 101], Distribution::Normal(0.0, 3.0), &Device::flex())
            .into_data();
        let weights = Tensor::<2>::random([37, 101], Distribution::Normal(0.0, 1.0), &device);
        let run = |f: fn(Tensor<2>) -> Tensor<2>| -> (TensorData, TensorData) {
            let x = Tensor::<2>::from_data(data.clone(), &device).require_grad();
            let y = f(x.clone());
            let g = (y.clone() * weights.clone()).sum().backward();
            (y.into_data(), x.grad(&g).expect("a gradient").into_data())
        };
        let (y, dx) = run(gelu);
        let (y_ref, dx_ref) = run(burn::tensor::activation::gelu);
        y.assert_approx_eq::<f32>(&y_ref, Tolerance::absolute(1e-6));
        dx.assert_approx_eq::<f32>(&dx_ref, Tolerance::absolute(1e-6));
    }
}
