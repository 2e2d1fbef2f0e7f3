//! [`PetscSolver`]: the pipeline's linear systems ([`SystemSolver`]) solved by PETSc on all
//! ranks of `PETSC_COMM_WORLD`.
//!
//! Every rank holds the assembled system (the pipeline runs replicated on every rank); the
//! solver cuts it by [`Partition`], inserts the rank's own rows into an `MATAIJ` matrix
//! preallocated exactly (diagonal and off-diagonal block counts per row), solves, and gathers
//! the solution on every rank (`VecScatterCreateToAll`) so the pipeline goes on identically.
//!
//! Our solver kinds map onto PETSc (any PETSc option given to the [`Session`] overrides them,
//! since `KSPSetFromOptions` runs last):
//!
//! | kind | KSP | PC |
//! | --- | --- | --- |
//! | `direct` | `preonly` | `cholesky` (symmetric) or `lu`, MUMPS |
//! | `lu` | `preonly` | `lu`, MUMPS |
//! | `cg` | `cg` | `jacobi` |
//! | `bicgstab` | `bcgs` | `jacobi` |
//! | `amg` | `cg` | `gamg` |
//!
//! The problem's near null space (the constants, or the rigid-body motions of elasticity) is
//! attached to the matrix (`MatSetNearNullSpace`) whatever the method, so a GAMG chosen by the
//! options sees it too.
//!
//! CG stops on the unpreconditioned residual `‖b − Kx‖ ≤ tolerance ‖b‖`, the library's own
//! criterion, unless `-ksp_norm_type` is given. A negative `KSPConvergedReason` becomes
//! [`SolveError::Engine`]; so does a returned solution whose true relative residual exceeds
//! `max(tolerance, 1e-8)`, as for the library's own solvers.

use crate::partition::Partition;
use crate::petsc::{
    check, index, name, type_name, Ksp, Matrix, NullSpace, Scatter, Session, Vector,
};
use crate::{ffi, Error};
use meshless::solve::{
    relative_residual, SolveError, SolveInfo, SolverKind, SolverParams, SystemSolver,
};
use meshless::sparse::CsrMatrix;
use std::cell::RefCell;
use std::time::Instant;

/// What one distributed solve did, beyond [`SolveInfo`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SolveRecord {
    /// The KSP type that ran (`cg`, `preonly`, …).
    pub ksp_type: String,
    /// The preconditioner type (`gamg`, `cholesky`, …).
    pub pc_type: String,
    /// PETSc's `KSPConvergedReason` as a string (`CONVERGED_RTOL`, …).
    pub converged_reason: String,
    /// The unknowns.
    pub rows: usize,
    /// The rows each rank owned.
    pub rows_per_rank: Vec<usize>,
    /// The stored entries each rank owned.
    pub entries_per_rank: Vec<usize>,
    /// The entries of each rank's rows that couple to another rank's unknowns.
    pub off_rank_entries_per_rank: Vec<usize>,
}

/// The [`SystemSolver`] of a PETSc [`Session`]; it keeps a [`SolveRecord`] of every solve.
pub struct PetscSolver<'s> {
    session: &'s Session,
    records: RefCell<Vec<SolveRecord>>,
}

impl<'s> PetscSolver<'s> {
    /// A solver on the ranks of `session`.
    pub fn new(session: &'s Session) -> Self {
        PetscSolver {
            session,
            records: RefCell::new(Vec::new()),
        }
    }

    /// Adds the record of a solve made outside the solver ([`crate::assembly`]).
    pub(crate) fn push_record(&self, record: SolveRecord) {
        self.records.borrow_mut().push(record);
    }

    /// The records of the solves so far.
    pub fn records(&self) -> Vec<SolveRecord> {
        self.records.borrow().clone()
    }

    fn solve_distributed(
        &self,
        k: &CsrMatrix,
        b: &[f64],
        params: &SolverParams,
        near_null: &[Vec<f64>],
    ) -> Result<(Vec<f64>, usize, SolveRecord), Error> {
        let n = k.n_rows();
        let partition = Partition::new(k, self.session.size());
        if let Some(empty) = partition.ranges.iter().position(|r| r.is_empty()) {
            return Err(Error::EmptyRank {
                rank: empty,
                ranks: self.session.size(),
                rows: n,
            });
        }
        let own = partition.ranges[self.session.rank()].clone();
        let local = own.len();
        // SAFETY (all blocks below): PETSc handles are created, used and destroyed on this
        // thread; every pointer passed points into a live Rust buffer of the stated length.
        let comm = unsafe { ffi::PETSC_COMM_WORLD };

        // The rank's rows in distributed numbering, sorted, with exact preallocation.
        let mut rows: Vec<(Vec<ffi::PetscInt>, Vec<f64>)> = Vec::with_capacity(local);
        let (mut diagonal_counts, mut off_counts) =
            (Vec::with_capacity(local), Vec::with_capacity(local));
        for new in own.clone() {
            let (cols, vals) = k.row(partition.order[new]);
            let mut entries: Vec<(usize, f64)> = cols
                .iter()
                .map(|&j| partition.position[j as usize])
                .zip(vals.iter().copied())
                .collect();
            entries.sort_unstable_by_key(|e| e.0);
            let inside = entries.iter().filter(|(j, _)| own.contains(j)).count();
            diagonal_counts.push(index(inside)?);
            off_counts.push(index(entries.len() - inside)?);
            let cols = entries.iter().map(|e| index(e.0)).collect::<Result<_, _>>()?;
            rows.push((cols, entries.into_iter().map(|e| e.1).collect()));
        }
        let mut matrix = Matrix(std::ptr::null_mut());
        unsafe {
            check(ffi::MatCreateAIJ(
                comm,
                index(local)?,
                index(local)?,
                index(n)?,
                index(n)?,
                0,
                diagonal_counts.as_ptr(),
                0,
                off_counts.as_ptr(),
                &mut matrix.0,
            ))?;
            check(ffi::MatSetOption(
                matrix.0,
                ffi::MatOption_MAT_NEW_NONZERO_ALLOCATION_ERR,
                ffi::PetscBool_PETSC_TRUE,
            ))?;
            for (r, (cols, vals)) in own.clone().zip(&rows) {
                let row = index(r)?;
                check(ffi::MatSetValues(
                    matrix.0,
                    1,
                    &row,
                    index(cols.len())?,
                    cols.as_ptr(),
                    vals.as_ptr(),
                    ffi::InsertMode_INSERT_VALUES,
                ))?;
            }
            check(ffi::MatAssemblyBegin(
                matrix.0,
                ffi::MatAssemblyType_MAT_FINAL_ASSEMBLY,
            ))?;
            check(ffi::MatAssemblyEnd(
                matrix.0,
                ffi::MatAssemblyType_MAT_FINAL_ASSEMBLY,
            ))?;
        }
        let symmetric = k.is_symmetric(1e-12);
        if symmetric {
            unsafe {
                check(ffi::MatSetOption(
                    matrix.0,
                    ffi::MatOption_MAT_SYMMETRIC,
                    ffi::PetscBool_PETSC_TRUE,
                ))?;
            }
        }
        drop(rows);

        let distributed = |global: &[f64]| -> Result<Vector, Error> {
            let mut v = Vector(std::ptr::null_mut());
            let values: Vec<f64> = own.clone().map(|new| global[partition.order[new]]).collect();
            let indices = own.clone().map(index).collect::<Result<Vec<_>, _>>()?;
            unsafe {
                check(ffi::VecCreateMPI(comm, index(local)?, index(n)?, &mut v.0))?;
                check(ffi::VecSetValues(
                    v.0,
                    index(local)?,
                    indices.as_ptr(),
                    values.as_ptr(),
                    ffi::InsertMode_INSERT_VALUES,
                ))?;
                check(ffi::VecAssemblyBegin(v.0))?;
                check(ffi::VecAssemblyEnd(v.0))?;
            }
            Ok(v)
        };
        let rhs = distributed(b)?;
        let solution = distributed(&vec![0.0; n])?;

        // Given whatever the method, so that `-pc_type gamg` from the options sees it too.
        let _near = if !near_null.is_empty() {
            // MatNullSpaceCreate wants orthonormal vectors.
            let vectors = orthonormal(near_null)
                .iter()
                .map(|v| distributed(v))
                .collect::<Result<Vec<_>, _>>()?;
            let raw: Vec<ffi::Vec> = vectors.iter().map(|v| v.0).collect();
            let mut space = NullSpace(std::ptr::null_mut());
            unsafe {
                check(ffi::MatNullSpaceCreate(
                    comm,
                    ffi::PetscBool_PETSC_FALSE,
                    index(raw.len())?,
                    raw.as_ptr(),
                    &mut space.0,
                ))?;
                check(ffi::MatSetNearNullSpace(matrix.0, space.0))?;
            }
            Some((vectors, space))
        } else {
            None
        };

        let method = Method::of(params.kind, symmetric);
        let outcome = solve_system(&matrix, &rhs, &solution, params, method)?;
        let (ksp_type, pc_type, reason, iterations) = (
            outcome.ksp_type,
            outcome.pc_type,
            outcome.reason_name,
            outcome.iterations,
        );

        // The whole solution on every rank, back in the library's numbering.
        let mut x = vec![0.0; n];
        for (new, u) in gather_to_all(&solution, n)?.into_iter().enumerate() {
            x[partition.order[new]] = u;
        }
        let per_rank = |count: f64| self.session.all_gather(&[count]);
        let off: usize = off_counts.iter().map(|&c| c as usize).sum();
        let entries: usize = diagonal_counts.iter().map(|&c| c as usize).sum::<usize>() + off;
        let as_counts = |v: Vec<f64>| v.into_iter().map(|c| c as usize).collect();
        let record = SolveRecord {
            ksp_type,
            pc_type,
            converged_reason: reason,
            rows: n,
            rows_per_rank: partition.ranges.iter().map(|r| r.len()).collect(),
            entries_per_rank: as_counts(per_rank(entries as f64)?),
            off_rank_entries_per_rank: as_counts(per_rank(off as f64)?),
        };
        Ok((x, iterations, record))
    }
}

impl SystemSolver for PetscSolver<'_> {
    fn solve(
        &self,
        k: &CsrMatrix,
        b: &[f64],
        params: &SolverParams,
        near_null: &[Vec<f64>],
    ) -> Result<(Vec<f64>, SolveInfo), SolveError> {
        let start = Instant::now();
        let (x, iterations, record) =
            self.solve_distributed(k, b, params, near_null)
                .map_err(|e| SolveError::Engine {
                    engine: "PETSc",
                    message: match e {
                        Error::Petsc(message) => message,
                        other => other.to_string(),
                    },
                })?;
        let residual = relative_residual(k, &x, b);
        if residual.is_nan() || residual > params.tolerance.max(1e-8) {
            return Err(SolveError::Engine {
                engine: "PETSc",
                message: format!(
                    "KSP {} with PC {} returned a solution of relative residual {residual:.3e} \
                     (tolerance {:.1e})",
                    record.ksp_type, record.pc_type, params.tolerance
                ),
            });
        }
        self.records.borrow_mut().push(record);
        Ok((
            x,
            SolveInfo {
                kind: "petsc",
                iterations,
                residual,
                seconds: start.elapsed().as_secs_f64(),
                levels: None,
                operator_complexity: None,
                factor: None,
            },
        ))
    }
}

/// One solve of `matrix x = rhs` into `solution` by `method` (overridden by the PETSc
/// options), a MUMPS factorisation retried with twice the workspace while MUMPS says it was
/// too small; a negative convergence reason is [`Error::Diverged`].
pub(crate) fn solve_system(
    matrix: &Matrix,
    rhs: &Vector,
    solution: &Vector,
    params: &SolverParams,
    method: Method,
) -> Result<Outcome, Error> {
    let retry_workspace = method.factor && !option_given("-mat_mumps_icntl_14")?;
    let mut workspace = MUMPS_WORKSPACE;
    let outcome = loop {
        let outcome = krylov_solve(matrix, rhs, solution, params, method, workspace)?;
        match outcome.mumps_status {
            Some(status)
                if retry_workspace
                    && MUMPS_WORKSPACE_ERRORS.contains(&status)
                    && workspace < 1000 =>
            {
                workspace *= 2;
            }
            _ => break outcome,
        }
    };
    if outcome.reason < 0 {
        let mumps = outcome
            .mumps_status
            .map(|s| {
                format!(" (MUMPS INFOG(1) = {s}, workspace increase ICNTL(14) = {workspace} %)")
            })
            .unwrap_or_default();
        return Err(Error::Diverged {
            ksp: outcome.ksp_type,
            pc: outcome.pc_type,
            reason: format!("{}{mumps}", outcome.reason_name),
            iterations: outcome.iterations,
        });
    }
    Ok(outcome)
}

/// The `n` values of the distributed vector `v` on every rank (`VecScatterCreateToAll`), in
/// the distributed numbering.
pub(crate) fn gather_to_all(v: &Vector, n: usize) -> Result<Vec<f64>, Error> {
    let mut scatter = Scatter(std::ptr::null_mut());
    let mut all = Vector(std::ptr::null_mut());
    // SAFETY: handles of this thread; PETSc's array holds the `n` values of `all`.
    unsafe {
        check(ffi::VecScatterCreateToAll(v.0, &mut scatter.0, &mut all.0))?;
        check(ffi::VecScatterBegin(
            scatter.0,
            v.0,
            all.0,
            ffi::InsertMode_INSERT_VALUES,
            ffi::ScatterMode_SCATTER_FORWARD,
        ))?;
        check(ffi::VecScatterEnd(
            scatter.0,
            v.0,
            all.0,
            ffi::InsertMode_INSERT_VALUES,
            ffi::ScatterMode_SCATTER_FORWARD,
        ))?;
        let mut data: *const f64 = std::ptr::null();
        check(ffi::VecGetArrayRead(all.0, &mut data))?;
        let values = std::slice::from_raw_parts(data, n).to_vec();
        check(ffi::VecRestoreArrayRead(all.0, &mut data))?;
        Ok(values)
    }
}

/// MUMPS's first estimate of its working space is raised by this percentage (ICNTL(14)).
const MUMPS_WORKSPACE: ffi::PetscInt = 35;

/// MUMPS's `INFOG(1)` when a work array was too small (MUMPS users' guide, §8): the
/// factorisation is retried with twice the ICNTL(14) margin, up to 1000 %.
const MUMPS_WORKSPACE_ERRORS: [ffi::PetscInt; 5] = [-8, -9, -11, -14, -15];

/// Our solver kind as PETSc KSP and PC types (module doc).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Method {
    ksp: &'static str,
    pc: &'static str,
    /// A factorisation by MUMPS.
    factor: bool,
}

impl Method {
    pub(crate) fn of(kind: SolverKind, symmetric: bool) -> Self {
        let (ksp, pc, factor) = match kind {
            SolverKind::Direct if symmetric => ("preonly", "cholesky", true),
            SolverKind::Direct | SolverKind::Lu => ("preonly", "lu", true),
            SolverKind::Cg => ("cg", "jacobi", false),
            SolverKind::Bicgstab => ("bcgs", "jacobi", false),
            _ => ("cg", "gamg", false),
        };
        Method { ksp, pc, factor }
    }
}

/// What one KSP solve ended with.
pub(crate) struct Outcome {
    pub(crate) ksp_type: String,
    pub(crate) pc_type: String,
    reason: ffi::KSPConvergedReason,
    pub(crate) reason_name: String,
    pub(crate) iterations: usize,
    /// MUMPS's `INFOG(1)` (0 on success) when MUMPS factored.
    mumps_status: Option<ffi::PetscInt>,
}

/// Whether the options database holds `option`.
fn option_given(option: &str) -> Result<bool, Error> {
    let mut given = ffi::PetscBool_PETSC_FALSE;
    // SAFETY: a NUL-terminated name; PETSc writes one flag.
    check(unsafe {
        ffi::PetscOptionsHasName(
            std::ptr::null_mut(),
            std::ptr::null(),
            name(option).as_ptr(),
            &mut given,
        )
    })?;
    Ok(given == ffi::PetscBool_PETSC_TRUE)
}

/// One KSP solve of `matrix x = rhs` into `solution` by `method` (overridden by the PETSc
/// options), MUMPS's workspace margin being `workspace` percent.
fn krylov_solve(
    matrix: &Matrix,
    rhs: &Vector,
    solution: &Vector,
    params: &SolverParams,
    method: Method,
    workspace: ffi::PetscInt,
) -> Result<Outcome, Error> {
    let mut ksp = Ksp(std::ptr::null_mut());
    // SAFETY: as in `solve_distributed`: handles of this thread, live buffers.
    unsafe {
        check(ffi::KSPCreate(ffi::PETSC_COMM_WORLD, &mut ksp.0))?;
        check(ffi::KSPSetOperators(ksp.0, matrix.0, matrix.0))?;
        check(ffi::KSPSetType(ksp.0, name(method.ksp).as_ptr()))?;
        let mut pc = std::ptr::null_mut();
        check(ffi::KSPGetPC(ksp.0, &mut pc))?;
        check(ffi::PCSetType(pc, name(method.pc).as_ptr()))?;
        if method.factor {
            check(ffi::PCFactorSetMatSolverType(pc, name("mumps").as_ptr()))?;
        }
        check(ffi::KSPSetTolerances(
            ksp.0,
            params.tolerance,
            0.0,
            ffi::PETSC_DEFAULT as f64,
            index(params.max_iterations)?,
        ))?;
        check(ffi::KSPSetFromOptions(ksp.0))?;
        let mut chosen: ffi::KSPType = std::ptr::null();
        check(ffi::KSPGetType(ksp.0, &mut chosen))?;
        let ksp_type = type_name(chosen);
        if ksp_type == "cg" && !option_given("-ksp_norm_type")? {
            check(ffi::KSPSetNormType(
                ksp.0,
                ffi::KSPNormType_KSP_NORM_UNPRECONDITIONED,
            ))?;
        }
        let mut pc_chosen: ffi::PCType = std::ptr::null();
        check(ffi::PCGetType(pc, &mut pc_chosen))?;
        let pc_type = type_name(pc_chosen);
        let mumps = method.factor && matches!(pc_type.as_str(), "cholesky" | "lu");
        let mut factored = std::ptr::null_mut();
        if mumps {
            check(ffi::PCFactorSetUpMatSolverType(pc))?;
            check(ffi::PCFactorGetMatrix(pc, &mut factored))?;
            check(ffi::MatMumpsSetIcntl(factored, 14, workspace))?;
        }
        check(ffi::KSPSolve(ksp.0, rhs.0, solution.0))?;
        let mut reason: ffi::KSPConvergedReason = 0;
        check(ffi::KSPGetConvergedReason(ksp.0, &mut reason))?;
        let mut reason_name: *const std::ffi::c_char = std::ptr::null();
        check(ffi::KSPGetConvergedReasonString(ksp.0, &mut reason_name))?;
        let mut iterations: ffi::PetscInt = 0;
        check(ffi::KSPGetIterationNumber(ksp.0, &mut iterations))?;
        let mumps_status = if mumps {
            let mut status: ffi::PetscInt = 0;
            check(ffi::MatMumpsGetInfog(factored, 1, &mut status))?;
            Some(status)
        } else {
            None
        };
        Ok(Outcome {
            ksp_type,
            pc_type,
            reason,
            reason_name: type_name(reason_name),
            iterations: iterations as usize,
            mumps_status,
        })
    }
}

/// An orthonormal basis of the span of `vectors` (modified Gram–Schmidt, twice; vectors
/// dependent on the earlier ones to 1e-12 are dropped).
fn orthonormal(vectors: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for v in vectors {
        let original = dot(v, v).sqrt();
        let mut w = v.clone();
        for _ in 0..2 {
            for q in &basis {
                let c = dot(&w, q);
                w.iter_mut().zip(q).for_each(|(x, y)| *x -= c * y);
            }
        }
        let norm = dot(&w, &w).sqrt();
        if norm > 1e-12 * original {
            w.iter_mut().for_each(|x| *x /= norm);
            basis.push(w);
        }
    }
    basis
}

#[cfg(test)]
mod tests {
    use super::orthonormal;

    #[test]
    fn the_near_null_basis_is_orthonormal_and_drops_dependent_vectors() {
        let ones = vec![1.0; 5];
        let x: Vec<f64> = (0..5).map(|i| i as f64).collect();
        let twice: Vec<f64> = x.iter().map(|v| 2.0 * v + 3.0).collect();
        let basis = orthonormal(&[ones, x, twice]);
        assert_eq!(basis.len(), 2);
        for (a, u) in basis.iter().enumerate() {
            for (b, v) in basis.iter().enumerate() {
                let d: f64 = u.iter().zip(v).map(|(p, q)| p * q).sum();
                assert!((d - f64::from(u8::from(a == b))).abs() < 1e-14);
            }
        }
    }
}
