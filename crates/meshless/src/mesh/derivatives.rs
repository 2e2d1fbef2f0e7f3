//! Vertex derivatives `∂V(C)/∂x_k` and `∂x(C)/∂x_k` of full-dimensional cells (needed by the
//! volume-based SFEM operators, eq. 3.86), by forward-mode dual numbers pushed through the
//! recursion of Prop. 1.13. Nothing assumes that planarity is preserved by the motion.

use super::geometry::{CellMoments, FacetSum};
use super::scalar::{Dual, Real};
use super::Mesh;
use crate::Point;
use nalgebra::SMatrix;
use rayon::prelude::*;

/// Memoised dual moments of the cells in a closure, with whether each depends on the seed.
pub(crate) type SeededMemo<const N: usize> = Vec<((usize, usize), CellMoments<Dual<N>, N>, bool)>;

/// The moments of p-cell `cell` as dual numbers whose gradients are the derivatives with
/// respect to the position of vertex `seed`, and whether the cell depends on it. Sub-cells that
/// do not contain the seed are lifted from the mesh's geometry instead of being recomputed;
/// every cell of the closure is memoised in `memo`.
pub(crate) fn seeded_moments<const N: usize>(
    mesh: &Mesh<N>,
    p: usize,
    cell: usize,
    seed: usize,
    memo: &mut SeededMemo<N>,
) -> (CellMoments<Dual<N>, N>, bool) {
    if let Some((_, m, depends)) = memo.iter().find(|(key, _, _)| *key == (p, cell)) {
        return (*m, *depends);
    }
    let (moments, depends) = if p == 0 {
        let x = mesh.vertices()[cell];
        let position = std::array::from_fn(|j| {
            if cell == seed {
                Dual::variable(x[j], j)
            } else {
                Dual::constant(x[j])
            }
        });
        (CellMoments::vertex(position), cell == seed)
    } else {
        let topology = mesh.topology();
        let mut depends = false;
        for (f, _) in topology.facets(p, cell) {
            depends |= seeded_moments(mesh, p - 1, f, seed, memo).1;
        }
        if depends && p == 1 {
            let mut ends = topology
                .facets(1, cell)
                .map(|(v, o)| (o, seeded_moments(mesh, 0, v, seed, memo).0.centroid));
            let ends = [
                ends.next().expect("two ends"),
                ends.next().expect("two ends"),
            ];
            (
                CellMoments::edge(ends).expect("Mesh::new checked that no edge has zero length"),
                true,
            )
        } else if depends {
            let mut sum = FacetSum::new(p);
            for (f, o) in topology.facets(p, cell) {
                sum.add(o, &seeded_moments(mesh, p - 1, f, seed, memo).0);
            }
            (
                sum.finish().expect("Mesh::new checked that no cell has zero volume"),
                true,
            )
        } else {
            (lift(mesh.geometry().moments(p, cell)), false)
        }
    };
    memo.push(((p, cell), moments, depends));
    (moments, depends)
}

fn lift<const N: usize>(m: &CellMoments<f64, N>) -> CellMoments<Dual<N>, N> {
    CellMoments {
        volume: m.volume.map(Dual::constant),
        centroid: m.centroid.map(Dual::constant),
        first_moment: m.first_moment.map(|form| form.map(Dual::constant)),
    }
}

/// `∂V(C)/∂x_k` (a vector) and `∂x(C)/∂x_k` (entry `(i, j) = ∂x_i(C)/∂(x_k)_j`) for every top
/// cell `C` and every vertex `k` of `C`, in the order of [`Topology::cell_vertices`](super::Topology::cell_vertices).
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

/// The vertex derivatives of the signed volume and centroid of every cell, in parallel over
/// the (cell, vertex) pairs. 2-D cells use the closed forms of digest §2.6 (polygons are
/// planar); 3-D cells push dual numbers through the recursion, which stays exact when the motion
/// makes faces non-planar.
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
    let mut offsets = Vec::with_capacity(mesh.n_cells() + 1);
    offsets.push(0);
    for cell in 0..mesh.n_cells() {
        offsets.push(offsets[cell] + topology.cell_vertices(cell).len());
    }
    let mut owners = vec![0; offsets[mesh.n_cells()]];
    for cell in 0..mesh.n_cells() {
        owners[offsets[cell]..offsets[cell + 1]].fill(cell);
    }
    let (volume, centroid): (Vec<Point<N>>, Vec<SMatrix<f64, N, N>>) = owners
        .par_iter()
        .enumerate()
        .map_init(Vec::new, |memo, (entry, &cell)| {
            let slot = entry - offsets[cell];
            if N == 2 {
                polygon_vertex_derivative(mesh, cell, slot)
            } else {
                recursion_vertex_derivative(mesh, cell, slot, memo)
            }
        })
        .unzip();
    VertexDerivatives {
        offsets,
        volume,
        centroid,
    }
}

/// `∂V(C)/∂x_k` and `∂x(C)/∂x_k` for the `slot`-th vertex `k` of top cell `cell`, by dual
/// numbers through the recursion of Prop. 1.13 (any cell shape, `d = N`).
///
/// # Panics
/// If the mesh is not full-dimensional or `slot` is not a vertex slot of `cell`.
pub fn vertex_derivative_by_recursion<const N: usize>(
    mesh: &Mesh<N>,
    cell: usize,
    slot: usize,
) -> (Point<N>, SMatrix<f64, N, N>) {
    assert_eq!(
        mesh.dimension(),
        N,
        "vertex derivatives are defined for full-dimensional meshes"
    );
    recursion_vertex_derivative(mesh, cell, slot, &mut Vec::new())
}

fn recursion_vertex_derivative<const N: usize>(
    mesh: &Mesh<N>,
    cell: usize,
    slot: usize,
    memo: &mut SeededMemo<N>,
) -> (Point<N>, SMatrix<f64, N, N>) {
    memo.clear();
    let topology = mesh.topology();
    let k = topology.cell_vertices(cell)[slot];
    let (m, _) = seeded_moments(mesh, N, cell, k, memo);
    (
        Point::from(m.volume[0].gradient),
        SMatrix::from_fn(|i, j| m.centroid[i].gradient[j]),
    )
}

/// Closed forms for a polygon `x_1 … x_m` (digest §2.6), with `a × b = a_x b_y − a_y b_x`:
/// `∂V/∂x_k = ½ (y_{k+1} − y_{k−1}, x_{k−1} − x_{k+1})` and, with `S = V x_C`,
/// `∂S/∂x_k = ⅙ [(x_{k−1} + x_k) ⊗ (−y_{k−1}, x_{k−1}) + (x_k + x_{k+1}) ⊗ (y_{k+1}, −x_{k+1})
/// \+ (x_{k−1} × x_k + x_k × x_{k+1}) I]`, `∂x_C/∂x_k = (∂S/∂x_k − x_C ⊗ ∂V/∂x_k)/V`.
///
/// Coordinates are taken relative to the cell's centroid (a constant) to limit cancellation;
/// the signs follow the mesh orientation of the cell.
fn polygon_vertex_derivative<const N: usize>(
    mesh: &Mesh<N>,
    cell: usize,
    slot: usize,
) -> (Point<N>, SMatrix<f64, N, N>) {
    let cycle = mesh.topology().cell_vertices(cell);
    let m = cycle.len();
    let centre = mesh.geometry().centroid(2, cell);
    let at = |i: usize| {
        let x = mesh.vertices()[cycle[i % m]] - centre;
        [x[0], x[1]]
    };
    let (previous, current, next) = (at(slot + m - 1), at(slot), at(slot + 1));
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    // The cycle's own signed area fixes the sign relative to the mesh orientation.
    let cycle_area: f64 = 0.5 * (0..m).map(|i| cross(at(i), at(i + 1))).sum::<f64>();
    let sign = if cycle_area * mesh.cell_volume(cell) < 0.0 {
        -1.0
    } else {
        1.0
    };
    let d_volume = [0.5 * (next[1] - previous[1]), 0.5 * (previous[0] - next[0])];
    let (c_previous, c_current) = (cross(previous, current), cross(current, next));
    let left = [-previous[1], previous[0]];
    let right = [next[1], -next[0]];
    // Relative to the centre, x_C = 0, so the x_C ⊗ ∂V/∂x_k term vanishes.
    let mut d_centroid = SMatrix::<f64, N, N>::zeros();
    for a in 0..2 {
        for b in 0..2 {
            let identity = if a == b { c_previous + c_current } else { 0.0 };
            let d_moment = ((previous[a] + current[a]) * left[b]
                + (current[a] + next[a]) * right[b]
                + identity)
                / 6.0;
            d_centroid[(a, b)] = d_moment / cycle_area;
        }
    }
    let d_volume = Point::<N>::from_fn(|i, _| sign * d_volume[i]);
    (d_volume, d_centroid)
}
