//! Failures of mesh construction, geometry and import, each naming the culprit.

use thiserror::Error;

/// A data-dependent failure of a mesh operation.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum MeshError {
    /// A cell's vertex list is unusable (too few vertices, a repeated vertex, an index out of
    /// range).
    #[error("cell {cell}: {reason}")]
    InvalidCell { cell: usize, reason: String },
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFiniteVertex { vertex: usize },
    /// A face (a `(d−1)`-cell) bounds more than two cells.
    #[error("non-manifold mesh: the face with vertices {vertices:?} is shared by cells {cells:?}")]
    NonManifoldFace {
        vertices: Vec<usize>,
        cells: Vec<usize>,
    },
    /// The faces of a 3-D cell do not close up coherently (each edge must be traversed once in
    /// each direction by the cell's face cycles).
    #[error(
        "cell {cell}: its faces are not coherently oriented or do not close up (edge {edge:?} \
         is used {uses} time(s) with net orientation {net})"
    )]
    IncoherentCell {
        cell: usize,
        edge: [usize; 2],
        uses: usize,
        net: i32,
    },
    /// No global orientation exists (Def. 1.9): propagating orientations across faces
    /// returns to `cell` with the opposite sign (a Möbius-like strip).
    #[error(
        "the mesh is not orientable: orientation propagated across the face with vertices \
         {face_vertices:?} contradicts the one already given to cell {cell}"
    )]
    NonOrientable {
        cell: usize,
        face_vertices: Vec<usize>,
    },
    /// A full-dimensional cell has the opposite sign of its connected component (it is folded).
    #[error("cell {cell} is inverted: signed volume {volume:.3e} against the orientation of its component")]
    InvertedCell { cell: usize, volume: f64 },
    /// A p-cell has zero volume, so its centroid (eq. 1.28) is undefined.
    #[error("the {dimension}-cell {cell} has zero volume (|V| = {measure:.3e}); its centroid is undefined")]
    DegenerateCell {
        dimension: usize,
        cell: usize,
        measure: f64,
    },
    /// A simplex-only rule was applied to a mesh with a non-simplex cell.
    #[error("cell {cell} has {vertices} vertices; the rule needs simplices")]
    NotSimplicial { cell: usize, vertices: usize },
    /// A builder parameter is out of range.
    #[error("{name}: {message}")]
    InvalidParameter { name: &'static str, message: String },
    /// The Delaunay triangulation failed.
    #[error("triangulation failed: {0}")]
    Triangulation(String),
    /// A gmsh file that does not parse.
    #[error("malformed .msh file, line {line}: {message}")]
    MalformedMsh { line: usize, message: String },
    /// A gmsh element type this importer does not handle.
    #[error("gmsh element {element}: unsupported element type {element_type}")]
    UnsupportedElement { element: u64, element_type: String },
    /// A gmsh element referring to a node tag that the file does not define (a dangling tag).
    /// `line` is the element's line in an ASCII file, the `$Elements` line in a binary one.
    #[error("line {line}: gmsh element {element} refers to node tag {node}, which no node has")]
    UnknownNode {
        element: u64,
        node: u64,
        line: usize,
    },
    /// A tagged lower-dimensional gmsh element that is not a boundary face of the mesh.
    #[error("gmsh element {element} (physical group {tag}) is not a boundary face of the mesh")]
    UnmatchedBoundaryElement { element: u64, tag: i32 },
    /// Two gmsh nodes with the same tag. `line` is the second tag's line and `first_line` the
    /// first's in an ASCII file; both are the `$Nodes` line in a binary one.
    #[error("line {line}: gmsh node tag {tag} is already used on line {first_line}")]
    DuplicateNodeTag {
        tag: u64,
        line: usize,
        first_line: usize,
    },
    /// A request refused before it allocates: [`crate::Error::MemoryLimit`] with the estimate
    /// and the limit ([`crate::memory`]).
    #[error(transparent)]
    Resource(#[from] crate::Error),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io { path: String, message: String },
}
