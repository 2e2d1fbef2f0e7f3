//! Approximate integration on a mesh (thesis §1.3): the nodal simplex rule (Prop. 1.16), the
//! one-point centroid rule (Prop. 1.17), the one-point Gauss divergence (eq. 1.38, and a variant
//! exact on affine fields with non-planar faces) and the derivative of an integral with respect
//! to a boundary vertex (Prop. 1.18, eq. 1.42). Sums over cells are evaluated in parallel and
//! added in cell order, so results do not depend on the thread count.

use super::derivatives::{seeded_moments, SeededMemo};
use super::error::MeshError;
use super::exterior;
use super::scalar::{Dual, Real};
use super::Mesh;
use crate::Point;
use nalgebra::SMatrix;
use rayon::prelude::*;

fn ordered_sum(terms: Vec<f64>) -> f64 {
    terms.into_iter().sum()
}

/// `Σ_C V(C) f(x(C))`, exact on affine `f` for any cell shape in full dimension (Prop. 1.17).
pub fn one_point_integral<const N: usize>(
    mesh: &Mesh<N>,
    f: impl Fn(&Point<N>) -> f64 + Sync,
) -> f64 {
    let d = mesh.dimension();
    let geometry = mesh.geometry();
    ordered_sum(
        (0..mesh.n_cells())
            .into_par_iter()
            .map(|c| mesh.cell_volume(c) * f(&geometry.centroid(d, c)))
            .collect(),
    )
}

/// `Σ_S V(S)/(d+1) Σ_{k ∈ S} f(x_k)`, exact on affine `f` (Prop. 1.16).
///
/// # Errors
/// [`MeshError::NotSimplicial`] if a cell is not a simplex.
pub fn nodal_simplex_integral<const N: usize>(
    mesh: &Mesh<N>,
    f: impl Fn(&Point<N>) -> f64 + Sync,
) -> Result<f64, MeshError> {
    let d = mesh.dimension();
    let topology = mesh.topology();
    if let Some(cell) = (0..mesh.n_cells()).find(|&c| topology.cell_vertices(c).len() != d + 1) {
        return Err(MeshError::NotSimplicial {
            cell,
            vertices: topology.cell_vertices(cell).len(),
        });
    }
    Ok(ordered_sum(
        (0..mesh.n_cells())
            .into_par_iter()
            .map(|c| {
                let nodal: f64 = topology
                    .cell_vertices(c)
                    .iter()
                    .map(|&k| f(&mesh.vertices()[k]))
                    .sum();
                mesh.cell_volume(c) * nodal / (d + 1) as f64
            })
            .collect(),
    ))
}

/// `Σ_{F ∈ ∂C} o(F, C) Γ(F) · u(x(F))`, the one-point Gauss divergence of cell `cell`
/// (eq. 1.38); exact on affine `u` when the faces are planar (always in 2-D).
///
/// # Panics
/// If the mesh is not full-dimensional.
pub fn gauss_divergence<const N: usize>(
    mesh: &Mesh<N>,
    cell: usize,
    u: impl Fn(&Point<N>) -> Point<N>,
) -> f64 {
    assert_eq!(
        mesh.dimension(),
        N,
        "Gauss divergence needs a full-dimensional mesh"
    );
    let geometry = mesh.geometry();
    mesh.topology()
        .facets(N, cell)
        .map(|(f, o)| f64::from(o) * geometry.vector_area(f).dot(&u(&geometry.centroid(N - 1, f))))
        .sum()
}

/// The one-point Gauss divergence corrected by the face first moment,
/// `Σ_F o(F, C) [Γ(F) · u(x_F) + (M_F − Γ(F) x_Fᵀ) : ∇u(x_F)]`, with `(∇u)_ij = ∂u_i/∂x_j`.
/// It equals `V(C) ∇·u` for affine `u` even with non-planar faces, because
/// `Σ_F o M_F = V I` (digest §3.4, flagged there).
///
/// # Panics
/// If the mesh is not full-dimensional.
pub fn gauss_divergence_first_moment<const N: usize>(
    mesh: &Mesh<N>,
    cell: usize,
    u: impl Fn(&Point<N>) -> Point<N>,
    jacobian: impl Fn(&Point<N>) -> SMatrix<f64, N, N>,
) -> f64 {
    assert_eq!(
        mesh.dimension(),
        N,
        "Gauss divergence needs a full-dimensional mesh"
    );
    let geometry = mesh.geometry();
    mesh.topology()
        .facets(N, cell)
        .map(|(f, o)| {
            let gamma = geometry.vector_area(f);
            let x = geometry.centroid(N - 1, f);
            let correction = geometry.face_first_moment(f) - gamma * x.transpose();
            f64::from(o) * (gamma.dot(&u(&x)) + correction.component_mul(&jacobian(&x)).sum())
        })
        .sum()
}

/// `∂/∂x_k ∫_Ω f` for every vertex `k` by eq. 1.42 (Prop. 1.18): a sum over the sub-simplices
/// `t = (C^0, …, C^{d−1})` of the boundary faces with outward vector areas
/// `Γ(t) = o(C^{d−1}, C^d) o_{d−1}(t) ⋆⁻¹V(t)`,
/// `(1/(n(n+1))) Σ_t Σ_q [f(x(C^q)) + Σ_p f(x(C^p))] (∂x(C^q)/∂x_k)ᵀ Γ(t)`.
/// It needs `f` only at centroids of boundary cells; interior vertices get zero. It is exact
/// for affine `f`.
///
/// # Panics
/// If the mesh is not full-dimensional.
pub fn boundary_vertex_integral_derivatives<const N: usize>(
    mesh: &Mesh<N>,
    f: impl Fn(&Point<N>) -> f64 + Sync,
) -> Vec<Point<N>> {
    let d = mesh.dimension();
    assert_eq!(d, N, "eq. 1.42 needs a full-dimensional mesh");
    let topology = mesh.topology();
    let faces: Vec<usize> = topology.boundary_faces().collect();
    let contributions: Vec<Vec<(usize, Point<N>)>> = faces
        .par_iter()
        .map(|&face| {
            let (_, o_face) = topology.face_cells(face).next().expect("a face has a cell");
            let mut tuples = Vec::new();
            face_tuples(mesh, d - 1, face, [0; 4], 1, &mut tuples);
            let mut face_vertices: Vec<usize> = tuples.iter().map(|(chain, _)| chain[0]).collect();
            face_vertices.sort_unstable();
            face_vertices.dedup();
            face_vertices
                .into_iter()
                .map(|k| {
                    let mut dual_memo = SeededMemo::new();
                    seeded_moments(mesh, d - 1, face, k, &mut dual_memo);
                    let lookup = |p: usize, c: usize| {
                        dual_memo
                            .iter()
                            .find(|(key, _, _)| *key == (p, c))
                            .expect("closure")
                            .1
                            .centroid
                    };
                    let mut gradient = Point::<N>::zeros();
                    for (chain, o_tuple) in &tuples {
                        let centroids: Vec<[Dual<N>; N]> =
                            (0..d).map(|p| lookup(p, chain[p])).collect();
                        let values: Vec<Point<N>> =
                            centroids.iter().map(|x| Point::from(x.map(|c| c.value()))).collect();
                        let mut volume = exterior::one::<f64>();
                        for p in 1..d {
                            let arm: [f64; N] = (values[p - 1] - values[p]).into();
                            volume = exterior::wedge(p - 1, &arm, &volume).map(|v| v / p as f64);
                        }
                        let gamma = Point::from(exterior::vector_area::<f64, N>(&volume))
                            * f64::from(o_face * o_tuple);
                        let f_values: Vec<f64> = values.iter().map(&f).collect();
                        let f_sum: f64 = f_values.iter().sum();
                        for q in 0..d {
                            let weight = f_values[q] + f_sum;
                            for j in 0..N {
                                let jt_gamma: f64 =
                                    (0..N).map(|i| centroids[q][i].gradient[j] * gamma[i]).sum();
                                gradient[j] += weight * jt_gamma;
                            }
                        }
                    }
                    (k, gradient / (N * (N + 1)) as f64)
                })
                .collect()
        })
        .collect();
    let mut derivatives = vec![Point::<N>::zeros(); topology.n_vertices()];
    for face in contributions {
        for (k, g) in face {
            derivatives[k] += g;
        }
    }
    derivatives
}

/// The partial tuples `(C^0, …, C^p)` ending at p-cell `cell`, with `o_p(t)`.
fn face_tuples<const N: usize>(
    mesh: &Mesh<N>,
    p: usize,
    cell: usize,
    mut chain: [usize; 4],
    orientation: i8,
    out: &mut Vec<([usize; 4], i8)>,
) {
    chain[p] = cell;
    if p == 0 {
        out.push((chain, orientation));
        return;
    }
    for (facet, o) in mesh.topology().facets(p, cell) {
        face_tuples(mesh, p - 1, facet, chain, orientation * o, out);
    }
}
