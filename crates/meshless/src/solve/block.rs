//! Blocks of right-hand sides solved together: a scalar (`f64`, one right-hand side) or a
//! fixed-size vector (`SVector<f64, B>`, `B` right-hand sides sharing one operator, as the `D`
//! components of the least-norm correction do).
//!
//! A vector of blocks `x: &[T]` holds, at row `i`, the `T::WIDTH` entries of the right-hand
//! sides; Krylov scalars (step lengths, inner products) are blocks too, one per right-hand side,
//! so that each right-hand side runs its own recurrence while every iteration shares one
//! application of the operator.

use nalgebra::SVector;
use rayon::prelude::*;
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Mul, Sub, SubAssign};

/// Rows per parallel work item of the reductions: fixed, so that sums do not depend on the
/// thread count or on work stealing.
pub(crate) const CHUNK: usize = 4096;

/// One row of a block of right-hand sides.
pub trait Block:
    Copy
    + Send
    + Sync
    + Debug
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
    + 'static
{
    /// The number of right-hand sides.
    const WIDTH: usize;

    /// All entries zero.
    fn zero() -> Self;

    /// The block with entries `f(0), …, f(WIDTH − 1)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;

    /// Entry `a`.
    fn component(&self, a: usize) -> f64;

    /// The entrywise product.
    fn component_mul(&self, other: &Self) -> Self;

    /// The sum of the squares of the entries.
    fn norm_squared(&self) -> f64;
}

impl Block for f64 {
    const WIDTH: usize = 1;

    fn zero() -> Self {
        0.0
    }

    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }

    fn component(&self, _: usize) -> f64 {
        *self
    }

    fn component_mul(&self, other: &Self) -> Self {
        self * other
    }

    fn norm_squared(&self) -> f64 {
        self * self
    }
}

impl<const B: usize> Block for SVector<f64, B> {
    const WIDTH: usize = B;

    fn zero() -> Self {
        SVector::zeros()
    }

    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        SVector::from_fn(|a, _| f(a))
    }

    fn component(&self, a: usize) -> f64 {
        self[a]
    }

    fn component_mul(&self, other: &Self) -> Self {
        SVector::component_mul(self, other)
    }

    fn norm_squared(&self) -> f64 {
        SVector::norm_squared(self)
    }
}

/// `Σ_i f(i)`, summed in fixed chunks of [`CHUNK`] rows (deterministic).
pub(crate) fn chunked_sum<T: Block>(n: usize, f: impl Fn(usize) -> T + Sync) -> T {
    let partial: Vec<T> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut sum = T::zero();
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                sum += f(i);
            }
            sum
        })
        .collect();
    partial.into_iter().fold(T::zero(), |s, p| s + p)
}

/// The inner products `Σ_i x_i ⊙ y_i`, one per right-hand side.
pub fn dots<T: Block>(x: &[T], y: &[T]) -> T {
    assert_eq!(x.len(), y.len(), "vector lengths");
    chunked_sum(x.len(), |i| x[i].component_mul(&y[i]))
}

/// `y ← y + a ⊙ x` with one coefficient per right-hand side.
pub(crate) fn axpy<T: Block>(a: T, x: &[T], y: &mut [T]) {
    y.par_iter_mut()
        .zip(x)
        .with_min_len(CHUNK)
        .for_each(|(y, x)| *y += x.component_mul(&a));
}
