//! The multigrid smoother: ℓ1 hybrid Gauss–Seidel (Baker, Falgout, Kolev & Yang 2011,
//! "Multigrid smoothers for ultraparallel computing", §6).
//!
//! A level of more than [`PARALLEL_ROWS`] rows is cut into [`BLOCKS`] contiguous blocks; each
//! block is swept by Gauss–Seidel with its own new values and reads the other blocks' values of
//! the previous sweep, so the blocks run in parallel. Row `i` is divided by
//! `d̃_i = a_ii + Σ_{j ∉ block(i)} |a_ij|`, which makes `M + Mᵀ − A` positive definite for
//! every SPD `A` (`M` the forward sweep's matrix `D̃ + L` of the block diagonal), so the
//! smoother converges, and the backward sweep's matrix is `Mᵀ`, so forward before and backward
//! after the coarse correction keep the V-cycle symmetric, as CG needs. Smaller levels are one
//! block: the classical sweep.
//!
//! The blocks are fixed by the row count alone, never by the thread count, so the answer is the
//! same on every machine. They only help when a block's rows are neighbours of each other: on
//! a quasi-random (Halton) numbering most of a row's couplings would cross blocks and the ℓ1
//! term would double the diagonal. The AMG renumbers the fine level by the fronts of a
//! breadth-first search ([`crate::sparse::breadth_first_order`]), so each block is a slab
//! whose couplings cross only into the slabs beside it. On the 2-D peer problem this costs one CG iteration (15 against 14 at
//! 60 000 nodes, 17 against 15 at 200 000) and saves about 10 % of the solve on two cores
//! (`BENCHMARKS.md`); smaller blocks (8 192 rows) cost 3–4 iterations and saved nothing. (A
//! multicolour Gauss–Seidel, parallel too, was measured slower: its sweep over one colour's
//! scattered rows costs more than the serial sweep.)

use super::block::Block;
use crate::sparse::CsrMatrix;
use rayon::prelude::*;

/// Blocks of a level that is swept in parallel (more than the two cores of our machines, so
/// that work stealing evens out blocks of unequal cost).
pub(super) const BLOCKS: usize = 4;

/// Levels with more rows than this are swept in [`BLOCKS`] parallel blocks.
pub(super) const PARALLEL_ROWS: usize = 16384;

/// ℓ1 hybrid Gauss–Seidel on one matrix: the block length and the inverse of the modified
/// diagonal `d̃`.
#[derive(Debug)]
pub(super) struct HybridGaussSeidel {
    block_rows: usize,
    inverse_diagonal: Vec<f64>,
}

impl HybridGaussSeidel {
    /// The smoother of `a` (positive diagonal, checked by the caller).
    pub(super) fn new(a: &CsrMatrix) -> Self {
        let n = a.n_rows();
        let block_rows = if n > PARALLEL_ROWS {
            n.div_ceil(BLOCKS)
        } else {
            n.max(1)
        };
        let inverse_diagonal = (0..n)
            .into_par_iter()
            .map(|i| {
                let start = i / block_rows * block_rows;
                let block = start..start + block_rows;
                let (columns, values) = a.row(i);
                let mut d = 0.0;
                for (&j, &v) in columns.iter().zip(values) {
                    let j = j as usize;
                    if j == i {
                        d += v;
                    } else if !block.contains(&j) {
                        d += v.abs();
                    }
                }
                1.0 / d
            })
            .collect();
        HybridGaussSeidel {
            block_rows,
            inverse_diagonal,
        }
    }

    /// One sweep on `A x = b`, forward in every block (backward when `reverse`):
    /// `x_i ← x_i + (b_i − Σ_j a_ij x_j) / d̃_i`, with the block's newest `x_j`.
    pub(super) fn sweep<T: Block>(&self, a: &CsrMatrix, b: &[T], x: &mut [T], reverse: bool) {
        let split = a.n_rows() > self.block_rows;
        let previous: Vec<T> = if split { x.to_vec() } else { Vec::new() };
        x.par_chunks_mut(self.block_rows).enumerate().for_each(|(k, own)| {
            let start = k * self.block_rows;
            let block = start..start + own.len();
            let mut relax = |i: usize| {
                let (columns, values) = a.row(i);
                let mut s = b[i];
                for (&j, &v) in columns.iter().zip(values) {
                    let j = j as usize;
                    if block.contains(&j) {
                        s -= own[j - start] * v;
                    } else {
                        s -= previous[j] * v;
                    }
                }
                own[i - start] += s * self.inverse_diagonal[i];
            };
            if reverse {
                block.clone().rev().for_each(&mut relax);
            } else {
                block.clone().for_each(&mut relax);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sparse::five_point_laplacian as grid;

    /// With several blocks the forward and backward sweeps are transposes: for the two-sided
    /// smoother `x ↦ S(b)`, `S` linear in `b` from `x = 0`, `yᵀ S x = xᵀ S y`; and the ℓ1
    /// diagonal makes the symmetric sweep a contraction in the energy norm.
    #[test]
    fn the_hybrid_sweeps_are_transposes_and_contract_the_error() {
        let m = 150; // 22 500 rows: 4 blocks
        let a = grid(m, |i| i);
        let n = m * m;
        assert!(n > PARALLEL_ROWS);
        let smoother = HybridGaussSeidel::new(&a);
        let symmetric = |b: &[f64]| {
            let mut x = vec![0.0; n];
            smoother.sweep(&a, b, &mut x, false);
            smoother.sweep(&a, b, &mut x, true);
            x
        };
        let u: Vec<f64> = (0..n).map(|i| ((i * 37 % 101) as f64).sin()).collect();
        let v: Vec<f64> = (0..n).map(|i| ((i * 53 % 89) as f64).cos()).collect();
        let (su, sv) = (symmetric(&u), symmetric(&v));
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
        let (left, right) = (dot(&v, &su), dot(&u, &sv));
        assert!(
            (left - right).abs() <= 1e-12 * left.abs().max(1.0),
            "{left} {right}"
        );
        // The solution is a fixed point of both sweeps.
        let b = a.mul_vec(&u);
        for reverse in [false, true] {
            let mut x = u.clone();
            smoother.sweep(&a, &b, &mut x, reverse);
            let change = x.iter().zip(&u).map(|(x, u)| (x - u).abs()).fold(0.0, f64::max);
            assert!(change <= 1e-12, "{change}");
        }
        // Error propagation on A e = 0: the energy of e falls at every symmetric sweep.
        let zero = vec![0.0; n];
        let mut e = u.clone();
        let energy = |e: &[f64]| dot(e, &a.mul_vec(e));
        let mut last = energy(&e);
        for _ in 0..5 {
            smoother.sweep(&a, &zero, &mut e, false);
            smoother.sweep(&a, &zero, &mut e, true);
            let now = energy(&e);
            assert!(now < last, "{now} >= {last}");
            last = now;
        }
    }
}
