//! Unstructured triangulations of 2-D domains by constrained Delaunay refinement (Ruppert/Chew,
//! through spade): boundary loops are split into segments no longer than the target size,
//! then triangles are refined until their area is below `√3/4 · size²` and their smallest
//! angle is above the quality bound.

use super::error::MeshError;
use super::topology::Topology;
use super::Mesh;
use crate::Point;
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};
use std::collections::HashSet;

/// A 2-D domain to triangulate.
#[derive(Clone, Debug, PartialEq)]
pub enum PlanarDomain {
    /// The axis-aligned box `[lower, upper]`.
    Box { lower: Point<2>, upper: Point<2> },
    /// The disk of centre `centre` and radius `radius`, approximated by an inscribed polygon
    /// with edges of about the target size.
    Disk { centre: Point<2>, radius: f64 },
    /// A simple polygon with polygonal holes (vertex loops, either orientation).
    Polygon {
        outer: Vec<Point<2>>,
        holes: Vec<Vec<Point<2>>>,
    },
}

impl PlanarDomain {
    /// The exact area of the domain.
    pub fn area(&self) -> f64 {
        fn shoelace(loop_: &[Point<2>]) -> f64 {
            let m = loop_.len();
            0.5 * (0..m).map(|i| loop_[i].perp(&loop_[(i + 1) % m])).sum::<f64>()
        }
        match self {
            Self::Box { lower, upper } => (upper - lower).product(),
            Self::Disk { radius, .. } => std::f64::consts::PI * radius * radius,
            Self::Polygon { outer, holes } => {
                shoelace(outer).abs() - holes.iter().map(|h| shoelace(h).abs()).sum::<f64>()
            }
        }
    }

    fn boundary_loops(&self, size: f64) -> Vec<Vec<Point<2>>> {
        match self {
            Self::Box { lower, upper } => vec![vec![
                *lower,
                Point::<2>::new(upper.x, lower.y),
                *upper,
                Point::<2>::new(lower.x, upper.y),
            ]],
            Self::Disk { centre, radius } => {
                let n = ((std::f64::consts::TAU * radius / size).ceil() as usize).max(8);
                vec![(0..n)
                    .map(|i| {
                        let angle = std::f64::consts::TAU * i as f64 / n as f64;
                        centre + Point::<2>::new(angle.cos(), angle.sin()) * *radius
                    })
                    .collect()]
            }
            Self::Polygon { outer, holes } => {
                std::iter::once(outer.clone()).chain(holes.iter().cloned()).collect()
            }
        }
    }
}

/// Refinement targets.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct TriangulationParams {
    /// Target edge length `h`: triangles are refined below the area `√3/4 h²`.
    pub size: f64,
    /// Smallest allowed angle in degrees (the quality bound; at most 30 guarantees
    /// termination).
    pub min_angle_degrees: f64,
}

impl TriangulationParams {
    /// Target size `size` and the default quality bound of 25°.
    pub fn with_size(size: f64) -> Self {
        Self {
            size,
            min_angle_degrees: 25.0,
        }
    }

    /// Changes the angle bound.
    pub fn with_min_angle(mut self, degrees: f64) -> Self {
        self.min_angle_degrees = degrees;
        self
    }
}

/// Triangulates a 2-D domain.
///
/// # Errors
/// A non-positive size or an angle bound outside `[0, 30]`, degenerate domains, crossing
/// boundary loops, or a refinement that does not complete; [`crate::Error::MemoryLimit`] for a
/// size so small that the mesh cannot fit ([`crate::memory`]).
pub fn triangulate(
    domain: &PlanarDomain,
    params: TriangulationParams,
) -> Result<Mesh<2>, MeshError> {
    let size = params.size;
    if !(size > 0.0 && size.is_finite()) {
        return Err(MeshError::InvalidParameter {
            name: "size",
            message: format!("must be a positive finite number, got {size}"),
        });
    }
    if !(0.0..=30.0).contains(&params.min_angle_degrees) {
        return Err(MeshError::InvalidParameter {
            name: "min_angle_degrees",
            message: format!("{} is outside [0, 30]", params.min_angle_degrees),
        });
    }
    let area = domain.area();
    if area.is_nan() || area <= 0.0 {
        return Err(MeshError::InvalidParameter {
            name: "domain",
            message: format!("area {area} is not positive"),
        });
    }
    let max_area = 3f64.sqrt() / 4.0 * size * size;
    crate::memory::check(
        || format!("a triangulation of cell size {size:e} (area {area:.3e})"),
        crate::memory::bytes_for(area / max_area, crate::memory::mesh_bytes_per_vertex(2)),
    )?;
    let mut points = Vec::new();
    let mut edges = Vec::new();
    for boundary in domain.boundary_loops(size) {
        let m = boundary.len();
        for i in 0..m {
            let (a, b) = (boundary[i], boundary[(i + 1) % m]);
            let pieces = (((b - a).norm() / size).ceil() as usize).max(1);
            for s in 0..pieces {
                let x = a + (b - a) * (s as f64 / pieces as f64);
                points.push(Point2::new(x.x, x.y));
            }
        }
        let start = edges.len();
        let count = points.len() - start;
        edges.extend((0..count).map(|i| [start + i, start + (i + 1) % count]));
    }
    let mut conflict = None;
    let mut cdt =
        ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(points, edges, |e| {
            conflict.get_or_insert(e);
        })
        .map_err(|e| MeshError::Triangulation(format!("{e:?}")))?;
    if let Some([a, b]) = conflict {
        return Err(MeshError::Triangulation(format!(
            "boundary segments {a}–{b} cross another segment"
        )));
    }
    let expected_vertices = (4.0 * area / max_area) as usize + 10 * cdt.num_vertices() + 1000;
    let result = cdt.refine(
        RefinementParameters::<f64>::new()
            .exclude_outer_faces(true)
            .with_max_allowed_area(max_area)
            .with_angle_limit(AngleLimit::from_deg(params.min_angle_degrees))
            .with_max_additional_vertices(expected_vertices),
    );
    if !result.refinement_complete {
        return Err(MeshError::Triangulation(format!(
            "refinement stopped after {expected_vertices} added vertices; lower the angle bound"
        )));
    }
    let excluded: HashSet<_> = result.excluded_faces.into_iter().collect();
    let vertices: Vec<Point<2>> = cdt
        .vertices()
        .map(|v| Point::<2>::new(v.position().x, v.position().y))
        .collect();
    let triangles: Vec<[usize; 3]> = cdt
        .inner_faces()
        .filter(|f| !excluded.contains(&f.fix()))
        .map(|f| f.vertices().map(|v| v.fix().index()))
        .collect();
    // Renumber vertices by first use: this drops any vertex that only excluded (outer or hole)
    // faces touch, and keeps neighbouring triangles close in memory.
    let mut used = vec![usize::MAX; vertices.len()];
    let mut kept = Vec::with_capacity(vertices.len());
    let triangles: Vec<[usize; 3]> = triangles
        .iter()
        .map(|t| {
            t.map(|v| {
                if used[v] == usize::MAX {
                    used[v] = kept.len();
                    kept.push(vertices[v]);
                }
                used[v]
            })
        })
        .collect();
    let topology = Topology::from_polygons(kept.len(), &triangles)?;
    Mesh::new(kept, topology)
}
