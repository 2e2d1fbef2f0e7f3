//! The crate's one linear-solver stack: every sparse factorisation and every Krylov loop of the
//! library lives here.
//!
//! - [`operator`]: the [`LinearOperator`] abstraction (an assembled [`CsrMatrix`] or a
//!   matrix-free operator) on blocks of right-hand sides ([`Block`]: `f64` or `SVector<f64, B>`),
//!   and the one residual norm ([`ResidualNorm`]);
//! - [`krylov`]: preconditioned conjugate gradients (blocks) and BiCGStab;
//! - [`preconditioner`]: the [`Preconditioner`] trait, identity and Jacobi;
//! - [`direct`]: faer Cholesky and LU with pinned rows, and iterative refinement;
//! - [`null_space`]: a known null space, projected out;
//! - [`amg`]: smoothed-aggregation algebraic multigrid with a near-null-space input, smoothed
//!   by the ℓ1 hybrid Gauss–Seidel of `gauss_seidel`.
//!
//! [`solve`] is the convenient entry point for one assembled system: it reports which method
//! ran, its iterations, the relative residual `‖b − Kx‖ / ‖b‖` and its wall time, and fails with
//! [`SolveError`] rather than return an inaccurate answer.

pub mod amg;
mod block;
pub mod direct;
mod gauss_seidel;
pub mod krylov;
pub mod null_space;
pub mod operator;
pub mod preconditioner;

pub use amg::{Amg, AmgParams, AmgPreconditioner};
pub use block::{dots, Block};
pub use direct::{refine, FactorStats, Factorization, FillOrdering, Refined};
pub use krylov::{bicgstab, conjugate_gradient, KrylovParams, KrylovSolution};
pub use null_space::NullSpace;
pub use operator::{relative_residual, LinearOperator, ResidualNorm};
pub use preconditioner::{Identity, Jacobi, Preconditioner};

use crate::sparse::CsrMatrix;
use std::time::Instant;

/// Which linear solver to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum SolverKind {
    /// Sparse Cholesky, falling back to LU if the matrix is not numerically SPD.
    Direct,
    /// Sparse LU with partial pivoting.
    Lu,
    /// Jacobi-preconditioned conjugate gradients (SPD matrices).
    Cg,
    /// Jacobi-preconditioned BiCGStab (general matrices).
    Bicgstab,
    /// Conjugate gradients preconditioned by smoothed-aggregation algebraic multigrid with the
    /// constants, or the near null space given to [`solve_near_null`] (the rigid-body motions
    /// of elasticity), as near null space ([`amg`]; SPD matrices).
    Amg,
}

/// Parameters of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SolverParams {
    /// The method.
    pub kind: SolverKind,
    /// Relative residual `‖b − Kx‖/‖b‖` a Krylov method must reach, and the largest one a direct
    /// solve may return.
    pub tolerance: f64,
    /// Iteration limit of the Krylov methods.
    pub max_iterations: usize,
    /// Set-up of the multigrid hierarchy ([`SolverKind::Amg`]).
    pub amg: AmgParams,
    /// Fill-reducing ordering of the Cholesky factorisation ([`SolverKind::Direct`]).
    pub ordering: FillOrdering,
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            kind: SolverKind::Direct,
            tolerance: 1e-10,
            max_iterations: 20_000,
            amg: AmgParams::default(),
            ordering: FillOrdering::default(),
        }
    }
}

impl SolverParams {
    /// The default parameters with method `kind`.
    pub fn with_kind(kind: SolverKind) -> Self {
        SolverParams {
            kind,
            ..Self::default()
        }
    }
}

/// What a successful solve did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SolveInfo {
    /// The method that produced the answer: `cholesky`, `lu`, `cg`, `bicgstab` or `amg`.
    pub kind: &'static str,
    /// Krylov iterations (0 for a direct solve).
    pub iterations: usize,
    /// The relative residual `‖b − Kx‖/‖b‖` of the returned solution.
    pub residual: f64,
    /// Wall time in seconds.
    pub seconds: f64,
    /// Levels of the multigrid hierarchy (AMG only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub levels: Option<usize>,
    /// `Σ_l nnz(A_l) / nnz(A_0)` of the multigrid hierarchy (AMG only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub operator_complexity: Option<f64>,
    /// Ordering, factor size and phase times of the Cholesky factorisation (Cholesky only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub factor: Option<FactorStats>,
}

/// A failed solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    /// A Krylov method (or iterative refinement) reached its iteration limit; `residual` is the
    /// residual in the solver's norm (relative to `‖b‖` when reported by [`solve`]).
    #[error("{kind} did not converge in {iterations} iterations (residual {residual:.3e})")]
    NoConvergence {
        kind: &'static str,
        iterations: usize,
        residual: f64,
    },
    /// A Krylov method broke down (a zero inner product) before converging.
    #[error("{kind} broke down at iteration {iteration} (residual {residual:.3e})")]
    Breakdown {
        kind: &'static str,
        iteration: usize,
        residual: f64,
    },
    /// The factorisation failed (a singular matrix).
    #[error("sparse {kind} factorisation failed: {message}")]
    Factorisation { kind: &'static str, message: String },
    /// A direct solve returned a solution whose residual exceeds the tolerance.
    #[error("{kind} solution has relative residual {residual:.3e} (the matrix is singular or ill-conditioned)")]
    Inaccurate { kind: &'static str, residual: f64 },
    /// Another engine ([`SystemSolver`]) failed: PETSc's error or divergence, in its words.
    #[error("{engine}: {message}")]
    Engine {
        engine: &'static str,
        message: String,
    },
}

/// The engine that solves the assembled systems of the pipeline ([`crate::pde::run::run_with`]):
/// the library's own stack ([`OwnStack`]) or another one, such as PETSc on MPI (the
/// `meshless-petsc` crate), so that every formulation runs on either.
pub trait SystemSolver {
    /// Solves `K x = b` as `params` asks; `near_null` spans the near null space (the constants,
    /// or the rigid-body motions of elasticity), for multigrid set-ups.
    ///
    /// # Errors
    /// [`SolveError`] as [`solve_near_null`].
    fn solve(
        &self,
        k: &CsrMatrix,
        b: &[f64],
        params: &SolverParams,
        near_null: &[Vec<f64>],
    ) -> Result<(Vec<f64>, SolveInfo), SolveError>;

    /// Whether this is the library's own stack, so that systems with a tuned path of their own
    /// (the correction's `D` right-hand sides on one factorisation) keep it.
    fn is_own_stack(&self) -> bool {
        false
    }
}

/// The library's own solver stack: [`solve_near_null`].
#[derive(Debug, Clone, Copy, Default)]
pub struct OwnStack;

impl SystemSolver for OwnStack {
    fn solve(
        &self,
        k: &CsrMatrix,
        b: &[f64],
        params: &SolverParams,
        near_null: &[Vec<f64>],
    ) -> Result<(Vec<f64>, SolveInfo), SolveError> {
        solve_near_null(k, b, params, near_null)
    }

    fn is_own_stack(&self) -> bool {
        true
    }
}

impl SolveError {
    /// The error with its residual divided by `scale` (absolute to relative).
    fn relative_to(self, scale: f64) -> Self {
        let s = if scale > 0.0 { scale } else { 1.0 };
        match self {
            SolveError::NoConvergence {
                kind,
                iterations,
                residual,
            } => SolveError::NoConvergence {
                kind,
                iterations,
                residual: residual / s,
            },
            SolveError::Breakdown {
                kind,
                iteration,
                residual,
            } => SolveError::Breakdown {
                kind,
                iteration,
                residual: residual / s,
            },
            other => other,
        }
    }
}

/// Solves `K x = b` (with the constants as the near null space of [`SolverKind::Amg`]).
///
/// # Errors
/// [`SolveError`] when the factorisation fails, a Krylov method does not reach
/// `params.tolerance`, or a direct solution's residual exceeds `params.tolerance`.
///
/// # Panics
/// If `K` is not square or `b` does not match it.
#[track_caller]
pub fn solve(
    k: &CsrMatrix,
    b: &[f64],
    params: &SolverParams,
) -> Result<(Vec<f64>, SolveInfo), SolveError> {
    solve_near_null(k, b, params, &[vec![1.0; b.len()]])
}

/// Solves `K x = b`, giving [`SolverKind::Amg`] the near-null vectors `near_null` (the
/// other methods ignore them).
///
/// # Errors
/// As [`solve`].
///
/// # Panics
/// If `K` is not square, `b` does not match it, or (for AMG) `near_null` is empty or a vector
/// has the wrong length.
#[track_caller]
pub fn solve_near_null(
    k: &CsrMatrix,
    b: &[f64],
    params: &SolverParams,
    near_null: &[Vec<f64>],
) -> Result<(Vec<f64>, SolveInfo), SolveError> {
    assert_eq!(k.n_rows(), k.n_cols(), "a square matrix");
    assert_eq!(b.len(), k.n_rows(), "one right-hand side entry per row");
    let start = Instant::now();
    let norm_b = ResidualNorm::Euclidean.of(b);
    let krylov = KrylovParams {
        target: params.tolerance * norm_b,
        max_iterations: params.max_iterations,
        norm: ResidualNorm::Euclidean,
        null_space: None,
    };
    let lu = || Factorization::lu(k, &[])?.solve(b);
    let mut hierarchy = None;
    let mut factor = None;
    let (x, kind, iterations) = match params.kind {
        // Cholesky reads one triangle only, so it is tried on symmetric matrices alone.
        SolverKind::Direct => match k.is_symmetric(1e-12).then(|| {
            Factorization::cholesky_ordered(k, &[], params.ordering).and_then(|f| {
                factor = f.stats();
                f.solve(b)
            })
        }) {
            Some(Ok(x)) => (x, "cholesky", 0),
            _ => {
                factor = None;
                (lu()?, "lu", 0)
            }
        },
        SolverKind::Lu => (lu()?, "lu", 0),
        SolverKind::Cg => {
            let s = conjugate_gradient(k, &Jacobi::of::<f64>(k), b, &krylov)
                .map_err(|e| e.relative_to(norm_b))?;
            (s.x, "cg", s.iterations)
        }
        SolverKind::Bicgstab => {
            let s = bicgstab(k, &Jacobi::of::<f64>(k), b, &krylov)
                .map_err(|e| e.relative_to(norm_b))?;
            (s.x, "bicgstab", s.iterations)
        }
        SolverKind::Amg => {
            let amg = AmgPreconditioner::new(k, near_null, &params.amg)?;
            let s = conjugate_gradient(k, &amg, b, &krylov).map_err(|e| e.relative_to(norm_b))?;
            hierarchy = Some((amg.amg.n_levels(), amg.amg.operator_complexity()));
            (s.x, "amg", s.iterations)
        }
    };
    let residual = relative_residual(k, &x, b);
    if residual.is_nan() || residual > params.tolerance.max(1e-8) {
        return Err(SolveError::Inaccurate { kind, residual });
    }
    Ok((
        x,
        SolveInfo {
            kind,
            iterations,
            residual,
            seconds: start.elapsed().as_secs_f64(),
            levels: hierarchy.map(|h| h.0),
            operator_complexity: hierarchy.map(|h| h.1),
            factor,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1-D Laplacian `tridiag(−1, 2, −1)` and a non-symmetric perturbation of it.
    fn laplacian(n: usize, skew: f64) -> CsrMatrix {
        let rows = (0..n)
            .map(|i| {
                let mut row = vec![(i as u32, 2.0)];
                if i > 0 {
                    row.push((i as u32 - 1, -1.0 - skew));
                }
                if i + 1 < n {
                    row.push((i as u32 + 1, -1.0 + skew));
                }
                row
            })
            .collect();
        CsrMatrix::from_rows(n, rows)
    }

    #[test]
    fn every_method_solves_its_class_of_matrix() {
        let n = 50;
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
        for (matrix, kinds) in [
            (
                laplacian(n, 0.0),
                vec![
                    SolverKind::Direct,
                    SolverKind::Lu,
                    SolverKind::Cg,
                    SolverKind::Bicgstab,
                    SolverKind::Amg,
                ],
            ),
            (
                laplacian(n, 0.3),
                vec![SolverKind::Direct, SolverKind::Lu, SolverKind::Bicgstab],
            ),
        ] {
            for kind in kinds {
                let (x, info) = solve(&matrix, &b, &SolverParams::with_kind(kind)).unwrap();
                assert!(
                    relative_residual(&matrix, &x, &b) < 1e-9,
                    "{kind:?}: {info:?}"
                );
            }
        }
        let (_, info) = solve(&laplacian(n, 0.3), &b, &SolverParams::default()).unwrap();
        assert_eq!(info.kind, "lu", "the non-symmetric matrix falls back to LU");
    }

    #[test]
    fn non_convergence_is_an_error() {
        let n = 200;
        let b = vec![1.0; n];
        let params = SolverParams {
            max_iterations: 3,
            ..SolverParams::with_kind(SolverKind::Cg)
        };
        let error = solve(&laplacian(n, 0.0), &b, &params).unwrap_err();
        assert!(
            matches!(error, SolveError::NoConvergence { iterations: 3, .. }),
            "{error}"
        );
        let singular =
            CsrMatrix::from_rows(2, vec![vec![(0, 1.0), (1, 1.0)], vec![(0, 1.0), (1, 1.0)]]);
        assert!(solve(&singular, &[1.0, 0.0], &SolverParams::default()).is_err());
    }
}
