//! Monomial bases in shifted, scaled coordinates `y = (x − c)/h`, and the rank-revealing
//! factorisation of the weighted least-squares problems built on them.
//!
//! A local fit minimises `Σ_j w_j (b(y_j)·a − f_j)²`; its normal matrix is the moment matrix
//! `M = Σ_j w_j b_j b_jᵀ = AᵀA` with the weighted Vandermonde matrix `A_jk = √w_j b_k(y_j)`.
//! Scaling by `h` keeps `A` of order one whatever the node spacing (digest App. D advice).
//! Instead of the Cholesky factor of `M`, whose condition number is `κ(A)²`, the fits use a
//! Householder QR factorisation with column pivoting of `A` after equilibrating its columns,
//! `A S P = Q R` (`S` the inverse column norms, `P` the pivoting): `M⁻¹ = S P R⁻¹ R⁻ᵀ Pᵀ S`
//! loses digits in proportion to `κ(A)`, not `κ(A)²`, and the pivots reveal the rank.
//!
//! The local condition number reported and checked is `κ_F(A) = ‖A‖_F ‖A⁺‖_F`, the Frobenius
//! condition number of the weighted Vandermonde matrix (`κ₂ ≤ κ_F ≤ m κ₂`, and `κ(M) = κ₂²`);
//! the scaled basis makes it independent of the node spacing, and it does not depend on the
//! scale of the weights.

/// Largest basis handled: quadratics in three dimensions.
pub const MAX_BASIS: usize = 10;

/// Relative pivot (the norm of a unit column's component outside the span of the previous
/// pivot columns) below which the weighted Vandermonde matrix counts as rank deficient
/// ([`crate::Error::SingularMomentMatrix`]); between it and `1 / CONDITION_LIMIT` a stencil is
/// of full rank but ill-conditioned.
const PIVOT_TOLERANCE: f64 = 1e-12;

/// Local condition number `κ_F(A)` above which a stencil is refused
/// ([`crate::Error::IllConditionedMoments`]): the fit's relative accuracy is about
/// `κ_F · 2.2e-16`, so it keeps at least about eight digits below the limit. The former
/// Cholesky factorisation accepted `κ(M) = κ(A)²` up to about `1e12`, i.e. `κ(A) ≈ 1e6`:
/// everything it accepted is still accepted, and computed with about `κ(A)` times less error.
pub const CONDITION_LIMIT: f64 = 1e8;

/// Monomials of `y ∈ R^D` of degree `min_degree..=order`, ordered by degree: `1`, then `y_a`,
/// then `y_a y_b` (`a ≤ b`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Basis<const D: usize> {
    order: usize,
    with_constant: bool,
}

impl<const D: usize> Basis<D> {
    /// Monomials of degree `0..=order` (regular least squares).
    ///
    /// # Panics
    /// If `order > 2`.
    pub fn complete(order: usize) -> Self {
        assert!(order <= 2, "bases up to order 2 are implemented");
        Basis {
            order,
            with_constant: true,
        }
    }

    /// Monomials of degree `1..=order`, for fits of `f_j − f_i` that interpolate at the centre
    /// (singular weights).
    ///
    /// # Panics
    /// If `order` is not 1 or 2.
    pub fn without_constant(order: usize) -> Self {
        assert!(
            (1..=2).contains(&order),
            "singular-weight bases have order 1 or 2"
        );
        Basis {
            order,
            with_constant: false,
        }
    }

    /// Number of monomials.
    pub fn len(&self) -> usize {
        let quadratic = if self.order >= 2 { D * (D + 1) / 2 } else { 0 };
        let linear = if self.order >= 1 { D } else { 0 };
        usize::from(self.with_constant) + linear + quadratic
    }

    /// Whether the basis is empty (never, for a valid order).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of the first linear monomial `y_0` (`y_a` is at `linear_start() + a`).
    pub fn linear_start(&self) -> usize {
        usize::from(self.with_constant)
    }

    /// Writes the monomials at `y` into `out[..len]`.
    pub fn evaluate(&self, y: &[f64; D], out: &mut [f64]) {
        let mut k = 0;
        if self.with_constant {
            out[0] = 1.0;
            k = 1;
        }
        if self.order >= 1 {
            out[k..k + D].copy_from_slice(y);
            k += D;
        }
        if self.order >= 2 {
            for a in 0..D {
                for b in a..D {
                    out[k] = y[a] * y[b];
                    k += 1;
                }
            }
        }
    }
}

/// Why a weighted Vandermonde matrix could not be factored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FactorFailure {
    /// Fewer rows than columns, a zero column, a negative or non-finite weight, or a pivot
    /// below the tolerance: the stencil cannot support the basis.
    RankDeficient,
    /// Full rank but `κ_F` above [`CONDITION_LIMIT`].
    IllConditioned(f64),
}

/// The rows `√w_j b(y_j)` of a weighted Vandermonde matrix with at most [`MAX_BASIS`] columns.
#[derive(Debug, Clone, Default)]
pub struct WeightedVandermonde {
    size: usize,
    rows: Vec<[f64; MAX_BASIS]>,
    valid: bool,
}

impl WeightedVandermonde {
    /// Empties the matrix and sets its number of columns, keeping the allocation.
    pub fn reset(&mut self, size: usize) {
        debug_assert!(size <= MAX_BASIS);
        self.size = size;
        self.rows.clear();
        self.valid = true;
    }

    /// Appends the row `√w b` (a negative or non-finite weight makes the matrix rank
    /// deficient). Row `j` of the matrix is the `j`-th row pushed.
    #[inline]
    pub fn push(&mut self, w: f64, b: &[f64]) {
        if !(w >= 0.0 && w.is_finite()) {
            self.valid = false;
        }
        let root = w.max(0.0).sqrt();
        let mut row = [0.0; MAX_BASIS];
        for (r, bk) in row.iter_mut().zip(&b[..self.size]) {
            *r = root * bk;
        }
        self.rows.push(row);
    }

    /// Factors the matrix by Householder QR with column pivoting after equilibrating the
    /// columns, and computes `κ_F`. The rows are overwritten.
    ///
    /// # Errors
    /// [`FactorFailure::RankDeficient`] or [`FactorFailure::IllConditioned`] with `κ_F` above
    /// [`CONDITION_LIMIT`].
    pub fn factor(&mut self) -> Result<LeastSquaresFactor<'_>, FactorFailure> {
        self.factor_with_limit(CONDITION_LIMIT)
    }

    /// As [`WeightedVandermonde::factor`] with another condition limit (`f64::INFINITY`
    /// checks the rank only).
    ///
    /// # Errors
    /// As [`WeightedVandermonde::factor`].
    pub fn factor_with_limit(
        &mut self,
        limit: f64,
    ) -> Result<LeastSquaresFactor<'_>, FactorFailure> {
        let m = self.size;
        let n = self.rows.len();
        if !self.valid || n < m {
            return Err(FactorFailure::RankDeficient);
        }
        let a = &mut self.rows;
        let mut scale = [0.0; MAX_BASIS];
        for (c, s) in scale.iter_mut().enumerate().take(m) {
            let norm = a.iter().map(|row| row[c] * row[c]).sum::<f64>().sqrt();
            if !(norm > 0.0 && norm.is_finite()) {
                return Err(FactorFailure::RankDeficient);
            }
            *s = 1.0 / norm;
            for row in a.iter_mut() {
                row[c] *= *s;
            }
        }
        let mut permutation = [0usize; MAX_BASIS];
        for (k, p) in permutation.iter_mut().enumerate() {
            *p = k;
        }
        let mut r = [0.0; MAX_BASIS * MAX_BASIS];
        let mut beta = [0.0; MAX_BASIS];
        for k in 0..m {
            // Pivot: the column with the largest norm in rows k.. (its part outside the span of
            // the previous pivot columns; the columns have unit norm, so this is relative).
            let (mut pivot, mut best) = (k, -1.0);
            for c in k..m {
                let norm2: f64 = a[k..].iter().map(|row| row[c] * row[c]).sum();
                if norm2 > best {
                    (pivot, best) = (c, norm2);
                }
            }
            let norm = best.sqrt();
            if norm.is_nan() || norm <= PIVOT_TOLERANCE {
                return Err(FactorFailure::RankDeficient);
            }
            if pivot != k {
                permutation.swap(k, pivot);
                scale.swap(k, pivot);
                for row in a.iter_mut() {
                    row.swap(k, pivot);
                }
                for row in 0..k {
                    r.swap(row * MAX_BASIS + k, row * MAX_BASIS + pivot);
                }
            }
            // Householder reflector I − β v vᵀ mapping a[k.., k] to (alpha, 0, …); v is kept
            // in column k of rows k.. (R is stored apart), so that Q can be applied later.
            let x0 = a[k][k];
            let alpha = if x0 >= 0.0 { -norm } else { norm };
            a[k][k] -= alpha;
            let vv: f64 = a[k..].iter().map(|row| row[k] * row[k]).sum();
            beta[k] = 2.0 / vv;
            r[k * MAX_BASIS + k] = alpha;
            for c in k + 1..m {
                let dot: f64 = a[k..].iter().map(|row| row[k] * row[c]).sum();
                let tau = beta[k] * dot;
                for row in a[k..].iter_mut() {
                    row[c] -= tau * row[k];
                }
                r[k * MAX_BASIS + c] = a[k][c];
            }
        }
        let factor = LeastSquaresFactor {
            size: m,
            r,
            scale,
            permutation,
            reflectors: &self.rows,
            beta,
        };
        let condition = factor.condition();
        if condition.is_nan() || condition > limit {
            return Err(FactorFailure::IllConditioned(condition));
        }
        Ok(factor)
    }
}

/// The factor `A S P = Q R` of a weighted Vandermonde matrix, which solves with the moment
/// matrix `M = AᵀA` without forming it, and applies `A M⁻¹ = Q R⁻ᵀ Pᵀ S` through `Q`.
#[derive(Debug, Clone)]
pub struct LeastSquaresFactor<'a> {
    size: usize,
    /// `R`, upper triangular, row-major with stride [`MAX_BASIS`].
    r: [f64; MAX_BASIS * MAX_BASIS],
    /// `scale[k]`: the inverse norm of the original column `permutation[k]`.
    scale: [f64; MAX_BASIS],
    permutation: [usize; MAX_BASIS],
    /// The Householder vectors: `v_k` in column `k` of rows `k..`.
    reflectors: &'a [[f64; MAX_BASIS]],
    beta: [f64; MAX_BASIS],
}

impl LeastSquaresFactor<'_> {
    /// `out_j = (A M⁻¹ c)_j` for every row `j`: the weighted fit `√w_j b_jᵀ M⁻¹ c`, computed
    /// as `Q R⁻ᵀ Pᵀ S c` so that its error grows with `κ(A)`, not `κ(M) = κ(A)²`.
    ///
    /// # Panics
    /// If `out` is shorter than the number of rows.
    pub fn weighted_fit(&self, c: &[f64], out: &mut [f64]) {
        let (m, r) = (self.size, &self.r);
        let n = self.reflectors.len();
        let out = &mut out[..n];
        let mut z = [0.0; MAX_BASIS];
        for k in 0..m {
            z[k] = c[self.permutation[k]] * self.scale[k];
        }
        for k in 0..m {
            let mut s = z[k];
            for i in 0..k {
                s -= r[i * MAX_BASIS + k] * z[i];
            }
            z[k] = s / r[k * MAX_BASIS + k];
        }
        out.fill(0.0);
        out[..m].copy_from_slice(&z[..m]);
        // Q (z; 0) = H_0 H_1 ⋯ H_{m−1} (z; 0).
        for k in (0..m).rev() {
            let v = &self.reflectors[k..];
            let dot: f64 = v.iter().zip(&out[k..]).map(|(row, x)| row[k] * x).sum();
            let tau = self.beta[k] * dot;
            for (row, x) in v.iter().zip(out[k..].iter_mut()) {
                *x -= tau * row[k];
            }
        }
    }

    /// Solves `M x = rhs` in place: `x = S P R⁻¹ R⁻ᵀ Pᵀ S rhs`.
    pub fn solve(&self, rhs: &mut [f64]) {
        let (m, r) = (self.size, &self.r);
        let mut z = [0.0; MAX_BASIS];
        for k in 0..m {
            z[k] = rhs[self.permutation[k]] * self.scale[k];
        }
        // Rᵀ u = z (forward), then R v = u (backward).
        for k in 0..m {
            let mut s = z[k];
            for i in 0..k {
                s -= r[i * MAX_BASIS + k] * z[i];
            }
            z[k] = s / r[k * MAX_BASIS + k];
        }
        for k in (0..m).rev() {
            let mut s = z[k];
            for c in k + 1..m {
                s -= r[k * MAX_BASIS + c] * z[c];
            }
            z[k] = s / r[k * MAX_BASIS + k];
        }
        for k in 0..m {
            rhs[self.permutation[k]] = z[k] * self.scale[k];
        }
    }

    /// Column `k` of `M⁻¹`.
    pub fn inverse_column(&self, k: usize) -> [f64; MAX_BASIS] {
        let mut e = [0.0; MAX_BASIS];
        e[k] = 1.0;
        self.solve(&mut e[..self.size]);
        e
    }

    /// `κ_F(A) = ‖A‖_F ‖A⁺‖_F` of the weighted Vandermonde matrix itself (not equilibrated:
    /// the basis is already scaled by `h`, and a column that is small because the nodes
    /// barely span a direction is exactly the degeneracy to measure). With `A = Q R Pᵀ S⁻¹`,
    /// `‖A‖_F = ‖R S⁻¹‖_F` and `‖A⁺‖_F = ‖S R⁻¹‖_F` (`S` in pivot order).
    pub fn condition(&self) -> f64 {
        let (m, r) = (self.size, &self.r);
        let mut norm_a = 0.0;
        let mut norm_pseudo_inverse = 0.0;
        let mut inverse = [[0.0; MAX_BASIS]; MAX_BASIS];
        // Column c of R⁻¹ by back substitution of e_c.
        for c in 0..m {
            let x = &mut inverse[c];
            for k in (0..=c).rev() {
                let mut s = if k == c { 1.0 } else { 0.0 };
                for j in k + 1..=c {
                    s -= r[k * MAX_BASIS + j] * x[j];
                }
                x[k] = s / r[k * MAX_BASIS + k];
            }
            let column: f64 = (0..=c).map(|k| r[k * MAX_BASIS + c].powi(2)).sum();
            norm_a += column / (self.scale[c] * self.scale[c]);
        }
        for (k, scale) in self.scale.iter().enumerate().take(m) {
            let row: f64 = inverse[k..m].iter().map(|column| column[k].powi(2)).sum();
            norm_pseudo_inverse += row * scale * scale;
        }
        (norm_a * norm_pseudo_inverse).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_sizes() {
        assert_eq!(Basis::<2>::complete(1).len(), 3);
        assert_eq!(Basis::<2>::complete(2).len(), 6);
        assert_eq!(Basis::<3>::complete(2).len(), 10);
        assert_eq!(Basis::<3>::without_constant(1).len(), 3);
        assert_eq!(Basis::<2>::complete(0).len(), 1);
    }

    #[test]
    fn qr_solves_with_the_moment_matrix_and_detects_singularity() {
        let basis = Basis::<2>::complete(1);
        let mut a = WeightedVandermonde::default();
        a.reset(3);
        let mut b = [0.0; MAX_BASIS];
        let nodes = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.7]];
        for y in nodes {
            basis.evaluate(&y, &mut b);
            a.push(0.7, &b[..3]);
        }
        let dense = {
            let mut d = nalgebra::Matrix3::zeros();
            for y in nodes {
                let v = nalgebra::Vector3::new(1.0, y[0], y[1]);
                d += v * v.transpose() * 0.7;
            }
            d
        };
        let f = a.factor().unwrap();
        let mut x = [1.0, 2.0, 3.0];
        f.solve(&mut x);
        let back = dense * nalgebra::Vector3::from(x);
        assert!((back - nalgebra::Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-13);
        // A M⁻¹ c through Q equals √w_j b_jᵀ (M⁻¹ c).
        let mut fit = [0.0; 4];
        f.weighted_fit(&[1.0, 2.0, 3.0], &mut fit);
        for (j, y) in nodes.iter().enumerate() {
            let expected = 0.7f64.sqrt() * (x[0] + y[0] * x[1] + y[1] * x[2]);
            assert!(
                (fit[j] - expected).abs() < 1e-13,
                "{j}: {} vs {expected}",
                fit[j]
            );
        }
        // κ_F against nalgebra's singular values of A (κ₂ ≤ κ_F ≤ 3 κ₂).
        let mut dense_a = nalgebra::DMatrix::<f64>::zeros(4, 3);
        for (j, y) in nodes.iter().enumerate() {
            let row = nalgebra::RowVector3::new(1.0, y[0], y[1]) * 0.7f64.sqrt();
            dense_a.set_row(j, &row);
        }
        let sv = dense_a.singular_values();
        let kappa2 = sv.max() / sv.min();
        assert!(f.condition() >= kappa2 * (1.0 - 1e-12) && f.condition() <= 3.0 * kappa2);
        // Collinear nodes cannot support a linear basis.
        a.reset(3);
        for y in [[0.0, 0.0], [1.0, 1.0], [0.3, 0.3]] {
            basis.evaluate(&y, &mut b);
            a.push(1.0, &b[..3]);
        }
        assert_eq!(a.factor().unwrap_err(), FactorFailure::RankDeficient);
        // Too few rows, or a negative weight.
        a.reset(3);
        a.push(1.0, &[1.0, 0.0, 0.0]);
        assert_eq!(a.factor().unwrap_err(), FactorFailure::RankDeficient);
        a.reset(1);
        a.push(-1.0, &[1.0]);
        assert_eq!(a.factor().unwrap_err(), FactorFailure::RankDeficient);
        // Nearly collinear nodes: full rank, but κ above the limit.
        a.reset(3);
        for y in [[0.0, 0.0], [1.0, 1.0], [0.5, 0.5 + 1e-9]] {
            basis.evaluate(&y, &mut b);
            a.push(1.0, &b[..3]);
        }
        assert!(
            matches!(a.factor().unwrap_err(), FactorFailure::IllConditioned(k) if k > CONDITION_LIMIT)
        );
    }
}
