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
                node: 44,
                line: 25
            }
        ),
        "{error:?}"
    );
}

/// A 2-D mesh as plain data: vertices, cells, boundary tags.
type MeshData = (Vec<[f64; 2]>, Vec<Vec<usize>>, Vec<(usize, i32)>);

/// The square's vertices and cells, and its boundary tags, as plain data to compare meshes.
fn square_mesh(text: &str) -> MeshData {
    let mesh = GmshMesh::parse(text.as_bytes()).unwrap().into_mesh::<2>().unwrap();
    let vertices = mesh.vertices().iter().map(|x| [x[0], x[1]]).collect();
    let cells = (0..mesh.n_cells())
        .map(|c| mesh.topology().cell_vertices(c).to_vec())
        .collect();
    (vertices, cells, mesh.boundary_tags().to_vec())
}

/// The square's `$Nodes` section replaced by `nodes` and its element node tags renamed by
/// `rename` (tag `k` becomes `rename[k - 1]`).
fn square_with_nodes(nodes: &str, rename: [u64; 4]) -> String {
    let start = SQUARE.find("$Nodes").unwrap();
    let end = SQUARE.find("$Elements").unwrap();
    let r = |k: usize| rename[k - 1];
    format!(
        "{}{nodes}{}",
        &SQUARE[..start],
        &SQUARE[end..]
            .replace(
                "2 1 2 2\n1 1 2 3\n2 1 3 4",
                &format!(
                    "2 1 2 2\n1 {} {} {}\n2 {} {} {}",
                    r(1),
                    r(2),
                    r(3),
                    r(1),
                    r(3),
                    r(4)
                )
            )
            .replace("3 1 2\n", &format!("3 {} {}\n", r(1), r(2)))
    )
}

#[test]
fn permuted_tags_gaps_and_blocks_out_of_order_give_the_sorted_mesh() {
    let sorted = square_mesh(SQUARE);
    // Tags in the order 3 1 4 2 within one block.
    let permuted = square_with_nodes(
        "$Nodes\n1 4 1 4\n2 1 0 4\n3\n1\n4\n2\n1 1 0\n0 0 0\n0 1 0\n1 0 0\n$EndNodes\n",
        [1, 2, 3, 4],
    );
    assert_eq!(square_mesh(&permuted), sorted);
    // Gaps: tags 10, 20, 30, 40 (sparse in mshio's sense).
    let gaps = square_with_nodes(
        "$Nodes\n1 4 10 40\n2 1 0 4\n10\n20\n30\n40\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n$EndNodes\n",
        [10, 20, 30, 40],
    );
    assert_eq!(square_mesh(&gaps), sorted);
    // Two blocks, the one with the larger tags first, the tags in each block permuted.
    let blocks = square_with_nodes(
        "$Nodes\n2 4 1 4\n2 1 0 2\n4\n3\n0 1 0\n1 1 0\n0 2 0 2\n2\n1\n1 0 0\n0 0 0\n$EndNodes\n",
        [1, 2, 3, 4],
    );
    assert_eq!(square_mesh(&blocks), sorted);
}

#[test]
fn a_permuted_tag_is_not_read_as_file_order() {
    // The same node coordinates as SQUARE with the tags of nodes 1 and 3 swapped: the file
    // describes a different mesh (cell 1 2 3 now has the vertex (1, 1) as node 1), and it must
    // not be read as the square in file order.
    let swapped = square_with_nodes(
        "$Nodes\n1 4 1 4\n2 1 0 4\n3\n2\n1\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n$EndNodes\n",
        [1, 2, 3, 4],
    );
    let (vertices, _, _) = square_mesh(&swapped);
    assert_eq!(vertices[0], [1.0, 1.0]);
    assert_eq!(vertices[2], [0.0, 0.0]);
}

#[test]
fn duplicate_node_tags_are_refused_with_their_lines() {
    let duplicate = SQUARE.replace("1\n2\n3\n4\n0 0 0", "1\n2\n3\n2\n0 0 0");
    let error = GmshMesh::parse(duplicate.as_bytes()).unwrap_err();
    assert_eq!(
        error,
        MeshError::DuplicateNodeTag {
            tag: 2,
            line: 15,
            first_line: 13
        }
    );
    assert!(error.to_string().contains("node tag 2"), "{error}");
}

#[test]
fn dangling_tags_are_refused_with_the_element_line() {
    let gaps = square_with_nodes(
        "$Nodes\n1 4 10 40\n2 1 0 4\n10\n20\n30\n40\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n$EndNodes\n",
        [10, 20, 30, 41],
    );
    let error = GmshMesh::parse(gaps.as_bytes()).unwrap_err();
    assert_eq!(
        error,
        MeshError::UnknownNode {
            element: 2,
            node: 41,
            line: 25
        }
    );
    assert!(error.to_string().starts_with("line 25"), "{error}");
}

/// The square as a little-endian binary `.msh` 4.1 file with node tags `tags` (in file order,
/// one block) for the coordinates of SQUARE permuted alike.
fn binary_square(tags: [u64; 4]) -> Vec<u8> {
    let coordinates = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let mut b = b"$MeshFormat\n4.1 1 8\n".to_vec();
    b.extend(1i32.to_le_bytes());
    b.extend(b"\n$EndMeshFormat\n$Nodes\n");
    for v in [1u64, 4, 1, 4] {
        b.extend(v.to_le_bytes());
    }
    for v in [2i32, 1, 0] {
        b.extend(v.to_le_bytes());
    }
    b.extend(4u64.to_le_bytes());
    for t in tags {
        b.extend(t.to_le_bytes());
    }
    for t in tags {
        let [x, y] = coordinates[t as usize - 1];
        for c in [x, y, 0.0f64] {
            b.extend(c.to_le_bytes());
        }
    }
    b.extend(b"\n$EndNodes\n$Elements\n");
    for v in [1u64, 2, 1, 2] {
        b.extend(v.to_le_bytes());
    }
    for v in [2i32, 1, 2] {
        b.extend(v.to_le_bytes());
    }
    b.extend(2u64.to_le_bytes());
    for v in [1u64, 1, 2, 3, 2, 1, 3, 4] {
        b.extend(v.to_le_bytes());
    }
    b.extend(b"\n$EndElements\n");
    b
}

#[test]
fn binary_files_map_elements_through_tags() {
    let sorted = GmshMesh::parse(&binary_square([1, 2, 3, 4]))
        .unwrap()
        .into_mesh::<2>()
        .unwrap();
    let permuted = GmshMesh::parse(&binary_square([3, 1, 4, 2]))
        .unwrap()
        .into_mesh::<2>()
        .unwrap();
    assert_eq!(sorted.vertices(), permuted.vertices());
    assert!((sorted.volume() - 1.0).abs() < 1e-15);
    let error = GmshMesh::parse(&binary_square([3, 1, 3, 2])).unwrap_err();
    assert!(
        matches!(error, MeshError::DuplicateNodeTag { tag: 3, .. }),
        "{error:?}"
    );
}

#[test]
fn a_format_line_with_an_overflowing_data_size_is_an_error() {
    // Found by fuzzing: mshio panicked on this header.
    let bad = SQUARE.replace("4.1 0 8", &format!("4.1 0 8{}", "2".repeat(60)));
    let error = GmshMesh::parse(bad.as_bytes()).unwrap_err();
    assert!(
        matches!(error, MeshError::MalformedMsh { line: 2, .. }),
        "{error:?}"
    );
    let odd = SQUARE.replace("4.1 0 8", "4.1 0 3");
    assert!(GmshMesh::parse(odd.as_bytes()).is_err());
}
