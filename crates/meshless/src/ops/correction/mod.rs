//! Least-norm correction of a linearly consistent gradient for compatibility (thesis
//! Defs. 2.21–2.22, partial correction of §4.3.2).
//!
//! Every linearly consistent gradient is `Ã = A + P(λ)` with one vector `λ_ij` per edge
//! (Def. 2.21). The correction minimises `Σ_ij ‖λ_ij‖² / W_h(x_j − x_i)` subject to prescribed
//! column sums of `Ã` ([`ConstraintSet`]; compatibility `Σ_i Ã_ij = Σ_i Γ_ij` by default). The
//! `D` components decouple into `D` systems `S μ^(α) = r^(α)` with one matrix
//! `S = C D Cᵀ` (`n × n`, symmetric positive semi-definite, null space `{1, x^(β)}`) and
//! `r_j = t_j − Σ_i A_ij`; then `λ = D Cᵀ μ`. The system is solvable exactly when Prop. 2.3
//! holds, which is checked first.
//!
//! Three solvers ([`CorrectionSolver`]), all from [`crate::solve`]:
//! - sparse Cholesky of the assembled `S` with `D + 1` pinned nodes and iterative refinement
//!   (the default: fastest at every size measured);
//! - Jacobi-preconditioned conjugate gradients with matrix-free `S` on the `D` components in
//!   lockstep, a third of the memory, but `S` conditions like a fourth-order operator, so it
//!   needs `O(n)` iterations in 2-D (77× slower than Cholesky for a full correction at `10⁴`
//!   nodes, 16× for a partial one);
//! - conjugate gradients on the assembled `S` preconditioned by smoothed-aggregation multigrid
//!   with the affine near null space, set up for a fourth-order operator
//!   ([`AmgParams::fourth_order`]: prolongator smoothed twice, Chebyshev smoothing, W-cycle):
//!   27, 39, 40, 43 iterations at `10⁴`, `3·10⁴`, `10⁵`, `3·10⁵` nodes (the second-order
//!   set-up needed 77 and 206 at `10⁴` and `10⁵`), but 4–9× slower than Cholesky at every size
//!   measured (`BENCHMARKS.md`, "Fourth-order multigrid").
//!
//! Any other [`SystemSolver`] (PETSc on MPI ranks, `meshless-petsc`) can solve the system
//! instead ([`correct_with`]): `S` is assembled, `D + 1` affinely independent nodes are pinned
//! (the reduced matrix is SPD, and `λ = D Cᵀ μ` does not depend on the null-space part of `μ`),
//! and each component is one solve, refined by re-solving for the defect until it meets the
//! tolerance.
//!
//! Partial correction stops once the defect norm (the Stokes error, for compatibility) reaches
//! a target: the Krylov solvers stop their iteration there; the direct solver scales the full
//! least-norm correction down to the target, which is the least-norm correction that removes
//! that fraction of the defect.

mod constraints;
mod system;

pub use constraints::{Compatibility, ConstraintSet};

pub(crate) use constraints::{affinely_independent_nodes, check_solvable};

use super::diagnostics::stokes_error;
use super::Operators;
use crate::kernel::Weight;
use crate::solve::{
    conjugate_gradient, refine, AmgParams, AmgPreconditioner, FactorStats, Factorization,
    FillOrdering, Jacobi, KrylovParams, LinearOperator, NullSpace, ResidualNorm, SolveError,
    SolverKind, SolverParams, SystemSolver,
};
use crate::sparse::{CsrMatrix, VecCsr};
use crate::{Error, Point};
use serde::Serialize;
use system::{CorrectionSystem, SystemOperator};

/// A failed correction (or construction of Chiu's gradient, [`crate::ops::chiu`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CorrectionError {
    /// The data cannot be corrected: [`Error::NotLinearlyConsistent`] (the gradient is not
    /// linearly consistent) or [`Error::IncompatibleIntegration`] (Prop. 2.3 fails).
    #[error(transparent)]
    Data(#[from] Error),
    /// The linear solve failed: a singular reduced system (a node no edge constrains), or the
    /// solver reached its iteration limit before the target.
    #[error("correction system: {0}")]
    Solve(#[from] SolveError),
}

/// Result of the correction.
type Result<T, E = CorrectionError> = std::result::Result<T, E>;

/// Which solver handles the correction system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum CorrectionSolver {
    /// Sparse Cholesky of `S` on its 2-ring pattern (faer), `D + 1` nodes pinned, with
    /// iterative refinement.
    #[default]
    Direct,
    /// Jacobi-preconditioned conjugate gradients, matrix-free.
    ConjugateGradient,
    /// Conjugate gradients on the assembled `S`, preconditioned by smoothed-aggregation
    /// multigrid with the affine functions `{1, x^(β)}` as near null space
    /// ([`crate::solve::amg`]).
    Multigrid,
}

/// Parameters of [`least_norm_correction`] and [`correct`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CorrectionParams {
    /// The solver.
    pub solver: CorrectionSolver,
    /// Full correction stops when the defect norm is at most `tolerance` times its initial
    /// value.
    pub tolerance: f64,
    /// Iteration limit of conjugate gradients, or limit on the solves (one plus refinements)
    /// of the direct solver.
    pub max_iterations: usize,
    /// Partial correction: stop once the defect norm (the Stokes error) is at most this value,
    /// instead of at `tolerance`.
    pub stokes_target: Option<f64>,
    /// Set-up of the multigrid hierarchy ([`CorrectionSolver::Multigrid`]); the default is
    /// [`AmgParams::fourth_order`].
    pub amg: AmgParams,
    /// Fill-reducing ordering of the Cholesky factor of `S` ([`CorrectionSolver::Direct`]).
    pub ordering: FillOrdering,
}

impl Default for CorrectionParams {
    fn default() -> Self {
        CorrectionParams {
            solver: CorrectionSolver::default(),
            // The round-off floor of the refined defect `r − S μ` grows with n: measured
            // 5e-13 at 2e3 nodes, 1e-12 at 3e4 and 2e-11 to 5e-11 at 1e5 to 1e6 (one or two
            // solves); 1e-10 is reached at every size measured.
            tolerance: 1e-10,
            max_iterations: 100_000,
            stokes_target: None,
            amg: AmgParams::fourth_order(),
            ordering: FillOrdering::default(),
        }
    }
}

impl CorrectionParams {
    /// These parameters with another solver.
    pub fn with_solver(mut self, solver: CorrectionSolver) -> Self {
        self.solver = solver;
        self
    }

    /// These parameters with another fill-reducing ordering for the direct solver.
    pub fn with_ordering(mut self, ordering: FillOrdering) -> Self {
        self.ordering = ordering;
        self
    }

    /// These parameters with a partial-correction target (`None`: full correction).
    pub fn with_stokes_target(mut self, stokes_target: Option<f64>) -> Self {
        self.stokes_target = stokes_target;
        self
    }
}

/// What a correction did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CorrectionInfo {
    /// CG iterations, or direct solves (one plus refinements).
    pub iterations: usize,
    /// Final defect norm relative to the initial one.
    pub residual: f64,
    /// Defect norm before the correction (the Stokes error, for compatibility).
    pub stokes_before: f64,
    /// Defect norm after the correction.
    pub stokes_after: f64,
    /// Wall-clock time of the correction.
    pub seconds: f64,
    /// Levels of the multigrid hierarchy ([`CorrectionSolver::Multigrid`] only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub levels: Option<usize>,
    /// Operator complexity of the multigrid hierarchy ([`CorrectionSolver::Multigrid`] only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub operator_complexity: Option<f64>,
    /// Seconds from the start of the correction until the hierarchy is ready (the system,
    /// its assembly and the set-up; [`CorrectionSolver::Multigrid`] only); the rest of
    /// `seconds` is CG and the update.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub setup_seconds: Option<f64>,
    /// Ordering, factor size and phase times of the Cholesky factor of `S`
    /// ([`CorrectionSolver::Direct`] only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub factor: Option<FactorStats>,
}

/// Corrects `operators.gradient` for compatibility with `(V, Γ)` in place, with the edge weights
/// `W_h(x_k − x_i) = weight((‖x_k − x_i‖)/h)` (Defs. 2.21–2.22). `stokes_after` is the Stokes
/// error [`stokes_error`] of the corrected triple.
///
/// With a singular weight and a singular-weight DMLS gradient built with the same weight, the
/// result is Chiu's optimal gradient (Prop. 2.5, [`crate::ops::chiu`]).
///
/// # Errors
/// As [`least_norm_correction`].
///
/// # Panics
/// If `points` and `operators` have different node counts.
pub fn correct<const D: usize>(
    operators: &mut Operators<D>,
    points: &[Point<D>],
    h: f64,
    weight: Weight,
    params: &CorrectionParams,
) -> Result<CorrectionInfo> {
    correct_on(operators, points, h, weight, params, None)
}

/// [`correct`] with the correction system solved by `engine` (module doc): `params.solver`
/// picks its method, `direct` → [`SolverKind::Direct`], `conjugate_gradient` →
/// [`SolverKind::Cg`], `multigrid` → [`SolverKind::Amg`] with the affine near null space. The
/// library's own stack ([`SystemSolver::is_own_stack`]) keeps the tuned paths of [`correct`].
///
/// # Errors
/// As [`least_norm_correction`]; the engine's failures as [`CorrectionError::Solve`].
///
/// # Panics
/// As [`correct`].
pub fn correct_with<const D: usize>(
    operators: &mut Operators<D>,
    points: &[Point<D>],
    h: f64,
    weight: Weight,
    params: &CorrectionParams,
    engine: &dyn SystemSolver,
) -> Result<CorrectionInfo> {
    let engine = (!engine.is_own_stack()).then_some(engine);
    correct_on(operators, points, h, weight, params, engine)
}

fn correct_on<const D: usize>(
    operators: &mut Operators<D>,
    points: &[Point<D>],
    h: f64,
    weight: Weight,
    params: &CorrectionParams,
    engine: Option<&dyn SystemSolver>,
) -> Result<CorrectionInfo> {
    let constraints = Compatibility {
        boundary: &operators.boundary,
        volumes: &operators.volumes,
    };
    let edge_weight = |i: usize, k: usize| weight.value((points[k] - points[i]).norm() / h);
    let (gradient, mut info) = least_norm_correction_on(
        &operators.gradient,
        points,
        &operators.volumes,
        edge_weight,
        &constraints,
        params,
        engine,
    )?;
    operators.gradient = gradient;
    info.stokes_after = stokes_error(operators);
    Ok(info)
}

/// The least-norm correction `Ã = A + P(λ)` of the linearly consistent `gradient` that meets
/// `constraints`, with cost `Σ_ij ‖λ_ij‖² / edge_weight(i, j)` over the edges `j ≠ i` of the
/// gradient's graph (Defs. 2.21–2.22). The corrected gradient keeps the graph of `gradient`.
///
/// # Errors
/// - [`CorrectionError::Data`] with [`Error::NotLinearlyConsistent`] if `gradient` is not
///   linearly consistent, or [`Error::IncompatibleIntegration`] naming the violated condition
///   of Prop. 2.3;
/// - [`CorrectionError::Solve`] with [`SolveError::NoConvergence`] if the solver reaches
///   `max_iterations` first, or [`SolveError::Factorisation`] if the direct solver cannot factor
///   `S`.
///
/// # Panics
/// If the lengths of `points`, `volumes` and the gradient's rows disagree, or if `edge_weight`
/// returns a negative or non-finite value.
pub fn least_norm_correction<const D: usize>(
    gradient: &VecCsr<D>,
    points: &[Point<D>],
    volumes: &[f64],
    edge_weight: impl Fn(usize, usize) -> f64 + Sync,
    constraints: &impl ConstraintSet<D>,
    params: &CorrectionParams,
) -> Result<(VecCsr<D>, CorrectionInfo)> {
    least_norm_correction_on(
        gradient,
        points,
        volumes,
        edge_weight,
        constraints,
        params,
        None,
    )
}

/// [`least_norm_correction`] with the system solved by `engine`, as [`correct_with`] does.
///
/// # Errors
/// As [`least_norm_correction`]; the engine's failures as [`CorrectionError::Solve`].
///
/// # Panics
/// As [`least_norm_correction`].
pub fn least_norm_correction_with<const D: usize>(
    gradient: &VecCsr<D>,
    points: &[Point<D>],
    volumes: &[f64],
    edge_weight: impl Fn(usize, usize) -> f64 + Sync,
    constraints: &impl ConstraintSet<D>,
    params: &CorrectionParams,
    engine: &dyn SystemSolver,
) -> Result<(VecCsr<D>, CorrectionInfo)> {
    least_norm_correction_on(
        gradient,
        points,
        volumes,
        edge_weight,
        constraints,
        params,
        (!engine.is_own_stack()).then_some(engine),
    )
}

/// [`least_norm_correction`] on the library's solvers (`engine = None`) or on `engine`.
fn least_norm_correction_on<const D: usize>(
    gradient: &VecCsr<D>,
    points: &[Point<D>],
    volumes: &[f64],
    edge_weight: impl Fn(usize, usize) -> f64 + Sync,
    constraints: &impl ConstraintSet<D>,
    params: &CorrectionParams,
    engine: Option<&dyn SystemSolver>,
) -> Result<(VecCsr<D>, CorrectionInfo)> {
    let clock = std::time::Instant::now();
    let system = CorrectionSystem::new(gradient, points, volumes, edge_weight)?;
    let targets = constraints.column_targets();
    assert_eq!(targets.len(), points.len(), "one column target per node");
    constraints::check_solvable(&targets, points, volumes, constraints.target_name())?;
    let defect_weights = constraints.defect_weights();
    let norm = ResidualNorm::Weighted(&defect_weights);
    let defect_norm = |defect: &[Point<D>]| norm.of(defect);
    let defect_of = |a: &VecCsr<D>| -> Vec<Point<D>> {
        targets.iter().zip(a.column_sums()).map(|(t, s)| t - s).collect()
    };
    let mut rhs = defect_of(gradient);
    let before = defect_norm(&rhs);
    let goal = params.stokes_target.unwrap_or(params.tolerance * before);
    if before <= goal {
        let info = CorrectionInfo {
            iterations: 0,
            residual: 1.0,
            stokes_before: before,
            stokes_after: before,
            seconds: clock.elapsed().as_secs_f64(),
            levels: None,
            operator_complexity: None,
            setup_seconds: None,
            factor: None,
        };
        return Ok((gradient.clone(), info));
    }
    let null_space = affine_null_space(points);
    null_space.project(&mut rhs);
    let mut hierarchy = None;
    if let Some(engine) = engine {
        let full = params.tolerance * before;
        let (x, residual_norm, solves) =
            solve_with_engine(engine, &system, &rhs, &null_space, points, params, norm)?;
        let scale = if goal > full {
            1.0 - (goal - residual_norm) / before
        } else {
            1.0
        };
        let multipliers: Vec<Point<D>> = x.into_iter().map(|m| m * scale).collect();
        return Ok(corrected_by(
            gradient,
            &system,
            &multipliers,
            solves,
            before,
            defect_of,
            defect_norm,
            clock,
            None,
            None,
        ));
    }
    let mut factor_stats = None;
    let (multipliers, iterations) = match params.solver {
        CorrectionSolver::ConjugateGradient => {
            let krylov = KrylovParams {
                target: goal,
                max_iterations: params.max_iterations,
                norm,
                null_space: Some(&null_space),
            };
            let operator = SystemOperator::new(&system);
            let solution = conjugate_gradient(&operator, &Jacobi::of(&operator), &rhs, &krylov)?;
            (solution.x, solution.iterations)
        }
        CorrectionSolver::Multigrid => {
            let assembled = system.assemble();
            let amg = AmgPreconditioner::new(&assembled, null_space.basis(), &params.amg)?;
            hierarchy = Some((
                amg.amg.n_levels(),
                amg.amg.operator_complexity(),
                clock.elapsed().as_secs_f64(),
            ));
            let (x, _, iterations) =
                restarted_cg(&assembled, &amg, &rhs, &null_space, norm, goal, params)?;
            (x, iterations)
        }
        CorrectionSolver::Direct => {
            let full = params.tolerance * before;
            let target = full.min(goal);
            let factor = Factorization::cholesky_ordered(
                &system.assemble(),
                &affinely_independent_nodes(points),
                params.ordering,
            )?;
            factor_stats = factor.stats();
            // The matrix-free operator's scratch is allocated after the factorisation's peak.
            let operator = SystemOperator::new(&system);
            let refined = refine(
                &operator,
                &factor,
                &rhs,
                norm,
                target,
                params.max_iterations,
            )?;
            // Refinement contracts by about cond(S)·ε per step; on a badly conditioned S
            // (measured: the crack-centre cloud of 2 000 nodes) it stagnates near 1e-6
            // relative. Conjugate gradients preconditioned by the same factor converge
            // whenever the factor is a fair approximation of S⁻¹.
            let (x, residual_norm, solves) = if refined.residual_norm <= target {
                (refined.x, refined.residual_norm, refined.solves)
            } else {
                let krylov = KrylovParams {
                    target,
                    max_iterations: params.max_iterations,
                    norm,
                    null_space: Some(&null_space),
                };
                let solution = conjugate_gradient(&operator, &factor, &rhs, &krylov)?;
                let solves = refined.solves + solution.iterations + 1;
                (solution.x, solution.residual_norm, solves)
            };
            // Partial: the defect of θ μ is (1 − θ) r + θ ρ, whose norm is at most the goal.
            let scale = if goal > full {
                1.0 - (goal - residual_norm) / before
            } else {
                1.0
            };
            let multipliers = x.into_iter().map(|m| m * scale).collect();
            (multipliers, solves)
        }
    };
    Ok(corrected_by(
        gradient,
        &system,
        &multipliers,
        iterations,
        before,
        defect_of,
        defect_norm,
        clock,
        hierarchy,
        factor_stats,
    ))
}

/// The relative reduction each conjugate-gradient pass of [`restarted_cg`] asks of its
/// right-hand side. One pass to the full tolerance (1e-10 relative) stalls at the round-off
/// floor of the recursively updated residual on `S` (condition `~n²`): at 3·10⁵ nodes CG broke
/// down at 6e-10 relative; two passes of 1e-6 reach 1e-10 in about the same iterations.
const CG_PASS_REDUCTION: f64 = 1e-6;

/// Conjugate gradients preconditioned by `m` on `S μ = r`, restarted from the true defect
/// `r − S μ` (projected off the null space) after each pass: a pass stops at
/// `max(goal, CG_PASS_REDUCTION ‖defect‖)`, the passes stop once the true defect is at most
/// `goal`. Returns `μ`, its defect norm and the iterations of all passes.
///
/// # Errors
/// [`SolveError::NoConvergence`] if the iterations exceed `params.max_iterations` or a pass
/// does not halve the true defect; a pass's [`SolveError::Breakdown`].
fn restarted_cg<const D: usize>(
    s: &CsrMatrix,
    m: &AmgPreconditioner,
    rhs: &[Point<D>],
    null_space: &NullSpace,
    norm: ResidualNorm<'_>,
    goal: f64,
    params: &CorrectionParams,
) -> Result<(Vec<Point<D>>, f64, usize)> {
    let mut x = vec![Point::<D>::zeros(); rhs.len()];
    let mut defect = rhs.to_vec();
    let mut residual = norm.of(&defect);
    let mut iterations = 0;
    while residual > goal {
        let krylov = KrylovParams {
            target: goal.max(CG_PASS_REDUCTION * residual),
            max_iterations: params.max_iterations - iterations,
            norm,
            null_space: Some(null_space),
        };
        let pass = conjugate_gradient(s, m, &defect, &krylov).map_err(|e| match e {
            SolveError::NoConvergence { kind, residual, .. } => SolveError::NoConvergence {
                kind,
                iterations: params.max_iterations,
                residual,
            },
            other => other,
        })?;
        iterations += pass.iterations;
        x.iter_mut().zip(&pass.x).for_each(|(x, d)| *x += d);
        let mut sx = vec![Point::<D>::zeros(); rhs.len()];
        LinearOperator::apply(s, &x, &mut sx);
        defect = rhs.iter().zip(&sx).map(|(r, s)| r - s).collect();
        null_space.project(&mut defect);
        let next = norm.of(&defect);
        if next > goal && next > 0.5 * residual {
            return Err(SolveError::NoConvergence {
                kind: "restarted cg",
                iterations,
                residual: next,
            }
            .into());
        }
        residual = next;
    }
    Ok((x, residual, iterations))
}

/// The gradient corrected by the multipliers `μ` (`Ã = A + P(D Cᵀ μ)`) and what the correction
/// did.
#[allow(clippy::too_many_arguments)]
fn corrected_by<const D: usize>(
    gradient: &VecCsr<D>,
    system: &CorrectionSystem<'_, D>,
    multipliers: &[Point<D>],
    iterations: usize,
    before: f64,
    defect_of: impl Fn(&VecCsr<D>) -> Vec<Point<D>>,
    defect_norm: impl Fn(&[Point<D>]) -> f64,
    clock: std::time::Instant,
    hierarchy: Option<(usize, f64, f64)>,
    factor_stats: Option<FactorStats>,
) -> (VecCsr<D>, CorrectionInfo) {
    let mut correction = vec![Point::<D>::zeros(); gradient.nnz()];
    system.correction_into(multipliers, &mut correction);
    let corrected = VecCsr::new(
        gradient.graph().clone(),
        gradient
            .values()
            .iter()
            .zip(&correction)
            .map(|(a, p)| a + p)
            .collect(),
    );
    let after = defect_norm(&defect_of(&corrected));
    let info = CorrectionInfo {
        iterations,
        residual: after / before,
        stokes_before: before,
        stokes_after: after,
        seconds: clock.elapsed().as_secs_f64(),
        levels: hierarchy.map(|h| h.0),
        operator_complexity: hierarchy.map(|h| h.1),
        setup_seconds: hierarchy.map(|h| h.2),
        factor: factor_stats,
    };
    (corrected, info)
}

/// The relative residual each engine solve must reach; the refinement of
/// [`solve_with_engine`] takes the defect the rest of the way. `S` conditions like a
/// fourth-order operator: MUMPS's Cholesky of the pinned `S` of 10⁵ nodes leaves 6.5e-8.
const ENGINE_SOLVE_TOLERANCE: f64 = 1e-6;

/// Solves `S μ = r` with `engine`, component by component, on `S` with `D + 1` affinely
/// independent nodes pinned, each solve to [`ENGINE_SOLVE_TOLERANCE`]; the components are
/// re-solved for their defect (iterative refinement) until the defect norm meets
/// `params.tolerance · ‖r‖`; refinement that
/// stops halving the defect is a [`SolveError::NoConvergence`]. Returns `μ`, the final defect
/// norm and the solves.
fn solve_with_engine<const D: usize>(
    engine: &dyn SystemSolver,
    system: &CorrectionSystem<'_, D>,
    rhs: &[Point<D>],
    null_space: &NullSpace,
    points: &[Point<D>],
    params: &CorrectionParams,
    norm: ResidualNorm<'_>,
) -> Result<(Vec<Point<D>>, f64, usize)> {
    let kind = match params.solver {
        CorrectionSolver::Direct => SolverKind::Direct,
        CorrectionSolver::ConjugateGradient => SolverKind::Cg,
        CorrectionSolver::Multigrid => SolverKind::Amg,
    };
    let solver = SolverParams {
        kind,
        tolerance: params.tolerance.max(ENGINE_SOLVE_TOLERANCE),
        max_iterations: params.max_iterations,
        amg: params.amg,
        ordering: params.ordering,
    };
    let assembled = system.assemble();
    let pins = affinely_independent_nodes(points);
    let pinned = assembled.pinned(&pins);
    let target = params.tolerance * norm.of(rhs);
    let mut x = vec![Point::<D>::zeros(); rhs.len()];
    let mut defect = rhs.to_vec();
    let mut solves = 0;
    let mut previous = f64::INFINITY;
    loop {
        for a in 0..D {
            let mut b: Vec<f64> = defect.iter().map(|r| r[a]).collect();
            for &p in &pins {
                b[p] = 0.0;
            }
            let (dx, _) = engine.solve(&pinned, &b, &solver, null_space.basis())?;
            x.iter_mut().zip(&dx).for_each(|(x, d)| x[a] += d);
        }
        solves += 1;
        let mut sx = vec![Point::<D>::zeros(); rhs.len()];
        crate::solve::LinearOperator::apply(&assembled, &x, &mut sx);
        defect = rhs.iter().zip(&sx).map(|(r, s)| r - s).collect();
        null_space.project(&mut defect);
        let residual = norm.of(&defect);
        if residual <= target {
            return Ok((x, residual, solves));
        }
        if residual > 0.5 * previous || solves >= params.max_iterations {
            return Err(SolveError::NoConvergence {
                kind: "refinement of the engine's solves",
                iterations: solves,
                residual: residual / norm.of(rhs),
            }
            .into());
        }
        previous = residual;
    }
}

/// The null space `{1, x^(β)}` of `S` (in coordinates centred at the mean node). Projecting
/// the right-hand side onto its complement makes the system consistent to round-off: after the
/// Prop. 2.3 check this changes `r` by at most the check's tolerance.
fn affine_null_space<const D: usize>(points: &[Point<D>]) -> NullSpace {
    let centre = points.iter().sum::<Point<D>>() / points.len() as f64;
    let mut vectors = vec![vec![1.0; points.len()]];
    for b in 0..D {
        vectors.push(points.iter().map(|x| x[b] - centre[b]).collect());
    }
    NullSpace::new(vectors)
}
