//! Scalars the geometry recursion runs on: `f64`, and forward-mode dual numbers that carry the
//! derivatives with respect to one vertex position (§2.6 of the digest recommends forward-mode
//! differentiation through the recursion of Prop. 1.13 for arbitrary `d ≤ n`).

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// A field the geometry recursion can run on.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// The constant `value` (zero derivative).
    fn constant(value: f64) -> Self;
    /// The real part.
    fn value(self) -> f64;
}

impl Real for f64 {
    #[inline]
    fn constant(value: f64) -> Self {
        value
    }
    #[inline]
    fn value(self) -> f64 {
        self
    }
}

/// A dual number `a + Σ_k b_k ε_k` with `ε_k ε_l = 0`: the value and its gradient with respect
/// to `K` seeded variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const K: usize> {
    /// The value.
    pub value: f64,
    /// The derivatives with respect to the seeded variables.
    pub gradient: [f64; K],
}

impl<const K: usize> Dual<K> {
    /// The variable number `index` with value `value` (gradient `e_index`).
    pub fn variable(value: f64, index: usize) -> Self {
        let mut gradient = [0.0; K];
        gradient[index] = 1.0;
        Self { value, gradient }
    }
}

impl<const K: usize> Add for Dual<K> {
    type Output = Self;
    #[inline]
    fn add(mut self, rhs: Self) -> Self {
        self += rhs;
        self
    }
}

impl<const K: usize> AddAssign for Dual<K> {
    #[inline]
    fn add_assign(&mut self, rhs: Self) {
        self.value += rhs.value;
        for (g, r) in self.gradient.iter_mut().zip(rhs.gradient) {
            *g += r;
        }
    }
}

impl<const K: usize> Sub for Dual<K> {
    type Output = Self;
    #[inline]
    fn sub(mut self, rhs: Self) -> Self {
        self.value -= rhs.value;
        for (g, r) in self.gradient.iter_mut().zip(rhs.gradient) {
            *g -= r;
        }
        self
    }
}

impl<const K: usize> Mul for Dual<K> {
    type Output = Self;
    #[inline]
    fn mul(self, rhs: Self) -> Self {
        let mut gradient = [0.0; K];
        for (k, g) in gradient.iter_mut().enumerate() {
            *g = self.gradient[k] * rhs.value + self.value * rhs.gradient[k];
        }
        Self {
            value: self.value * rhs.value,
            gradient,
        }
    }
}

impl<const K: usize> Div for Dual<K> {
    type Output = Self;
    #[inline]
    fn div(self, rhs: Self) -> Self {
        let value = self.value / rhs.value;
        let mut gradient = [0.0; K];
        for (k, g) in gradient.iter_mut().enumerate() {
            *g = (self.gradient[k] - value * rhs.gradient[k]) / rhs.value;
        }
        Self { value, gradient }
    }
}

impl<const K: usize> Neg for Dual<K> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self {
            value: -self.value,
            gradient: self.gradient.map(|g| -g),
        }
    }
}

impl<const K: usize> Real for Dual<K> {
    #[inline]
    fn constant(value: f64) -> Self {
        Self {
            value,
            gradient: [0.0; K],
        }
    }
    #[inline]
    fn value(self) -> f64 {
        self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_arithmetic_matches_hand_derivatives() {
        let x = Dual::<2>::variable(3.0, 0);
        let y = Dual::<2>::variable(2.0, 1);
        let f = (x * x - y) / (x + y) + -x;
        // f = (x² − y)/(x + y) − x; ∂f/∂x = (2x(x+y) − (x²−y))/(x+y)² − 1, ∂f/∂y = (−(x+y) − (x²−y))/(x+y)².
        let s = 5.0;
        assert!((f.value - (7.0 / s - 3.0)).abs() < 1e-15);
        assert!((f.gradient[0] - ((6.0 * s - 7.0) / (s * s) - 1.0)).abs() < 1e-15);
        assert!((f.gradient[1] - ((-s - 7.0) / (s * s))).abs() < 1e-15);
    }
}
