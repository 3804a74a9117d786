//! Vectorisable arithmetic for dtzoo's own burn-flex kernels ([`super::softmax`],
//! [`super::gelu`]): an `exp` without a libm call, reductions in vector lanes, and
//! running a kernel compiled for AVX2 where the CPU has it.

use burn::backend::flex::{FlexTensor, Layout};
use burn::tensor::{Bytes, DType, Device, Shape, Tensor};

/// Whether dtzoo's own kernels take `t`: an f32 tensor on burn-flex (with or without
/// autodiff). Elsewhere the operations use burn's.
pub fn on_flex_f32<const D: usize>(t: &Tensor<D>) -> bool {
    t.dtype() == DType::F32 && t.device().inner() == Device::flex()
}

/// `t` as a contiguous tensor from offset 0 whose buffer [`FlexTensor::storage_mut`]
/// writes in place when nothing else holds it (and copies first otherwise): a kernel's
/// output can then reuse an input that is not needed again, with no allocation.
pub fn writable(t: FlexTensor) -> FlexTensor {
    if t.is_contiguous() && t.layout().start_offset() == 0 {
        t
    } else {
        t.to_contiguous()
    }
}

/// A contiguous f32 tensor of `shape` holding `values` (a kernel's output, taken over
/// without a copy).
pub fn f32_tensor(values: Vec<f32>, shape: impl Into<Shape>) -> FlexTensor {
    FlexTensor::new(
        Bytes::from_elems(values),
        Layout::contiguous(shape.into()),
        DType::F32,
    )
}

/// A reduction of `x` in eight independent lanes (which compilers turn into vector
/// registers; a single running value would be one long dependency chain), merged at
/// the end with `merge`.
#[inline(always)]
pub fn lanes(
    x: &[f32],
    init: f32,
    step: impl Fn(f32, f32) -> f32,
    merge: impl Fn(f32, f32) -> f32,
) -> f32 {
    let mut acc = [init; 8];
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, &v) in acc.iter_mut().zip(c) {
            *a = step(*a, v);
        }
    }
    let mut total = acc.into_iter().fold(init, &merge);
    for &v in rest {
        total = step(total, v);
    }
    total
}

/// `e^x` for x ≤ 0 (the shifted scores) in plain arithmetic that compilers vectorise:
/// `2^n · p(r)` with x = n ln 2 + r, |r| ≤ ln 2 / 2, and a degree-6 polynomial for e^r
/// (relative error under 3·10⁻⁷); about 10⁻³⁸ (nothing, beside the row's maximum's 1)
/// below −87.
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Adding and subtracting 1.5 · 2^23 rounds to the nearest integer in any vector unit.
    const ROUND: f32 = 12_582_912.0;
    let x = x.max(-87.0);
    let n = (x * LOG2E + ROUND) - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    let scale = f32::from_bits(((n as i32 + 127) << 23) as u32);
    p * scale
}

/// Runs a kernel compiled for AVX2 and FMA where the CPU has them (8 lanes instead of
/// SSE2's 4), for the baseline otherwise.
pub mod simd {
    #[inline(always)]
    pub fn dispatch<R>(f: impl FnOnce() -> R) -> R {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has the features the function is compiled for.
                return unsafe { avx2(f) };
            }
        }
        f()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn avx2<R>(f: impl FnOnce() -> R) -> R {
        f()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_close_to_the_standard_library() {
        for i in 0..=20_000 {
            let x = -87.0 + i as f32 * 0.00435;
            let (got, want) = (exp(x), x.exp());
            assert!(
                (got - want).abs() <= 3e-7 * want,
                "exp({x}) = {got}, want {want}"
            );
        }
        for x in [-87.5, -100.0, -1e6, f32::NEG_INFINITY] {
            assert!(exp(x) < 2e-38, "exp({x}) = {}", exp(x));
        }
    }
}
