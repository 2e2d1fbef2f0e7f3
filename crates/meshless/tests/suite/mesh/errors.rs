//! Every data-dependent failure has a clear error naming the culprit.

use super::common::*;
use meshless::mesh::{Mesh, MeshError, Topology};

#[test]
fn a_face_shared_by_three_cells_is_non_manifold() {
    let error = Topology::from_polygons(5, &[[0, 1, 2], [1, 0, 3], [0, 1, 4]]).unwrap_err();
    match &error {
        MeshError::NonManifoldFace { vertices, cells } => {
            assert_eq!(vertices, &vec![0, 1]);
            assert_eq!(cells, &vec![0, 1, 2]);
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(
        error.to_string().contains("shared by cells [0, 1, 2]"),
        "{error}"
    );
    // The same in 3-D: three tetrahedra on one triangle.
    let error =
        Topology::from_tetrahedra(6, &[[0, 1, 2, 3], [0, 1, 2, 4], [0, 1, 2, 5]]).unwrap_err();
    assert!(
        matches!(error, MeshError::NonManifoldFace { ref cells, .. } if cells == &vec![0, 1, 2]),
        "{error}"
    );
}

#[test]
fn a_mobius_strip_cannot_be_oriented() {
    // Four quadrilaterals around a loop, the last one glued with a half twist.
    let n = 4;
    let mut vertices = Vec::new();
    for i in 0..n {
        let a = std::f64::consts::TAU * i as f64 / n as f64;
        let (c, s) = (a.cos(), a.sin());
        vertices.push(p3(2.0 * c, 2.0 * s, -0.5));
        vertices.push(p3(2.0 * c, 2.0 * s, 0.5));
    }
    let mut quads: Vec<[usize; 4]> =
        (0..n - 1).map(|i| [2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1]).collect();
    quads.push([2 * (n - 1), 1, 0, 2 * (n - 1) + 1]);
    let error = Topology::from_polygons(vertices.len(), &quads).unwrap_err();
    assert!(
        matches!(error, MeshError::NonOrientable { .. }),
        "{error:?}"
    );
    assert!(error.to_string().contains("not orientable"), "{error}");
    // Without the twist the band is orientable.
    quads[n - 1] = [2 * (n - 1), 0, 1, 2 * (n - 1) + 1];
    let band = Topology::from_polygons(vertices.len(), &quads).unwrap();
    assert!(Mesh::new(vertices, band).is_ok());
}

#[test]
fn a_cell_with_an_inconsistently_oriented_face_is_rejected() {
    let mut faces: Vec<Vec<usize>> = vec![
        vec![0, 3, 2, 1],
        vec![4, 5, 6, 7],
        vec![0, 1, 5, 4],
        vec![1, 2, 6, 5],
        vec![2, 3, 7, 6],
        vec![3, 0, 4, 7],
    ];
    faces[2].reverse();
    let error = Topology::from_polyhedra(8, &[faces]).unwrap_err();
    assert!(
        matches!(error, MeshError::IncoherentCell { cell: 0, .. }),
        "{error:?}"
    );
}

#[test]
fn folded_and_flat_cells_are_rejected() {
    // Triangle 1 is folded back over triangle 0 across their shared edge 1–2.
    let vertices = vec![p2(0.0, 0.0), p2(1.0, 0.0), p2(0.0, 1.0), p2(0.2, 0.2)];
    let topology = Topology::from_polygons(4, &[[0, 1, 2], [1, 3, 2]]).unwrap();
    let error = Mesh::new(vertices, topology).unwrap_err();
    assert!(
        matches!(error, MeshError::InvertedCell { cell: 1, .. }),
        "{error:?}"
    );
    // Collinear vertices: zero area.
    let vertices = vec![p2(0.0, 0.0), p2(1.0, 0.0), p2(2.0, 0.0)];
    let topology = Topology::from_polygons(3, &[[0, 1, 2]]).unwrap();
    let error = Mesh::new(vertices, topology).unwrap_err();
    assert!(
        matches!(
            error,
            MeshError::DegenerateCell {
                dimension: 2,
                cell: 0,
                ..
            }
        ),
        "{error:?}"
    );
    // A zero-length edge.
    let topology = Topology::from_polygons(3, &[[0, 1, 2]]).unwrap();
    let error = Mesh::new(vec![p2(0.0, 0.0), p2(0.0, 0.0), p2(0.0, 1.0)], topology).unwrap_err();
    assert!(
        matches!(error, MeshError::DegenerateCell { dimension: 1, .. }),
        "{error:?}"
    );
}

#[test]
fn invalid_cells_and_coordinates_are_named() {
    let error = Topology::from_polygons(3, &[[0, 1, 5]]).unwrap_err();
    assert_eq!(
        error.to_string(),
        "cell 0: vertex index 5 out of range (the mesh has 3)"
    );
    let error = Topology::from_polygons(3, &[vec![0, 1]]).unwrap_err();
    assert!(matches!(error, MeshError::InvalidCell { cell: 0, .. }));
    let error = Topology::from_polygons(4, &[vec![0, 1, 2], vec![1, 3, 1]]).unwrap_err();
    assert_eq!(error.to_string(), "cell 1: vertex 1 is repeated");
    let topology = Topology::from_polygons(3, &[[0, 1, 2]]).unwrap();
    let error = Mesh::new(
        vec![p2(0.0, 0.0), p2(f64::NAN, 0.0), p2(0.0, 1.0)],
        topology,
    )
    .unwrap_err();
    assert_eq!(error, MeshError::NonFiniteVertex { vertex: 1 });
}

#[test]
fn builder_parameters_are_checked() {
    use meshless::mesh::delaunay::{triangulate, PlanarDomain, TriangulationParams};
    let domain = PlanarDomain::Disk {
        centre: p2(0.0, 0.0),
        radius: 1.0,
    };
    assert!(triangulate(&domain, TriangulationParams::with_size(-1.0)).is_err());
    assert!(triangulate(
        &domain,
        TriangulationParams::with_size(0.1).with_min_angle(40.0)
    )
    .is_err());
    assert!(
        meshless::mesh::structured::quadrilaterals(p2(1.0, 0.0), p2(0.0, 1.0), [2, 2], None)
            .is_err()
    );
    assert!(
        meshless::mesh::structured::quadrilaterals(p2(0.0, 0.0), p2(1.0, 1.0), [0, 2], None)
            .is_err()
    );
}
