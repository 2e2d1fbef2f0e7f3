//! Linear elasticity on the library pipeline (thesis §4.1.3, Nitsche form 4.8–4.9): the patch
//! test, rigid-body motions, symmetry of the assembled matrix, convergence on a manufactured
//! vector solution, and the set-up errors that name their key.

use meshless::pde::elasticity::{self, ElasticityProblem};
use meshless::pde::setup::{ElasticitySetup, FormulationName, MeshSetup};
use meshless::pde::{
    run, AffineDisplacement, Discretisation, GalerkinFlux, Material, PdeError, Plane, Setup,
    Solution,
};
use meshless::progress::Silent;
use meshless::study::convergence;
use meshless::Point;
use nalgebra::SMatrix;

const CUBE: [f64; 6] = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0];

/// A 2-D set-up of `problem` on `n` Halton nodes, two cells per node.
fn square(problem: ElasticitySetup, n: usize) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(2.0), problem);
    setup.cloud.n = Some(n);
    setup
}

/// A 3-D set-up of `problem` on `n` Halton nodes, one hexahedron per node, direct solver.
fn cube(problem: ElasticitySetup, n: usize) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(1.0), problem);
    setup.domain.corners = CUBE.to_vec();
    setup.cloud.n = Some(n);
    setup.solver.kind = Some(meshless::solve::SolverKind::Direct);
    setup
}

/// The largest `|σ_i − σ|` over the nodes, relative to `|σ|` (or absolute for `σ = 0`).
fn stress_defect<const D: usize>(solution: &Solution<D>, expected: &SMatrix<f64, D, D>) -> f64 {
    let stress = solution.stress.as_ref().expect("an elasticity run has stress");
    let scale = expected.norm().max(1.0);
    stress
        .stress
        .iter()
        .map(|s| (s - expected).norm() / scale)
        .fold(0.0, f64::max)
}

/// The patch test: an affine displacement (constant stress, tractions `σ n` on the Neumann
/// part) is reproduced to round-off by EFG Gauss-MLS (exactly consistent, eq. 4.20) in 2-D
/// (plane stress and plane strain) and 3-D, with both Nitsche fluxes.
#[test]
fn an_affine_displacement_is_reproduced_in_two_and_three_dimensions() {
    let exact = ["0.1 + 0.3*x - 0.2*y", "-0.2 + 0.5*x + 0.4*y"];
    for (plane, flux) in [
        (Plane::Stress, GalerkinFlux::OwnerCell),
        (Plane::Strain, GalerkinFlux::NodalReconstruction),
    ] {
        let mut problem = ElasticitySetup::exact(200.0, 0.3, &exact).with_neumann("y >= 0.5");
        problem.plane = Some(plane);
        let mut setup = square(problem, 300);
        setup.discretisation.flux = flux;
        let solution = run::<2>(&setup, &Silent).unwrap();
        let errors = solution.report.errors.unwrap();
        assert!(
            errors.l2_cloud < 1e-10 && errors.h1_cloud < 1e-10 && errors.l2_mesh < 1e-10,
            "{plane:?}, {flux:?}: {errors:?}"
        );
        let material = Material::new(200.0, 0.3, 2, plane).unwrap();
        let gradient = SMatrix::<f64, 2, 2>::new(0.3, 0.5, -0.2, 0.4);
        assert!(stress_defect(&solution, &material.stress(&gradient)) < 1e-9);
    }

    let exact = [
        "0.3*x - 0.2*y + 0.1*z",
        "0.5*x + 0.4*y - 0.3*z",
        "1 - 0.1*x + 0.2*z",
    ];
    let problem = ElasticitySetup::exact(1.0, 0.25, &exact).with_neumann("z >= 0.5");
    let solution = run::<3>(&cube(problem, 300), &Silent).unwrap();
    let errors = solution.report.errors.unwrap();
    assert!(
        errors.l2_cloud < 1e-10 && errors.h1_cloud < 1e-10,
        "{errors:?}"
    );
    assert_eq!(solution.values.len(), 3 * solution.report.n_nodes);
}

/// An infinitesimal rigid-body motion `u = b + W x` (`W` skew) has zero strain: the computed
/// stress vanishes to round-off, with traction-free data on the Neumann part.
#[test]
fn a_rigid_body_motion_gives_zero_stress() {
    let problem =
        ElasticitySetup::exact(1.0, 0.3, &["0.5 - 0.2*y", "-1 + 0.2*x"]).with_neumann("x >= 0.5");
    let solution = run::<2>(&square(problem, 300), &Silent).unwrap();
    assert!(solution.report.errors.unwrap().l2_cloud < 1e-10);
    assert!(stress_defect(&solution, &SMatrix::zeros()) < 1e-10);
    let stress = solution.stress.unwrap();
    assert!(stress.von_mises.iter().all(|&s| s < 1e-10));

    let problem = ElasticitySetup::exact(
        1.0,
        0.3,
        &["0.1 + 0.2*y - 0.1*z", "-0.2*x + 0.3*z", "0.1*x - 0.3*y"],
    )
    .with_neumann("y >= 0.5");
    let solution = run::<3>(&cube(problem, 300), &Silent).unwrap();
    assert!(stress_defect(&solution, &SMatrix::zeros()) < 1e-10);
}
