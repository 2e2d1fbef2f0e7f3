//! Monomial bases in shifted, scaled coordinates `y = (x − c)/h`, and the small dense Cholesky
//! factorisation of their moment matrices `M = Σ_j w_j b(y_j) b(y_j)ᵀ`.
//!
//! Scaling by `h` keeps `M` of order one whatever the node spacing (digest App. D advice), so a
//! fixed relative pivot tolerance separates singular stencils from merely irregular ones.

/// Largest basis handled: quadratics in three dimensions.
pub const MAX_BASIS: usize = 10;

/// Relative pivot below which a moment matrix is declared singular.
const PIVOT_TOLERANCE: f64 = 1e-12;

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

/// A symmetric positive (semi-)definite matrix of size at most [`MAX_BASIS`], accumulated from
/// weighted outer products and factored in place by Cholesky.
#[derive(Debug, Clone)]
pub struct MomentMatrix {
    size: usize,
    entries: [f64; MAX_BASIS * MAX_BASIS],
}

impl MomentMatrix {
    /// The zero matrix of the given size.
    pub fn zeros(size: usize) -> Self {
        debug_assert!(size <= MAX_BASIS);
        MomentMatrix {
            size,
            entries: [0.0; MAX_BASIS * MAX_BASIS],
        }
    }

    /// Adds `w b bᵀ` (lower triangle only).
    #[inline]
    pub fn add_outer(&mut self, w: f64, b: &[f64]) {
        let m = self.size;
        for r in 0..m {
            let wb = w * b[r];
            for (c, bc) in b[..=r].iter().enumerate() {
                self.entries[r * MAX_BASIS + c] += wb * bc;
            }
        }
    }

    /// Factors `M = L Lᵀ` in place; `None` if a pivot falls below the tolerance relative to
    /// its own diagonal entry (a test invariant under diagonal scaling, so one huge weight, as
    /// near a node with a singular weight, does not hide or fake a singularity).
    pub fn factor(mut self) -> Option<Cholesky> {
        let m = self.size;
        for c in 0..m {
            let diagonal = self.entries[c * MAX_BASIS + c];
            if !(diagonal > 0.0 && diagonal.is_finite()) {
                return None;
            }
            let mut d = diagonal;
            for k in 0..c {
                d -= self.entries[c * MAX_BASIS + k].powi(2);
            }
            if d <= PIVOT_TOLERANCE * diagonal {
                return None;
            }
            let d = d.sqrt();
            self.entries[c * MAX_BASIS + c] = d;
            for r in c + 1..m {
                let mut s = self.entries[r * MAX_BASIS + c];
                for k in 0..c {
                    s -= self.entries[r * MAX_BASIS + k] * self.entries[c * MAX_BASIS + k];
                }
                self.entries[r * MAX_BASIS + c] = s / d;
            }
        }
        Some(Cholesky { factor: self })
    }
}

/// The Cholesky factor of a [`MomentMatrix`].
#[derive(Debug, Clone)]
pub struct Cholesky {
    factor: MomentMatrix,
}

impl Cholesky {
    /// Solves `M x = rhs` in place.
    pub fn solve(&self, rhs: &mut [f64]) {
        let (m, l) = (self.factor.size, &self.factor.entries);
        for r in 0..m {
            let mut s = rhs[r];
            for k in 0..r {
                s -= l[r * MAX_BASIS + k] * rhs[k];
            }
            rhs[r] = s / l[r * MAX_BASIS + r];
        }
        for r in (0..m).rev() {
            let mut s = rhs[r];
            for k in r + 1..m {
                s -= l[k * MAX_BASIS + r] * rhs[k];
            }
            rhs[r] = s / l[r * MAX_BASIS + r];
        }
    }

    /// Column `k` of `M⁻¹`.
    pub fn inverse_column(&self, k: usize) -> [f64; MAX_BASIS] {
        let mut e = [0.0; MAX_BASIS];
        e[k] = 1.0;
        self.solve(&mut e[..self.factor.size]);
        e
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
    fn cholesky_solves_and_detects_singularity() {
        let basis = Basis::<2>::complete(1);
        let mut m = MomentMatrix::zeros(3);
        let mut b = [0.0; MAX_BASIS];
        for y in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.7]] {
            basis.evaluate(&y, &mut b);
            m.add_outer(0.7, &b[..3]);
        }
        let dense = {
            let mut d = nalgebra::Matrix3::zeros();
            for y in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.7]] {
                let v = nalgebra::Vector3::new(1.0, y[0], y[1]);
                d += v * v.transpose() * 0.7;
            }
            d
        };
        let c = m.factor().unwrap();
        let mut x = [1.0, 2.0, 3.0];
        c.solve(&mut x);
        let back = dense * nalgebra::Vector3::from(x);
        assert!((back - nalgebra::Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-13);
        // Collinear nodes cannot support a linear basis.
        let mut m = MomentMatrix::zeros(3);
        for y in [[0.0, 0.0], [1.0, 1.0], [0.3, 0.3]] {
            basis.evaluate(&y, &mut b);
            m.add_outer(1.0, &b[..3]);
        }
        assert!(m.factor().is_none());
    }
}
