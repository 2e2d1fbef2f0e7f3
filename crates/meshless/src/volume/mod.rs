//! The volume method (thesis Ch. 3): a rule for the nodal volumes `V_i(Ω, X)` generates every
//! other operator by differentiation.
//!
//! - primal gradient `A_ij = dV_i/dx_j`, the total derivative with `Ω` dragged by the nodes
//!   (Def. 3.4): `A_ij = ∂V_i/∂x_j|_Ω + Γ_ij`;
//! - boundary operator `Γ_ij = ∫_∂Ω φ_i Ψ_j n dS` with the boundary density `φ_i = ∂V_i/∂Ω`
//!   and the volume function's advection shape functions `Ψ_j` (Def. 3.6);
//! - dual gradient `A*_ij = −∂V_j/∂x_i|_Ω` (Def. 3.7), which is what
//!   [`Operators::dual_gradient`] returns for the triple built here, since `(Γ − A)ᵀ = −(∂V/∂X)ᵀ`;
//! - Sibson shape functions from inserting one node (Def. 3.8), [`sibson_shape_functions`].
//!
//! Compatibility is stationarity of the total volume: `V_j ∇*_j 1 = −∂V_tot/∂x_j|_Ω`
//! (Cor. 3.12), which [`placement`] drives to zero by moving the nodes.

pub mod ale;
pub mod construction;
pub mod determinant;
pub mod periodic_sph;
pub mod placement;
pub mod rkhs;
pub mod rkhs_domain;
pub mod sph;
pub mod voronoi;
pub mod wall_sph;

pub use construction::{build_volume_operators, VolumeKind, RKHS_MAX_NODES};
pub use determinant::{DeterminantBasis, DeterminantVolumes};
pub use periodic_sph::PeriodicSphVolumes;
pub use rkhs::{implicit_sph_sweep, RkhsVolumes};
pub use rkhs_domain::RkhsDomainVolumes;
pub use sph::SphVolumes;
pub use voronoi::{VoronoiCell, VoronoiVolumes};
pub use wall_sph::{WallBox, WallSphVolumes};

use crate::ops::Operators;
use crate::sparse::VecCsr;
use crate::{Error, Point, Result};

/// A volume function `(Ω, C, X) ↦ (V_i)` (thesis Def. 3.1) with its sensitivities.
///
/// The domain and every other parameter (kernel, masses, a frozen graph) belong to the
/// implementing value; the methods take the node positions.
pub trait VolumeFunction<const D: usize>: Sync {
    /// The volumes `V_i(X)`.
    ///
    /// # Errors
    /// Data-dependent failures of the construction (duplicate nodes, degenerate stencils).
    fn volumes(&self, points: &[Point<D>]) -> Result<Vec<f64>>;

    /// The volumes, their node derivatives `∂V_i/∂x_j` with `Ω` fixed, and the boundary
    /// operator `Γ_ij = ∫_∂Ω (∂V_i/∂Ω) Ψ_j n dS` (zero when `V` does not depend on `Ω`).
    ///
    /// # Errors
    /// As [`VolumeFunction::volumes`].
    fn sensitivities(&self, points: &[Point<D>]) -> Result<VolumeSensitivities<D>>;

    /// The `n + 1` volumes `V'` of the cloud with one node appended at `x` (thesis §3.4).
    ///
    /// # Errors
    /// As [`VolumeFunction::volumes`], or [`Error::Unsupported`] where inserting a node is not
    /// defined (a frozen graph).
    fn volumes_with_node(&self, points: &[Point<D>], x: &Point<D>) -> Result<Vec<f64>> {
        let mut extended = Vec::with_capacity(points.len() + 1);
        extended.extend_from_slice(points);
        extended.push(*x);
        self.volumes(&extended)
    }

    /// `Some` when these are equal-mass SPH volumes `V_i = 1/Σ_j W_h(x_j − x_i)` (the sum over
    /// the nearest periodic images in a box, or over free space): then `∂V_i/∂x_j` is the pair
    /// term `−V_i² ∇W_h(x_j − x_i)` and a caller may evaluate sums over `∂V/∂X` pair by pair on
    /// a neighbour list of its own (`crate::hydro` reuses one over several steps) instead of
    /// building [`VolumeFunction::sensitivities`]. `None` (the default) for any other volumes.
    fn sph_pairs(&self) -> Option<SphPairs<D>> {
        None
    }
}

/// The pair structure of equal-mass SPH volumes ([`VolumeFunction::sph_pairs`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphPairs<const D: usize> {
    /// The kernel profile.
    pub kernel: crate::kernel::Kernel,
    /// Its support radius.
    pub h: f64,
    /// The periodic box whose nearest images are summed, or `None` in free space.
    pub periodic_box: Option<crate::neighbors::PeriodicBox<D>>,
    /// The box of reflecting walls whose mirror ghosts are summed too, or `None`.
    pub walls: Option<wall_sph::WallBox<D>>,
}

/// Volumes and their first derivatives: everything the operators are made of.
#[derive(Debug, Clone, PartialEq)]
pub struct VolumeSensitivities<const D: usize> {
    /// `V_i`.
    pub volumes: Vec<f64>,
    /// `∂V_i/∂x_j` with `Ω` fixed, row `i`, column `j`.
    pub node_derivatives: VecCsr<D>,
    /// `Γ_ij = ∫_∂Ω φ_i Ψ_j n dS` (Def. 3.6).
    pub boundary: VecCsr<D>,
}

impl<const D: usize> VolumeSensitivities<D> {
    /// The triple of Defs. 3.4, 3.6, 3.7: `V`, `A = ∂V/∂X|_Ω + Γ`, `Γ`.
    pub fn into_operators(self) -> Operators<D> {
        let gradient = self.node_derivatives.linear_combination(1.0, &self.boundary, 1.0);
        Operators::new(self.volumes, gradient, self.boundary)
    }

    /// `∂V_tot/∂x_j|_Ω = Σ_i ∂V_i/∂x_j = −V_j ∇*_j 1` (Cor. 3.12), node by node.
    pub fn total_volume_gradient(&self) -> Vec<Point<D>> {
        self.node_derivatives.column_sums()
    }
}

/// The volume-based operators of `volume_function` on `points` (Defs. 3.4, 3.6, 3.7).
///
/// # Errors
/// As [`VolumeFunction::sensitivities`].
pub fn volume_operators<const D: usize>(
    volume_function: &impl VolumeFunction<D>,
    points: &[Point<D>],
) -> Result<Operators<D>> {
    Ok(volume_function.sensitivities(points)?.into_operators())
}

/// Generalised Sibson shape functions `φ^S_i(x) = (V_i − V'_i) / V'_{n+1}` (thesis Def. 3.8),
/// where `V'` are the volumes with a node inserted at `x`.
///
/// Their sum is `1 + (V_tot − V'_tot)/V'_{n+1}`: a partition of unity exactly when inserting a
/// node leaves the total volume unchanged (Voronoi volumes; not SPH volumes).
///
/// # Errors
/// As [`VolumeFunction::volumes_with_node`]; [`Error::Unsupported`] if the inserted node gets
/// no volume (`V'_{n+1} = 0`, for instance `x` outside a clipped domain).
pub fn sibson_shape_functions<const D: usize>(
    volume_function: &impl VolumeFunction<D>,
    points: &[Point<D>],
    x: &Point<D>,
) -> Result<Vec<f64>> {
    let volumes = volume_function.volumes(points)?;
    let inserted = volume_function.volumes_with_node(points, x)?;
    let own = inserted[points.len()];
    if own == 0.0 {
        return Err(Error::Unsupported(format!(
            "a node inserted at {:?} gets no volume, so its Sibson shape functions are undefined",
            x.as_slice()
        )));
    }
    Ok(volumes.iter().zip(&inserted).map(|(v, w)| (v - w) / own).collect())
}
