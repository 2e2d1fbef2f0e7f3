//! The classical weak form with nodes on the boundary (thesis Def. 4.3, §4.3.1–4.3.2).
//!
//! On a cloud `C` of interior nodes and a boundary row `∂C` with the nodal triple
//! `(V, Γ, A)` (uniform volumes, the row operator `Γ_ii = (|∂Ω|/n_bou) n(x_i)` (4.32) projected
//! onto Prop. 2.3, any gradient, optionally corrected for compatibility), find `u` with
//! `u_i = u_D(x_i)` on the Dirichlet nodes `∂C_D` and, for every free node `i`,
//!
//! `Σ_j K_ij u_j = V_i s(x_i) + [i ∈ ∂C_N] |γ_i| g(x_i, γ_i/|γ_i|)`, `γ_i = Σ_j Γ_ij`,
//!
//! with the stiffness (4.27) `K_ij = Σ_k κ A_ki · A_kj / V_k`, summed over all nodes `k`, plus
//! the Taylor edge stabilisation (4.33)–(4.34) when `δ > 0`. The Dirichlet rows and columns are
//! eliminated (the known values moved to the right-hand side, a unit diagonal left in their
//! rows), which keeps the matrix symmetric positive definite. With a linearly consistent,
//! compatible gradient (`Σ_k A_ki = Σ_k Γ_ki`) an affine `u` satisfies every row exactly: the
//! patch test of Prop. 4.2.

use super::nitsche::{finite, LinearSystem};
use super::{PdeError, PdeResult, PoissonProblem};
use crate::cloud::BoundaryNodes;
use crate::ops::sfem::components;
use crate::ops::Operators;
use crate::sparse::CsrMatrix;
use crate::Point;
use rayon::prelude::*;

/// The Taylor edge stabilisation (4.33)–(4.34).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct TaylorParams {
    /// `δ` of `w_ij`; 0 disables the stabilisation.
    pub delta: f64,
    /// `α` of `w_ij` (thesis: 20).
    pub alpha: f64,
}

impl TaylorParams {
    /// The thesis's `α`.
    pub const DEFAULT_ALPHA: f64 = 20.0;

    /// Stabilisation `δ` with the thesis's `α = 20`.
    pub fn new(delta: f64) -> Self {
        TaylorParams {
            delta,
            alpha: Self::DEFAULT_ALPHA,
        }
    }
}

/// Assembles the weak form with boundary nodes of `problem` (module doc) on the nodes `points`
/// with the triple `operators`; the boundary nodes are `boundary.indices`, each Dirichlet
/// unless `problem.is_neumann` holds at it.
///
/// # Errors
/// [`PdeError::InvalidParameter`] for a non-positive `h` or diffusivity, or `δ < 0` or
/// `α ≤ 0`; [`PdeError::NoDirichletNode`] if no boundary node is Dirichlet (the solution would
/// be free up to a constant); [`PdeError::NonPositiveVolume`] for a volume `≤ 0`;
/// [`PdeError::NonFiniteDatum`] for data that is not finite at a node.
///
/// # Panics
/// If the node counts of `points` and `operators` differ.
#[track_caller]
pub fn assemble_weak<const D: usize>(
    operators: &Operators<D>,
    points: &[Point<D>],
    boundary: &BoundaryNodes<D>,
    h: f64,
    problem: &PoissonProblem<'_, D>,
    taylor: &TaylorParams,
) -> PdeResult<LinearSystem<D>> {
    assert_eq!(points.len(), operators.n_nodes(), "one point per node");
    check_parameters(h, problem.diffusivity, taylor)?;
    let volumes = &operators.volumes;
    let n = points.len();
    let dirichlet = dirichlet_nodes(volumes, points, boundary, &problem.is_neumann)?;
    let kappa = problem.diffusivity;
    let gradient = components(&operators.gradient);
    let weights: Vec<f64> = volumes.iter().map(|v| kappa / v).collect();
    let pairs: Vec<(&CsrMatrix, &CsrMatrix)> = gradient.iter().map(|a| (a, a)).collect();
    let mut matrix = CsrMatrix::weighted_gram_sum(&pairs, &weights);
    if taylor.delta > 0.0 {
        let stabilisation = taylor_stabilisation(operators, points, h, kappa, taylor);
        matrix = matrix.linear_combination(1.0, &stabilisation, 1.0);
    }

    let mut rhs: Vec<f64> = points
        .iter()
        .zip(volumes)
        .map(|(x, v)| Ok(v * finite("source", x, (problem.source)(x))?))
        .collect::<PdeResult<_>>()?;
    let flux = operators.boundary.row_sums();
    let mut lift = vec![0.0; n];
    for &i in &boundary.indices {
        let x = &points[i];
        if dirichlet[i] {
            lift[i] = finite("Dirichlet datum", x, (problem.dirichlet)(x))?;
        } else {
            let area = flux[i].norm();
            if area > 0.0 {
                let g = finite("Neumann datum", x, (problem.neumann)(x, &(flux[i] / area)))?;
                rhs[i] += area * g;
            }
        }
    }
    let lifted = matrix.mul_vec(&lift);
    for i in 0..n {
        rhs[i] = if dirichlet[i] {
            lift[i]
        } else {
            rhs[i] - lifted[i]
        };
    }
    Ok(LinearSystem {
        matrix: eliminate(&matrix, &dirichlet),
        rhs,
        volumes: volumes.clone(),
        nodal_gradient: gradient.into(),
        // A weak form without a Dirichlet node is refused ([`PdeError::NoDirichletNode`]).
        floating_constant: false,
    })
}

/// Checks `h`, the diffusivity and the Taylor parameters (shared with [`super::trace`]).
pub(crate) fn check_parameters(h: f64, diffusivity: f64, taylor: &TaylorParams) -> PdeResult<()> {
    for (name, value) in [
        ("h", h),
        ("the diffusivity", diffusivity),
        ("the Taylor α", taylor.alpha),
    ] {
        if !(value > 0.0 && value.is_finite()) {
            return Err(PdeError::InvalidParameter {
                name,
                range: "positive and finite",
                value,
            });
        }
    }
    if !(taylor.delta >= 0.0 && taylor.delta.is_finite()) {
        return Err(PdeError::InvalidParameter {
            name: "the Taylor δ",
            range: "non-negative and finite",
            value: taylor.delta,
        });
    }
    Ok(())
}

/// Whether each node is a Dirichlet node (a boundary node where `is_neumann` fails), after
/// checking the volumes (shared with [`super::weak_elasticity`]).
///
/// # Errors
/// [`PdeError::NonPositiveVolume`] for a volume that is not positive,
/// [`PdeError::NoDirichletNode`] if no boundary node is Dirichlet.
pub(super) fn dirichlet_nodes<const D: usize>(
    volumes: &[f64],
    points: &[Point<D>],
    boundary: &BoundaryNodes<D>,
    is_neumann: &dyn Fn(&Point<D>) -> bool,
) -> PdeResult<Vec<bool>> {
    if let Some(i) = volumes.iter().position(|v| v.is_nan() || *v <= 0.0) {
        return Err(PdeError::NonPositiveVolume {
            node: i,
            position: points[i].as_slice().to_vec(),
            volume: volumes[i],
        });
    }
    let mut dirichlet = vec![false; points.len()];
    for &i in &boundary.indices {
        dirichlet[i] = !is_neumann(&points[i]);
    }
    if !dirichlet.contains(&true) {
        return Err(PdeError::NoDirichletNode {
            boundary_nodes: boundary.indices.len(),
        });
    }
    Ok(dirichlet)
}

/// `K` with the rows and columns of the `fixed` rows replaced by those of the identity.
pub(super) fn eliminate(matrix: &CsrMatrix, fixed: &[bool]) -> CsrMatrix {
    let rows = (0..matrix.n_rows())
        .into_par_iter()
        .map(|r| {
            if fixed[r] {
                return vec![(r as u32, 1.0)];
            }
            let (columns, values) = matrix.row(r);
            columns
                .iter()
                .zip(values)
                .filter(|(&c, _)| !fixed[c as usize])
                .map(|(&c, &v)| (c, v))
                .collect()
        })
        .collect();
    CsrMatrix::from_rows(matrix.n_cols(), rows)
}

/// One row of the Taylor defect operator `R`: `(column, coefficient)` pairs.
type EdgeRow = Vec<(u32, f64)>;

/// The Taylor edge stabilisation (4.33)–(4.34), `S = Rᵀ diag(w) R`: one row of `R` per edge
/// `(i, j)`, `j ∈ N(i) ∖ {i}` (the gradient's pattern), holding the Taylor defect
/// `ρ_ij(u) = u_j − u_i − (x_j − x_i) · V_i⁻¹ Σ_k A_ik u_k`, and
/// `w_ij = κ δ √(V_i V_j) / ((h/α)² + |x_j − x_i|²)` (the thesis's weight, scaled by the
/// diffusivity so that it scales like the stiffness). `ρ` vanishes on affine fields for a
/// linearly consistent gradient, so the patch test is kept.
pub fn taylor_stabilisation<const D: usize>(
    operators: &Operators<D>,
    points: &[Point<D>],
    h: f64,
    kappa: f64,
    taylor: &TaylorParams,
) -> CsrMatrix {
    let a = &operators.gradient;
    let v = &operators.volumes;
    let floor = (h / taylor.alpha).powi(2);
    let (rows, weights): (Vec<Vec<EdgeRow>>, Vec<Vec<f64>>) = (0..points.len())
        .into_par_iter()
        .map(|i| {
            let (columns, coefficients) = a.row(i);
            let mut rows = Vec::with_capacity(columns.len());
            let mut weights = Vec::with_capacity(columns.len());
            for &j in columns.iter().filter(|&&j| j as usize != i) {
                let offset = points[j as usize] - points[i];
                let mut row = Vec::with_capacity(columns.len() + 2);
                row.push((j, 1.0));
                row.push((i as u32, -1.0));
                row.extend(
                    columns
                        .iter()
                        .zip(coefficients)
                        .map(|(&k, a_ik)| (k, -offset.dot(a_ik) / v[i])),
                );
                rows.push(row);
                weights.push(
                    kappa * taylor.delta * (v[i] * v[j as usize]).sqrt()
                        / (floor + offset.norm_squared()),
                );
            }
            (rows, weights)
        })
        .unzip();
    let r = CsrMatrix::from_rows(points.len(), rows.into_iter().flatten().collect());
    let w: Vec<f64> = weights.into_iter().flatten().collect();
    CsrMatrix::weighted_gram(&r, &w, &r)
}
