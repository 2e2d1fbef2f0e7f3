//! Voronoi volumes clipped to a 2-D box or polygon (thesis App. F, §3.2):
//! `V_i = |Vor_i ∩ Ω|`, `Vor_i = {x : ‖x − x_i‖ ≤ ‖x − x_j‖ ∀j}`.
//!
//! Node derivatives (de Goes et al.), with `F_ij` the common face and `d_ij = ‖x_j − x_i‖`:
//! `∂V_i/∂x_j = ∫_{F_ij} (x_j − y)/d_ij dS` (`j ≠ i`), `∂V_i/∂x_i = Σ_j ∫_{F_ij} (y − x_i)/d_ij dS`.
//! The boundary density is `φ_i = 1_{Vor_i}` on `∂Ω` and the advection shape functions are
//! `Ψ_j = 1_{Vor_j} I`, so `Γ` is diagonal, `Γ_ii = ∫_{∂Ω ∩ Vor_i} n dS`, and
//! `Σ_j A_ij = 0`. `∇x` is symmetric (rotation invariance) on cells away from `∂Ω` only: on a
//! boundary cell this `Ψ` drags `∂Ω` rigidly with one node, which is no rotation of `Ω`
//! (checked in the tests). The cells tile `Ω`, so `V_tot = |Ω|` and `∇*1 = 0` (exact compatibility);
//! on cells away from `∂Ω`, `V_i ∇*_i x = V_i I` exactly (digest flag 9: not on boundary cells).
//!
//! Written here rather than taken from a crate: a cell is the domain's loops clipped by the
//! bisector half-planes of the nearest nodes (Sutherland–Hodgman), with every edge tagged by
//! what made it, which is what the derivatives need. Clipping a non-convex loop can leave pairs
//! of opposite edges along a bisector; all integrals are taken with the edge orientation, so
//! those pairs cancel and holes (clockwise loops) subtract.

use super::{VolumeFunction, VolumeSensitivities};
use crate::geometry::Domain;
use crate::neighbors::CellList;
use crate::sparse::{Graph, VecCsr};
use crate::{Error, Point, Result};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Voronoi volumes clipped to a box or polygon of the plane.
#[derive(Debug, Clone, PartialEq)]
pub struct VoronoiVolumes {
    domain: Domain<2>,
    loops: Vec<Vec<Point<2>>>,
}

/// One clipped cell: its area, the node derivatives of its area and its boundary flux.
#[derive(Debug, Clone, PartialEq)]
pub struct VoronoiCell {
    /// `V_i = |Vor_i ∩ Ω|`.
    pub area: f64,
    /// `(j, ∂V_i/∂x_j)` for the node itself and every neighbour sharing a face, sorted by `j`.
    pub derivatives: Vec<(u32, Point<2>)>,
    /// `∫_{∂Ω ∩ Vor_i} n dS`.
    pub boundary_flux: Point<2>,
    /// `|∂Ω ∩ Vor_i|`: zero for an interior cell.
    pub boundary_length: f64,
}

/// What produced an edge of a clipped cell.
#[derive(Debug, Clone, Copy, PartialEq)]
enum EdgeSource {
    Boundary,
    Bisector(u32),
}

/// A closed loop of vertices; the edge leaving vertex `k` has source `ring[k].1`.
type Ring = Vec<(Point<2>, EdgeSource)>;

impl VoronoiVolumes {
    /// Voronoi volumes clipped to `domain`.
    ///
    /// # Errors
    /// [`Error::Unsupported`] for a ball (its boundary is not polygonal).
    pub fn new(domain: &Domain<2>) -> Result<Self> {
        let loops = domain.polygon_loops().ok_or_else(|| {
            Error::Unsupported(
                "Voronoi volumes need a polygonal domain (box or polygon), not a ball".into(),
            )
        })?;
        Ok(VoronoiVolumes {
            domain: domain.clone(),
            loops,
        })
    }

    /// The domain the cells are clipped to.
    pub fn domain(&self) -> &Domain<2> {
        &self.domain
    }

    /// Every clipped cell.
    ///
    /// # Errors
    /// [`Error::EmptyCloud`], [`Error::NonFiniteCoordinate`], [`Error::DuplicateNode`].
    pub fn cells(&self, points: &[Point<2>]) -> Result<Vec<VoronoiCell>> {
        if points.is_empty() {
            return Err(Error::EmptyCloud);
        }
        for (node, p) in points.iter().enumerate() {
            if let Some(&value) = p.iter().find(|c| !c.is_finite()) {
                return Err(Error::NonFiniteCoordinate { node, value });
            }
        }
        // Three mean spacings hold the Voronoi neighbours of all but unusual nodes; the others
        // fall back to a scan of the whole cloud (see `cell`).
        let radius = 3.0 * (self.domain.measure() / points.len() as f64).sqrt();
        let search = CellList::new(points, radius)?;
        (0..points.len())
            .into_par_iter()
            .map(|i| self.cell(points, i, &search, radius))
            .collect()
    }

    fn cell(
        &self,
        points: &[Point<2>],
        i: usize,
        search: &CellList<2>,
        radius: f64,
    ) -> Result<VoronoiCell> {
        let x = points[i];
        let mut candidates: Vec<(f64, u32)> = Vec::new();
        search.for_each_within(&x, |j, dist2| {
            if j != i {
                candidates.push((dist2.sqrt(), j as u32));
            }
        });
        let mut rings: Vec<Ring> = self
            .loops
            .iter()
            .map(|ring| ring.iter().map(|&p| (p, EdgeSource::Boundary)).collect())
            .collect();
        let clip_all = |rings: &mut Vec<Ring>, candidates: &mut Vec<(f64, u32)>| -> Result<f64> {
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut reach = cell_reach(rings, &x);
            for &(distance, j) in candidates.iter() {
                if distance == 0.0 {
                    return Err(Error::DuplicateNode {
                        first: i.min(j as usize),
                        second: i.max(j as usize),
                    });
                }
                // A node at distance ≥ 2·reach has its bisector beyond every vertex.
                if distance >= 2.0 * reach {
                    break;
                }
                for ring in rings.iter_mut() {
                    *ring = clip(ring, &x, &points[j as usize], j);
                }
                rings.retain(|ring| !ring.is_empty());
                reach = cell_reach(rings, &x);
            }
            Ok(reach)
        };
        let reach = clip_all(&mut rings, &mut candidates)?;
        if 2.0 * reach > radius {
            let mut farther: Vec<(f64, u32)> = points
                .iter()
                .enumerate()
                .filter_map(|(j, p)| {
                    let distance = (p - x).norm();
                    (j != i && distance >= radius && distance < 2.0 * reach)
                        .then_some((distance, j as u32))
                })
                .collect();
            clip_all(&mut rings, &mut farther)?;
        }
        Ok(integrate_cell(&rings, points, i))
    }
}

/// The largest distance from `x` to a vertex of the cell.
fn cell_reach(rings: &[Ring], x: &Point<2>) -> f64 {
    rings
        .iter()
        .flatten()
        .map(|(p, _)| (p - x).norm())
        .fold(0.0, f64::max)
}

/// Clips `ring` to the half-plane of points nearer `x` than `y` (Sutherland–Hodgman); the
/// new edges along the bisector are tagged with `j`.
fn clip(ring: &Ring, x: &Point<2>, y: &Point<2>, j: u32) -> Ring {
    let middle = (x + y) * 0.5;
    let normal = y - x;
    let side = |p: &Point<2>| (p - middle).dot(&normal);
    let mut out = Ring::with_capacity(ring.len() + 2);
    for k in 0..ring.len() {
        let (a, source) = ring[k];
        let b = ring[(k + 1) % ring.len()].0;
        let (sa, sb) = (side(&a), side(&b));
        let crossing = || a + (b - a) * (sa / (sa - sb));
        match (sa <= 0.0, sb <= 0.0) {
            (true, true) => out.push((a, source)),
            (true, false) => {
                out.push((a, source));
                out.push((crossing(), EdgeSource::Bisector(j)));
            }
            (false, true) => out.push((crossing(), source)),
            (false, false) => {}
        }
    }
    out
}

/// Area, derivatives and boundary flux of a clipped cell, all as oriented edge integrals.
fn integrate_cell(rings: &[Ring], points: &[Point<2>], i: usize) -> VoronoiCell {
    let x = points[i];
    let mut area = 0.0;
    let mut boundary_flux = Point::<2>::zeros();
    let mut boundary_length = 0.0;
    let mut derivatives: BTreeMap<u32, Point<2>> = BTreeMap::new();
    let mut own = Point::<2>::zeros();
    for ring in rings {
        for k in 0..ring.len() {
            let (a, source) = ring[k];
            let b = ring[(k + 1) % ring.len()].0;
            area += 0.5 * (a[0] * b[1] - a[1] * b[0]);
            // Outward normal times length: the edge direction turned clockwise.
            let normal = Point::<2>::new(b[1] - a[1], a[0] - b[0]);
            let middle = (a + b) * 0.5;
            match source {
                EdgeSource::Boundary => {
                    boundary_flux += normal;
                    boundary_length += normal.norm();
                }
                EdgeSource::Bisector(j) => {
                    let y = points[j as usize];
                    let d = y - x;
                    let distance = d.norm();
                    // Signed face measure: +|e| on the face, −|e| on a returning edge.
                    let face = normal.dot(&d) / distance;
                    if face != 0.0 {
                        *derivatives.entry(j).or_insert_with(Point::zeros) +=
                            (y - middle) * (face / distance);
                        own += (middle - x) * (face / distance);
                    }
                }
            }
        }
    }
    derivatives.insert(i as u32, own);
    VoronoiCell {
        area,
        derivatives: derivatives.into_iter().collect(),
        boundary_flux,
        boundary_length,
    }
}

impl VolumeFunction<2> for VoronoiVolumes {
    fn volumes(&self, points: &[Point<2>]) -> Result<Vec<f64>> {
        Ok(self.cells(points)?.into_iter().map(|c| c.area).collect())
    }

    fn sensitivities(&self, points: &[Point<2>]) -> Result<VolumeSensitivities<2>> {
        let cells = self.cells(points)?;
        let rows = cells
            .iter()
            .map(|c| c.derivatives.iter().map(|&(j, _)| j).collect())
            .collect();
        let values = cells
            .iter()
            .flat_map(|c| c.derivatives.iter().map(|&(_, d)| d))
            .collect();
        let node_derivatives = VecCsr::new(Arc::new(Graph::from_rows(rows)), values);
        let boundary_rows: Vec<usize> =
            (0..cells.len()).filter(|&i| cells[i].boundary_length > 0.0).collect();
        let boundary_values = boundary_rows.iter().map(|&i| cells[i].boundary_flux).collect();
        let boundary = VecCsr::diagonal(points.len(), &boundary_rows, boundary_values);
        Ok(VolumeSensitivities {
            volumes: cells.iter().map(|c| c.area).collect(),
            node_derivatives,
            boundary,
        })
    }
}
