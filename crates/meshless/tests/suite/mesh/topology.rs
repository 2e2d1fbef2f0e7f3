//! Cell-tuple structure: ∂∂ = 0, switches, orientation, boundary (thesis §1.1).

use super::common::*;
use meshless::mesh::{Mesh, Topology};

fn assert_boundary_of_boundary_vanishes<const N: usize>(mesh: &Mesh<N>) {
    let t = mesh.topology();
    for p in 1..t.dimension() {
        let product = t.incidence(p + 1).product_nonzeros(t.incidence(p));
        assert!(
            product.is_empty(),
            "D_{p} D_{} has nonzeros {:?}",
            p + 1,
            &product[..product.len().min(5)]
        );
    }
}

#[test]
fn boundary_of_boundary_vanishes_in_integer_arithmetic() {
    assert_boundary_of_boundary_vanishes(&disk(0.1));
    assert_boundary_of_boundary_vanishes(&jittered_quads(5, 1));
    assert_boundary_of_boundary_vanishes(&jittered_hexes(3, 2));
    assert_boundary_of_boundary_vanishes(&tetrahedra(2, 3));
}

#[test]
fn boundary_of_a_chain_is_its_end_points() {
    // ∂ applied to the sum of all (globally oriented) 1-cells: zero for a closed chain, the two
    // end points with opposite signs for an open one (and the reversed segment gets re-oriented).
    let boundary = |t: &Topology| -> Vec<i64> {
        (0..t.n_vertices())
            .map(|v| {
                (0..t.n_cells())
                    .filter_map(|e| t.incidence(1).orientation(v, e))
                    .map(i64::from)
                    .sum()
            })
            .collect()
    };
    let closed = Topology::from_segments(3, &[[0, 1], [1, 2], [2, 0]]).unwrap();
    assert_eq!(boundary(&closed), vec![0, 0, 0]);
    let open = Topology::from_segments(4, &[[0, 1], [2, 1], [2, 3]]).unwrap();
    assert_eq!(boundary(&open), vec![-1, 0, 0, 1]);
    assert_eq!(open.boundary_faces().collect::<Vec<_>>(), vec![0, 3]);
}

fn check_tuples<const N: usize>(mesh: &Mesh<N>, tuples_per_cell: usize) {
    let t = mesh.topology();
    let d = t.dimension();
    let tuples = t.tuples();
    assert_eq!(tuples.len(), tuples_per_cell * t.n_cells());
    for tuple in &tuples {
        for p in 0..=d {
            match t.switch(tuple, p) {
                Some(s) => {
                    assert_ne!(s, *tuple);
                    assert_eq!(t.switch(&s, p), Some(*tuple), "switch_{p} is an involution");
                    // Def. 1.10: o_d flips under every switch, including switch_d (global orientation).
                    assert_eq!(
                        t.tuple_orientation(&s, d),
                        -t.tuple_orientation(tuple, d),
                        "switch_{p} flips o_d"
                    );
                    for q in 0..=d {
                        if q != p {
                            assert_eq!(s.cell(q), tuple.cell(q));
                        }
                    }
                }
                None => {
                    assert_eq!(p, d, "only switch_d is undefined");
                    assert!(t.is_boundary_face(tuple.cell(d - 1)));
                }
            }
        }
    }
}

#[test]
fn switches_are_involutions_that_flip_the_orientation() {
    check_tuples(&disk(0.15), 6);
    check_tuples(&jittered_quads(4, 5), 8);
    check_tuples(&jittered_hexes(2, 6), 48);
    check_tuples(&tetrahedra(2, 7), 24);
}

#[test]
fn interior_faces_have_opposite_orientations_and_boundary_is_detected() {
    let n = 6;
    let mesh = jittered_quads(n, 8);
    let t = mesh.topology();
    let mut n_boundary = 0;
    for f in 0..t.n_faces() {
        let cells: Vec<_> = t.face_cells(f).collect();
        match cells.as_slice() {
            [(_, a), (_, b)] => assert_eq!(*a, -*b),
            [(_, o)] => {
                n_boundary += 1;
                assert_eq!(*o, 1, "boundary faces are positively oriented (outward)");
            }
            other => panic!("face {f} has cells {other:?}"),
        }
    }
    assert_eq!(n_boundary, 4 * n);
    let boundary_vertices = t.boundary_cells(0).iter().filter(|&&b| b).count();
    assert_eq!(boundary_vertices, 4 * n);
    let hexes = jittered_hexes(3, 9);
    assert_eq!(hexes.topology().boundary_faces().count(), 6 * 9);
    assert_eq!(
        hexes.topology().boundary_cells(1).iter().filter(|&&b| b).count(),
        6 * 24 - 12 * 3
    );
}

#[test]
fn euler_characteristic_of_a_disk_and_a_ball_is_one() {
    let chi2 = |m: &Mesh<2>| {
        let t = m.topology();
        t.n_vertices() as i64 - t.n_cells_of_dimension(1) as i64 + t.n_cells() as i64
    };
    assert_eq!(chi2(&disk(0.07)), 1);
    let ring = meshless::mesh::delaunay::triangulate(
        &meshless::mesh::delaunay::PlanarDomain::Polygon {
            outer: vec![p2(0.0, 0.0), p2(1.0, 0.0), p2(1.0, 1.0), p2(0.0, 1.0)],
            holes: vec![vec![p2(0.3, 0.3), p2(0.6, 0.3), p2(0.6, 0.6), p2(0.3, 0.6)]],
        },
        meshless::mesh::delaunay::TriangulationParams::with_size(0.1),
    )
    .unwrap();
    assert_eq!(chi2(&ring), 0, "an annulus");
    let h = jittered_hexes(3, 10);
    let t = h.topology();
    let chi3 = t.n_vertices() as i64 - t.n_cells_of_dimension(1) as i64
        + t.n_cells_of_dimension(2) as i64
        - t.n_cells() as i64;
    assert_eq!(chi3, 1);
}

#[test]
fn a_closed_surface_in_r3_is_oriented_without_boundary() {
    // The surface of a cube as six quadrilaterals with arbitrary cycle directions: the
    // orientation is propagated, every edge is interior, and the vector areas cancel.
    let v: Vec<_> = (0..8)
        .map(|i| p3((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
        .collect();
    let faces = [
        [0, 1, 3, 2],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 3, 7, 5],
    ];
    let topology = Topology::from_polygons(8, &faces).unwrap();
    assert_eq!(topology.boundary_faces().count(), 0);
    let mesh = Mesh::new(v, topology).unwrap();
    assert!(
        (mesh.volume() - 6.0).abs() < 1e-14,
        "surface area {}",
        mesh.volume()
    );
    let g = mesh.geometry();
    let mut total = nalgebra::Vector3::zeros();
    for c in 0..6 {
        let (x, y, z) = (
            g.moments(2, c).volume[0],
            g.moments(2, c).volume[1],
            g.moments(2, c).volume[2],
        );
        total += nalgebra::Vector3::new(z, -y, x);
    }
    assert!(
        total.norm() < 1e-14,
        "a closed oriented surface has zero total vector area"
    );
    check_tuples(&mesh, 8);
}
