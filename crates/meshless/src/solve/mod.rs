//! Sparse linear solvers behind one interface: sparse direct (faer Cholesky for SPD matrices,
//! LU with partial pivoting otherwise) and Jacobi-preconditioned Krylov methods (CG for SPD
//! matrices, BiCGStab otherwise).
//!
//! Every solve reports which method ran, its iterations, the relative residual
//! `‖b − Kx‖ / ‖b‖` and its wall time, and fails with [`SolveError`] rather than return an
//! inaccurate answer.

use crate::sparse::CsrMatrix;
use faer::prelude::Solve;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::Side;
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
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            kind: SolverKind::Direct,
            tolerance: 1e-10,
            max_iterations: 20_000,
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
    /// The method that produced the answer: `cholesky`, `lu`, `cg` or `bicgstab`.
    pub kind: &'static str,
    /// Krylov iterations (0 for a direct solve).
    pub iterations: usize,
    /// The relative residual `‖b − Kx‖/‖b‖` of the returned solution.
    pub residual: f64,
    /// Wall time in seconds.
    pub seconds: f64,
}

/// A failed solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    /// A Krylov method reached its iteration limit.
    #[error(
        "{kind} did not converge in {iterations} iterations (relative residual {residual:.3e})"
    )]
    NoConvergence {
        kind: &'static str,
        iterations: usize,
        residual: f64,
    },
    /// A Krylov method broke down (a zero inner product) before converging.
    #[error("{kind} broke down at iteration {iteration} (relative residual {residual:.3e})")]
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
}

/// Solves `K x = b`.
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
    assert_eq!(k.n_rows(), k.n_cols(), "a square matrix");
    assert_eq!(b.len(), k.n_rows(), "one right-hand side entry per row");
    let start = Instant::now();
    let (x, kind, iterations) = match params.kind {
        // Cholesky reads one triangle only, so it is tried on symmetric matrices alone.
        SolverKind::Direct => match k.is_symmetric(1e-12).then(|| cholesky(k, b)) {
            Some(Ok(x)) => (x, "cholesky", 0),
            _ => (lu(k, b)?, "lu", 0),
        },
        SolverKind::Lu => (lu(k, b)?, "lu", 0),
        SolverKind::Cg => {
            let (x, it) = conjugate_gradient(k, b, params)?;
            (x, "cg", it)
        }
        SolverKind::Bicgstab => {
            let (x, it) = bicgstab(k, b, params)?;
            (x, "bicgstab", it)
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
        },
    ))
}

/// `‖b − Kx‖ / ‖b‖` (`‖b − Kx‖` if `b = 0`).
pub fn relative_residual(k: &CsrMatrix, x: &[f64], b: &[f64]) -> f64 {
    let kx = k.mul_vec(x);
    let r = norm(&kx.iter().zip(b).map(|(a, b)| b - a).collect::<Vec<_>>());
    let nb = norm(b);
    if nb > 0.0 {
        r / nb
    } else {
        r
    }
}

fn to_faer(k: &CsrMatrix) -> SparseColMat<usize, f64> {
    // The columns of K are the rows of Kᵀ, already sorted and distinct: no triplet sort.
    let kt = k.transpose();
    let row_indices: Vec<usize> = kt.indices().iter().map(|&r| r as usize).collect();
    let symbolic = SymbolicSparseColMat::new_checked(
        k.n_rows(),
        k.n_cols(),
        kt.offsets().to_vec(),
        None,
        row_indices,
    );
    SparseColMat::new(symbolic, kt.values().to_vec())
}

fn cholesky(k: &CsrMatrix, b: &[f64]) -> Result<Vec<f64>, SolveError> {
    let m = to_faer(k);
    let llt = m.sp_cholesky(Side::Lower).map_err(|e| SolveError::Factorisation {
        kind: "cholesky",
        message: format!("{e:?}"),
    })?;
    let rhs = faer::Col::from_fn(b.len(), |i| b[i]);
    let x = llt.solve(&rhs);
    Ok((0..b.len()).map(|i| x[i]).collect())
}

fn lu(k: &CsrMatrix, b: &[f64]) -> Result<Vec<f64>, SolveError> {
    let m = to_faer(k);
    let lu = m.sp_lu().map_err(|e| SolveError::Factorisation {
        kind: "lu",
        message: format!("{e:?}"),
    })?;
    let rhs = faer::Col::from_fn(b.len(), |i| b[i]);
    let x = lu.solve(&rhs);
    let x: Vec<f64> = (0..b.len()).map(|i| x[i]).collect();
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(SolveError::Factorisation {
            kind: "lu",
            message: "the matrix is singular".into(),
        })
    }
}

fn norm(x: &[f64]) -> f64 {
    dot(x, x).sqrt()
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// The inverse diagonal (Jacobi preconditioner); 1 where the diagonal vanishes.
fn inverse_diagonal(k: &CsrMatrix) -> Vec<f64> {
    (0..k.n_rows())
        .map(|i| {
            let d = k.get(i, i);
            if d != 0.0 {
                1.0 / d
            } else {
                1.0
            }
        })
        .collect()
}

fn conjugate_gradient(
    k: &CsrMatrix,
    b: &[f64],
    params: &SolverParams,
) -> Result<(Vec<f64>, usize), SolveError> {
    let n = b.len();
    let nb = norm(b);
    let mut x = vec![0.0; n];
    if nb == 0.0 {
        return Ok((x, 0));
    }
    let m = inverse_diagonal(k);
    let mut r = b.to_vec();
    let mut z: Vec<f64> = r.iter().zip(&m).map(|(r, m)| r * m).collect();
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    for iteration in 1..=params.max_iterations {
        let kp = k.mul_vec(&p);
        let pkp = dot(&p, &kp);
        if pkp.is_nan() || pkp <= 0.0 {
            return Err(SolveError::Breakdown {
                kind: "cg",
                iteration,
                residual: norm(&r) / nb,
            });
        }
        let alpha = rz / pkp;
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * kp[i];
        }
        if norm(&r) <= params.tolerance * nb {
            return Ok((x, iteration));
        }
        for i in 0..n {
            z[i] = r[i] * m[i];
        }
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    Err(SolveError::NoConvergence {
        kind: "cg",
        iterations: params.max_iterations,
        residual: norm(&r) / nb,
    })
}

fn bicgstab(
    k: &CsrMatrix,
    b: &[f64],
    params: &SolverParams,
) -> Result<(Vec<f64>, usize), SolveError> {
    let n = b.len();
    let nb = norm(b);
    let mut x = vec![0.0; n];
    if nb == 0.0 {
        return Ok((x, 0));
    }
    let m = inverse_diagonal(k);
    let mut r = b.to_vec();
    let shadow = r.clone();
    let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
    let mut v = vec![0.0; n];
    let mut p = vec![0.0; n];
    let breakdown = |iteration, r: &[f64]| SolveError::Breakdown {
        kind: "bicgstab",
        iteration,
        residual: norm(r) / nb,
    };
    for iteration in 1..=params.max_iterations {
        let rho_next = dot(&shadow, &r);
        if rho_next == 0.0 || omega == 0.0 {
            return Err(breakdown(iteration, &r));
        }
        let beta = (rho_next / rho) * (alpha / omega);
        rho = rho_next;
        for i in 0..n {
            p[i] = r[i] + beta * (p[i] - omega * v[i]);
        }
        let y: Vec<f64> = p.iter().zip(&m).map(|(p, m)| p * m).collect();
        v = k.mul_vec(&y);
        let sv = dot(&shadow, &v);
        if sv == 0.0 {
            return Err(breakdown(iteration, &r));
        }
        alpha = rho / sv;
        let s: Vec<f64> = r.iter().zip(&v).map(|(r, v)| r - alpha * v).collect();
        if norm(&s) <= params.tolerance * nb {
            for i in 0..n {
                x[i] += alpha * y[i];
            }
            return Ok((x, iteration));
        }
        let z: Vec<f64> = s.iter().zip(&m).map(|(s, m)| s * m).collect();
        let t = k.mul_vec(&z);
        let tt = dot(&t, &t);
        omega = if tt > 0.0 { dot(&t, &s) / tt } else { 0.0 };
        for i in 0..n {
            x[i] += alpha * y[i] + omega * z[i];
            r[i] = s[i] - omega * t[i];
        }
        if norm(&r) <= params.tolerance * nb {
            return Ok((x, iteration));
        }
    }
    Err(SolveError::NoConvergence {
        kind: "bicgstab",
        iterations: params.max_iterations,
        residual: norm(&r) / nb,
    })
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
