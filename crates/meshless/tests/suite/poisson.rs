//! Poisson with Nitsche boundary conditions (thesis §4.2): mesh-integrated SFEM operators,
//! the patch test (Prop. 4.1) and convergence on Halton clouds (Figs 4.2 and 4.5).

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::mesh::structured;
use meshless::ops::diagnostics;
use meshless::ops::sfem::{CellGradientKind, MeshSampling};
use meshless::pde::{
    assemble, Affine, Formulation, GalerkinFlux, NitscheParams, PdeError, PoissonProblem,
    SineProduct,
};
use meshless::study::log_log_slope;
use meshless::Point;

use crate::poisson_common;
use poisson_common::{solve_case, top_half};

/// A Halton cloud of `n` nodes in the unit square plus a boundary row of `4 √n` nodes (without
/// it, linear MLS gives some corner nodes a negative SFEM volume), the thesis's
/// `h = 4 sqrt(|Ω|/(π n))` with `n` all nodes, and the MLS shape functions sampled on an
/// `m × m × 2` triangle mesh.
fn setup(n: usize, m: usize) -> (Vec<Point<2>>, f64, MeshSampling<2>) {
    setup_cloud(CloudKind::Halton { skip: 0 }, n, m)
}

/// [`setup`] with another node placement.
fn setup_cloud(kind: CloudKind, n: usize, m: usize) -> (Vec<Point<2>>, f64, MeshSampling<2>) {
    let domain = Domain::<2>::unit_box();
    let cloud = PointCloud::generate(&domain, kind, n)
        .and_then(|c| c.with_boundary_row(&domain, 4 * (n as f64).sqrt() as usize))
        .expect("cloud");
    let h = 4.0 * (1.0 / (std::f64::consts::PI * cloud.n_nodes() as f64)).sqrt();
    let mesh = structured::triangles(Point::<2>::zeros(), Point::<2>::new(1.0, 1.0), [m, m], None)
        .expect("mesh");
    let sampling = MeshSampling::new(&mesh, &cloud.points, h, 1, Weight::default()).expect("MLS");
    (cloud.points, h, sampling)
}

#[test]
fn mesh_integrated_sfem_is_compatible_and_linearly_consistent() {
    let (points, h, sampling) = setup(400, 16);
    let operators = sampling.operators();
    let volume: f64 = operators.volumes.iter().sum();
    assert!((volume - 1.0).abs() < 1e-12, "Σ V_i = |Ω| ({volume})");
    // Prop. 2.10: Σ_i A_ij = Σ_i Γ_ij to round-off (absolute, entries are O(h)).
    let defect = diagnostics::column_sum_defect(&operators);
    assert!(defect < 1e-14, "compatibility defect {defect:.3e}");
    let consistency = diagnostics::consistency(&operators.gradient, &points, &operators.volumes, h);
    assert!(consistency.order0 < 1e-11, "{consistency:?}");
    assert!(consistency.order1 < 1e-11, "{consistency:?}");
    // Mixed Stokes condition (4.25) of the Gauss-MLS cell gradient: Σ_c A_cj = Σ_F Γ(F) φ_j(x_F).
    let defect = sampling.mixed_stokes_defect(CellGradientKind::GaussMls).unwrap();
    assert!(defect < 1e-13, "mixed Stokes defect {defect:.3e}");
}

#[test]
fn patch_test_prop_4_1_reproduces_affine_fields() {
    let (points, h, sampling) = setup(300, 12);
    let exact = Affine {
        slope: Point::<2>::new(0.7, -1.3),
        offset: 0.4,
    };
    for formulation in [
        Formulation::NodalSfem,
        Formulation::Galerkin(CellGradientKind::GaussMls),
    ] {
        for delta in [0.0, 2.0] {
            let params = NitscheParams::new(formulation).with_stabilisation(delta);
            let errors = solve_case(&points, h, &sampling, &exact, &params);
            assert!(
                errors.l2_cloud.unwrap() < 1e-10 && errors.l2_mesh.unwrap() < 1e-10,
                "{formulation:?}, δ = {delta}: {errors:?}"
            );
        }
    }
    // Either reading of the Galerkin Nitsche flux (digest §4 [FLAG]) keeps the patch test.
    let mut nodal_flux = NitscheParams::new(Formulation::Galerkin(CellGradientKind::GaussMls));
    nodal_flux.galerkin_flux = GalerkinFlux::NodalReconstruction;
    let errors = solve_case(&points, h, &sampling, &exact, &nodal_flux);
    assert!(
        errors.l2_cloud.unwrap() < 1e-10 && errors.l2_mesh.unwrap() < 1e-10,
        "Gauss MLS, nodal flux: {errors:?}"
    );
    // One-point FMLS violates the mixed Stokes condition (4.25) on a fixed mesh, so it does
    // not reproduce affine fields exactly.
    let fmls = NitscheParams::new(Formulation::Galerkin(CellGradientKind::OnePointFmls));
    let errors = solve_case(&points, h, &sampling, &exact, &fmls);
    assert!(errors.l2_cloud.unwrap() > 1e-8, "FMLS: {errors:?}");
    // One-point DMLS violates it neither exactly nor asymptotically (digest §4): no patch test.
    for delta in [0.0, 10.0] {
        let dmls = NitscheParams::new(Formulation::Galerkin(CellGradientKind::OnePointDmls))
            .with_stabilisation(delta);
        let errors = solve_case(&points, h, &sampling, &exact, &dmls);
        assert!(
            errors.l2_cloud.unwrap() > 1e-6,
            "DMLS, δ = {delta}: {errors:?}"
        );
    }
}

/// Errors of the thesis's test (4.10) on Halton clouds of `sizes`, with an integration mesh
/// of about `cells_per_node` cells per node; returns `(h, L² cloud errors, L² mesh errors)`.
fn sweep(
    sizes: &[usize],
    cells_per_node: f64,
    params: &NitscheParams,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    sweep_cloud(CloudKind::Halton { skip: 0 }, sizes, cells_per_node, params)
}

/// [`sweep`] with another node placement.
fn sweep_cloud(
    kind: CloudKind,
    sizes: &[usize],
    cells_per_node: f64,
    params: &NitscheParams,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let tau = std::f64::consts::TAU;
    let exact = SineProduct {
        wave_numbers: Point::<2>::new(2.0 * tau, 4.0 * tau),
    };
    let mut result = (vec![], vec![], vec![]);
    for &n in sizes {
        // m × m × 2 triangles, m even so the Dirichlet/Neumann split y = 1/2 lies on faces.
        let m = 2 * ((cells_per_node / 2.0 * n as f64).sqrt() / 2.0).ceil() as usize;
        let (points, h, sampling) = setup_cloud(kind, n, m);
        let errors = solve_case(&points, h, &sampling, &exact, params);
        result.0.push(h);
        result.1.push(errors.l2_cloud.unwrap());
        result.2.push(errors.l2_mesh.unwrap());
    }
    result
}

#[test]
fn fig_4_2_stabilised_sfem_converges_at_second_order() {
    let params = NitscheParams::new(Formulation::NodalSfem).with_stabilisation(2.0);
    let (h, cloud, mesh) = sweep(&[900, 1600, 2500, 3600], 2.5, &params);
    let rate = log_log_slope(&h, &cloud).unwrap();
    let mesh_rate = log_log_slope(&h, &mesh).unwrap();
    assert!(
        rate >= 1.7,
        "Fig. 4.2 SFEM δ = 2: L² cloud rate {rate:.2} ({cloud:?})"
    );
    assert!(
        mesh_rate >= 1.7,
        "Fig. 4.2 SFEM δ = 2: L² mesh rate {mesh_rate:.2} ({mesh:?})"
    );
    // Classical SFEM is far less accurate than Galerkin at equal size (pre-asymptotic here:
    // about 7 nodes per wavelength of sin(8πy) at 3600 nodes).
    assert!(*cloud.last().unwrap() < 0.25, "finest error {cloud:?}");
}

#[test]
fn fig_4_5_gauss_mls_galerkin_converges_at_second_order() {
    let params = NitscheParams::new(Formulation::Galerkin(CellGradientKind::GaussMls))
        .with_stabilisation(10.0);
    let (h, cloud, _) = sweep(&[900, 1600, 2500, 3600], 2.5, &params);
    let rate = log_log_slope(&h, &cloud).unwrap();
    assert!(
        rate >= 1.7,
        "Fig. 4.5 Gauss-MLS δ = 10: L² cloud rate {rate:.2} ({cloud:?})"
    );
    assert!(*cloud.last().unwrap() < 0.05, "finest error {cloud:?}");
}

#[test]
fn fig_4_5_one_point_dmls_galerkin_converges_slowly() {
    let params = NitscheParams::new(Formulation::Galerkin(CellGradientKind::OnePointDmls))
        .with_stabilisation(10.0);
    let (h, cloud, _) = sweep(&[900, 1600, 2500, 3600], 2.5, &params);
    let rate = log_log_slope(&h, &cloud).unwrap();
    assert!(
        rate <= 1.5,
        "Fig. 4.5 one-point DMLS δ = 10: L² cloud rate {rate:.2} ({cloud:?})"
    );
}

/// §4.2.2: one-point FMLS is *asymptotically* compatible, its (4.25) defect is the one-point
/// quadrature error of `∫ ∇φ_j`, `O((s/h)²)` for cells of size `s`; one-point DMLS is not,
/// its defect `∫ (ψ_j − ∇φ_j)` does not depend on the mesh. This is why, on the fixed
/// 125 000-cell mesh of `examples/study-efg-fmls.toml`, FMLS leaves Gauss-MLS once the cloud
/// passes ≈ 0.3 nodes per cell (thesis: "as long as the number of nodes remains lower than
/// ≈ 30% of the number of cells"), while DMLS stagnates on every mesh.
#[test]
fn fig_4_5_one_point_fmls_is_asymptotically_compatible_and_dmls_is_not() {
    let (mut fmls, mut dmls) = (vec![], vec![]);
    for m in [16, 32, 64] {
        let (_, _, sampling) = setup(300, m);
        assert!(sampling.mixed_stokes_defect(CellGradientKind::GaussMls).unwrap() < 1e-13);
        fmls.push(sampling.mixed_stokes_defect(CellGradientKind::OnePointFmls).unwrap());
        dmls.push(sampling.mixed_stokes_defect(CellGradientKind::OnePointDmls).unwrap());
    }
    println!("(4.25) defects on 16², 32², 64² × 2 cells: FMLS {fmls:?}, DMLS {dmls:?}");
    for k in 1..3 {
        assert!(
            fmls[k] < fmls[k - 1] / 3.0,
            "FMLS defect must fall like s² as the mesh is refined: {fmls:?}"
        );
        assert!(
            dmls[k] > 0.5 * dmls[k - 1] && dmls[k] > 10.0 * fmls[k],
            "DMLS defect must not vanish with the mesh: {dmls:?} (FMLS {fmls:?})"
        );
    }
}

/// Fig. 4.5, right column: well integrated (8 cells per node here), one-point FMLS converges
/// at second order with the errors of Gauss MLS ("the Gauss and one point FMLS behaviors are
/// almost identical"). The thesis plots the mesh error (4.16).
#[test]
fn fig_4_5_one_point_fmls_galerkin_matches_gauss_when_well_integrated() {
    let sizes = [900, 1600, 2500, 3600];
    let run = |kind| {
        let params = NitscheParams::new(Formulation::Galerkin(kind)).with_stabilisation(10.0);
        sweep(&sizes, 8.0, &params)
    };
    let (h, fmls_cloud, fmls_mesh) = run(CellGradientKind::OnePointFmls);
    let (_, gauss_cloud, gauss_mesh) = run(CellGradientKind::GaussMls);
    println!("FMLS cloud {fmls_cloud:?} mesh {fmls_mesh:?}\nGauss cloud {gauss_cloud:?} mesh {gauss_mesh:?}");
    let rate = log_log_slope(&h, &fmls_mesh).unwrap();
    assert!(
        rate >= 1.7,
        "Fig. 4.5 one-point FMLS δ = 10: L² mesh rate {rate:.2} ({fmls_mesh:?})"
    );
    for (f, g) in fmls_mesh
        .iter()
        .zip(&gauss_mesh)
        .chain(fmls_cloud.iter().zip(&gauss_cloud))
    {
        assert!(
            (f - g).abs() < 0.1 * g,
            "well integrated, FMLS ({fmls_mesh:?}, {fmls_cloud:?}) must match Gauss \
             ({gauss_mesh:?}, {gauss_cloud:?})"
        );
    }
}

/// Why one-point DMLS stagnates on Halton clouds (Fig. 4.5, bottom row): its mixed Stokes
/// defect (4.25) `∫ (ψ_j − ∇φ_j)` comes from the irregularity of the cloud and does not shrink
/// under refinement. On a Cartesian lattice it cancels by symmetry away from the boundary, and
/// the same formulation converges at second order in the mesh error (4.16).
#[test]
fn fig_4_5_one_point_dmls_converges_on_a_lattice_but_not_on_halton() {
    let params = NitscheParams::new(Formulation::Galerkin(CellGradientKind::OnePointDmls))
        .with_stabilisation(10.0);
    let sizes = [900, 1600, 2500, 3600];
    let (h, cloud, mesh) = sweep_cloud(CloudKind::Cartesian, &sizes, 2.5, &params);
    let (h_halton, _, mesh_halton) = sweep(&sizes, 2.5, &params);
    println!("DMLS lattice cloud {cloud:?} mesh {mesh:?}; Halton mesh {mesh_halton:?}");
    let lattice = log_log_slope(&h, &mesh).unwrap();
    let halton = log_log_slope(&h_halton, &mesh_halton).unwrap();
    assert!(
        lattice >= 1.7,
        "DMLS on a lattice: L² mesh rate {lattice:.2} ({mesh:?})"
    );
    assert!(
        halton <= 1.5,
        "DMLS on Halton: L² mesh rate {halton:.2} ({mesh_halton:?})"
    );
}

#[test]
fn too_coarse_unstabilised_meshes_are_refused() {
    // 480 nodes on 8 × 8 × 2 triangles: 208 faces, and 2 · 128 cells + 32 boundary faces.
    let (points, h, sampling) = setup(400, 8);
    assert_eq!(points.len(), 480);
    assert_eq!(sampling.rank_bound(CellGradientKind::GaussMls), 208);
    assert_eq!(sampling.rank_bound(CellGradientKind::OnePointFmls), 288);
    let exact = Affine {
        slope: Point::<2>::new(0.7, -1.3),
        offset: 0.4,
    };
    let problem = PoissonProblem::manufactured(&exact, 1.0, top_half::<2>);
    for formulation in [
        Formulation::NodalSfem,
        Formulation::Galerkin(CellGradientKind::GaussMls),
        Formulation::Galerkin(CellGradientKind::OnePointFmls),
    ] {
        let params = NitscheParams::new(formulation);
        let error = assemble(&sampling, &points, h, &problem, &params).unwrap_err();
        assert!(
            error.to_string().contains("singular"),
            "{formulation:?}: {error}"
        );
    }
}

/// A dense row-major matrix.
type Dense = Vec<Vec<f64>>;

/// `M` as a dense row-major array.
fn dense(m: &meshless::sparse::CsrMatrix) -> Dense {
    (0..m.n_rows())
        .map(|r| (0..m.n_cols()).map(|k| m.get(r, k)).collect())
        .collect()
}

#[test]
fn the_one_pass_assembly_is_the_term_by_term_nitsche_matrix() {
    // The module-doc formula of `pde::nitsche`, term by term in dense arithmetic, against the
    // one-pass assembly (`sparse::GramSum`): bulk, consistency and its transpose, penalty and
    // stabilisation, with Neumann and Dirichlet faces, for the Galerkin and the nodal forms.
    let (points, h, sampling) = setup(100, 10);
    let n = points.len();
    let exact = SineProduct {
        wave_numbers: Point::<2>::new(1.0, 2.0),
    };
    let problem = PoissonProblem::manufactured(&exact, 1.3, top_half::<2>);
    let (kappa, penalty, delta) = (1.3, 10.0, 10.0);
    let gamma = penalty / h;
    let volumes = sampling.volumes();
    let phi_f = dense(&sampling.boundary_values);
    let phi_c = dense(&sampling.node_values);
    let faces = &sampling.boundary_faces;
    let dirichlet: Vec<f64> = faces
        .iter()
        .map(|f| if top_half(&f.centroid) { 0.0 } else { 1.0 })
        .collect();
    assert!(dirichlet.contains(&0.0) && dirichlet.contains(&1.0));
    for formulation in [
        Formulation::Galerkin(CellGradientKind::GaussMls),
        Formulation::NodalSfem,
    ] {
        // Rows of the bulk gradient, their weights, and the flux F_{F,k}.
        let (gradient, weights, flux): (Vec<Dense>, Vec<f64>, Dense) = match formulation {
            Formulation::NodalSfem => {
                let a: Vec<_> = sampling.nodal_gradient_components().iter().map(dense).collect();
                let flux = faces
                    .iter()
                    .enumerate()
                    .map(|(f, face)| {
                        (0..n)
                            .map(|k| {
                                (0..n)
                                    .map(|i| {
                                        phi_f[f][i] / volumes[i]
                                            * (0..2)
                                                .map(|c| face.vector_area[c] * a[c][i][k])
                                                .sum::<f64>()
                                    })
                                    .sum::<f64>()
                                    * kappa
                            })
                            .collect()
                    })
                    .collect();
                (a, volumes.iter().map(|v| kappa / v).collect(), flux)
            }
            _ => {
                let g: Vec<_> = sampling
                    .cell_gradient(CellGradientKind::GaussMls)
                    .unwrap()
                    .iter()
                    .map(dense)
                    .collect();
                let flux = faces
                    .iter()
                    .map(|face| {
                        let c = face.cell;
                        (0..n)
                            .map(|k| {
                                kappa
                                    * (0..2).map(|a| face.vector_area[a] * g[a][c][k]).sum::<f64>()
                                    / sampling.cell_volumes[c]
                            })
                            .collect()
                    })
                    .collect();
                let w = sampling.cell_volumes.iter().map(|v| kappa / v).collect();
                (g, w, flux)
            }
        };
        let mut expected = vec![vec![0.0; n]; n];
        for (j, row) in expected.iter_mut().enumerate() {
            for (k, e) in row.iter_mut().enumerate() {
                for (r, w) in weights.iter().enumerate() {
                    *e += w * (0..2).map(|a| gradient[a][r][j] * gradient[a][r][k]).sum::<f64>();
                }
                for (f, face) in faces.iter().enumerate() {
                    let d = dirichlet[f];
                    *e -= d * (phi_f[f][j] * flux[f][k] + flux[f][j] * phi_f[f][k]);
                    *e += gamma * d * face.vector_area.norm() * phi_f[f][j] * phi_f[f][k];
                }
                for i in 0..n {
                    let defect = |j: usize| f64::from(u8::from(i == j)) - phi_c[i][j];
                    *e += delta * volumes[i] / (h * h) * defect(j) * defect(k);
                }
            }
        }
        let mut params = NitscheParams::new(formulation).with_stabilisation(delta);
        params.penalty = penalty;
        let system = assemble(&sampling, &points, h, &problem, &params).expect("assemble");
        let matrix = dense(&system.matrix);
        let scale = expected.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst = matrix
            .iter()
            .flatten()
            .zip(expected.iter().flatten())
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            worst <= 1e-12 * scale,
            "{formulation:?}: max |K − K_ref| = {worst:e} against max |K| = {scale:e}"
        );
        // The stored pattern holds every non-zero of the reference.
        for (j, row) in expected.iter().enumerate() {
            for (k, e) in row.iter().enumerate() {
                if e.abs() > 1e-12 * scale {
                    assert!(system.matrix.row(j).0.binary_search(&(k as u32)).is_ok());
                }
            }
        }
    }
}

#[test]
fn the_factored_nodal_gradient_is_the_assembled_one() {
    // The EFG forms keep A_a = Φ_Cᵀ A^{Gauss}_a factored (ops::sfem::NodalGradient); applied,
    // and formed, it is the nodal SFEM gradient of the nodal form.
    let (points, _, sampling) = setup(300, 12);
    let factored = sampling.nodal_gradient();
    let assembled = sampling.nodal_gradient_components();
    let u: Vec<f64> = points.iter().map(|x| (3.0 * x[0]).sin() + x[1] * x[1]).collect();
    for (a, matrix) in assembled.iter().enumerate() {
        let (f, m) = (factored.mul_vec(a, &u), matrix.mul_vec(&u));
        let scale = m.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for (i, (x, y)) in f.iter().zip(&m).enumerate() {
            assert!(
                (x - y).abs() <= 1e-12 * scale,
                "component {a}, node {i}: {x} against {y}"
            );
        }
        let formed = &factored.assembled()[a];
        assert_eq!(formed.offsets(), matrix.offsets());
        let largest = matrix.values().iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for (x, y) in formed.values().iter().zip(matrix.values()) {
            assert!((x - y).abs() <= 1e-12 * largest);
        }
    }
}

#[test]
fn narrow_supports_weight_the_stabilisation_positively_and_keep_the_patch_test() {
    // h = 3 sqrt(|Ω|/(π n)) (about 9 nodes a support) and one cell per node: linear MLS
    // shape functions of a few nodes are mostly negative on their centroids (V_i ≤ 0). The
    // nodal form divides by V_i and refuses; the owner-cell EFG form weights its
    // stabilisation by Σ_c |φ_i(x_c)| V(c) there (pde::nitsche::nodal_weights) and still
    // reproduces affine fields.
    let domain = Domain::<2>::unit_box();
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, 500)
        .and_then(|c| c.with_boundary_row(&domain, 4 * (500f64).sqrt() as usize))
        .expect("cloud");
    let n = cloud.n_nodes();
    let h = 3.0 * (1.0 / (std::f64::consts::PI * n as f64)).sqrt();
    let m = ((n as f64 / 2.0).sqrt()).round() as usize;
    let mesh = structured::triangles(Point::<2>::zeros(), Point::<2>::new(1.0, 1.0), [m, m], None)
        .expect("mesh");
    let points = cloud.points;
    let sampling = MeshSampling::new(&mesh, &points, h, 1, Weight::default()).expect("MLS");
    let sfem_volumes = sampling.volumes();
    let negative: Vec<usize> = (0..n).filter(|&i| sfem_volumes[i] <= 0.0).collect();
    assert!(!negative.is_empty(), "the case exercises the fallback");
    let exact = Affine {
        slope: Point::<2>::new(0.7, -1.3),
        offset: 0.4,
    };
    let problem = PoissonProblem::manufactured(&exact, 1.0, top_half::<2>);
    // The nodal form and the nodal-reconstruction flux divide by V_i: refused, naming a node.
    let mut nodal_flux = NitscheParams::new(Formulation::Galerkin(CellGradientKind::GaussMls))
        .with_stabilisation(10.0);
    nodal_flux.galerkin_flux = GalerkinFlux::NodalReconstruction;
    for params in [
        NitscheParams::new(Formulation::NodalSfem).with_stabilisation(10.0),
        nodal_flux,
    ] {
        match assemble(&sampling, &points, h, &problem, &params) {
            Err(PdeError::NonPositiveVolume { node, volume, .. }) => {
                assert_eq!(node, negative[0]);
                assert_eq!(volume, sfem_volumes[node]);
            }
            other => panic!("{params:?}: expected NonPositiveVolume, got {other:?}"),
        }
    }
    let params = NitscheParams::new(Formulation::Galerkin(CellGradientKind::GaussMls))
        .with_stabilisation(10.0);
    let system = assemble(&sampling, &points, h, &problem, &params).expect("EFG assembles");
    let mut mass = vec![0.0; n];
    for (c, v) in sampling.cell_volumes.iter().enumerate() {
        let (nodes, values) = sampling.cell_values.row(c);
        for (&j, phi) in nodes.iter().zip(values) {
            mass[j as usize] += phi.abs() * v;
        }
    }
    for i in 0..n {
        let expected = if sfem_volumes[i] > 0.0 {
            sfem_volumes[i]
        } else {
            mass[i]
        };
        assert!(
            system.volumes[i] > 0.0,
            "node {i}: weight {}",
            system.volumes[i]
        );
        assert_eq!(system.volumes[i], expected, "node {i}");
    }
    let errors = solve_case(&points, h, &sampling, &exact, &params);
    assert!(
        errors.l2_cloud.unwrap() < 1e-10 && errors.l2_mesh.unwrap() < 1e-10,
        "patch test with narrow supports: {errors:?}"
    );
}
