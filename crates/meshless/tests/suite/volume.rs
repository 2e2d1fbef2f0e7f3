//! Identities of the volume method (thesis Ch. 3, App. D.4, E, F), in 2-D and 3-D.
//!
//! Tolerances: analytic derivatives are compared with central differences of step `ε = 1e-6`
//! relative to the spacing, whose truncation (`ε²`) and cancellation (`1e-16/ε`) errors are both
//! below `1e-9` relative, hence the acceptance bound `1e-7`. "Round-off" means `1e-12` relative
//! to the sum of absolute values of the terms involved (a few hundred flops on O(1) data).

use meshless::cloud::{CloudKind, PointCloud, SplitMix64};
use meshless::geometry::Domain;
use meshless::kernel::Kernel;
use meshless::neighbors::{neighbor_graph, NeighborSearch};
use meshless::ops::diagnostics::{column_sum_defect, consistency, dual_defect};
use meshless::ops::{volumes, Operators};
use meshless::progress::Silent;
use meshless::volume::placement::{
    background_pressure_step, blue_noise, optimise_placement, BlueNoiseParams, PlacementParams,
};
use meshless::volume::{
    build_volume_operators, implicit_sph_sweep, sibson_shape_functions, volume_operators,
    DeterminantBasis, DeterminantVolumes, RkhsDomainVolumes, RkhsVolumes, SphVolumes,
    VolumeFunction, VolumeKind, VoronoiVolumes,
};
use meshless::{Error, Point};
use nalgebra::{DMatrix, DVector, SMatrix};

const ROUND_OFF: f64 = 1e-12;

fn halton<const D: usize>(n: usize, skip: u64) -> Vec<Point<D>> {
    PointCloud::generate(&Domain::<D>::unit_box(), CloudKind::Halton { skip }, n)
        .unwrap()
        .points
}

fn spacing<const D: usize>(n: usize) -> f64 {
    (1.0 / n as f64).powf(1.0 / D as f64)
}

/// An L-shaped polygon with a square hole.
fn l_shape_with_hole() -> Domain<2> {
    Domain::<2>::polygon(
        vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 0.5],
            [0.5, 0.5],
            [0.5, 1.0],
            [0.0, 1.0],
        ],
        vec![vec![[0.15, 0.15], [0.3, 0.15], [0.3, 0.3], [0.15, 0.3]]],
    )
    .unwrap()
}

fn cloud_in(domain: &Domain<2>, n: usize) -> Vec<Point<2>> {
    PointCloud::generate(domain, CloudKind::Halton { skip: 3 }, n)
        .unwrap()
        .points
}

/// Max over sampled columns `(j, a)` of `‖FD − ∂V/∂x_{j,a}‖_∞ / ‖∂V/∂x_{j,a}‖_∞`.
fn finite_difference_error<const D: usize>(
    volume_function: &impl VolumeFunction<D>,
    points: &[Point<D>],
    step: f64,
    every: usize,
) -> f64 {
    let derivatives = volume_function.sensitivities(points).unwrap().node_derivatives;
    let mut worst = 0.0f64;
    for j in (0..points.len()).step_by(every) {
        for a in 0..D {
            let mut moved = points.to_vec();
            moved[j][a] += step;
            let plus = volume_function.volumes(&moved).unwrap();
            moved[j][a] -= 2.0 * step;
            let minus = volume_function.volumes(&moved).unwrap();
            let analytic: Vec<f64> = (0..points.len()).map(|i| derivatives.get(i, j)[a]).collect();
            let scale = analytic.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let error = (0..points.len())
                .map(|i| ((plus[i] - minus[i]) / (2.0 * step) - analytic[i]).abs())
                .fold(0.0, f64::max);
            worst = worst.max(error / scale);
        }
    }
    worst
}

/// `max_i ‖Σ_j A_ij‖ / Σ_j ‖A_ij‖` (order-0 primal consistency, i.e. translation invariance).
fn translation_defect<const D: usize>(ops: &Operators<D>) -> f64 {
    (0..ops.n_nodes())
        .map(|i| {
            let (_, values) = ops.gradient.row(i);
            let sum: Point<D> = values.iter().sum();
            sum.norm() / values.iter().map(|a| a.norm()).sum::<f64>()
        })
        .fold(0.0, f64::max)
}

/// `‖S_i − S_iᵀ‖ / Σ_j ‖A_ij‖‖x_j − x_i‖` with `S_i = Σ_j A_ij ⊗ (x_j − x_i)`, on `rows`.
fn rotation_defect<const D: usize>(
    ops: &Operators<D>,
    points: &[Point<D>],
    rows: impl Iterator<Item = usize>,
) -> f64 {
    rows.map(|i| {
        let (columns, values) = ops.gradient.row(i);
        let mut s = SMatrix::<f64, D, D>::zeros();
        let mut scale = 0.0;
        for (&j, a) in columns.iter().zip(values) {
            let dx = points[j as usize] - points[i];
            s += a * dx.transpose();
            scale += a.norm() * dx.norm();
        }
        (s - s.transpose()).norm() / scale
    })
    .fold(0.0, f64::max)
}

/// `|∫ f ∇·u + u·∇*f − ∮ f u| / (|∫ f ∇·u| + |∫ u·∇*f| + |∮ f u|)` for random fields.
fn duality_residual<const D: usize>(ops: &Operators<D>, seed: u64) -> f64 {
    let mut rng = SplitMix64::new(seed);
    let n = ops.n_nodes();
    let f: Vec<f64> = (0..n).map(|_| rng.next_f64() - 0.5).collect();
    let u: Vec<Point<D>> = (0..n).map(|_| Point::from_fn(|_, _| rng.next_f64() - 0.5)).collect();
    let div: f64 = ops.gradient.apply_vector(&u).iter().zip(&f).map(|(d, f)| d * f).sum();
    let dual: f64 = ops
        .dual_gradient()
        .apply_scalar(&f)
        .iter()
        .zip(&u)
        .map(|(g, u)| g.dot(u))
        .sum();
    let boundary = ops.boundary_integral(&f, &u);
    (div + dual - boundary).abs() / (div.abs() + dual.abs() + boundary.abs())
}

/// `‖A* + (∂V/∂X)ᵀ‖_F / ‖∂V/∂X‖_F`: the dual of the triple is `−∂V_j/∂x_i` (Def. 3.7).
fn dual_is_minus_transpose<const D: usize>(
    volume_function: &impl VolumeFunction<D>,
    points: &[Point<D>],
) -> f64 {
    let s = volume_function.sensitivities(points).unwrap();
    let expected = s.node_derivatives.transpose();
    let dual = s.clone().into_operators().dual_gradient();
    dual.linear_combination(1.0, &expected, 1.0).frobenius_norm()
        / s.node_derivatives.frobenius_norm()
}

/// `max_j ‖V_j ∇*_j 1 + ∂V_tot/∂x_j‖ / max_j ‖∂V_tot/∂x_j‖` with the right side by central
/// differences of the total volume (Cor. 3.12).
fn compatibility_identity_error<const D: usize>(
    volume_function: &impl VolumeFunction<D>,
    points: &[Point<D>],
    step: f64,
) -> f64 {
    let ops = volume_operators(volume_function, points).unwrap();
    let defect = dual_defect(&ops);
    let total = |p: &[Point<D>]| volume_function.volumes(p).unwrap().iter().sum::<f64>();
    let mut worst = 0.0f64;
    let mut scale = 0.0f64;
    for j in (0..points.len()).step_by(5) {
        let mut fd = Point::<D>::zeros();
        for a in 0..D {
            let mut moved = points.to_vec();
            moved[j][a] += step;
            let plus = total(&moved);
            moved[j][a] -= 2.0 * step;
            fd[a] = (plus - total(&moved)) / (2.0 * step);
        }
        worst = worst.max((defect[j] + fd).norm());
        scale = scale.max(fd.norm());
    }
    worst / scale
}

// ---------------------------------------------------------------------------------------------
// Finite-difference checks of every analytic ∂V_i/∂x_j.

#[test]
fn sph_derivatives_match_finite_differences() {
    fn check<const D: usize>(n: usize) {
        let points = halton::<D>(n, 1);
        let h = 2.5 * spacing::<D>(n);
        let mut rng = SplitMix64::new(4);
        let masses: Vec<f64> = (0..n).map(|_| 0.5 + rng.next_f64()).collect();
        for (name, sph) in [
            (
                "equal masses",
                SphVolumes::new(h, Kernel::WendlandC2).unwrap(),
            ),
            (
                "masses",
                SphVolumes::new(h, Kernel::CubicSpline).unwrap().with_masses(masses),
            ),
        ] {
            let error = finite_difference_error(&sph, &points, 1e-6 * h, 7);
            assert!(error < 1e-7, "{D}-D SPH ({name}): {error:e}");
        }
    }
    check::<2>(200);
    check::<3>(300);
}

#[test]
fn determinant_derivatives_match_finite_differences() {
    fn check<const D: usize>(n: usize) {
        let points = halton::<D>(n, 2);
        let h = 2.5 * spacing::<D>(n);
        for basis in [DeterminantBasis::Centred, DeterminantBasis::Affine] {
            let det =
                DeterminantVolumes::from_kernel(&points, h, Kernel::WendlandC2, basis).unwrap();
            let error = finite_difference_error(&det, &points, 1e-6 * h, 7);
            assert!(error < 1e-7, "{D}-D {basis:?}: {error:e}");
        }
    }
    check::<2>(200);
    check::<3>(300);
}

#[test]
fn voronoi_derivatives_match_finite_differences() {
    let unit = Domain::<2>::unit_box();
    let polygon = l_shape_with_hole();
    for (name, domain) in [("box", &unit), ("L with hole", &polygon)] {
        let points = cloud_in(domain, 150);
        let voronoi = VoronoiVolumes::new(domain).unwrap();
        let error = finite_difference_error(&voronoi, &points, 1e-7, 3);
        assert!(error < 1e-7, "Voronoi in {name}: {error:e}");
    }
}

#[test]
fn rkhs_derivatives_match_finite_differences() {
    fn check<const D: usize>(n: usize) {
        let points = halton::<D>(n, 5);
        let h = 2.5 * spacing::<D>(n);
        let rkhs = RkhsVolumes::new(h, Kernel::WendlandC2).unwrap();
        let error = finite_difference_error(&rkhs, &points, 1e-6 * h, 5);
        assert!(error < 1e-7, "{D}-D RKHS: {error:e}");
    }
    check::<2>(60);
    check::<3>(80);
}

// ---------------------------------------------------------------------------------------------
// Invariances, duality and compatibility.

#[test]
fn sph_and_determinant_gradients_are_translation_and_rotation_invariant() {
    fn check<const D: usize>(n: usize) {
        let points = halton::<D>(n, 3);
        let h = 2.5 * spacing::<D>(n);
        let sph = SphVolumes::new(h, Kernel::WendlandC2).unwrap();
        let centred = DeterminantVolumes::from_kernel(
            &points,
            h,
            Kernel::WendlandC2,
            DeterminantBasis::Centred,
        )
        .unwrap();
        let affine = DeterminantVolumes::from_kernel(
            &points,
            h,
            Kernel::WendlandC2,
            DeterminantBasis::Affine,
        )
        .unwrap();
        let rkhs = RkhsVolumes::new(h, Kernel::WendlandC2).unwrap();
        let all = [
            ("sph", volume_operators(&sph, &points).unwrap()),
            ("det D.14", volume_operators(&centred, &points).unwrap()),
            ("det D.15", volume_operators(&affine, &points).unwrap()),
            ("rkhs", volume_operators(&rkhs, &points[..80]).unwrap()),
        ];
        for (name, ops) in &all {
            let p = &points[..ops.n_nodes()];
            let t = translation_defect(ops);
            let r = rotation_defect(ops, p, 0..ops.n_nodes());
            assert!(
                t < ROUND_OFF && r < ROUND_OFF,
                "{D}-D {name}: translation {t:e}, rotation {r:e}"
            );
            let d = duality_residual(ops, 9);
            assert!(d < ROUND_OFF, "{D}-D {name}: duality {d:e}");
        }
        for (name, defect) in [
            ("sph", dual_is_minus_transpose(&sph, &points)),
            ("det D.14", dual_is_minus_transpose(&centred, &points)),
            ("rkhs", dual_is_minus_transpose(&rkhs, &points[..80])),
        ] {
            assert!(
                defect < ROUND_OFF,
                "{D}-D {name}: A* + (∂V/∂X)ᵀ = {defect:e}"
            );
        }
    }
    check::<2>(300);
    check::<3>(400);
}

#[test]
fn voronoi_operators_are_invariant_dual_and_exactly_compatible() {
    let unit = Domain::<2>::unit_box();
    let polygon = l_shape_with_hole();
    for (name, domain) in [("box", &unit), ("L with hole", &polygon)] {
        let points = cloud_in(domain, 400);
        let voronoi = VoronoiVolumes::new(domain).unwrap();
        let cells = voronoi.cells(&points).unwrap();
        let ops = volume_operators(&voronoi, &points).unwrap();
        // The cells tile Ω.
        let total: f64 = ops.volumes.iter().sum();
        assert!(
            (total - domain.measure()).abs() < ROUND_OFF,
            "{name}: V_tot = {total}"
        );
        // Σ_j A_ij = 0 on every cell (Γ carries the boundary part); ∇x symmetric on interior
        // cells, where the volume does not depend on Ω.
        let t = translation_defect(&ops);
        let interior: Vec<usize> = (0..cells.len())
            .filter(|&i| cells[i].boundary_length == 0.0)
            .collect();
        let r = rotation_defect(&ops, &points, interior.iter().copied());
        assert!(
            t < ROUND_OFF && r < ROUND_OFF,
            "{name}: translation {t:e}, rotation {r:e}"
        );
        // On boundary cells Ψ_j = 1_{Vor_j} I drags ∂Ω rigidly with each node, which is not a
        // rotation of Ω, so ∇x is not symmetric there.
        let boundary_cells = (0..cells.len()).filter(|&i| cells[i].boundary_length > 0.0);
        let rb = rotation_defect(&ops, &points, boundary_cells);
        assert!(rb > 1e-6, "{name}: boundary rotation defect {rb:e}");
        let d = duality_residual(&ops, 5);
        assert!(d < ROUND_OFF, "{name}: duality {d:e}");
        let m = dual_is_minus_transpose(&voronoi, &points);
        assert!(m < ROUND_OFF, "{name}: A* + (∂V/∂X)ᵀ = {m:e}");
        // Compatibility Σ_i A_ij = Σ_i Γ_ij to round-off (relative to the face-area scale).
        let face = ops.gradient.values().iter().map(|a| a.norm()).fold(0.0, f64::max);
        let c = column_sum_defect(&ops) / face;
        assert!(c < ROUND_OFF, "{name}: column-sum defect {c:e}");
        // First-order dual consistency V_i ∇*_i x = V_i I on interior cells only
        // (digest flag 9: boundary cells miss ∫_{∂Ω∩Vor_i} (x − x_i) ⊗ n).
        let dual = ops.dual_gradient();
        let dual_first = |i: usize| {
            let (columns, values) = dual.row(i);
            let mut s = SMatrix::<f64, 2, 2>::zeros();
            for (&j, a) in columns.iter().zip(values) {
                s += a * (points[j as usize] - points[i]).transpose();
            }
            (s - SMatrix::<f64, 2, 2>::identity() * ops.volumes[i]).norm() / ops.volumes[i]
        };
        let worst_interior = interior.iter().map(|&i| dual_first(i)).fold(0.0, f64::max);
        assert!(
            worst_interior < ROUND_OFF,
            "{name}: interior dual order 1 {worst_interior:e}"
        );
        let worst_boundary = (0..cells.len())
            .filter(|&i| cells[i].boundary_length > 0.0)
            .map(dual_first)
            .fold(0.0, f64::max);
        assert!(
            worst_boundary > 1e-3,
            "{name}: boundary cells are not dual exact"
        );
    }
}

#[test]
fn dual_defect_is_minus_the_total_volume_gradient() {
    // V_j ∇*_j 1 = −∂V_tot/∂x_j (Cor. 3.12), by differences of V_tot, for every volume function.
    let n = 200;
    let points = halton::<2>(n, 4);
    let h = 2.5 * spacing::<2>(n);
    let sph = SphVolumes::new(h, Kernel::WendlandC2).unwrap();
    let det =
        DeterminantVolumes::from_kernel(&points, h, Kernel::WendlandC2, DeterminantBasis::Centred)
            .unwrap();
    let rkhs = RkhsVolumes::new(h, Kernel::WendlandC2).unwrap();
    let step = 1e-6 * h;
    for (name, error) in [
        ("sph", compatibility_identity_error(&sph, &points, step)),
        ("det", compatibility_identity_error(&det, &points, step)),
        (
            "rkhs",
            compatibility_identity_error(&rkhs, &points[..60], step),
        ),
    ] {
        assert!(error < 1e-7, "{name}: {error:e}");
    }
    // The one-pass gradient of the optimiser is the same quantity.
    let ops = volume_operators(&sph, &points).unwrap();
    let direct = sph.total_volume_gradient(&points).unwrap();
    for (g, r) in direct.gradient.iter().zip(dual_defect(&ops)) {
        assert!(
            (g + r).norm() <= ROUND_OFF * g.norm().max(1e-3 * h),
            "{g} vs {r}"
        );
    }
}

#[test]
fn sph_operators_have_the_closed_forms_3_68_and_corrected_3_69() {
    // Digest flag 1: the dual is ∇*_i f = −ρ_i Σ_j m_j ∇W(x_j − x_i)(f_j/ρ_j² + f_i/ρ_i²),
    // not the ρ_i⁻¹ of the extracted text.
    let n = 250;
    let points = halton::<2>(n, 6);
    let h = 2.5 * spacing::<2>(n);
    let kernel = Kernel::WendlandC2;
    let mut rng = SplitMix64::new(8);
    let masses: Vec<f64> = (0..n).map(|_| 0.5 + rng.next_f64()).collect();
    let f: Vec<f64> = (0..n).map(|_| rng.next_f64()).collect();
    let sph = SphVolumes::new(h, kernel).unwrap().with_masses(masses.clone());
    let ops = volume_operators(&sph, &points).unwrap();
    let rho: Vec<f64> = masses.iter().zip(&ops.volumes).map(|(m, v)| m / v).collect();
    let graph = neighbor_graph(&points, h, NeighborSearch::CellList).unwrap();
    let c = kernel.normalisation::<2>(h);
    let primal = ops.gradient_of(&f);
    let dual = ops.dual_gradient_of(&f);
    for i in 0..n {
        let (mut p, mut d, mut scale) = (Point::<2>::zeros(), Point::<2>::zeros(), 0.0);
        for &j in graph.row(i) {
            let j = j as usize;
            let (_, dw) = kernel.value_and_gradient(&(points[j] - points[i]), h, c);
            p -= dw * (masses[j] * (f[j] - f[i]) / rho[i]);
            d -= dw * (rho[i] * masses[j] * (f[j] / (rho[j] * rho[j]) + f[i] / (rho[i] * rho[i])));
            scale += dw.norm() * masses[j] / rho[i];
        }
        assert!(
            (primal[i] - p).norm() < ROUND_OFF * scale,
            "primal {i}: {} vs {p}",
            primal[i]
        );
        assert!(
            (dual[i] - d).norm() < ROUND_OFF * scale,
            "dual {i}: {} vs {d}",
            dual[i]
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Consistency: D.14 exactness and the order limitation of Prop. 3.9.

#[test]
fn determinant_primal_is_linearly_exact() {
    fn check<const D: usize>(n: usize) {
        let points = halton::<D>(n, 7);
        let h = 2.5 * spacing::<D>(n);
        for basis in [DeterminantBasis::Centred, DeterminantBasis::Affine] {
            let det =
                DeterminantVolumes::from_kernel(&points, h, Kernel::WendlandC2, basis).unwrap();
            let ops = volume_operators(&det, &points).unwrap();
            let c = consistency(&ops.gradient, &points, &ops.volumes, h);
            assert!(
                c.order0 < ROUND_OFF && c.order1 < ROUND_OFF,
                "{D}-D {basis:?}: {c:?}"
            );
        }
    }
    check::<2>(300);
    check::<3>(400);
}

/// Prop. 3.9: a local, node-indiscernible, C¹ volume function cannot have a linearly consistent
/// primal gradient (it would be constant). SPH and Voronoi volumes are local and keep order 0
/// but miss order 1 by O(1); the frozen-graph determinant volumes (D.14) are not local in the
/// sense of Prop. 3.9 (the graph does not follow the nodes) and are exact.
#[test]
fn order_limitation_of_local_volume_functions() {
    let n = 400;
    let points = halton::<2>(n, 8);
    let h = 2.5 * spacing::<2>(n);
    let sph = volume_operators(&SphVolumes::new(h, Kernel::WendlandC2).unwrap(), &points).unwrap();
    let voronoi =
        volume_operators(&VoronoiVolumes::new(&Domain::unit_box()).unwrap(), &points).unwrap();
    let det = volume_operators(
        &DeterminantVolumes::from_kernel(&points, h, Kernel::WendlandC2, DeterminantBasis::Centred)
            .unwrap(),
        &points,
    )
    .unwrap();
    for (name, ops) in [("sph", &sph), ("voronoi", &voronoi)] {
        let c = consistency(&ops.gradient, &points, &ops.volumes, h);
        assert!(c.order0 < ROUND_OFF, "{name} keeps order 0: {c:?}");
        assert!(
            c.order1 > 0.1,
            "{name} must not be linearly consistent: {c:?}"
        );
    }
    let c = consistency(&det.gradient, &points, &det.volumes, h);
    assert!(c.order1 < ROUND_OFF, "D.14 is linearly consistent: {c:?}");
}

// ---------------------------------------------------------------------------------------------
// RKHS volumes and the implicit SPH iteration (App. E).

#[test]
fn first_implicit_sph_sweep_gives_sph_volumes_and_the_sweeps_converge_to_rkhs() {
    fn check<const D: usize>(n: usize) {
        let points = halton::<D>(n, 9);
        let h = 2.5 * spacing::<D>(n);
        let kernel = Kernel::WendlandC2;
        let graph = neighbor_graph(&points, h, NeighborSearch::CellList).unwrap();
        let sph = volumes::sph(&points, &graph, h, kernel, None);
        let mut v = implicit_sph_sweep(&points, &graph, h, kernel, &vec![0.37; n]);
        for (a, b) in v.iter().zip(&sph) {
            assert!(
                (a - b).abs() < ROUND_OFF * b,
                "{D}-D: first sweep {a} vs SPH {b}"
            );
        }
        for _ in 0..3000 {
            v = implicit_sph_sweep(&points, &graph, h, kernel, &v);
        }
        let rkhs = RkhsVolumes::new(h, kernel).unwrap().volumes(&points).unwrap();
        let scale = rkhs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let error = v.iter().zip(&rkhs).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
        assert!(error < 1e-8, "{D}-D: sweeps vs K⁻¹1 {error:e}");
    }
    check::<2>(150);
    check::<3>(200);
}

// ---------------------------------------------------------------------------------------------
// Sibson shape functions (Def. 3.8).

#[test]
fn voronoi_sibson_functions_are_natural_neighbour_coordinates() {
    // Voronoi volumes tile Ω whatever the node count, so Sibson is a partition of unity
    // (Prop. 3.15 with f = 1); it is also positive (Prop. 3.18) and reproduces linear fields
    // (Sibson's local-coordinates property) at points whose cells do not touch ∂Ω.
    let domain = Domain::<2>::unit_box();
    let points = cloud_in(&domain, 200);
    let voronoi = VoronoiVolumes::new(&domain).unwrap();
    let mut rng = SplitMix64::new(12);
    for _ in 0..10 {
        let x = Point::<2>::new(0.2 + 0.6 * rng.next_f64(), 0.2 + 0.6 * rng.next_f64());
        let phi = sibson_shape_functions(&voronoi, &points, &x).unwrap();
        let sum: f64 = phi.iter().sum();
        assert!((sum - 1.0).abs() < 1e-11, "partition of unity: {sum}");
        assert!(phi.iter().all(|&p| p > -1e-12), "positivity");
        let reproduced: Point<2> = phi.iter().zip(&points).map(|(p, y)| y * *p).sum();
        assert!(
            (reproduced - x).norm() < 1e-11,
            "linear reproduction: {reproduced} vs {x}"
        );
    }
}

#[test]
fn sph_sibson_functions_have_the_closed_form_and_no_partition_of_unity() {
    // Equal masses: φ_i(x) = ρ'(x) W_h(x − x_i) / (ρ_i (ρ_i + W_h(x − x_i))), with
    // ρ'(x) = W_h(0) + Σ_j W_h(x − x_j); inserting a node changes V_tot, so Σφ ≠ 1.
    let n = 200;
    let points = halton::<2>(n, 10);
    let h = 2.5 * spacing::<2>(n);
    let kernel = Kernel::WendlandC2;
    let sph = SphVolumes::new(h, kernel).unwrap();
    let v = sph.volumes(&points).unwrap();
    let c = kernel.normalisation::<2>(h);
    let w = |y: Point<2>| kernel.profile(y.norm() / h) / c;
    let x = Point::<2>::new(0.43, 0.61);
    let phi = sibson_shape_functions(&sph, &points, &x).unwrap();
    let rho_x = w(Point::zeros()) + points.iter().map(|p| w(x - p)).sum::<f64>();
    for (i, p) in points.iter().enumerate() {
        let rho = 1.0 / v[i];
        let expected = rho_x * w(x - p) / (rho * (rho + w(x - p)));
        assert!(
            (phi[i] - expected).abs() < 1e-10 * (1.0 + expected),
            "{i}: {} vs {expected}",
            phi[i]
        );
    }
    let sum: f64 = phi.iter().sum();
    assert!((sum - 1.0).abs() > 1e-3, "SPH Sibson sum {sum}");
}

#[test]
fn rkhs_sibson_functions_are_the_rkhs_shape_functions() {
    // Prop. E.3: φ^S = K⁻¹ k(x).
    let n = 80;
    let points = halton::<2>(n, 11);
    let h = 2.5 * spacing::<2>(n);
    let kernel = Kernel::WendlandC2;
    let rkhs = RkhsVolumes::new(h, kernel).unwrap();
    let c = kernel.normalisation::<2>(h);
    let w = |y: Point<2>| kernel.profile(y.norm() / h) / c;
    let x = Point::<2>::new(0.52, 0.47);
    let phi = sibson_shape_functions(&rkhs, &points, &x).unwrap();
    let k = DMatrix::from_fn(n, n, |i, j| w(points[j] - points[i]));
    let kx = DVector::from_fn(n, |i, _| w(x - points[i]));
    let expected = k.cholesky().unwrap().solve(&kx);
    let scale = expected.amax();
    for i in 0..n {
        assert!(
            (phi[i] - expected[i]).abs() < 1e-8 * scale,
            "{i}: {} vs {}",
            phi[i],
            expected[i]
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Node placement (§3.6).

#[test]
fn small_ascent_steps_increase_the_total_volume_monotonically() {
    let n = 300;
    let mut points = halton::<2>(n, 0);
    let h = 2.5 * spacing::<2>(n);
    let sph = SphVolumes::new(h, Kernel::WendlandC2).unwrap();
    let mut state = sph.total_volume_gradient(&points).unwrap();
    let fastest = state.gradient.iter().map(|g| g.norm()).fold(0.0, f64::max);
    let step = 1e-3 * h / fastest;
    for _ in 0..20 {
        for (x, g) in points.iter_mut().zip(&state.gradient) {
            *x += g * step;
        }
        let next = sph.total_volume_gradient(&points).unwrap();
        let (before, after) = (
            state.volumes.iter().sum::<f64>(),
            next.volumes.iter().sum::<f64>(),
        );
        // The first-order gain τ Σ|g|² dominates the O(τ²) remainder for this step.
        let gain: f64 = step * state.gradient.iter().map(|g| g.norm_squared()).sum::<f64>();
        assert!(
            after - before > 0.5 * gain,
            "V_tot {before} → {after}, expected gain {gain:e}"
        );
        state = next;
    }
}

#[test]
fn blue_noise_reaches_the_fig_3_4_targets_inside_the_layers() {
    // Fig. 3.4 at 400 nodes: Halton nodes in two motionless layers, Stokes targets 1 and 5e-3
    // (h = 2.15 spacings, which gives the thesis's start value ≈ 29 at 2500 nodes).
    let domain = Domain::<2>::unit_box();
    let n = 400;
    let mut params = BlueNoiseParams::default();
    params.smoothing_ratio = 2.15;
    params.placement.stokes_target = 1.0;
    let result = blue_noise(&domain, n, &params, &Silent).unwrap();
    let info = result.info;
    assert!(info.converged && info.stokes_final <= 1.0, "{info:?}");
    assert!(info.stokes_initial > 10.0, "Halton start: {info:?}");
    assert!(
        info.total_volume_final > info.total_volume_initial,
        "{info:?}"
    );
    assert_eq!(result.interior.n_nodes(), n);
    assert_eq!(result.layers.len(), 4 * 2 * (20 + 2));
    assert!(result.interior.points.iter().all(|p| domain.contains(p)));
    let halton = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n).unwrap();
    let halton_separation = halton.separation_distance().unwrap();
    assert!(
        result.interior.separation_distance().unwrap() > 1.5 * halton_separation,
        "blue noise spreads the nodes"
    );
    let report = result.report(&domain).unwrap();
    assert_eq!((report.n, report.iterations), (n, info.iterations));
    assert!(report.separation > 1.5 * halton_separation && report.fill > report.separation);
    // Continue to the second target from the first cloud.
    let sph = SphVolumes::new(result.h, params.kernel).unwrap();
    let mut points = result.interior.points.clone();
    points.extend_from_slice(&result.layers);
    params.placement.stokes_target = 5e-3;
    let second =
        optimise_placement(&sph, &mut points, n, &domain, &params.placement, &Silent).unwrap();
    assert!(
        second.converged && second.stokes_final <= 5e-3,
        "{second:?}"
    );
    assert!(
        second.total_volume_final > info.total_volume_final,
        "{second:?}"
    );
    assert!(points[..n].iter().all(|p| domain.contains(p)));
    assert!(points[n..] == result.layers[..], "the layers do not move");
}

#[test]
fn placement_works_in_3d_and_keeps_nodes_in_a_ball() {
    let domain = Domain::<3>::new_ball(Point::<3>::zeros(), 1.0).unwrap();
    let n = 400;
    let mut params = BlueNoiseParams::default();
    params.placement.stokes_target = 0.0;
    params.placement.max_iterations = 30;
    let result = blue_noise(&domain, n, &params, &Silent).unwrap();
    assert!(!result.info.converged && result.info.iterations == 30);
    assert!(
        result.info.stokes_final < 0.5 * result.info.stokes_initial,
        "{:?}",
        result.info
    );
    assert!(result.interior.points.iter().all(|p| domain.contains(p)));
}

#[test]
fn background_pressure_with_damping_lowers_the_energy() {
    // Eq. 3.73 with f = −c v: E = Σ ½ m|v|² − β V_tot decreases (for a step well below the
    // oscillation period).
    let n = 200;
    let mut points = halton::<2>(n, 13);
    let h = 2.5 * spacing::<2>(n);
    let sph = SphVolumes::new(h, Kernel::WendlandC2).unwrap();
    let masses = vec![1.0 / n as f64; n];
    let mut velocities = vec![Point::<2>::zeros(); n];
    let (beta, damping, dt) = (1.0, 20.0 / n as f64, 1e-3);
    let energy = |p: &[Point<2>], v: &[Point<2>]| {
        let kinetic: f64 = v.iter().zip(&masses).map(|(v, m)| 0.5 * m * v.norm_squared()).sum();
        kinetic - beta * sph.volumes(p).unwrap().iter().sum::<f64>()
    };
    let mut last = energy(&points, &velocities);
    for _ in 0..30 {
        let forces: Vec<Point<2>> = velocities.iter().map(|v| -v * damping).collect();
        background_pressure_step(
            &sph,
            &mut points,
            &mut velocities,
            &masses,
            &forces,
            beta,
            dt,
            n,
        )
        .unwrap();
        let now = energy(&points, &velocities);
        assert!(now < last, "energy {last} → {now}");
        last = now;
    }
}

// ---------------------------------------------------------------------------------------------
// Errors.

#[test]
fn bad_inputs_are_reported() {
    let domain = Domain::<2>::unit_box();
    let mut points = halton::<2>(50, 0);
    points[7] = points[3];
    let voronoi = VoronoiVolumes::new(&domain).unwrap();
    assert_eq!(
        voronoi.volumes(&points),
        Err(Error::DuplicateNode {
            first: 3,
            second: 7
        })
    );
    assert!(matches!(
        VoronoiVolumes::new(&Domain::<2>::new_ball(Point::<2>::zeros(), 1.0).unwrap()),
        Err(Error::Unsupported(_))
    ));
    let points = halton::<2>(50, 0);
    let det = DeterminantVolumes::from_kernel(
        &points,
        0.4,
        Kernel::WendlandC2,
        DeterminantBasis::Centred,
    )
    .unwrap();
    assert!(matches!(
        sibson_shape_functions(&det, &points, &Point::<2>::new(0.5, 0.5)),
        Err(Error::Unsupported(_))
    ));
    // Collinear neighbourhoods have a singular moment matrix.
    let line: Vec<Point<2>> = (0..10).map(|k| Point::<2>::new(0.1 * k as f64, 0.0)).collect();
    let det =
        DeterminantVolumes::from_kernel(&line, 0.35, Kernel::WendlandC2, DeterminantBasis::Centred)
            .unwrap();
    assert!(matches!(
        det.volumes(&line),
        Err(Error::SingularMomentMatrix { node: 0, .. })
    ));
    let mut twins = halton::<2>(30, 0);
    twins[9] = twins[2];
    assert_eq!(
        SphVolumes::new(0.3, Kernel::WendlandC2)
            .unwrap()
            .total_volume_gradient(&twins),
        Err(Error::DuplicateNode {
            first: 2,
            second: 9
        })
    );
    assert!(matches!(
        SphVolumes::new(-1.0, Kernel::WendlandC2),
        Err(Error::InvalidLength { .. })
    ));
    let mut params = PlacementParams::default();
    params.stokes_target = 1.0;
    let sph = SphVolumes::new(0.1, Kernel::WendlandC2).unwrap();
    let mut outside = halton::<2>(20, 0);
    outside[4] = Point::<2>::new(2.0, 2.0);
    assert!(matches!(
        optimise_placement(&sph, &mut outside, 20, &domain, &params, &Silent),
        Err(Error::Unsupported(_))
    ));
}

#[test]
fn every_volume_kind_builds_by_name() {
    fn check<const D: usize>(n: usize) {
        let domain = Domain::<D>::unit_box();
        let points = halton::<D>(n, 14);
        let h = 2.5 * spacing::<D>(n);
        for kind in VolumeKind::ALL {
            assert_eq!(kind.name().parse::<VolumeKind>().unwrap(), kind);
            let built = build_volume_operators(kind, &points, &domain, h, Kernel::WendlandC2);
            if kind.is_planar() && D != 2 {
                assert!(matches!(built, Err(Error::Unsupported(_))));
                continue;
            }
            // Relative to Σ_j |A_ij|, not V_i: RKHS volumes can be near zero or negative.
            let t = translation_defect(&built.unwrap());
            assert!(t < ROUND_OFF, "{D}-D {kind:?}: {t:e}");
        }
        assert!(matches!(
            "nope".parse::<VolumeKind>(),
            Err(Error::Unsupported(_))
        ));
    }
    check::<2>(150);
    check::<3>(150);
}

/// Both sides of Prop. 3.19 at node `j`, for `f` a field on the nodes:
/// `V_j (∇*_j f − ∇⟨f⟩^S_{C∖j}(x_j))` and `(⟨f⟩^S_{C∖j}(x_j) − f_j) ∂V_j/∂x_j`, with the
/// gradient of the Sibson interpolant of the cloud without `j` by central differences.
fn prop_3_19_sides(
    volume_function: &impl VolumeFunction<2>,
    points: &[Point<2>],
    f: &[f64],
    j: usize,
    step: f64,
) -> (Point<2>, Point<2>) {
    let s = volume_function.sensitivities(points).unwrap();
    let ops = s.clone().into_operators();
    let dual = ops.dual_gradient_of(f)[j];
    let mut reduced = points.to_vec();
    reduced.remove(j);
    let mut values = f.to_vec();
    values.remove(j);
    let interpolant = |x: Point<2>| -> f64 {
        sibson_shape_functions(volume_function, &reduced, &x)
            .unwrap()
            .iter()
            .zip(&values)
            .map(|(p, v)| p * v)
            .sum()
    };
    let gradient = Point::<2>::from_fn(|a, _| {
        let e = Point::<2>::from_fn(|b, _| if a == b { step } else { 0.0 });
        (interpolant(points[j] + e) - interpolant(points[j] - e)) / (2.0 * step)
    });
    let left = (dual - gradient) * s.volumes[j];
    let right = s.node_derivatives.get(j, j) * (interpolant(points[j]) - f[j]);
    (left, right)
}

#[test]
fn dual_gradient_and_sibson_gradient_satisfy_prop_3_19() {
    let n = 150;
    let points = halton::<2>(n, 15);
    let h = 2.5 * spacing::<2>(n);
    let mut rng = SplitMix64::new(16);
    let f: Vec<f64> = (0..n).map(|_| rng.next_f64()).collect();
    let sph = SphVolumes::new(h, Kernel::WendlandC2).unwrap();
    let voronoi = VoronoiVolumes::new(&Domain::unit_box()).unwrap();
    let cells = voronoi.cells(&points).unwrap();
    let mut interior_checked = 0;
    for j in (0..n).step_by(10) {
        let (left, right) = prop_3_19_sides(&sph, &points, &f, j, 1e-6 * h);
        assert!(
            (left - right).norm() < 1e-7 * left.norm().max(right.norm()),
            "SPH {j}: {left} vs {right}"
        );
        if cells[j].boundary_length == 0.0 {
            // Sibson values are differences of clipped areas (absolute round-off ~1e-17 on
            // cells of 7e-3), so the step is larger than for SPH and the bound is 1e-6.
            let (left, right) = prop_3_19_sides(&voronoi, &points, &f, j, 1e-5);
            assert!(
                (left - right).norm() < 1e-6 * left.norm().max(right.norm()),
                "Voronoi {j}: {left} vs {right}"
            );
            interior_checked += 1;
        }
    }
    assert!(
        interior_checked >= 3,
        "only {interior_checked} interior Voronoi nodes checked"
    );
}

// ---------------------------------------------------------------------------------------------
// RKHS volumes of order 1 on a polygonal domain (App. E, Def. E.3).

#[test]
fn rkhs_domain_kernel_integrals_match_the_geometry() {
    // Normalised kernels: the full disk gives 1, a straight edge through the centre 1/2, a
    // right-angled corner 1/4 (the boundary-integral form is exact up to Gauss–Legendre).
    let h = 0.2;
    let unit = Domain::<2>::unit_box();
    let rkhs = RkhsDomainVolumes::new(&unit, h, Kernel::WendlandC2).unwrap();
    for (x, expected) in [
        (Point::<2>::new(0.5, 0.5), 1.0),
        (Point::<2>::new(0.5, 0.0), 0.5),
        (Point::<2>::new(1.0, 1.0), 0.25),
        (Point::<2>::new(0.05, 0.93), f64::NAN),
    ] {
        let integral = rkhs.kernel_integral(&x);
        if expected.is_nan() {
            assert!(integral > 0.25 && integral < 1.0, "{x}: {integral}");
        } else {
            assert!(
                (integral - expected).abs() < ROUND_OFF,
                "{x}: {integral} vs {expected}"
            );
        }
    }
    // A hole well inside the support removes its measure times the kernel, and the L-shaped
    // domain's boundary far away changes nothing.
    let polygon = l_shape_with_hole();
    let rkhs = RkhsDomainVolumes::new(&polygon, 0.05, Kernel::WendlandC2).unwrap();
    let far = Point::<2>::new(0.75, 0.25);
    assert!((rkhs.kernel_integral(&far) - 1.0).abs() < ROUND_OFF);
    let fluxes = rkhs.kernel_boundary_flux(&far);
    assert_eq!(fluxes, Point::<2>::zeros());
}

#[test]
fn rkhs_domain_volumes_are_compatible_and_match_finite_differences() {
    let unit = Domain::<2>::unit_box();
    let polygon = l_shape_with_hole();
    for (name, domain) in [("box", &unit), ("L with hole", &polygon)] {
        let n = 120;
        let points = cloud_in(domain, n);
        let h = 2.5 * (domain.measure() / n as f64).sqrt();
        let rkhs = RkhsDomainVolumes::new(domain, h, Kernel::WendlandC2).unwrap();
        let ops = volume_operators(&rkhs, &points).unwrap();
        let total: f64 = ops.volumes.iter().sum();
        assert!(
            (total - domain.measure()).abs() < ROUND_OFF,
            "{name}: V_tot {total}"
        );
        let error = finite_difference_error(&rkhs, &points, 1e-6 * h, 4);
        assert!(error < 1e-7, "{name}: FD {error:e}");
        let face = ops.gradient.values().iter().map(|a| a.norm()).fold(0.0, f64::max);
        let c = column_sum_defect(&ops) / face;
        assert!(c < ROUND_OFF, "{name}: column-sum defect {c:e}");
        let t = translation_defect(&ops);
        assert!(t < ROUND_OFF, "{name}: translation {t:e}");
        let d = duality_residual(&ops, 17);
        assert!(d < ROUND_OFF, "{name}: duality {d:e}");
        let gamma = &ops.boundary;
        let asymmetry = gamma
            .linear_combination(1.0, &gamma.transpose(), -1.0)
            .frobenius_norm()
            / gamma.frobenius_norm();
        assert!(asymmetry < ROUND_OFF, "{name}: Γ asymmetry {asymmetry:e}");
    }
}

#[test]
fn rkhs_domain_sibson_functions_are_the_augmented_rkhs_shape_functions() {
    // Prop. E.3 with the constant block: φ^S(x) = [D⁻¹ (k(x); 1)]_{1..n}; they sum to one
    // (V_tot = |Ω| whatever the node count).
    let domain = Domain::<2>::unit_box();
    let n = 80;
    let points = cloud_in(&domain, n);
    let h = 2.5 * spacing::<2>(n);
    let kernel = Kernel::WendlandC2;
    let rkhs = RkhsDomainVolumes::new(&domain, h, kernel).unwrap();
    let c = kernel.normalisation::<2>(h);
    let w = |y: Point<2>| kernel.profile(y.norm() / h) / c;
    let d = DMatrix::from_fn(n + 1, n + 1, |i, j| match (i < n, j < n) {
        (true, true) => w(points[j] - points[i]),
        (false, false) => 0.0,
        _ => 1.0,
    });
    let lu = d.lu();
    for x in [Point::<2>::new(0.52, 0.47), Point::<2>::new(0.03, 0.9)] {
        let phi = sibson_shape_functions(&rkhs, &points, &x).unwrap();
        let psi = DVector::from_fn(n + 1, |i, _| if i < n { w(x - points[i]) } else { 1.0 });
        let expected = lu.solve(&psi).unwrap();
        let scale = expected.amax();
        for i in 0..n {
            assert!(
                (phi[i] - expected[i]).abs() < 1e-8 * scale,
                "{x} {i}: {} vs {}",
                phi[i],
                expected[i]
            );
        }
        let sum: f64 = phi.iter().sum();
        assert!((sum - 1.0).abs() < 1e-10, "{x}: Σφ = {sum}");
    }
}

/// The seed of a blue-noise cloud is the Halton start it is optimised from: another seed gives
/// another cloud, the same seed the same one.
#[test]
fn blue_noise_follows_its_seed() {
    let domain = Domain::<2>::unit_box();
    let cloud = |skip: u64| {
        let mut params = BlueNoiseParams::default();
        params.halton_skip = skip;
        params.placement.stokes_target = 1.0;
        blue_noise(&domain, 100, &params, &Silent).unwrap().interior.points
    };
    assert_eq!(cloud(7), cloud(7));
    assert_ne!(cloud(0), cloud(7));
}

/// A placement stopped by its step limit above the target is an error naming the Stokes error
/// it reached, the steps and the target; one that reached it passes.
#[test]
fn blue_noise_above_its_target_is_an_error() {
    let domain = Domain::<2>::unit_box();
    let mut params = BlueNoiseParams::default();
    params.placement.stokes_target = 1e-9;
    params.placement.max_iterations = 3;
    let stopped = blue_noise(&domain, 100, &params, &Silent).unwrap();
    assert!(!stopped.info.converged);
    let stokes = stopped.info.stokes_final;
    match stopped.converged(1e-9) {
        Err(meshless::Error::PlacementNotConverged {
            stokes: reported,
            iterations: 3,
            target,
        }) => {
            assert_eq!(reported, stokes);
            assert_eq!(target, 1e-9);
        }
        other => panic!("expected PlacementNotConverged, got {other:?}"),
    }
    params.placement.stokes_target = 1.0;
    params.placement.max_iterations = 100_000;
    let placed = blue_noise(&domain, 100, &params, &Silent).unwrap();
    assert!(placed.converged(1.0).is_ok());
}
