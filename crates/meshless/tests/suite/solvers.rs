//! The solver stack of `meshless::solve` on the systems the library produces: the 5-point and
//! 7-point Laplacians, EFG (Gauss-MLS Galerkin) and SFEM (nodal) Nitsche systems in 2-D and 3-D,
//! solved by AMG-preconditioned CG, against the direct solver.
//!
//! Tolerances: Krylov solves stop at a relative residual of 1e-10; solutions are compared with
//! the Cholesky solution at `1e-6` relative (the systems' condition numbers stay below 1e6
//! here, so 1e-10 in the residual bounds the error by 1e-4 in the worst case; measured 1e-9).

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::mesh::{structured, Mesh};
use meshless::ops::sfem::{CellGradientKind, MeshSampling};
use meshless::pde::{assemble, Formulation, NitscheParams, PoissonProblem, SineProduct};
use meshless::solve::{
    conjugate_gradient, relative_residual, solve, Amg, AmgParams, AmgPreconditioner, Block,
    Factorization, FillOrdering, KrylovParams, NullSpace, Preconditioner, ResidualNorm, SolveError,
    SolverKind, SolverParams,
};
use meshless::sparse::CsrMatrix;
use meshless::Point;
use nalgebra::SVector;

/// The `m^D`-point Laplacian with Dirichlet boundary (2·D on the diagonal, −1 to each
/// neighbour).
fn laplacian<const D: usize>(m: usize) -> CsrMatrix {
    let n = m.pow(D as u32);
    let rows = (0..n)
        .map(|i| {
            let mut row = vec![(i as u32, 2.0 * D as f64)];
            let mut stride = 1;
            for _ in 0..D {
                let c = (i / stride) % m;
                if c > 0 {
                    row.push(((i - stride) as u32, -1.0));
                }
                if c + 1 < m {
                    row.push(((i + stride) as u32, -1.0));
                }
                stride *= m;
            }
            row
        })
        .collect();
    CsrMatrix::from_rows(n, rows)
}

/// The Nitsche system of `u = Π sin(π x_a)` on a Halton cloud of `n` nodes in the unit box
/// (Dirichlet everywhere) with MLS sampled on a structured mesh of about one cell per node.
fn nitsche_system<const D: usize>(
    n: usize,
    formulation: Formulation,
    mesh_of: fn(usize) -> Mesh<D>,
) -> (CsrMatrix, Vec<f64>) {
    let domain = Domain::<D>::unit_box();
    let spacing = (1.0 / n as f64).powf(1.0 / D as f64);
    let n_boundary = (domain.boundary_measure() / spacing.powi(D as i32 - 1)) as usize;
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)
        .and_then(|c| c.with_boundary_row(&domain, n_boundary))
        .expect("cloud");
    let factor = if D == 2 { 2.6 } else { 2.2 };
    let h = factor * (1.0 / cloud.n_nodes() as f64).powf(1.0 / D as f64);
    let m = 2 * ((cloud.n_nodes() as f64).powf(1.0 / D as f64) / 2.0).round() as usize;
    let mesh = mesh_of(m);
    let sampling = MeshSampling::new(&mesh, &cloud.points, h, 1, Weight::default()).expect("MLS");
    let exact = SineProduct {
        wave_numbers: Point::<D>::repeat(std::f64::consts::PI),
    };
    let problem = PoissonProblem::manufactured(&exact, 1.0, |_: &Point<D>| false);
    let params = NitscheParams::new(formulation).with_stabilisation(10.0);
    let system = assemble(&sampling, &cloud.points, h, &problem, &params).expect("assembly");
    (system.matrix, system.rhs)
}

fn squares(m: usize) -> Mesh<2> {
    structured::quadrilaterals(Point::zeros(), Point::repeat(1.0), [m; 2], None).expect("mesh")
}

fn cubes(m: usize) -> Mesh<3> {
    structured::hexahedra(Point::zeros(), Point::repeat(1.0), [m; 3], None).expect("mesh")
}

fn check_amg_against_cholesky(k: &CsrMatrix, b: &[f64], max_iterations: usize, label: &str) {
    let (x, info) = solve(k, b, &SolverParams::with_kind(SolverKind::Amg)).expect(label);
    assert_eq!(info.kind, "amg", "{label}");
    assert!(info.residual <= 1e-10, "{label}: {info:?}");
    assert!(
        info.iterations <= max_iterations,
        "{label}: {} iterations",
        info.iterations
    );
    let levels = info.levels.expect("AMG reports its levels");
    let complexity = info.operator_complexity.expect("AMG reports its complexity");
    assert!(
        levels >= 2 && (1.0..3.0).contains(&complexity),
        "{label}: {info:?}"
    );
    let (direct, _) = solve(k, b, &SolverParams::default()).expect(label);
    let scale = direct.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let difference = x.iter().zip(&direct).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(difference <= 1e-6 * scale, "{label}: {difference:e}");
}

#[test]
fn amg_cg_solves_the_laplacians() {
    let k = laplacian::<2>(64);
    let b: Vec<f64> = (0..k.n_rows()).map(|i| ((i % 17) as f64).sin()).collect();
    check_amg_against_cholesky(&k, &b, 20, "5-point");
    let k = laplacian::<3>(16);
    let b: Vec<f64> = (0..k.n_rows()).map(|i| ((i % 13) as f64).cos()).collect();
    check_amg_against_cholesky(&k, &b, 20, "7-point");
    // Above 16 384 rows the fine level is renumbered breadth-first and swept in parallel
    // blocks; a scrambled numbering checks that the preconditioner maps back to the caller's.
    let m = 140;
    let n = m * m;
    let scramble = |i: usize| i * 7919 % n;
    let grid = laplacian::<2>(m);
    let mut rows = vec![Vec::new(); n];
    for (i, row) in rows.iter_mut().enumerate() {
        let (columns, values) = grid.row(i);
        *row = columns
            .iter()
            .map(|&j| scramble(j as usize) as u32)
            .zip(values.iter().copied())
            .collect();
        row.sort_by_key(|e| e.0);
    }
    let mut scrambled = vec![Vec::new(); n];
    for (i, row) in rows.into_iter().enumerate() {
        scrambled[scramble(i)] = row;
    }
    let k = CsrMatrix::from_rows(n, scrambled);
    let b: Vec<f64> = (0..n).map(|i| ((i % 23) as f64).sin()).collect();
    check_amg_against_cholesky(&k, &b, 20, "scrambled 5-point, parallel blocks");
}

#[test]
fn amg_cg_solves_efg_and_sfem_systems_2d() {
    for formulation in [
        Formulation::Galerkin(CellGradientKind::GaussMls),
        Formulation::NodalSfem,
    ] {
        let (k, b) = nitsche_system::<2>(3000, formulation, squares);
        check_amg_against_cholesky(&k, &b, 40, &format!("2-D {formulation:?}"));
    }
}

#[test]
fn amg_cg_solves_efg_and_sfem_systems_3d() {
    for formulation in [
        Formulation::Galerkin(CellGradientKind::GaussMls),
        Formulation::NodalSfem,
    ] {
        let (k, b) = nitsche_system::<3>(2000, formulation, cubes);
        check_amg_against_cholesky(&k, &b, 40, &format!("3-D {formulation:?}"));
    }
}

/// The pure-Neumann Laplacian (singular, null space the constants) solved on blocks of two
/// right-hand sides with the null space projected out, against pinned Cholesky.
#[test]
fn singular_block_systems_with_a_known_null_space() {
    let m = 40;
    let n = m * m;
    let dirichlet = laplacian::<2>(m);
    // Neumann: the diagonal is the number of neighbours, so the row sums vanish.
    let rows = (0..n)
        .map(|i| {
            let (columns, values) = dirichlet.row(i);
            let neighbours = columns.iter().filter(|&&j| j as usize != i).count();
            columns
                .iter()
                .zip(values)
                .map(|(&j, &v)| {
                    (
                        j,
                        if j as usize == i {
                            neighbours as f64
                        } else {
                            v
                        },
                    )
                })
                .collect()
        })
        .collect();
    let k = CsrMatrix::from_rows(n, rows);
    let null_space = NullSpace::new(vec![vec![1.0; n]]);
    let mut b: Vec<SVector<f64, 2>> = (0..n)
        .map(|i| SVector::<f64, 2>::new((i as f64 * 0.1).sin(), (i as f64 * 0.37).cos()))
        .collect();
    null_space.project(&mut b);
    let amg = AmgPreconditioner::new(&k, null_space.basis(), &AmgParams::default()).unwrap();
    let norm_b = ResidualNorm::Euclidean.of(&b);
    let params = KrylovParams {
        target: 1e-10 * norm_b,
        max_iterations: 50,
        norm: ResidualNorm::Euclidean,
        null_space: Some(&null_space),
    };
    let solution = conjugate_gradient(&k, &amg, &b, &params).unwrap();
    assert!(solution.iterations <= 25, "{}", solution.iterations);
    assert!(relative_residual(&k, &solution.x, &b) <= 2e-10);
    // Pinned Cholesky gives the solution up to a constant per right-hand side.
    let direct = Factorization::cholesky(&k, &[0]).unwrap().solve(&b).unwrap();
    for a in 0..2 {
        let shift = solution.x[0].component(a) - direct[0].component(a);
        let scale = direct.iter().fold(0.0f64, |s, v| s.max(v[a].abs()));
        for (x, d) in solution.x.iter().zip(&direct) {
            assert!((x[a] - d[a] - shift).abs() <= 1e-7 * scale);
        }
    }
    // Without the pin the factorisation fails, and says so.
    assert!(matches!(
        Factorization::cholesky(&k, &[]).and_then(|f| f.solve(&b)),
        Err(SolveError::Factorisation { .. })
    ));
}

/// Each cycle the AMG can run (Gauss–Seidel or Chebyshev smoothing, V- or W-cycle, the
/// prolongator smoothed 0 to 3 times, and [`AmgParams::fourth_order`] that combines them) is a
/// symmetric positive definite preconditioner, as CG needs: `⟨M x, y⟩ = ⟨x, M y⟩` to round-off
/// and `⟨M x, x⟩ > 0`; and CG with it solves the Laplacian to 1e-10.
#[test]
fn amg_cycles_are_symmetric_and_converge() {
    let k = laplacian::<2>(48);
    let n = k.n_rows();
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
    let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos() + 0.1).collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a * b).sum::<f64>();
    let mut variants = vec![AmgParams::fourth_order()];
    for (degree, chebyshev, cycle) in [(1, 0, 2), (1, 3, 1), (0, 0, 1), (3, 2, 2)] {
        let mut p = AmgParams::default();
        p.prolongator_degree = degree;
        p.chebyshev = chebyshev;
        p.cycle = cycle;
        variants.push(p);
    }
    for mut params in variants {
        // Four levels or more, so that the W-cycle recurses.
        params.max_coarse = 40;
        let amg = AmgPreconditioner::new(&k, &[vec![1.0; n]], &params).unwrap();
        let label = format!("{params:?}: {:?}", amg.amg);
        assert!(amg.amg.n_levels() >= 3, "{label}");
        let (mut mx, mut my) = (vec![0.0; n], vec![0.0; n]);
        amg.apply(&x, &mut mx);
        amg.apply(&y, &mut my);
        let (a, b) = (dot(&mx, &y), dot(&x, &my));
        assert!(
            (a - b).abs() <= 1e-12 * a.abs().max(b.abs()),
            "{label}: {a} vs {b}"
        );
        assert!(dot(&mx, &x) > 0.0 && dot(&my, &y) > 0.0, "{label}");
        let krylov = KrylovParams {
            target: 1e-10 * dot(&y, &y).sqrt(),
            max_iterations: 60,
            norm: ResidualNorm::Euclidean,
            null_space: None,
        };
        let solution = conjugate_gradient(&k, &amg, &y, &krylov).unwrap();
        assert!(relative_residual(&k, &solution.x, &y) <= 1e-10, "{label}");
    }
    // A cycle that never visits the coarse level is refused, naming the parameter.
    let mut params = AmgParams::fourth_order();
    params.cycle = 0;
    let error = Amg::new(&k, &[vec![1.0; n]], &params).unwrap_err();
    assert!(
        matches!(&error, SolveError::Factorisation { kind: "amg", message } if message.contains("cycle")),
        "{error}"
    );
}

#[test]
fn amg_failures_are_errors() {
    // Non-convergence: too few iterations.
    let k = laplacian::<2>(64);
    let b = vec![1.0; k.n_rows()];
    let mut params = SolverParams::with_kind(SolverKind::Amg);
    params.max_iterations = 2;
    assert!(matches!(
        solve(&k, &b, &params),
        Err(SolveError::NoConvergence {
            kind: "cg",
            iterations: 2,
            ..
        })
    ));
    // An indefinite matrix is refused at set-up.
    let indefinite = CsrMatrix::from_rows(2, vec![vec![(0, 1.0)], vec![(1, -1.0)]]);
    assert!(matches!(
        Amg::new(&indefinite, &[vec![1.0; 2]], &AmgParams::default()),
        Err(SolveError::Factorisation { kind: "amg", .. })
    ));
    // CG on an indefinite matrix breaks down instead of returning a wrong answer.
    let breakdown = solve(
        &indefinite,
        &[0.0, 1.0],
        &SolverParams::with_kind(SolverKind::Cg),
    );
    assert!(
        matches!(breakdown, Err(SolveError::Breakdown { kind: "cg", .. })),
        "{breakdown:?}"
    );
}

/// Every fill-reducing ordering gives the same solution to round-off: the 2-D and 3-D
/// Laplacians (with a pinned row and a block of two right-hand sides) and the 2-D and 3-D EFG
/// Nitsche systems through [`solve`], which reports the ordering, the factor size and the phase
/// times.
#[test]
fn every_fill_ordering_gives_the_same_solution() {
    let orderings = [FillOrdering::Amd, FillOrdering::Metis];
    let systems = [
        (laplacian::<2>(50), "5-point"),
        (laplacian::<3>(14), "7-point"),
    ];
    for (k, label) in &systems {
        let n = k.n_rows();
        let b: Vec<SVector<f64, 2>> = (0..n)
            .map(|i| SVector::<f64, 2>::new((i as f64 * 0.1).sin(), (i as f64 * 0.37).cos()))
            .collect();
        let solutions: Vec<_> = orderings
            .iter()
            .map(|&o| {
                let f = Factorization::cholesky_ordered(k, &[3], o).unwrap();
                assert_eq!(f.stats().unwrap().ordering, o.name(), "{label}");
                f.solve(&b).unwrap()
            })
            .collect();
        assert_eq!(
            solutions[0][3],
            SVector::<f64, 2>::zeros(),
            "{label}: the pin"
        );
        let scale = solutions[0].iter().fold(0.0f64, |s, v| s.max(v.amax()));
        for (x, y) in solutions[0].iter().zip(&solutions[1]) {
            assert!((x - y).amax() <= 1e-12 * scale, "{label}: {x} against {y}");
        }
    }
    let (k2, b2) = nitsche_system::<2>(
        3000,
        Formulation::Galerkin(CellGradientKind::GaussMls),
        squares,
    );
    let (k3, b3) = nitsche_system::<3>(
        1500,
        Formulation::Galerkin(CellGradientKind::GaussMls),
        cubes,
    );
    for (k, b, label) in [(k2, b2, "2-D EFG"), (k3, b3, "3-D EFG")] {
        let runs: Vec<_> = orderings
            .iter()
            .map(|&ordering| {
                let mut params = SolverParams::with_kind(SolverKind::Direct);
                params.ordering = ordering;
                solve(&k, &b, &params).unwrap()
            })
            .collect();
        for ((_, info), ordering) in runs.iter().zip(orderings) {
            let factor = info.factor.expect("a Cholesky solve reports its factor");
            assert_eq!((info.kind, factor.ordering), ("cholesky", ordering.name()));
            // The factor holds at least the lower triangle of K.
            assert!(
                factor.factor_nnz >= (k.nnz() + k.n_rows()) / 2,
                "{label}: {factor:?}"
            );
            assert!(factor.symbolic_seconds >= 0.0 && factor.numeric_seconds >= 0.0);
        }
        let scale = runs[0].0.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for (x, y) in runs[0].0.iter().zip(&runs[1].0) {
            assert!((x - y).abs() <= 1e-10 * scale, "{label}: {x} against {y}");
        }
    }
}

/// Nested dissection is applied the right way round: on the 5-point Laplacian of a 120 × 120
/// grid its factor is no larger than AMD's (measured: 315 333 against 321 309 entries; the inverse permutation
/// would fill like a band solver).
#[test]
fn nested_dissection_fills_no_more_than_minimum_degree_on_a_grid() {
    let k = laplacian::<2>(120);
    let nnz = |o| {
        Factorization::cholesky_ordered(&k, &[], o)
            .unwrap()
            .stats()
            .unwrap()
            .factor_nnz
    };
    let (amd, metis) = (nnz(FillOrdering::Amd), nnz(FillOrdering::Metis));
    eprintln!("factor entries: amd {amd}, metis {metis}");
    assert!(metis <= amd, "metis {metis} against amd {amd}");
}

/// The case file's `solver.ordering` defaults to AMD in 2-D and nested dissection in 3-D
/// (where it was measured faster), and an explicit choice wins in either.
#[test]
fn the_default_fill_ordering_depends_on_the_dimension() {
    let mut setup = meshless::pde::setup::SolverSetup::default();
    assert_eq!(setup.params(2).ordering, FillOrdering::Amd);
    assert_eq!(setup.params(3).ordering, FillOrdering::Metis);
    setup.ordering = Some(FillOrdering::Amd);
    assert_eq!(setup.params(3).ordering, FillOrdering::Amd);
    setup.ordering = Some(FillOrdering::Metis);
    assert_eq!(setup.params(2).ordering, FillOrdering::Metis);
}
