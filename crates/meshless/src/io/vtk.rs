//! VTK XML unstructured-grid (`.vtu`) export of meshes and point clouds with named point and
//! cell fields (ParaView and meshio read them), and a reader of the counts for round trips.
//! Points and vectors of `R^N`, `N < 3`, are padded with zeros to three components, tensors to
//! 3 × 3.

use crate::mesh::Mesh;
use crate::{Error, Point, Result};
use nalgebra::SMatrix;
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

/// Values of a field, one per point or one per cell.
#[derive(Clone, Copy, Debug)]
pub enum FieldValues<'a, const N: usize> {
    /// One scalar per entity.
    Scalar(&'a [f64]),
    /// One vector of `R^N` per entity.
    Vector(&'a [Point<N>]),
    /// One `N × N` tensor per entity (written as 3 × 3, zero-padded).
    Tensor(&'a [SMatrix<f64, N, N>]),
}

impl<const N: usize> FieldValues<'_, N> {
    fn len(&self) -> usize {
        match self {
            Self::Scalar(v) => v.len(),
            Self::Vector(v) => v.len(),
            Self::Tensor(v) => v.len(),
        }
    }

    fn attribute(&self, name: &str) -> Attribute {
        match self {
            Self::Scalar(v) => Attribute::scalars(name, 1).with_data(v.to_vec()),
            Self::Vector(v) => Attribute::vectors(name).with_data(padded(v)),
            Self::Tensor(v) => Attribute::tensors(name).with_data(padded_tensors(v)),
        }
    }
}

/// A named field.
#[derive(Clone, Copy, Debug)]
pub struct Field<'a, const N: usize> {
    /// The array name shown by ParaView.
    pub name: &'a str,
    /// The values.
    pub values: FieldValues<'a, N>,
}

fn padded_tensors<const N: usize>(tensors: &[SMatrix<f64, N, N>]) -> Vec<f64> {
    tensors
        .iter()
        .flat_map(|t| {
            (0..9).map(move |kl| {
                let (k, l) = (kl / 3, kl % 3);
                if k < N && l < N {
                    t[(k, l)]
                } else {
                    0.0
                }
            })
        })
        .collect()
}

fn padded<const N: usize>(points: &[Point<N>]) -> Vec<f64> {
    points
        .iter()
        .flat_map(|x| (0..3).map(move |k| if k < N { x[k] } else { 0.0 }))
        .collect()
}

fn io_error(path: &Path, error: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.display().to_string(),
        message: error.to_string(),
    }
}

#[track_caller]
fn check_lengths<const N: usize>(fields: &[Field<'_, N>], expected: usize, kind: &str) {
    for field in fields {
        assert_eq!(
            field.values.len(),
            expected,
            "{kind} field `{}` has the wrong length",
            field.name
        );
    }
}

fn export(path: &Path, points: Vec<f64>, cells: Cells, data: Attributes) -> Result<()> {
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        title: String::from("meshless"),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: points.into(),
            cells,
            data,
        }),
    };
    // Atomic: a failed write leaves a previous file at `path` intact.
    super::atomic::write_atomically(path, |w| {
        vtk.write_xml(w).map_err(|e| std::io::Error::other(e.to_string()))
    })
}

/// Writes a mesh's top cells (triangles, quadrilaterals, polygons, tetrahedra, hexahedra, or
/// segments for 1-D meshes) with point fields (one value per vertex) and cell fields.
///
/// # Errors
/// [`Error::UnsupportedVtkCell`] for 3-D cells other than tetrahedra and hexahedra;
/// [`Error::Io`].
///
/// # Panics
/// If a field's length differs from the vertex or cell count.
pub fn write_mesh<const N: usize>(
    path: impl AsRef<Path>,
    mesh: &Mesh<N>,
    point_fields: &[Field<'_, N>],
    cell_fields: &[Field<'_, N>],
) -> Result<()> {
    let path = path.as_ref();
    check_lengths(point_fields, mesh.vertices().len(), "point");
    check_lengths(cell_fields, mesh.n_cells(), "cell");
    let topology = mesh.topology();
    let mut connectivity = Vec::new();
    let mut offsets = Vec::with_capacity(mesh.n_cells());
    let mut types = Vec::with_capacity(mesh.n_cells());
    for cell in 0..mesh.n_cells() {
        let vertices = topology.cell_vertices(cell);
        let cell_type = match (mesh.dimension(), vertices.len()) {
            (1, 2) => CellType::Line,
            (2, 3) => CellType::Triangle,
            (2, 4) => CellType::Quad,
            (2, _) => CellType::Polygon,
            (3, 4) => CellType::Tetra,
            (3, 8) => CellType::Hexahedron,
            (dimension, vertices) => {
                return Err(Error::UnsupportedVtkCell {
                    cell,
                    dimension,
                    vertices,
                })
            }
        };
        // Orientation: list 2-D cycles counter-clockwise w.r.t. the mesh orientation.
        let reversed = mesh.dimension() == 2 && polygon_is_reversed(mesh, cell);
        if reversed {
            connectivity.extend(vertices.iter().rev().map(|&v| v as u64));
        } else {
            connectivity.extend(vertices.iter().map(|&v| v as u64));
        }
        offsets.push(connectivity.len() as u64);
        types.push(cell_type);
    }
    let cells = Cells {
        cell_verts: VertexNumbers::XML {
            connectivity,
            offsets,
        },
        types,
    };
    let data = Attributes {
        point: point_fields.iter().map(|f| f.values.attribute(f.name)).collect(),
        cell: cell_fields.iter().map(|f| f.values.attribute(f.name)).collect(),
    };
    export(path, padded(mesh.vertices()), cells, data)
}

/// Whether the input cycle of a polygon runs against its orientation in the mesh.
fn polygon_is_reversed<const N: usize>(mesh: &Mesh<N>, cell: usize) -> bool {
    let topology = mesh.topology();
    let vertices = topology.cell_vertices(cell);
    let (a, b) = (vertices[0], vertices[1]);
    topology
        .facets(2, cell)
        .find_map(|(edge, o)| {
            let mut ends = topology.facets(1, edge);
            let (first, o_first) = ends.next().expect("an edge has two vertices");
            let (second, _) = ends.next().expect("an edge has two vertices");
            let (tail, head) = if o_first < 0 {
                (first, second)
            } else {
                (second, first)
            };
            if (tail, head) == (a, b) {
                Some(o < 0)
            } else if (tail, head) == (b, a) {
                Some(o > 0)
            } else {
                None
            }
        })
        .expect("consecutive cycle vertices share an edge")
}

/// Writes a point cloud as VTK vertex cells with point fields.
///
/// # Errors
/// [`Error::Io`].
///
/// # Panics
/// If a field's length differs from the point count.
pub fn write_point_cloud<const N: usize>(
    path: impl AsRef<Path>,
    points: &[Point<N>],
    point_fields: &[Field<'_, N>],
) -> Result<()> {
    let path = path.as_ref();
    check_lengths(point_fields, points.len(), "point");
    let n = points.len() as u64;
    let cells = Cells {
        cell_verts: VertexNumbers::XML {
            connectivity: (0..n).collect(),
            offsets: (1..=n).collect(),
        },
        types: vec![CellType::Vertex; points.len()],
    };
    let data = Attributes {
        point: point_fields.iter().map(|f| f.values.attribute(f.name)).collect(),
        cell: Vec::new(),
    };
    export(path, padded(points), cells, data)
}

/// Writes a ParaView collection (`.pvd`) of a time series: one `DataSet` entry per
/// `(time, file)`, the file names relative to the `.pvd` file.
///
/// # Errors
/// [`Error::Io`].
pub fn write_pvd(path: impl AsRef<Path>, series: &[(f64, String)]) -> Result<()> {
    super::atomic::write_atomically(path.as_ref(), |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <Collection>")?;
        for (time, file) in series {
            writeln!(
                w,
                "    <DataSet timestep=\"{time:e}\" part=\"0\" file=\"{file}\"/>"
            )?;
        }
        writeln!(w, "  </Collection>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// Writes the index (`.pvtu`) of a point cloud written in pieces by [`write_point_cloud`]:
/// the files `pieces`, relative to the index, holding the point fields `fields` (name and
/// component count, as written: vectors padded to 3, tensors to 9). ParaView opens the index
/// as one data set.
///
/// # Errors
/// [`Error::Io`].
pub fn write_pvtu(
    path: impl AsRef<Path>,
    pieces: &[String],
    fields: &[(&str, usize)],
) -> Result<()> {
    super::atomic::write_atomically(path.as_ref(), |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <PUnstructuredGrid GhostLevel=\"0\">")?;
        writeln!(w, "    <PPointData>")?;
        for (name, components) in fields {
            writeln!(
                w,
                "      <PDataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{components}\"/>"
            )?;
        }
        writeln!(w, "    </PPointData>")?;
        writeln!(w, "    <PPoints>")?;
        writeln!(
            w,
            "      <PDataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"/>"
        )?;
        writeln!(w, "    </PPoints>")?;
        for piece in pieces {
            writeln!(w, "    <Piece Source=\"{piece}\"/>")?;
        }
        writeln!(w, "  </PUnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// What a `.vtu` file holds: counts and field names.
#[derive(Clone, Debug, PartialEq)]
pub struct VtuSummary {
    /// The number of points.
    pub n_points: usize,
    /// The number of cells.
    pub n_cells: usize,
    /// The names of the point fields.
    pub point_fields: Vec<String>,
    /// The names of the cell fields.
    pub cell_fields: Vec<String>,
}

/// Reads a `.vtu` file back and reports its counts.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read or holds no unstructured grid.
pub fn read_summary(path: impl AsRef<Path>) -> Result<VtuSummary> {
    let path = path.as_ref();
    let vtk = Vtk::import(path).map_err(|e| io_error(path, e))?;
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        return Err(io_error(path, "not an unstructured grid"));
    };
    let piece = pieces
        .into_iter()
        .next()
        .ok_or_else(|| io_error(path, "no piece"))?
        .into_loaded_piece_data(None)
        .map_err(|e| io_error(path, e))?;
    let names =
        |attributes: &[Attribute]| attributes.iter().map(|a| a.name().to_string()).collect();
    Ok(VtuSummary {
        n_points: piece.num_points(),
        n_cells: piece.cells.num_cells(),
        point_fields: names(&piece.data.point),
        cell_fields: names(&piece.data.cell),
    })
}
