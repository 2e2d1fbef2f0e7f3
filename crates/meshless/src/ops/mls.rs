//! Least-squares operators (thesis App. D): MLS reconstruction (Def. D.4), the diffuse
//! derivative DMLS (Def. D.5) with regular or singular weights, and the full MLS derivative FMLS
//! (Def. D.6).
//!
//! Every fit uses the basis `b(y)` of monomials in `y = (x − c)/h` around the fit centre `c`.
//! With `u = M⁻¹ e_0`, the MLS shape function at `c` is `φ_j = w_j b_jᵀ u`, and
//! - DMLS (D.13): `A_ij = V_i w_ij (M_i⁻¹ b_j)_{1..D} / h`;
//! - singular DMLS: the fit of `f_j − f_i` on the monomials of degree `1..p`, over `j ≠ i`, with
//!   `A_ii = −Σ_{j≠i} A_ij` (the limit `w(0) → ∞`, digest §9.3);
//! - FMLS (D.21): `A_ij = V_i ∇φ_j(x_i)`, with
//!   `∇φ_j = ∇w_j (b_j·u) + w_j (M⁻¹ b_j)_{1..D}/h − w_j (b_j · M⁻¹ g_α)`,
//!   `g_α = Σ_k ∂_α w_k b_k (b_k·u)` (the derivative of `M⁻¹`).

use super::basis::{
    Basis, FactorFailure, LeastSquaresFactor, WeightedVandermonde, CONDITION_LIMIT, MAX_BASIS,
};
use crate::kernel::{Kernel, Weight};
use crate::neighbors::{check_smoothing_length, CellList};
use crate::sparse::{Graph, VecCsr};
use crate::{Error, Point, Result};
use std::sync::Arc;

/// Checks the inputs shared by the gradient constructions.
#[track_caller]
fn check_lengths<const D: usize>(points: &[Point<D>], graph: &Graph, volumes: &[f64]) {
    assert_eq!(points.len(), graph.n_rows(), "one graph row per node");
    assert_eq!(volumes.len(), points.len(), "one volume per node");
}

fn scaled_offset<const D: usize>(from: &Point<D>, to: &Point<D>, h: f64) -> [f64; D] {
    std::array::from_fn(|a| (to[a] - from[a]) / h)
}

fn norm<const D: usize>(y: &[f64; D]) -> f64 {
    y.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// The DMLS gradient of order `order` (1 or 2) on `graph` (the neighbours within `h`, each node
/// included in its own row).
///
/// # Errors
/// [`Error::InvalidLength`] for an `h` that is zero, negative, NaN or infinite;
/// [`Error::SingularMomentMatrix`] naming the first node whose neighbourhood cannot support the
/// basis; [`Error::IllConditionedMoments`] naming the first node whose local problem has a
/// condition number above [`CONDITION_LIMIT`] (see [`super::basis`]); [`Error::MissingDiagonal`] if a row of the graph lacks its node (singular weights);
/// [`Error::Unsupported`] for an order other than 1 or 2.
///
/// # Panics
/// If the lengths of `points`, `graph` and `volumes` disagree.
pub fn dmls<const D: usize>(
    points: &[Point<D>],
    graph: &Arc<Graph>,
    volumes: &[f64],
    h: f64,
    order: usize,
    weight: Weight,
) -> Result<VecCsr<D>> {
    check_smoothing_length(h)?;
    if weight.is_singular() {
        dmls_singular(points, graph, volumes, h, order, |_, _, q| weight.value(q))
    } else {
        check_order(order, 1..=2, "DMLS")?;
        check_lengths(points, graph, volumes);
        let basis = Basis::<D>::complete(order);
        let (m, start) = (basis.len(), basis.linear_start());
        VecCsr::try_from_rows(graph.clone(), |i, columns, out| {
            if columns.is_empty() {
                return Ok(()); // a node without a gradient row stays without one
            }
            STENCIL.with_borrow_mut(|(roots, vandermonde, fit)| {
                roots.clear();
                vandermonde.reset(m);
                for &j in columns {
                    let y = scaled_offset(&points[i], &points[j as usize], h);
                    let mut b = [0.0; MAX_BASIS];
                    basis.evaluate(&y, &mut b);
                    let w = weight.value(norm(&y));
                    vandermonde.push(w, &b[..m]);
                    roots.push(w.max(0.0).sqrt());
                }
                let factor = factor(vandermonde, i, columns.len(), m, CONDITION_LIMIT)?;
                // A_ij = V_i w_j (M⁻¹ b_j)_a / h = V_i √w_j (A M⁻¹ e_a)_j / h.
                let scale = volumes[i] / h;
                fit.resize(columns.len(), 0.0);
                for a in 0..D {
                    factor.weighted_fit(&unit(start + a), fit);
                    for ((root, f), a_ij) in roots.iter().zip(fit.iter()).zip(out.iter_mut()) {
                        a_ij[a] = scale * root * f;
                    }
                }
                Ok(())
            })
        })
    }
}

/// The unit vector `e_k` of the basis coefficients.
fn unit(k: usize) -> [f64; MAX_BASIS] {
    let mut e = [0.0; MAX_BASIS];
    e[k] = 1.0;
    e
}

/// Per-thread scratch of one stencil: the `√w_j`, the weighted Vandermonde matrix and a fit.
type Scratch = (Vec<f64>, WeightedVandermonde, Vec<f64>);

thread_local! {
    /// Per-thread scratch, reused across rows.
    static STENCIL: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Default::default());
}

/// Singular-weight DMLS with arbitrary positive edge weights `w(i, j, q)` for `j ≠ i`
/// (`q = r/h`): the
/// least-squares fit of `f_j − f_i` on the monomials of `(x − x_i)/h` of degree `1..=order`.
///
/// With `order = 1` and `w_ij = V_j W'(q)/(c_D h r)` this is the renormalised SPH gradient R1
/// (thesis remark D.16).
///
/// # Errors
/// As [`dmls`].
///
/// # Panics
/// As [`dmls`].
pub fn dmls_singular<const D: usize>(
    points: &[Point<D>],
    graph: &Arc<Graph>,
    volumes: &[f64],
    h: f64,
    order: usize,
    edge_weight: impl Fn(usize, usize, f64) -> f64 + Sync,
) -> Result<VecCsr<D>> {
    check_smoothing_length(h)?;
    check_order(order, 1..=2, "singular DMLS")?;
    check_lengths(points, graph, volumes);
    let basis = Basis::<D>::without_constant(order);
    VecCsr::try_from_rows(graph.clone(), |i, columns, out| {
        if columns.is_empty() {
            return Ok(()); // a node without a gradient row stays without one
        }
        STENCIL.with_borrow_mut(|(roots, vandermonde, fit)| {
            let mut b = [0.0; MAX_BASIS];
            roots.clear();
            vandermonde.reset(basis.len());
            for &j in columns.iter().filter(|&&j| j as usize != i) {
                let y = scaled_offset(&points[i], &points[j as usize], h);
                basis.evaluate(&y, &mut b);
                let w = edge_weight(i, j as usize, norm(&y));
                vandermonde.push(w, &b[..basis.len()]);
                roots.push(w.max(0.0).sqrt());
            }
            let factor = factor(vandermonde, i, columns.len(), basis.len(), CONDITION_LIMIT)?;
            let k = columns
                .binary_search(&(i as u32))
                .map_err(|_| Error::MissingDiagonal { row: i })?;
            // A_ij = V_i w_ij (M⁻¹ b_j)_a / h = V_i √w_ij (A M⁻¹ e_a)_j / h over j ≠ i.
            let scale = volumes[i] / h;
            fit.resize(roots.len(), 0.0);
            for a in 0..D {
                factor.weighted_fit(&unit(a), fit);
                let (before, after) = out.split_at_mut(k);
                let others = before.iter_mut().chain(after[1..].iter_mut());
                for ((root, f), a_ij) in roots.iter().zip(fit.iter()).zip(others) {
                    a_ij[a] = scale * root * f;
                }
            }
            let sum: Point<D> = out[..k].iter().chain(&out[k + 1..]).sum();
            out[k] = -sum;
            Ok(())
        })
    })
}

/// The FMLS gradient `A_ij = V_i ∇φ_j^{MLS}(x_i)` of order `order` (1 or 2) with the kernel
/// profile `kernel` as weight.
///
/// # Errors
/// As [`dmls`].
///
/// # Panics
/// As [`dmls`].
pub fn fmls<const D: usize>(
    points: &[Point<D>],
    graph: &Arc<Graph>,
    volumes: &[f64],
    h: f64,
    order: usize,
    kernel: Kernel,
) -> Result<VecCsr<D>> {
    check_smoothing_length(h)?;
    check_order(order, 1..=2, "FMLS")?;
    check_lengths(points, graph, volumes);
    let basis = Basis::<D>::complete(order);
    let weight = Weight::Regular(kernel);
    VecCsr::try_from_rows(graph.clone(), |i, columns, out| {
        let neighbours: Vec<(usize, [f64; D])> = columns
            .iter()
            .map(|&j| {
                (
                    j as usize,
                    scaled_offset(&points[i], &points[j as usize], h),
                )
            })
            .collect();
        let mut values = vec![0.0; columns.len()];
        let mut diffuse = vec![Point::zeros(); columns.len()];
        mls_fit(
            &neighbours,
            h,
            basis,
            weight,
            (i, CONDITION_LIMIT),
            &mut values,
            Some((out, &mut diffuse)),
        )?;
        for a_ij in out.iter_mut() {
            *a_ij *= volumes[i];
        }
        Ok(())
    })
}

/// MLS shape functions and their gradients at `x`: the nodes `j` with `‖x_j − x‖ < h`, the
/// values `φ_j(x)`, the gradients `∇φ_j(x)` (Def. D.4; gradients as in FMLS) and the diffuse
/// (DMLS) derivatives `ψ_j(x) = w_j (M(x)⁻¹ b_j)_{1..D} / h` (D.13), the gradient of the
/// local fit with its weights frozen at `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeFunctions<const D: usize> {
    pub nodes: Vec<usize>,
    pub values: Vec<f64>,
    pub gradients: Vec<Point<D>>,
    pub diffuse_gradients: Vec<Point<D>>,
}

/// Evaluates the MLS reconstruction of order `order` (0 = Shepard, 1, 2) at any point `x`.
///
/// With a singular weight and `x` at a node `k`, the result is `φ_j = δ_jk` (the delta
/// property) with zero gradients, since the singular MLS gradient is not defined at nodes.
///
/// # Errors
/// [`Error::SingularMomentMatrix`] if the nodes near `x` cannot support the basis (the error's
/// node index is `usize::MAX` when `x` is not a node); [`Error::IllConditionedMoments`] above
/// [`CONDITION_LIMIT`] with a regular weight (with a singular weight only the rank is checked,
/// since near a node the condition grows while the fit tends to the delta property);
/// [`Error::InvalidLength`] for a bad `h`;
/// [`Error::Unsupported`] for an order above 2.
pub fn shape_functions<const D: usize>(
    cells: &CellList<D>,
    points: &[Point<D>],
    x: &Point<D>,
    h: f64,
    order: usize,
    weight: Weight,
) -> Result<ShapeFunctions<D>> {
    sample(cells, points, x, h, order, weight, true)
}

/// [`shape_functions`], with the gradients and diffuse gradients computed only if
/// `derivatives` (they are empty otherwise: the values cost a third of the whole fit).
pub(crate) fn sample<const D: usize>(
    cells: &CellList<D>,
    points: &[Point<D>],
    x: &Point<D>,
    h: f64,
    order: usize,
    weight: Weight,
    derivatives: bool,
) -> Result<ShapeFunctions<D>> {
    check_smoothing_length(h)?;
    check_order(order, 0..=2, "MLS reconstruction")?;
    // Room for a 3-D support, so that the push loop does not reallocate.
    let mut neighbours = Vec::with_capacity(64);
    cells.for_each_within(x, |j, _| {
        neighbours.push((j, scaled_offset(x, &points[j], h)))
    });
    neighbours.sort_unstable_by_key(|n| n.0);
    let nodes: Vec<usize> = neighbours.iter().map(|n| n.0).collect();
    if weight.is_singular() {
        if let Some(k) = neighbours.iter().position(|n| norm(&n.1) == 0.0) {
            let mut values = vec![0.0; nodes.len()];
            values[k] = 1.0;
            let zeros = vec![Point::zeros(); if derivatives { nodes.len() } else { 0 }];
            return Ok(ShapeFunctions {
                gradients: zeros.clone(),
                diffuse_gradients: zeros,
                nodes,
                values,
            });
        }
    }
    let mut values = vec![0.0; nodes.len()];
    let derivative_count = if derivatives { nodes.len() } else { 0 };
    let mut gradients = vec![Point::zeros(); derivative_count];
    let mut diffuse_gradients = vec![Point::zeros(); derivative_count];
    // Near a node a singular weight makes one row of the weighted Vandermonde matrix dominate:
    // κ grows without bound while the fit tends to the delta property, which the pivoted QR
    // resolves, so only the rank is checked there.
    let limit = if weight.is_singular() {
        f64::INFINITY
    } else {
        CONDITION_LIMIT
    };
    mls_fit(
        &neighbours,
        h,
        Basis::complete(order),
        weight,
        (usize::MAX, limit),
        &mut values,
        derivatives.then_some((&mut gradients[..], &mut diffuse_gradients[..])),
    )?;
    Ok(ShapeFunctions {
        nodes,
        values,
        gradients,
        diffuse_gradients,
    })
}

/// The MLS fit at a centre `c` with neighbours `(j, (x_j − c)/h)`: writes `φ_j(c)` and, if
/// asked, `∇φ_j(c)` and the diffuse derivatives `ψ_j(c)`. `node` names the centre in errors,
/// `limit` is the condition limit of the local problem.
fn mls_fit<const D: usize>(
    neighbours: &[(usize, [f64; D])],
    h: f64,
    basis: Basis<D>,
    weight: Weight,
    (node, limit): (usize, f64),
    values: &mut [f64],
    gradients: Option<(&mut [Point<D>], &mut [Point<D>])>,
) -> Result<()> {
    let m = basis.len();
    let n = neighbours.len();
    STENCIL.with_borrow_mut(|(roots, vandermonde, fit)| {
        let mut b = [0.0; MAX_BASIS];
        roots.clear();
        vandermonde.reset(m);
        for (_, y) in neighbours {
            basis.evaluate(y, &mut b);
            let w = weight.value(norm(y));
            vandermonde.push(w, &b[..m]);
            roots.push(w.max(0.0).sqrt());
        }
        let lsq = factor(vandermonde, node, n, m, limit)?;
        // φ_j = w_j b_j·u = √w_j (A M⁻¹ e_0)_j.
        fit.resize(n, 0.0);
        lsq.weighted_fit(&unit(0), fit);
        for ((root, f), value) in roots.iter().zip(fit.iter()).zip(values.iter_mut()) {
            *value = root * f;
        }
        let Some((gradients, diffuse)) = gradients else {
            return Ok(());
        };
        let u = lsq.inverse_column(0);
        // ∂_α w_k at the centre: w(‖x_k − x‖/h) differentiated in x gives −w'(q) y_k/(q h).
        let weight_gradient = |y: &[f64; D]| -> Point<D> {
            let q = norm(y);
            if q == 0.0 {
                Point::zeros()
            } else {
                Point::from_fn(|a, _| -weight.derivative(q) * y[a] / (q * h))
            }
        };
        let mut g = [[0.0; MAX_BASIS]; D];
        for (_, y) in neighbours {
            basis.evaluate(y, &mut b);
            let bu = dot(&u, &b, m);
            let dw = weight_gradient(y);
            for a in 0..D {
                for r in 0..m {
                    g[a][r] += dw[a] * b[r] * bu;
                }
            }
        }
        // ψ_j = w_j (M⁻¹ b_j)_lin / h and w_j b_j·M⁻¹ g_α, both as √w_j (A M⁻¹ c)_j.
        let start = basis.linear_start();
        for k in 0..n {
            let dw = weight_gradient(&neighbours[k].1);
            basis.evaluate(&neighbours[k].1, &mut b);
            gradients[k] = dw * dot(&u, &b, m);
        }
        for a in 0..D {
            lsq.weighted_fit(&unit(start + a), fit);
            for k in 0..n {
                diffuse[k][a] = roots[k] * fit[k] / h;
                gradients[k][a] += diffuse[k][a];
            }
            lsq.weighted_fit(&g[a], fit);
            for k in 0..n {
                gradients[k][a] -= roots[k] * fit[k];
            }
        }
        Ok(())
    })
}

#[inline]
fn dot(a: &[f64; MAX_BASIS], b: &[f64; MAX_BASIS], m: usize) -> f64 {
    (0..m).map(|k| a[k] * b[k]).sum()
}

/// Factors a stencil's weighted Vandermonde matrix, naming the node in the errors.
fn factor(
    vandermonde: &mut WeightedVandermonde,
    node: usize,
    neighbours: usize,
    basis_size: usize,
    limit: f64,
) -> Result<LeastSquaresFactor<'_>> {
    vandermonde.factor_with_limit(limit).map_err(|failure| match failure {
        FactorFailure::RankDeficient => Error::SingularMomentMatrix {
            node,
            neighbours,
            basis_size,
        },
        FactorFailure::IllConditioned(condition) => Error::IllConditionedMoments {
            node,
            neighbours,
            basis_size,
            condition,
            limit,
        },
    })
}

/// The worst local condition number of a least-squares gradient construction and its node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalCondition {
    /// The node of the worst stencil.
    pub node: usize,
    /// Its condition number `κ_F` (see [`super::basis`]).
    pub condition: f64,
}

/// The largest local condition number `κ_F` of the weighted least-squares problems that
/// [`dmls`] (regular or singular weight) and [`fmls`] (with `Weight::Regular(kernel)`) solve on
/// `graph`, computed without the limit; ties go to the lowest node.
///
/// # Errors
/// [`Error::InvalidLength`], [`Error::Unsupported`] for an order other than 1 or 2, and
/// [`Error::SingularMomentMatrix`] for a rank-deficient stencil.
///
/// # Panics
/// If the lengths of `points` and `graph` disagree.
pub fn max_local_condition<const D: usize>(
    points: &[Point<D>],
    graph: &Graph,
    h: f64,
    order: usize,
    weight: Weight,
) -> Result<LocalCondition> {
    use rayon::prelude::*;
    check_smoothing_length(h)?;
    check_order(order, 1..=2, "a least-squares gradient")?;
    assert_eq!(points.len(), graph.n_rows(), "one graph row per node");
    let basis = if weight.is_singular() {
        Basis::<D>::without_constant(order)
    } else {
        Basis::<D>::complete(order)
    };
    let m = basis.len();
    let conditions: Vec<Result<f64>> = (0..points.len())
        .into_par_iter()
        .map(|i| {
            let columns = graph.row(i);
            STENCIL.with_borrow_mut(|(_, vandermonde, _)| {
                vandermonde.reset(m);
                let mut b = [0.0; MAX_BASIS];
                for &j in columns {
                    if weight.is_singular() && j as usize == i {
                        continue;
                    }
                    let y = scaled_offset(&points[i], &points[j as usize], h);
                    basis.evaluate(&y, &mut b);
                    vandermonde.push(weight.value(norm(&y)), &b[..m]);
                }
                factor(vandermonde, i, columns.len(), m, f64::INFINITY).map(|f| f.condition())
            })
        })
        .collect();
    let mut worst = LocalCondition {
        node: 0,
        condition: 0.0,
    };
    for (node, condition) in conditions.into_iter().enumerate() {
        let condition = condition?;
        if condition > worst.condition {
            worst = LocalCondition { node, condition };
        }
    }
    Ok(worst)
}

fn check_order(order: usize, allowed: std::ops::RangeInclusive<usize>, what: &str) -> Result<()> {
    if allowed.contains(&order) {
        Ok(())
    } else {
        Err(Error::Unsupported(format!(
            "{what} is defined for orders {}..={}, not {order}",
            allowed.start(),
            allowed.end()
        )))
    }
}
