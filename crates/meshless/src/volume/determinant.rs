//! Determinant volumes on a frozen weighted graph (thesis App. D.4): the non-local volume
//! function whose primal gradient is linearly consistent, the counterpart of Prop. 3.9.
//!
//! - D.14 (centred basis): `V_i = det(M_i)^{1/2}`, `M_i = Σ_j w_ij (x_j − x_i)(x_j − x_i)ᵀ`,
//!   `∂V_i/∂x_j = V_i w_ij M_i⁻¹ (x_j − x_i)` (`j ≠ i`);
//! - D.15 (affine basis): `V_i = det(N_i)^{1/2}`, `N_i = Σ_j w_ij y_j y_jᵀ`, `y_j = (x_j, 1)`,
//!   `∂V_i/∂x_j = V_i w_ij [N_i⁻¹ y_j]_{1..D}` (`j ≠ i`).
//!
//! Both satisfy `V_i(BX + a) = |det B| V_i(X)`, so `Σ_j A_ij = 0` and `Σ_j A_ij ⊗ x_j = V_i I`
//! exactly; the node's own derivative is therefore `−Σ_{j≠i} ∂V_i/∂x_j`. D.15 is evaluated
//! through the Schur complement of the constant block (see `moment_row`): assembling `N_i`
//! directly mixes entries of size 1 and `h²`, and the finite-difference check lost two digits
//! to it. Neither volume depends on `Ω`: `Γ = 0`.

use super::{VolumeFunction, VolumeSensitivities};
use crate::kernel::Kernel;
use crate::neighbors::{neighbor_graph, NeighborSearch};
use crate::sparse::{Graph, VecCsr};
use crate::{Error, Point, Result};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::sync::Arc;

/// Which moment matrix the determinant is taken of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DeterminantBasis {
    /// `M_i = Σ_j w_ij (x_j − x_i)(x_j − x_i)ᵀ` (eq. D.14).
    #[default]
    Centred,
    /// `N_i = Σ_j w_ij (x_j, 1)(x_j, 1)ᵀ` (eq. D.15).
    Affine,
}

/// Determinant volumes on a frozen graph with frozen weights `w_ij`, one per edge.
#[derive(Debug, Clone, PartialEq)]
pub struct DeterminantVolumes {
    graph: Arc<Graph>,
    weights: Vec<f64>,
    basis: DeterminantBasis,
}

impl DeterminantVolumes {
    /// Volumes on `graph` with one weight per edge, in CSR order.
    ///
    /// # Panics
    /// If `weights.len() != graph.nnz()` or a row does not contain its own node.
    #[track_caller]
    pub fn new(graph: Arc<Graph>, weights: Vec<f64>, basis: DeterminantBasis) -> Self {
        assert_eq!(weights.len(), graph.nnz(), "one weight per edge");
        assert!(
            (0..graph.n_rows()).all(|i| graph.position(i, i).is_some()),
            "every graph row must contain its own node"
        );
        DeterminantVolumes {
            graph,
            weights,
            basis,
        }
    }

    /// Freezes the neighbour graph of radius `h` of the reference configuration `points` with
    /// the weights `w_ij = W(‖x_j − x_i‖/h)` (unnormalised kernel profile).
    ///
    /// # Errors
    /// As [`neighbor_graph`].
    pub fn from_kernel<const D: usize>(
        points: &[Point<D>],
        h: f64,
        kernel: Kernel,
        basis: DeterminantBasis,
    ) -> Result<Self> {
        let graph = Arc::new(neighbor_graph(points, h, NeighborSearch::CellList)?);
        let weights = (0..points.len())
            .flat_map(|i| {
                graph
                    .row(i)
                    .iter()
                    .map(move |&j| kernel.profile((points[j as usize] - points[i]).norm() / h))
            })
            .collect();
        Ok(DeterminantVolumes::new(graph, weights, basis))
    }

    /// The frozen graph.
    pub fn graph(&self) -> &Arc<Graph> {
        &self.graph
    }

    fn row_weights(&self, i: usize) -> &[f64] {
        let offsets = self.graph.offsets();
        &self.weights[offsets[i]..offsets[i + 1]]
    }

    fn singular(&self, node: usize, basis_size: usize) -> Error {
        Error::SingularMomentMatrix {
            node,
            neighbours: self.graph.row(node).len(),
            basis_size,
        }
    }

    /// `(V_i, G_i⁻¹, c_i)`: `G_i = Σ_j w_ij (x_j − c_i)(x_j − c_i)ᵀ` about `c_i = x_i` (D.14) or
    /// about the weighted centroid `c_i = Σ_j w_ij x_j / S_i`, `S_i = Σ_j w_ij` (D.15, by the
    /// Schur complement `det N_i = S_i det G_i` and `[N_i⁻¹ y_j]_{1..D} = G_i⁻¹ (x_j − c_i)`).
    /// Both forms keep `G_i` at the scale `h²`, so its Cholesky factor `L` is well conditioned;
    /// `det(G_i)^{1/2} = Π_a L_aa`.
    fn moment_row<const D: usize>(
        &self,
        points: &[Point<D>],
        i: usize,
    ) -> Result<(f64, DMatrix<f64>, Point<D>)> {
        let row = self.graph.row(i).iter().zip(self.row_weights(i));
        let (centre, scale) = match self.basis {
            DeterminantBasis::Centred => (points[i], 1.0),
            DeterminantBasis::Affine => {
                let total: f64 = self.row_weights(i).iter().sum();
                let shift: Point<D> =
                    row.clone().map(|(&j, w)| (points[j as usize] - points[i]) * *w).sum();
                (points[i] + shift / total, total.sqrt())
            }
        };
        let mut g = DMatrix::<f64>::zeros(D, D);
        for (&j, w) in row {
            let d = DVector::from_fn(D, |a, _| points[j as usize][a] - centre[a]);
            g += &d * d.transpose() * *w;
        }
        let size = match self.basis {
            DeterminantBasis::Centred => D,
            DeterminantBasis::Affine => D + 1,
        };
        let cholesky = g.cholesky().ok_or_else(|| self.singular(i, size))?;
        let volume = scale * cholesky.l_dirty().diagonal().product();
        Ok((volume, cholesky.inverse(), centre))
    }

    #[track_caller]
    fn check_len<const D: usize>(&self, points: &[Point<D>]) {
        assert_eq!(points.len(), self.graph.n_rows(), "one graph row per node");
    }
}

impl<const D: usize> VolumeFunction<D> for DeterminantVolumes {
    /// # Errors
    /// [`Error::SingularMomentMatrix`] for a node whose moment matrix is not positive definite.
    ///
    /// # Panics
    /// If `points` does not have one node per graph row.
    fn volumes(&self, points: &[Point<D>]) -> Result<Vec<f64>> {
        self.check_len(points);
        // Collected before the first error is kept, so the error names the lowest failing node.
        let rows: Vec<Result<f64>> = (0..points.len())
            .into_par_iter()
            .map(|i| self.moment_row(points, i).map(|r| r.0))
            .collect();
        rows.into_iter().collect()
    }

    /// # Errors
    /// As [`VolumeFunction::volumes`].
    ///
    /// # Panics
    /// If `points` does not have one node per graph row.
    fn sensitivities(&self, points: &[Point<D>]) -> Result<VolumeSensitivities<D>> {
        let volumes = self.volumes(points)?;
        let node_derivatives = VecCsr::try_from_rows(self.graph.clone(), |i, columns, out| {
            let weights = self.row_weights(i);
            let (v, inverse, centre) = self.moment_row(points, i)?;
            let mut diagonal = Point::<D>::zeros();
            let mut diagonal_slot = None;
            for (k, (&j, w)) in columns.iter().zip(weights).enumerate() {
                if j as usize == i {
                    diagonal_slot = Some(k);
                    continue;
                }
                let d = DVector::from_fn(D, |a, _| points[j as usize][a] - centre[a]);
                let z = &inverse * d;
                out[k] = Point::from_fn(|a, _| z[a] * v * w);
                diagonal -= out[k];
            }
            // Translation invariance: the node's own derivative balances its neighbours'.
            out[diagonal_slot.expect("rows contain their node (checked in new)")] = diagonal;
            Ok::<(), Error>(())
        })?;
        Ok(VolumeSensitivities {
            volumes,
            node_derivatives,
            boundary: VecCsr::zeros(points.len()),
        })
    }

    /// # Errors
    /// Always [`Error::Unsupported`]: the graph and weights are frozen, so a new node has none.
    fn volumes_with_node(&self, _points: &[Point<D>], _x: &Point<D>) -> Result<Vec<f64>> {
        Err(Error::Unsupported(
            "determinant volumes live on a frozen graph: inserting a node is not defined".into(),
        ))
    }
}
