//! The nodal operator triple `(∫_C, ∮_∂C, ∇)` of a point cloud and its constructions.
//!
//! Convention: `V_i ∇_i f = Σ_j A_ij f_j` (thesis Def. 2.9), so the gradient stores
//! `A_ij ∈ R^D`, `[A_ij] = L^{D−1}`; the gradient of a vector field has entries
//! `(∇u)_{αβ} = ∂_α u_β`. Boundary integration is bilinear, `∮ f u = Σ_ij f_i Γ_ij · u_j`,
//! with the flux/test side in the left slot. The dual gradient is `A*_ij = −A_ji + Γ_ji`
//! (eq. 2.30) and compatibility is `Σ_i A_ij = Σ_i Γ_ij` (Def. 2.18).

pub mod basis;
pub mod boundary;
pub mod chiu;
pub mod consistent;
pub mod construction;
pub mod correction;
pub mod diagnostics;
pub mod mls;
pub mod mls_position;
pub mod pipeline;
pub mod sfem;
pub mod sph;
pub mod volume_sfem;
pub mod volumes;

use crate::sparse::VecCsr;
use crate::Point;

/// Volumes, gradient and boundary operator of one cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Operators<const D: usize> {
    /// Nodal volumes `V_i`.
    pub volumes: Vec<f64>,
    /// Gradient coefficients `A_ij`.
    pub gradient: VecCsr<D>,
    /// Boundary coefficients `Γ_ij`.
    pub boundary: VecCsr<D>,
}

impl<const D: usize> Operators<D> {
    /// Bundles a triple.
    ///
    /// # Panics
    /// If the node counts of the three parts differ.
    #[track_caller]
    pub fn new(volumes: Vec<f64>, gradient: VecCsr<D>, boundary: VecCsr<D>) -> Self {
        assert_eq!(
            volumes.len(),
            gradient.n_rows(),
            "one volume per gradient row"
        );
        assert_eq!(
            volumes.len(),
            boundary.n_rows(),
            "one volume per boundary row"
        );
        Operators {
            volumes,
            gradient,
            boundary,
        }
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.volumes.len()
    }

    /// `∇_i f = V_i⁻¹ Σ_j A_ij f_j`.
    pub fn gradient_of(&self, f: &[f64]) -> Vec<Point<D>> {
        divide(self.gradient.apply_scalar(f), &self.volumes)
    }

    /// `∇_i · u = V_i⁻¹ Σ_j A_ij · u_j` (eq. 2.13).
    pub fn divergence_of(&self, u: &[Point<D>]) -> Vec<f64> {
        self.gradient
            .apply_vector(u)
            .iter()
            .zip(&self.volumes)
            .map(|(d, v)| d / v)
            .collect()
    }

    /// The dual gradient coefficients `A*_ij = Γ_ji − A_ji`, i.e. `A* = (Γ − A)ᵀ` (eq. 2.30).
    pub fn dual_gradient(&self) -> VecCsr<D> {
        self.boundary
            .linear_combination(1.0, &self.gradient, -1.0)
            .transpose()
    }

    /// `∇*_i f = V_i⁻¹ Σ_j A*_ij f_j`.
    pub fn dual_gradient_of(&self, f: &[f64]) -> Vec<Point<D>> {
        divide(self.dual_gradient().apply_scalar(f), &self.volumes)
    }

    /// `∫_C f = Σ_i V_i f_i`.
    pub fn integrate(&self, f: &[f64]) -> f64 {
        self.volumes.iter().zip(f).map(|(v, x)| v * x).sum()
    }

    /// `∮ f u = Σ_ij f_i Γ_ij · u_j`.
    pub fn boundary_integral(&self, f: &[f64], u: &[Point<D>]) -> f64 {
        self.boundary.apply_vector(u).iter().zip(f).map(|(g, x)| g * x).sum()
    }
}

fn divide<const D: usize>(values: Vec<Point<D>>, volumes: &[f64]) -> Vec<Point<D>> {
    values.into_iter().zip(volumes).map(|(g, v)| g / *v).collect()
}
