//! Cell-tuple topology (thesis §1.1, Defs 1.3–1.12): cells of every dimension with signed
//! incidence `o(C^{p−1}, C^p)`, tuples (flags) with their switch operators, boundary detection
//! and a global orientation.
//!
//! Orientation recipe (digest §1.9): an edge runs from its smaller to its larger vertex index,
//! `o(tail, e) = −1`, `o(head, e) = +1`; a polygon's edge has `o(e, F) = +1` when the polygon's
//! vertex cycle traverses it tail → head; a 3-D face has `o(F, C) = +1` when its reference cycle
//! (the canonical rotation of the first cycle seen) agrees with the cycle the cell gives it. The
//! top cells are then re-signed so that `o(F, C₁) = −o(F, C₂)` on every interior face (Def. 1.9);
//! [`crate::mesh::Mesh`] finally picks the sign of each connected component that makes
//! full-dimensional volumes positive, so boundary faces are positively oriented (outward).

use super::error::MeshError;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A signed incidence matrix `D_p ∈ {0, ±1}^{|C_{p−1}| × |C_p|}`, stored by p-cell: the facets
/// of each p-cell with their relative orientations `o(C^{p−1}, C^p)` (Def. 1.11, Def. 1.12).
#[derive(Clone, Debug, PartialEq)]
pub struct SignedIncidence {
    offsets: Vec<usize>,
    facets: Vec<usize>,
    orientations: Vec<i8>,
}

impl SignedIncidence {
    fn with_capacity(n_cells: usize, n_entries: usize) -> Self {
        let mut offsets = Vec::with_capacity(n_cells + 1);
        offsets.push(0);
        Self {
            offsets,
            facets: Vec::with_capacity(n_entries),
            orientations: Vec::with_capacity(n_entries),
        }
    }

    fn push_cell(&mut self, facets: impl IntoIterator<Item = (usize, i8)>) {
        for (facet, orientation) in facets {
            self.facets.push(facet);
            self.orientations.push(orientation);
        }
        self.offsets.push(self.facets.len());
    }

    /// The number of p-cells (columns of `D_p`).
    pub fn n_cells(&self) -> usize {
        self.offsets.len() - 1
    }

    /// The facets of p-cell `cell` with `o(facet, cell)`.
    pub fn facets(&self, cell: usize) -> impl ExactSizeIterator<Item = (usize, i8)> + '_ {
        let range = self.offsets[cell]..self.offsets[cell + 1];
        self.facets[range.clone()]
            .iter()
            .copied()
            .zip(self.orientations[range].iter().copied())
    }

    /// `o(facet, cell)`, or `None` when `facet` is not in `∂cell`.
    pub fn orientation(&self, facet: usize, cell: usize) -> Option<i8> {
        self.facets(cell).find(|&(f, _)| f == facet).map(|(_, o)| o)
    }

    /// The nonzero entries `(lower, upper, value)` of the integer product `D_p D_{p+1}`, where
    /// `self = D_{p+1}` and `lower = D_p`. Prop. 1.5 says there are none.
    pub fn product_nonzeros(&self, lower: &SignedIncidence) -> Vec<(usize, usize, i64)> {
        let mut nonzeros = Vec::new();
        let mut sums: Vec<(usize, i64)> = Vec::new();
        for upper in 0..self.n_cells() {
            sums.clear();
            for (middle, o_upper) in self.facets(upper) {
                for (bottom, o_middle) in lower.facets(middle) {
                    let term = i64::from(o_upper) * i64::from(o_middle);
                    match sums.iter_mut().find(|(b, _)| *b == bottom) {
                        Some((_, sum)) => *sum += term,
                        None => sums.push((bottom, term)),
                    }
                }
            }
            nonzeros.extend(sums.iter().filter(|(_, s)| *s != 0).map(|&(b, s)| (b, upper, s)));
        }
        nonzeros
    }

    fn flip_entry(&mut self, facet: usize, cell: usize) {
        let range = self.offsets[cell]..self.offsets[cell + 1];
        for k in range {
            if self.facets[k] == facet {
                self.orientations[k] = -self.orientations[k];
            }
        }
    }

    fn flip_cell(&mut self, cell: usize) {
        for o in &mut self.orientations[self.offsets[cell]..self.offsets[cell + 1]] {
            *o = -*o;
        }
    }
}

/// A tuple (flag) `t = (C^0, …, C^d)` with `C^{p−1} ∈ ∂C^p` (Def. 1.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Tuple {
    cells: [usize; 4],
}

impl Tuple {
    /// `C^p(t)`, the p-cell of the tuple.
    pub fn cell(&self, p: usize) -> usize {
        self.cells[p]
    }
}

/// Cells of every dimension `0..=d` of a mesh, their signed incidences and the face-to-cell
/// adjacency; `d ≤ 3`.
#[derive(Clone, Debug)]
pub struct Topology {
    dimension: usize,
    n_vertices: usize,
    /// `incidences[p − 1] = D_p` for `p = 1..=d`.
    incidences: Vec<SignedIncidence>,
    cell_vertex_offsets: Vec<usize>,
    cell_vertex_indices: Vec<usize>,
    /// The one or two top cells of each face.
    face_cells: Vec<[usize; 2]>,
    /// The connected component of each top cell.
    components: Vec<usize>,
}

/// Marks the missing second cell of a boundary face.
const NO_CELL: usize = usize::MAX;

/// A fast, deterministic hasher for integer keys (FNV-style mixing of 64-bit words).
#[derive(Default)]
struct IndexHasher(u64);

impl Hasher for IndexHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u64(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, word: usize) {
        self.write_u64(word as u64);
    }
}

type IndexMap<K, V> = HashMap<K, V, BuildHasherDefault<IndexHasher>>;

fn check_cycle(
    cell: usize,
    cycle: &[usize],
    n_vertices: usize,
    minimum: usize,
) -> Result<(), MeshError> {
    if cycle.len() < minimum {
        return Err(MeshError::InvalidCell {
            cell,
            reason: format!("{} vertices, at least {minimum} needed", cycle.len()),
        });
    }
    for (i, &v) in cycle.iter().enumerate() {
        if v >= n_vertices {
            return Err(MeshError::InvalidCell {
                cell,
                reason: format!("vertex index {v} out of range (the mesh has {n_vertices})"),
            });
        }
        if cycle[..i].contains(&v) {
            return Err(MeshError::InvalidCell {
                cell,
                reason: format!("vertex {v} is repeated"),
            });
        }
    }
    Ok(())
}

/// Edges deduplicated by vertex pair, oriented from the smaller to the larger index.
#[derive(Default)]
struct EdgeTable {
    index: IndexMap<(usize, usize), usize>,
    incidence: Vec<[usize; 2]>,
}

impl EdgeTable {
    /// The edge `a → b` and `o(e, ·)` for a cycle that traverses it from `a` to `b`.
    fn edge(&mut self, a: usize, b: usize) -> (usize, i8) {
        let (key, orientation) = if a < b { ((a, b), 1) } else { ((b, a), -1) };
        let next = self.incidence.len();
        let index = *self.index.entry(key).or_insert(next);
        if index == next {
            self.incidence.push([key.0, key.1]);
        }
        (index, orientation)
    }

    fn into_incidence(self) -> SignedIncidence {
        let mut d1 = SignedIncidence::with_capacity(self.incidence.len(), 2 * self.incidence.len());
        for [tail, head] in self.incidence {
            d1.push_cell([(tail, -1), (head, 1)]);
        }
        d1
    }
}

impl Topology {
    /// A 1-D mesh from segments `[tail, head]`.
    ///
    /// # Errors
    /// Invalid or repeated vertex indices, a vertex shared by more than two segments, or a
    /// non-orientable chain.
    pub fn from_segments(n_vertices: usize, segments: &[[usize; 2]]) -> Result<Self, MeshError> {
        let mut d1 = SignedIncidence::with_capacity(segments.len(), 2 * segments.len());
        for (cell, s) in segments.iter().enumerate() {
            check_cycle(cell, s, n_vertices, 2)?;
            d1.push_cell([(s[0], -1), (s[1], 1)]);
        }
        let cell_vertices: Vec<&[usize]> = segments.iter().map(|s| &s[..]).collect();
        Self::assemble(1, n_vertices, vec![d1], &cell_vertices)
    }

    /// A 2-D mesh from polygons given by vertex cycles.
    ///
    /// # Errors
    /// Invalid cycles, an edge shared by more than two polygons ([`MeshError::NonManifoldFace`]),
    /// or no global orientation ([`MeshError::NonOrientable`]).
    pub fn from_polygons<C: AsRef<[usize]>>(
        n_vertices: usize,
        polygons: &[C],
    ) -> Result<Self, MeshError> {
        let n_entries: usize = polygons.iter().map(|c| c.as_ref().len()).sum();
        let mut edges = EdgeTable::default();
        edges.index.reserve(n_entries / 2 + 16);
        let mut d2 = SignedIncidence::with_capacity(polygons.len(), n_entries);
        for (cell, polygon) in polygons.iter().enumerate() {
            let cycle = polygon.as_ref();
            check_cycle(cell, cycle, n_vertices, 3)?;
            let m = cycle.len();
            d2.push_cell((0..m).map(|i| edges.edge(cycle[i], cycle[(i + 1) % m])));
        }
        let cell_vertices: Vec<&[usize]> = polygons.iter().map(|c| c.as_ref()).collect();
        Self::assemble(
            2,
            n_vertices,
            vec![edges.into_incidence(), d2],
            &cell_vertices,
        )
    }

    /// A 3-D mesh from polyhedra, each given by its face cycles; the cycles of one cell must
    /// be coherent (all outward or all inward: each edge traversed once in each direction).
    ///
    /// # Errors
    /// Invalid cycles, incoherent cells ([`MeshError::IncoherentCell`]), a face shared by more
    /// than two cells ([`MeshError::NonManifoldFace`]), or no global orientation.
    pub fn from_polyhedra<F: AsRef<[usize]>>(
        n_vertices: usize,
        polyhedra: &[Vec<F>],
    ) -> Result<Self, MeshError> {
        let mut edges = EdgeTable::default();
        let mut face_index: IndexMap<Vec<usize>, usize> = IndexMap::default();
        let mut d2 = SignedIncidence::with_capacity(0, 0);
        let mut d3 = SignedIncidence::with_capacity(polyhedra.len(), 6 * polyhedra.len());
        let mut cell_vertices: Vec<Vec<usize>> = Vec::with_capacity(polyhedra.len());
        let mut edge_uses: Vec<(usize, i8)> = Vec::new();
        for (cell, faces) in polyhedra.iter().enumerate() {
            let mut vertices: Vec<usize> = Vec::new();
            let mut signed_faces = Vec::with_capacity(faces.len());
            edge_uses.clear();
            if faces.len() < 4 {
                return Err(MeshError::InvalidCell {
                    cell,
                    reason: format!("{} faces, at least 4 needed", faces.len()),
                });
            }
            for face in faces {
                let cycle = face.as_ref();
                check_cycle(cell, cycle, n_vertices, 3)?;
                for &v in cycle {
                    if !vertices.contains(&v) {
                        vertices.push(v);
                    }
                }
                let (canonical, orientation) = canonical_cycle(cycle);
                let next = d2.n_cells();
                let index = *face_index.entry(canonical.clone()).or_insert(next);
                if index == next {
                    let m = canonical.len();
                    d2.push_cell((0..m).map(|i| edges.edge(canonical[i], canonical[(i + 1) % m])));
                }
                for (edge, o_edge) in d2.facets(index) {
                    edge_uses.push((edge, o_edge * orientation));
                }
                signed_faces.push((index, orientation));
            }
            edge_uses.sort_unstable_by_key(|&(e, _)| e);
            for group in edge_uses.chunk_by(|a, b| a.0 == b.0) {
                let net: i32 = group.iter().map(|&(_, o)| i32::from(o)).sum();
                if group.len() != 2 || net != 0 {
                    return Err(MeshError::IncoherentCell {
                        cell,
                        edge: edges.incidence[group[0].0],
                        uses: group.len(),
                        net,
                    });
                }
            }
            d3.push_cell(signed_faces);
            cell_vertices.push(vertices);
        }
        let cell_vertices: Vec<&[usize]> = cell_vertices.iter().map(|v| &v[..]).collect();
        Self::assemble(
            3,
            n_vertices,
            vec![edges.into_incidence(), d2, d3],
            &cell_vertices,
        )
    }

    /// Tetrahedra `[v0, v1, v2, v3]` (either handedness).
    ///
    /// # Errors
    /// As [`Topology::from_polyhedra`].
    pub fn from_tetrahedra(
        n_vertices: usize,
        tetrahedra: &[[usize; 4]],
    ) -> Result<Self, MeshError> {
        let polyhedra: Vec<Vec<[usize; 3]>> = tetrahedra
            .iter()
            .map(|&[a, b, c, d]| vec![[a, c, b], [a, b, d], [a, d, c], [b, c, d]])
            .collect();
        Self::from_polyhedra(n_vertices, &polyhedra)
    }

    /// Hexahedra in the VTK/gmsh node order (bottom face `0 1 2 3`, top face `4 5 6 7`, vertex
    /// `i + 4` above vertex `i`).
    ///
    /// # Errors
    /// As [`Topology::from_polyhedra`].
    pub fn from_hexahedra(n_vertices: usize, hexahedra: &[[usize; 8]]) -> Result<Self, MeshError> {
        let polyhedra: Vec<Vec<[usize; 4]>> = hexahedra
            .iter()
            .map(|h| {
                [
                    [0, 3, 2, 1],
                    [4, 5, 6, 7],
                    [0, 1, 5, 4],
                    [1, 2, 6, 5],
                    [2, 3, 7, 6],
                    [3, 0, 4, 7],
                ]
                .iter()
                .map(|f| f.map(|i| h[i]))
                .collect()
            })
            .collect();
        let mut topology = Self::from_polyhedra(n_vertices, &polyhedra)?;
        // Keep the VTK node order (from_polyhedra lists vertices by first appearance).
        topology.cell_vertex_indices = hexahedra.iter().flatten().copied().collect();
        topology.cell_vertex_offsets = (0..=hexahedra.len()).map(|c| 8 * c).collect();
        Ok(topology)
    }

    fn assemble(
        dimension: usize,
        n_vertices: usize,
        mut incidences: Vec<SignedIncidence>,
        cell_vertices: &[&[usize]],
    ) -> Result<Self, MeshError> {
        let top = incidences.last().expect("dimension ≥ 1");
        let n_faces = if dimension == 1 {
            n_vertices
        } else {
            incidences[dimension - 2].n_cells()
        };
        let mut face_cells = vec![[NO_CELL; 2]; n_faces];
        for cell in 0..top.n_cells() {
            for (face, _) in top.facets(cell) {
                let slot = &mut face_cells[face];
                if slot[0] == NO_CELL {
                    slot[0] = cell;
                } else if slot[1] == NO_CELL {
                    slot[1] = cell;
                } else {
                    let mut cells: Vec<usize> = slot.to_vec();
                    cells.extend(
                        (0..top.n_cells())
                            .skip(cell)
                            .filter(|&c| top.facets(c).any(|(f, _)| f == face)),
                    );
                    cells.dedup();
                    return Err(MeshError::NonManifoldFace {
                        vertices: face_vertices(&incidences, dimension - 1, face),
                        cells,
                    });
                }
            }
        }
        let components =
            orient_globally(incidences.last_mut().expect("dimension ≥ 1"), &face_cells).map_err(
                |(cell, face)| MeshError::NonOrientable {
                    cell,
                    face_vertices: face_vertices(&incidences, dimension - 1, face),
                },
            )?;
        let mut cell_vertex_offsets = Vec::with_capacity(cell_vertices.len() + 1);
        cell_vertex_offsets.push(0);
        let mut cell_vertex_indices = Vec::new();
        for vertices in cell_vertices {
            cell_vertex_indices.extend_from_slice(vertices);
            cell_vertex_offsets.push(cell_vertex_indices.len());
        }
        Ok(Self {
            dimension,
            n_vertices,
            incidences,
            cell_vertex_offsets,
            cell_vertex_indices,
            face_cells,
            components,
        })
    }

    /// The intrinsic dimension `d`.
    pub fn dimension(&self) -> usize {
        self.dimension
    }

    /// The number of vertices (0-cells).
    pub fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    /// The number of p-cells.
    pub fn n_cells_of_dimension(&self, p: usize) -> usize {
        if p == 0 {
            self.n_vertices
        } else {
            self.incidences[p - 1].n_cells()
        }
    }

    /// The number of top (d-dimensional) cells.
    pub fn n_cells(&self) -> usize {
        self.n_cells_of_dimension(self.dimension)
    }

    /// The number of faces ((d−1)-cells).
    pub fn n_faces(&self) -> usize {
        self.n_cells_of_dimension(self.dimension - 1)
    }

    /// `D_p`, for `p = 1..=d`.
    ///
    /// # Panics
    /// If `p` is 0 or larger than `d`.
    pub fn incidence(&self, p: usize) -> &SignedIncidence {
        assert!(
            (1..=self.dimension).contains(&p),
            "incidence D_{p} of a {}-mesh",
            self.dimension
        );
        &self.incidences[p - 1]
    }

    /// The facets of the p-cell `cell` with their orientations `o(facet, cell)`.
    pub fn facets(&self, p: usize, cell: usize) -> impl ExactSizeIterator<Item = (usize, i8)> + '_ {
        self.incidence(p).facets(cell)
    }

    /// The vertices of top cell `cell`, in input order (polygon cycle, VTK order for tetrahedra
    /// and hexahedra).
    pub fn cell_vertices(&self, cell: usize) -> &[usize] {
        &self.cell_vertex_indices
            [self.cell_vertex_offsets[cell]..self.cell_vertex_offsets[cell + 1]]
    }

    /// The one or two top cells of face `face` with `o(face, cell)`.
    pub fn face_cells(&self, face: usize) -> impl Iterator<Item = (usize, i8)> + '_ {
        let top = self.incidences.last().expect("dimension ≥ 1");
        self.face_cells[face]
            .into_iter()
            .filter(|&c| c != NO_CELL)
            .map(move |c| {
                (
                    c,
                    top.orientation(face, c).expect("face_cells is the transpose of D_d"),
                )
            })
    }

    /// Whether `face` bounds a single cell (`switch_d` undefined, Def. 1.5).
    pub fn is_boundary_face(&self, face: usize) -> bool {
        self.face_cells[face][1] == NO_CELL
    }

    /// The boundary faces.
    pub fn boundary_faces(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.n_faces()).filter(|&f| self.is_boundary_face(f))
    }

    /// For every p-cell, whether it lies on the boundary (is a boundary face or in the closure
    /// of one, Def. 1.5).
    pub fn boundary_cells(&self, p: usize) -> Vec<bool> {
        let d = self.dimension;
        assert!(p < d, "boundary cells of dimension {p} in a {d}-mesh");
        let mut marked: Vec<bool> = (0..self.n_faces()).map(|f| self.is_boundary_face(f)).collect();
        for q in (p + 1..d).rev() {
            let mut lower = vec![false; self.n_cells_of_dimension(q - 1)];
            for (cell, _) in marked.iter().enumerate().filter(|(_, &b)| b) {
                for (facet, _) in self.facets(q, cell) {
                    lower[facet] = true;
                }
            }
            marked = lower;
        }
        marked
    }

    /// The connected component of each top cell (through shared faces).
    pub fn components(&self) -> &[usize] {
        &self.components
    }

    /// Every tuple `(C^0, …, C^d)` (Def. 1.3), grouped by top cell.
    pub fn tuples(&self) -> Vec<Tuple> {
        let mut tuples = Vec::new();
        for cell in 0..self.n_cells() {
            self.push_tuples(self.dimension, cell, [0; 4], &mut tuples);
        }
        tuples
    }

    fn push_tuples(&self, p: usize, cell: usize, mut partial: [usize; 4], out: &mut Vec<Tuple>) {
        partial[p] = cell;
        if p == 0 {
            out.push(Tuple { cells: partial });
            return;
        }
        for (facet, _) in self.facets(p, cell) {
            self.push_tuples(p - 1, facet, partial, out);
        }
    }

    /// `switch_p(t)`: the unique tuple that differs from `t` in its p-cell only (Def. 1.5); `None`
    /// for `p = d` on the boundary.
    ///
    /// # Panics
    /// If `p > d`.
    pub fn switch(&self, t: &Tuple, p: usize) -> Option<Tuple> {
        let d = self.dimension;
        assert!(p <= d, "switch_{p} in a {d}-mesh");
        let mut switched = *t;
        if p == d {
            let face = t.cell(d - 1);
            let [a, b] = self.face_cells[face];
            let other = if a == t.cell(d) { b } else { a };
            if other == NO_CELL {
                return None;
            }
            switched.cells[d] = other;
            return Some(switched);
        }
        let upper = t.cell(p + 1);
        let other = self
            .facets(p + 1, upper)
            .map(|(f, _)| f)
            .find(|&f| {
                f != t.cell(p) && (p == 0 || self.facets(p, f).any(|(g, _)| g == t.cell(p - 1)))
            })
            .expect("the diamond property holds in a cell-tuple structure");
        switched.cells[p] = other;
        Some(switched)
    }

    /// `o_p(t) = Π_{k ≤ p} o(C^{k−1}(t), C^k(t))` (Def. 1.11 with `o_0 ≡ 1`).
    pub fn tuple_orientation(&self, t: &Tuple, p: usize) -> i8 {
        (1..=p)
            .map(|k| {
                self.incidence(k)
                    .orientation(t.cell(k - 1), t.cell(k))
                    .expect("t is a flag")
            })
            .product()
    }

    /// Re-orients the boundary faces with `o(F, C) = −1` (negating `F`'s row of `D_{d−1}` and
    /// its entry in `D_d`), so that every boundary face is positively oriented relative to its
    /// cell (digest §1.9 convention); returns the faces flipped. Nothing to do for `d = 1`.
    pub(crate) fn orient_boundary_faces_outward(&mut self) -> Vec<usize> {
        let d = self.dimension;
        if d < 2 {
            return Vec::new();
        }
        let flipped: Vec<usize> = self
            .boundary_faces()
            .filter(|&f| self.face_cells(f).next().is_some_and(|(_, o)| o < 0))
            .collect();
        for &face in &flipped {
            let cell = self.face_cells[face][0];
            self.incidences[d - 1].flip_entry(face, cell);
            self.incidences[d - 2].flip_cell(face);
        }
        flipped
    }

    pub(crate) fn flip_component(&mut self, component: usize) {
        let d = self.dimension;
        for cell in 0..self.n_cells() {
            if self.components[cell] == component {
                self.incidences[d - 1].flip_cell(cell);
            }
        }
    }
}

/// The vertices of a p-cell, collected through the incidences (sorted).
fn face_vertices(incidences: &[SignedIncidence], p: usize, cell: usize) -> Vec<usize> {
    let mut cells = vec![cell];
    for q in (1..=p).rev() {
        let mut lower: Vec<usize> = cells
            .iter()
            .flat_map(|&c| incidences[q - 1].facets(c).map(|(f, _)| f))
            .collect();
        lower.sort_unstable();
        lower.dedup();
        cells = lower;
    }
    cells
}

/// The canonical form of a face cycle (rotated to start at its smallest vertex, then oriented
/// towards the smaller neighbour) and `+1` if `cycle` runs the same way, `−1` otherwise.
fn canonical_cycle(cycle: &[usize]) -> (Vec<usize>, i8) {
    let m = cycle.len();
    let start = (0..m).min_by_key(|&i| cycle[i]).expect("non-empty cycle");
    let forward = cycle[(start + 1) % m] < cycle[(start + m - 1) % m];
    let canonical = (0..m)
        .map(|k| {
            if forward {
                cycle[(start + k) % m]
            } else {
                cycle[(start + m - k) % m]
            }
        })
        .collect();
    (canonical, if forward { 1 } else { -1 })
}

/// Re-signs top cells so that every interior face has opposite orientations in its two cells
/// (Def. 1.9). Returns each cell's component, or the `(cell, face)` where propagation meets a
/// contradiction.
fn orient_globally(
    top: &mut SignedIncidence,
    face_cells: &[[usize; 2]],
) -> Result<Vec<usize>, (usize, usize)> {
    let n = top.n_cells();
    let mut sign = vec![0i8; n];
    let mut components = vec![usize::MAX; n];
    let mut stack = Vec::new();
    let mut n_components = 0;
    for seed in 0..n {
        if sign[seed] != 0 {
            continue;
        }
        sign[seed] = 1;
        components[seed] = n_components;
        stack.push(seed);
        while let Some(cell) = stack.pop() {
            for (face, o_cell) in top.facets(cell) {
                let [a, b] = face_cells[face];
                let other = if a == cell { b } else { a };
                if other == NO_CELL || other == cell {
                    continue;
                }
                let o_other = top.orientation(face, other).expect("transpose");
                // Require sign_cell·o_cell = −sign_other·o_other.
                let wanted = -sign[cell] * o_cell * o_other;
                if sign[other] == 0 {
                    sign[other] = wanted;
                    components[other] = n_components;
                    stack.push(other);
                } else if sign[other] != wanted {
                    return Err((other, face));
                }
            }
        }
        n_components += 1;
    }
    for (cell, &s) in sign.iter().enumerate() {
        if s < 0 {
            top.flip_cell(cell);
        }
    }
    Ok(components)
}
