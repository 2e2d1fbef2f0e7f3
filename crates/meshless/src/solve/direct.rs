//! Sparse direct solvers (faer): supernodal Cholesky for symmetric positive definite matrices
//! and LU with partial pivoting otherwise, on blocks of right-hand sides; a known null space is
//! removed by pinning rows (`x_p = 0`), and iterative refinement against the exact (possibly
//! matrix-free) operator brings an ill-conditioned solve back to round-off.
//!
//! Fill-reducing ordering ([`FillOrdering`]): faer's approximate minimum degree (the default),
//! or nested dissection by METIS (`METIS_NodeND`, vendored C sources built by `metis-sys`).
//! faer offers no other ordering for Cholesky but the identity (LU orders by COLAMD). Measured on
//! our matrices (BENCHMARKS.md "Fill-reducing orderings"): nested dissection stores 17–32 %
//! fewer factor entries and peaks 5–20 % lower in memory on the 2-D and 3-D EFG stiffness and
//! the correction system `S`, but `METIS_NodeND` is serial and in 2-D costs more than the
//! numeric factorisation saves on two cores (2.5·10⁵ EFG nodes: 19 s of ordering against 1.2 s
//! for AMD; `S` at 10⁵: 22 s against 15 s in all). It pays where the factor is dense: in 3-D
//! (37 s against 48 s at 2.4·10⁴ nodes) and narrowly on `S` at 10⁶ (290 s against 318 s). So AMD
//! stays the default here; the pipeline picks `metis` for 3-D direct solves.
//!
//! This is the only place in the crate that converts to faer's matrices.

use super::block::{Block, CHUNK};
use super::operator::{LinearOperator, ResidualNorm};
use super::preconditioner::Preconditioner;
use super::SolveError;
use crate::sparse::CsrMatrix;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::Solve;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::solvers::Lu;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, Mat, Side};
use rayon::prelude::*;
use std::time::Instant;

/// A refinement step must reduce the residual at least by this factor to be followed by
/// another.
const STAGNATION: f64 = 0.5;

/// The fill-reducing ordering of the sparse Cholesky factorisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum FillOrdering {
    /// faer's approximate minimum degree.
    #[default]
    Amd,
    /// Nested dissection by METIS (`METIS_NodeND` on the graph of the matrix).
    Metis,
}

impl FillOrdering {
    /// `amd` or `metis`.
    pub fn name(self) -> &'static str {
        match self {
            FillOrdering::Amd => "amd",
            FillOrdering::Metis => "metis",
        }
    }
}

/// What a Cholesky factorisation cost.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FactorStats {
    /// The ordering used: `amd` or `metis`.
    pub ordering: &'static str,
    /// Stored entries of the factor `L` (faer's value count, supernodal blocks included).
    pub factor_nnz: usize,
    /// Ordering and symbolic analysis, seconds.
    pub symbolic_seconds: f64,
    /// Numeric factorisation, seconds.
    pub numeric_seconds: f64,
}

struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    stats: FactorStats,
}

enum Factor {
    Cholesky(Box<Cholesky>),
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
        Self::cholesky_ordered(k, pinned, FillOrdering::default())
    }

    /// [`Factorization::cholesky`] with the fill-reducing ordering `ordering`.
    ///
    /// # Errors
    /// As [`Factorization::cholesky`], and [`SolveError::Factorisation`] if METIS fails.
    ///
    /// # Panics
    /// As [`Factorization::cholesky`].
    #[track_caller]
    pub fn cholesky_ordered(
        k: &CsrMatrix,
        pinned: &[usize],
        ordering: FillOrdering,
    ) -> Result<Self, SolveError> {
        let failed = |message: String| SolveError::Factorisation {
            kind: "cholesky",
            message,
        };
        let (kept, matrix) = to_faer(k, pinned, true);
        let clock = Instant::now();
        let nested = match ordering {
            FillOrdering::Amd => None,
            FillOrdering::Metis => Some(metis_ordering(&matrix).map_err(failed)?),
        };
        let order = match &nested {
            None => SymmetricOrdering::Amd,
            Some((forward, inverse)) => {
                SymmetricOrdering::Custom(PermRef::new_checked(forward, inverse, kept.len()))
            }
        };
        let symbolic =
            factorize_symbolic_cholesky(matrix.symbolic(), Side::Lower, order, Default::default())
                .map_err(|e| failed(format!("{e:?}")))?;
        drop(nested);
        let symbolic_seconds = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let mut values = Vec::new();
        values.try_reserve_exact(symbolic.len_val()).map_err(|_| {
            failed(format!(
                "out of memory for {} factor entries",
                symbolic.len_val()
            ))
        })?;
        values.resize(symbolic.len_val(), 0.0);
        let par = faer::get_global_parallelism();
        symbolic
            .factorize_numeric_llt::<f64>(
                &mut values,
                matrix.as_ref(),
                Side::Lower,
                Default::default(),
                par,
                MemStack::new(&mut MemBuffer::new(
                    symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
                )),
                Default::default(),
            )
            .map_err(|e| failed(format!("{e:?}")))?;
        let stats = FactorStats {
            ordering: ordering.name(),
            factor_nnz: values.len(),
            symbolic_seconds,
            numeric_seconds: clock.elapsed().as_secs_f64(),
        };
        Ok(Factorization {
            factor: Factor::Cholesky(Box::new(Cholesky {
                symbolic,
                values,
                stats,
            })),
            n: k.n_rows(),
            kept,
        })
    }

    /// The cost of a Cholesky factorisation (`None` for LU).
    pub fn stats(&self) -> Option<FactorStats> {
        match &self.factor {
            Factor::Cholesky(c) => Some(c.stats),
            Factor::Lu(_) => None,
        }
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
            Factor::Cholesky(c) => {
                let par = faer::get_global_parallelism();
                LltRef::<usize, f64>::new(&c.symbolic, &c.values).solve_in_place_with_conj(
                    Conj::No,
                    block.as_mut(),
                    par,
                    MemStack::new(&mut MemBuffer::new(
                        c.symbolic.solve_in_place_scratch::<f64>(T::WIDTH, par),
                    )),
                );
            }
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

/// Nested-dissection ordering of the symmetric matrix whose lower triangle is `lower`, by
/// `METIS_NodeND` with the default options: the forward (new → old) and inverse arrays.
fn metis_ordering(lower: &SparseColMat<usize, f64>) -> Result<(Vec<usize>, Vec<usize>), String> {
    let n = lower.nrows();
    if n == 0 {
        return Ok((Vec::new(), Vec::new()));
    }
    let index = |v: usize| {
        metis_sys::idx_t::try_from(v)
            .map_err(|_| format!("METIS's 32-bit indices cannot hold {v} (the graph is too large)"))
    };
    // The graph: both (i, j) and (j, i) for every stored off-diagonal entry, no self-loops.
    let pointers = lower.symbolic().col_ptr();
    let rows = lower.symbolic().row_idx();
    let mut degree = vec![0usize; n + 1];
    for j in 0..n {
        for &i in &rows[pointers[j]..pointers[j + 1]] {
            if i != j {
                degree[i + 1] += 1;
                degree[j + 1] += 1;
            }
        }
    }
    for v in 0..n {
        degree[v + 1] += degree[v];
    }
    let mut next = degree[..n].to_vec();
    let mut adjacency = vec![0 as metis_sys::idx_t; degree[n]];
    for j in 0..n {
        for &i in &rows[pointers[j]..pointers[j + 1]] {
            if i != j {
                adjacency[next[i]] = index(j)?;
                next[i] += 1;
                adjacency[next[j]] = index(i)?;
                next[j] += 1;
            }
        }
    }
    drop(next);
    let mut xadj = degree.iter().map(|&d| index(d)).collect::<Result<Vec<_>, _>>()?;
    drop(degree);
    let mut nvtxs = index(n)?;
    let mut options = [0 as metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize];
    let mut perm = vec![0 as metis_sys::idx_t; n];
    let mut iperm = vec![0 as metis_sys::idx_t; n];
    // SAFETY: the arrays have the lengths METIS_NodeND reads and writes (n + 1, 2 nnz, n, n,
    // METIS_NOPTIONS); a null vertex-weight pointer means unit weights.
    let status = unsafe {
        metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
        metis_sys::METIS_NodeND(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjacency.as_mut_ptr(),
            std::ptr::null_mut(),
            options.as_mut_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return Err(format!("METIS_NodeND failed with status {status}"));
    }
    // Row i of the permuted matrix is row perm[i] of the original (METIS manual §5.6): perm is
    // faer's forward (new → old) array, iperm the inverse (the test
    // `nested_dissection_fills_no_more_than_minimum_degree_on_a_grid` catches a swap: 12× fill).
    let forward: Vec<usize> = perm.iter().map(|&p| p as usize).collect();
    let inverse: Vec<usize> = iperm.iter().map(|&p| p as usize).collect();
    Ok((forward, inverse))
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
