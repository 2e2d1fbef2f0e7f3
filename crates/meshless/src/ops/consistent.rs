//! Variationally consistent cell gradients of order 1 for meshless Galerkin: the order-1
//! analogue of the Gauss-MLS gradient (4.20), which makes EFG with quadratic MLS pass the
//! quadratic patch test and converge at third order (issue 18).
//!
//! MLS shape functions are sampled at the points of [`CellRules`] (degree 2 in the cells,
//! degree 3 on the faces). On each cell `c`, with the linear basis
//! `p = (1, (x − x_c)/h_c, …)` (`x_c` the centroid, `h_c = V(c)^{1/D}`), the corrected gradient
//! is `∇̃φ_j(x) = ∇φ_j(x) + Σ_k ξ_jk p_k(x)` with `ξ_jk ∈ R^D` solving, for every `k`,
//!
//! `Σ_q w_q ∇̃φ_j(x_q) p_k(x_q) + Σ_q w_q φ_j(x_q) ∇p_k = Σ_{F∈∂c} o(F, c) Σ_e w_e φ_j(x_e) p_k(x_e) n_e`,
//!
//! the discrete divergence identity `∫_c ∇φ p + ∫_c φ ∇p = ∮_∂c φ p n` under the quadrature.
//! With the cell Gram matrix `M_kl = Σ_q w_q p_k p_l` this is `M ξ_j = r_j`,
//! `r_jk = Σ_e o w_e φ_j p_k n_e − Σ_q w_q (φ_j ∇p_k + ∇φ_j p_k)`. [`Consistency::Constant`]
//! keeps `p = 1` only (the discrete Stokes identity of Gauss-MLS, 4.20, at the cell points);
//! [`Consistency::None`] is the raw MLS gradient (`ξ = 0`).
//!
//! For a quadratic `u` reproduced by quadratic MLS the rules are exact, so `r(u) = M·0` and
//! `∇̃u = ∇u`: the corrected gradients are exact on quadratics, at the cell points and, with the
//! owner cell's `ξ`, at the boundary face points (where the Nitsche flux is evaluated).
//!
//! The defect of the identity for the linear `p` ([`CorrectedGradients::cell_defects`]) is the
//! order-1 generalisation of the Stokes error; it is round-off for [`Consistency::Linear`].

use super::mls::{shape_functions, ShapeFunctions};
use crate::kernel::Weight;
use crate::mesh::cell_rules::CellRules;
use crate::mesh::Mesh;
use crate::neighbors::CellList;
use crate::sparse::CsrMatrix;
use crate::{Error, Point, Result};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Which divergence identities the cell gradient is corrected to satisfy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Consistency {
    /// The MLS gradient as it is (`ξ = 0`).
    None,
    /// `p = 1`: the discrete Stokes identity of Gauss-MLS (4.20); linear patch test.
    Constant,
    /// `p` linear: the quadratic patch test and third order (issue 18).
    #[default]
    Linear,
}

impl Consistency {
    /// The number of basis functions `p_k` corrected for.
    fn basis_size(self, d: usize) -> usize {
        match self {
            Consistency::None => 0,
            Consistency::Constant => 1,
            Consistency::Linear => d + 1,
        }
    }
}

/// Above this condition number of a cell's Gram matrix `M` the correction is refused
/// ([`Error::SingularCellCorrection`]): a sliver cell whose quadrature points do not span the
/// linear functions.
pub const CELL_CONDITION_LIMIT: f64 = 1e10;

/// MLS shape functions sampled at the points of [`CellRules`].
#[derive(Debug, Clone)]
pub struct ConsistentSampling<const D: usize> {
    /// The quadrature points.
    pub rules: CellRules<D>,
    /// `φ_j(x_q)`, one row per cell point.
    pub values: CsrMatrix,
    /// `∂_a φ_j(x_q)`, one matrix per component, one row per cell point.
    pub gradients: [CsrMatrix; D],
    /// `φ_j(x_e)`, one row per face point.
    pub face_values: CsrMatrix,
    /// `∂_a φ_j(x_e)`, one matrix per component, one row per face point.
    pub face_gradients: [CsrMatrix; D],
    /// `∂_a φ_j(x_i)` at the nodes, one matrix per component (the nodal gradient of the
    /// discrete H¹ norm; exact on quadratics with quadratic MLS).
    pub node_gradients: [CsrMatrix; D],
    /// Positive nodal volumes `V_i = Σ_q w_q ψ_i(x_q)` with the Shepard functions
    /// `ψ_i = W_i / Σ_j W_j` of the weight's kernel (the Wendland C² kernel for the singular
    /// weight): `Σ_i V_i = Σ_q w_q`. Quadratic MLS shape functions can integrate to a negative
    /// number near the boundary, so `Σ_q w_q φ_i(x_q)` is no weight for the cloud norms.
    pub volumes: Vec<f64>,
    /// The facets `(F, o(F, c))` of each cell.
    cell_faces: Vec<Vec<(usize, i8)>>,
    /// `x_c` and `h_c = V(c)^{1/D}` of each cell.
    cell_frames: Vec<(Point<D>, f64)>,
    /// The boundary faces (in the order of `MeshSampling::boundary_faces`) with their cell and
    /// `o(F, c)`.
    boundary: Vec<(usize, usize, i8)>,
}

/// The corrected gradients of a [`ConsistentSampling`].
#[derive(Debug, Clone)]
pub struct CorrectedGradients<const D: usize> {
    /// `∇̃_a φ_j(x_q)`, one matrix per component, one row per cell point.
    pub cells: [CsrMatrix; D],
    /// `∇̃_a φ_j(x_e)` with the owner cell's correction, one row per point of the boundary
    /// faces, face by face in the order of [`ConsistentSampling::boundary_points`].
    pub boundary: [CsrMatrix; D],
    /// Per cell, `h_c / V(c) (Σ_{j,k,a} d_jka²)^{1/2}` with `d` the defect of the identity of
    /// the module doc for the linear `p`.
    pub cell_defects: Vec<f64>,
}

impl<const D: usize> CorrectedGradients<D> {
    /// The order-1 Stokes error: the volume-weighted root mean square of the cell defects,
    /// `(Σ_c V(c) δ_c² / Σ_c V(c))^{1/2}` (round-off for [`Consistency::Linear`]).
    pub fn linear_stokes_error(&self, sampling: &ConsistentSampling<D>) -> f64 {
        let (mut sum, mut volume) = (0.0, 0.0);
        for (c, d) in self.cell_defects.iter().enumerate() {
            let v: f64 = sampling.rules.weights[sampling.rules.cell(c)].iter().sum();
            sum += v * d * d;
            volume += v;
        }
        (sum / volume).sqrt()
    }
}

impl<const D: usize> CorrectedGradients<D> {
    /// The order-1 compatibility diagnostic of these gradients (corrected for `consistency`):
    /// the order-1 Stokes error ([`Self::linear_stokes_error`]) and the largest cell defect.
    pub fn linear_compatibility(
        &self,
        sampling: &ConsistentSampling<D>,
        consistency: Consistency,
    ) -> LinearCompatibility {
        let (worst_cell, max_cell_defect) =
            self.cell_defects
                .iter()
                .copied()
                .enumerate()
                .fold(
                    (0, 0.0),
                    |best, (c, d)| if d > best.1 { (c, d) } else { best },
                );
        LinearCompatibility {
            consistency,
            n_cells: self.cell_defects.len(),
            stokes_error_linear: self.linear_stokes_error(sampling),
            max_cell_defect,
            worst_cell,
        }
    }
}

/// The defect of the order-1 cell identity (module doc) of a mesh sampling: the higher-order
/// compatibility diagnostic of issue 18, item 3 (round-off for [`Consistency::Linear`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LinearCompatibility {
    /// The correction of the gradients.
    pub consistency: Consistency,
    /// The number of cells.
    pub n_cells: usize,
    /// `(Σ_c V(c) δ_c² / Σ_c V(c))^{1/2}` ([`CorrectedGradients::linear_stokes_error`]).
    pub stokes_error_linear: f64,
    /// `max_c δ_c` ([`CorrectedGradients::cell_defects`]).
    pub max_cell_defect: f64,
    /// The cell of the largest defect.
    pub worst_cell: usize,
}

impl<const D: usize> ConsistentSampling<D> {
    /// Samples the MLS shape functions of order `order` with support radius `h` at the cell
    /// and face points of `mesh`.
    ///
    /// # Errors
    /// [`Error::UnsupportedSample`] naming a quadrature point whose neighbourhood cannot
    /// support the basis (`what` is `"cell point"` or `"face point"`).
    ///
    /// # Panics
    /// If the mesh is not full-dimensional, `D` is not 2 or 3, or `points` is empty.
    pub fn new(
        mesh: &Mesh<D>,
        points: &[Point<D>],
        h: f64,
        order: usize,
        weight: Weight,
    ) -> Result<Self> {
        let rules = CellRules::new(mesh);
        let cells = CellList::new(points, h)?;
        let sample = |xs: &[Point<D>], what: &'static str| -> Result<Vec<ShapeFunctions<D>>> {
            xs.par_iter()
                .enumerate()
                .map(|(index, x)| {
                    shape_functions(&cells, points, x, h, order, weight).map_err(|e| match e {
                        Error::SingularMomentMatrix { neighbours, .. } => {
                            Error::UnsupportedSample {
                                what,
                                index,
                                position: x.as_slice().to_vec(),
                                neighbours,
                                h,
                                order,
                            }
                        }
                        other => other,
                    })
                })
                .collect::<Vec<_>>()
                .into_iter()
                .collect()
        };
        let cell_shapes = sample(&rules.points, "cell point")?;
        let face_shapes = sample(&rules.face_points, "face point")?;
        let node_shapes = sample(points, "node")?;
        let volumes = shepard_volumes(&rules, &cell_shapes, points, h, weight, points.len());
        let n = points.len();
        let rows = |shapes: &[ShapeFunctions<D>],
                    pick: &dyn Fn(&ShapeFunctions<D>, usize) -> f64| {
            let rows = shapes
                .iter()
                .map(|s| {
                    s.nodes
                        .iter()
                        .enumerate()
                        .map(|(k, &j)| (j as u32, pick(s, k)))
                        .collect()
                })
                .collect();
            CsrMatrix::from_rows(n, rows)
        };
        let values = rows(&cell_shapes, &|s, k| s.values[k]);
        let gradients = std::array::from_fn(|a| rows(&cell_shapes, &|s, k| s.gradients[k][a]));
        let face_values = rows(&face_shapes, &|s, k| s.values[k]);
        let face_gradients = std::array::from_fn(|a| rows(&face_shapes, &|s, k| s.gradients[k][a]));
        let node_gradients = std::array::from_fn(|a| rows(&node_shapes, &|s, k| s.gradients[k][a]));
        let topology = mesh.topology();
        let cell_faces = (0..mesh.n_cells()).map(|c| topology.facets(D, c).collect()).collect();
        let cell_frames = (0..mesh.n_cells())
            .map(|c| {
                let volume: f64 = rules.weights[rules.cell(c)].iter().sum();
                (mesh.geometry().centroid(D, c), volume.powf(1.0 / D as f64))
            })
            .collect();
        let boundary = topology
            .boundary_faces()
            .map(|f| {
                let (c, o) = topology.face_cells(f).next().expect("a face has a cell");
                (f, c, o)
            })
            .collect();
        Ok(ConsistentSampling {
            rules,
            values,
            gradients,
            face_values,
            face_gradients,
            node_gradients,
            volumes,
            cell_faces,
            cell_frames,
            boundary,
        })
    }

    /// The number of cells.
    pub fn n_cells(&self) -> usize {
        self.cell_frames.len()
    }

    /// The points of the boundary faces, face by face (the order of
    /// `MeshSampling::boundary_faces`): `(boundary face index, position, outward w_e n_e |F_e|)`.
    pub fn boundary_points(&self) -> Vec<(usize, Point<D>, Point<D>)> {
        let mut out = Vec::new();
        for (k, &(f, _, o)) in self.boundary.iter().enumerate() {
            for e in self.rules.face(f) {
                out.push((
                    k,
                    self.rules.face_points[e],
                    self.rules.face_normals[e] * f64::from(o),
                ));
            }
        }
        out
    }

    /// `φ_j(x_e)` at the boundary points, one row each (order of [`Self::boundary_points`]).
    pub fn boundary_values(&self) -> CsrMatrix {
        let rows = self
            .boundary
            .iter()
            .flat_map(|&(f, _, _)| self.rules.face(f))
            .map(|e| {
                let (c, v) = self.face_values.row(e);
                c.iter().copied().zip(v.iter().copied()).collect()
            })
            .collect();
        CsrMatrix::from_rows(self.values.n_cols(), rows)
    }

    /// The corrected gradients of `consistency` (module doc).
    ///
    /// # Errors
    /// [`Error::SingularCellCorrection`] naming the first cell whose Gram matrix `M` has a
    /// condition number above [`CELL_CONDITION_LIMIT`] (a sliver).
    pub fn corrected(&self, consistency: Consistency) -> Result<CorrectedGradients<D>> {
        let mut owned: Vec<Vec<usize>> = vec![Vec::new(); self.n_cells()];
        for (k, &(_, c, _)) in self.boundary.iter().enumerate() {
            owned[c].push(k);
        }
        let per_cell: Vec<CellRows<D>> = (0..self.n_cells())
            .into_par_iter()
            .map(|c| self.correct_cell(c, consistency, &owned[c]))
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<_>>()?;
        let n = self.values.n_cols();
        let mut cell_rows = Vec::with_capacity(self.values.n_rows());
        let mut boundary_rows: Vec<Vec<CellRow<D>>> = vec![Vec::new(); self.boundary.len()];
        let mut cell_defects = Vec::with_capacity(self.n_cells());
        for (c, rows) in per_cell.into_iter().enumerate() {
            cell_rows.extend(rows.cells);
            for (k, face) in owned[c].iter().zip(rows.boundary) {
                boundary_rows[*k] = face;
            }
            cell_defects.push(rows.defect);
        }
        let boundary_rows: Vec<CellRow<D>> = boundary_rows.into_iter().flatten().collect();
        let component = |rows: &[CellRow<D>], a: usize| {
            CsrMatrix::from_rows(
                n,
                rows.iter()
                    .map(|r| r.iter().map(|(j, g)| (*j, g[a])).collect())
                    .collect(),
            )
        };
        Ok(CorrectedGradients {
            cells: std::array::from_fn(|a| component(&cell_rows, a)),
            boundary: std::array::from_fn(|a| component(&boundary_rows, a)),
            cell_defects,
        })
    }

    /// The linear basis `p(x)` of cell `c`, `(1, (x − x_c)/h_c)`.
    fn basis(&self, c: usize, x: &Point<D>) -> [f64; 4] {
        let (centre, size) = self.cell_frames[c];
        let mut p = [0.0; 4];
        p[0] = 1.0;
        for a in 0..D {
            p[a + 1] = (x[a] - centre[a]) / size;
        }
        p
    }

    /// The corrected rows of cell `c` and of the boundary faces it owns (`owned`, indices into
    /// `boundary`), and its defect.
    #[allow(non_snake_case)]
    fn correct_cell(
        &self,
        c: usize,
        consistency: Consistency,
        owned: &[usize],
    ) -> Result<CellRows<D>> {
        let full = D + 1;
        let m = consistency.basis_size(D);
        let (_, size) = self.cell_frames[c];
        let cell_points = self.rules.cell(c);
        // The nodes seen by the cell: its points' supports and its faces' points' supports.
        let mut nodes: Vec<u32> = cell_points
            .clone()
            .flat_map(|q| self.values.row(q).0.iter().copied())
            .chain(self.cell_faces[c].iter().flat_map(|&(f, _)| {
                self.rules
                    .face(f)
                    .flat_map(|e| self.face_values.row(e).0.iter().copied())
            }))
            .collect();
        nodes.sort_unstable();
        nodes.dedup();
        let local = |j: u32| nodes.binary_search(&j).expect("a node of the cell");
        // r[j][k][a] over the full linear basis.
        let mut r = vec![[[0.0; D]; 4]; nodes.len()];
        let mut M = DMatrix::<f64>::zeros(full, full);
        let mut volume = 0.0;
        for q in cell_points.clone() {
            let w = self.rules.weights[q];
            volume += w;
            let p = self.basis(c, &self.rules.points[q]);
            for k in 0..full {
                for l in 0..full {
                    M[(k, l)] += w * p[k] * p[l];
                }
            }
            let (columns, values) = self.values.row(q);
            for (&j, &phi) in columns.iter().zip(values) {
                // −Σ_q w_q φ_j ∇p_k: ∇p_k = e_{k−1}/h_c for k ≥ 1.
                let rj = &mut r[local(j)];
                for a in 0..D {
                    rj[a + 1][a] -= w * phi / size;
                }
            }
            for a in 0..D {
                let (columns, values) = self.gradients[a].row(q);
                for (&j, &g) in columns.iter().zip(values) {
                    let rj = &mut r[local(j)];
                    for k in 0..full {
                        rj[k][a] -= w * g * p[k];
                    }
                }
            }
        }
        for &(f, o) in &self.cell_faces[c] {
            for e in self.rules.face(f) {
                let n = self.rules.face_normals[e] * f64::from(o);
                let p = self.basis(c, &self.rules.face_points[e]);
                let (columns, values) = self.face_values.row(e);
                for (&j, &phi) in columns.iter().zip(values) {
                    let rj = &mut r[local(j)];
                    for k in 0..full {
                        for a in 0..D {
                            rj[k][a] += phi * p[k] * n[a];
                        }
                    }
                }
            }
        }
        // ξ_j = M⁻¹ r_j on the first m basis functions.
        let xi: Vec<[[f64; D]; 4]> = if m == 0 {
            vec![[[0.0; D]; 4]; nodes.len()]
        } else {
            let block = M.view((0, 0), (m, m)).into_owned();
            let eigen = block.clone().symmetric_eigen();
            let (low, high) =
                eigen.eigenvalues.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &v| {
                    (l.min(v), h.max(v.abs()))
                });
            let condition = if low > 0.0 { high / low } else { f64::INFINITY };
            if condition.is_nan() || condition > CELL_CONDITION_LIMIT {
                return Err(Error::SingularCellCorrection {
                    cell: c,
                    condition,
                    limit: CELL_CONDITION_LIMIT,
                });
            }
            let cholesky = block.cholesky().expect("positive definite: the condition is bounded");
            r.iter()
                .map(|rj| {
                    let rhs = DMatrix::from_fn(m, D, |k, a| rj[k][a]);
                    let solution = cholesky.solve(&rhs);
                    let mut out = [[0.0; D]; 4];
                    for k in 0..m {
                        for a in 0..D {
                            out[k][a] = solution[(k, a)];
                        }
                    }
                    out
                })
                .collect()
        };
        // The defect d_j = r_j − M[:, :m] ξ_j over the full basis.
        let mut squared = 0.0;
        for (rj, xj) in r.iter().zip(&xi) {
            for k in 0..full {
                for a in 0..D {
                    let mut d = rj[k][a];
                    for l in 0..m {
                        d -= M[(k, l)] * xj[l][a];
                    }
                    squared += d * d;
                }
            }
        }
        let row_at = |x: &Point<D>, raw: &mut Vec<(u32, Point<D>)>| -> CellRow<D> {
            let p = self.basis(c, x);
            let mut row: Vec<(u32, Point<D>)> = nodes
                .iter()
                .zip(&xi)
                .map(|(&j, xj)| {
                    let mut g = Point::<D>::zeros();
                    for (k, pk) in p.iter().enumerate().take(m) {
                        for a in 0..D {
                            g[a] += xj[k][a] * pk;
                        }
                    }
                    (j, g)
                })
                .collect();
            for (j, g) in raw.drain(..) {
                row[local(j)].1 += g;
            }
            row.retain(|(_, g)| g.iter().any(|v| *v != 0.0));
            row
        };
        let mut raw = Vec::new();
        let cells = cell_points
            .map(|q| {
                for a in 0..D {
                    let (columns, values) = self.gradients[a].row(q);
                    for (&j, &g) in columns.iter().zip(values) {
                        let mut v = Point::<D>::zeros();
                        v[a] = g;
                        raw.push((j, v));
                    }
                }
                row_at(&self.rules.points[q], &mut raw)
            })
            .collect();
        // On a boundary face the corrected gradient is ∇φ_j(x_e) + Σ_k ξ_jk p_k(x_e), the owner
        // cell's correction evaluated at the face point.
        let boundary = owned
            .iter()
            .map(|&k| {
                let (f, _, _) = self.boundary[k];
                self.rules
                    .face(f)
                    .map(|e| {
                        for a in 0..D {
                            let (columns, values) = self.face_gradients[a].row(e);
                            for (&j, &g) in columns.iter().zip(values) {
                                let mut v = Point::<D>::zeros();
                                v[a] = g;
                                raw.push((j, v));
                            }
                        }
                        row_at(&self.rules.face_points[e], &mut raw)
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        Ok(CellRows {
            cells,
            boundary,
            defect: squared.sqrt() * size / volume,
        })
    }
}

/// The Shepard volumes of [`ConsistentSampling::volumes`], from the supports of the sampled
/// cell points.
fn shepard_volumes<const D: usize>(
    rules: &CellRules<D>,
    shapes: &[ShapeFunctions<D>],
    points: &[Point<D>],
    h: f64,
    weight: Weight,
    n: usize,
) -> Vec<f64> {
    let kernel = match weight {
        Weight::Regular(kernel) => Weight::Regular(kernel),
        _ => Weight::default(),
    };
    let mut volumes = vec![0.0; n];
    let mut w = Vec::new();
    for ((x, weight_q), shape) in rules.points.iter().zip(&rules.weights).zip(shapes) {
        w.clear();
        w.extend(shape.nodes.iter().map(|&j| kernel.value((points[j] - x).norm() / h)));
        let total: f64 = w.iter().sum();
        for (&j, wj) in shape.nodes.iter().zip(&w) {
            volumes[j] += weight_q * wj / total;
        }
    }
    volumes
}

/// One corrected gradient row: `(node, ∇̃φ_j)`.
type CellRow<const D: usize> = Vec<(u32, Point<D>)>;

/// The corrected rows of one cell.
struct CellRows<const D: usize> {
    cells: Vec<CellRow<D>>,
    /// Per owned boundary face, one row per face point.
    boundary: Vec<Vec<CellRow<D>>>,
    defect: f64,
}
