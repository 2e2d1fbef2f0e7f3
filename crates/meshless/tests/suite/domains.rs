//! Geometric identities of the domains and cracks: signed distance, the crossing of a segment
//! with `∂Ω` (thesis eq. 4.39) and its outward normal, and the segment–crack crossing.

use meshless::cloud::SplitMix64;
use meshless::geometry::{BallHoles, Crack, Domain};
use meshless::Point;

fn domains_2d() -> Vec<Domain<2>> {
    vec![
        Domain::new_box(Point::<2>::new(0.0, 0.0), Point::<2>::new(2.0, 1.0)).unwrap(),
        Domain::new_ball(Point::<2>::new(0.5, 0.5), 0.4).unwrap(),
        Domain::polygon(
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.5, 1.4], [0.0, 1.0]],
            vec![vec![[0.3, 0.3], [0.7, 0.3], [0.7, 0.6], [0.3, 0.6]]],
        )
        .unwrap(),
        // The annulus B(0, 1) ∖ B(0.1 e_x, 0.4).
        Domain::BallHoles(
            BallHoles::new(
                Domain::new_ball(Point::<2>::zeros(), 1.0).unwrap(),
                vec![(Point::<2>::new(0.1, 0.0), 0.4)],
            )
            .unwrap(),
        ),
    ]
}

fn domains_3d() -> Vec<Domain<3>> {
    vec![
        Domain::new_box(Point::<3>::zeros(), Point::<3>::new(1.0, 2.0, 0.5)).unwrap(),
        Domain::new_ball(Point::<3>::repeat(0.5), 0.4).unwrap(),
        // A box with two spherical holes, and the thick-walled sphere of the Lamé problem.
        Domain::BallHoles(
            BallHoles::new(
                Domain::new_box(Point::<3>::zeros(), Point::<3>::new(2.0, 1.0, 1.0)).unwrap(),
                vec![
                    (Point::<3>::new(0.5, 0.5, 0.5), 0.3),
                    (Point::<3>::new(1.4, 0.5, 0.4), 0.25),
                ],
            )
            .unwrap(),
        ),
        Domain::BallHoles(
            BallHoles::new(
                Domain::new_ball(Point::<3>::zeros(), 1.0).unwrap(),
                vec![(Point::<3>::zeros(), 0.5)],
            )
            .unwrap(),
        ),
    ]
}

/// Random points of the bounding box grown by a quarter on each side.
fn samples<const D: usize>(domain: &Domain<D>, n: usize, seed: u64) -> Vec<Point<D>> {
    let (lower, upper) = domain.bounding_box();
    let (lower, upper) = (
        lower - (upper - lower) * 0.25,
        upper + (upper - lower) * 0.25,
    );
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| Point::from_fn(|a, _| lower[a] + rng.next_f64() * (upper[a] - lower[a])))
        .collect()
}

/// The sign of the signed distance is membership, its magnitude outside is the distance to
/// the closed domain, and it is 1-Lipschitz.
fn check_signed_distance<const D: usize>(domain: &Domain<D>) {
    let points = samples(domain, 2000, 1);
    for pair in points.windows(2) {
        let (x, y) = (&pair[0], &pair[1]);
        let d = domain.signed_distance(x);
        assert_eq!(d <= 0.0, domain.contains(x), "{domain:?} at {x:?}: {d}");
        if d > 0.0 {
            assert!((d - domain.distance_outside(x)).abs() < 1e-14);
        }
        let lipschitz = (d - domain.signed_distance(y)).abs() / (x - y).norm();
        assert!(lipschitz <= 1.0 + 1e-12, "{domain:?}: {lipschitz}");
    }
}

/// From every inside point to every outside point the crossing lies on `∂Ω` (zero signed
/// distance to round-off) and its normal is a unit vector pointing out (a small step along it
/// leaves `Ω`, a small step against it enters).
fn check_crossings<const D: usize>(domain: &Domain<D>) {
    let points = samples(domain, 600, 2);
    let (inside, outside): (Vec<_>, Vec<_>) = points.iter().partition(|x| domain.contains(x));
    assert!(inside.len() > 20 && outside.len() > 20);
    let scale = {
        let (lower, upper) = domain.bounding_box();
        (upper - lower).norm()
    };
    let mut crossings = 0;
    for p in inside.iter().take(40) {
        for q in outside.iter().take(40) {
            let (t, normal) = domain
                .boundary_crossing(p, q, 0.0)
                .unwrap_or_else(|| panic!("{domain:?}: no crossing from {p:?} to {q:?}"));
            assert!((0.0..=1.0).contains(&t));
            let x = *p + (*q - *p) * t;
            assert!(
                domain.signed_distance(&x).abs() < 1e-12 * scale,
                "{domain:?} at {x:?}"
            );
            assert!((normal.norm() - 1.0).abs() < 1e-14);
            let step = 1e-7 * scale;
            assert!(
                !domain.contains(&(x + normal * step)),
                "{domain:?}: n at {x:?} points in"
            );
            assert!(
                domain.contains(&(x - normal * step)),
                "{domain:?}: n at {x:?} points out"
            );
            crossings += 1;
        }
    }
    assert!(crossings > 100);
}

#[test]
fn signed_distances_give_membership_and_distance_in_2d_and_3d() {
    domains_2d().iter().for_each(check_signed_distance);
    domains_3d().iter().for_each(check_signed_distance);
}

#[test]
fn segment_crossings_lie_on_the_boundary_with_outward_unit_normals() {
    domains_2d().iter().for_each(check_crossings);
    domains_3d().iter().for_each(check_crossings);
}

#[test]
fn a_segment_inside_a_convex_domain_does_not_cross_its_boundary() {
    let disk = Domain::new_ball(Point::<2>::new(0.0, 0.0), 1.0).unwrap();
    let crossing =
        disk.boundary_crossing(&Point::<2>::new(-0.5, 0.0), &Point::<2>::new(0.5, 0.2), 0.0);
    assert_eq!(crossing, None);
    // The closed form on a circle: from the centre along x the crossing is at t = r / |q − p|.
    let (t, n) = disk
        .boundary_crossing(&Point::<2>::zeros(), &Point::<2>::new(4.0, 0.0), 0.0)
        .unwrap();
    assert!((t - 0.25).abs() < 1e-15 && (n - Point::<2>::new(1.0, 0.0)).norm() < 1e-15);
}

#[test]
fn cracks_must_lie_in_the_domain_and_their_crossings_lie_on_them() {
    let square = Domain::new_box(Point::<2>::zeros(), Point::<2>::repeat(1.0)).unwrap();
    let p = |x, y| Point::<2>::new(x, y);
    let crack = Crack::new(0, p(0.0, 0.5), p(0.6, 0.5), &square).unwrap();
    let t = crack.crossing(&p(0.3, 0.2), &p(0.3, 0.8)).unwrap();
    assert!((t - 0.5).abs() < 1e-15);
    assert_eq!(
        crack.crossing(&p(0.8, 0.2), &p(0.8, 0.8)),
        None,
        "past the tip"
    );
    assert!((crack.normal() - p(0.0, -1.0)).norm() < 1e-15);
    for (start, end) in [(p(0.5, 0.5), p(1.5, 0.5)), (p(0.5, 0.5), p(0.5, 0.5))] {
        match Crack::new(3, start, end, &square) {
            Err(meshless::Error::CrackOutsideDomain { crack, .. }) => assert_eq!(crack, 3),
            other => panic!("{other:?}"),
        }
    }
    let holed = Domain::polygon(
        vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        vec![vec![[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]]],
    )
    .unwrap();
    match Crack::new(0, p(0.1, 0.5), p(0.9, 0.5), &holed) {
        Err(meshless::Error::CrackOutsideDomain { position, .. }) => {
            assert!((position[0] - 0.4).abs() < 1e-12, "{position:?}")
        }
        other => panic!("{other:?}"),
    }
}
