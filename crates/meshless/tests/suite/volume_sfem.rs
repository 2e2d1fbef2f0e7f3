//! Volume-based mesh-integrated SFEM (thesis §3.7.2, eqs 3.85–3.90; digest ch4 §(e)): the
//! node-position derivatives of the linear MLS shape functions, the operators `V`, `A`, `Γ`,
//! `A*` and their identities, the Nitsche assembly with the swapped set and the Fig. 4.2 rate.

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::mesh::structured::{self, Jitter};
use meshless::mesh::Mesh;
use meshless::neighbors::CellList;
use meshless::ops::diagnostics;
use meshless::ops::mls::shape_functions;
use meshless::ops::mls_position::position_derivatives;
use meshless::ops::sfem::MeshSampling;
use meshless::ops::volume_sfem::VolumeSfem;
use meshless::pde::nitsche_vsfem::{assemble_with, VsfemGradient};
use meshless::pde::setup::{ElasticitySetup, FormulationName, MeshSetup, PoissonSetup};
use meshless::pde::{
    error_norms, solve_sampled, Affine, ErrorNorms, ExactSolution, Formulation, NitscheParams,
    PoissonProblem,
};
use meshless::pde::{PdeError, Setup};
use meshless::progress::Silent;
use meshless::solve::{solve, SolverParams};
use meshless::sparse::CsrMatrix;
use meshless::study::convergence;
use meshless::Point;

/// A Halton cloud of `n` nodes plus a boundary row in the unit square, with the thesis's
/// `h = 4 √(|Ω|/(π n))`.
fn cloud(n: usize) -> (Vec<Point<2>>, f64) {
    let domain = Domain::<2>::unit_box();
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)
        .and_then(|c| c.with_boundary_row(&domain, 4 * (n as f64).sqrt() as usize))
        .expect("cloud");
    let h = 4.0 * (1.0 / (std::f64::consts::PI * cloud.n_nodes() as f64)).sqrt();
    (cloud.points, h)
}

fn values_at(points: &[Point<2>], x: &Point<2>, h: f64, nodes: &[usize]) -> Vec<f64> {
    let cells = CellList::new(points, h).expect("cells");
    let s = shape_functions(&cells, points, x, h, 1, Weight::default()).expect("MLS");
    nodes
        .iter()
        .map(|j| s.nodes.iter().position(|k| k == j).map_or(0.0, |k| s.values[k]))
        .collect()
}

#[test]
fn mls_position_derivatives_match_finite_differences_and_identities() {
    let (points, h) = cloud(120);
    let cells = CellList::new(&points, h).expect("cells");
    for x in [Point::<2>::new(0.43, 0.57), Point::<2>::new(0.02, 0.9)] {
        let d = position_derivatives(&cells, &points, &x, h, Weight::default()).expect("MLS");
        let n = d.nodes.len();
        assert!(n > 6, "{n} nodes in the support");
        // The values agree with the QR-based shape functions.
        let reference = values_at(&points, &x, h, &d.nodes);
        for (a, b) in d.values.iter().zip(&reference) {
            assert!((a - b).abs() < 1e-13, "φ: {a} vs {b}");
        }
        let scale = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| d.derivative(i, j).amax())
            .fold(0.0, f64::max);
        // Central differences in every node position (a node leaving the support is fine:
        // the weight is C², its value and slope vanish at the support radius).
        let eps = 1e-6;
        let mut worst = 0.0f64;
        for j in 0..n {
            for a in 0..2 {
                let mut moved = points.clone();
                moved[d.nodes[j]][a] += eps;
                let plus = values_at(&moved, &x, h, &d.nodes);
                moved[d.nodes[j]][a] -= 2.0 * eps;
                let minus = values_at(&moved, &x, h, &d.nodes);
                for i in 0..n {
                    let fd = (plus[i] - minus[i]) / (2.0 * eps);
                    worst = worst.max((fd - d.derivative(i, j)[a]).abs());
                }
            }
        }
        assert!(
            worst < 1e-7 * scale,
            "FD defect {worst:.3e} (scale {scale:.3e})"
        );
        // Σ_i ∂φ_i/∂x_j = 0 and Σ_i (∂φ_i/∂x_{j,a}) x_i + φ_j e_a = 0.
        for j in 0..n {
            let mut sum = Point::<2>::zeros();
            let mut moment = nalgebra::Matrix2::<f64>::zeros();
            for i in 0..n {
                let dij = d.derivative(i, j);
                sum += dij;
                moment += points[d.nodes[i]] * dij.transpose();
            }
            moment += nalgebra::Matrix2::identity() * d.values[j];
            assert!(sum.amax() < 1e-11 * scale, "Σ_i ∂φ_i/∂x_j = {sum:?}");
            assert!(moment.amax() < 1e-11 * scale, "moment defect {moment:?}");
        }
        // Σ_j ∂φ_i/∂x_j = −∇_x φ_i, against the FMLS gradient of the shape functions.
        let s = shape_functions(&cells, &points, &x, h, 1, Weight::default()).expect("MLS");
        for i in 0..n {
            let total: Point<2> = (0..n).map(|j| d.derivative(i, j)).sum();
            let defect = (total + s.gradients[i]).amax();
            assert!(
                defect < 1e-11 * scale,
                "translation defect {defect:.3e} at {i}"
            );
        }
    }
}

#[test]
fn mls_position_derivatives_refuse_a_singular_weight_and_a_poor_support() {
    let (points, h) = cloud(120);
    let cells = CellList::new(&points, h).expect("cells");
    let x = Point::<2>::new(0.5, 0.5);
    let err = position_derivatives(&cells, &points, &x, h, Weight::Singular).unwrap_err();
    assert!(err.to_string().contains("regular weight"), "{err}");
    // Two nodes cannot support a linear fit in 2-D.
    let few = vec![Point::<2>::new(0.5, 0.5), Point::<2>::new(0.6, 0.5)];
    let cells = CellList::new(&few, 0.3).expect("cells");
    let err = position_derivatives(&cells, &few, &x, 0.3, Weight::default()).unwrap_err();
    assert!(
        matches!(
            err,
            meshless::Error::SingularMomentMatrix { neighbours: 2, .. }
        ),
        "{err}"
    );
    // Collinear nodes: singular moment matrix.
    let line: Vec<Point<2>> = (0..5).map(|k| Point::<2>::new(0.4 + 0.05 * k as f64, 0.5)).collect();
    let cells = CellList::new(&line, 0.3).expect("cells");
    let err = position_derivatives(&cells, &line, &x, 0.3, Weight::default()).unwrap_err();
    assert!(
        matches!(err, meshless::Error::SingularMomentMatrix { .. }),
        "{err}"
    );
    let err = position_derivatives(&cells, &line, &x, -1.0, Weight::default()).unwrap_err();
    assert!(
        matches!(err, meshless::Error::InvalidLength { name, .. } if name.contains('h')),
        "{err}"
    );
}

/// The cloud of [`cloud`] on an `m × m × 2` triangle mesh (jittered, so that no symmetry hides
/// a wrong term), with the classical sampling and the volume-based operators.
fn setup(n: usize, m: usize) -> (Vec<Point<2>>, f64, Mesh<2>, VolumeSfem<2>) {
    let (points, h) = cloud(n);
    let mesh = jittered_mesh(m);
    let sampling = MeshSampling::new(&mesh, &points, h, 1, Weight::default()).expect("MLS");
    let vs = VolumeSfem::new(&mesh, &sampling, &points, h, 1, Weight::default()).expect("vsfem");
    (points, h, mesh, vs)
}

fn jittered_mesh(m: usize) -> Mesh<2> {
    let jitter = Jitter {
        amplitude: 0.25,
        seed: 7,
    };
    structured::triangles(
        Point::<2>::zeros(),
        Point::<2>::new(1.0, 1.0),
        [m, m],
        Some(jitter),
    )
    .expect("mesh")
}

/// `max_ij |M_ij|` over the components.
fn max_entry<const D: usize>(m: &[CsrMatrix; D]) -> f64 {
    m.iter()
        .flat_map(|c| c.values().iter().map(|v| v.abs()))
        .fold(0.0, f64::max)
}

/// The volumes of the cloud moved by `δx_j = ε e_a` with the mesh vertices advected by
/// `δx_v = φ_j(x_v) ε e_a` (boundary vertices too, or held fixed).
fn moved_volumes(
    points: &[Point<2>],
    h: f64,
    mesh: &Mesh<2>,
    vs: &VolumeSfem<2>,
    (j, a, eps): (usize, usize, f64),
    move_boundary: bool,
) -> Vec<f64> {
    let mut moved = points.to_vec();
    moved[j][a] += eps;
    let vertices: Vec<Point<2>> = mesh
        .vertices()
        .iter()
        .enumerate()
        .map(|(v, x)| {
            let mut x = *x;
            if move_boundary || !vs.boundary_vertices[v] {
                x[a] += eps * vs.vertex_values.get(v, j);
            }
            x
        })
        .collect();
    let mesh = Mesh::new(vertices, mesh.topology().clone()).expect("moved mesh");
    MeshSampling::new(&mesh, &moved, h, 1, Weight::default())
        .expect("MLS")
        .volumes()
}

#[test]
fn volume_sfem_identities_hold_to_round_off() {
    let (points, h, _, vs) = setup(300, 14);
    let n = points.len();
    let primal = vs.primal();
    let dual = vs.dual();
    let scale = max_entry(&primal).max(max_entry(&dual));
    let total: f64 = vs.volumes.iter().sum();
    assert!((total - 1.0).abs() < 1e-12, "Σ V_i = {total}");
    // Σ_j A_ij = 0 (translation invariance).
    for (a, m) in primal.iter().enumerate() {
        let rows = m.mul_vec(&vec![1.0; n]);
        let worst = rows.iter().map(|r| r.abs()).fold(0.0, f64::max);
        assert!(
            worst < 1e-12 * scale,
            "Σ_j A_ij, component {a}: {worst:.3e}"
        );
    }
    // Σ_i A_ij = Σ_i Γ_ij (compatibility, Prop. 2.10's form).
    let defect = diagnostics::column_sum_defect(&vs.operators());
    assert!(defect < 1e-12 * scale, "compatibility defect {defect:.3e}");
    // The swapped set (V, A*, Γᵀ) is compatible too, and A* = −Aᵀ + Γᵀ by construction.
    let defect = diagnostics::column_sum_defect(&vs.swapped_operators());
    assert!(
        defect < 1e-12 * scale,
        "swapped compatibility defect {defect:.3e}"
    );
    // A* is first-order consistent: Σ_j A*_ij = 0 and Σ_j A*_ij x_jᵀ = V_i I.
    let swapped = vs.swapped_operators();
    let c = diagnostics::consistency(&swapped.gradient, &points, &vs.volumes, h);
    assert!(c.order0 < 1e-11 && c.order1 < 1e-11, "A*: {c:?}");
    // The primal is of order 0 only (Prop. 3.9): linear MLS is not affine-covariant.
    let c = diagnostics::consistency(&vs.operators().gradient, &points, &vs.volumes, h);
    assert!(c.order0 < 1e-11, "A: {c:?}");
    assert!(
        c.order1 > 1e-4,
        "A is not expected to be first-order consistent: {c:?}"
    );
}

#[test]
fn volume_sfem_gradients_are_the_volume_derivatives() {
    let (points, h, mesh, vs) = setup(60, 7);
    let primal = vs.primal();
    let dual = vs.dual();
    let scale = max_entry(&primal);
    let eps = 1e-6;
    // A handful of nodes, interior and on the boundary row.
    let n = points.len();
    let mut worst = [0.0f64; 2];
    for j in [0, 7, 23, n / 2, n - 3, n - 1] {
        for a in 0..2 {
            for (k, move_boundary) in [true, false].into_iter().enumerate() {
                let plus = moved_volumes(&points, h, &mesh, &vs, (j, a, eps), move_boundary);
                let minus = moved_volumes(&points, h, &mesh, &vs, (j, a, -eps), move_boundary);
                for i in 0..n {
                    let fd = (plus[i] - minus[i]) / (2.0 * eps);
                    // A_ij = ∂V_i/∂x_j (all vertices advected); A*_ji = −∂V_i/∂x_j (boundary fixed).
                    let analytic = if move_boundary {
                        primal[a].get(i, j)
                    } else {
                        -dual[a].get(j, i)
                    };
                    worst[k] = worst[k].max((fd - analytic).abs());
                }
            }
        }
    }
    assert!(
        worst[0] < 1e-7 * scale,
        "A vs FD: {:.3e} (scale {scale:.3e})",
        worst[0]
    );
    assert!(
        worst[1] < 1e-7 * scale,
        "A* vs FD: {:.3e} (scale {scale:.3e})",
        worst[1]
    );
}

#[test]
fn volume_sfem_refuses_quadratic_mls_and_the_singular_weight() {
    let (points, h) = cloud(100);
    let mesh = jittered_mesh(6);
    let sampling = MeshSampling::new(&mesh, &points, h, 1, Weight::default()).expect("MLS");
    for (order, weight) in [(2, Weight::default()), (1, Weight::Singular)] {
        let err = VolumeSfem::new(&mesh, &sampling, &points, h, order, weight).unwrap_err();
        assert!(err.to_string().contains("order = 1"), "{err}");
    }
}

fn top_half(x: &Point<2>) -> bool {
    x[1] >= 0.5
}

/// The sampling of [`setup`] with the volume-based operators attached.
fn sampled(n: usize, mesh: &Mesh<2>) -> (Vec<Point<2>>, f64, MeshSampling<2>) {
    let (points, h) = cloud(n);
    let sampling = MeshSampling::new(mesh, &points, h, 1, Weight::default())
        .and_then(|s| s.with_volume_sfem(mesh, &points, h, 1, Weight::default()))
        .expect("MLS");
    (points, h, sampling)
}

/// Assembles with `gradient`, solves directly and measures the errors against `exact`.
fn solve_with(
    points: &[Point<2>],
    h: f64,
    sampling: &MeshSampling<2>,
    exact: &dyn ExactSolution<2>,
    delta: f64,
    gradient: VsfemGradient,
) -> ErrorNorms {
    let problem = PoissonProblem::manufactured(exact, 1.0, top_half);
    let params = NitscheParams::new(Formulation::NodalVsfem).with_stabilisation(delta);
    let system = assemble_with(sampling, points, h, &problem, &params, gradient).expect("assembly");
    assert!(
        system.matrix.is_symmetric(1e-12),
        "the Nitsche matrix is symmetric"
    );
    let (u, _) = solve(&system.matrix, &system.rhs, &SolverParams::default()).expect("solve");
    error_norms(
        sampling,
        &system.volumes,
        &system.nodal_gradient,
        points,
        &u,
        exact,
    )
}

#[test]
fn patch_test_holds_with_the_dual_gradient_and_fails_with_the_primal() {
    let mesh = jittered_mesh(24);
    let (points, h, sampling) = sampled(300, &mesh);
    let exact = Affine {
        slope: Point::<2>::new(0.7, -1.3),
        offset: 0.4,
    };
    for delta in [0.0, 2.0] {
        let e = solve_with(&points, h, &sampling, &exact, delta, VsfemGradient::Dual);
        assert!(
            e.l2_cloud.unwrap() < 1e-10 && e.l2_mesh.unwrap() < 1e-10 && e.h1_cloud.unwrap() < 1e-9,
            "A*, δ = {delta}: {e:?}"
        );
        let e = solve_with(&points, h, &sampling, &exact, delta, VsfemGradient::Primal);
        // Printed for the module doc and README (`-- --nocapture`).
        eprintln!("patch test with the primal A, δ = {delta}: {e:?}");
        assert!(e.l2_cloud.unwrap() > 1e-2, "A, δ = {delta}: {e:?}");
    }
    // The library's pipeline (`Formulation::NodalVsfem`) is the dual one.
    let problem = PoissonProblem::manufactured(&exact, 1.0, top_half);
    let params = NitscheParams::new(Formulation::NodalVsfem);
    let solved = solve_sampled(
        &problem,
        &sampling,
        &points,
        h,
        &params,
        &SolverParams::default(),
        &Silent,
    )
    .expect("solve");
    let e = solved.errors(&sampling, &points, &exact);
    assert!(e.l2_cloud.unwrap() < 1e-10, "{e:?}");
}

#[test]
fn nodal_vsfem_needs_its_operators() {
    let mesh = jittered_mesh(8);
    let (points, h) = cloud(100);
    let sampling = MeshSampling::new(&mesh, &points, h, 1, Weight::default()).expect("MLS");
    let exact = Affine {
        slope: Point::<2>::new(1.0, 0.0),
        offset: 0.0,
    };
    let problem = PoissonProblem::manufactured(&exact, 1.0, top_half);
    let params = NitscheParams::new(Formulation::NodalVsfem);
    let err = meshless::pde::assemble(&sampling, &points, h, &problem, &params).unwrap_err();
    assert!(
        err.to_string().contains("discretisation.formulation"),
        "{err}"
    );
}

/// The Fig. 4.2 right-column set-up (problem 4.10, Neumann on `y ≥ ½`, Halton, `δ = 0`) on a
/// fixed structured mesh of cell size `size`: `examples/study-vsfem.toml` at a reduced size.
fn fig_4_2(size: f64) -> Setup {
    let mut setup = Setup::new(
        MeshSetup {
            size: Some(size),
            cells_per_node: None,
            ..MeshSetup::cells_per_node(1.0)
        },
        PoissonSetup::exact("sin(4*PI*x) * sin(8*PI*y)").with_neumann("y >= 0.5"),
    );
    setup.discretisation.formulation = FormulationName::NodalVsfem;
    setup.discretisation.stabilisation = 0.0;
    setup
}

/// Fig. 4.2, right column, δ = 0, well integrated: thesis h^1.9; accepted ≥ 1.7 (issue 14).
#[test]
fn fig_4_2_right_column_converges_at_second_order() {
    let report = convergence::<2>(
        &fig_4_2(0.01),
        Some(&[900, 1600, 2500, 4900]),
        None,
        &Silent,
    )
    .expect("study");
    let l2_cloud = report.rates.l2_cloud.unwrap();
    let l2_mesh = report.rates.l2_mesh.unwrap();
    assert!(
        l2_cloud >= 1.7 && l2_mesh >= 1.7,
        "rates {:?}",
        report.rates
    );
    for run in &report.runs {
        assert_eq!(run.solver.kind, "cholesky");
    }
}

/// Under-integration (a cloud too fine for its mesh): the same problem on 800 cells with
/// 2 700 nodes is refused with a clear error (a non-positive SFEM volume, naming the node),
/// not solved into a wrong answer; with 1 760 nodes the same mesh still gives a sound answer.
#[test]
fn under_integration_is_an_error_not_a_wrong_answer() {
    let mut setup = fig_4_2(0.05);
    setup.cloud.n = Some(1600);
    let report = meshless::pde::run::<2>(&setup, &Silent)
        .expect("well integrated")
        .report;
    let l2 = report.errors.unwrap().l2_cloud.unwrap();
    assert!(l2 < 0.6, "l2_cloud {l2}");
    setup.cloud.n = Some(2500);
    match meshless::pde::run::<2>(&setup, &Silent) {
        Err(e @ PdeError::NonPositiveVolume { .. }) => {
            assert!(e.to_string().contains("refine the integration mesh"), "{e}")
        }
        Err(other) => panic!("expected a non-positive volume, got {other}"),
        Ok(s) => panic!("an under-integrated run returned {:?}", s.report.errors),
    }
}

#[test]
fn nodal_vsfem_refuses_elasticity_quadratic_mls_and_the_singular_weight() {
    let key = |setup: &Setup| match setup.validate() {
        Err(PdeError::InvalidSetup { key, .. }) => key,
        other => panic!("expected an invalid set-up, got {other:?}"),
    };
    let mut quadratic = fig_4_2(0.05);
    quadratic.discretisation.order = 2;
    assert_eq!(key(&quadratic), "discretisation.order");
    let mut singular = fig_4_2(0.05);
    singular.discretisation.weight = meshless::pde::setup::WeightName::Singular;
    assert_eq!(key(&singular), "discretisation.weight");
    let mut elasticity = fig_4_2(0.05);
    elasticity.problem = ElasticitySetup::exact(1.0, 0.3, &["x", "y"]).into();
    assert_eq!(key(&elasticity), "discretisation.formulation");
    fig_4_2(0.05).validate().expect("the Fig. 4.2 set-up is valid");
}

/// The (3.92) Neumann term needs a flux field: a datum linear in the normal (`g = F·n`, here a
/// constant flux dotted with `n`) is solved, one that is not (the constant `g = 1`, whose
/// `F_a = g(x, e_a)` would be `(1, 1)`) is refused naming `problem.neumann_data`, not turned
/// into the wrong flux.
#[test]
fn nodal_vsfem_refuses_a_neumann_datum_that_is_not_a_flux() {
    let problem = |neumann_data: &str| {
        let mut setup = fig_4_2(0.05);
        setup.cloud.n = Some(600);
        setup.problem = PoissonSetup {
            exact: None,
            source: Some("0".into()),
            dirichlet_data: Some("x - 2*y".into()),
            neumann_data: Some(neumann_data.into()),
            ..PoissonSetup::exact("0").with_neumann("y >= 0.5")
        }
        .into();
        meshless::pde::run::<2>(&setup, &Silent)
    };
    // u = x − 2y: the flux ∇u = (1, −2), so g = nx − 2 ny; the linear datum solves exactly.
    let solved = problem("nx - 2*ny").expect("a flux datum");
    let exact: Vec<f64> = solved.points.iter().map(|x| x[0] - 2.0 * x[1]).collect();
    let worst = solved
        .values
        .iter()
        .zip(&exact)
        .fold(0.0f64, |m, (u, e)| m.max((u - e).abs()));
    assert!(worst < 1e-9, "{worst:e}");
    match problem("1") {
        Err(PdeError::InvalidSetup { key, message }) => {
            assert_eq!(key, "problem.neumann_data", "{message}")
        }
        other => panic!(
            "expected problem.neumann_data, got {:?}",
            other.map(|s| s.report)
        ),
    }
}
