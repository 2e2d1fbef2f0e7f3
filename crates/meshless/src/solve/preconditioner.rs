//! Preconditioners `z = M r ≈ K⁻¹ r` of the Krylov methods: none, Jacobi, and (in their own
//! modules) a factorisation ([`super::direct::Factorization`]) or an algebraic multigrid cycle
//! ([`super::amg::Amg`]).

use super::block::{Block, CHUNK};
use super::operator::LinearOperator;
use rayon::prelude::*;

/// An approximate inverse `M ≈ K⁻¹`, applied to every right-hand side of a block.
pub trait Preconditioner<T: Block = f64>: Sync {
    /// `z = M r`.
    fn apply(&self, r: &[T], z: &mut [T]);
}

/// `M = I`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Identity;

impl<T: Block> Preconditioner<T> for Identity {
    fn apply(&self, r: &[T], z: &mut [T]) {
        z.copy_from_slice(r);
    }
}

/// `M = diag(K)⁻¹`, with `1` where the diagonal vanishes or is not finite.
#[derive(Debug, Clone, PartialEq)]
pub struct Jacobi {
    inverse_diagonal: Vec<f64>,
}

impl Jacobi {
    /// The Jacobi preconditioner of the diagonal `d`.
    pub fn new(d: &[f64]) -> Self {
        let inverse_diagonal = d
            .iter()
            .map(|&d| {
                if d != 0.0 && d.is_finite() {
                    1.0 / d
                } else {
                    1.0
                }
            })
            .collect();
        Jacobi { inverse_diagonal }
    }

    /// The Jacobi preconditioner of `k`.
    ///
    /// # Panics
    /// If `k` does not know its diagonal.
    #[track_caller]
    pub fn of<T: Block>(k: &impl LinearOperator<T>) -> Self {
        Self::new(&k.diagonal().expect("Jacobi needs the operator's diagonal"))
    }
}

impl<T: Block> Preconditioner<T> for Jacobi {
    fn apply(&self, r: &[T], z: &mut [T]) {
        z.par_iter_mut()
            .with_min_len(CHUNK)
            .zip(r)
            .zip(&self.inverse_diagonal)
            .for_each(|((z, r), m)| *z = *r * *m);
    }
}
