//! Structured meshes of boxes: triangles and quadrilaterals in 2-D, hexahedra and Kuhn
//! tetrahedra in 3-D, with an optional seeded jitter of the interior vertices (which makes hexahedral faces non-planar
//! while the meshed box stays exact).

use super::error::MeshError;
use super::topology::Topology;
use super::Mesh;
use crate::Point;

/// A seeded random displacement of every interior vertex, uniform in
/// `[−amplitude, amplitude]·h` per coordinate (`h` the grid spacing of that coordinate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jitter {
    /// Amplitude as a fraction of the spacing; below `0.5` cells cannot invert in 2-D.
    pub amplitude: f64,
    /// Seed of the generator (results are bit-identical for a given seed).
    pub seed: u64,
}

/// SplitMix64, a small deterministic generator (no dependency needed for a jitter).
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn check_box<const N: usize>(
    lower: &Point<N>,
    upper: &Point<N>,
    counts: &[usize; N],
) -> Result<(), MeshError> {
    for k in 0..N {
        if upper[k] <= lower[k] || !lower[k].is_finite() || !upper[k].is_finite() {
            return Err(MeshError::InvalidParameter {
                name: "box",
                message: format!(
                    "coordinate {k}: lower {} must be below upper {}",
                    lower[k], upper[k]
                ),
            });
        }
        if counts[k] == 0 {
            return Err(MeshError::InvalidParameter {
                name: "cells per side",
                message: format!("coordinate {k}: at least one cell needed"),
            });
        }
    }
    Ok(())
}

/// The grid vertices of a box, `x` fastest, with interior vertices jittered.
/// Refuses a grid whose mesh would not fit in memory ([`crate::memory`]).
fn check_grid_memory<const N: usize>(counts: &[usize; N]) -> Result<(), crate::Error> {
    let vertices: f64 = counts.iter().map(|&n| n as f64 + 1.0).product();
    crate::memory::check(
        || format!("a structured mesh of {counts:?} cells"),
        crate::memory::bytes_for(vertices, crate::memory::mesh_bytes_per_vertex(N)),
    )
}

fn grid_vertices<const N: usize>(
    lower: &Point<N>,
    upper: &Point<N>,
    counts: &[usize; N],
    jitter: Option<Jitter>,
) -> Result<Vec<Point<N>>, MeshError> {
    check_box(lower, upper, counts)?;
    if let Some(j) = jitter {
        if !(0.0..0.5).contains(&j.amplitude) {
            return Err(MeshError::InvalidParameter {
                name: "jitter",
                message: format!("amplitude {} must lie in [0, 0.5)", j.amplitude),
            });
        }
    }
    let spacing: [f64; N] = std::array::from_fn(|k| (upper[k] - lower[k]) / counts[k] as f64);
    let sizes: [usize; N] = std::array::from_fn(|k| counts[k] + 1);
    let total: usize = sizes.iter().product();
    let mut rng = SplitMix64(jitter.map_or(0, |j| j.seed));
    let mut vertices = Vec::with_capacity(total);
    for linear in 0..total {
        let mut rest = linear;
        let index: [usize; N] = std::array::from_fn(|k| {
            let i = rest % sizes[k];
            rest /= sizes[k];
            i
        });
        let interior = index.iter().zip(counts).all(|(&i, &n)| i > 0 && i < n);
        let mut x = Point::<N>::from_fn(|k, _| lower[k] + index[k] as f64 * spacing[k]);
        if let (Some(j), true) = (jitter, interior) {
            for k in 0..N {
                x[k] += (2.0 * rng.next_unit() - 1.0) * j.amplitude * spacing[k];
            }
        }
        vertices.push(x);
    }
    Ok(vertices)
}

/// `nx × ny` rectangles of a box, each split into two counter-clockwise triangles.
///
/// # Errors
/// An empty box, zero cells, or a jitter amplitude outside `[0, 0.5)`.
pub fn triangles(
    lower: Point<2>,
    upper: Point<2>,
    [nx, ny]: [usize; 2],
    jitter: Option<Jitter>,
) -> Result<Mesh<2>, MeshError> {
    check_grid_memory(&[nx, ny])?;
    let vertices = grid_vertices(&lower, &upper, &[nx, ny], jitter)?;
    let v = |i: usize, j: usize| j * (nx + 1) + i;
    let mut cells = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            cells.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
            cells.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    let topology = Topology::from_polygons(vertices.len(), &cells)?;
    Mesh::new(vertices, topology)
}

/// `nx × ny` counter-clockwise quadrilaterals of a box.
///
/// # Errors
/// As [`triangles`].
pub fn quadrilaterals(
    lower: Point<2>,
    upper: Point<2>,
    [nx, ny]: [usize; 2],
    jitter: Option<Jitter>,
) -> Result<Mesh<2>, MeshError> {
    check_grid_memory(&[nx, ny])?;
    let vertices = grid_vertices(&lower, &upper, &[nx, ny], jitter)?;
    let v = |i: usize, j: usize| j * (nx + 1) + i;
    let mut cells = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            cells.push([v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    let topology = Topology::from_polygons(vertices.len(), &cells)?;
    Mesh::new(vertices, topology)
}

/// `nx × ny × nz` hexahedra of a 3-D box (VTK node order).
///
/// # Errors
/// As [`triangles`].
pub fn hexahedra(
    lower: Point<3>,
    upper: Point<3>,
    [nx, ny, nz]: [usize; 3],
    jitter: Option<Jitter>,
) -> Result<Mesh<3>, MeshError> {
    check_grid_memory(&[nx, ny, nz])?;
    let vertices = grid_vertices(&lower, &upper, &[nx, ny, nz], jitter)?;
    let v = |i: usize, j: usize, k: usize| (k * (ny + 1) + j) * (nx + 1) + i;
    let mut cells = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                cells.push([
                    v(i, j, k),
                    v(i + 1, j, k),
                    v(i + 1, j + 1, k),
                    v(i, j + 1, k),
                    v(i, j, k + 1),
                    v(i + 1, j, k + 1),
                    v(i + 1, j + 1, k + 1),
                    v(i, j + 1, k + 1),
                ]);
            }
        }
    }
    let topology = Topology::from_hexahedra(vertices.len(), &cells)?;
    Mesh::new(vertices, topology)
}

/// `nx × ny × nz` boxes of a 3-D box, each split into the six Kuhn (Freudenthal) tetrahedra
/// around its main diagonal: one per path `000 → … → 111` that raises the three coordinates
/// in some order. Neighbouring boxes split their shared square along the same diagonal, so the
/// mesh is conforming; unjittered, every tetrahedron has volume `V(box)/6`.
///
/// # Errors
/// As [`triangles`].
pub fn tetrahedra(
    lower: Point<3>,
    upper: Point<3>,
    [nx, ny, nz]: [usize; 3],
    jitter: Option<Jitter>,
) -> Result<Mesh<3>, MeshError> {
    check_grid_memory(&[nx, ny, nz])?;
    let vertices = grid_vertices(&lower, &upper, &[nx, ny, nz], jitter)?;
    let v = |i: usize, j: usize, k: usize| (k * (ny + 1) + j) * (nx + 1) + i;
    const AXIS_ORDERS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut cells = Vec::with_capacity(6 * nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                for axes in AXIS_ORDERS {
                    let mut corner = [i, j, k];
                    let mut tet = [v(i, j, k); 4];
                    for (step, a) in axes.into_iter().enumerate() {
                        corner[a] += 1;
                        tet[step + 1] = v(corner[0], corner[1], corner[2]);
                    }
                    cells.push(tet);
                }
            }
        }
    }
    let topology = Topology::from_tetrahedra(vertices.len(), &cells)?;
    Mesh::new(vertices, topology)
}
