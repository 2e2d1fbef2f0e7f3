//! Sparse Cholesky (faer, supernodal with AMD ordering) of the correction system `S` assembled
//! on its 2-ring pattern, with the null space `{1, x^(β)}` removed by pinning `D + 1` nodes.
//!
//! Pinning `μ_p = 0` at `D + 1` affinely independent nodes `p` selects one solution of the
//! consistent system: any solution plus the unique affine function that cancels it at the
//! pinned nodes is another solution, and the reduced matrix is positive definite because the
//! only affine function vanishing at those nodes is zero. The pinned rows are then satisfied
//! automatically. Iterative refinement with the matrix-free `S` brings the residual back to
//! round-off when `S` is ill-conditioned (its condition number grows like `n²` in 2-D).

use super::system::CorrectionSystem;
use crate::{Error, Point, Result};
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Mat, Side};
use rayon::prelude::*;

/// A refinement step must reduce the residual at least by this factor to be followed by
/// another.
const STAGNATION: f64 = 0.5;

/// The multipliers and how many solves they took.
pub(super) struct DirectSolution<const D: usize> {
    pub(super) multipliers: Vec<Point<D>>,
    pub(super) solves: usize,
    /// The defect norm of `r − S μ`.
    pub(super) residual_norm: f64,
}

/// Solves `S μ = r` by Cholesky, refining while the defect norm of the residual exceeds
/// `target` and keeps decreasing, at most `max_solves` solves in all.
///
/// # Errors
/// [`Error::Factorization`] if faer cannot factor the reduced matrix (for instance, a node
/// that no edge constrains leaves it singular).
pub(super) fn solve_direct<const D: usize>(
    system: &CorrectionSystem<'_, D>,
    points: &[Point<D>],
    rhs: &[Point<D>],
    defect_weights: &[f64],
    target: f64,
    max_solves: usize,
) -> Result<DirectSolution<D>> {
    let n = system.n_nodes();
    let pinned = affinely_independent_nodes(points);
    let mut reduced_index = vec![usize::MAX; n];
    let mut kept = Vec::with_capacity(n);
    for (j, index) in reduced_index.iter_mut().enumerate() {
        if !pinned.contains(&j) {
            *index = kept.len();
            kept.push(j);
        }
    }
    let assembled = system.assemble();
    let mut column_pointers = Vec::with_capacity(kept.len() + 1);
    column_pointers.push(0usize);
    let mut row_indices = Vec::with_capacity(assembled.values.len());
    let mut values = Vec::with_capacity(assembled.values.len());
    for &j in &kept {
        let range = assembled.offsets[j]..assembled.offsets[j + 1];
        for (&l, &s) in assembled.columns[range.clone()].iter().zip(&assembled.values[range]) {
            let r = reduced_index[l as usize];
            if r != usize::MAX {
                row_indices.push(r);
                values.push(s);
            }
        }
        column_pointers.push(row_indices.len());
    }
    drop(assembled);
    let m = kept.len();
    let symbolic = SymbolicSparseColMat::new_checked(m, m, column_pointers, None, row_indices);
    let matrix = SparseColMat::new(symbolic, values);
    let cholesky = matrix
        .sp_cholesky(Side::Lower)
        .map_err(|e| Error::Factorization(format!("correction system: {e:?}")))?;
    drop(matrix);

    let defect_norm = |rho: &[Point<D>]| -> f64 {
        rho.par_iter()
            .zip(defect_weights)
            .map(|(r, w)| w * r.norm_squared())
            .sum::<f64>()
            .sqrt()
    };
    let mut multipliers = vec![Point::<D>::zeros(); n];
    let mut residual = rhs.to_vec();
    let mut product = vec![Point::<D>::zeros(); n];
    let mut entries = vec![Point::<D>::zeros(); system.n_entries()];
    let mut residual_norm = defect_norm(&residual);
    let mut solves = 0;
    let mut previous = f64::INFINITY;
    // Refinement stops at the target or once it stagnates at the round-off floor of `S μ`.
    while residual_norm > target && residual_norm < STAGNATION * previous && solves < max_solves {
        previous = residual_norm;
        let mut block = Mat::<f64>::from_fn(m, D, |r, a| residual[kept[r]][a]);
        cholesky.solve_in_place(block.as_mut());
        for (r, &j) in kept.iter().enumerate() {
            for a in 0..D {
                multipliers[j][a] += block[(r, a)];
            }
        }
        solves += 1;
        system.apply(&multipliers, &mut entries, &mut product);
        residual
            .par_iter_mut()
            .zip(rhs)
            .zip(&product)
            .for_each(|((rho, r), s)| *rho = r - s);
        residual_norm = defect_norm(&residual);
    }
    Ok(DirectSolution {
        multipliers,
        solves,
        residual_norm,
    })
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
