//! Least-norm correction for compatibility (thesis Defs. 2.21–2.22, §4.3.2) and Chiu's optimal
//! gradient (Def. 2.20, Prop. 2.5), in 2-D and 3-D.
//!
//! Tolerances: after a full correction the defect sits at the round-off floor of the column
//! sums of `S μ` (about 1e-12 of the initial Stokes error at these sizes); linear consistency
//! is preserved exactly by the parametrisation, so it stays at the 1e-14 round-off of the
//! uncorrected construction.

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::{Kernel, Weight};
use meshless::neighbors::{neighbor_graph, NeighborSearch};
use meshless::ops::chiu::chiu_gradient;
use meshless::ops::correction::{
    correct, correct_with, CorrectionError, CorrectionParams, CorrectionSolver,
};
use meshless::ops::diagnostics::{column_sum_defect, consistency, stokes_error};
use meshless::ops::mls::dmls;
use meshless::ops::sph::sph_gradient;
use meshless::ops::{boundary, volumes, Operators};
use meshless::solve::{
    AmgParams, FillOrdering, OwnStack, SolveError, SolveInfo, SolverParams, SystemSolver,
};
use meshless::sparse::{CsrMatrix, Graph, VecCsr};
use meshless::{Error, Point};
use std::sync::Arc;

struct Setup<const D: usize> {
    points: Vec<Point<D>>,
    graph: Arc<Graph>,
    volumes: Vec<f64>,
    boundary: VecCsr<D>,
    h: f64,
}

/// Halton nodes in the unit box plus a boundary row, uniform volumes,
/// `h = factor (|Ω|/n)^{1/D}`; the boundary row of a box meets Prop. 2.3 exactly.
fn setup<const D: usize>(n: usize, factor: f64) -> Setup<D> {
    let domain = Domain::<D>::unit_box();
    let spacing = (1.0 / n as f64).powf(1.0 / D as f64);
    let n_boundary = (domain.boundary_measure() / spacing.powi(D as i32 - 1)).round() as usize;
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)
        .unwrap()
        .with_boundary_row(&domain, n_boundary)
        .unwrap();
    let n_total = cloud.n_nodes();
    let h = factor * (1.0 / n_total as f64).powf(1.0 / D as f64);
    let graph = Arc::new(neighbor_graph(&cloud.points, h, NeighborSearch::CellList).unwrap());
    Setup {
        boundary: boundary::boundary_row(&cloud),
        points: cloud.points,
        graph,
        volumes: volumes::uniform(n_total, 1.0),
        h,
    }
}

impl<const D: usize> Setup<D> {
    fn dmls_operators(&self, weight: Weight) -> Operators<D> {
        let a = dmls(&self.points, &self.graph, &self.volumes, self.h, 1, weight).unwrap();
        Operators::new(self.volumes.clone(), a, self.boundary.clone())
    }
}

fn full(solver: CorrectionSolver) -> CorrectionParams {
    let mut params = CorrectionParams::default().with_solver(solver);
    params.tolerance = 1e-12;
    params
}

fn check_full_correction<const D: usize>(n: usize, factor: f64, solver: CorrectionSolver) {
    let s = setup::<D>(n, factor);
    let weight = Weight::Regular(Kernel::WendlandC2);
    let mut ops = s.dmls_operators(weight);
    let before = stokes_error(&ops);
    let info = correct(&mut ops, &s.points, s.h, weight, &full(solver)).unwrap();
    let after = stokes_error(&ops);
    let label = format!("{D}-D {solver:?}: {info:?}");
    assert!(
        before > 1.0,
        "the uncorrected Stokes error is O(1/h): {label}"
    );
    assert!(
        (info.stokes_before - before).abs() <= 1e-12 * before,
        "{label}"
    );
    assert!(info.stokes_after == after && info.iterations > 0, "{label}");
    assert!(after <= 1e-9 && after <= 1e-10 * before, "{label}");
    assert!(
        column_sum_defect(&ops) <= 1e-10 * s.volumes[0] / s.h,
        "{label}"
    );
    let c = consistency(&ops.gradient, &s.points, &s.volumes, s.h);
    assert!(c.order0 <= 1e-10 && c.order1 <= 1e-10, "{label}: {c:?}");
}

#[test]
fn full_correction_is_compatible_and_linearly_consistent_2d() {
    check_full_correction::<2>(800, 2.6, CorrectionSolver::Direct);
    check_full_correction::<2>(800, 2.6, CorrectionSolver::ConjugateGradient);
    check_full_correction::<2>(3000, 2.6, CorrectionSolver::Multigrid);
}

#[test]
fn full_correction_is_compatible_and_linearly_consistent_3d() {
    check_full_correction::<3>(1200, 2.4, CorrectionSolver::Direct);
    check_full_correction::<3>(1200, 2.4, CorrectionSolver::ConjugateGradient);
    check_full_correction::<3>(3000, 2.4, CorrectionSolver::Multigrid);
}

/// CG with the fourth-order multigrid ([`AmgParams::fourth_order`], the default of
/// `CorrectionSolver::Multigrid`) solves the correction system to the full tolerance and gives
/// the direct solver's corrected gradient; it needs fewer iterations than the second-order
/// set-up ([`AmgParams::default`]); and an iteration limit it cannot meet is an error, not a
/// partial answer.
fn check_multigrid_matches_direct<const D: usize>(n: usize, factor: f64) {
    let s = setup::<D>(n, factor);
    let weight = Weight::Singular;
    let run = |params: &CorrectionParams| {
        let mut ops = s.dmls_operators(weight);
        correct(&mut ops, &s.points, s.h, weight, params).map(|info| (info, ops))
    };
    let (direct, direct_ops) = run(&full(CorrectionSolver::Direct)).unwrap();
    let (multigrid, multigrid_ops) = run(&full(CorrectionSolver::Multigrid)).unwrap();
    let label = format!("{D}-D: {multigrid:?} against {direct:?}");
    assert_eq!(
        full(CorrectionSolver::Multigrid).amg,
        AmgParams::fourth_order()
    );
    assert!(multigrid.levels.unwrap() >= 2, "{label}");
    assert!(multigrid.operator_complexity.unwrap() > 1.0, "{label}");
    let setup = multigrid.setup_seconds.unwrap();
    assert!(setup > 0.0 && setup <= multigrid.seconds, "{label}");
    assert!(direct.setup_seconds.is_none(), "{label}");
    assert!(multigrid.stokes_after <= 1e-9, "{label}");
    assert!(
        multigrid.stokes_after <= 1e-10 * multigrid.stokes_before,
        "{label}"
    );
    let difference = max_difference(&direct_ops.gradient, &multigrid_ops.gradient);
    assert!(difference <= 1e-9, "{label}: differs by {difference:e}");
    let c = consistency(&multigrid_ops.gradient, &s.points, &s.volumes, s.h);
    assert!(c.order0 <= 1e-10 && c.order1 <= 1e-10, "{label}: {c:?}");
    // At the default tolerance: at 1e-12 the second-order set-up stalls at the round-off
    // floor of the singular-weight `S` (1.4e-12, NoConvergence from the restarted CG); the
    // looser target favours it.
    let mut second_order = CorrectionParams::default().with_solver(CorrectionSolver::Multigrid);
    second_order.amg = AmgParams::default();
    let (classic, _) = run(&second_order).unwrap();
    assert!(
        multigrid.iterations < classic.iterations,
        "{label}: the second-order set-up took {}",
        classic.iterations
    );
    let mut limited = full(CorrectionSolver::Multigrid);
    limited.max_iterations = 3;
    let error = run(&limited).map(|r| r.0);
    assert!(
        matches!(
            error,
            Err(CorrectionError::Solve(SolveError::NoConvergence {
                kind: "cg",
                iterations: 3,
                ..
            }))
        ),
        "{D}-D: {error:?}"
    );
}

#[test]
fn fourth_order_multigrid_reproduces_the_direct_correction_2d() {
    check_multigrid_matches_direct::<2>(4000, 2.6);
}

#[test]
fn fourth_order_multigrid_reproduces_the_direct_correction_3d() {
    check_multigrid_matches_direct::<3>(3000, 2.4);
}

/// The direct solver with nested dissection (METIS) gives the same corrected gradient as with
/// AMD, to round-off, and reports the ordering it used.
fn check_orderings_agree<const D: usize>(n: usize, factor: f64) {
    let run = |ordering: FillOrdering| {
        let s = setup::<D>(n, factor);
        let weight = Weight::Regular(Kernel::WendlandC2);
        let mut ops = s.dmls_operators(weight);
        let params = full(CorrectionSolver::Direct).with_ordering(ordering);
        let info = correct(&mut ops, &s.points, s.h, weight, &params).unwrap();
        (info, ops.gradient)
    };
    let (amd, a) = run(FillOrdering::Amd);
    let (metis, m) = run(FillOrdering::Metis);
    let label = format!("{D}-D: {amd:?} against {metis:?}");
    assert_eq!(amd.factor.unwrap().ordering, "amd", "{label}");
    assert_eq!(metis.factor.unwrap().ordering, "metis", "{label}");
    assert!(
        amd.stokes_after <= 1e-9 && metis.stokes_after <= 1e-9,
        "{label}"
    );
    assert!(max_difference(&a, &m) <= 1e-10, "{label}");
}

#[test]
fn the_correction_is_the_same_with_either_fill_ordering() {
    check_orderings_agree::<2>(1500, 2.6);
    check_orderings_agree::<3>(1200, 2.4);
}

#[test]
fn violated_prop_2_3_names_the_condition() {
    let s = setup::<2>(400, 2.6);
    let weight = Weight::default();
    let params = CorrectionParams::default();
    // Σ V ≠ Σ Γ ⊗ x: volumes 10 % too large, gradient built consistently with them.
    let larger: Vec<f64> = s.volumes.iter().map(|v| 1.1 * v).collect();
    let a = dmls(&s.points, &s.graph, &larger, s.h, 1, weight).unwrap();
    let mut ops = Operators::new(larger, a, s.boundary.clone());
    match correct(&mut ops, &s.points, s.h, weight, &params) {
        Err(CorrectionError::Data(Error::IncompatibleIntegration {
            condition,
            residual,
        })) => {
            assert!(condition.contains("⊗ x_j"), "{condition}");
            assert!(
                (residual - 0.1 * 2f64.sqrt() / 1.1).abs() < 1e-9,
                "{residual}"
            );
        }
        other => panic!("expected the moment condition to fail, got {other:?}"),
    }
    // Σ Γ ≠ 0: one boundary weight changed.
    let mut ops = s.dmls_operators(weight);
    ops.boundary.values_mut()[0] *= 1.5;
    match correct(&mut ops, &s.points, s.h, weight, &params) {
        Err(CorrectionError::Data(Error::IncompatibleIntegration { condition, .. })) => {
            assert!(condition.contains("Σ_ij Γ_ij = 0"), "{condition}");
        }
        other => panic!("expected the flux condition to fail, got {other:?}"),
    }
    // The correction is defined for linearly consistent gradients only.
    let sph = sph_gradient(&s.points, &s.graph, &s.volumes, s.h, Kernel::WendlandC2).unwrap();
    let mut ops = Operators::new(s.volumes.clone(), sph, s.boundary.clone());
    assert!(matches!(
        correct(&mut ops, &s.points, s.h, weight, &params),
        Err(CorrectionError::Data(Error::NotLinearlyConsistent { .. }))
    ));
}

/// `Σ_ij ‖A_ij‖² / W_h(x_j − x_i)`, the cost of Def. 2.20 (zero on a singular weight's centre).
fn cost<const D: usize>(a: &VecCsr<D>, s: &Setup<D>, weight: Weight) -> f64 {
    (0..s.points.len())
        .map(|i| {
            let (columns, values) = a.row(i);
            columns
                .iter()
                .zip(values)
                .map(|(&j, v)| {
                    let q = (s.points[j as usize] - s.points[i]).norm() / s.h;
                    v.norm_squared() / weight.value(q)
                })
                .sum::<f64>()
        })
        .sum()
}

fn max_difference<const D: usize>(a: &VecCsr<D>, b: &VecCsr<D>) -> f64 {
    let scale = a.values().iter().map(|v| v.norm()).fold(0.0, f64::max);
    a.values()
        .iter()
        .zip(b.values())
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max)
        / scale
}

fn check_chiu<const D: usize>(n: usize, factor: f64) {
    let s = setup::<D>(n, factor);
    // Prop. 2.5: with a singular weight, corrected DMLS is Chiu's gradient.
    let singular = Weight::Singular;
    let mut corrected = s.dmls_operators(singular);
    let params = full(CorrectionSolver::Direct);
    correct(&mut corrected, &s.points, s.h, singular, &params).unwrap();
    let chiu = chiu_gradient(&s.points, &s.graph, &s.volumes, &s.boundary, s.h, singular).unwrap();
    let chiu_ops = Operators::new(s.volumes.clone(), chiu.clone(), s.boundary.clone());
    let c = consistency(&chiu, &s.points, &s.volumes, s.h);
    assert!(c.order0 < 1e-10 && c.order1 < 1e-10, "{D}-D Chiu: {c:?}");
    assert!(stokes_error(&chiu_ops) < 1e-9, "{D}-D Chiu is compatible");
    let difference = max_difference(&corrected.gradient, &chiu);
    assert!(difference < 1e-9, "{D}-D singular: {difference:e}");
    // With a regular weight the two differ, and Chiu's cost is lower (it is the optimum).
    let regular = Weight::Regular(Kernel::WendlandC2);
    let mut corrected = s.dmls_operators(regular);
    correct(&mut corrected, &s.points, s.h, regular, &params).unwrap();
    let chiu = chiu_gradient(&s.points, &s.graph, &s.volumes, &s.boundary, s.h, regular).unwrap();
    let difference = max_difference(&corrected.gradient, &chiu);
    assert!(difference > 1e-3, "{D}-D regular: {difference:e}");
    let (chiu_cost, corrected_cost) = (
        cost(&chiu, &s, regular),
        cost(&corrected.gradient, &s, regular),
    );
    assert!(
        chiu_cost < (1.0 - 1e-3) * corrected_cost,
        "{D}-D: {chiu_cost} vs {corrected_cost}"
    );
}

#[test]
fn corrected_singular_dmls_is_chius_gradient_2d() {
    check_chiu::<2>(300, 2.6);
}

#[test]
fn corrected_singular_dmls_is_chius_gradient_3d() {
    check_chiu::<3>(350, 2.4);
}

fn check_partial<const D: usize>(n: usize, factor: f64, targets: &[f64]) {
    let s = setup::<D>(n, factor);
    let weight = Weight::Singular;
    for solver in [
        CorrectionSolver::ConjugateGradient,
        CorrectionSolver::Direct,
        CorrectionSolver::Multigrid,
    ] {
        for &target in targets {
            let mut ops = s.dmls_operators(weight);
            let params = CorrectionParams::default()
                .with_solver(solver)
                .with_stokes_target(Some(target));
            let info = correct(&mut ops, &s.points, s.h, weight, &params).unwrap();
            let after = stokes_error(&ops);
            let label = format!("{D}-D {solver:?} target {target}: {info:?}");
            assert!(info.stokes_before > targets[0], "{label}");
            assert!(after <= target, "{label}");
            // CG stops at the first iterate below the target (one Jacobi-preconditioned
            // iteration at most halves the defect here, one fourth-order multigrid iteration
            // cuts it by up to 10×); the direct solver lands on it.
            let floor = match solver {
                CorrectionSolver::Direct => 0.999,
                CorrectionSolver::Multigrid => 0.1,
                _ => 0.5,
            };
            assert!(after >= floor * target, "{label}");
            let c = consistency(&ops.gradient, &s.points, &s.volumes, s.h);
            assert!(c.order0 <= 1e-10 && c.order1 <= 1e-10, "{label}: {c:?}");
        }
    }
}

#[test]
fn partial_correction_stops_at_the_target_2d() {
    // Thesis Fig. 4.13 thresholds.
    check_partial::<2>(1500, 2.3, &[20.0, 5.0, 1.0, 0.1]);
}

#[test]
fn partial_correction_stops_at_the_target_3d() {
    check_partial::<3>(1200, 2.4, &[5.0, 0.5]);
}

/// An engine that is not the library's stack but solves with it: [`correct_with`] takes the
/// engine path (`S` pinned at `D + 1` nodes, one solve per component, refined).
struct Forwarding;

impl SystemSolver for Forwarding {
    fn solve(
        &self,
        k: &CsrMatrix,
        b: &[f64],
        params: &SolverParams,
        near_null: &[Vec<f64>],
    ) -> Result<(Vec<f64>, SolveInfo), SolveError> {
        OwnStack.solve(k, b, params, near_null)
    }
}

/// The correction solved by another engine gives the library's own correction (the two paths
/// share nothing but the assembled `S`).
fn check_engine<const D: usize>(n: usize, factor: f64) {
    let s = setup::<D>(n, factor);
    let weight = Weight::Regular(Kernel::WendlandC2);
    for (solver, target) in [
        (CorrectionSolver::Direct, None),
        (CorrectionSolver::Multigrid, None),
        (CorrectionSolver::Direct, Some(1.0)),
    ] {
        let params = full(solver).with_stokes_target(target);
        let mut own = s.dmls_operators(weight);
        correct(&mut own, &s.points, s.h, weight, &params).unwrap();
        let mut engine = s.dmls_operators(weight);
        let info = correct_with(&mut engine, &s.points, s.h, weight, &params, &Forwarding).unwrap();
        let label = format!("{D}-D {solver:?} target {target:?}: {info:?}");
        let difference = max_difference(&own.gradient, &engine.gradient);
        let after = stokes_error(&engine);
        assert!(difference < 1e-9, "{label}: differs by {difference:e}");
        match target {
            None => assert!(after <= 1e-9, "{label}"),
            Some(t) => assert!(after <= t && after >= 0.999 * t, "{label}"),
        }
        let c = consistency(&engine.gradient, &s.points, &s.volumes, s.h);
        assert!(c.order0 <= 1e-10 && c.order1 <= 1e-10, "{label}: {c:?}");
    }
}

#[test]
fn an_engine_gives_the_librarys_correction_2d() {
    check_engine::<2>(800, 2.6);
}

#[test]
fn an_engine_gives_the_librarys_correction_3d() {
    check_engine::<3>(800, 2.4);
}
