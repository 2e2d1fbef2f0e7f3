//! Poisson with Nitsche boundary conditions in 3-D (thesis §4.2, whose figures are 2-D): the
//! compatibility of mesh-integrated SFEM (Prop. 2.10), the patch test (Prop. 4.1) and
//! second-order convergence of EFG Gauss-MLS on Halton clouds of the unit cube, with
//! hexahedral and Kuhn-tetrahedral integration meshes.
//!
//! Smoothing length in 3-D: `h = 2.2 (|Ω|/N)^{1/3}` with `N` all nodes, i.e. about
//! `4π/3 · 2.2³ ≈ 45` nodes in an interior support. It plays the role of the 2-D rule
//! `h = 4 sqrt(|Ω|/(π N))` (16 nodes): a linear MLS basis in 3-D has 4 functions instead of 3,
//! and a corner of the cube holds 1/8 of a support instead of 1/4, so a corner centroid still
//! sees enough nodes (with the boundary row) for a well-conditioned fit and every SFEM volume
//! stays positive. Measured on these clouds: factor 2.0 (34 neighbours) gives a boundary-row
//! node a negative SFEM volume at 8000 nodes and 1.8 fails at 1000; 2.2 passes at every size
//! tried, 300 to 5·10⁴ interior nodes; 2.6 is 2.3× slower to sample and 20 % less accurate.

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::mesh::structured::{self, Jitter};
use meshless::mesh::Mesh;
use meshless::ops::diagnostics;
use meshless::ops::sfem::{CellGradientKind, CentroidDerivatives, MeshSampling};
use meshless::pde::{
    assemble, error_norms, Affine, Formulation, NitscheParams, PoissonProblem, SineProduct,
};
use meshless::solve::{solve, SolverKind, SolverParams};
use meshless::study::log_log_slope;
use meshless::Point;

use crate::poisson_common;
use poisson_common::{solve_case, top_half};

/// The 3-D support-radius factor (module doc).
const H_FACTOR: f64 = 2.2;

#[derive(Debug, Clone, Copy, PartialEq)]
enum MeshKind {
    Hexahedra,
    /// Hexahedra with interior vertices jittered by a fifth of the spacing: non-planar faces.
    JitteredHexahedra,
    /// Six Kuhn tetrahedra per box.
    Tetrahedra,
}

fn unit_cube_mesh(kind: MeshKind, m: usize) -> Mesh<3> {
    let (lower, upper) = (Point::<3>::zeros(), Point::<3>::repeat(1.0));
    match kind {
        MeshKind::Hexahedra => structured::hexahedra(lower, upper, [m, m, m], None),
        MeshKind::JitteredHexahedra => structured::hexahedra(
            lower,
            upper,
            [m, m, m],
            Some(Jitter {
                amplitude: 0.2,
                seed: 5,
            }),
        ),
        MeshKind::Tetrahedra => structured::tetrahedra(lower, upper, [m, m, m], None),
    }
    .expect("mesh")
}

/// A Halton cloud of `n` nodes in the unit cube plus a boundary row of `6 n^{2/3}` nodes (the
/// interior spacing on the six faces), with the module's `h`.
fn cloud(n: usize) -> (Vec<Point<3>>, f64) {
    let domain = Domain::<3>::unit_box();
    let n_boundary = (6.0 * (n as f64).powf(2.0 / 3.0)) as usize;
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)
        .and_then(|c| c.with_boundary_row(&domain, n_boundary))
        .expect("cloud");
    let h = H_FACTOR * (1.0 / cloud.n_nodes() as f64).cbrt();
    (cloud.points, h)
}

/// [`cloud`] with its MLS shape functions sampled on an `m³` mesh of `kind`.
fn setup(n: usize, kind: MeshKind, m: usize) -> (Vec<Point<3>>, f64, MeshSampling<3>) {
    let (points, h) = cloud(n);
    let sampling =
        MeshSampling::new(&unit_cube_mesh(kind, m), &points, h, 1, Weight::default()).expect("MLS");
    (points, h, sampling)
}

#[test]
fn mesh_integrated_sfem_is_compatible_and_linearly_consistent_in_3d() {
    for kind in [
        MeshKind::Hexahedra,
        MeshKind::JitteredHexahedra,
        MeshKind::Tetrahedra,
    ] {
        let m = if kind == MeshKind::Tetrahedra { 6 } else { 8 };
        let (points, h, sampling) = setup(500, kind, m);
        let operators = sampling.operators();
        let volume: f64 = operators.volumes.iter().sum();
        assert!((volume - 1.0).abs() < 1e-12, "{kind:?}: Σ V_i = {volume}");
        assert!(
            operators.volumes.iter().all(|&v| v > 0.0),
            "{kind:?}: positive volumes"
        );
        // Prop. 2.10: Σ_i A_ij = Σ_i Γ_ij to round-off (absolute; entries are O(h²) in 3-D).
        let defect = diagnostics::column_sum_defect(&operators);
        assert!(
            defect < 1e-14,
            "{kind:?}: compatibility defect {defect:.3e}"
        );
        let consistency =
            diagnostics::consistency(&operators.gradient, &points, &operators.volumes, h);
        assert!(consistency.order0 < 1e-11, "{kind:?}: {consistency:?}");
        assert!(consistency.order1 < 1e-11, "{kind:?}: {consistency:?}");
        let stokes = sampling.mixed_stokes_defect(CellGradientKind::GaussMls).unwrap();
        assert!(stokes < 1e-13, "{kind:?}: mixed Stokes defect {stokes:.3e}");
        // Cell by cell, Σ_j A_cj u_j = V(c) ∇u for affine u (relative to V(c)|∇u|); on
        // jittered hexahedra this needs the first-moment term of the non-planar faces.
        let slope = Point::<3>::new(0.3, -1.1, 0.8);
        let u: Vec<f64> = points.iter().map(|x| slope.dot(x) + 0.5).collect();
        let gradient: Vec<Vec<f64>> =
            sampling.gauss_gradient.iter().map(|a| a.mul_vec(&u)).collect();
        let worst = (0..sampling.n_cells())
            .map(|c| {
                let v = sampling.cell_volumes[c];
                let g = Point::<3>::new(gradient[0][c], gradient[1][c], gradient[2][c]);
                (g - slope * v).norm() / (v * slope.norm())
            })
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-11,
            "{kind:?}: Gauss-MLS cell gradient defect {worst:.3e}"
        );
    }
}

/// A sampling that skips the derivatives at the centroids (and at the nodes, and on planar
/// faces) holds the same values and Gauss-MLS gradients as the full one, bit for bit, on
/// planar and non-planar faces, as does a part made of every cell and node; the one-point
/// gradients it cannot give are an error.
#[test]
fn a_sampling_without_centroid_derivatives_keeps_the_rest_and_refuses_one_point_gradients() {
    let (points, h) = cloud(300);
    for kind in [
        MeshKind::Hexahedra,
        MeshKind::JitteredHexahedra,
        MeshKind::Tetrahedra,
    ] {
        let mesh = unit_cube_mesh(kind, 5);
        let full = MeshSampling::new(&mesh, &points, h, 1, Weight::default()).expect("MLS");
        let lean = MeshSampling::build(
            &mesh,
            &points,
            h,
            1,
            Weight::default(),
            CentroidDerivatives::Skipped,
        )
        .expect("MLS");
        assert_eq!(lean.cell_values, full.cell_values, "{kind:?}");
        assert_eq!(lean.node_values, full.node_values, "{kind:?}");
        assert_eq!(lean.boundary_values, full.boundary_values, "{kind:?}");
        assert_eq!(lean.gauss_gradient, full.gauss_gradient, "{kind:?}");
        assert_eq!(lean.n_curved_faces, full.n_curved_faces, "{kind:?}");
        assert_eq!(
            lean.n_curved_faces > 0,
            kind == MeshKind::JitteredHexahedra,
            "{kind:?}: only jittered hexahedra have non-planar faces"
        );
        assert!(lean.cell_gradients.is_none() && lean.cell_diffuse_gradients.is_none());
        // A part made of every cell and node is the whole sampling.
        let whole = MeshSampling::build_part(
            &mesh,
            &points,
            (h, 1, Weight::default()),
            CentroidDerivatives::Skipped,
            &(0..mesh.n_cells()).collect::<Vec<_>>(),
            &(0..points.len()).collect::<Vec<_>>(),
        )
        .expect("MLS");
        assert_eq!(whole.gauss_gradient, lean.gauss_gradient, "{kind:?}");
        assert_eq!(whole.boundary_values, lean.boundary_values, "{kind:?}");
        assert_eq!(whole.node_values, lean.node_values, "{kind:?}");
        assert_eq!(whole.boundary_faces, lean.boundary_faces, "{kind:?}");
        assert_eq!(whole.n_faces, lean.n_faces, "{kind:?}");
        for one_point in [
            CellGradientKind::OnePointFmls,
            CellGradientKind::OnePointDmls,
        ] {
            assert!(full.cell_gradient(one_point).is_ok());
            match lean.cell_gradient(one_point) {
                Err(meshless::Error::Unsupported(message)) => {
                    assert!(message.contains("derivatives"), "{message}")
                }
                other => panic!("{kind:?}: {one_point:?} must be refused, got {other:?}"),
            }
        }
    }
}

#[test]
fn patch_test_prop_4_1_reproduces_affine_fields_in_3d() {
    let exact = Affine {
        slope: Point::<3>::new(0.7, -1.3, 0.4),
        offset: 0.4,
    };
    // The unknowns enter K only through the face-centroid values ⟨u⟩(x_F) (and, with δ > 0, the
    // nodal reconstruction), so without stabilisation K is singular when the mesh has fewer
    // faces than the cloud has nodes: 4³ Kuhn boxes have 864 faces for 884 nodes, and the
    // unstabilised solve returned exact + a null mode (L² error ≈ 6) until `assemble` learnt to
    // refuse it (`too_coarse_unstabilised_meshes_are_refused_in_3d`). 8³ hexahedra have 1728
    // faces, 6³ Kuhn boxes 2808.
    for (kind, m) in [
        (MeshKind::Hexahedra, 8),
        (MeshKind::JitteredHexahedra, 8),
        (MeshKind::Tetrahedra, 6),
    ] {
        let (points, h, sampling) = setup(500, kind, m);
        for formulation in [
            Formulation::NodalSfem,
            Formulation::Galerkin(CellGradientKind::GaussMls),
        ] {
            for delta in [0.0, 2.0] {
                let params = NitscheParams::new(formulation).with_stabilisation(delta);
                let errors = solve_case(&points, h, &sampling, &exact, &params);
                assert!(
                    errors.l2_cloud.unwrap() < 1e-10
                        && errors.l2_mesh.unwrap() < 1e-10
                        && errors.h1_cloud.unwrap() < 1e-10,
                    "{kind:?}, {formulation:?}, δ = {delta}: {errors:?}"
                );
            }
        }
        // One-point FMLS violates the mixed Stokes condition (4.25) on a fixed mesh.
        let fmls = NitscheParams::new(Formulation::Galerkin(CellGradientKind::OnePointFmls));
        let errors = solve_case(&points, h, &sampling, &exact, &fmls);
        assert!(
            errors.l2_cloud.unwrap() > 1e-8,
            "{kind:?}, FMLS: {errors:?}"
        );
    }
}

/// EFG Gauss-MLS (δ = 10) on `u = sin(πx) sin(πy) sin(πz)`, Halton clouds of 1000 to 8000
/// interior nodes (1600 to 10 400 with the boundary row), about one hexahedron per node or one
/// Kuhn box per six nodes. Measured (2026-12-14, least-squares slopes in h):
/// - hexahedra: L² cloud 4.05e-2, 2.70e-2, 1.67e-2, 1.11e-2 (rate 2.11), L² mesh 1.40e-2 …
///   3.50e-3 (rate 2.32);
/// - tetrahedra: L² cloud 3.86e-2, 2.22e-2, 1.41e-2, 9.59e-3 (rate 2.23), L² mesh 1.37e-2 …
///   3.53e-3 (rate 2.27);
///
/// second order, as in 2-D (Fig. 4.5).
#[test]
fn gauss_mls_galerkin_converges_at_second_order_in_3d() {
    let exact = SineProduct {
        wave_numbers: Point::<3>::repeat(std::f64::consts::PI),
    };
    let params = NitscheParams::new(Formulation::Galerkin(CellGradientKind::GaussMls))
        .with_stabilisation(10.0);
    for (kind, nodes_per_box) in [(MeshKind::Hexahedra, 1.0), (MeshKind::Tetrahedra, 6.0)] {
        let (mut hs, mut cloud_errors, mut mesh_errors) = (vec![], vec![], vec![]);
        for n in [1000, 2000, 4000, 8000] {
            let (points, h) = cloud(n);
            // m even so that z = 1/2 lies on mesh faces.
            let m = 2 * ((points.len() as f64 / nodes_per_box).cbrt() / 2.0).round() as usize;
            let mesh = unit_cube_mesh(kind, m);
            let sampling = MeshSampling::new(&mesh, &points, h, 1, Weight::default()).expect("MLS");
            let problem = PoissonProblem::manufactured(&exact, 1.0, top_half);
            let system = assemble(&sampling, &points, h, &problem, &params).expect("assembly");
            let (u, _) = solve(
                &system.matrix,
                &system.rhs,
                &SolverParams::with_kind(SolverKind::Cg),
            )
            .expect("CG");
            let errors = error_norms(
                &sampling,
                &system.volumes,
                &system.nodal_gradient,
                &points,
                &u,
                &exact,
            );
            hs.push(h);
            cloud_errors.push(errors.l2_cloud.unwrap());
            mesh_errors.push(errors.l2_mesh.unwrap());
        }
        let rate = log_log_slope(&hs, &cloud_errors).unwrap();
        let mesh_rate = log_log_slope(&hs, &mesh_errors).unwrap();
        assert!(
            rate >= 1.9,
            "{kind:?}: L² cloud rate {rate:.2} ({cloud_errors:?})"
        );
        assert!(
            mesh_rate >= 1.9,
            "{kind:?}: L² mesh rate {mesh_rate:.2} ({mesh_errors:?})"
        );
        assert!(
            *cloud_errors.last().unwrap() < 0.012,
            "{kind:?}: finest error {cloud_errors:?}"
        );
    }
}

#[test]
fn too_coarse_unstabilised_meshes_are_refused_in_3d() {
    // 884 nodes, 864 faces: K without stabilisation has a null space.
    let (points, h, sampling) = setup(500, MeshKind::Tetrahedra, 4);
    assert_eq!((points.len(), sampling.n_faces), (884, 864));
    let exact = Affine {
        slope: Point::<3>::new(0.7, -1.3, 0.4),
        offset: 0.4,
    };
    let problem = PoissonProblem::manufactured(&exact, 1.0, top_half::<3>);
    let gauss = NitscheParams::new(Formulation::Galerkin(CellGradientKind::GaussMls));
    let error = assemble(&sampling, &points, h, &problem, &gauss).unwrap_err();
    assert!(error.to_string().contains("singular"), "{error}");
    // The stabilisation restores full rank: the patch test passes on the same mesh.
    let errors = solve_case(
        &points,
        h,
        &sampling,
        &exact,
        &gauss.with_stabilisation(2.0),
    );
    assert!(errors.l2_cloud.unwrap() < 1e-10, "{errors:?}");
}
