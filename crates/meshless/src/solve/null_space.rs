//! A known null space `N = span{n_1, …, n_m}` of a singular, consistent system: the solvers
//! work in its orthogonal complement (projection `P = I − Q Qᵀ` with `Q` an orthonormal basis of
//! `N`), and the direct solvers can instead pin rows ([`super::direct::Factorization`]).

use super::block::{chunked_sum, dots, Block, CHUNK};
use rayon::prelude::*;

/// An orthonormal basis of a null space, applied to every right-hand side of a block.
#[derive(Debug, Clone, PartialEq)]
pub struct NullSpace {
    basis: Vec<Vec<f64>>,
}

impl NullSpace {
    /// The span of `vectors`, orthonormalised by modified Gram–Schmidt applied twice (numerically
    /// orthonormal even for nearly dependent input such as `{1, x, y}` far from the origin).
    /// Vectors that are dependent on the previous ones (relative norm below `1e-10`) are dropped.
    ///
    /// # Panics
    /// If the vectors do not all have the same length.
    #[track_caller]
    pub fn new(vectors: Vec<Vec<f64>>) -> Self {
        let n = vectors.first().map_or(0, Vec::len);
        let mut basis: Vec<Vec<f64>> = Vec::with_capacity(vectors.len());
        for mut v in vectors {
            assert_eq!(v.len(), n, "null-space vectors of one length");
            let original = dots(&v, &v).sqrt();
            for _ in 0..2 {
                for q in &basis {
                    let c = dots(q, &v);
                    v.par_iter_mut().zip(q).for_each(|(v, q)| *v -= c * q);
                }
            }
            let norm = dots(&v, &v).sqrt();
            if norm > 1e-10 * original {
                v.par_iter_mut().for_each(|v| *v /= norm);
                basis.push(v);
            }
        }
        NullSpace { basis }
    }

    /// The orthonormal basis.
    pub fn basis(&self) -> &[Vec<f64>] {
        &self.basis
    }

    /// `x ← (I − Q Qᵀ) x`, right-hand side by right-hand side.
    ///
    /// # Panics
    /// If `x` does not have one row per entry of the basis vectors.
    #[track_caller]
    pub fn project<T: Block>(&self, x: &mut [T]) {
        for q in &self.basis {
            assert_eq!(q.len(), x.len(), "one row per null-space entry");
            let c: T = chunked_sum(x.len(), |i| x[i] * q[i]);
            x.par_iter_mut()
                .with_min_len(CHUNK)
                .zip(q)
                .for_each(|(x, q)| *x -= c * *q);
        }
    }
}
