//! Third order on irregular clouds (issue 18): EFG Nitsche with quadratic MLS and
//! variationally consistent cell gradients of order 1 (`formulation = "efg-vc"`), through the
//! library pipeline: the quadratic patch test (and its failure without the correction), the
//! L² and H¹ rates on Halton clouds for the thesis's problem (4.10), the order-1 Stokes error,
//! the refused sliver cell and the refused keys.

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::mesh::{Mesh, Topology};
use meshless::ops::consistent::{Consistency, ConsistentSampling};
use meshless::pde::setup::{DomainSetup, FormulationName, MeshBuilder, MeshSetup, PoissonSetup};
use meshless::pde::{run, PdeError, RunReport, Setup};
use meshless::progress::Silent;
use meshless::solve::SolverKind;
use meshless::study::{convergence, StudyReport};
use meshless::{Error, Point};

/// A quadratic with every monomial, for the patch test.
const QUADRATIC: &str = "1 + x - 2*y + x^2 - 0.5*x*y + 3*y^2";
/// The thesis's problem (4.10).
const SINE: &str = "sin(4*PI*x) * sin(8*PI*y)";

/// `efg-vc` with quadratic MLS on a Halton cloud of `n` nodes (plus the boundary row), about
/// 30 neighbours (`h = 5.5 sqrt(|Ω|/(π n))`), one structured triangle per node, `γ = 200/h`, `δ = 1`.
fn consistent(exact: &str, n: usize) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(1.0), PoissonSetup::exact(exact));
    setup.cloud.n = Some(n);
    setup.smoothing.factor = Some(5.5);
    let disc = &mut setup.discretisation;
    disc.formulation = FormulationName::EfgVc;
    disc.order = 2;
    disc.penalty = Some(200.0);
    disc.stabilisation = 1.0;
    setup
}

fn solve(setup: &Setup) -> RunReport {
    run::<2>(setup, &Silent).unwrap().report
}

fn study(setup: &Setup, sizes: &[usize]) -> StudyReport {
    convergence::<2>(setup, Some(sizes), None, &Silent).unwrap()
}

/// Issue 18, acceptance: a quadratic solution (non-zero Dirichlet data everywhere, constant
/// source) is reproduced to round-off (relative 1e-10) in all three norms, and the identity of
/// the correction holds (order-1 Stokes error at round-off); the constant correction
/// (the Gauss-MLS identity at the cell points) and linear Gauss-MLS EFG do not pass it.
#[test]
fn the_order_one_correction_passes_the_quadratic_patch_test_and_gauss_mls_does_not() {
    let setup = consistent(QUADRATIC, 400);
    let report = solve(&setup);
    let errors = report.errors.unwrap();
    for (name, e) in [
        ("l2_mesh", errors.l2_mesh.unwrap()),
        ("l2_cloud", errors.l2_cloud.unwrap()),
        ("h1_cloud", errors.h1_cloud.unwrap()),
    ] {
        assert!(e < 1e-10, "{name} = {e:.3e}");
    }
    let linear_stokes = report.stokes_error_linear.unwrap();
    assert!(
        linear_stokes < 1e-13,
        "order-1 Stokes error {linear_stokes:.3e}"
    );

    let mut constant = setup.clone();
    constant.discretisation.consistency = Some(Consistency::Constant);
    let report = solve(&constant);
    let l2 = report.errors.unwrap().l2_mesh.unwrap();
    assert!(
        l2 > 1e-6,
        "the constant correction is not exact on quadratics ({l2:.3e})"
    );
    assert!(report.stokes_error_linear.unwrap() > 1e-6);

    let mut gauss = setup.clone();
    gauss.discretisation.formulation = FormulationName::EfgGauss;
    gauss.discretisation.order = 1;
    gauss.discretisation.penalty = Some(10.0);
    gauss.smoothing.factor = None;
    let report = solve(&gauss);
    let l2 = report.errors.unwrap().l2_mesh.unwrap();
    assert!(
        l2 > 1e-6,
        "linear Gauss-MLS EFG is not exact on quadratics ({l2:.3e})"
    );
    assert_eq!(report.stokes_error_linear, None);
}

/// Issue 18, acceptance in 3-D: on the unit cube (Halton, about 33 neighbours, six Kuhn
/// tetrahedra per box, Dirichlet everywhere) a quadratic with every monomial is reproduced to
/// round-off in all three norms: the 4-point tetrahedron rule and Dunavant's face rule are
/// exact on the identity's integrands.
#[test]
fn the_quadratic_patch_test_holds_in_3d_on_tetrahedra() {
    let exact = "1 + x - 2*y + z + x^2 - 0.5*x*y + 3*y^2 + y*z - z^2";
    let mut setup = consistent(exact, 1000);
    setup.domain = DomainSetup::new_box(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    setup.smoothing.factor = Some(3.2);
    setup.mesh = Some(MeshSetup {
        builder: MeshBuilder::Tetrahedra,
        ..MeshSetup::cells_per_node(1.0)
    });
    setup.solver.kind = Some(SolverKind::Direct);
    let report = run::<3>(&setup, &Silent).unwrap().report;
    let errors = report.errors.unwrap();
    for (name, e) in [
        ("l2_mesh", errors.l2_mesh.unwrap()),
        ("l2_cloud", errors.l2_cloud.unwrap()),
        ("h1_cloud", errors.h1_cloud.unwrap()),
    ] {
        assert!(e < 1e-10, "{name} = {e:.3e}");
    }
    assert!(report.stokes_error_linear.unwrap() < 1e-13);
}

/// Issue 18, acceptance (problem 4.10, Neumann on the top half, Halton clouds, the size range
/// of the prototype): L² rate ≥ 2.8 and H¹ rate ≥ 1.9 with the order-1 correction; without
/// it (`consistency = "none"`, the raw MLS gradient on the same degree-2 rule) the L² rate is
/// at least 0.5 lower.
#[test]
fn efg_vc_converges_at_third_order_on_halton_clouds_and_the_uncorrected_rule_does_not() {
    let sizes = [1000, 2000, 4000];
    let mut setup = consistent(SINE, 1000);
    *setup.problem.neumann_mut() = Some("y >= 0.5".into());
    let corrected = study(&setup, &sizes);
    let l2 = corrected.rates.l2_mesh.unwrap();
    let h1 = corrected.rates.h1_cloud.unwrap();
    assert!(l2 >= 2.8, "L² rate {l2:.2} ({:?})", corrected.rates);
    assert!(h1 >= 1.9, "H¹ rate {h1:.2} ({:?})", corrected.rates);

    setup.discretisation.consistency = Some(Consistency::None);
    let raw = study(&setup, &sizes);
    let raw_l2 = raw.rates.l2_mesh.unwrap();
    assert!(
        raw_l2 < l2 - 0.5,
        "uncorrected L² rate {raw_l2:.2} vs corrected {l2:.2}"
    );
}

/// Issue 18, acceptance in 3-D: L² rate ≥ 2.6 on the unit cube (`u = sin πx sin πy sin πz`,
/// Neumann on `z ≥ 1/2`, Halton, about 33 neighbours, Kuhn tetrahedra; the set-up of
/// `examples/study-efg-quadratic-3d.toml`) over 884 … 3 014 nodes. Measured 3.53 (L²) and 2.25
/// (H¹) at these sizes, 3.49 and 2.28 over 1 600 … 10 400 nodes (README, "Third order").
#[test]
fn efg_vc_converges_at_third_order_in_3d() {
    let mut setup = consistent("sin(PI*x) * sin(PI*y) * sin(PI*z)", 500);
    *setup.problem.neumann_mut() = Some("z >= 0.5".into());
    setup.domain = DomainSetup::new_box(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    setup.smoothing.factor = Some(3.2);
    setup.mesh = Some(MeshSetup {
        builder: MeshBuilder::Tetrahedra,
        ..MeshSetup::cells_per_node(1.0)
    });
    setup.solver.kind = Some(SolverKind::Direct);
    let report = convergence::<3>(&setup, Some(&[500, 1000, 2000]), None, &Silent).unwrap();
    let l2 = report.rates.l2_mesh.unwrap();
    let h1 = report.rates.h1_cloud.unwrap();
    assert!(l2 >= 2.6, "L² rate {l2:.2} ({:?})", report.rates);
    assert!(h1 >= 1.8, "H¹ rate {h1:.2} ({:?})", report.rates);
    let finest = report.runs.last().unwrap().errors.unwrap().l2_mesh.unwrap();
    assert!(finest < 5e-3, "finest L² {finest:.3e}");
}

/// A sliver cell (height 1e-7 of its length) has cell points that do not span the linear
/// functions: the order-1 correction is refused with the cell named, never solved silently;
/// the uncorrected gradients need no Gram matrix and are built.
#[test]
fn a_sliver_cell_is_a_clear_error() {
    let vertices = vec![
        Point::<2>::new(0.0, 0.0),
        Point::<2>::new(1.0, 0.0),
        Point::<2>::new(1.0, 1.0),
        Point::<2>::new(0.0, 1.0),
        Point::<2>::new(0.5, 1e-7),
    ];
    let cells = [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]];
    let mesh = Mesh::new(vertices, Topology::from_polygons(5, &cells).unwrap()).unwrap();
    let domain = Domain::<2>::unit_box();
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, 300)
        .and_then(|c| c.with_boundary_row(&domain, 60))
        .unwrap();
    let h = 5.5 * (1.0 / (std::f64::consts::PI * cloud.n_nodes() as f64)).sqrt();
    let sampling = ConsistentSampling::new(&mesh, &cloud.points, h, 2, Weight::default()).unwrap();
    match sampling.corrected(Consistency::Linear) {
        Err(Error::SingularCellCorrection {
            cell, condition, ..
        }) => {
            assert_eq!(cell, 0);
            assert!(condition > 1e10, "{condition:.3e}");
        }
        other => panic!("expected a singular cell correction, got {other:?}"),
    }
    assert!(sampling.corrected(Consistency::None).is_ok());
}

/// `consistency` belongs to `efg-vc`: refused elsewhere with the key.
#[test]
fn efg_vc_keys_are_refused_elsewhere() {
    let key = |setup: &Setup| match setup.validate() {
        Err(PdeError::InvalidSetup { key, .. }) => key,
        other => panic!("expected an invalid set-up, got {other:?}"),
    };
    let mut gauss = consistent(QUADRATIC, 400);
    gauss.discretisation.formulation = FormulationName::EfgGauss;
    gauss.discretisation.consistency = Some(Consistency::Linear);
    assert_eq!(key(&gauss), "discretisation.consistency");
}
