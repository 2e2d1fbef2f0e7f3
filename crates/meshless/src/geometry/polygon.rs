//! Planar polygons with holes, given by their loops or by the boundary of a 2-D mesh (a gmsh
//! file, [`Polygon::from_mesh_boundary`]).

use crate::mesh::{Mesh, MeshError};
use crate::{Error, Result};
use std::collections::HashMap;

/// A polygon with holes. The outer loop is stored counter-clockwise and the holes clockwise, so
/// the outward normal of every edge `a → b` is the edge direction turned clockwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    loops: Vec<Vec<[f64; 2]>>,
}

fn signed_area(ring: &[[f64; 2]]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|k| {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

impl Polygon {
    /// Builds a polygon from its outer loop and holes, in any orientation.
    ///
    /// # Errors
    /// Loop `0` is the outer loop and loop `k ≥ 1` hole `k` in the errors:
    /// [`Error::PolygonTooFewVertices`], [`Error::NonFinitePolygonVertex`] (naming the vertex)
    /// and [`Error::ZeroAreaPolygon`].
    pub fn new(outer: Vec<[f64; 2]>, holes: Vec<Vec<[f64; 2]>>) -> Result<Self> {
        let mut loops = Vec::with_capacity(1 + holes.len());
        for (k, mut ring) in std::iter::once(outer).chain(holes).enumerate() {
            if ring.len() < 3 {
                return Err(Error::PolygonTooFewVertices {
                    ring: k,
                    vertices: ring.len(),
                });
            }
            if let Some((vertex, &value)) = ring
                .iter()
                .enumerate()
                .find_map(|(v, p)| p.iter().find(|c| !c.is_finite()).map(|c| (v, c)))
            {
                return Err(Error::NonFinitePolygonVertex {
                    ring: k,
                    vertex,
                    value,
                });
            }
            let area = signed_area(&ring);
            if area == 0.0 || !area.is_finite() {
                return Err(Error::ZeroAreaPolygon { ring: k });
            }
            if (area > 0.0) != (k == 0) {
                ring.reverse();
            }
            loops.push(ring);
        }
        Ok(Polygon { loops })
    }

    /// The polygon bounded by the boundary edges of a 2-D mesh: the boundary edges, each
    /// directed by its cell's orientation `o(F, c)`, chain into closed loops; the loop of
    /// largest area is the outer loop and every other one a hole inside it. A curved boundary
    /// of the mesh becomes its chords.
    ///
    /// # Errors
    /// [`MeshError::InvalidParameter`] (`mesh boundary`) for a boundary vertex with more than
    /// one outgoing edge (two parts touching at a vertex), a loop outside the outer one or
    /// inside a hole (several components), and the errors of [`Polygon::new`] as
    /// [`MeshError::InvalidParameter`] too.
    pub fn from_mesh_boundary(mesh: &Mesh<2>) -> std::result::Result<Self, MeshError> {
        let invalid = |message: String| MeshError::InvalidParameter {
            name: "mesh boundary",
            message,
        };
        let topology = mesh.topology();
        if topology.dimension() != 2 {
            return Err(invalid(format!(
                "a polygon is bounded by the edges of a 2-D mesh, not of a {}-D one",
                topology.dimension()
            )));
        }
        let mut next: HashMap<usize, usize> = HashMap::new();
        for face in topology.boundary_faces() {
            let (_, o) = topology.face_cells(face).next().expect("a face has a cell");
            let (mut tail, mut head) = (usize::MAX, usize::MAX);
            for (vertex, sign) in topology.facets(1, face) {
                if sign * o > 0 {
                    head = vertex;
                } else {
                    tail = vertex;
                }
            }
            if next.insert(tail, head).is_some() {
                return Err(invalid(format!(
                    "vertex {tail} starts two boundary edges: the mesh's parts touch there"
                )));
            }
        }
        let mut starts: Vec<usize> = next.keys().copied().collect();
        starts.sort_unstable();
        let mut visited = std::collections::HashSet::new();
        let mut loops: Vec<Vec<[f64; 2]>> = Vec::new();
        for start in starts {
            let mut ring = Vec::new();
            let mut vertex = start;
            while visited.insert(vertex) {
                let x = mesh.vertices()[vertex];
                ring.push([x[0], x[1]]);
                vertex = *next.get(&vertex).ok_or_else(|| {
                    invalid(format!("the boundary is not closed at vertex {vertex}"))
                })?;
            }
            if !ring.is_empty() {
                loops.push(ring);
            }
        }
        let Some(outer) = (0..loops.len())
            .max_by(|&a, &b| signed_area(&loops[a]).abs().total_cmp(&signed_area(&loops[b]).abs()))
        else {
            return Err(invalid("the mesh has no boundary edge".into()));
        };
        let outer = loops.swap_remove(outer);
        let polygon = Polygon::new(outer, loops).map_err(|e| invalid(e.to_string()))?;
        let outer_only = Polygon::new(polygon.loops[0].clone(), vec![]).expect("checked above");
        for (k, hole) in polygon.loops.iter().enumerate().skip(1) {
            let point = hole[0];
            let in_other_hole = polygon.loops[1..].iter().enumerate().any(|(j, other)| {
                j + 1 != k && Polygon::new(other.clone(), vec![]).is_ok_and(|h| h.contains(point))
            });
            if !outer_only.contains(point) || in_other_hole {
                return Err(invalid(format!(
                    "boundary loop {k} is not a hole of the outer loop: the mesh has several \
                     components"
                )));
            }
        }
        Ok(polygon)
    }

    fn edges(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        self.loops
            .iter()
            .flat_map(|ring| (0..ring.len()).map(move |k| (ring[k], ring[(k + 1) % ring.len()])))
    }

    /// The loops: the outer one counter-clockwise first, then the holes clockwise.
    pub fn loops(&self) -> &[Vec<[f64; 2]>] {
        &self.loops
    }

    /// Area of the outer loop minus the holes.
    pub fn area(&self) -> f64 {
        self.loops.iter().map(|ring| signed_area(ring)).sum()
    }

    /// Total length of all loops.
    pub fn perimeter(&self) -> f64 {
        self.edges().map(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1])).sum()
    }

    /// Even-odd point-in-polygon test (points on an edge may go either way).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let mut inside = false;
        for (a, b) in self.edges() {
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if p[0] < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    fn nearest_edge(&self, p: [f64; 2]) -> (f64, [f64; 2], [f64; 2]) {
        let mut best = (f64::INFINITY, [0.0; 2], [0.0; 2]);
        for (a, b) in self.edges() {
            let d = [b[0] - a[0], b[1] - a[1]];
            let t = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1]))
                .clamp(0.0, 1.0);
            let distance = (a[0] + t * d[0] - p[0]).hypot(a[1] + t * d[1] - p[1]);
            if distance < best.0 {
                best = (distance, a, b);
            }
        }
        best
    }

    /// Distance from `p` to the nearest edge.
    pub fn distance_to_boundary(&self, p: [f64; 2]) -> f64 {
        self.nearest_edge(p).0
    }

    /// Outward unit normal of the edge nearest to `p`.
    pub fn outward_normal(&self, p: [f64; 2]) -> [f64; 2] {
        let (_, a, b) = self.nearest_edge(p);
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        [(b[1] - a[1]) / length, -(b[0] - a[0]) / length]
    }

    /// The first crossing of the segment `p → q` with an edge after the parameter `after`:
    /// `(t, n)` with `p + t (q − p)` on the edge, `t ∈ (after, 1]`, and `n` the edge's outward
    /// unit normal. Each edge `a + s (b − a)` is solved in closed form,
    /// `t = ((a − p) × (b − a)) / ((q − p) × (b − a))`, `s = ((a − p) × (q − p)) / ((q − p) × (b − a))`.
    pub fn first_crossing(&self, p: [f64; 2], q: [f64; 2], after: f64) -> Option<(f64, [f64; 2])> {
        let cross = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
        let d = [q[0] - p[0], q[1] - p[1]];
        let mut best: Option<(f64, [f64; 2])> = None;
        for (a, b) in self.edges() {
            let e = [b[0] - a[0], b[1] - a[1]];
            let denominator = cross(d, e);
            if denominator == 0.0 {
                continue; // parallel: a grazing segment does not cross
            }
            let w = [a[0] - p[0], a[1] - p[1]];
            let t = cross(w, e) / denominator;
            let s = cross(w, d) / denominator;
            if t > after && t <= 1.0 && (0.0..=1.0).contains(&s) && best.is_none_or(|b| t < b.0) {
                let length = e[0].hypot(e[1]);
                best = Some((t, [e[1] / length, -e[0] / length]));
            }
        }
        best
    }

    /// Bounding box of the outer loop.
    pub fn bounding_box(&self) -> ([f64; 2], [f64; 2]) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &self.loops[0] {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        (lo, hi)
    }

    /// Midpoints of equal sub-segments of every edge (about `n` in all), with outward normals
    /// and lengths as weights.
    pub fn sample_boundary(&self, n: usize) -> (Vec<[f64; 2]>, Vec<[f64; 2]>, Vec<f64>) {
        let spacing = self.perimeter() / n as f64;
        let (mut points, mut normals, mut weights) = (vec![], vec![], vec![]);
        for (a, b) in self.edges() {
            let length = (b[0] - a[0]).hypot(b[1] - a[1]);
            let count = ((length / spacing).round() as usize).max(1);
            let normal = [(b[1] - a[1]) / length, -(b[0] - a[0]) / length];
            for k in 0..count {
                let t = (k as f64 + 0.5) / count as f64;
                points.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                normals.push(normal);
                weights.push(length / count as f64);
            }
        }
        (points, normals, weights)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `4 × 4` grid of unit squares on `[0, 4]²`, without the cells listed in `removed`.
    fn grid_mesh(removed: &[(usize, usize)]) -> Mesh<2> {
        use crate::mesh::Topology;
        use crate::Point;
        let v = |i: usize, j: usize| j * 5 + i;
        let vertices: Vec<Point<2>> = (0..25)
            .map(|k| Point::<2>::new((k % 5) as f64, (k / 5) as f64))
            .collect();
        let cells: Vec<[usize; 4]> = (0..4)
            .flat_map(|j| (0..4).map(move |i| (i, j)))
            .filter(|c| !removed.contains(c))
            .map(|(i, j)| [v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)])
            .collect();
        Mesh::new(vertices, Topology::from_polygons(25, &cells).unwrap()).unwrap()
    }

    #[test]
    fn a_mesh_boundary_is_a_polygon_with_its_holes() {
        let plain = Polygon::from_mesh_boundary(&grid_mesh(&[])).unwrap();
        assert_eq!(plain.loops().len(), 1);
        assert_eq!(plain.loops()[0].len(), 16);
        assert!((plain.area() - 16.0).abs() < 1e-14);
        let holed = Polygon::from_mesh_boundary(&grid_mesh(&[(1, 1), (2, 1), (1, 2)])).unwrap();
        assert_eq!(holed.loops().len(), 2);
        assert!((holed.area() - 13.0).abs() < 1e-14);
        assert!((holed.perimeter() - 24.0).abs() < 1e-14);
        assert!(holed.contains([2.5, 2.5]) && !holed.contains([1.5, 1.5]));
        // Reversing every cell reverses the boundary, not the polygon.
        let mesh = grid_mesh(&[(1, 1)]);
        let reversed: Vec<Vec<usize>> = (0..mesh.n_cells())
            .map(|c| mesh.topology().cell_vertices(c).iter().rev().copied().collect())
            .collect();
        let topology = crate::mesh::Topology::from_polygons(25, &reversed).unwrap();
        let flipped = Mesh::new(mesh.vertices().to_vec(), topology).unwrap();
        assert_eq!(
            Polygon::from_mesh_boundary(&flipped).unwrap(),
            Polygon::from_mesh_boundary(&mesh).unwrap()
        );
    }

    #[test]
    fn a_mesh_whose_parts_touch_or_fall_apart_is_refused() {
        // Two cells meeting at the vertex (2, 2) only.
        let touching = grid_mesh(
            &(0..4)
                .flat_map(|j| (0..4).map(move |i| (i, j)))
                .filter(|&c| c != (1, 1) && c != (2, 2))
                .collect::<Vec<_>>(),
        );
        let message = Polygon::from_mesh_boundary(&touching).unwrap_err().to_string();
        assert!(message.contains("touch"), "{message}");
        let apart = grid_mesh(
            &(0..4)
                .flat_map(|j| (0..4).map(move |i| (i, j)))
                .filter(|&c| c != (0, 0) && c != (3, 3))
                .collect::<Vec<_>>(),
        );
        let message = Polygon::from_mesh_boundary(&apart).unwrap_err().to_string();
        assert!(message.contains("several components"), "{message}");
    }

    fn square_with_hole() -> Polygon {
        let outer = vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]; // clockwise on purpose
        let hole = vec![[0.25, 0.25], [0.75, 0.25], [0.75, 0.75], [0.25, 0.75]];
        Polygon::new(outer, vec![hole]).unwrap()
    }

    #[test]
    fn measures_and_membership() {
        let p = square_with_hole();
        assert!((p.area() - 0.75).abs() < 1e-15);
        assert!((p.perimeter() - 6.0).abs() < 1e-15);
        assert!(p.contains([0.1, 0.1]));
        assert!(!p.contains([0.5, 0.5]));
        assert!(!p.contains([1.5, 0.5]));
    }

    #[test]
    fn hole_normals_point_into_the_hole() {
        let p = square_with_hole();
        let n = p.outward_normal([0.5, 0.24]);
        assert!((n[0] - 0.0).abs() < 1e-15 && (n[1] - 1.0).abs() < 1e-15);
        let n = p.outward_normal([0.5, -0.01]);
        assert!((n[1] + 1.0).abs() < 1e-15);
    }

    #[test]
    fn boundary_sample_satisfies_stokes_moments() {
        // Σ w n = 0 and Σ w n ⊗ x = |Ω| I for midpoint sampling of straight edges.
        let p = square_with_hole();
        let (points, normals, weights) = p.sample_boundary(120);
        let mut flux = [0.0; 2];
        let mut moment = [[0.0; 2]; 2];
        for ((x, n), w) in points.iter().zip(&normals).zip(&weights) {
            for a in 0..2 {
                flux[a] += w * n[a];
                for b in 0..2 {
                    moment[a][b] += w * n[a] * x[b];
                }
            }
        }
        assert!(flux[0].abs() < 1e-14 && flux[1].abs() < 1e-14);
        assert!((moment[0][0] - 0.75).abs() < 1e-14 && (moment[1][1] - 0.75).abs() < 1e-14);
        assert!(moment[0][1].abs() < 1e-14 && moment[1][0].abs() < 1e-14);
    }

    #[test]
    fn degenerate_loops_are_rejected() {
        assert!(Polygon::new(vec![[0.0, 0.0], [1.0, 0.0]], vec![]).is_err());
        assert!(Polygon::new(vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], vec![]).is_err());
        assert!(Polygon::new(vec![[0.0, 0.0], [1.0, f64::NAN], [2.0, 1.0]], vec![]).is_err());
    }
}
