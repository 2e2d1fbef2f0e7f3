//! The Nitsche system of `efg-gauss` (EFG with the Gauss-MLS cell gradient (4.20) and the
//! owner-cell flux, [`super::nitsche`]) sampled and assembled on a *piece*: a subset of the
//! integration cells and of the nodes. The terms of `K` and `b` are sums over cells (bulk,
//! source), boundary faces (Nitsche terms, boundary data) and nodes (the stabilisation rows
//! (4.15)); a piece holds
//! - its cells' bulk and source;
//! - the boundary faces of the whole mesh whose owning cell (`BoundaryFace::cell`, the cell
//!   whose gradient the owner-cell flux uses) is one of its cells — never the artificial
//!   faces between pieces;
//! - its nodes' stabilisation rows `δ ω_i/h² (e_i − φ(x_i))ᵀ(e_i − φ(x_i))`.
//!
//! Over any partition of the cells and of the nodes, the pieces' matrices and right-hand sides
//! sum to [`super::assemble`]'s to round-off (the tests). This is what a distributed run needs
//! (`meshless-petsc`): each rank samples the MLS shape functions only at its own cells'
//! centroids and faces and at its own nodes, so the sampling and the matrix are divided among
//! the ranks while the cloud and the mesh stay whole.
//!
//! The nodal weights `ω_i` of the stabilisation are sums over *all* cells
//! ([`super::nitsche::nodal_weights`]): a piece gives its two partial sums
//! ([`PieceSampling::cell_sums`]), the caller adds them over the pieces and turns them into
//! weights with [`weights_from_sums`]. The error norms are likewise partial sums
//! ([`PieceSampling::error_sums`]) once the nodal gradient `A u`, a sum over cells
//! ([`PieceSampling::nodal_gradient_part`]), has been added over the pieces.
//!
//! Indices are global throughout: the matrices have `n` columns (and `K`'s piece `n` rows, most
//! of them empty), a piece's rows may belong to nodes of other pieces.

use super::exact::ExactSolution;
use super::nitsche::{boundary_terms, check_values, finite, nitsche_terms, NitscheParams};
use super::norms::SquaredSums;
use super::{Formulation, GalerkinFlux, PdeError, PdeResult, PoissonProblem};
use crate::kernel::Weight;
use crate::mesh::Mesh;
use crate::ops::sfem::{BoundaryFace, CellGradientKind, CentroidDerivatives, MeshSampling};
use crate::sparse::{CsrMatrix, GramSum};
use crate::{Point, Result};
use std::sync::Arc;

pub use super::nitsche::weights_from_sums;

/// A subset of the integration cells and of the nodes (module doc).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Piece {
    /// The cells (mesh indices, sorted, distinct).
    pub cells: Vec<usize>,
    /// The nodes whose stabilisation rows the piece holds (sorted, distinct).
    pub nodes: Vec<usize>,
}

impl Piece {
    /// The piece of the cells and nodes whose `owner` is `piece` (one owner per cell and per
    /// node).
    pub fn owned_by(cell_owner: &[usize], node_owner: &[usize], piece: usize) -> Self {
        let of = |owner: &[usize]| (0..owner.len()).filter(|&i| owner[i] == piece).collect();
        Piece {
            cells: of(cell_owner),
            nodes: of(node_owner),
        }
    }
}

/// The MLS shape functions sampled where a [`Piece`] needs them: at its cells' centroids and
/// faces, at its boundary faces and at its nodes. Rows are the piece's cells, boundary faces
/// and nodes in order; columns are the `n` nodes of the cloud.
#[derive(Debug, Clone)]
pub struct PieceSampling<const D: usize> {
    /// The piece.
    pub piece: Piece,
    /// `V(c)` of the piece's cells.
    pub cell_volumes: Vec<f64>,
    /// `x_c` of the piece's cells.
    pub cell_centroids: Vec<Point<D>>,
    /// `φ_j(x_c)`, one row per piece cell.
    pub cell_values: CsrMatrix,
    /// The Gauss-MLS cell gradient (4.20) of the piece's cells, one matrix per component
    /// (as [`crate::ops::sfem::MeshSampling::gauss_gradient`], with the first-moment term on
    /// non-planar interior faces).
    pub gauss_gradient: [CsrMatrix; D],
    /// The piece's boundary faces (the whole mesh's, in its order, filtered by owning cell);
    /// `cell` is the owning cell's position in `piece.cells`.
    pub boundary_faces: Vec<BoundaryFace<D>>,
    /// `φ_j(x_F)`, one row per piece boundary face.
    pub boundary_values: CsrMatrix,
    /// `φ_j(x_i)`, one row per piece node.
    pub node_values: CsrMatrix,
}

/// A piece's terms of `K u = b` (global indices, module doc).
#[derive(Debug, Clone)]
pub struct PieceSystem {
    /// The piece's part of `K` (`n × n`; only the rows its terms reach are non-empty).
    pub matrix: CsrMatrix,
    /// The piece's part of `b` (`n` values).
    pub rhs: Vec<f64>,
}

/// The partial error sums of a piece: `l2_cloud` and `h1_cloud` over its nodes, `l2_mesh`
/// over its cells (the sums of [`super::ErrorNorms`]); added over the pieces they give the
/// sums of [`super::error_norms`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PieceErrorSums {
    pub l2_cloud: SquaredSums,
    pub l2_mesh: SquaredSums,
    pub h1_cloud: SquaredSums,
}

impl<const D: usize> PieceSampling<D> {
    /// Samples the MLS shape functions of order `order` (support radius `h`, `weight`) where
    /// `piece` needs them (see [`PieceSampling`]), as [`crate::ops::sfem::MeshSampling::new`]
    /// does for the whole mesh.
    ///
    /// # Errors
    /// [`Error::UnsupportedSample`] naming the (global) cell, face or node whose centroid sees
    /// too few nodes; [`Error::Unsupported`] for an order above 2.
    ///
    /// # Panics
    /// If the mesh is not full-dimensional, `points` is empty, or the piece names a cell or
    /// node that does not exist or is not sorted and distinct.
    pub fn new(
        mesh: &Mesh<D>,
        points: &[Point<D>],
        h: f64,
        order: usize,
        weight: Weight,
        piece: Piece,
    ) -> Result<Self> {
        let sampling = MeshSampling::build_part(
            mesh,
            points,
            (h, order, weight),
            CentroidDerivatives::Skipped,
            &piece.cells,
            &piece.nodes,
        )?;
        Ok(PieceSampling {
            piece,
            cell_volumes: sampling.cell_volumes,
            cell_centroids: sampling.cell_centroids,
            cell_values: Arc::unwrap_or_clone(sampling.cell_values),
            gauss_gradient: Arc::unwrap_or_clone(sampling.gauss_gradient),
            boundary_faces: sampling.boundary_faces,
            boundary_values: sampling.boundary_values,
            node_values: sampling.node_values,
        })
    }

    /// The number of nodes of the cloud.
    pub fn n_nodes(&self) -> usize {
        self.cell_values.n_cols()
    }

    /// The piece's parts of the two cell sums behind the nodal weights,
    /// `(Σ_c φ_i(x_c) V(c), Σ_c |φ_i(x_c)| V(c))` over its cells ([`weights_from_sums`]).
    pub fn cell_sums(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.n_nodes();
        let (mut volumes, mut masses) = (vec![0.0; n], vec![0.0; n]);
        for (c, volume) in self.cell_volumes.iter().enumerate() {
            let (nodes, values) = self.cell_values.row(c);
            for (&j, phi) in nodes.iter().zip(values) {
                volumes[j as usize] += phi * volume;
                masses[j as usize] += phi.abs() * volume;
            }
        }
        (volumes, masses)
    }

    /// The piece's terms of the `efg-gauss` system of `problem` ([`super::assemble`] with
    /// `Formulation::Galerkin(GaussMls)` and the owner-cell flux), with the nodal weights
    /// `weights` of the whole cloud.
    ///
    /// # Errors
    /// [`PdeError::InvalidParameter`] for another formulation or flux, a non-positive `h`,
    /// penalty or diffusivity, or `δ < 0`; [`PdeError::NonFiniteDatum`] where the source or a
    /// boundary datum is not finite.
    ///
    /// # Panics
    /// If `weights` does not have one value per node.
    pub fn assemble(
        &self,
        h: f64,
        problem: &PoissonProblem<'_, D>,
        params: &NitscheParams,
        weights: &[f64],
    ) -> PdeResult<PieceSystem> {
        assert_eq!(weights.len(), self.n_nodes(), "one weight per node");
        check_parameters(h, problem.diffusivity, params)?;
        let n = self.n_nodes();
        let kappa = problem.diffusivity;
        let gamma = params.penalty / h;
        let bulk_weights: Vec<f64> = self.cell_volumes.iter().map(|v| kappa / v).collect();
        // The owner-cell flux F = κ Γ(F) · A_{c(F)} / V(c(F)).
        let restriction = CsrMatrix::from_rows(
            self.cell_volumes.len(),
            self.boundary_faces
                .iter()
                .map(|f| vec![(f.cell as u32, 1.0 / self.cell_volumes[f.cell])])
                .collect(),
        );
        let flux = self
            .gauss_gradient
            .iter()
            .enumerate()
            .fold(GramSum::new(), |sum, (a, grad)| {
                let along: Vec<f64> =
                    self.boundary_faces.iter().map(|f| kappa * f.vector_area[a]).collect();
                sum.product(restriction.scale_rows(&along), grad)
            })
            .assemble();
        let neumann: Vec<bool> = self
            .boundary_faces
            .iter()
            .map(|f| (problem.is_neumann)(&f.centroid))
            .collect();
        let areas: Vec<f64> = self.boundary_faces.iter().map(|f| f.vector_area.norm()).collect();
        let dirichlet: Vec<f64> = neumann.iter().map(|&m| if m { 0.0 } else { 1.0 }).collect();
        // The stabilisation rows of the piece's nodes: (e_i − φ(x_i)) with δ ω_i / h².
        let defect = CsrMatrix::from_rows(
            n,
            self.piece
                .nodes
                .iter()
                .enumerate()
                .map(|(r, &i)| {
                    let (cols, vals) = self.node_values.row(r);
                    let mut row = vec![(i as u32, 1.0)];
                    row.extend(cols.iter().zip(vals).map(|(&j, &v)| (j, -v)));
                    row
                })
                .collect(),
        );
        let stabilisation: Vec<f64> = self
            .piece
            .nodes
            .iter()
            .map(|&i| params.stabilisation * weights[i] / (h * h))
            .collect();
        let bulk = self
            .gauss_gradient
            .iter()
            .fold(GramSum::new(), |sum, g| sum.gram(g, &bulk_weights, g));
        let mut sum = nitsche_terms(
            bulk,
            &self.boundary_values,
            &dirichlet,
            &areas,
            &flux,
            gamma,
        );
        if params.stabilisation > 0.0 {
            sum = sum.gram(&defect, &stabilisation, &defect);
        }
        let matrix = sum.assemble();
        // b: the one-point source of the cells, then the boundary data of the faces.
        let source: Vec<f64> = self
            .cell_centroids
            .iter()
            .zip(&self.cell_volumes)
            .map(|(x, v)| Ok(v * finite("source", x, (problem.source)(x))?))
            .collect::<PdeResult<_>>()?;
        let mut rhs = self.cell_values.transpose_mul_vec(&source);
        let (mut face_data, mut dirichlet_values) = (Vec::new(), Vec::new());
        for (k, f) in self.boundary_faces.iter().enumerate() {
            let area = areas[k];
            if neumann[k] {
                let normal = f.vector_area / area;
                let g = (problem.neumann)(&f.centroid, &normal);
                face_data.push(area * finite("Neumann datum", &f.centroid, g)?);
                dirichlet_values.push(0.0);
            } else {
                let u_d = finite(
                    "Dirichlet datum",
                    &f.centroid,
                    (problem.dirichlet)(&f.centroid),
                )?;
                face_data.push(gamma * area * u_d);
                dirichlet_values.push(u_d);
            }
        }
        let boundary = boundary_terms(&self.boundary_values, &flux, &face_data, &dirichlet_values);
        for (b, g) in rhs.iter_mut().zip(&boundary) {
            *b += g;
        }
        Ok(PieceSystem { matrix, rhs })
    }

    /// The piece's part of the nodal SFEM gradient `A_a u = Σ_c φ_i(x_c) (A^{Gauss}_a u)_c`
    /// over its cells (what the H¹ error uses, [`crate::ops::sfem::NodalGradient`]), component
    /// by component: `D n` values, component `a` at `a n .. (a + 1) n`.
    ///
    /// # Panics
    /// If `u` does not have one value per node.
    pub fn nodal_gradient_part(&self, u: &[f64]) -> Vec<f64> {
        let n = self.n_nodes();
        assert_eq!(u.len(), n, "one value per node");
        let mut out = vec![0.0; D * n];
        for (a, g) in self.gauss_gradient.iter().enumerate() {
            let at_cells = g.mul_vec(u);
            let part = self.cell_values.transpose_mul_vec(&at_cells);
            out[a * n..(a + 1) * n].copy_from_slice(&part);
        }
        out
    }

    /// The piece's error sums against `exact` of the solution `u`, with the nodal weights
    /// `weights` and the whole nodal gradient `gradient` (the pieces'
    /// [`PieceSampling::nodal_gradient_part`] added up).
    ///
    /// # Panics
    /// If the lengths disagree with the number of nodes.
    pub fn error_sums(
        &self,
        points: &[Point<D>],
        weights: &[f64],
        gradient: &[f64],
        u: &[f64],
        exact: &dyn ExactSolution<D>,
    ) -> PieceErrorSums {
        let n = self.n_nodes();
        assert!(
            points.len() == n && weights.len() == n && u.len() == n && gradient.len() == D * n,
            "one point, weight and value and D gradient components per node"
        );
        let mut sums = PieceErrorSums::default();
        for &i in &self.piece.nodes {
            let (v, e) = (weights[i], exact.value(&points[i]));
            sums.l2_cloud =
                sums.l2_cloud + SquaredSums::from((v * (e - u[i]).powi(2), v * e * e, v));
            let g = exact.gradient(&points[i]);
            let discrete = Point::<D>::from_fn(|a, _| gradient[a * n + i] / v);
            sums.h1_cloud = sums.h1_cloud
                + SquaredSums::from((v * (g - discrete).norm_squared(), v * g.norm_squared(), v));
        }
        let reconstruction = self.cell_values.mul_vec(u);
        for (c, x) in self.cell_centroids.iter().enumerate() {
            let (v, e) = (self.cell_volumes[c], exact.value(x));
            sums.l2_mesh = sums.l2_mesh
                + SquaredSums::from((v * (e - reconstruction[c]).powi(2), v * e * e, v));
        }
        sums
    }
}

impl std::ops::Add for PieceErrorSums {
    type Output = PieceErrorSums;
    fn add(self, other: Self) -> Self {
        PieceErrorSums {
            l2_cloud: self.l2_cloud + other.l2_cloud,
            l2_mesh: self.l2_mesh + other.l2_mesh,
            h1_cloud: self.h1_cloud + other.h1_cloud,
        }
    }
}

/// Whether `params` name the formulation a piece assembles: `efg-gauss` with the owner-cell
/// flux.
pub fn assembles_by_piece(params: &NitscheParams) -> bool {
    params.formulation == Formulation::Galerkin(CellGradientKind::GaussMls)
        && params.galerkin_flux == GalerkinFlux::OwnerCell
}

fn check_parameters(h: f64, diffusivity: f64, params: &NitscheParams) -> PdeResult<()> {
    if !assembles_by_piece(params) {
        return Err(PdeError::InvalidParameter {
            name: "the formulation of a piece (efg-gauss with the owner-cell flux only)",
            range: "efg-gauss",
            value: f64::NAN,
        });
    }
    check_values(h, ("the diffusivity", diffusivity), params)
}
