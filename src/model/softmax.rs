//! The causal softmax's rows, forward and backward, for the fused attention.
//!
//! A row of query i sees keys 0..=i: its exponentials are taken of those i + 1 scores
//! only, vectorised, and the hidden keys get weight 0. The backward of a row is
//! `dS = P ⊙ (dP − Σ P ⊙ dP)` from the stored probabilities.

use super::kernels::{exp, lanes, simd};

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
