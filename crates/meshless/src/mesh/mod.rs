//! Meshes as thesis Chapter 1 defines them: a cell-tuple topology ([`Topology`]) of dimension
//! `d ≤ 3` embedded in `R^N` (`N ≥ d`, `N ≤ 3`), the exact geometry of possibly non-planar
//! cells ([`Geometry`]), vertex derivatives ([`derivatives`]), mesh quadrature
//! ([`quadrature`]), builders ([`structured`], [`delaunay`]) and gmsh import ([`gmsh`]).
//!
//! ```
//! use meshless::mesh::structured;
//! use meshless::Point;
//! let mesh = structured::triangles(Point::<2>::new(0.0, 0.0), Point::<2>::new(2.0, 1.0), [4, 2], None)?;
//! assert!((mesh.volume() - 2.0).abs() < 1e-14);
//! # Ok::<(), meshless::mesh::MeshError>(())
//! ```

pub mod cell_rules;
pub mod delaunay;
pub mod derivatives;
mod error;
pub mod exterior;
pub mod geometry;
pub mod gmsh;
pub mod quadrature;
pub mod scalar;
pub mod structured;
pub mod topology;

pub use error::MeshError;
pub use geometry::{CellMoments, Geometry};
pub use topology::{SignedIncidence, Topology, Tuple};

use crate::Point;

/// Relative size below which a full-dimensional cell counts as having zero volume: `|V(C)|`
/// under `1e-12` times the mean cell volume (round-off on a cell of the mesh's own scale).
const DEGENERATE_VOLUME_RATIO: f64 = 1e-12;

/// A mesh: vertex positions, topology, geometry of every p-cell, and gmsh boundary tags.
#[derive(Clone, Debug)]
pub struct Mesh<const N: usize> {
    vertices: Vec<Point<N>>,
    topology: Topology,
    geometry: Geometry<N>,
    boundary_tags: Vec<(usize, i32)>,
}

impl<const N: usize> Mesh<N> {
    /// Builds the geometry; in full dimension (`d = N`) orients each connected component so
    /// that its cells have positive volume; then orients every boundary face positively
    /// relative to its cell, so that boundary vector areas point outward.
    ///
    /// # Errors
    /// [`MeshError::NonFiniteVertex`], [`MeshError::DegenerateCell`] (a p-cell with zero
    /// volume), [`MeshError::InvertedCell`] (a cell whose sign disagrees with its component).
    ///
    /// # Panics
    /// If `vertices.len()` differs from `topology.n_vertices()`, `d > N` or `N > 3`.
    pub fn new(vertices: Vec<Point<N>>, mut topology: Topology) -> Result<Self, MeshError> {
        if let Some(vertex) = vertices.iter().position(|x| x.iter().any(|c| !c.is_finite())) {
            return Err(MeshError::NonFiniteVertex { vertex });
        }
        let mut geometry = Geometry::compute(&topology, &vertices)?;
        let d = topology.dimension();
        if d == N {
            let n_cells = topology.n_cells();
            let components = topology.components().to_vec();
            let n_components = components.iter().copied().max().map_or(0, |c| c + 1);
            let mut signed_sum = vec![0.0; n_components];
            let mut absolute_sum = 0.0;
            for cell in 0..n_cells {
                let v = geometry.signed_volume(cell);
                signed_sum[components[cell]] += v;
                absolute_sum += v.abs();
            }
            for (component, &sum) in signed_sum.iter().enumerate() {
                if sum < 0.0 {
                    topology.flip_component(component);
                    for cell in (0..n_cells).filter(|&c| components[c] == component) {
                        geometry.negate_cell(d, cell);
                    }
                }
            }
            let threshold = DEGENERATE_VOLUME_RATIO * absolute_sum / n_cells.max(1) as f64;
            for cell in 0..n_cells {
                let volume = geometry.signed_volume(cell);
                if volume.abs() <= threshold {
                    return Err(MeshError::DegenerateCell {
                        dimension: d,
                        cell,
                        measure: volume.abs(),
                    });
                }
                if volume < 0.0 {
                    return Err(MeshError::InvertedCell { cell, volume });
                }
            }
        }
        for face in topology.orient_boundary_faces_outward() {
            geometry.negate_cell(d - 1, face);
        }
        Ok(Self {
            vertices,
            topology,
            geometry,
            boundary_tags: Vec::new(),
        })
    }

    /// Attaches boundary tags `(face, physical group)` (from gmsh).
    pub fn with_boundary_tags(mut self, tags: Vec<(usize, i32)>) -> Self {
        self.boundary_tags = tags;
        self
    }

    /// The vertex positions.
    pub fn vertices(&self) -> &[Point<N>] {
        &self.vertices
    }

    /// The topology.
    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// The geometry of every p-cell.
    pub fn geometry(&self) -> &Geometry<N> {
        &self.geometry
    }

    /// The intrinsic dimension `d`.
    pub fn dimension(&self) -> usize {
        self.topology.dimension()
    }

    /// The number of top cells.
    pub fn n_cells(&self) -> usize {
        self.topology.n_cells()
    }

    /// `(face, physical group)` pairs kept from a gmsh import.
    pub fn boundary_tags(&self) -> &[(usize, i32)] {
        &self.boundary_tags
    }

    /// `V(C)` of a top cell as a scalar: signed in full dimension, `‖V(C)‖` otherwise.
    pub fn cell_volume(&self, cell: usize) -> f64 {
        if self.dimension() == N {
            self.geometry.signed_volume(cell)
        } else {
            self.geometry.measure(self.dimension(), cell)
        }
    }

    /// `Σ_C V(C)`, the measure of the meshed domain.
    pub fn volume(&self) -> f64 {
        (0..self.n_cells()).map(|c| self.cell_volume(c)).sum()
    }

    /// `Σ_{F ⊂ ∂M} ‖V(F)‖`, the measure of the boundary.
    pub fn boundary_measure(&self) -> f64 {
        let p = self.dimension() - 1;
        self.topology
            .boundary_faces()
            .map(|f| self.geometry.measure(p, f))
            .sum()
    }

    /// The outward vector areas `o(F, C) Γ(F) = Γ(F)` of the boundary faces (`d = N`).
    ///
    /// # Panics
    /// If `d ≠ N`.
    pub fn outward_boundary_faces(&self) -> Vec<(usize, Point<N>)> {
        assert_eq!(
            self.dimension(),
            N,
            "outward normals need a full-dimensional mesh"
        );
        self.topology
            .boundary_faces()
            .map(|f| {
                let (_, o) = self.topology.face_cells(f).next().expect("a face has a cell");
                (f, self.geometry.vector_area(f) * f64::from(o))
            })
            .collect()
    }

    /// Cell regularity `q = 2d V / (D S)` in `(0, 1]`, with `D` the largest vertex distance and
    /// `S = Σ_F ‖V(F)‖`; the isoperimetric–isodiametric inequality (1.39) gives `q ≤ 1`, with
    /// equality for balls (equilateral triangle `1/√3`, square `1/√2`). `q → 0` for slivers.
    pub fn cell_quality(&self, cell: usize) -> f64 {
        let d = self.dimension();
        let vertices = self.topology.cell_vertices(cell);
        let mut diameter: f64 = 0.0;
        for (i, &a) in vertices.iter().enumerate() {
            for &b in &vertices[i + 1..] {
                diameter = diameter.max((self.vertices[a] - self.vertices[b]).norm());
            }
        }
        let surface: f64 = self
            .topology
            .facets(d, cell)
            .map(|(f, _)| self.geometry.measure(d - 1, f))
            .sum();
        2.0 * d as f64 * self.cell_volume(cell) / (diameter * surface)
    }

    /// The smallest [`Mesh::cell_quality`] over the cells.
    pub fn min_quality(&self) -> f64 {
        (0..self.n_cells())
            .map(|c| self.cell_quality(c))
            .fold(f64::INFINITY, f64::min)
    }
}
