//! Jacobi-preconditioned conjugate gradients on the singular, consistent system `S μ = r`, for
//! the `D` components in lockstep so that every iteration shares one application of `S`.
//!
//! The right-hand side is orthogonal to the null space `{1, x^(β)}` (Prop. 2.3, checked and then
//! enforced by projection), so the Krylov iterates stay in the range of `S`; a null-space
//! component picked up by round-off changes `μ` but not the correction `D Cᵀ μ`. The iteration
//! stops on the recurrence residual `ρ = r − S μ` in the defect norm `(Σ_j ω_j |ρ_j|²)^{1/2}`:
//! for compatibility that is the Stokes error of the corrected gradient.

use super::system::CorrectionSystem;
use crate::{Error, Point, Result};
use rayon::prelude::*;

/// The multipliers and how they were found.
pub(super) struct CgSolution<const D: usize> {
    pub(super) multipliers: Vec<Point<D>>,
    pub(super) iterations: usize,
}

/// Solves `S μ = r` until the defect norm of `ρ` is at most `target`.
///
/// # Errors
/// [`Error::NoConvergence`] if `max_iterations` pass first.
pub(super) fn conjugate_gradient<const D: usize>(
    system: &CorrectionSystem<'_, D>,
    rhs: &[Point<D>],
    defect_weights: &[f64],
    target: f64,
    max_iterations: usize,
) -> Result<CgSolution<D>> {
    let n = system.n_nodes();
    let inverse_diagonal: Vec<f64> = system
        .diagonal()
        .into_iter()
        .map(|s| if s > 0.0 { 1.0 / s } else { 0.0 })
        .collect();
    let defect_norm = |rho: &[Point<D>]| -> f64 {
        rho.par_iter()
            .zip(defect_weights)
            .map(|(r, w)| w * r.norm_squared())
            .sum::<f64>()
            .sqrt()
    };
    let component_dots = |a: &[Point<D>], b: &[Point<D>]| -> Point<D> {
        a.par_iter().zip(b).map(|(x, y)| x.component_mul(y)).sum::<Point<D>>()
    };
    let mut multipliers = vec![Point::<D>::zeros(); n];
    let mut residual = rhs.to_vec();
    let mut preconditioned: Vec<Point<D>> =
        residual.iter().zip(&inverse_diagonal).map(|(r, m)| r * *m).collect();
    let mut direction = preconditioned.clone();
    let mut product = vec![Point::<D>::zeros(); n];
    let mut entries = vec![Point::<D>::zeros(); system.n_entries()];
    let mut gamma = component_dots(&residual, &preconditioned);
    let mut norm = defect_norm(&residual);
    let mut iterations = 0;
    while norm > target {
        if iterations == max_iterations {
            return Err(Error::NoConvergence {
                iterations,
                residual: norm,
            });
        }
        system.apply(&direction, &mut entries, &mut product);
        let curvature = component_dots(&direction, &product);
        // A component whose residual vanished exactly (or lost positive curvature to
        // round-off) stops moving; the others go on.
        let step = Point::<D>::from_fn(|a, _| {
            if curvature[a] > 0.0 && gamma[a] > 0.0 {
                gamma[a] / curvature[a]
            } else {
                0.0
            }
        });
        multipliers
            .par_iter_mut()
            .zip(&direction)
            .for_each(|(m, p)| *m += p.component_mul(&step));
        residual
            .par_iter_mut()
            .zip(&product)
            .for_each(|(r, q)| *r -= q.component_mul(&step));
        preconditioned
            .par_iter_mut()
            .zip(&residual)
            .zip(&inverse_diagonal)
            .for_each(|((z, r), m)| *z = r * *m);
        let next_gamma = component_dots(&residual, &preconditioned);
        let beta = Point::<D>::from_fn(|a, _| {
            if gamma[a] > 0.0 {
                next_gamma[a] / gamma[a]
            } else {
                0.0
            }
        });
        direction
            .par_iter_mut()
            .zip(&preconditioned)
            .for_each(|(p, z)| *p = z + p.component_mul(&beta));
        gamma = next_gamma;
        norm = defect_norm(&residual);
        iterations += 1;
    }
    Ok(CgSolution {
        multipliers,
        iterations,
    })
}
