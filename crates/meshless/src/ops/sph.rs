//! The SPH gradient (thesis Def. 2.19, eq. 2.44) and its renormalisations of order 0
//! (Def. 2.14, eq. 2.49) and order 1 (Def. 2.15, eqs. 2.25–2.26), which apply to any gradient.

use crate::kernel::Kernel;
use crate::neighbors::check_smoothing_length;
use crate::sparse::{Graph, VecCsr};
use crate::{Error, Point, Result};
use nalgebra::SMatrix;
use std::sync::Arc;

/// `A_ij = −V_i V_j ∇W_h(x_j − x_i)` (eq. 2.44); skew-symmetric, with `A_ii = 0`.
///
/// # Errors
/// [`Error::InvalidLength`] for an `h` that is zero, negative, NaN or infinite.
///
/// # Panics
/// If the lengths of `points`, `graph` and `volumes` disagree.
pub fn sph_gradient<const D: usize>(
    points: &[Point<D>],
    graph: &Arc<Graph>,
    volumes: &[f64],
    h: f64,
    kernel: Kernel,
) -> Result<VecCsr<D>> {
    assert_eq!(points.len(), graph.n_rows(), "one graph row per node");
    assert_eq!(volumes.len(), points.len(), "one volume per node");
    check_smoothing_length(h)?;
    let c = kernel.normalisation::<D>(h);
    VecCsr::try_from_rows(graph.clone(), |i, columns, out| {
        for (&j, a_ij) in columns.iter().zip(out.iter_mut()) {
            let j = j as usize;
            let (_, gradient) = kernel.value_and_gradient(&(points[j] - points[i]), h, c);
            *a_ij = gradient * (-volumes[i] * volumes[j]);
        }
        Ok(())
    })
}

/// Order-0 renormalisation: `A^{R0}_ij = A_ij` for `j ≠ i`, `A^{R0}_ii = −Σ_{j≠i} A_ij`, so that
/// `A^{R0} 1 = 0` (eq. 2.23, with the sum over `j`).
///
/// # Errors
/// [`Error::MissingDiagonal`] if a row of the graph lacks its diagonal entry.
pub fn renormalise_order0<const D: usize>(gradient: &VecCsr<D>) -> Result<VecCsr<D>> {
    VecCsr::try_from_rows(gradient.graph().clone(), |i, columns, out| {
        if columns.is_empty() {
            return Ok(()); // a node without a gradient row stays without one
        }
        let (_, values) = gradient.row(i);
        out.copy_from_slice(values);
        let k = diagonal_position(i, columns)?;
        out[k] = Point::zeros();
        out[k] = -out.iter().sum::<Point<D>>();
        Ok(())
    })
}

/// Order-1 renormalisation (eq. 2.26): `A^{R1}_ij = V_i M_i⁻¹ A_ij` for `j ≠ i` with
/// `M_i = Σ_k A_ik ⊗ (x_k − x_i)`, and `A^{R1}_ii = −Σ_{j≠i} A^{R1}_ij`.
///
/// # Errors
/// [`Error::SingularRenormalisation`] naming a node whose `M_i` is not invertible;
/// [`Error::MissingDiagonal`] if a row lacks its diagonal entry.
///
/// # Panics
/// If the lengths disagree.
pub fn renormalise_order1<const D: usize>(
    gradient: &VecCsr<D>,
    points: &[Point<D>],
    volumes: &[f64],
) -> Result<VecCsr<D>> {
    assert_eq!(points.len(), gradient.n_rows(), "one gradient row per node");
    assert_eq!(volumes.len(), points.len(), "one volume per node");
    VecCsr::try_from_rows(gradient.graph().clone(), |i, columns, out| {
        if columns.is_empty() {
            return Ok(()); // a node without a gradient row stays without one
        }
        let (_, values) = gradient.row(i);
        let mut m = SMatrix::<f64, D, D>::zeros();
        for (&k, a) in columns.iter().zip(values) {
            m += a * (points[k as usize] - points[i]).transpose();
        }
        let scale = m.abs().max();
        let inverse = m
            .try_inverse()
            .filter(|inv| scale > 0.0 && inv.abs().max() * scale < 1e12)
            .ok_or(Error::SingularRenormalisation {
                node: i,
                neighbours: columns.len(),
            })?;
        let k_diag = diagonal_position(i, columns)?;
        let mut sum = Point::zeros();
        for (k, (a_ij, a)) in out.iter_mut().zip(values).enumerate() {
            if k != k_diag {
                *a_ij = inverse * a * volumes[i];
                sum += *a_ij;
            }
        }
        out[k_diag] = -sum;
        Ok(())
    })
}

fn diagonal_position(i: usize, columns: &[u32]) -> Result<usize> {
    columns
        .binary_search(&(i as u32))
        .map_err(|_| Error::MissingDiagonal { row: i })
}
