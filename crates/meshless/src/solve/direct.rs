//! Sparse direct solvers (faer): supernodal Cholesky for symmetric positive definite matrices
//! and LU with partial pivoting otherwise, both with AMD ordering, on blocks of right-hand sides;
//! a known null space is removed by pinning rows (`x_p = 0`), and iterative refinement against
//! the exact (possibly matrix-free) operator brings an ill-conditioned solve back to round-off.
//!
//! This is the only place in the crate that converts to faer's matrices.

use super::block::{Block, CHUNK};
use super::operator::{LinearOperator, ResidualNorm};
use super::preconditioner::Preconditioner;
use super::SolveError;
use crate::sparse::CsrMatrix;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, Lu};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Mat, Side};
use rayon::prelude::*;

/// A refinement step must reduce the residual at least by this factor to be followed by
/// another.
const STAGNATION: f64 = 0.5;

enum Factor {
    Cholesky(Llt<usize, f64>),
    // Boxed: faer's LU carries its permutations inline (344 bytes against 32).
    Lu(Box<Lu<usize, f64>>),
}

/// A sparse factorisation of `K` with some rows and columns pinned (removed): it solves the
/// reduced system and returns zero at the pinned rows.
pub struct Factorization {
    factor: Factor,
    n: usize,
    /// The kept rows, in order.
    kept: Vec<usize>,
}

impl std::fmt::Debug for Factorization {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Factorization")
            .field("kind", &self.kind())
            .field("n", &self.n)
            .field("kept", &self.kept.len())
            .finish()
    }
}

impl Factorization {
    /// Sparse Cholesky `K = L Lᵀ` of the lower triangle of `K` without the `pinned` rows and
    /// columns. Pinning the rows of `m` nodes where only the zero null vector vanishes makes a
    /// positive semi-definite `K` with an `m`-dimensional null space definite.
    ///
    /// # Errors
    /// [`SolveError::Factorisation`] if the reduced matrix is not numerically positive definite.
    ///
    /// # Panics
    /// If `K` is not square or a pinned row is out of range.
    #[track_caller]
    pub fn cholesky(k: &CsrMatrix, pinned: &[usize]) -> Result<Self, SolveError> {
        let (kept, matrix) = to_faer(k, pinned, true);
        let llt = matrix
            .sp_cholesky(Side::Lower)
            .map_err(|e| SolveError::Factorisation {
                kind: "cholesky",
                message: format!("{e:?}"),
            })?;
        Ok(Factorization {
            factor: Factor::Cholesky(llt),
            n: k.n_rows(),
            kept,
        })
    }

    /// Sparse LU with partial pivoting of `K` without the `pinned` rows and columns.
    ///
    /// # Errors
    /// [`SolveError::Factorisation`] if faer cannot factor the reduced matrix.
    ///
    /// # Panics
    /// If `K` is not square or a pinned row is out of range.
    #[track_caller]
    pub fn lu(k: &CsrMatrix, pinned: &[usize]) -> Result<Self, SolveError> {
        let (kept, matrix) = to_faer(k, pinned, false);
        let lu = matrix.sp_lu().map_err(|e| SolveError::Factorisation {
            kind: "lu",
            message: format!("{e:?}"),
        })?;
        Ok(Factorization {
            factor: Factor::Lu(Box::new(lu)),
            n: k.n_rows(),
            kept,
        })
    }

    /// `cholesky` or `lu`.
    pub fn kind(&self) -> &'static str {
        match self.factor {
            Factor::Cholesky(_) => "cholesky",
            Factor::Lu(_) => "lu",
        }
    }

    /// `x = K⁻¹ b` on the kept rows, `x_p = 0` at the pinned rows.
    ///
    /// # Errors
    /// [`SolveError::Factorisation`] if the solution is not finite (a singular LU).
    ///
    /// # Panics
    /// If `b` or `x` does not have one row per row of `K`.
    #[track_caller]
    pub fn solve_into<T: Block>(&self, b: &[T], x: &mut [T]) -> Result<(), SolveError> {
        assert_eq!(b.len(), self.n, "one right-hand side row per matrix row");
        assert_eq!(x.len(), self.n, "one solution row per matrix row");
        let mut block = Mat::<f64>::from_fn(self.kept.len(), T::WIDTH, |r, a| {
            b[self.kept[r]].component(a)
        });
        match &self.factor {
            Factor::Cholesky(llt) => llt.solve_in_place(block.as_mut()),
            Factor::Lu(lu) => lu.solve_in_place(block.as_mut()),
        }
        x.fill(T::zero());
        for (r, &j) in self.kept.iter().enumerate() {
            x[j] = T::from_fn(|a| block[(r, a)]);
        }
        if x.iter().all(|v| (0..T::WIDTH).all(|a| v.component(a).is_finite())) {
            Ok(())
        } else {
            Err(SolveError::Factorisation {
                kind: self.kind(),
                message: "the matrix is singular".into(),
            })
        }
    }

    /// `x = K⁻¹ b` (see [`Factorization::solve_into`]).
    ///
    /// # Errors
    /// As [`Factorization::solve_into`].
    pub fn solve<T: Block>(&self, b: &[T]) -> Result<Vec<T>, SolveError> {
        let mut x = vec![T::zero(); self.n];
        self.solve_into(b, &mut x)?;
        Ok(x)
    }
}

impl<T: Block> Preconditioner<T> for Factorization {
    /// `z = K⁻¹ r`, or `z = 0` where the solve is not finite.
    fn apply(&self, r: &[T], z: &mut [T]) {
        if self.solve_into(r, z).is_err() {
            z.fill(T::zero());
        }
    }
}

/// What iterative refinement did.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined<T> {
    /// The solution.
    pub x: Vec<T>,
    /// Solves with the factorisation (one plus refinements).
    pub solves: usize,
    /// The norm of `b − K x`.
    pub residual_norm: f64,
}

/// Solves `K x = b` with `factor ≈ K⁻¹`, refining `x ← x + factor (b − K x)` while the residual
/// norm exceeds `target` and keeps decreasing (by a factor 2 or better), at most
/// `max_solves` solves. The residual uses `k` itself: a matrix-free operator is fine.
///
/// Reaching the target is the caller's check (the result carries the residual norm): a
/// refinement that stagnates above it at the round-off floor of `K x` is not an error here.
///
/// # Errors
/// As [`Factorization::solve_into`].
///
/// # Panics
/// If `b` does not match `K`'s dimension.
#[track_caller]
pub fn refine<T: Block>(
    k: &impl LinearOperator<T>,
    factor: &Factorization,
    b: &[T],
    norm: ResidualNorm<'_>,
    target: f64,
    max_solves: usize,
) -> Result<Refined<T>, SolveError> {
    let n = k.dimension();
    assert_eq!(b.len(), n, "one right-hand side row per operator row");
    let mut x = vec![T::zero(); n];
    let mut residual = b.to_vec();
    let mut correction = vec![T::zero(); n];
    let mut product = vec![T::zero(); n];
    let mut residual_norm = norm.of(&residual);
    let mut solves = 0;
    let mut previous = f64::INFINITY;
    while residual_norm > target && residual_norm < STAGNATION * previous && solves < max_solves {
        previous = residual_norm;
        factor.solve_into(&residual, &mut correction)?;
        x.par_iter_mut()
            .with_min_len(CHUNK)
            .zip(&correction)
            .for_each(|(x, c)| *x += *c);
        solves += 1;
        k.apply(&x, &mut product);
        residual
            .par_iter_mut()
            .with_min_len(CHUNK)
            .zip(b)
            .zip(&product)
            .for_each(|((rho, b), s)| *rho = *b - *s);
        residual_norm = norm.of(&residual);
    }
    Ok(Refined {
        x,
        solves,
        residual_norm,
    })
}

/// `K` without the `pinned` rows and columns as a faer column-major matrix (the lower triangle
/// only when `lower`), and the kept rows. One pass: column `c` of the result gathers row `c` of
/// `Kᵀ`, built by counting (no triplet sort).
#[track_caller]
fn to_faer(k: &CsrMatrix, pinned: &[usize], lower: bool) -> (Vec<usize>, SparseColMat<usize, f64>) {
    let n = k.n_rows();
    assert_eq!(n, k.n_cols(), "a square matrix");
    let mut reduced = vec![0usize; n];
    for &p in pinned {
        assert!(p < n, "pinned row {p} out of {n}");
        reduced[p] = usize::MAX;
    }
    let mut kept = Vec::with_capacity(n);
    for (j, r) in reduced.iter_mut().enumerate() {
        if *r != usize::MAX {
            *r = kept.len();
            kept.push(j);
        }
    }
    let m = kept.len();
    let keep = |i: usize, j: usize| reduced[i] != usize::MAX && reduced[j] != usize::MAX;
    let stored = |i: usize, j: usize| keep(i, j) && (!lower || i >= j);
    // Column j of the result holds the entries (i, j): count them, then fill row by row, which
    // leaves the row indices of every column sorted.
    let mut column_pointers = vec![0usize; m + 1];
    for i in 0..n {
        for &j in k.row(i).0 {
            if stored(i, j as usize) {
                column_pointers[reduced[j as usize] + 1] += 1;
            }
        }
    }
    for c in 0..m {
        column_pointers[c + 1] += column_pointers[c];
    }
    let nnz = column_pointers[m];
    let mut next = column_pointers[..m].to_vec();
    let mut row_indices = vec![0usize; nnz];
    let mut values = vec![0.0; nnz];
    for i in 0..n {
        let (columns, row_values) = k.row(i);
        for (&j, &v) in columns.iter().zip(row_values) {
            let j = j as usize;
            if stored(i, j) {
                let c = reduced[j];
                row_indices[next[c]] = reduced[i];
                values[next[c]] = v;
                next[c] += 1;
            }
        }
    }
    let symbolic = SymbolicSparseColMat::new_checked(m, m, column_pointers, None, row_indices);
    (kept, SparseColMat::new(symbolic, values))
}
