//! Meshes (thesis Ch. 1): a gmsh `.msh` file read, or a case file's `[mesh]` table built, into
//! the library's cell-tuple mesh, handed out as vertex and cell arrays (the shape `meshio` uses).

use crate::arrays::points_to_numpy;
use crate::cloud::domain_setup;
use crate::errors::{argument, pde};
use meshless::mesh::gmsh::GmshMesh;
use meshless::mesh::{Mesh, MeshError};
use meshless::pde::run::build_mesh as build;
use meshless::pde::setup::{MeshBuilder, MeshSetup};
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn mesh_error(error: MeshError) -> PyErr {
    match error {
        MeshError::Io { .. } => PyOSError::new_err(error.to_string()),
        _ => argument(error.to_string()),
    }
}

/// The meshio name of a cell of dimension `d` with `k` vertices.
fn cell_type(d: usize, k: usize) -> PyResult<&'static str> {
    match (d, k) {
        (1, 2) => Ok("line"),
        (2, 3) => Ok("triangle"),
        (2, 4) => Ok("quad"),
        (3, 4) => Ok("tetra"),
        (3, 8) => Ok("hexahedron"),
        _ => Err(argument(format!(
            "a {d}-cell with {k} vertices has no meshio cell type"
        ))),
    }
}

/// The vertices `(n, N)` and the cells by meshio type (`{"triangle": (m, 3) array, …}`),
/// each cell's vertices in the order the library's VTK output writes them.
fn arrays<'py, const N: usize>(
    py: Python<'py>,
    mesh: Mesh<N>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let topology = mesh.topology();
    let d = mesh.dimension();
    let mut groups: Vec<(&'static str, usize, Vec<u64>)> = Vec::new();
    for cell in 0..mesh.n_cells() {
        let vertices = topology.cell_vertices(cell);
        let name = cell_type(d, vertices.len())?;
        let index = match groups.iter().position(|(n, _, _)| *n == name) {
            Some(index) => index,
            None => {
                groups.push((name, vertices.len(), Vec::new()));
                groups.len() - 1
            }
        };
        groups[index].2.extend(vertices.iter().map(|&v| v as u64));
    }
    let cells = PyDict::new(py);
    for (name, k, connectivity) in groups {
        let rows = connectivity.len() / k;
        let array = Array2::from_shape_vec((rows, k), connectivity).expect("k vertices a cell");
        cells.set_item(name, array.into_pyarray(py))?;
    }
    Ok((
        points_to_numpy(py, mesh.vertices().to_vec()).into_any(),
        cells,
    ))
}

/// Reads a gmsh `.msh` file (format 4.1, ASCII or binary) embedded in `R^dim` (default: the
/// mesh's own dimension, at least 2): the vertices and the cells by type.
#[pyfunction]
#[pyo3(signature = (path, dim=None))]
pub fn read_msh<'py>(
    py: Python<'py>,
    path: &str,
    dim: Option<usize>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let gmsh = py.detach(|| GmshMesh::read(path)).map_err(mesh_error)?;
    let n = dim.unwrap_or(gmsh.dimension().max(2));
    if n < gmsh.dimension() || !(2..=3).contains(&n) {
        return Err(argument(format!(
            "dim must be 2 or 3 and at least the mesh dimension {}, got {n}",
            gmsh.dimension()
        )));
    }
    match n {
        2 => arrays(py, py.detach(|| gmsh.into_mesh::<2>()).map_err(mesh_error)?),
        _ => arrays(py, py.detach(|| gmsh.into_mesh::<3>()).map_err(mesh_error)?),
    }
}

/// Builds the integration mesh of a case file's `[mesh]` table (given as JSON) on a box
/// `domain` (JSON of `[domain]`; default the unit square, or the unit cube for three `cells`
/// or the `tetrahedra` builder): the vertices and the cells by type, as [`read_msh`] returns them. `n_nodes` sizes a
/// `cells_per_node` rule.
#[pyfunction]
#[pyo3(signature = (mesh, domain=None, n_nodes=None))]
pub fn build_mesh<'py>(
    py: Python<'py>,
    mesh: &str,
    domain: Option<&str>,
    n_nodes: Option<usize>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let section: MeshSetup =
        serde_json::from_str(mesh).map_err(|e| argument(format!("mesh: {e}")))?;
    // Without a domain, the unit box of the dimension the table implies.
    let implied = match (&section.cells, section.builder) {
        (Some(cells), _) => Some(cells.len()),
        (None, MeshBuilder::Tetrahedra) => Some(3),
        _ => None,
    };
    let setup = domain_setup(domain, implied.filter(|_| domain.is_none()))?;
    if section.cells_per_node.is_some() && n_nodes.is_none() {
        return Err(argument(
            "n_nodes: a `cells_per_node` rule needs the number of nodes",
        ));
    }
    let n_nodes = n_nodes.unwrap_or(0);
    match setup.dimension() {
        2 => arrays(
            py,
            py.detach(|| build::<2>(&section, &setup, n_nodes))
                .map_err(|e| pde(e, None))?,
        ),
        _ => arrays(
            py,
            py.detach(|| build::<3>(&section, &setup, n_nodes))
                .map_err(|e| pde(e, None))?,
        ),
    }
}
