//! Diagnostics of a triple: consistency residuals (Defs. 2.13), the Stokes error
//! `‖∇*1‖_{L²(C)}` (Def. 2.18, Ch. 4), the column-sum defect, the Prop. 2.3 residuals and the
//! symmetry defect `‖A − A*‖`.
//!
//! Residuals are relative (DESIGN.md §3) and evaluated in coordinates shifted to the row's node,
//! `x_j − x_i`, which equals the unshifted definition whenever order 0 holds and avoids
//! cancellation far from the origin:
//! - order 0: `max_i ‖Σ_j A_ij‖ h / V_i`;
//! - order 1: `max_i ‖Σ_j A_ij ⊗ (x_j − x_i) − V_i I‖ / V_i`;
//! - order 2: `max_i max_m ‖Σ_j A_ij m(x_j − x_i)‖ / (V_i h)` over the quadratic monomials `m`,
//!   whose exact gradient at `x_i` vanishes.

use super::Operators;
use crate::sparse::VecCsr;
use crate::Point;
use nalgebra::SMatrix;
use rayon::prelude::*;
use serde::Serialize;

/// Relative consistency residuals of a gradient, order by order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Consistency {
    pub order0: f64,
    pub order1: f64,
    pub order2: f64,
}

/// Consistency residuals of the gradient `A` (see the module documentation).
///
/// # Panics
/// If the lengths disagree.
pub fn consistency<const D: usize>(
    gradient: &VecCsr<D>,
    points: &[Point<D>],
    volumes: &[f64],
    h: f64,
) -> Consistency {
    assert_eq!(points.len(), gradient.n_rows(), "one gradient row per node");
    let per_row: Vec<[f64; 3]> = (0..points.len())
        .into_par_iter()
        .map(|i| {
            let (columns, values) = gradient.row(i);
            let mut sum = Point::<D>::zeros();
            let mut first = SMatrix::<f64, D, D>::zeros();
            let mut second = 0.0f64;
            for (&j, a) in columns.iter().zip(values) {
                let dx = points[j as usize] - points[i];
                sum += a;
                first += a * dx.transpose();
            }
            for b in 0..D {
                for c in b..D {
                    let m: Point<D> = columns
                        .iter()
                        .zip(values)
                        .map(|(&j, a)| {
                            let dx = points[j as usize] - points[i];
                            a * (dx[b] * dx[c])
                        })
                        .sum();
                    second = second.max(m.norm());
                }
            }
            let v = volumes[i];
            let identity = SMatrix::<f64, D, D>::identity() * v;
            [
                sum.norm() * h / v,
                (first - identity).norm() / v,
                second / (v * h),
            ]
        })
        .collect();
    let max = |k: usize| per_row.iter().map(|r| r[k]).fold(0.0, f64::max);
    Consistency {
        order0: max(0),
        order1: max(1),
        order2: max(2),
    }
}

/// The dual defect `V_j ∇*_j 1 = Σ_i (Γ_ij − A_ij)`, node by node.
pub fn dual_defect<const D: usize>(operators: &Operators<D>) -> Vec<Point<D>> {
    let a = operators.gradient.column_sums();
    let g = operators.boundary.column_sums();
    g.iter().zip(&a).map(|(g, a)| g - a).collect()
}

/// The Stokes error `‖∇*1‖_{L²(C)} = (Σ_j V_j |∇*_j 1|²)^{1/2} = (Σ_j |r_j|²/V_j)^{1/2}`
/// with `r = `[`dual_defect`].
pub fn stokes_error<const D: usize>(operators: &Operators<D>) -> f64 {
    dual_defect(operators)
        .iter()
        .zip(&operators.volumes)
        .map(|(r, v)| r.norm_squared() / v)
        .sum::<f64>()
        .sqrt()
}

/// `max_j ‖Σ_i (Γ_ij − A_ij)‖`: zero exactly when the triple is compatible.
pub fn column_sum_defect<const D: usize>(operators: &Operators<D>) -> f64 {
    dual_defect(operators).iter().map(|r| r.norm()).fold(0.0, f64::max)
}

/// Residuals of the Prop. 2.3 conditions, relative to `Σ V`: `‖Σ_ij Γ_ij‖` (scaled by
/// `(Σ V)^{−(D−1)/D}`) and `‖Σ_ij Γ_ij ⊗ x_j − (Σ V) I‖ / Σ V`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prop23Residuals {
    pub flux: f64,
    pub moment: f64,
}

/// The Prop. 2.3 residuals of `(V, Γ)` on `points`.
pub fn prop_2_3_residuals<const D: usize>(
    operators: &Operators<D>,
    points: &[Point<D>],
) -> Prop23Residuals {
    let total: f64 = operators.volumes.iter().sum();
    let mut flux = Point::<D>::zeros();
    let mut moment = SMatrix::<f64, D, D>::zeros();
    for (j, g) in operators.boundary.column_sums().iter().enumerate() {
        flux += g;
        moment += g * points[j].transpose();
    }
    let length = total.powf(1.0 / D as f64);
    Prop23Residuals {
        flux: flux.norm() * length / total,
        moment: (moment - SMatrix::<f64, D, D>::identity() * total).norm() / total,
    }
}

/// `‖A − A*‖_F / ‖A‖_F`: zero for a symmetric gradient (`∇ = ∇*`).
///
/// `A − A* = A + Aᵀ − Γᵀ` is summed entry by entry over the union of the three patterns
/// without forming it (each entry is visited once, from the first pattern that holds it).
pub fn symmetry_defect<const D: usize>(operators: &Operators<D>) -> f64 {
    let (a, gamma) = (&operators.gradient, &operators.boundary);
    let entry = |i: usize, j: usize| a.get(i, j) + a.get(j, i) - gamma.get(j, i);
    // A fixed-chunk sum: bit-identical for any number of threads.
    let squared = crate::sum::deterministic_sum(operators.n_nodes(), |i| {
        let mut sum = 0.0;
        // (i, j) ∈ P(A).
        for &j in a.row(i).0 {
            sum += entry(i, j as usize).norm_squared();
        }
        // (j, i) ∈ P(A) gives (i, j) ∈ P(Aᵀ); count it if (i, j) ∉ P(A).
        for &j in a.row(i).0 {
            let j = j as usize;
            if a.graph().position(j, i).is_none() {
                sum += entry(j, i).norm_squared();
            }
        }
        // (i, j) ∈ P(Γ) gives (j, i) ∈ P(Γᵀ); count it if in neither A nor Aᵀ.
        for &j in gamma.row(i).0 {
            let j = j as usize;
            if a.graph().position(j, i).is_none() && a.graph().position(i, j).is_none() {
                sum += entry(j, i).norm_squared();
            }
        }
        sum
    });
    squared.sqrt() / a.frobenius_norm()
}

/// Order-0 and order-1 residuals of the dual gradient (defined as in [`consistency`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DualConsistency {
    pub order0: f64,
    pub order1: f64,
}

/// Consistency residuals of the dual gradient `A* = (Γ − A)ᵀ`, accumulated by scattering the
/// entries of `A` and `Γ` instead of forming the transpose.
pub fn dual_consistency<const D: usize>(
    operators: &Operators<D>,
    points: &[Point<D>],
    h: f64,
) -> DualConsistency {
    let n = operators.n_nodes();
    let mut sum = vec![Point::<D>::zeros(); n];
    let mut first = vec![SMatrix::<f64, D, D>::zeros(); n];
    for (operator, sign) in [(&operators.gradient, -1.0), (&operators.boundary, 1.0)] {
        for j in 0..n {
            let (columns, values) = operator.row(j);
            for (&i, value) in columns.iter().zip(values) {
                // Entry (j, i) of the operator is entry (i, j) of its transpose.
                let i = i as usize;
                let c = value * sign;
                sum[i] += c;
                first[i] += c * (points[j] - points[i]).transpose();
            }
        }
    }
    let v = &operators.volumes;
    let identity = SMatrix::<f64, D, D>::identity();
    DualConsistency {
        order0: (0..n).map(|i| sum[i].norm() * h / v[i]).fold(0.0, f64::max),
        order1: (0..n)
            .map(|i| (first[i] - identity * v[i]).norm() / v[i])
            .fold(0.0, f64::max),
    }
}

/// Every diagnostic of a triple, as the CLI reports it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Diagnostics {
    pub consistency: Consistency,
    pub dual_consistency: DualConsistency,
    pub stokes_error: f64,
    pub column_sum_defect: f64,
    pub prop_2_3: Prop23Residuals,
    pub symmetry_defect: f64,
}

/// Computes [`Diagnostics`] of `operators` on `points` with smoothing length `h`.
pub fn diagnose<const D: usize>(
    operators: &Operators<D>,
    points: &[Point<D>],
    h: f64,
) -> Diagnostics {
    Diagnostics {
        consistency: consistency(&operators.gradient, points, &operators.volumes, h),
        dual_consistency: dual_consistency(operators, points, h),
        stokes_error: stokes_error(operators),
        column_sum_defect: column_sum_defect(operators),
        prop_2_3: prop_2_3_residuals(operators, points),
        symmetry_defect: symmetry_defect(operators),
    }
}
/// The worst local condition number of a least-squares gradient construction (DMLS, FMLS):
/// `κ_F` of the weighted Vandermonde matrix of its worst stencil (see [`super::basis`]), and
/// `None` for the constructions that solve no local least-squares problem.
///
/// # Errors
/// As [`super::mls::max_local_condition`].
///
/// # Panics
/// If the lengths of `points` and `graph` disagree.
pub fn local_condition<const D: usize>(
    kind: super::construction::GradientKind,
    kernel: crate::kernel::Kernel,
    points: &[Point<D>],
    graph: &crate::sparse::Graph,
    h: f64,
) -> crate::Result<Option<super::mls::LocalCondition>> {
    use super::construction::GradientKind;
    use crate::kernel::Weight;
    let (order, weight) = match kind {
        GradientKind::Dmls { order, singular } => (
            order,
            if singular {
                Weight::Singular
            } else {
                Weight::Regular(kernel)
            },
        ),
        GradientKind::Fmls { order } => (order, Weight::Regular(kernel)),
        GradientKind::Sph | GradientKind::Rsph0 | GradientKind::Rsph1 => return Ok(None),
    };
    super::mls::max_local_condition(points, graph, h, order, weight).map(Some)
}
