//! Constraint sets of the least-norm correction: prescribed column sums `Σ_i Ã_ij = t_j` of the
//! corrected gradient, and the norm in which their defect is measured.
//!
//! Compatibility (Def. 2.18) is `t_j = Σ_i Γ_ij`, measured by the Stokes error. The
//! traversing-edge constraints of thesis eq. 4.47 have the same shape (`t_j = 0` at interior
//! nodes, `t_b = Γ_b n_b` at boundary nodes, whose gradient rows are empty), so they only need
//! another implementation of [`ConstraintSet`].

use crate::sparse::VecCsr;
use crate::{Error, Point, Result};
use nalgebra::SMatrix;

/// Prescribed column sums of a corrected gradient.
pub trait ConstraintSet<const D: usize> {
    /// The targets `t_j` of `Σ_i Ã_ij = t_j`, one per node.
    fn column_targets(&self) -> Vec<Point<D>>;

    /// The weights `ω_j ≥ 0` of the defect norm `(Σ_j ω_j |t_j − Σ_i Ã_ij|²)^{1/2}` that the
    /// correction reports and that partial correction targets.
    fn defect_weights(&self) -> Vec<f64>;

    /// How the target sum `Σ_j t_j` reads in error messages (for compatibility, `Σ_ij Γ_ij`).
    fn target_name(&self) -> &'static str;
}

/// Compatibility with `(V, Γ)`: `Σ_i Ã_ij = Σ_i Γ_ij`, defect measured by the Stokes error
/// `‖∇*1‖_{L²(C)} = (Σ_j |r_j|²/V_j)^{1/2}` (Def. 2.18).
#[derive(Debug, Clone, Copy)]
pub struct Compatibility<'a, const D: usize> {
    /// Boundary coefficients `Γ_ij`.
    pub boundary: &'a VecCsr<D>,
    /// Nodal volumes `V_j`.
    pub volumes: &'a [f64],
}

impl<const D: usize> ConstraintSet<D> for Compatibility<'_, D> {
    fn column_targets(&self) -> Vec<Point<D>> {
        self.boundary.column_sums()
    }

    fn defect_weights(&self) -> Vec<f64> {
        self.volumes.iter().map(|v| 1.0 / v).collect()
    }

    fn target_name(&self) -> &'static str {
        "Σ_ij Γ_ij"
    }
}

/// Relative tolerance of the solvability check: the conditions are sums of `O(n)` terms of
/// size `O(V)`, exact up to round-off near `1e-13` on the clouds this library targets; a
/// violation this large leaves a Stokes error the correction cannot remove.
const SOLVABILITY_TOLERANCE: f64 = 1e-10;

/// Checks that `Σ_i Ã_ij = t_j` admits a linearly consistent `Ã` (Prop. 2.3): with a linearly
/// consistent gradient, `Σ_j t_j = 0` and `Σ_j t_j ⊗ x_j = (Σ_i V_i) I`.
///
/// The moments use coordinates centred at the mean node, so the check does not depend on the
/// origin; residuals are relative as in [`crate::ops::diagnostics::prop_2_3_residuals`].
///
/// # Errors
/// [`Error::IncompatibleIntegration`] naming the violated condition.
pub(crate) fn check_solvable<const D: usize>(
    targets: &[Point<D>],
    points: &[Point<D>],
    volumes: &[f64],
    target_name: &str,
) -> Result<()> {
    let total: f64 = volumes.iter().sum();
    let centre = points.iter().sum::<Point<D>>() / points.len() as f64;
    let mut flux = Point::<D>::zeros();
    let mut moment = SMatrix::<f64, D, D>::zeros();
    for (t, x) in targets.iter().zip(points) {
        flux += t;
        moment += t * (x - centre).transpose();
    }
    let length = total.powf(1.0 / D as f64);
    let flux_residual = flux.norm() * length / total;
    if flux_residual.is_nan() || flux_residual > SOLVABILITY_TOLERANCE {
        return Err(Error::IncompatibleIntegration {
            condition: format!("{target_name} = 0 does not hold"),
            residual: flux_residual,
        });
    }
    let moment_residual = (moment - SMatrix::<f64, D, D>::identity() * total).norm() / total;
    if moment_residual.is_nan() || moment_residual > SOLVABILITY_TOLERANCE {
        return Err(Error::IncompatibleIntegration {
            condition: format!("{target_name} ⊗ x_j = (Σ_i V_i) I does not hold"),
            residual: moment_residual,
        });
    }
    Ok(())
}

/// `D + 1` affinely independent nodes, spread out: the node farthest from the centroid, then
/// repeatedly the node farthest from the affine hull of those chosen.
///
/// # Panics
/// If the nodes do not span `R^D` affinely.
pub(crate) fn affinely_independent_nodes<const D: usize>(points: &[Point<D>]) -> Vec<usize> {
    let centre = points.iter().sum::<Point<D>>() / points.len() as f64;
    let farthest = |distance: &dyn Fn(&Point<D>) -> f64| -> (usize, f64) {
        points
            .iter()
            .enumerate()
            .map(|(k, p)| (k, distance(p)))
            .fold((0, -1.0), |best, c| if c.1 > best.1 { c } else { best })
    };
    let first = farthest(&|p| (p - centre).norm()).0;
    let mut chosen = vec![first];
    // Orthonormal basis of the directions of the hull.
    let mut basis: Vec<Point<D>> = Vec::with_capacity(D);
    for _ in 0..D {
        let origin = points[first];
        let off_hull = |p: &Point<D>| -> Point<D> {
            let mut d = p - origin;
            for b in &basis {
                d -= b * b.dot(&d);
            }
            d
        };
        let (k, distance) = farthest(&|p| off_hull(p).norm());
        assert!(distance > 0.0, "the nodes do not span R^{D} affinely");
        basis.push(off_hull(&points[k]) / distance);
        chosen.push(k);
    }
    chosen
}
