//! Volume-based mesh-integrated SFEM operators (thesis §3.7.2, eqs 3.85–3.90; digest ch4
//! §(e)): the gradients of the volume function `V_i = Σ_c V(c) φ_i(x_c)` (3.85) of a cloud
//! whose integration mesh is advected with it, `δx_v = Σ_j φ_j(x_v) δx_j` (the advection
//! `Ψ_j = φ_j I` at the mesh vertices).
//!
//! With the cell volumes `V(c)`, centroids `x_c`, the vertex derivatives `∂V(c)/∂x_v`,
//! `∂x_c/∂x_v` ([`crate::mesh::derivatives`]) and the node-position derivatives of the linear
//! MLS shape functions ([`super::mls_position`]):
//! - `∂V_i/∂x_v = Σ_{c∋v} [φ_i(x_c) ∂V(c)/∂x_v + V(c) (∂x_c/∂x_v)ᵀ ∇φ_i(x_c)]` for every mesh
//!   vertex `v` ([`VolumeSfem::vertex_volume_derivatives`]);
//! - `A^vol_ij = Σ_c V(c) ∂φ_i/∂x_j(x_c)` (the mesh held fixed);
//! - `A^{I/B}_ij = Σ_{v interior/boundary} φ_j(x_v) ∂V_i/∂x_v`;
//! - primal (3.86) `A = A^vol + A^I + A^B = ∂V_i/∂x_j` (every vertex advected);
//! - boundary (3.89/3.90) `Γ = A^B`;
//! - dual (3.88, sign as in the digest) `A*_ij = −A^vol_ji − A^I_ji = −∂V_j/∂x_i` with the
//!   boundary vertices held fixed, so that `A* = −Aᵀ + Γᵀ` exactly.
//!
//! Identities, all exact (tested to round-off): translation invariance gives `Σ_j A_ij = 0`;
//! `Σ_i V_i = |M|` with the boundary fixed gives `Σ_i A_ij = Σ_i Γ_ij` and `Σ_j A*_ij = 0`;
//! `Σ_j V_j x_j = Σ_c V(c) x_c`, the first moment of the fixed domain, gives
//! `Σ_j A*_ij x_jᵀ = V_i I`: the dual is first-order consistent, whereas the primal is only
//! of order 0, linear MLS not being affine-covariant (Prop. 3.9). The Nitsche formulation
//! therefore uses the swapped set `(V, ∇' = A*, Γ' = Γᵀ)`, whose dual is `A` and which is
//! compatible because `Σ_j A_ij = 0` ([`crate::pde::nitsche_vsfem`]).
//!
//! `A^vol` is assembled as a sparse product: `∂φ_i/∂x_{j,a}(x_c) = L_{c,i}·R_{c,j,a} + δ_ij
//! d_{c,i,a}` ([`super::mls_position`]), so `A^vol_a = Lᵀ diag(V(c)) R_a + diag(Σ_c V(c) d)`,
//! with `D + 1` rows of `L` and `R_a` per cell.

use super::mls::shape_functions;
use super::mls_position::position_derivatives;
use super::sfem::{vector_operator, MeshSampling};
use super::Operators;
use crate::kernel::Weight;
use crate::mesh::derivatives::cell_vertex_derivatives;
use crate::mesh::Mesh;
use crate::neighbors::CellList;
use crate::sparse::CsrMatrix;
use crate::{Error, Point, Result};
use rayon::prelude::*;
use std::sync::Arc;

/// The volume-based SFEM operators of a cloud on an integration mesh (module doc), as `D`
/// scalar component matrices each.
#[derive(Debug, Clone)]
pub struct VolumeSfem<const D: usize> {
    /// The integration mesh (its vertices and boundary carry the Nitsche data).
    pub mesh: Arc<Mesh<D>>,
    /// `V_i = Σ_c V(c) φ_i(x_c)` (3.85).
    pub volumes: Vec<f64>,
    /// `A^vol + A^I`: the derivative of the volumes with the boundary vertices fixed.
    pub interior: [CsrMatrix; D],
    /// `Γ = A^B` (3.89).
    pub boundary: [CsrMatrix; D],
    /// `∂V_i/∂x_v`, one row per mesh vertex, one column per node.
    pub vertex_volume_derivatives: [CsrMatrix; D],
    /// `φ_j(x_v)`, one row per mesh vertex.
    pub vertex_values: CsrMatrix,
    /// Whether each mesh vertex lies on the boundary.
    pub boundary_vertices: Vec<bool>,
}

impl<const D: usize> VolumeSfem<D> {
    /// The operators of the cloud `points` (support radius `h`, linear MLS with `weight`) on
    /// `mesh`, reusing the centroid values and gradients of `sampling` (built on the same
    /// mesh, cloud, `h` and weight, with `order = 1`).
    ///
    /// # Errors
    /// [`Error::Unsupported`] for an order other than 1 or a singular weight (the node-position
    /// derivatives are those of linear MLS with a regular weight);
    /// [`Error::UnsupportedSample`] naming the first mesh vertex or cell whose support cannot
    /// carry the linear basis.
    ///
    /// # Panics
    /// If `sampling` does not have one column per point and one row per cell of `mesh`, or was
    /// built without the centroid derivatives ([`super::sfem::CentroidDerivatives::Skipped`]).
    #[track_caller]
    pub fn new(
        mesh: &Mesh<D>,
        sampling: &MeshSampling<D>,
        points: &[Point<D>],
        h: f64,
        order: usize,
        weight: Weight,
    ) -> Result<Self> {
        if order != 1 || weight.is_singular() {
            return Err(Error::Unsupported(format!(
                "the volume-based SFEM operators need linear MLS (order = 1) with a regular \
                 weight, not order {order}{}",
                if weight.is_singular() {
                    " with the singular weight"
                } else {
                    ""
                }
            )));
        }
        let n = points.len();
        let n_cells = mesh.n_cells();
        assert_eq!(sampling.n_nodes(), n, "one sampled node per point");
        assert_eq!(
            sampling.n_cells(),
            n_cells,
            "one sampled cell per mesh cell"
        );
        let centroid_gradients = sampling
            .cell_gradients
            .as_ref()
            .expect("the volume-based SFEM needs the shape-function gradients at the centroids");
        let cells = CellList::new(points, h)?;
        let unsupported = |what: &'static str, index: usize, x: Point<D>| {
            move |e: Error| match e {
                Error::SingularMomentMatrix { neighbours, .. } => Error::UnsupportedSample {
                    what,
                    index,
                    position: x.as_slice().to_vec(),
                    neighbours,
                    h,
                    order,
                },
                other => other,
            }
        };
        let vertices = mesh.vertices();
        let vertex_rows: Vec<Vec<(u32, f64)>> = vertices
            .par_iter()
            .enumerate()
            .map(|(v, x)| {
                shape_functions(&cells, points, x, h, 1, weight)
                    .map(|s| s.nodes.iter().zip(&s.values).map(|(&j, &f)| (j as u32, f)).collect())
                    .map_err(unsupported("vertex", v, *x))
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<_>>()?;
        let vertex_values = CsrMatrix::from_rows(n, vertex_rows);

        // A^vol = Lᵀ diag(V(c)) R_a + diagonal, D + 1 rows of L and R_a per cell.
        type CellRows<const D: usize> = (Vec<Vec<(u32, f64)>>, Vec<[Vec<(u32, f64)>; D]>);
        let per_cell: Vec<(CellRows<D>, Vec<(usize, Point<D>)>)> = (0..n_cells)
            .into_par_iter()
            .map(|c| {
                let x = &sampling.cell_centroids[c];
                let d = position_derivatives(&cells, points, x, h, weight)
                    .map_err(unsupported("cell", c, *x))?;
                let volume = sampling.cell_volumes[c];
                let left = (0..=D)
                    .map(|r| d.nodes.iter().zip(&d.left).map(|(&j, l)| (j as u32, l[r])).collect())
                    .collect();
                let right = (0..=D)
                    .map(|r| {
                        std::array::from_fn(|a| {
                            d.nodes
                                .iter()
                                .zip(&d.right)
                                .map(|(&j, rj)| (j as u32, rj[a][r]))
                                .collect()
                        })
                    })
                    .collect();
                let diagonal = d
                    .nodes
                    .iter()
                    .zip(&d.diagonal)
                    .map(|(&j, g)| (j, g * volume))
                    .collect();
                Ok(((left, right), diagonal))
            })
            .collect::<Vec<Result<_>>>()
            .into_iter()
            .collect::<Result<_>>()?;
        let mut left_rows = Vec::with_capacity((D + 1) * n_cells);
        let mut right_rows: [Vec<Vec<(u32, f64)>>; D] =
            std::array::from_fn(|_| Vec::with_capacity((D + 1) * n_cells));
        let mut row_weights = Vec::with_capacity((D + 1) * n_cells);
        let mut diagonal = vec![Point::<D>::zeros(); n];
        for (c, ((left, right), diag)) in per_cell.into_iter().enumerate() {
            for (l, r) in left.into_iter().zip(right) {
                left_rows.push(l);
                for (rows, ra) in right_rows.iter_mut().zip(r) {
                    rows.push(ra);
                }
                row_weights.push(sampling.cell_volumes[c]);
            }
            for (j, g) in diag {
                diagonal[j] += g;
            }
        }
        let left = CsrMatrix::from_rows(n, left_rows);
        let volume_part: [CsrMatrix; D] = std::array::from_fn(|a| {
            let right = CsrMatrix::from_rows(n, std::mem::take(&mut right_rows[a]));
            let diag: Vec<f64> = diagonal.iter().map(|g| g[a]).collect();
            CsrMatrix::weighted_gram(&left, &row_weights, &right).linear_combination(
                1.0,
                &CsrMatrix::diagonal(&diag),
                1.0,
            )
        });

        // ∂V_i/∂x_v = Σ_{c∋v} [φ_i(x_c) ∂V(c)/∂x_v + V(c) (∂x_c/∂x_v)ᵀ ∇φ_i(x_c)].
        let derivatives = cell_vertex_derivatives(mesh);
        let topology = mesh.topology();
        let mut vertex_cells: Vec<Vec<(usize, usize)>> = vec![Vec::new(); vertices.len()];
        for c in 0..n_cells {
            for (k, &v) in topology.cell_vertices(c).iter().enumerate() {
                vertex_cells[v].push((c, k));
            }
        }
        let derivative_rows: Vec<[Vec<(u32, f64)>; D]> = vertex_cells
            .par_iter()
            .map(|incident| {
                std::array::from_fn(|a| {
                    let mut row = Vec::new();
                    for &(c, k) in incident {
                        let dv = derivatives.volume(c)[k];
                        let jacobian = derivatives.centroid(c)[k];
                        let (columns, values) = sampling.cell_values.row(c);
                        row.extend(columns.iter().zip(values).map(|(&j, &f)| (j, f * dv[a])));
                        let volume = sampling.cell_volumes[c];
                        for b in 0..D {
                            let weight = volume * jacobian[(b, a)];
                            let (columns, values) = centroid_gradients[b].row(c);
                            row.extend(columns.iter().zip(values).map(|(&j, &g)| (j, weight * g)));
                        }
                    }
                    row
                })
            })
            .collect();
        let mut component_rows: [Vec<Vec<(u32, f64)>>; D] =
            std::array::from_fn(|_| Vec::with_capacity(vertices.len()));
        for rows in derivative_rows {
            for (target, row) in component_rows.iter_mut().zip(rows) {
                target.push(row);
            }
        }
        let vertex_volume_derivatives: [CsrMatrix; D] = std::array::from_fn(|a| {
            CsrMatrix::from_rows(n, std::mem::take(&mut component_rows[a]))
        });
        let boundary_vertices = topology.boundary_cells(0);
        let mask = |boundary: bool| -> Vec<f64> {
            boundary_vertices
                .iter()
                .map(|&b| f64::from(u8::from(b == boundary)))
                .collect()
        };
        let (inner, outer) = (mask(false), mask(true));
        let vertex_part = |weights: &[f64], a: usize| {
            CsrMatrix::weighted_gram(&vertex_volume_derivatives[a], weights, &vertex_values)
        };
        let interior: [CsrMatrix; D] = std::array::from_fn(|a| {
            volume_part[a].linear_combination(1.0, &vertex_part(&inner, a), 1.0)
        });
        let boundary: [CsrMatrix; D] = std::array::from_fn(|a| vertex_part(&outer, a));
        Ok(VolumeSfem {
            mesh: Arc::new(mesh.clone()),
            volumes: sampling.volumes(),
            interior,
            boundary,
            vertex_volume_derivatives,
            vertex_values,
            boundary_vertices,
        })
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.volumes.len()
    }

    /// The primal gradient (3.86) `A = A^vol + A^I + A^B = ∂V_i/∂x_j`, one matrix per component.
    pub fn primal(&self) -> [CsrMatrix; D] {
        std::array::from_fn(|a| self.interior[a].linear_combination(1.0, &self.boundary[a], 1.0))
    }

    /// The dual gradient (3.88) `A*_ij = −(A^vol + A^I)_ji`, one matrix per component.
    pub fn dual(&self) -> [CsrMatrix; D] {
        let minus = vec![-1.0; self.n_nodes()];
        std::array::from_fn(|a| self.interior[a].transpose().scale_rows(&minus))
    }

    /// `Γ` restricted to the boundary vertices with `keep[v]`:
    /// `Σ_{v: keep[v]} φ_j(x_v) ∂V_i/∂x_v`, one matrix per component.
    ///
    /// # Panics
    /// If `keep` does not have one flag per mesh vertex.
    #[track_caller]
    pub fn boundary_on(&self, keep: &[bool]) -> [CsrMatrix; D] {
        assert_eq!(
            keep.len(),
            self.boundary_vertices.len(),
            "one flag per mesh vertex"
        );
        let weights: Vec<f64> = keep
            .iter()
            .zip(&self.boundary_vertices)
            .map(|(&k, &b)| f64::from(u8::from(k && b)))
            .collect();
        std::array::from_fn(|a| {
            CsrMatrix::weighted_gram(
                &self.vertex_volume_derivatives[a],
                &weights,
                &self.vertex_values,
            )
        })
    }

    /// The primal triple `(V, A, Γ)` (eqs 3.85, 3.86, 3.89).
    pub fn operators(&self) -> Operators<D> {
        Operators::new(
            self.volumes.clone(),
            vector_operator(&self.primal()),
            vector_operator(&self.boundary),
        )
    }

    /// The swapped triple `(V, A*, Γᵀ)` whose gradient is first-order consistent and whose dual
    /// is `A` (module doc).
    pub fn swapped_operators(&self) -> Operators<D> {
        let transposed: [CsrMatrix; D] = std::array::from_fn(|a| self.boundary[a].transpose());
        Operators::new(
            self.volumes.clone(),
            vector_operator(&self.dual()),
            vector_operator(&transposed),
        )
    }
}
