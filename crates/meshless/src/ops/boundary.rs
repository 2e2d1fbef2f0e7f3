//! Boundary operators `Γ_ij` of the form `∮ f u = Σ_ij f_i Γ_ij · u_j` (thesis Def. 2.7).

use crate::cloud::PointCloud;
use crate::sparse::VecCsr;
use crate::{Error, Point, Result};
use nalgebra::DMatrix;

/// The diagonal boundary-row operator `Γ_i = w_i n(x_i)` on the cloud's boundary nodes
/// (thesis eq. 4.32 with `w_i = |∂Ω|/n_bou`).
pub fn boundary_row<const D: usize>(cloud: &PointCloud<D>) -> VecCsr<D> {
    let boundary = &cloud.boundary;
    let mut order: Vec<usize> = (0..boundary.indices.len()).collect();
    order.sort_unstable_by_key(|&k| boundary.indices[k]);
    let rows: Vec<usize> = order.iter().map(|&k| boundary.indices[k]).collect();
    let values = order
        .iter()
        .map(|&k| boundary.normals[k] * boundary.weights[k])
        .collect();
    VecCsr::diagonal(cloud.n_nodes(), &rows, values)
}

/// Moves the stored entries of `Γ` by the least change (in the Euclidean norm of the entries)
/// that satisfies the conditions of Prop. 2.3 for the given total volume:
/// `Σ_ij Γ_ij = 0` and `Σ_ij (Γ_ij)_α (x_j)_β = δ_αβ Σ_i V_i`.
///
/// Each component `α` is an independent projection onto an affine set of `D + 1` constraints.
///
/// # Errors
/// [`Error::IncompatibleIntegration`] if the constraints are degenerate on the pattern of `Γ`
/// (for instance, all boundary nodes on one hyperplane).
///
/// # Panics
/// If `points` and `boundary` have different node counts.
pub fn project_onto_prop_2_3<const D: usize>(
    boundary: &mut VecCsr<D>,
    points: &[Point<D>],
    total_volume: f64,
) -> Result<()> {
    assert_eq!(points.len(), boundary.n_rows(), "one boundary row per node");
    let columns: Vec<usize> = boundary.graph().indices().iter().map(|&j| j as usize).collect();
    // Constraint rows: p_0 = 1, p_{1+β} = x_jβ, for each stored entry.
    let constraint = |r: usize, k: usize| {
        if r == 0 {
            1.0
        } else {
            points[columns[k]][r - 1]
        }
    };
    let m = D + 1;
    let gram = DMatrix::from_fn(m, m, |r, s| {
        (0..columns.len()).map(|k| constraint(r, k) * constraint(s, k)).sum()
    });
    let cholesky = gram.cholesky().ok_or_else(|| Error::IncompatibleIntegration {
        condition: "the boundary entries cannot carry the Prop. 2.3 moments (degenerate pattern)"
            .into(),
        residual: f64::NAN,
    })?;
    for alpha in 0..D {
        let mut defect = nalgebra::DVector::from_fn(m, |r, _| {
            let target = if r == alpha + 1 { total_volume } else { 0.0 };
            target
                - (0..columns.len())
                    .map(|k| constraint(r, k) * boundary.values()[k][alpha])
                    .sum::<f64>()
        });
        cholesky.solve_mut(&mut defect);
        for (k, value) in boundary.values_mut().iter_mut().enumerate() {
            value[alpha] += (0..m).map(|r| constraint(r, k) * defect[r]).sum::<f64>();
        }
    }
    Ok(())
}
