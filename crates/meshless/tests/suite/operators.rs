//! Identities of the operator constructions (thesis Ch. 2, App. D), in 2-D and 3-D.
//!
//! Tolerances: "round-off" means 1e-12 relative for first-order quantities (a few hundred
//! flops per entry on O(1) scaled data) and 1e-11 for second-order ones (the quadratic moment
//! matrix has a condition number near 1e3 on these stencils).

use meshless::cloud::{CloudKind, PointCloud, SplitMix64};
use meshless::geometry::Domain;
use meshless::kernel::{Kernel, Weight};
use meshless::neighbors::{neighbor_graph, CellList, NeighborSearch};
use meshless::ops::diagnostics::{consistency, diagnose};
use meshless::ops::mls::{dmls, dmls_singular, fmls, shape_functions};
use meshless::ops::sph::{renormalise_order0, renormalise_order1, sph_gradient};
use meshless::ops::{boundary, volumes, Operators};
use meshless::sparse::{Graph, VecCsr};
use meshless::{Error, Point};
use proptest::prelude::*;
use std::sync::Arc;

struct Setup<const D: usize> {
    cloud: PointCloud<D>,
    graph: Arc<Graph>,
    volumes: Vec<f64>,
    h: f64,
}

/// Halton nodes in the unit box plus a boundary row, `h = factor (|Ω|/n)^{1/D}`.
fn setup<const D: usize>(n: usize, factor: f64, skip: u64) -> Setup<D> {
    let domain = Domain::<D>::unit_box();
    let spacing = (1.0 / n as f64).powf(1.0 / D as f64);
    let n_boundary = (domain.boundary_measure() / spacing.powi(D as i32 - 1)).round() as usize;
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip }, n)
        .unwrap()
        .with_boundary_row(&domain, n_boundary)
        .unwrap();
    let n_total = cloud.n_nodes();
    let h = factor * (1.0 / n_total as f64).powf(1.0 / D as f64);
    let graph = Arc::new(neighbor_graph(&cloud.points, h, NeighborSearch::CellList).unwrap());
    let volumes = volumes::uniform(n_total, 1.0);
    Setup {
        cloud,
        graph,
        volumes,
        h,
    }
}

/// All linearly consistent constructions on one setup.
/// Every first-order gradient construction (some of order 2), or the error it reports.
fn try_first_order_gradients<const D: usize>(
    s: &Setup<D>,
) -> Vec<(&'static str, Result<VecCsr<D>, Error>)> {
    let points = &s.cloud.points;
    let sph = sph_gradient(points, &s.graph, &s.volumes, s.h, Kernel::WendlandC2).unwrap();
    vec![
        ("rsph1", renormalise_order1(&sph, points, &s.volumes)),
        (
            "dmls1",
            dmls(points, &s.graph, &s.volumes, s.h, 1, Weight::default()),
        ),
        (
            "dmls1-singular",
            dmls(points, &s.graph, &s.volumes, s.h, 1, Weight::Singular),
        ),
        (
            "fmls1",
            fmls(points, &s.graph, &s.volumes, s.h, 1, Kernel::WendlandC2),
        ),
        (
            "dmls2",
            dmls(points, &s.graph, &s.volumes, s.h, 2, Weight::default()),
        ),
        (
            "dmls2-singular",
            dmls(points, &s.graph, &s.volumes, s.h, 2, Weight::Singular),
        ),
        (
            "fmls2",
            fmls(points, &s.graph, &s.volumes, s.h, 2, Kernel::WendlandC2),
        ),
    ]
}

fn first_order_gradients<const D: usize>(s: &Setup<D>) -> Vec<(&'static str, VecCsr<D>)> {
    try_first_order_gradients(s)
        .into_iter()
        .map(|(name, a)| (name, a.unwrap_or_else(|e| panic!("{name}: {e}"))))
        .collect()
}

fn check_first_order<const D: usize>(n: usize, factor: f64) {
    let s = setup::<D>(n, factor, 0);
    for (name, a) in first_order_gradients(&s) {
        let c = consistency(&a, &s.cloud.points, &s.volumes, s.h);
        assert!(c.order0 < 1e-12 && c.order1 < 1e-12, "{D}-D {name}: {c:?}");
        if name.ends_with('2') || name.ends_with("2-singular") {
            assert!(c.order2 < 1e-11, "{D}-D {name}: {c:?}");
        } else {
            assert!(
                c.order2 > 1e-4,
                "{D}-D {name} is not second-order consistent: {c:?}"
            );
        }
    }
}

#[test]
fn linear_and_quadratic_exactness_2d() {
    check_first_order::<2>(600, 3.2);
}

#[test]
fn linear_and_quadratic_exactness_3d() {
    check_first_order::<3>(1500, 3.0);
}

#[test]
fn exactness_on_actual_fields() {
    // The residual norms above, restated as reproduction of f(x) = 1 + 2x − 3y + xy − y².
    let s = setup::<2>(500, 3.2, 11);
    let points = &s.cloud.points;
    let f: Vec<f64> = points
        .iter()
        .map(|p| 1.0 + 2.0 * p.x - 3.0 * p.y + p.x * p.y - p.y * p.y)
        .collect();
    let exact = |p: &Point<2>| Point::<2>::new(2.0 + p.y, -3.0 + p.x - 2.0 * p.y);
    let a = dmls(points, &s.graph, &s.volumes, s.h, 2, Weight::default()).unwrap();
    let ops = Operators::new(s.volumes.clone(), a, boundary::boundary_row(&s.cloud));
    for (g, p) in ops.gradient_of(&f).iter().zip(points) {
        assert!((g - exact(p)).norm() < 1e-10, "{g} vs {}", exact(p));
    }
}

#[test]
fn renormalisation_order0_annihilates_constants() {
    fn check<const D: usize>(n: usize) {
        let s = setup::<D>(n, 2.5, 3);
        let sph = sph_gradient(
            &s.cloud.points,
            &s.graph,
            &s.volumes,
            s.h,
            Kernel::CubicSpline,
        )
        .unwrap();
        let before = consistency(&sph, &s.cloud.points, &s.volumes, s.h);
        assert!(
            before.order0 > 1e-3,
            "SPH is not zeroth-order consistent on Halton clouds"
        );
        let r0 = renormalise_order0(&sph).unwrap();
        let after = consistency(&r0, &s.cloud.points, &s.volumes, s.h);
        assert!(after.order0 < 1e-13, "{after:?}");
        assert!(r0.row_sums().iter().all(|r| r.norm() < 1e-12 * s.volumes[0] / s.h));
    }
    check::<2>(400);
    check::<3>(800);
}

#[test]
fn sph_gradient_is_skew_symmetric_and_self_dual_without_boundary() {
    let s = setup::<2>(400, 2.3, 5);
    let sph = sph_gradient(
        &s.cloud.points,
        &s.graph,
        &s.volumes,
        s.h,
        Kernel::WendlandC2,
    )
    .unwrap();
    let t = sph.transpose();
    let scale = sph.frobenius_norm();
    assert!(sph.linear_combination(1.0, &t, 1.0).frobenius_norm() < 1e-15 * scale);
    let ops = Operators::new(s.volumes.clone(), sph, VecCsr::zeros(s.cloud.n_nodes()));
    assert!(diagnose(&ops, &s.cloud.points, s.h).symmetry_defect < 1e-15);
}

#[test]
fn rsph1_equals_singular_linear_dmls_with_sph_edge_weights() {
    // Remark D.16: w_ij = V_j W'(r/h) / (c_D h r); c_D and the sign cancel, and the fit needs
    // positive weights, so the test passes −w_ij.
    fn check<const D: usize>(n: usize) {
        let s = setup::<D>(n, 2.6, 7);
        let kernel = Kernel::WendlandC2;
        let points = &s.cloud.points;
        let sph = sph_gradient(points, &s.graph, &s.volumes, s.h, kernel).unwrap();
        let r1 = renormalise_order1(&sph, points, &s.volumes).unwrap();
        let c = kernel.normalisation::<D>(s.h);
        let v = &s.volumes;
        let h = s.h;
        let singular = dmls_singular(points, &s.graph, v, h, 1, |_, j, q| {
            -v[j] * kernel.derivative(q) / (c * h * q * h)
        })
        .unwrap();
        let difference = r1.linear_combination(1.0, &singular, -1.0).frobenius_norm();
        assert!(difference < 1e-13 * r1.frobenius_norm(), "{difference}");
    }
    check::<2>(300);
    check::<3>(600);
}

fn random_fields<const D: usize>(n: usize, seed: u64) -> (Vec<f64>, Vec<Point<D>>) {
    let mut rng = SplitMix64::new(seed);
    let f = (0..n).map(|_| rng.next_f64() - 0.5).collect();
    let u = (0..n).map(|_| Point::from_fn(|_, _| rng.next_f64() - 0.5)).collect();
    (f, u)
}

/// `∫ f ∇·u + u·∇*f − ∮ f u`, relative to the largest term.
fn duality_residual<const D: usize>(ops: &Operators<D>, f: &[f64], u: &[Point<D>]) -> f64 {
    let div = ops.divergence_of(u);
    let dual = ops.dual_gradient_of(f);
    let volume_term: f64 = (0..f.len()).map(|i| ops.volumes[i] * f[i] * div[i]).sum();
    let dual_term: f64 = (0..f.len()).map(|i| ops.volumes[i] * u[i].dot(&dual[i])).sum();
    let boundary_term = ops.boundary_integral(f, u);
    let scale = volume_term.abs().max(dual_term.abs()).max(boundary_term.abs());
    (volume_term + dual_term - boundary_term).abs() / scale
}

#[test]
fn duality_holds_for_every_construction() {
    fn check<const D: usize>(n: usize) {
        let s = setup::<D>(n, 2.8, 1);
        let (f, u) = random_fields::<D>(s.cloud.n_nodes(), 42);
        for (name, a) in first_order_gradients(&s) {
            let ops = Operators::new(s.volumes.clone(), a, boundary::boundary_row(&s.cloud));
            let r = duality_residual(&ops, &f, &u);
            assert!(r < 1e-12, "{D}-D {name}: {r}");
        }
    }
    check::<2>(400);
    check::<3>(900);
}

#[test]
fn mls_reproduces_its_basis_at_arbitrary_points() {
    let s = setup::<2>(500, 3.4, 2);
    let points = &s.cloud.points;
    let cells = CellList::new(points, s.h).unwrap();
    let quadratic =
        |p: &Point<2>| 0.3 - p.x + 2.0 * p.y + 0.5 * p.x * p.x - p.x * p.y + 1.5 * p.y * p.y;
    let gradient = |p: &Point<2>| Point::<2>::new(-1.0 + p.x - p.y, 2.0 - p.x + 3.0 * p.y);
    let affine = |p: &Point<2>| 0.3 - p.x + 2.0 * p.y;
    let mut rng = SplitMix64::new(9);
    for _ in 0..200 {
        let x = Point::<2>::new(rng.next_f64(), rng.next_f64());
        for (order, f) in [
            (0usize, &(|_: &Point<2>| 1.0) as &dyn Fn(&Point<2>) -> f64),
            (1, &affine),
            (2, &quadratic),
        ] {
            let phi = shape_functions(&cells, points, &x, s.h, order, Weight::default()).unwrap();
            let value: f64 = phi
                .nodes
                .iter()
                .zip(&phi.values)
                .map(|(&j, v)| v * f(&points[j]))
                .sum();
            assert!(
                (value - f(&x)).abs() < 1e-11,
                "order {order}: {value} vs {}",
                f(&x)
            );
            if order == 0 {
                assert!(
                    phi.values.iter().all(|&v| v >= 0.0),
                    "Shepard functions are positive"
                );
            }
            if order == 2 {
                let g: Point<2> = phi
                    .nodes
                    .iter()
                    .zip(&phi.gradients)
                    .map(|(&j, d)| d * quadratic(&points[j]))
                    .sum();
                assert!((g - gradient(&x)).norm() < 1e-9, "{g} vs {}", gradient(&x));
            }
        }
    }
}

#[test]
fn mls_gradients_match_finite_differences() {
    let s = setup::<3>(700, 3.0, 4);
    let points = &s.cloud.points;
    let cells = CellList::new(points, s.h).unwrap();
    let x = Point::<3>::new(0.41, 0.53, 0.37);
    let step = 1e-6;
    for (order, weight) in [
        (1, Weight::default()),
        (2, Weight::Regular(Kernel::WendlandC4)),
        (1, Weight::Singular),
    ] {
        let phi = shape_functions(&cells, points, &x, s.h, order, weight).unwrap();
        for a in 0..3 {
            let mut e = Point::<3>::zeros();
            e[a] = step;
            let plus = shape_functions(&cells, points, &(x + e), s.h, order, weight).unwrap();
            let minus = shape_functions(&cells, points, &(x - e), s.h, order, weight).unwrap();
            assert_eq!(
                plus.nodes, phi.nodes,
                "the stencil must not change over the step"
            );
            for k in 0..phi.nodes.len() {
                let fd = (plus.values[k] - minus.values[k]) / (2.0 * step);
                let analytic = phi.gradients[k][a];
                assert!(
                    (fd - analytic).abs() <= 1e-6 * (1.0 + analytic.abs()),
                    "{fd} vs {analytic}"
                );
            }
        }
    }
}

#[test]
fn singular_weights_give_the_delta_property() {
    let s = setup::<2>(300, 3.0, 6);
    let points = &s.cloud.points;
    let cells = CellList::new(points, s.h).unwrap();
    for node in [0, 17, 150, points.len() - 1] {
        let phi = shape_functions(&cells, points, &points[node], s.h, 1, Weight::Singular).unwrap();
        for (&j, &v) in phi.nodes.iter().zip(&phi.values) {
            assert_eq!(v, if j == node { 1.0 } else { 0.0 });
        }
    }
    // Near a node the singular MLS approaches the delta function continuously.
    let x = points[17] + Point::<2>::new(1e-7, 0.0);
    let phi = shape_functions(&cells, points, &x, s.h, 1, Weight::Singular).unwrap();
    let k = phi.nodes.iter().position(|&j| j == 17).unwrap();
    assert!((phi.values[k] - 1.0).abs() < 1e-5);
}

#[test]
fn too_small_a_support_names_the_node() {
    let s = setup::<2>(400, 0.9, 0);
    let err = dmls(
        &s.cloud.points,
        &s.graph,
        &s.volumes,
        s.h,
        1,
        Weight::default(),
    )
    .unwrap_err();
    match err {
        Error::SingularMomentMatrix {
            node,
            neighbours,
            basis_size,
        } => {
            assert_eq!(s.graph.row(node).len(), neighbours);
            assert_eq!(basis_size, 3);
            let message = err.to_string();
            assert!(
                message.contains(&format!("node {node}"))
                    && message.contains("increase the smoothing length")
            );
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(matches!(
        dmls(
            &s.cloud.points,
            &s.graph,
            &s.volumes,
            s.h,
            3,
            Weight::default()
        ),
        Err(Error::Unsupported(_))
    ));
}

#[test]
fn prop_2_3_projection_restores_the_integral_conditions() {
    // A ball's Fibonacci boundary row only approximately satisfies Prop. 2.3; projection fixes it.
    let domain = Domain::<3>::new_ball(Point::<3>::new(0.5, 0.5, 0.5), 0.4).unwrap();
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, 800)
        .unwrap()
        .with_boundary_row(&domain, 300)
        .unwrap();
    let n = cloud.n_nodes();
    let v = volumes::uniform(n, domain.measure());
    let mut gamma = boundary::boundary_row(&cloud);
    let ops = Operators::new(v.clone(), VecCsr::zeros(n), gamma.clone());
    let before = diagnose(&ops, &cloud.points, 0.1).prop_2_3;
    assert!(before.moment > 1e-4, "{before:?}");
    boundary::project_onto_prop_2_3(&mut gamma, &cloud.points, v.iter().sum()).unwrap();
    let ops = Operators::new(v, VecCsr::zeros(n), gamma);
    let after = diagnose(&ops, &cloud.points, 0.1).prop_2_3;
    assert!(after.flux < 1e-13 && after.moment < 1e-13, "{after:?}");
}

#[test]
fn sph_volumes_are_positive_and_near_the_cell_size() {
    let s = setup::<2>(900, 2.26, 0);
    let v = volumes::sph(&s.cloud.points, &s.graph, s.h, Kernel::WendlandC2, None);
    let uniform = 1.0 / s.cloud.n_nodes() as f64;
    let interior_mean: f64 = v[..900].iter().sum::<f64>() / 900.0;
    assert!(v.iter().all(|&x| x > 0.0));
    assert!(
        (interior_mean / uniform - 1.0).abs() < 0.1,
        "{}",
        interior_mean / uniform
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Random clouds: every first-order construction is exact on affine fields and dual to its
    /// boundary operator, whatever the cloud.
    #[test]
    fn identities_hold_on_random_clouds(seed in 0u64..10_000, n in 80usize..300, factor in 3.0f64..4.0) {
        let domain = Domain::<2>::unit_box();
        let cloud = PointCloud::generate(&domain, CloudKind::Random { seed }, n).unwrap()
            .with_boundary_row(&domain, 40).unwrap();
        let h = factor * (1.0 / cloud.n_nodes() as f64).sqrt();
        let graph = Arc::new(neighbor_graph(&cloud.points, h, NeighborSearch::CellList).unwrap());
        let v = volumes::uniform(cloud.n_nodes(), 1.0);
        let s = Setup { cloud, graph, volumes: v, h };
        let (f, u) = random_fields::<2>(s.cloud.n_nodes(), seed);
        for (name, a) in try_first_order_gradients(&s) {
            // A random cloud may leave a node too few (or degenerate) neighbours for the 6-term
            // quadratic basis; the construction must then say so, with its neighbour count.
            let a = match a {
                Ok(a) => a,
                // (5 functions for the singular-weight quadratic basis, 6 for the complete one.)
                Err(Error::SingularMomentMatrix { node, neighbours, basis_size: 5 | 6 }
                    | Error::IllConditionedMoments { node, neighbours, basis_size: 5 | 6, .. })
                    if name.contains('2') =>
                {
                    prop_assert_eq!(neighbours, s.graph.row(node).len());
                    continue;
                }
                Err(e) => return Err(TestCaseError::fail(format!("{name}: {e}"))),
            };
            let c = consistency(&a, &s.cloud.points, &s.volumes, s.h);
            // Random clouds have clumps; the scaled moment matrices stay below 1e8 in condition.
            prop_assert!(c.order1 < 1e-9, "{} {:?}", name, c);
            let ops = Operators::new(s.volumes.clone(), a, boundary::boundary_row(&s.cloud));
            prop_assert!(duality_residual(&ops, &f, &u) < 1e-11);
        }
    }
}

#[test]
fn lean_diagnostics_agree_with_the_materialised_dual() {
    // dual_consistency and symmetry_defect avoid forming A*; compare with the explicit dual.
    use meshless::ops::diagnostics::{dual_consistency, symmetry_defect};
    let s = setup::<2>(300, 2.8, 8);
    let points = &s.cloud.points;
    let a = fmls(points, &s.graph, &s.volumes, s.h, 1, Kernel::WendlandC2).unwrap();
    let ops = Operators::new(s.volumes.clone(), a, boundary::boundary_row(&s.cloud));
    let dual = ops.dual_gradient();
    let explicit = consistency(&dual, points, &s.volumes, s.h);
    let lean = dual_consistency(&ops, points, s.h);
    assert!((lean.order0 - explicit.order0).abs() <= 1e-12 * explicit.order0.max(1.0));
    assert!((lean.order1 - explicit.order1).abs() <= 1e-12 * explicit.order1.max(1.0));
    let difference = ops.gradient.linear_combination(1.0, &dual, -1.0).frobenius_norm();
    let expected = difference / ops.gradient.frobenius_norm();
    assert!(
        (symmetry_defect(&ops) - expected).abs() < 1e-13 * expected,
        "{expected}"
    );
    assert!(expected > 1e-3, "FMLS with a boundary row is not symmetric");
}

#[test]
fn a_random_node_too_isolated_for_quadratics_is_named() {
    // The random cloud that once broke `identities_hold_on_random_clouds`: one node's 7
    // supports (itself included) leave the 6-term quadratic moment matrix singular. Order 2
    // says so, naming the node and its neighbour count; order 1 is unaffected.
    let domain = Domain::<2>::unit_box();
    let cloud = PointCloud::generate(&domain, CloudKind::Random { seed: 2351 }, 86)
        .unwrap()
        .with_boundary_row(&domain, 40)
        .unwrap();
    let h = 3.0 * (1.0 / cloud.n_nodes() as f64).sqrt();
    let graph = Arc::new(neighbor_graph(&cloud.points, h, NeighborSearch::CellList).unwrap());
    let v = volumes::uniform(cloud.n_nodes(), 1.0);
    match dmls(&cloud.points, &graph, &v, h, 2, Weight::default()) {
        Err(Error::SingularMomentMatrix {
            node,
            neighbours,
            basis_size,
        }) => {
            assert_eq!((neighbours, basis_size), (graph.row(node).len(), 6));
        }
        other => panic!(
            "expected a singular moment matrix, got {:?}",
            other.map(|_| ())
        ),
    }
    assert!(dmls(&cloud.points, &graph, &v, h, 1, Weight::default()).is_ok());
}
