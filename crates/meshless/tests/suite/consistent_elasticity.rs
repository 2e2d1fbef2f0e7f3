//! Third order for linear elasticity (issue 18, item 5): EFG Nitsche with quadratic MLS and
//! variationally consistent cell gradients of order 1 (`formulation = "efg-vc"`,
//! `pde::consistent_elasticity`), through the library pipeline: the quadratic and affine patch
//! tests, rigid-body motions, symmetry, the rates on a manufactured vector solution (and the
//! lower rate of the constant correction), and the refused cases.

use meshless::ops::consistent::Consistency;
use meshless::pde::elasticity::{self, ElasticityProblem};
use meshless::pde::setup::{DomainSetup, ElasticitySetup, FormulationName, MeshBuilder, MeshSetup};
use meshless::pde::{
    run, AffineDisplacement, Discretisation, Material, PdeError, Plane, RunReport, Setup, Solution,
};
use meshless::progress::Silent;
use meshless::solve::SolverKind;
use meshless::study::{convergence, StudyReport};
use meshless::Point;
use nalgebra::SMatrix;

/// A quadratic displacement with every monomial in both components: constant body force.
const QUADRATIC: [&str; 2] = [
    "0.1 + 0.3*x - 0.2*y + x^2 - 0.5*x*y + 0.3*y^2",
    "-0.2 + 0.5*x + 0.4*y - 0.4*x^2 + 0.7*x*y + y^2",
];
/// The manufactured displacement of `examples/elasticity-square.toml`.
const SMOOTH: [&str; 2] = ["sin(PI*x) * cos(PI*y)", "x*y + sin(2*PI*x) * sin(PI*y)"];

/// `efg-vc` with quadratic MLS on a Halton cloud of `n` nodes (plus the boundary row), about
/// 30 neighbours (`h = 5.5 sqrt(|Ω|/(π n))`), one structured triangle per node, the default
/// penalty (`γ = 200 (λ + 2μ)/h`), `δ = 1`, tractions on `neumann`.
fn consistent(exact: &[&str], neumann: &str, n: usize) -> Setup {
    let problem = ElasticitySetup::exact(1.0, 0.3, exact).with_neumann(neumann);
    let mut setup = Setup::new(MeshSetup::cells_per_node(1.0), problem);
    setup.cloud.n = Some(n);
    setup.smoothing.factor = Some(5.5);
    let disc = &mut setup.discretisation;
    disc.formulation = FormulationName::EfgVc;
    disc.order = 2;
    disc.stabilisation = 1.0;
    setup.solver.kind = Some(SolverKind::Direct);
    setup
}

/// The 3-D analogue on the unit cube: about 33 neighbours, six Kuhn tetrahedra per box.
fn consistent_3d(exact: &[&str], neumann: &str, n: usize) -> Setup {
    let mut setup = consistent(exact, neumann, n);
    setup.domain = DomainSetup::new_box(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    setup.smoothing.factor = Some(3.2);
    setup.mesh = Some(MeshSetup {
        builder: MeshBuilder::Tetrahedra,
        ..MeshSetup::cells_per_node(1.0)
    });
    setup
}

/// The three relative errors of a report.
fn errors(report: &RunReport) -> [(&'static str, f64); 3] {
    let e = report.errors.unwrap();
    [
        ("l2_mesh", e.l2_mesh.unwrap()),
        ("l2_cloud", e.l2_cloud.unwrap()),
        ("h1_cloud", e.h1_cloud.unwrap()),
    ]
}

/// The largest `|σ_i − σ(x_i)|` over the nodes, relative to the largest `|σ(x_i)|` (absolute
/// below 1).
fn stress_defect<const D: usize>(
    solution: &Solution<D>,
    expected: impl Fn(&Point<D>) -> SMatrix<f64, D, D>,
) -> f64 {
    let stress = &solution.stress.as_ref().expect("an elasticity run has stress").stress;
    let exact: Vec<_> = solution.points.iter().map(expected).collect();
    let scale = exact.iter().map(|s| s.norm()).fold(1.0, f64::max);
    stress
        .iter()
        .zip(&exact)
        .map(|(s, e)| (s - e).norm() / scale)
        .fold(0.0, f64::max)
}

/// Issue 18, item 5 (the acceptance of the scalar patch test, in vector form): a quadratic
/// displacement (constant body force, non-zero Dirichlet data on the bottom half, tractions
/// `σ n` on the top half) is reproduced to round-off (relative 1e-10) in all three norms and
/// in the nodal stress, with the order-1 Stokes error at round-off; the constant correction
/// and linear Gauss-MLS EFG do not pass it.
#[test]
fn a_quadratic_displacement_is_reproduced_and_the_constant_correction_fails() {
    let setup = consistent(&QUADRATIC, "y >= 0.5", 400);
    let solution = run::<2>(&setup, &Silent).unwrap();
    for (name, e) in errors(&solution.report) {
        assert!(e < 1e-10, "{name} = {e:.3e}");
    }
    assert!(solution.report.stokes_error_linear.unwrap() < 1e-13);
    let material = Material::new(1.0, 0.3, 2, Plane::Stress).unwrap();
    let gradient = |x: &Point<2>| {
        let (x, y) = (x[0], x[1]);
        // g_kl = ∂_k u_l.
        SMatrix::<f64, 2, 2>::new(
            0.3 + 2.0 * x - 0.5 * y,
            0.5 - 0.8 * x + 0.7 * y,
            -0.2 - 0.5 * x + 0.6 * y,
            0.4 + 0.7 * x + 2.0 * y,
        )
    };
    let defect = stress_defect(&solution, |x| material.stress(&gradient(x)));
    assert!(defect < 1e-9, "nodal stress {defect:.3e}");

    let mut constant = setup.clone();
    constant.discretisation.consistency = Some(Consistency::Constant);
    let l2 = errors(&run::<2>(&constant, &Silent).unwrap().report)[0].1;
    assert!(l2 > 1e-6, "the constant correction is not exact ({l2:.3e})");

    let mut gauss = setup.clone();
    gauss.discretisation.formulation = FormulationName::EfgGauss;
    gauss.discretisation.order = 1;
    gauss.discretisation.penalty = Some(10.0);
    gauss.smoothing.factor = None;
    let l2 = errors(&run::<2>(&gauss, &Silent).unwrap().report)[0].1;
    assert!(l2 > 1e-6, "linear Gauss-MLS EFG is not exact ({l2:.3e})");
}

/// The same in 3-D on tetrahedra (the 4-point rule and Dunavant's face rule are exact on the
/// identity's integrands): a quadratic displacement with tractions on `z ≥ 1/2`.
#[test]
fn a_quadratic_displacement_is_reproduced_in_3d() {
    let exact = [
        "0.1 + 0.3*x - 0.2*y + z + x^2 - 0.5*x*y + y*z",
        "0.5*x + 0.4*y - 0.3*z + y^2 - x*z",
        "1 - 0.1*x + 0.2*z + 0.3*x*y - z^2",
    ];
    let setup = consistent_3d(&exact, "z >= 0.5", 500);
    let report = run::<3>(&setup, &Silent).unwrap().report;
    for (name, e) in errors(&report) {
        assert!(e < 1e-10, "{name} = {e:.3e}");
    }
}

/// An affine displacement (constant stress) is reproduced in plane strain, and a rigid-body
/// motion `u = b + W x` (`W` skew, traction-free Neumann part) gives zero stress.
#[test]
fn affine_and_rigid_body_displacements() {
    let affine = ["0.1 + 0.3*x - 0.2*y", "-0.2 + 0.5*x + 0.4*y"];
    let mut setup = consistent(&affine, "x >= 0.5", 300);
    if let meshless::pde::ProblemSetup::Elasticity(p) = &mut setup.problem {
        p.plane = Some(Plane::Strain);
    }
    let solution = run::<2>(&setup, &Silent).unwrap();
    for (name, e) in errors(&solution.report) {
        assert!(e < 1e-10, "{name} = {e:.3e}");
    }
    let material = Material::new(1.0, 0.3, 2, Plane::Strain).unwrap();
    let sigma = material.stress(&SMatrix::<f64, 2, 2>::new(0.3, 0.5, -0.2, 0.4));
    assert!(stress_defect(&solution, |_| sigma) < 1e-9);

    let rigid = ["0.5 - 0.2*y", "-1 + 0.2*x"];
    let solution = run::<2>(&consistent(&rigid, "y >= 0.5", 300), &Silent).unwrap();
    assert!(solution.report.errors.unwrap().l2_cloud.unwrap() < 1e-10);
    let zero = stress_defect(&solution, |_| SMatrix::zeros());
    assert!(zero < 1e-10, "rigid-body stress {zero:.3e}");
}

/// The assembled matrix is symmetric (symmetric Nitsche, trial and test with `∇̃`), with and
/// without stabilisation, to `1e-12` relative to its largest entry.
#[test]
fn the_assembled_matrix_is_symmetric() {
    let mut setup = consistent(&SMOOTH, "x >= 0.5", 300);
    let disc = Discretisation::<2>::build(&setup, &Silent).unwrap();
    let exact = AffineDisplacement::<2> {
        matrix: SMatrix::<f64, 2, 2>::new(0.1, 0.2, 0.3, 0.4),
        offset: Point::<2>::new(1.0, 2.0),
    };
    let material = Material::new(3.0, 0.2, 2, Plane::Stress).unwrap();
    let problem = ElasticityProblem::manufactured(&exact, material, |x| x[0] >= 0.5);
    for delta in [0.0, 5.0] {
        setup.discretisation.stabilisation = delta;
        let system = elasticity::assemble(
            &disc.sampling,
            &disc.points,
            disc.h,
            &problem,
            &setup.discretisation.nitsche(),
        )
        .unwrap();
        assert_eq!(system.matrix.n_rows(), 2 * disc.points.len());
        assert!(system.matrix.is_symmetric(1e-12), "δ = {delta}");
    }
}

fn study(setup: &Setup, sizes: &[usize]) -> StudyReport {
    convergence::<2>(setup, Some(sizes), None, &Silent).unwrap()
}

/// Issue 18, item 5: convergence on the smooth manufactured displacement of
/// `examples/elasticity-square.toml` (plane stress, tractions on the top half) at third order
/// in L² and second in H¹, where EFG Gauss-MLS gives 2.0 and 1.4; with the constant
/// correction the L² rate is measurably lower. Measured over 500 … 2 000 (+ boundary row)
/// nodes: L² 3.30, H¹ 2.32; constant correction L² 2.70, H¹ 1.60
/// (`examples/study-efg-vc-elasticity.toml`, README "Third order").
#[test]
fn efg_vc_elasticity_converges_at_third_order_and_the_constant_correction_does_not() {
    let sizes = [500, 1000, 2000];
    let mut setup = consistent(&SMOOTH, "y >= 0.5", 500);
    let corrected = study(&setup, &sizes);
    let l2 = corrected.rates.l2_mesh.unwrap();
    let h1 = corrected.rates.h1_cloud.unwrap();
    assert!(l2 >= 2.9, "L² rate {l2:.2} ({:?})", corrected.rates);
    assert!(h1 >= 2.0, "H¹ rate {h1:.2} ({:?})", corrected.rates);

    setup.discretisation.consistency = Some(Consistency::Constant);
    let constant = study(&setup, &sizes);
    let constant_l2 = constant.rates.l2_mesh.unwrap();
    assert!(
        constant_l2 < l2 - 0.4,
        "constant-correction L² rate {constant_l2:.2} vs linear {l2:.2}"
    );
}

/// Refused, not solved: tractions on the whole boundary (the rigid-body motions are free),
/// and a sampling built without the consistent cell points.
#[test]
fn pure_traction_and_a_missing_consistent_sampling_are_refused() {
    let setup = consistent(&SMOOTH, "x > -1", 200);
    let err = run::<2>(&setup, &Silent).unwrap_err();
    assert!(matches!(err, PdeError::PureTraction { .. }), "{err}");

    let mut gauss = consistent(&SMOOTH, "y >= 0.5", 200);
    gauss.discretisation.formulation = FormulationName::EfgGauss;
    let disc = Discretisation::<2>::build(&gauss, &Silent).unwrap();
    let exact = AffineDisplacement::<2> {
        matrix: SMatrix::zeros(),
        offset: Point::<2>::zeros(),
    };
    let material = Material::new(1.0, 0.3, 2, Plane::Stress).unwrap();
    let problem = ElasticityProblem::manufactured(&exact, material, |x| x[1] >= 0.5);
    let params = consistent(&SMOOTH, "y >= 0.5", 200).discretisation.nitsche();
    match elasticity::assemble(&disc.sampling, &disc.points, disc.h, &problem, &params) {
        Err(PdeError::InvalidSetup { key, .. }) => assert_eq!(key, "discretisation.formulation"),
        other => panic!("expected an invalid set-up, got {:?}", other.map(|_| ())),
    }
}
