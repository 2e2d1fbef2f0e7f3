//! Bad input refused at the library boundary (issue 16): smoothing lengths (class 2), nodes
//! outside the domain (class 1), requests that cannot fit in memory (class 3), and the typed
//! errors of geometry, neighbours and operators (issue 10 item 4).

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::{Kernel, Weight};
use meshless::mesh::MeshError;
use meshless::neighbors::{neighbor_graph, CellList, NeighborSearch};
use meshless::ops::construction::{build_gradient, GradientKind};
use meshless::ops::mls::{dmls, dmls_singular, fmls, shape_functions};
use meshless::ops::sph::sph_gradient;
use meshless::ops::volumes;
use meshless::{Error, Point};
use std::sync::Arc;

const BAD_LENGTHS: [f64; 5] = [0.0, -0.1, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

fn is_invalid_length(result: Result<impl std::fmt::Debug, Error>, h: f64) -> bool {
    matches!(result, Err(Error::InvalidLength { value, .. }) if value.to_bits() == h.to_bits())
}

#[test]
fn every_constructor_taking_h_refuses_zero_negative_and_nan() {
    let domain = Domain::<2>::unit_box();
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, 60).unwrap();
    let points = &cloud.points;
    let graph = Arc::new(neighbor_graph(points, 0.3, NeighborSearch::CellList).unwrap());
    let v = volumes::uniform(points.len(), 1.0);
    let cells = CellList::new(points, 0.3).unwrap();
    let x = Point::<2>::new(0.5, 0.5);
    for h in BAD_LENGTHS {
        for search in [NeighborSearch::CellList, NeighborSearch::KdTree] {
            assert!(
                is_invalid_length(neighbor_graph(points, h, search), h),
                "{h}"
            );
        }
        assert!(is_invalid_length(CellList::new(points, h), h), "{h}");
        let w = Weight::Regular(Kernel::WendlandC2);
        assert!(
            is_invalid_length(dmls(points, &graph, &v, h, 1, w), h),
            "{h}"
        );
        assert!(is_invalid_length(
            dmls(points, &graph, &v, h, 1, Weight::Singular),
            h
        ));
        let edge = |_: usize, _: usize, _: f64| 1.0;
        assert!(is_invalid_length(
            dmls_singular(points, &graph, &v, h, 1, edge),
            h
        ));
        assert!(is_invalid_length(
            fmls(points, &graph, &v, h, 2, Kernel::WendlandC2),
            h
        ));
        assert!(is_invalid_length(
            shape_functions(&cells, points, &x, h, 1, w),
            h
        ));
        assert!(is_invalid_length(
            sph_gradient(points, &graph, &v, h, Kernel::CubicSpline),
            h
        ));
        for kind in [
            GradientKind::Sph,
            GradientKind::Rsph1,
            GradientKind::Fmls { order: 1 },
        ] {
            let result = build_gradient(kind, Kernel::WendlandC2, points, &graph, &v, h);
            assert!(is_invalid_length(result, h), "{kind:?} {h}");
        }
    }
}

#[test]
fn nodes_slightly_and_far_outside_the_domain_are_named() {
    let square = Domain::<2>::unit_box();
    let tolerance = square.containment_tolerance();
    assert!((tolerance - 1e-9 * 2f64.sqrt()).abs() < 1e-24);
    let inside = vec![
        Point::<2>::new(0.5, 0.5),
        Point::<2>::new(1.0, 0.0),
        Point::<2>::new(1.0 + 0.5 * tolerance, 0.3),
    ];
    square.check_contains(&inside).unwrap();
    for (outside, distance) in [(1.0 + 1e-6, 1e-6), (7.0, 6.0)] {
        let mut points = inside.clone();
        points.push(Point::<2>::new(0.4, outside));
        match square.check_contains(&points).unwrap_err() {
            Error::NodeOutsideDomain {
                node, distance: d, ..
            } => {
                assert_eq!(node, 3);
                assert!((d - distance).abs() <= 1e-15 * outside, "{d} vs {distance}");
            }
            other => panic!("{other:?}"),
        }
    }
    // A corner: the distance is Euclidean, not per coordinate.
    let corner = square.check_contains(&[Point::<2>::new(-3.0, 5.0)]).unwrap_err();
    assert!(
        matches!(corner, Error::NodeOutsideDomain { distance, .. } if (distance - 5.0).abs() < 1e-15)
    );
    assert!(corner.to_string().contains("node 0"), "{corner}");
    // Balls and polygons (a point in the hole is outside).
    let ball = Domain::<3>::new_ball(Point::<3>::zeros(), 2.0).unwrap();
    let error = ball.check_contains(&[Point::<3>::new(0.0, 0.0, 2.5)]).unwrap_err();
    assert!(
        matches!(error, Error::NodeOutsideDomain { distance, .. } if (distance - 0.5).abs() < 1e-15)
    );
    let holed = Domain::polygon(
        vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]],
        vec![vec![[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]]],
    )
    .unwrap();
    let error = holed.check_contains(&[Point::<2>::new(2.0, 1.5)]).unwrap_err();
    assert!(
        matches!(error, Error::NodeOutsideDomain { distance, .. } if (distance - 0.5).abs() < 1e-15)
    );
    holed
        .check_contains(&[Point::<2>::new(0.5, 0.5), Point::<2>::new(1.0, 2.0)])
        .unwrap();
    // Generated clouds and boundary rows are inside.
    let cloud = PointCloud::generate(&holed, CloudKind::Random { seed: 3 }, 300)
        .unwrap()
        .with_boundary_row(&holed, 80)
        .unwrap();
    holed.check_contains(&cloud.points).unwrap();
    cloud.check_inside(&holed).unwrap();
    let nan = holed.check_contains(&[Point::<2>::new(f64::NAN, 1.0)]).unwrap_err();
    assert!(matches!(nan, Error::NonFiniteCoordinate { node: 0, .. }));
}

#[test]
fn geometry_errors_are_typed() {
    let error = Domain::<3>::new_box(Point::<3>::zeros(), Point::<3>::new(1.0, 0.0, 1.0));
    assert_eq!(
        error.unwrap_err(),
        Error::InvalidBox {
            axis: 1,
            lower: 0.0,
            upper: 0.0
        }
    );
    let error = Domain::polygon(vec![[0.0, 0.0], [1.0, 0.0]], vec![]).unwrap_err();
    assert_eq!(
        error,
        Error::PolygonTooFewVertices {
            ring: 0,
            vertices: 2
        }
    );
    let square = vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
    let error = Domain::polygon(
        square.clone(),
        vec![vec![[1.0, 1.0], [2.0, f64::NAN], [1.0, 2.0]]],
    )
    .unwrap_err();
    assert!(matches!(
        error,
        Error::NonFinitePolygonVertex {
            ring: 1,
            vertex: 1,
            ..
        }
    ));
    let error = Domain::polygon(square, vec![vec![[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]]);
    assert_eq!(error.unwrap_err(), Error::ZeroAreaPolygon { ring: 1 });
    let error = Domain::<2>::unit_box().sample_boundary(0).unwrap_err();
    assert!(matches!(
        error,
        Error::InvalidCount {
            value: 0,
            minimum: 1,
            ..
        }
    ));
}

#[test]
fn requests_that_cannot_fit_are_refused_with_the_estimate() {
    // Far above any machine's memory, so the test does not depend on the limit in force.
    let error = PointCloud::generate(
        &Domain::<2>::unit_box(),
        CloudKind::Halton { skip: 0 },
        100_000_000_000,
    )
    .unwrap_err();
    match &error {
        Error::MemoryLimit {
            estimate, limit, ..
        } => {
            assert_eq!(*estimate, 100_000_000_000 * 48);
            assert!(estimate > limit);
        }
        other => panic!("{other:?}"),
    }
    assert!(error.to_string().contains("100000000000 nodes"), "{error}");
    let error = meshless::mesh::structured::triangles(
        Point::<2>::zeros(),
        Point::<2>::new(1.0, 1.0),
        [10_000_000, 10_000_000],
        None,
    )
    .unwrap_err();
    assert!(
        matches!(error, MeshError::Resource(Error::MemoryLimit { .. })),
        "{error:?}"
    );
    let square = meshless::mesh::delaunay::PlanarDomain::Box {
        lower: Point::<2>::zeros(),
        upper: Point::<2>::new(1.0, 1.0),
    };
    let params = meshless::mesh::delaunay::TriangulationParams::with_size(1e-7);
    let error = meshless::mesh::delaunay::triangulate(&square, params).unwrap_err();
    assert!(
        matches!(error, MeshError::Resource(Error::MemoryLimit { .. })),
        "{error:?}"
    );
}

/// The cloud of `meshless operators --kind random --seed SEED --n N --h-factor F`: random
/// interior nodes, the default boundary row, uniform volumes.
fn random_cloud_operators(
    seed: u64,
    n: usize,
    factor: f64,
) -> (PointCloud<2>, Arc<meshless::sparse::Graph>, Vec<f64>, f64) {
    let domain = Domain::<2>::unit_box();
    let interior = PointCloud::generate(&domain, CloudKind::Random { seed }, n).unwrap();
    let spacing = (1.0 / n as f64).sqrt();
    let cloud = interior
        .with_boundary_row(&domain, (4.0 / spacing).round() as usize)
        .unwrap();
    let h = factor * (1.0 / cloud.n_nodes() as f64).sqrt();
    let graph = Arc::new(neighbor_graph(&cloud.points, h, NeighborSearch::CellList).unwrap());
    let v = volumes::uniform(cloud.n_nodes(), 1.0);
    (cloud, graph, v, h)
}

/// Order-2 DMLS and FMLS on random clouds keep their consistency to round-off now that the
/// local problems are solved by pivoted QR of the weighted Vandermonde matrix.
///
/// Measured with `meshless operators --kind random --seed S --n 2000 --h-factor F --gradient
/// fmls --order 2` (relative consistency residuals order 0 / order 2), Cholesky of the moment
/// matrix (main before this change) → QR:
/// - seed 4, F = 2.4: 4.9e-11 / 2.6e-11 → 9.6e-13 / 5.1e-14;
/// - seed 2, F = 2.4: 1.3e-10 / 1.4e-10 → 1.9e-12 / 1.2e-13;
/// - seed 1, F = 2.6: 2.9e-10 / 4.9e-11 → 2.7e-13 / 6.5e-14.
///
/// The bounds asserted (5e-12 order 0, 1e-12 order 2) fail with the former factorisation.
#[test]
fn order_two_least_squares_keep_their_digits_on_random_clouds() {
    use meshless::ops::diagnostics::consistency;
    for (seed, factor) in [(4, 2.4), (2, 2.4), (1, 2.6)] {
        let (cloud, graph, v, h) = random_cloud_operators(seed, 2000, factor);
        let w = Weight::Regular(Kernel::WendlandC2);
        let gradients = [
            ("dmls", dmls(&cloud.points, &graph, &v, h, 2, w).unwrap()),
            (
                "fmls",
                fmls(&cloud.points, &graph, &v, h, 2, Kernel::WendlandC2).unwrap(),
            ),
        ];
        for (name, a) in gradients {
            let c = consistency(&a, &cloud.points, &v, h);
            let order2 = c.order2;
            assert!(
                c.order0 < 5e-12 && order2 < 1e-12,
                "{name} seed {seed}: {c:?}"
            );
        }
        let worst =
            meshless::ops::mls::max_local_condition(&cloud.points, &graph, h, 2, w).unwrap();
        assert!(worst.condition > 1e2 && worst.condition < meshless::ops::basis::CONDITION_LIMIT);
    }
}

#[test]
fn ill_conditioned_stencils_are_refused_with_their_condition_number() {
    // Five nodes almost on a line: the linear basis is of full rank but κ ≈ 1e10.
    let points: Vec<Point<2>> = (0..5)
        .map(|k| Point::<2>::new(0.1 * k as f64, if k == 2 { 1e-11 } else { 0.0 }))
        .collect();
    let graph = Arc::new(neighbor_graph(&points, 1.0, NeighborSearch::CellList).unwrap());
    let v = vec![0.1; 5];
    let w = Weight::Regular(Kernel::WendlandC2);
    match dmls(&points, &graph, &v, 1.0, 1, w).unwrap_err() {
        Error::IllConditionedMoments {
            node,
            neighbours,
            basis_size,
            condition,
            limit,
        } => {
            assert_eq!((node, neighbours, basis_size), (0, 5, 3));
            assert!(condition > limit && limit == meshless::ops::basis::CONDITION_LIMIT);
        }
        other => panic!("{other:?}"),
    }
    let error = fmls(&points, &graph, &v, 1.0, 1, Kernel::WendlandC2).unwrap_err();
    assert!(error.to_string().contains("condition number"), "{error}");
    // Exactly collinear: rank deficient, the former error.
    let line: Vec<Point<2>> = (0..5).map(|k| Point::<2>::new(0.1 * k as f64, 0.0)).collect();
    assert!(matches!(
        dmls(&line, &graph, &v, 1.0, 1, w),
        Err(Error::SingularMomentMatrix { node: 0, .. })
    ));
}

/// Issue 16 class 11: the diagnostics of a triple are bit-identical under 1, 2 and 3 threads
/// (the reductions use `meshless::sum`'s fixed chunks; maxima and per-row sums are
/// order-independent already).
#[test]
fn diagnostics_are_bit_identical_across_thread_counts() {
    use meshless::ops::diagnostics::diagnose;
    use meshless::ops::{boundary, Operators};
    let (cloud, graph, v, h) = random_cloud_operators(9, 12_000, 3.0);
    let reports: Vec<String> = [1, 2, 3]
        .iter()
        .map(|&threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let a = fmls(&cloud.points, &graph, &v, h, 1, Kernel::WendlandC2).unwrap();
                let ops = Operators::new(v.clone(), a, boundary::boundary_row(&cloud));
                format!("{:?}", diagnose(&ops, &cloud.points, h))
            })
        })
        .collect();
    assert_eq!(reports[0], reports[1]);
    assert_eq!(reports[0], reports[2]);
}
