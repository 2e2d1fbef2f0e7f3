//! Vertex derivatives against central finite differences (step 1e-6; the acceptance bound is
//! a relative error of 1e-6, and the observed one is near 1e-9 since the truncation error of
//! central differences is O(step²) and the cancellation error O(1e-16/step)).

use super::common::*;
use meshless::mesh::derivatives::{cell_vertex_derivatives, vertex_derivative_by_recursion};
use meshless::mesh::{Geometry, Mesh};
use meshless::Point;
use nalgebra::SMatrix;

const STEP: f64 = 1e-6;
const TOLERANCE: f64 = 1e-6;

fn check_against_finite_differences<const N: usize>(mesh: &Mesh<N>, volume_scale: f64) {
    let derivatives = cell_vertex_derivatives(mesh);
    let topology = mesh.topology();
    let mut worst: f64 = 0.0;
    for cell in 0..mesh.n_cells() {
        for (slot, &k) in topology.cell_vertices(cell).iter().enumerate() {
            let mut fd_volume = Point::<N>::zeros();
            let mut fd_centroid = SMatrix::<f64, N, N>::zeros();
            for j in 0..N {
                let shifted = |delta: f64| {
                    let mut x = mesh.vertices().to_vec();
                    x[k][j] += delta;
                    Geometry::compute(topology, &x).unwrap()
                };
                let (plus, minus) = (shifted(STEP), shifted(-STEP));
                fd_volume[j] =
                    (plus.signed_volume(cell) - minus.signed_volume(cell)) / (2.0 * STEP);
                let dx = (plus.centroid(N, cell) - minus.centroid(N, cell)) / (2.0 * STEP);
                fd_centroid.set_column(j, &dx);
            }
            let dv = derivatives.volume(cell)[slot];
            let dx = derivatives.centroid(cell)[slot];
            let volume_error = (dv - fd_volume).norm() / dv.norm().max(volume_scale);
            let centroid_error = max_abs(&(dx - fd_centroid)) / max_abs(&dx).max(1.0);
            worst = worst.max(volume_error).max(centroid_error);
        }
    }
    assert!(worst < TOLERANCE, "relative error {worst:e}");
}

#[test]
fn triangle_and_quadrilateral_derivatives_match_finite_differences() {
    check_against_finite_differences(&jittered_triangles(3, 1), 1.0 / 3.0);
    check_against_finite_differences(&jittered_quads(3, 2), 1.0 / 3.0);
    check_against_finite_differences(&disk(0.25), 0.25);
}

#[test]
fn tetrahedron_and_non_planar_hexahedron_derivatives_match_finite_differences() {
    check_against_finite_differences(&tetrahedra(1, 3), 1.0);
    check_against_finite_differences(&perturbed(&jittered_hexes(2, 4), 0.05, 5), 0.25);
}

#[test]
fn polygon_closed_forms_match_the_dual_number_recursion() {
    // 2-D meshes use the closed forms of digest §2.6; the generic route pushes dual numbers
    // through Prop. 1.13. Both must agree to round-off, for either cycle direction.
    for mesh in [
        jittered_quads(3, 6),
        disk(0.3),
        clockwise(jittered_triangles(2, 7)),
    ] {
        let derivatives = cell_vertex_derivatives(&mesh);
        for cell in 0..mesh.n_cells() {
            for slot in 0..mesh.topology().cell_vertices(cell).len() {
                let (dv, dx) = vertex_derivative_by_recursion(&mesh, cell, slot);
                assert!((derivatives.volume(cell)[slot] - dv).norm() < 1e-15);
                assert!(max_abs(&(derivatives.centroid(cell)[slot] - dx)) < 1e-13);
            }
        }
    }
}

/// The same mesh with every cycle reversed.
fn clockwise(mesh: Mesh<2>) -> Mesh<2> {
    let cells: Vec<Vec<usize>> = (0..mesh.n_cells())
        .map(|c| mesh.topology().cell_vertices(c).iter().rev().copied().collect())
        .collect();
    let topology = meshless::mesh::Topology::from_polygons(mesh.vertices().len(), &cells).unwrap();
    Mesh::new(mesh.vertices().to_vec(), topology).unwrap()
}

#[test]
fn polygon_volume_derivative_matches_the_closed_form() {
    // Digest §2.6: ∂V/∂x_k = ½ (y_{k+1} − y_{k−1}, x_{k−1} − x_{k+1}) for a counter-clockwise cycle.
    let mesh = jittered_quads(3, 6);
    let derivatives = cell_vertex_derivatives(&mesh);
    for cell in 0..mesh.n_cells() {
        let cycle = mesh.topology().cell_vertices(cell);
        let m = cycle.len();
        for (slot, _) in cycle.iter().enumerate() {
            let prev = mesh.vertices()[cycle[(slot + m - 1) % m]];
            let next = mesh.vertices()[cycle[(slot + 1) % m]];
            let closed = p2(next.y - prev.y, prev.x - next.x) * 0.5;
            assert!((derivatives.volume(cell)[slot] - closed).norm() < 1e-15);
        }
    }
}

fn check_interior_vertices<const N: usize>(mesh: &Mesh<N>) {
    // For an interior vertex k: Σ_C ∂V(C)/∂x_k = 0 and Σ_C ∂(V(C) x(C))/∂x_k = 0 (digest §7.3
    // item 14), since the meshed domain does not move.
    let derivatives = cell_vertex_derivatives(mesh);
    let t = mesh.topology();
    let boundary = t.boundary_cells(0);
    let mut dv = vec![Point::<N>::zeros(); t.n_vertices()];
    let mut dm = vec![SMatrix::<f64, N, N>::zeros(); t.n_vertices()];
    for cell in 0..mesh.n_cells() {
        let v = mesh.cell_volume(cell);
        let x = mesh.geometry().centroid(N, cell);
        for (slot, &k) in t.cell_vertices(cell).iter().enumerate() {
            let dvk = derivatives.volume(cell)[slot];
            dv[k] += dvk;
            dm[k] += x * dvk.transpose() + derivatives.centroid(cell)[slot] * v;
        }
    }
    let mut n_interior = 0;
    for k in (0..t.n_vertices()).filter(|&k| !boundary[k]) {
        n_interior += 1;
        assert!(dv[k].norm() < 1e-14, "vertex {k}: Σ ∂V = {}", dv[k].norm());
        assert!(
            max_abs(&dm[k]) < 1e-14,
            "vertex {k}: Σ ∂(V x) = {}",
            max_abs(&dm[k])
        );
    }
    assert!(n_interior > 0);
}

#[test]
fn interior_vertex_derivatives_of_total_moments_vanish() {
    check_interior_vertices(&disk(0.1));
    check_interior_vertices(&perturbed(&jittered_hexes(3, 7), 0.05, 8));
}
