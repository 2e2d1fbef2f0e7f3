//! Mesh-integrated SFEM operators (thesis Def. 2.27, eqs. 2.77–2.82) and the cell gradients of
//! meshless Galerkin (EFG, eqs. 4.20–4.21), built from MLS shape functions sampled at the
//! centroids of an integration mesh that is independent of the cloud.
//!
//! With cells `c` (volume `V(c)`, centroid `x_c`), faces `F` (vector area `Γ(F)`, centroid
//! `x_F`, orientation `o(F, c)` outward from `c`) and boundary faces oriented outward:
//! - volumes (2.77): `V_i = Σ_c V(c) φ_i(x_c)`;
//! - Gauss-MLS cell gradient (4.20): `A_{c,j} = Σ_{F∈∂c} o(F, c) Γ(F) φ_j(x_F)`, plus, on
//!   interior faces of a 3-D mesh, the first-moment term `o(F, c) (M_F − Γ(F) x_Fᵀ) ∇φ_j(x_F)`
//!   (`M_F` the face first moment, [`crate::mesh::Geometry::face_first_moment`]). It vanishes on
//!   planar faces; on non-planar faces (jittered hexahedra) it restores `Σ_j A_{c,j} u_j =
//!   V(c) ∇u` for affine `u`, because `Σ_F o M_F = V(c) I` while `Σ_F o Γ(F) x_Fᵀ ≠ V(c) I`
//!   (ch1 digest §3.4). Without it linear consistency and the patch test fail by a few percent
//!   on such meshes. Boundary faces keep the one-point term so that the mixed Stokes condition
//!   below stays exact whatever the mesh; a cell with a non-planar *boundary* face is therefore
//!   not linearly exact (boxes meshed with interior jitter, simplices and 2-D meshes have
//!   planar boundary faces);
//! - nodal gradient (2.80–2.81): `A_ij = Σ_c φ_i(x_c) A_{c,j}` (identity 4.23);
//! - boundary (2.79): `Γ_ij = Σ_{F∈∂M} Γ(F) φ_i(x_F) φ_j(x_F)`, symmetric.
//!
//! Interior faces cancel in `Σ_c A_{c,j}` and the shape functions sum to one, so
//! `Σ_i A_ij = Σ_i Γ_ij` holds to round-off (Prop. 2.10) whatever the cloud and mesh.

use super::consistent::ConsistentSampling;
use super::mls::{self, ShapeFunctions};
use super::volume_sfem::VolumeSfem;
use super::Operators;
use crate::kernel::Weight;
use crate::mesh::Mesh;
use crate::neighbors::CellList;
use crate::sparse::{CsrMatrix, GramSum, Graph, VecCsr};
use crate::{Error, Point, Result};
use nalgebra::SMatrix;
use rayon::prelude::*;
use std::borrow::Cow;
use std::sync::Arc;

/// A boundary face of the integration mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryFace<const D: usize> {
    /// The face centroid `x_F`.
    pub centroid: Point<D>,
    /// The outward vector area `Γ(F)`.
    pub vector_area: Point<D>,
    /// The cell that owns the face.
    pub cell: usize,
}

/// The cell-based gradients `A_{c,i} ∈ R^D` of meshless Galerkin.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CellGradientKind {
    /// Gauss MLS (4.20): `A_{c,i} = Σ_{F∈∂c} o(F, c) Γ(F) φ_i(x_F)` (with the first-moment
    /// term on non-planar interior faces, see the module doc); satisfies the mixed Stokes
    /// condition (4.25) exactly.
    GaussMls,
    /// One-point FMLS (4.21): `A_{c,i} = V(c) ∇φ_i(x_c)`; satisfies (4.25) only asymptotically.
    OnePointFmls,
    /// One-point DMLS (4.22): `A_{c,i} = V(c) ψ_i(x_c)`; satisfies (4.25) neither exactly nor
    /// asymptotically, so it fails the patch test.
    OnePointDmls,
}

/// Whether a [`MeshSampling`] samples the shape functions' derivatives at the cell centroids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CentroidDerivatives {
    /// Sampled: the one-point cell gradients ([`CellGradientKind::OnePointFmls`],
    /// [`CellGradientKind::OnePointDmls`]) and the volume-based SFEM need them.
    Sampled,
    /// Skipped: Gauss MLS and the nodal SFEM use values only at the centroids.
    Skipped,
}

/// MLS shape functions sampled on an integration mesh, with everything the SFEM operators and
/// EFG assembly need.
#[derive(Debug, Clone)]
pub struct MeshSampling<const D: usize> {
    /// `V(c)` for every cell.
    pub cell_volumes: Vec<f64>,
    /// `x_c` for every cell.
    pub cell_centroids: Vec<Point<D>>,
    /// The boundary faces, oriented outward.
    pub boundary_faces: Vec<BoundaryFace<D>>,
    /// `φ_j(x_c)`, one row per cell (shared with the [`NodalGradient::Factored`] of a system).
    pub cell_values: Arc<CsrMatrix>,
    /// `∂_a φ_j(x_c)`, one matrix per component `a`, one row per cell; `None` if sampled
    /// without [`CentroidDerivatives::Sampled`].
    pub cell_gradients: Option<[CsrMatrix; D]>,
    /// The DMLS derivatives `(ψ_j(x_c))_a` (D.13), one matrix per component, one row per cell;
    /// `None` if sampled without [`CentroidDerivatives::Sampled`].
    pub cell_diffuse_gradients: Option<[CsrMatrix; D]>,
    /// `φ_j(x_F)`, one row per boundary face (in the order of `boundary_faces`).
    pub boundary_values: CsrMatrix,
    /// Gauss-MLS cell gradient (4.20), one matrix per component, one row per cell (shared
    /// with the [`NodalGradient::Factored`] of a system).
    pub gauss_gradient: Arc<[CsrMatrix; D]>,
    /// `φ_j(x_i)` at the nodes themselves (the reconstruction of the stabilisation 4.15).
    pub node_values: CsrMatrix,
    /// Faces of the integration mesh, all sampled.
    pub n_faces: usize,
    /// Interior faces whose first-moment term is non-zero (non-planar faces of a 3-D mesh).
    pub n_curved_faces: usize,
    /// The shape functions at the points of a degree-2 cell rule, for the variationally
    /// consistent EFG formulation ([`super::consistent`]); `None` unless asked for with
    /// [`MeshSampling::with_consistent`].
    pub consistent: Option<Arc<ConsistentSampling<D>>>,
    /// The volume-based SFEM operators ([`super::volume_sfem`]) of the formulation
    /// `nodal-vsfem`; `None` unless asked for with [`MeshSampling::with_volume_sfem`].
    pub volume_sfem: Option<Arc<VolumeSfem<D>>>,
}

impl<const D: usize> MeshSampling<D> {
    /// Samples the MLS shape functions of order `order` with support radius `h` at the cell and
    /// face centroids of `mesh` and at the nodes, with their derivatives at the cell centroids
    /// ([`MeshSampling::build`] with [`CentroidDerivatives::Sampled`]).
    ///
    /// # Errors
    /// [`Error::UnsupportedSample`] if a centroid sees too few nodes to support the basis
    /// (it names the cell, face or node); [`Error::Unsupported`] for an order above 2.
    ///
    /// # Panics
    /// If the mesh is not full-dimensional (`d ≠ D`) or `points` is empty.
    pub fn new(
        mesh: &Mesh<D>,
        points: &[Point<D>],
        h: f64,
        order: usize,
        weight: Weight,
    ) -> Result<Self> {
        Self::build(mesh, points, h, order, weight, CentroidDerivatives::Sampled)
    }

    /// Samples the MLS shape functions as [`MeshSampling::new`] does, with the derivatives at
    /// the cell centroids only if `derivatives` asks for them. Faces get derivatives only where
    /// the first-moment term needs them (non-planar interior faces of a 3-D mesh) and nodes
    /// never: values alone cost about a third of a fit with derivatives.
    ///
    /// # Errors
    /// As [`MeshSampling::new`].
    ///
    /// # Panics
    /// As [`MeshSampling::new`].
    pub fn build(
        mesh: &Mesh<D>,
        points: &[Point<D>],
        h: f64,
        order: usize,
        weight: Weight,
        derivatives: CentroidDerivatives,
    ) -> Result<Self> {
        Self::sample_on(mesh, points, h, order, weight, derivatives, None)
    }

    /// The sampling of a part of the mesh and cloud (a distributed run's piece,
    /// [`crate::pde::piece`]): rows for the given `cells` and `nodes` only, in their order;
    /// the faces of those cells are sampled (`n_faces` counts them), and the boundary faces are
    /// the whole mesh's whose owning cell is one of `cells`, with [`BoundaryFace::cell`] that
    /// cell's position in `cells`. With every cell and node it is [`MeshSampling::build`].
    ///
    /// # Errors
    /// As [`MeshSampling::new`], naming mesh cells, faces and nodes by their global index.
    ///
    /// # Panics
    /// As [`MeshSampling::new`], and if `cells` or `nodes` is not sorted, distinct and in range.
    #[track_caller]
    pub fn build_part(
        mesh: &Mesh<D>,
        points: &[Point<D>],
        (h, order, weight): (f64, usize, Weight),
        derivatives: CentroidDerivatives,
        cells: &[usize],
        nodes: &[usize],
    ) -> Result<Self> {
        let sorted = |v: &[usize], len: usize, what: &str| {
            assert!(
                v.windows(2).all(|w| w[0] < w[1]) && v.last().is_none_or(|&l| l < len),
                "the part's {what} are sorted, distinct and exist"
            );
        };
        sorted(cells, mesh.n_cells(), "cells");
        sorted(nodes, points.len(), "nodes");
        Self::sample_on(
            mesh,
            points,
            h,
            order,
            weight,
            derivatives,
            Some((cells, nodes)),
        )
    }

    /// [`MeshSampling::build`] on every cell and node, or [`MeshSampling::build_part`] on a
    /// part.
    fn sample_on(
        mesh: &Mesh<D>,
        points: &[Point<D>],
        h: f64,
        order: usize,
        weight: Weight,
        derivatives: CentroidDerivatives,
        part: Option<(&[usize], &[usize])>,
    ) -> Result<Self> {
        assert_eq!(mesh.dimension(), D, "SFEM needs a full-dimensional mesh");
        let n = points.len();
        let list = CellList::new(points, h)?;
        let geometry = mesh.geometry();
        let topology = mesh.topology();
        let sample = |x: &Point<D>, what: &'static str, index: usize, derivatives: bool| {
            mls::sample(&list, points, x, h, order, weight, derivatives).map_err(|e| match e {
                Error::SingularMomentMatrix { neighbours, .. } => Error::UnsupportedSample {
                    what,
                    index,
                    position: x.as_slice().to_vec(),
                    neighbours,
                    h,
                    order,
                },
                other => other,
            })
        };
        let (cells, nodes): (Vec<usize>, Vec<usize>) = match part {
            Some((cells, nodes)) => (cells.to_vec(), nodes.to_vec()),
            None => ((0..mesh.n_cells()).collect(), (0..n).collect()),
        };
        let cell_volumes: Vec<f64> = cells.iter().map(|&c| mesh.cell_volume(c)).collect();
        let cell_centroids: Vec<Point<D>> =
            cells.iter().map(|&c| geometry.centroid(D, c)).collect();
        // Parallel results are collected before the first error is taken, so errors name the
        // lowest failing cell, face or node whatever the thread schedule.
        let at_centroids = derivatives == CentroidDerivatives::Sampled;
        let cell_shapes: Vec<ShapeFunctions<D>> = cells
            .par_iter()
            .zip(&cell_centroids)
            .map(|(&c, x)| sample(x, "cell", c, at_centroids))
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<_>>()?;
        let cell_values = Arc::new(sampled_matrix(n, &cell_shapes, |s, k| s.values[k]));
        let component = |a: usize, pick: fn(&ShapeFunctions<D>) -> &[Point<D>]| {
            sampled_matrix(n, &cell_shapes, |s, k| pick(s)[k][a])
        };
        let (cell_gradients, cell_diffuse_gradients) = if at_centroids {
            (
                Some(std::array::from_fn(|a| component(a, |s| &s.gradients))),
                Some(std::array::from_fn(|a| {
                    component(a, |s| &s.diffuse_gradients)
                })),
            )
        } else {
            (None, None)
        };
        drop(cell_shapes);
        let node_shapes: Vec<ShapeFunctions<D>> = nodes
            .par_iter()
            .map(|&i| sample(&points[i], "node", i, false))
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<_>>()?;
        let node_values = sampled_matrix(n, &node_shapes, |s, k| s.values[k]);
        drop(node_shapes);
        // The faces of the cells, each once, and where each sits among them.
        let faces: Vec<usize> = match part {
            Some(_) => {
                let mut faces: Vec<usize> = cells
                    .iter()
                    .flat_map(|&c| topology.facets(D, c).map(|(f, _)| f))
                    .collect();
                faces.sort_unstable();
                faces.dedup();
                faces
            }
            None => (0..topology.n_faces()).collect(),
        };
        let mut face_position = vec![u32::MAX; topology.n_faces()];
        for (k, &f) in faces.iter().enumerate() {
            face_position[f] = k as u32;
        }
        // The first-moment correction C_F = M_F − Γ(F) x_Fᵀ of the non-planar interior faces
        // (in 2-D faces are segments, planar). Planar faces have M_F = Γ(F) x_Fᵀ up to
        // round-off in the face's own scale, and no correction.
        let corrections: Vec<Option<SMatrix<f64, D, D>>> = faces
            .par_iter()
            .map(|&f| {
                if D < 3 || topology.is_boundary_face(f) {
                    return None;
                }
                let correction = geometry.face_first_moment(f)
                    - geometry.vector_area(f) * geometry.centroid(D - 1, f).transpose();
                let area = geometry.vector_area(f).norm();
                (correction.norm() > 1e-10 * area * area.sqrt()).then_some(correction)
            })
            .collect();
        let n_curved_faces = corrections.iter().filter(|c| c.is_some()).count();
        let face_shapes: Vec<ShapeFunctions<D>> = faces
            .par_iter()
            .zip(&corrections)
            .map(|(&f, correction)| {
                sample(
                    &geometry.centroid(D - 1, f),
                    "face",
                    f,
                    correction.is_some(),
                )
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<_>>()?;
        let at_face = |f: usize| face_position[f] as usize;
        // The boundary faces of the whole mesh, kept where the owning cell is one of `cells`.
        let (boundary_faces, boundary_ids): (Vec<BoundaryFace<D>>, Vec<usize>) = mesh
            .outward_boundary_faces()
            .into_iter()
            .filter_map(|(f, vector_area)| {
                let owner = topology.face_cells(f).next().expect("a face has a cell").0;
                let cell = match part {
                    Some(_) => cells.binary_search(&owner).ok()?,
                    None => owner,
                };
                let face = BoundaryFace {
                    centroid: geometry.centroid(D - 1, f),
                    vector_area,
                    cell,
                };
                Some((face, f))
            })
            .unzip();
        let boundary_shapes = boundary_ids.iter().map(|&f| &face_shapes[at_face(f)]);
        let boundary_values = CsrMatrix::from_parts(
            n,
            offsets(boundary_shapes.clone().map(|s| s.nodes.len())),
            boundary_shapes
                .clone()
                .flat_map(|s| s.nodes.iter().map(|&j| j as u32))
                .collect(),
            boundary_shapes.flat_map(|s| s.values.iter().copied()).collect(),
        );
        // Each row is gathered from the cell's faces (a node once per face that sees it) in a
        // scratch buffer of the thread, merged there, and stored at its merged length. Rows
        // kept at their gathered capacity (each node about once per face) raised the peak of
        // the 3-D peer problem at 3·10⁵ nodes from 5.9 to 7.3 GB (BENCHMARKS.md).
        let gauss_rows: Vec<Vec<(u32, Point<D>)>> = cells
            .par_iter()
            .map_init(Vec::new, |row, &c| {
                row.clear();
                for (f, o) in topology.facets(D, c) {
                    let o = f64::from(o);
                    let oriented = geometry.vector_area(f) * o;
                    let s = &face_shapes[at_face(f)];
                    match &corrections[at_face(f)] {
                        None => row.extend(
                            s.nodes.iter().zip(&s.values).map(|(&j, &v)| (j as u32, oriented * v)),
                        ),
                        Some(correction) => {
                            row.extend(
                                s.nodes.iter().zip(&s.values).zip(&s.gradients).map(
                                    |((&j, &v), g)| (j as u32, oriented * v + correction * g * o),
                                ),
                            )
                        }
                    }
                }
                merge_row(row);
                row.clone()
            })
            .collect();
        drop(face_shapes);
        let gauss_gradient = Arc::new(components_matrix(n, &gauss_rows));
        Ok(MeshSampling {
            cell_volumes,
            cell_centroids,
            boundary_faces,
            cell_values,
            cell_gradients,
            cell_diffuse_gradients,
            boundary_values,
            gauss_gradient,
            node_values,
            n_faces: faces.len(),
            n_curved_faces,
            consistent: None,
            volume_sfem: None,
        })
    }

    /// The same sampling with the shape functions also sampled at the cell and face points
    /// of [`ConsistentSampling`] (same `mesh`, `points`, `h`, `order` and `weight` as
    /// [`MeshSampling::new`]).
    ///
    /// # Errors
    /// As [`ConsistentSampling::new`].
    pub fn with_consistent(
        mut self,
        mesh: &Mesh<D>,
        points: &[Point<D>],
        h: f64,
        order: usize,
        weight: Weight,
    ) -> Result<Self> {
        self.consistent = Some(Arc::new(ConsistentSampling::new(
            mesh, points, h, order, weight,
        )?));
        Ok(self)
    }

    /// The same sampling with the volume-based SFEM operators of [`VolumeSfem::new`] (same
    /// `mesh`, `points`, `h`, `order` and `weight` as [`MeshSampling::new`]).
    ///
    /// # Errors
    /// As [`VolumeSfem::new`].
    pub fn with_volume_sfem(
        mut self,
        mesh: &Mesh<D>,
        points: &[Point<D>],
        h: f64,
        order: usize,
        weight: Weight,
    ) -> Result<Self> {
        self.volume_sfem = Some(Arc::new(VolumeSfem::new(
            mesh, &self, points, h, order, weight,
        )?));
        Ok(self)
    }

    /// The defect of the mixed Stokes condition (4.25) of the cell gradient `kind`,
    /// `max_{j,a} |Σ_c A_{c,j} − Σ_{F∈∂M} Γ(F) φ_j(x_F)|_a`, relative to `max_{j,a} Σ_c |A_{c,j}|_a`:
    /// round-off for Gauss-MLS on any mesh, `O((s/h)²)` in the cell size `s` for one-point FMLS,
    /// and `O(1)` for one-point DMLS on irregular clouds.
    ///
    /// # Errors
    /// As [`MeshSampling::cell_gradient`].
    pub fn mixed_stokes_defect(&self, kind: CellGradientKind) -> Result<f64> {
        let (mut defect, mut scale) = (0.0f64, 0.0f64);
        for (a, component) in self.cell_gradient(kind)?.iter().enumerate() {
            let cells = component.transpose_mul_vec(&vec![1.0; self.n_cells()]);
            let along: Vec<f64> = self.boundary_faces.iter().map(|f| f.vector_area[a]).collect();
            let faces = self.boundary_values.transpose_mul_vec(&along);
            let mut absolute = vec![0.0; self.n_nodes()];
            for c in 0..component.n_rows() {
                let (columns, values) = component.row(c);
                for (&j, v) in columns.iter().zip(values) {
                    absolute[j as usize] += v.abs();
                }
            }
            defect = cells
                .iter()
                .zip(&faces)
                .map(|(c, f)| (c - f).abs())
                .fold(defect, f64::max);
            scale = absolute.into_iter().fold(scale, f64::max);
        }
        Ok(defect / scale)
    }

    /// An upper bound on the rank of every Nitsche bilinear form built on this sampling with
    /// cell gradient `kind`, the stabilisation (4.15) left out: the number of sampled quantities
    /// through which the unknowns enter. Gauss-MLS (and the nodal SFEM operators built on it)
    /// sees `φ_j` at every face centroid and `∇φ_j` on curved faces, `n_faces + D n_curved`;
    /// a one-point gradient sees `∇φ_j` or `ψ_j` at the cell centroids and `φ_j` on the boundary
    /// faces, `D n_cells + n_boundary_faces`. Fewer than the nodes makes the unstabilised system
    /// singular.
    pub fn rank_bound(&self, kind: CellGradientKind) -> usize {
        match kind {
            CellGradientKind::GaussMls => self.n_faces + D * self.n_curved_faces,
            CellGradientKind::OnePointFmls | CellGradientKind::OnePointDmls => {
                D * self.n_cells() + self.boundary_faces.len()
            }
        }
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.cell_values.n_cols()
    }

    /// Number of integration cells.
    pub fn n_cells(&self) -> usize {
        self.cell_volumes.len()
    }

    /// The SFEM volumes (2.77): `V_i = Σ_c V(c) φ_i(x_c)`.
    pub fn volumes(&self) -> Vec<f64> {
        self.cell_values.transpose_mul_vec(&self.cell_volumes)
    }

    /// The cell gradient `A_{c,j}` of `kind`, one matrix per component (borrowed for Gauss MLS).
    ///
    /// # Errors
    /// [`Error::Unsupported`] for a one-point kind if the sampling skipped the derivatives at
    /// the centroids ([`CentroidDerivatives::Skipped`]).
    pub fn cell_gradient(&self, kind: CellGradientKind) -> Result<Cow<'_, [CsrMatrix; D]>> {
        let one_point = match kind {
            CellGradientKind::GaussMls => return Ok(Cow::Borrowed(&*self.gauss_gradient)),
            CellGradientKind::OnePointFmls => &self.cell_gradients,
            CellGradientKind::OnePointDmls => &self.cell_diffuse_gradients,
        };
        let gradient = one_point.as_ref().ok_or_else(|| {
            Error::Unsupported(format!(
                "the {kind:?} cell gradient needs the shape-function derivatives at the cell \
                 centroids: this sampling skipped them (build it with \
                 CentroidDerivatives::Sampled, as the setup of a one-point formulation does)"
            ))
        })?;
        Ok(Cow::Owned(std::array::from_fn(|a| {
            gradient[a].scale_rows(&self.cell_volumes)
        })))
    }

    /// The nodal SFEM gradient (2.80–2.81), one matrix per component:
    /// `A_ij = Σ_c φ_i(x_c) A^{Gauss}_{c,j}`.
    pub fn nodal_gradient_components(&self) -> [CsrMatrix; D] {
        let ones = vec![1.0; self.n_cells()];
        std::array::from_fn(|a| {
            CsrMatrix::weighted_gram(&self.cell_values, &ones, &self.gauss_gradient[a])
        })
    }

    /// The nodal SFEM gradient (2.80–2.81) as its two factors, `A_a = Φ_Cᵀ A^{Gauss}_a`
    /// ([`NodalGradient::Factored`]): what the EFG form needs to evaluate nodal gradients,
    /// without forming the product (it has the two-hop pattern of a stiffness matrix, and
    /// forming it was half the 2-D EFG assembly time). The factors are the sampling's own
    /// (shared, not copied: the copies were 0.7 kB a node of the 2-D peer problem).
    pub fn nodal_gradient(&self) -> NodalGradient<D> {
        NodalGradient::Factored {
            cell_values: Arc::clone(&self.cell_values),
            cell_gradient: Arc::clone(&self.gauss_gradient),
        }
    }

    /// The symmetric boundary operator (2.79) restricted to the boundary faces with
    /// `keep[F]` (all faces if `None`), one matrix per component:
    /// `Γ_ij = Σ_F Γ(F) φ_i(x_F) φ_j(x_F)`.
    ///
    /// # Panics
    /// If `keep` does not have one entry per boundary face.
    #[track_caller]
    pub fn boundary_components(&self, keep: Option<&[bool]>) -> [CsrMatrix; D] {
        if let Some(keep) = keep {
            assert_eq!(
                keep.len(),
                self.boundary_faces.len(),
                "one flag per boundary face"
            );
        }
        std::array::from_fn(|a| {
            let w: Vec<f64> = self
                .boundary_faces
                .iter()
                .enumerate()
                .map(|(k, f)| {
                    if keep.is_none_or(|m| m[k]) {
                        f.vector_area[a]
                    } else {
                        0.0
                    }
                })
                .collect();
            CsrMatrix::weighted_gram(&self.boundary_values, &w, &self.boundary_values)
        })
    }

    /// The classical mesh-integrated SFEM triple `(V, A, Γ)` (Def. 2.27).
    pub fn operators(&self) -> Operators<D> {
        Operators::new(
            self.volumes(),
            vector_operator(&self.nodal_gradient_components()),
            vector_operator(&self.boundary_components(None)),
        )
    }
}

/// A nodal gradient `V_i ∇_i u = Σ_j A_ij u_j`, one operator per component `a`: stored, or as
/// the product `A_a = Pᵀ G_a` of a cell gradient `G_a` (rows the cells) and the transposed
/// sampled shape functions `Pᵀ` (`P_cj = φ_j(x_c)`), applied in two products.
#[derive(Debug, Clone)]
pub enum NodalGradient<const D: usize> {
    /// The matrices `A_a`.
    Assembled([CsrMatrix; D]),
    /// `A_a = cell_valuesᵀ · cell_gradient[a]`.
    Factored {
        /// `Φ_C`, one row per cell.
        cell_values: Arc<CsrMatrix>,
        /// `G_a`, one row per cell.
        cell_gradient: Arc<[CsrMatrix; D]>,
    },
}

impl<const D: usize> NodalGradient<D> {
    /// `A_a u`.
    ///
    /// # Panics
    /// If `a ≥ D` or `u` does not have one value per column.
    #[track_caller]
    pub fn mul_vec(&self, a: usize, u: &[f64]) -> Vec<f64> {
        match self {
            NodalGradient::Assembled(matrices) => matrices[a].mul_vec(u),
            NodalGradient::Factored {
                cell_values,
                cell_gradient,
            } => cell_values.transpose_mul_vec(&cell_gradient[a].mul_vec(u)),
        }
    }

    /// The matrices `A_a` (formed if factored).
    pub fn assembled(&self) -> [CsrMatrix; D] {
        match self {
            NodalGradient::Assembled(matrices) => matrices.clone(),
            NodalGradient::Factored {
                cell_values,
                cell_gradient,
            } => {
                let cell_values_t = cell_values.transpose();
                std::array::from_fn(|a| {
                    GramSum::new()
                        .product(cell_values_t.clone(), &cell_gradient[a])
                        .assemble()
                })
            }
        }
    }
}

impl<const D: usize> From<[CsrMatrix; D]> for NodalGradient<D> {
    fn from(matrices: [CsrMatrix; D]) -> Self {
        NodalGradient::Assembled(matrices)
    }
}

/// The CSR offsets of rows of the given lengths.
fn offsets(lengths: impl Iterator<Item = usize>) -> Vec<usize> {
    std::iter::once(0)
        .chain(lengths.scan(0, |end, length| {
            *end += length;
            Some(*end)
        }))
        .collect()
}

/// One row per sample, `value(s, k)` at the `k`-th node of sample `s` (the nodes of a sample
/// are sorted and distinct, so the arrays are the CSR arrays as they stand).
fn sampled_matrix<const D: usize>(
    n: usize,
    shapes: &[ShapeFunctions<D>],
    value: impl Fn(&ShapeFunctions<D>, usize) -> f64,
) -> CsrMatrix {
    CsrMatrix::from_parts(
        n,
        offsets(shapes.iter().map(|s| s.nodes.len())),
        shapes
            .iter()
            .flat_map(|s| s.nodes.iter().map(|&j| j as u32))
            .collect(),
        shapes
            .iter()
            .flat_map(|s| (0..s.nodes.len()).map(|k| value(s, k)))
            .collect(),
    )
}

/// Sorts a row by column and sums repeated columns, in input order (a stable sort), so the
/// sums do not depend on the thread count.
fn merge_row<const D: usize>(row: &mut Vec<(u32, Point<D>)>) {
    row.sort_by_key(|e| e.0);
    row.dedup_by(|later, kept| {
        let repeated = later.0 == kept.0;
        if repeated {
            kept.1 += later.1;
        }
        repeated
    });
}

/// The `D` component matrices of merged vector-valued rows (one shared pattern).
fn components_matrix<const D: usize>(n: usize, rows: &[Vec<(u32, Point<D>)>]) -> [CsrMatrix; D] {
    let offsets = offsets(rows.iter().map(Vec::len));
    let indices: Vec<u32> = rows.iter().flatten().map(|e| e.0).collect();
    std::array::from_fn(|a| {
        let values = rows.iter().flatten().map(|e| e.1[a]).collect();
        CsrMatrix::from_parts(n, offsets.clone(), indices.clone(), values)
    })
}

/// Joins `D` square component matrices into one [`VecCsr`] on the union of their patterns.
///
/// # Panics
/// If the components are not square of one size.
#[track_caller]
pub fn vector_operator<const D: usize>(components: &[CsrMatrix; D]) -> VecCsr<D> {
    let n = components[0].n_rows();
    for m in components {
        assert!(
            m.n_rows() == n && m.n_cols() == n,
            "square components of one size"
        );
    }
    let rows: Vec<Vec<u32>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut row: Vec<u32> =
                components.iter().flat_map(|m| m.row(i).0.iter().copied()).collect();
            row.sort_unstable();
            row.dedup();
            row
        })
        .collect();
    let graph = Arc::new(Graph::from_rows(rows));
    VecCsr::try_from_rows(graph, |i, columns, out| {
        for (a, m) in components.iter().enumerate() {
            let (c, v) = m.row(i);
            for (&j, &value) in c.iter().zip(v) {
                let k = columns.binary_search(&j).expect("column in the union");
                out[k][a] = value;
            }
        }
        Ok::<(), std::convert::Infallible>(())
    })
    .unwrap_or_else(|never| match never {})
}

/// The components `(M_ij)_a` of a vector operator as `D` scalar matrices.
pub fn components<const D: usize>(m: &VecCsr<D>) -> [CsrMatrix; D] {
    let n = m.n_rows();
    std::array::from_fn(|a| {
        CsrMatrix::from_rows(
            n,
            (0..n)
                .map(|i| {
                    let (c, v) = m.row(i);
                    c.iter().zip(v).map(|(&j, g)| (j, g[a])).collect()
                })
                .collect(),
        )
    })
}
