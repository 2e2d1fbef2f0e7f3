//! Linear operators the solvers iterate with: an assembled [`CsrMatrix`] or anything that can
//! apply itself (matrix-free), and the one residual norm the solvers report.

use super::block::{chunked_sum, Block, CHUNK};
use crate::sparse::CsrMatrix;
use rayon::prelude::*;

/// A square linear operator `K` acting on vectors of blocks (see [`Block`]): the same `K` on
/// every right-hand side of the block.
pub trait LinearOperator<T: Block = f64>: Sync {
    /// The number of rows (and columns).
    fn dimension(&self) -> usize;

    /// `y = K x`.
    ///
    /// # Panics
    /// If `x` or `y` does not have [`LinearOperator::dimension`] rows.
    fn apply(&self, x: &[T], y: &mut [T]);

    /// The diagonal of `K`, if the operator knows it (Jacobi preconditioning).
    fn diagonal(&self) -> Option<Vec<f64>> {
        None
    }
}

impl<T: Block> LinearOperator<T> for CsrMatrix {
    fn dimension(&self) -> usize {
        assert_eq!(self.n_rows(), self.n_cols(), "a square matrix");
        self.n_rows()
    }

    #[track_caller]
    fn apply(&self, x: &[T], y: &mut [T]) {
        assert_eq!(x.len(), self.n_cols(), "vector length");
        assert_eq!(y.len(), self.n_rows(), "vector length");
        y.par_iter_mut()
            .with_min_len(CHUNK / 8)
            .enumerate()
            .for_each(|(r, y)| {
                let (columns, values) = self.row(r);
                let mut sum = T::zero();
                for (&j, &v) in columns.iter().zip(values) {
                    sum += x[j as usize] * v;
                }
                *y = sum;
            });
    }

    fn diagonal(&self) -> Option<Vec<f64>> {
        Some((0..self.n_rows()).map(|i| self.get(i, i)).collect())
    }
}

/// The norm in which a solver measures residuals: `(Σ_i ω_i |r_i|²)^{1/2}` over every entry of
/// every right-hand side, with `ω_i = 1` (Euclidean) or given weights.
#[derive(Debug, Clone, Copy, Default)]
pub enum ResidualNorm<'a> {
    /// `ω_i = 1`.
    #[default]
    Euclidean,
    /// Weights `ω_i ≥ 0`, one per row (for the correction, `1/V_i`: the Stokes error).
    Weighted(&'a [f64]),
}

impl ResidualNorm<'_> {
    /// The norm of `r`.
    ///
    /// # Panics
    /// If the weights do not have one entry per row of `r`.
    #[track_caller]
    pub fn of<T: Block>(&self, r: &[T]) -> f64 {
        match self {
            ResidualNorm::Euclidean => chunked_sum(r.len(), |i| r[i].norm_squared()).sqrt(),
            ResidualNorm::Weighted(w) => {
                assert_eq!(w.len(), r.len(), "one weight per row");
                chunked_sum(r.len(), |i| w[i] * r[i].norm_squared()).sqrt()
            }
        }
    }
}

/// `‖b − Kx‖ / ‖b‖` in the Euclidean norm (`‖b − Kx‖` if `b = 0`).
pub fn relative_residual<T: Block>(k: &impl LinearOperator<T>, x: &[T], b: &[T]) -> f64 {
    let mut r = vec![T::zero(); b.len()];
    k.apply(x, &mut r);
    r.par_iter_mut().zip(b).for_each(|(r, b)| *r = *b - *r);
    let norm = ResidualNorm::Euclidean;
    let nb = norm.of(b);
    if nb > 0.0 {
        norm.of(&r) / nb
    } else {
        norm.of(&r)
    }
}
