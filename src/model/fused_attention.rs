//! Causal multi-head self-attention as one operation on burn-flex, forward and
//! backward, from the fused q/k/v projection to the heads' concatenated outputs.
//!
//! Composed from burn's operations, attention permutes the `[B·T, 3d]` projection into
//! per-head `[B, H, T, d/h]` copies, writes its `[B, H, T, T]` scores, weights and their
//! gradients to memory between steps (each a zero-filled, then copied, new buffer on
//! flex) and permutes the output back (and, in the backward, every gradient the other
//! way). Here each (batch, head) pair reads its queries, keys and values where the
//! projection put them (strided), computes, normalises and multiplies its `T × T` block
//! while it sits in cache, and writes its output columns straight into the `[B·T, d]`
//! result; the matrix products are `gemm` (the crate burn-flex itself uses) called
//! directly. Forward: `S = QKᵀ/√d`, `P = causal softmax(S)` (kept for the backward),
//! `O = PV`. Backward: `dV = PᵀdO`, `dP = dO Vᵀ`, `dS = P ⊙ (dP − Σ P ⊙ dP)`,
//! `dQ = dS K/√d`, `dK = dSᵀ Q/√d`, written into the projection's gradient; the `T × T`
//! `dP` never leaves its thread's scratch buffer.

use super::kernels::{f32_tensor, on_flex_f32, writable};
use super::softmax::{backward_row, forward_row};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, backend_extension, tensor::FloatTensor};
use burn::tensor::Tensor;
use burn::tensor::module::attention;
use burn::tensor::ops::AttentionModuleOptions;
use rayon::prelude::*;

/// Causal self-attention of `sequences` sequences of T tokens from their fused
/// projection `qkv` `[B·T, 3d]` (each token's queries, keys, then values; in each, the
/// `heads` heads side by side): the heads' outputs side by side, `[B·T, d]`, token t of
/// a sequence seeing its tokens 0..=t. This operation on flex (f32), burn's
/// `attention()` (PyTorch's SDPA on LibTorch, flash attention on CUDA) elsewhere.
pub fn causal_self_attention(qkv: Tensor<2>, sequences: usize, heads: usize) -> Tensor<2> {
    if on_flex_f32(&qkv) {
        Tensor::from_dispatch(<Dispatch as FusedAttentionOps>::causal_self_attention(
            qkv.into_dispatch(),
            sequences,
            heads,
        ))
    } else {
        composed(qkv, sequences, heads)
    }
}

/// [`causal_self_attention`] from burn's operations.
fn composed(qkv: Tensor<2>, b: usize, h: usize) -> Tensor<2> {
    let [bt, width] = qkv.dims();
    let (t, d) = (bt / b, width / 3);
    // [B, T, 3, H, d/h] → [3, B, H, T, d/h]
    let qkv = qkv.reshape([b, t, 3, h, d / h]).permute([2, 0, 3, 1, 4]);
    let part = |i: usize| qkv.clone().narrow(0, i, 1).reshape([b, h, t, d / h]);
    let options = AttentionModuleOptions {
        is_causal: true,
        ..Default::default()
    };
    let y = attention(part(0), part(1), part(2), None, None, options);
    y.swap_dims(1, 2).reshape([bt, d])
}

#[backend_extension(Flex, Autodiff)]
pub trait FusedAttentionOps: Backend {
    /// See [`causal_self_attention`].
    fn causal_self_attention(
        qkv: FloatTensor<Self>,
        sequences: usize,
        heads: usize,
    ) -> FloatTensor<Self>;
}

/// The parts that run on the concrete backend (outside the dispatch extension: they
/// return several tensors).
pub trait FusedAttentionKernels: Backend {
    /// The output `[B·T, d]` and the attention weights `P` `[B, H, T, T]`.
    fn attention_forward(
        qkv: FloatTensor<Self>,
        sequences: usize,
        heads: usize,
    ) -> [FloatTensor<Self>; 2];
    /// The projection's gradient `[B·T, 3d]` from it, `P` and the output's gradient.
    fn attention_backward(
        qkv: FloatTensor<Self>,
        p: FloatTensor<Self>,
        grad: FloatTensor<Self>,
        sequences: usize,
        heads: usize,
    ) -> FloatTensor<Self>;
}

impl FusedAttentionOps for Flex {
    fn causal_self_attention(qkv: FlexTensor, sequences: usize, heads: usize) -> FlexTensor {
        let [o, _] = Flex::attention_forward(qkv, sequences, heads);
        o
    }
}

/// Where (batch, head) pair `pair`'s matrices lie: in the projection `[B·T, 3d]` (its
/// queries from `x`, keys from `x + d`, values from `x + 2d`, rows `3d` apart) and in
/// the output `[B·T, d]` (from `o`, rows `d` apart).
#[derive(Clone, Copy)]
struct Geometry {
    sequences: usize,
    heads: usize,
    /// Tokens a sequence.
    t: usize,
    /// Model width.
    d: usize,
    /// Head width.
    dh: usize,
}

impl Geometry {
    fn new(qkv: &FlexTensor, sequences: usize, heads: usize) -> Geometry {
        let s = qkv.layout().shape();
        assert_eq!(s.num_dims(), 2, "attention takes a [B·T, 3d] projection");
        let (bt, width) = (s[0], s[1]);
        assert!(
            sequences > 0 && bt.is_multiple_of(sequences),
            "{bt} tokens are not {sequences} sequences"
        );
        assert!(
            heads > 0 && width.is_multiple_of(3 * heads),
            "a projection {width} wide does not split into q, k, v of {heads} heads"
        );
        Geometry {
            sequences,
            heads,
            t: bt / sequences,
            d: width / 3,
            dh: width / 3 / heads,
        }
    }

    fn pairs(&self) -> usize {
        self.sequences * self.heads
    }

    /// Offsets of pair `pair`'s queries (keys and values follow at `+ d`, `+ 2d`) and
    /// of its output columns.
    fn offsets(&self, pair: usize) -> (usize, usize) {
        let (b, h) = (pair / self.heads, pair % self.heads);
        (
            b * self.t * 3 * self.d + h * self.dh,
            b * self.t * self.d + h * self.dh,
        )
    }

    /// Pair `pair`'s queries (`part` 0), keys (1) or values (2), `T × dh`, in `x`.
    fn input<'a>(&self, x: &'a [f32], pair: usize, part: usize) -> Matrix<'a> {
        let at = self.offsets(pair).0 + part * self.d;
        Matrix::new(&x[at..], self.t, self.dh, 3 * self.d, 1)
    }

    /// Pair `pair`'s rows of the output's gradient, `T × dh`, in `g` `[B·T, d]`.
    fn output<'a>(&self, g: &'a [f32], pair: usize) -> Matrix<'a> {
        let at = self.offsets(pair).1;
        Matrix::new(&g[at..], self.t, self.dh, self.d, 1)
    }
}

impl FusedAttentionKernels for Flex {
    fn attention_forward(qkv: FlexTensor, sequences: usize, heads: usize) -> [FlexTensor; 2] {
        let qkv = writable(qkv);
        let g = Geometry::new(&qkv, sequences, heads);
        let (t, dh, bt) = (g.t, g.dh, sequences * g.t);
        let scale = 1.0 / (dh as f32).sqrt();
        let x = &qkv.storage::<f32>()[..bt * 3 * g.d];
        let mut p = Vec::with_capacity(g.pairs() * t * t);
        let mut o = Vec::with_capacity(bt * g.d);
        let out = Scattered::new(&mut o, bt * g.d);
        p.spare_capacity_mut()[..g.pairs() * t * t]
            .par_chunks_mut(t * t)
            .enumerate()
            .for_each(|(pair, p)| {
                let p = p.as_mut_ptr().cast::<f32>();
                let (q, k, v) = (
                    g.input(x, pair, 0),
                    g.input(x, pair, 1),
                    g.input(x, pair, 2),
                );
                // SAFETY: `p` is this pair's own t × t chunk; gemm writes all of it
                // (without reading it) before the slice over it is made.
                let p = unsafe {
                    // S = Q Kᵀ / √d, then each row's causal softmax, in place.
                    product(p, t, q, k.t(), scale);
                    std::slice::from_raw_parts_mut(p, t * t)
                };
                for (i, row) in p.chunks_exact_mut(t).enumerate() {
                    forward_row(row, i);
                }
                // SAFETY: the pair's output block (T rows of its dh columns of its
                // sequence) is written by this pair only.
                unsafe {
                    let o = out.block(g.offsets(pair).1, t, dh, g.d);
                    product(o, g.d, Matrix::new(p, t, t, t, 1), v, 1.0);
                }
            });
        // SAFETY: the pairs' chunks of `p` tile it, and their output blocks tile `o`:
        // every element was written above.
        unsafe {
            p.set_len(g.pairs() * t * t);
            o.set_len(bt * g.d);
        }
        [
            f32_tensor(o, [bt, g.d]),
            f32_tensor(p, [sequences, heads, t, t]),
        ]
    }

    fn attention_backward(
        qkv: FlexTensor,
        p: FlexTensor,
        grad: FlexTensor,
        sequences: usize,
        heads: usize,
    ) -> FlexTensor {
        let (qkv, p, grad) = (writable(qkv), writable(p), writable(grad));
        let g = Geometry::new(&qkv, sequences, heads);
        let (t, dh, d, bt) = (g.t, g.dh, g.d, sequences * g.t);
        let scale = 1.0 / (dh as f32).sqrt();
        let x = &qkv.storage::<f32>()[..bt * 3 * d];
        let dy = &grad.storage::<f32>()[..bt * d];
        let ps = &p.storage::<f32>()[..g.pairs() * t * t];
        let mut dx = Vec::with_capacity(bt * 3 * d);
        let out = Scattered::new(&mut dx, bt * 3 * d);
        (0..g.pairs()).into_par_iter().for_each_init(
            || vec![0.0f32; t * t],
            |ds, pair| {
                let (q, k, v) = (
                    g.input(x, pair, 0),
                    g.input(x, pair, 1),
                    g.input(x, pair, 2),
                );
                let dout = g.output(dy, pair);
                let p = &ps[pair * t * t..(pair + 1) * t * t];
                let at = g.offsets(pair).0;
                // SAFETY: the pair's blocks of the projection's gradient (T rows of its
                // dh columns in each of q, k, v, of its sequence) are written by this
                // pair only; `ds` is this thread's scratch.
                unsafe {
                    // dV = Pᵀ dO.
                    let dv = out.block(at + 2 * d, t, dh, 3 * d);
                    product(dv, 3 * d, Matrix::new(p, t, t, t, 1).t(), dout, 1.0);
                    // dP = dO Vᵀ, then dS row by row, in place.
                    product(ds.as_mut_ptr(), t, dout, v.t(), 1.0);
                }
                for (i, (ds, p)) in ds.chunks_exact_mut(t).zip(p.chunks_exact(t)).enumerate() {
                    backward_row(p, i, ds);
                }
                let ds = Matrix::new(ds, t, t, t, 1);
                // SAFETY: as above.
                unsafe {
                    // dQ = dS K / √d, dK = dSᵀ Q / √d.
                    product(out.block(at, t, dh, 3 * d), 3 * d, ds, k, scale);
                    product(out.block(at + d, t, dh, 3 * d), 3 * d, ds.t(), q, scale);
                }
            },
        );
        // SAFETY: the pairs' blocks tile the gradient (each sequence's T rows, each
        // head's columns of q, k and v): every element was written above.
        unsafe { dx.set_len(bt * 3 * d) };
        f32_tensor(dx, [bt, 3 * d])
    }
}

/// An output buffer (a vector's spare capacity) that threads write in disjoint blocks.
struct Scattered {
    ptr: *mut f32,
    len: usize,
}

// SAFETY: `Scattered` hands out raw pointers only; the callers of `block` write
// disjoint blocks.
unsafe impl Sync for Scattered {}

impl Scattered {
    fn new(v: &mut Vec<f32>, len: usize) -> Scattered {
        let spare = &mut v.spare_capacity_mut()[..len];
        Scattered {
            ptr: spare.as_mut_ptr().cast(),
            len,
        }
    }

    /// The start of a `rows × cols` block at `offset`, rows `rs` apart.
    ///
    /// # Safety
    /// No other thread writes an element of the block while the pointer is used.
    unsafe fn block(&self, offset: usize, rows: usize, cols: usize, rs: usize) -> *mut f32 {
        assert!(
            rows > 0 && offset + (rows - 1) * rs + cols <= self.len,
            "a block outside its buffer"
        );
        // SAFETY: in bounds (checked above).
        unsafe { self.ptr.add(offset) }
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

    /// The transpose (a view: the strides swap).
    fn t(self) -> Matrix<'a> {
        Matrix {
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
            ..self
        }
    }
}

/// The `a.rows × b.cols` block at `out`, rows `out_rs` apart, := `scale · a b`, on this
/// thread.
///
/// # Safety
/// `out` points to such a block that nothing else reads or writes meanwhile, and that
/// does not overlap `a` or `b`.
unsafe fn product(out: *mut f32, out_rs: usize, a: Matrix<'_>, b: Matrix<'_>, scale: f32) {
    assert_eq!(a.cols, b.rows, "inner dimensions");
    let (m, n, k) = (a.rows, b.cols, a.cols);
    assert!(out_rs >= n, "output rows that overlap");
    // SAFETY: `Matrix::new` checked that every element (i, j) of `a` and `b` lies in
    // its slice; the caller vouches for `out`; `read_dst` is false, so gemm writes
    // `out` without reading it.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out,
            1,
            out_rs as isize,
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
    fn causal_self_attention(
        qkv: FloatTensor<Self>,
        sequences: usize,
        heads: usize,
    ) -> FloatTensor<Self> {
        #[derive(Debug)]
        struct FusedAttention;

        impl<B: Backend + FusedAttentionKernels> Backward<B, 1> for FusedAttention {
            /// The projection, the attention weights, sequences and heads.
            type State = (
                B::FloatTensorPrimitive,
                B::FloatTensorPrimitive,
                usize,
                usize,
            );

            fn backward(
                self,
                ops: Ops<Self::State, 1>,
                grads: &mut Gradients,
                _checkpointer: &mut Checkpointer,
            ) {
                let (qkv, p, sequences, heads) = ops.state;
                let grad = grads.consume::<B>(&ops.node);
                let [parent] = ops.parents;
                if let Some(node) = parent {
                    let dqkv = B::attention_backward(qkv, p, grad, sequences, heads);
                    grads.register::<B>(node.id, dqkv);
                }
            }
        }

        match FusedAttention
            .prepare::<C>([qkv.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let qkv = qkv.into_primitive();
                let [o, p] = B::attention_forward(qkv.clone(), sequences, heads);
                prep.finish((qkv, p, sequences, heads), o)
            }
            OpsKind::UnTracked(prep) => {
                let [o, _] = B::attention_forward(qkv.into_primitive(), sequences, heads);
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

    /// Attention spelled out: per-head copies, explicit mask, softmax, back.
    fn reference(qkv: Tensor<2>, b: usize, h: usize) -> Tensor<2> {
        let [bt, width] = qkv.dims();
        let (t, d) = (bt / b, width / 3);
        let qkv = qkv.reshape([b, t, 3, h, d / h]).permute([2, 0, 3, 1, 4]);
        let part = |i: usize| qkv.clone().narrow(0, i, 1).reshape([b, h, t, d / h]);
        let (q, k, v) = (part(0), part(1), part(2));
        let scores = q
            .matmul(k.swap_dims(2, 3))
            .div_scalar(((d / h) as f64).sqrt());
        let hidden = Tensor::<2, burn::tensor::Bool>::tril_mask([t, t], 0, &scores.device())
            .unsqueeze::<4>();
        let y = softmax(scores.mask_fill(hidden, f32::NEG_INFINITY), 3).matmul(v);
        y.swap_dims(1, 2).reshape([bt, d])
    }

    #[test]
    fn values_and_gradients_are_those_of_the_composed_attention() {
        let device = Device::flex().autodiff();
        let (b, h, t, dh) = (2, 3, 11, 4);
        let shape = [b * t, 3 * h * dh];
        let data =
            Tensor::<2>::random(shape, Distribution::Normal(0.0, 1.5), &Device::flex()).into_data();
        let weights = Tensor::<2>::random([b * t, h * dh], Distribution::Normal(0.0, 1.0), &device);
        let run = |f: &dyn Fn(Tensor<2>) -> Tensor<2>| -> [TensorData; 2] {
            let x = Tensor::<2>::from_data(data.clone(), &device).require_grad();
            let y = f(x.clone());
            let g = (y.clone() * weights.clone()).sum().backward();
            [y.into_data(), x.grad(&g).expect("a gradient").into_data()]
        };
        let want = run(&|x| reference(x, b, h));
        for (name, got) in [
            ("fused", run(&|x| causal_self_attention(x, b, h))),
            ("burn's attention()", run(&|x| composed(x, b, h))),
        ] {
            for (got, want) in got.iter().zip(&want) {
                got.assert_approx_eq::<f32>(want, Tolerance::absolute(2e-5));
            }
            eprintln!("{name}: as the reference");
        }
    }
}
