//! gmsh `.msh` 4.1 import.

use meshless::mesh::gmsh::GmshMesh;
use meshless::mesh::MeshError;

/// The unit square as two triangles; its bottom edge (element 3) is in physical group 5.
pub const SQUARE: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$Entities
0 1 1 0
1 0 0 0 1 0 0 1 5 0
1 0 0 0 1 1 0 0 0
$EndEntities
$Nodes
1 4 1 4
2 1 0 4
1
2
3
4
0 0 0
1 0 0
1 1 0
0 1 0
$EndNodes
$Elements
2 3 1 3
2 1 2 2
1 1 2 3
2 1 3 4
1 1 1 1
3 1 2
$EndElements
";

/// A unit cube as one hexahedron and a tetrahedron on its top face.
const CUBE_AND_TET: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$Nodes
1 9 1 9
3 1 0 9
1
2
3
4
5
6
7
8
9
0 0 0
1 0 0
1 1 0
0 1 0
0 0 1
1 0 1
1 1 1
0 1 1
0.5 0.5 2
$EndNodes
$Elements
2 2 1 2
3 1 5 1
1 1 2 3 4 5 6 7 8
3 1 4 1
2 5 6 9 7
$EndElements
";

#[test]
fn triangles_and_physical_groups_are_imported() {
    let parsed = GmshMesh::parse(SQUARE.as_bytes()).unwrap();
    assert_eq!(parsed.dimension(), 2);
    let mesh = parsed.into_mesh::<2>().unwrap();
    assert_eq!(mesh.n_cells(), 2);
    assert_eq!(mesh.vertices().len(), 4);
    assert!((mesh.volume() - 1.0).abs() < 1e-15);
    assert_eq!(mesh.boundary_tags().len(), 1);
    let (face, tag) = mesh.boundary_tags()[0];
    assert_eq!(tag, 5);
    assert!(
        (mesh.geometry().centroid(1, face) - meshless::Point::<2>::new(0.5, 0.0)).norm() < 1e-15
    );
}

#[test]
fn quadrilaterals_are_imported() {
    let quad = SQUARE.replace(
        "2 3 1 3\n2 1 2 2\n1 1 2 3\n2 1 3 4",
        "2 2 1 3\n2 1 3 1\n1 1 2 3 4",
    );
    let mesh = GmshMesh::parse(quad.as_bytes()).unwrap().into_mesh::<2>().unwrap();
    assert_eq!(mesh.n_cells(), 1);
    assert_eq!(mesh.topology().cell_vertices(0).len(), 4);
    assert!((mesh.volume() - 1.0).abs() < 1e-15);
    assert_eq!(mesh.boundary_tags().len(), 1);
}

#[test]
fn hexahedra_and_tetrahedra_are_imported() {
    let mesh = GmshMesh::parse(CUBE_AND_TET.as_bytes())
        .unwrap()
        .into_mesh::<3>()
        .unwrap();
    assert_eq!(mesh.n_cells(), 2);
    // The tetrahedron 5 6 9 7 is not on a whole face of the cube's top quadrilateral, so it is
    // a non-conforming neighbour: it shares no face, only vertices and an edge.
    let tet_volume = 0.5 / 3.0 * 1.0;
    assert!(
        (mesh.volume() - (1.0 + tet_volume)).abs() < 1e-14,
        "{}",
        mesh.volume()
    );
}

#[test]
fn unsupported_elements_are_named() {
    let quadratic = SQUARE.replace("2 1 2 2\n1 1 2 3\n2 1 3 4", "2 1 9 1\n1 1 2 3 1 2 3");
    let error = GmshMesh::parse(quadratic.as_bytes()).unwrap_err();
    assert!(
        matches!(error, MeshError::UnsupportedElement { element: 1, .. }),
        "{error:?}"
    );
    assert!(error.to_string().contains("Tri6"), "{error}");
}

#[test]
fn malformed_files_name_the_line() {
    let broken = SQUARE.replace("1 1 0\n0 1 0", "1 one 0\n0 1 0");
    let error = GmshMesh::parse(broken.as_bytes()).unwrap_err();
    match &error {
        MeshError::MalformedMsh { line, .. } => assert_eq!(*line, 18, "{error}"),
        other => panic!("unexpected {other:?}"),
    }
    let error = GmshMesh::parse(b"not a mesh").unwrap_err();
    assert!(
        matches!(error, MeshError::MalformedMsh { line: 1, .. }),
        "{error:?}"
    );
    let unknown_node = SQUARE.replace("2 1 3 4", "2 1 3 44");
    let error = GmshMesh::parse(unknown_node.as_bytes()).unwrap_err();
    assert!(
        matches!(
            error,
            MeshError::UnknownNode {
                element: 2,
                node: 44
            } | MeshError::MalformedMsh { .. }
        ),
        "{error:?}"
    );
}
