//! Causal attention as one operation on burn-flex, forward and backward, one (batch,
//! head) pair at a time.
//!
//! Composed from burn's operations, attention writes its `[B, H, T, T]` scores, weights
//! and their gradients to memory between steps (each a zero-filled, then copied, new
//! buffer on flex); here each pair's `T × T` block is computed, normalised and
//! multiplied while it sits in cache, with the matrix products called on `gemm` (the
//! crate burn-flex itself uses) directly. Forward: `S = QKᵀ/√d`, `P = causal
//! softmax(S)` (kept for the backward), `O = PV`. Backward: `dV = PᵀdO`, `dP = dO Vᵀ`,
//! `dS = P ⊙ (dP − Σ P ⊙ dP)`, `dQ = dS K/√d`, `dK = dSᵀ Q/√d`; the `T × T` `dP` never
//! leaves its thread's scratch buffer.

use super::kernels::{on_flex_f32, writable};
use super::softmax::{backward_row, forward_row};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::{FlexTensor, Layout};
use burn::backend::{Autodiff, Backend, Dispatch, Flex, backend_extension, tensor::FloatTensor};
use burn::tensor::module::attention;
use burn::tensor::ops::AttentionModuleOptions;
use burn::tensor::{Bytes, DType, Tensor};
use rayon::prelude::*;

/// Softmax attention of `q` over `k`, `v` (`[B, H, T, d/h]`), query i seeing keys 0..=i:
/// this operation on flex (f32), burn's `attention()` (PyTorch's SDPA on LibTorch, flash
/// attention on CUDA) elsewhere.
pub fn fused_causal_attention(q: Tensor<4>, k: Tensor<4>, v: Tensor<4>) -> Tensor<4> {
    if on_flex_f32(&q) {
        Tensor::from_dispatch(<Dispatch as FusedAttentionOps>::fused_causal_attention(
            q.into_dispatch(),
            k.into_dispatch(),
            v.into_dispatch(),
        ))
    } else {
        let options = AttentionModuleOptions {
            is_causal: true,
            ..Default::default()
        };
        attention(q, k, v, None, None, options)
    }
}

#[backend_extension(Flex, Autodiff)]
pub trait FusedAttentionOps: Backend {
    /// See [`fused_causal_attention`].
    fn fused_causal_attention(
        q: FloatTensor<Self>,
        k: FloatTensor<Self>,
        v: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// The parts that run on the concrete backend (outside the dispatch extension: they
/// return several tensors).
pub trait FusedAttentionKernels: Backend {
    /// The output and the attention weights `P` `[B, H, T, T]`.
    fn attention_forward(
        q: FloatTensor<Self>,
        k: FloatTensor<Self>,
        v: FloatTensor<Self>,
    ) -> [FloatTensor<Self>; 2];
    /// The gradients of `q`, `k`, `v` from them, `P` and the output's gradient.
    fn attention_backward(
        q: FloatTensor<Self>,
        k: FloatTensor<Self>,
        v: FloatTensor<Self>,
        p: FloatTensor<Self>,
        grad: FloatTensor<Self>,
    ) -> [FloatTensor<Self>; 3];
}

impl FusedAttentionOps for Flex {
    fn fused_causal_attention(q: FlexTensor, k: FlexTensor, v: FlexTensor) -> FlexTensor {
        let [o, _] = Flex::attention_forward(q, k, v);
        o
    }
}

/// `[B, H, T, d]` → (B·H, T, d).
fn dims(t: &FlexTensor) -> (usize, usize, usize) {
    let s = t.layout().shape();
    assert_eq!(s.num_dims(), 4, "attention takes [B, H, T, d/h] tensors");
    (s[0] * s[1], s[2], s[3])
}

fn tensor(values: Vec<f32>, like: &FlexTensor, last: usize) -> FlexTensor {
    let mut shape = like.layout().shape().clone();
    let rank = shape.num_dims();
    shape[rank - 1] = last;
    FlexTensor::new(
        Bytes::from_elems(values),
        Layout::contiguous(shape),
        DType::F32,
    )
}

impl FusedAttentionKernels for Flex {
    fn attention_forward(q: FlexTensor, k: FlexTensor, v: FlexTensor) -> [FlexTensor; 2] {
        let (q, k, v) = (writable(q), writable(k), writable(v));
        let (pairs, t, d) = dims(&q);
        let scale = 1.0 / (d as f32).sqrt();
        let (qs, ks, vs) = (
            &q.storage::<f32>()[..pairs * t * d],
            &k.storage::<f32>()[..pairs * t * d],
            &v.storage::<f32>()[..pairs * t * d],
        );
        let mut p = vec![0.0f32; pairs * t * t];
        let mut o = vec![0.0f32; pairs * t * d];
        p.par_chunks_mut(t * t)
            .zip(o.par_chunks_mut(t * d))
            .enumerate()
            .for_each(|(pair, (p, o))| {
                let at = pair * t * d..(pair + 1) * t * d;
                let (q, k, v) = (&qs[at.clone()], &ks[at.clone()], &vs[at]);
                // S = Q Kᵀ / √d, then each row's causal softmax, in place.
                let kt = Matrix::new(k, d, t, 1, d);
                product(p, Matrix::new(q, t, d, d, 1), kt, scale);
                for (i, row) in p.chunks_exact_mut(t).enumerate() {
                    forward_row(row, i);
                }
                let p = Matrix::new(p, t, t, t, 1);
                product(o, p, Matrix::new(v, t, d, d, 1), 1.0);
            });
        let p = tensor(p, &q, t);
        [tensor(o, &q, d), p]
    }

    fn attention_backward(
        q: FlexTensor,
        k: FlexTensor,
        v: FlexTensor,
        p: FlexTensor,
        grad: FlexTensor,
    ) -> [FlexTensor; 3] {
        let (q, k, v, p, grad) = (
            writable(q),
            writable(k),
            writable(v),
            writable(p),
            writable(grad),
        );
        let (pairs, t, d) = dims(&q);
        let scale = 1.0 / (d as f32).sqrt();
        let n = pairs * t * d;
        let (qs, ks, vs, gs) = (
            &q.storage::<f32>()[..n],
            &k.storage::<f32>()[..n],
            &v.storage::<f32>()[..n],
            &grad.storage::<f32>()[..n],
        );
        let ps = &p.storage::<f32>()[..pairs * t * t];
        let (mut dq, mut dk, mut dv) = (vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]);
        dq.par_chunks_mut(t * d)
            .zip(dk.par_chunks_mut(t * d))
            .zip(dv.par_chunks_mut(t * d))
            .enumerate()
            .for_each_init(
                || vec![0.0f32; t * t],
                |ds, (pair, ((dq, dk), dv))| {
                    let at = pair * t * d..(pair + 1) * t * d;
                    let (q, k, v, g) = (&qs[at.clone()], &ks[at.clone()], &vs[at.clone()], &gs[at]);
                    let p = &ps[pair * t * t..(pair + 1) * t * t];
                    // dV = Pᵀ dO.
                    product(
                        dv,
                        Matrix::new(p, t, t, 1, t),
                        Matrix::new(g, t, d, d, 1),
                        1.0,
                    );
                    // dP = dO Vᵀ, then dS row by row, in place.
                    product(
                        ds,
                        Matrix::new(g, t, d, d, 1),
                        Matrix::new(v, d, t, 1, d),
                        1.0,
                    );
                    for (i, (ds, p)) in ds.chunks_exact_mut(t).zip(p.chunks_exact(t)).enumerate() {
                        backward_row(p, i, ds);
                    }
                    // dQ = dS K / √d, dK = dSᵀ Q / √d.
                    product(
                        dq,
                        Matrix::new(ds, t, t, t, 1),
                        Matrix::new(k, t, d, d, 1),
                        scale,
                    );
                    product(
                        dk,
                        Matrix::new(ds, t, t, 1, t),
                        Matrix::new(q, t, d, d, 1),
                        scale,
                    );
                },
            );
        [tensor(dq, &q, d), tensor(dk, &q, d), tensor(dv, &q, d)]
    }
}

/// A read-only `rows × cols` matrix in `data`, element (i, j) at `i·rs + j·cs`.
#[derive(Clone, Copy)]
struct Matrix<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a> Matrix<'a> {
    fn new(data: &'a [f32], rows: usize, cols: usize, rs: usize, cs: usize) -> Matrix<'a> {
        assert!(rows > 0 && cols > 0, "an empty matrix");
        assert!(
            (rows - 1) * rs + (cols - 1) * cs < data.len(),
            "a matrix larger than its data"
        );
        Matrix {
            data,
            rows,
            cols,
            rs,
            cs,
        }
    }
}

/// `out` (row-major, `a.rows × b.cols`) := `scale · a b`, on this thread.
fn product(out: &mut [f32], a: Matrix<'_>, b: Matrix<'_>, scale: f32) {
    assert_eq!(a.cols, b.rows, "inner dimensions");
    let (m, n, k) = (a.rows, b.cols, a.cols);
    assert!(out.len() >= m * n, "an output smaller than the product");
    // SAFETY: `Matrix::new` checked that every element (i, j) of `a` and `b` lies in
    // its slice, and `out` holds the m × n row-major result; `read_dst` is false, so
    // gemm writes `out` without reading it; the three do not overlap (`out` is borrowed
    // mutably).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out.as_mut_ptr(),
            1,
            n as isize,
            false,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            0.0,
            scale,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

impl<B: Backend + FusedAttentionKernels, C: CheckpointStrategy> FusedAttentionOps
    for Autodiff<B, C>
{
    fn fused_causal_attention(
        q: FloatTensor<Self>,
        k: FloatTensor<Self>,
        v: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        #[derive(Debug)]
        struct FusedAttention;

        impl<B: Backend + FusedAttentionKernels> Backward<B, 3> for FusedAttention {
            type State = [B::FloatTensorPrimitive; 4];

            fn backward(
                self,
                ops: Ops<Self::State, 3>,
                grads: &mut Gradients,
                _checkpointer: &mut Checkpointer,
            ) {
                let [q, k, v, p] = ops.state;
                let grad = grads.consume::<B>(&ops.node);
                let parts = B::attention_backward(q, k, v, p, grad);
                for (parent, g) in ops.parents.into_iter().zip(parts) {
                    if let Some(node) = parent {
                        grads.register::<B>(node.id, g);
                    }
                }
            }
        }

        match FusedAttention
            .prepare::<C>([q.node(), k.node(), v.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (q, k, v) = (q.into_primitive(), k.into_primitive(), v.into_primitive());
                let [o, p] = B::attention_forward(q.clone(), k.clone(), v.clone());
                prep.finish([q, k, v, p], o)
            }
            OpsKind::UnTracked(prep) => {
                let [o, _] = B::attention_forward(
                    q.into_primitive(),
                    k.into_primitive(),
                    v.into_primitive(),
                );
                prep.finish(o)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::activation::softmax;
    use burn::tensor::{Device, Distribution, TensorData, Tolerance};

    fn reference(q: Tensor<4>, k: Tensor<4>, v: Tensor<4>) -> Tensor<4> {
        let [_, _, t, d] = q.dims();
        let scores = q.matmul(k.swap_dims(2, 3)).div_scalar((d as f64).sqrt());
        let hidden = Tensor::<2, burn::tensor::Bool>::tril_mask([t, t], 0, &scores.device())
            .unsqueeze::<4>();
        softmax(scores.mask_fill(hidden, f32::NEG_INFINITY), 3).matmul(v)
    }

    #[test]
    fn values_and_gradients_are_those_of_the_composed_attention() {
        let device = Device::flex().autodiff();
        let shape = [2, 3, 11, 4];
        let data = |seed| {
            let d = Distribution::Normal(0.0, 1.0 + seed as f64);
            Tensor::<4>::random(shape, d, &Device::flex()).into_data()
        };
        let (qd, kd, vd) = (data(0), data(1), data(2));
        let weights = Tensor::<4>::random(shape, Distribution::Normal(0.0, 1.0), &device);
        let run = |f: &dyn Fn(Tensor<4>, Tensor<4>, Tensor<4>) -> Tensor<4>| -> [TensorData; 4] {
            let leaf = |d: &TensorData| Tensor::<4>::from_data(d.clone(), &device).require_grad();
            let (q, k, v) = (leaf(&qd), leaf(&kd), leaf(&vd));
            let y = f(q.clone(), k.clone(), v.clone());
            let g = (y.clone() * weights.clone()).sum().backward();
            let grad = |x: &Tensor<4>| x.grad(&g).expect("a gradient").into_data();
            [y.into_data(), grad(&q), grad(&k), grad(&v)]
        };
        let got = run(&fused_causal_attention);
        let want = run(&reference);
        for (got, want) in got.iter().zip(&want) {
            got.assert_approx_eq::<f32>(want, Tolerance::absolute(2e-5));
        }
    }
}
