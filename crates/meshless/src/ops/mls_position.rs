//! Derivatives of the linear MLS shape functions with respect to the node positions, at a
//! fixed evaluation point (needed by the volume-based SFEM operators, thesis eq. 3.86, which
//! gives no formula; derived in digest ch4 §(e) \[INF\]).
//!
//! Fix `x`. With `p_k = (1, (x_k − x)/h)`, `w_k = W(‖x_k − x‖/h)`,
//! `w'_{k,a} = ∂w_k/∂x_{k,a}`, `M = Σ_k w_k p_k p_kᵀ` and `q = M⁻¹ e_0`, the shape functions are
//! `φ_i = w_i q·p_i`, and differentiating `w_i`, `p_i` and `M⁻¹` (`∂M⁻¹ = −M⁻¹ ∂M M⁻¹`) gives
//!
//! `∂φ_i/∂x_{j,a} = −w_i [w'_{j,a}(q·p_j)(p_jᵀM⁻¹p_i) + (w_j/h)(q_{1+a}(p_jᵀM⁻¹p_i)
//! + (q·p_j)(M⁻¹p_i)_{1+a})] + δ_ij [w'_{i,a}(q·p_i) + (w_i/h) q_{1+a}]`.
//!
//! The off-diagonal part is a product of two short vectors, `L_i·R_{j,a}` with
//! `L_i = −w_i M⁻¹ p_i` and `R_{j,a} = p_j (w'_{j,a}(q·p_j) + (w_j/h) q_{1+a})
//! + (w_j/h)(q·p_j) e_{1+a}`, which is how [`PositionDerivatives`] stores it: an operator that
//! sums these derivatives over many evaluation points assembles a sparse product instead of
//! `n²` entries per point.
//!
//! Identities (tested): `Σ_i ∂φ_i/∂x_j = 0` (partition of unity), `Σ_i (∂φ_i/∂x_{j,a}) x_i +
//! φ_j e_a = 0` (linear reproduction) and `Σ_j ∂φ_i/∂x_j = −∇_x φ_i` (translation invariance).
//!
//! The moment matrix is at most `4 × 4` (`D ≤ 3`); it is inverted explicitly, padded with the
//! identity to a fixed `4 × 4` so that nothing is allocated per point.

use crate::kernel::Weight;
use crate::neighbors::{check_smoothing_length, CellList};
use crate::{Error, Point, Result};
use nalgebra::{Matrix4, Vector4};

/// The linear MLS shape functions at a point `x` and their derivatives with respect to the
/// positions of the nodes in the support (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct PositionDerivatives<const D: usize> {
    /// The nodes `j` with `‖x_j − x‖ < h`, ascending.
    pub nodes: Vec<usize>,
    /// `φ_j(x)`, in the order of `nodes`.
    pub values: Vec<f64>,
    /// `L_k = −w_k M⁻¹ p_k` (components `0..=D`).
    pub left: Vec<Vector4<f64>>,
    /// `R_{k,a}` (components `0..=D`), one per direction `a`.
    pub right: Vec<[Vector4<f64>; D]>,
    /// The diagonal part `w'_{k,a}(q·p_k) + (w_k/h) q_{1+a}`.
    pub diagonal: Vec<Point<D>>,
}

impl<const D: usize> PositionDerivatives<D> {
    /// `∂φ_{nodes[i]}(x)/∂x_{nodes[j]}` (local indices into `nodes`).
    pub fn derivative(&self, i: usize, j: usize) -> Point<D> {
        let mut d = Point::from_fn(|a, _| self.left[i].dot(&self.right[j][a]));
        if i == j {
            d += self.diagonal[i];
        }
        d
    }
}

/// The linear MLS shape functions at `x` (support radius `h`, weight `weight`) with their
/// derivatives with respect to the node positions.
///
/// # Errors
/// [`Error::InvalidLength`] for a bad `h`; [`Error::Unsupported`] for a singular weight (the
/// derivative is not defined at nodes) or `D > 3`; [`Error::SingularMomentMatrix`] (node index
/// `usize::MAX`) if the nodes near `x` cannot support the linear basis.
pub fn position_derivatives<const D: usize>(
    cells: &CellList<D>,
    points: &[Point<D>],
    x: &Point<D>,
    h: f64,
    weight: Weight,
) -> Result<PositionDerivatives<D>> {
    check_smoothing_length(h)?;
    if weight.is_singular() || D > 3 {
        return Err(Error::Unsupported(format!(
            "node-position derivatives of MLS need a regular weight and D ≤ 3 (D = {D})"
        )));
    }
    let mut nodes = Vec::new();
    cells.for_each_within(x, |j, _| nodes.push(j));
    nodes.sort_unstable();
    let n = nodes.len();
    let mut p = Vec::with_capacity(n);
    let mut w = Vec::with_capacity(n);
    let mut dw = Vec::with_capacity(n);
    // The padding block of M is the identity, so M⁻¹ has the identity there too.
    let mut m = Matrix4::<f64>::zeros();
    for k in D + 1..4 {
        m[(k, k)] = 1.0;
    }
    for &j in &nodes {
        let y: Point<D> = (points[j] - x) / h;
        let r = y.norm();
        let mut pk = Vector4::zeros();
        pk[0] = 1.0;
        for a in 0..D {
            pk[1 + a] = y[a];
        }
        let wk = weight.value(r);
        // ∂w_k/∂x_{k,a} = W'(r) y_a / (r h).
        let dwk: Point<D> = if r == 0.0 {
            Point::zeros()
        } else {
            y * (weight.derivative(r) / (r * h))
        };
        m += pk * pk.transpose() * wk;
        p.push(pk);
        w.push(wk);
        dw.push(dwk);
    }
    let singular = || Error::SingularMomentMatrix {
        node: usize::MAX,
        neighbours: n,
        basis_size: D + 1,
    };
    if n < D + 1 {
        return Err(singular());
    }
    let inverse = m.try_inverse().ok_or_else(singular)?;
    if !inverse.iter().all(|v| v.is_finite()) {
        return Err(singular());
    }
    let q = inverse.column(0).into_owned();
    let mut values = Vec::with_capacity(n);
    let mut left = Vec::with_capacity(n);
    let mut right = Vec::with_capacity(n);
    let mut diagonal = Vec::with_capacity(n);
    for k in 0..n {
        let qp = q.dot(&p[k]);
        values.push(w[k] * qp);
        left.push(-(inverse * p[k]) * w[k]);
        right.push(std::array::from_fn(|a| {
            let mut r = p[k] * (dw[k][a] * qp + w[k] / h * q[1 + a]);
            r[1 + a] += w[k] / h * qp;
            r
        }));
        diagonal.push(Point::from_fn(|a, _| dw[k][a] * qp + w[k] / h * q[1 + a]));
    }
    Ok(PositionDerivatives {
        nodes,
        values,
        left,
        right,
        diagonal,
    })
}
