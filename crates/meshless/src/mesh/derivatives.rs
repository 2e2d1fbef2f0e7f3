//! Vertex derivatives `∂V(C)/∂x_k` and `∂x(C)/∂x_k` of full-dimensional cells (needed by the
//! volume-based SFEM operators, eq. 3.86), by forward-mode dual numbers pushed through the
//! recursion of Prop. 1.13. Nothing assumes that planarity is preserved by the motion.

use super::geometry::CellMoments;
use super::scalar::{Dual, Real};
use super::topology::Topology;
use super::Mesh;
use crate::Point;
use nalgebra::SMatrix;
use rayon::prelude::*;

/// The moments of every cell in the closure of p-cell `cell`, memoised in `memo` as
/// `((dimension, cell), moments)`; vertex positions come from `position`.
pub(crate) fn closure_moments<T: Real, const N: usize>(
    topology: &Topology,
    p: usize,
    cell: usize,
    position: &impl Fn(usize) -> [T; N],
    memo: &mut Vec<((usize, usize), CellMoments<T, N>)>,
) -> CellMoments<T, N> {
    if let Some((_, m)) = memo.iter().find(|(key, _)| *key == (p, cell)) {
        return *m;
    }
    let moments = if p == 0 {
        CellMoments::vertex(position(cell))
    } else {
        let facets: Vec<(i8, CellMoments<T, N>)> = topology
            .facets(p, cell)
            .map(|(f, o)| (o, closure_moments(topology, p - 1, f, position, memo)))
            .collect();
        CellMoments::from_facets(p, &facets)
            .expect("Mesh::new checked that no cell has zero volume")
    };
    memo.push(((p, cell), moments));
    moments
}

/// Positions of a mesh as dual numbers seeded at vertex `seed` (gradient `e_j` on its
/// coordinate `j`, zero elsewhere).
pub(crate) fn seeded_positions<const N: usize>(
    vertices: &[Point<N>],
    seed: usize,
) -> impl Fn(usize) -> [Dual<N>; N] + '_ {
    move |v| {
        std::array::from_fn(|j| {
            if v == seed {
                Dual::variable(vertices[v][j], j)
            } else {
                Dual::constant(vertices[v][j])
            }
        })
    }
}

/// `∂V(C)/∂x_k` (a vector) and `∂x(C)/∂x_k` (entry `(i, j) = ∂x_i(C)/∂(x_k)_j`) for every top
/// cell `C` and every vertex `k` of `C`, in the order of [`Topology::cell_vertices`].
#[derive(Clone, Debug)]
pub struct VertexDerivatives<const N: usize> {
    offsets: Vec<usize>,
    volume: Vec<Point<N>>,
    centroid: Vec<SMatrix<f64, N, N>>,
}

impl<const N: usize> VertexDerivatives<N> {
    /// `∂V(C)/∂x_k` for the vertices `k` of `cell`.
    pub fn volume(&self, cell: usize) -> &[Point<N>] {
        &self.volume[self.offsets[cell]..self.offsets[cell + 1]]
    }

    /// `∂x(C)/∂x_k` for the vertices `k` of `cell`.
    pub fn centroid(&self, cell: usize) -> &[SMatrix<f64, N, N>] {
        &self.centroid[self.offsets[cell]..self.offsets[cell + 1]]
    }
}

/// The vertex derivatives of the signed volume and centroid of every cell, in parallel.
///
/// # Panics
/// If the mesh is not full-dimensional (`d ≠ N`).
pub fn cell_vertex_derivatives<const N: usize>(mesh: &Mesh<N>) -> VertexDerivatives<N> {
    let d = mesh.dimension();
    assert_eq!(
        d, N,
        "vertex derivatives are defined for full-dimensional meshes"
    );
    let topology = mesh.topology();
    let per_cell: Vec<Vec<(Point<N>, SMatrix<f64, N, N>)>> = (0..mesh.n_cells())
        .into_par_iter()
        .map_init(Vec::new, |memo, cell| {
            topology
                .cell_vertices(cell)
                .iter()
                .map(|&k| {
                    memo.clear();
                    let m = closure_moments(
                        topology,
                        d,
                        cell,
                        &seeded_positions(mesh.vertices(), k),
                        memo,
                    );
                    let volume = Point::from(m.volume[0].gradient);
                    let centroid = SMatrix::from_fn(|i, j| m.centroid[i].gradient[j]);
                    (volume, centroid)
                })
                .collect()
        })
        .collect();
    let mut offsets = Vec::with_capacity(per_cell.len() + 1);
    offsets.push(0);
    let mut volume = Vec::new();
    let mut centroid = Vec::new();
    for cell in per_cell {
        for (v, x) in cell {
            volume.push(v);
            centroid.push(x);
        }
        offsets.push(volume.len());
    }
    VertexDerivatives {
        offsets,
        volume,
        centroid,
    }
}
