//! Stress intensity factors of a mode-I crack from a solved displacement field (thesis §4.4,
//! eqs. 4.57–4.61, Fig. 4.29): the two estimators the thesis compares, each evaluated for a
//! set of parameter pairs and summarised by the mean and relative standard deviation of
//! `K/(σ√(πa))` over the pairs ([`Statistics`]).
//!
//! - [`extrapolation`]: the displacement relation (4.59), `K = lim_{r→0} (Y'/4)√(2π/r) |u·n|`
//!   on the crack face, extrapolated to `r = 0` by a least-squares polynomial of order 0, 1 or
//!   2 over `r ∈ [ε₁h, ε₂h]`.
//! - [`theta`]: the energy release rate (4.60) `G = ∫_Ω σ_ij u_{i,k} θ_{k,j} − ½ σ_ij ε_ij
//!   θ_{k,k}` with the virtual crack advance `θ` of (4.61), and `K = √(Y' G)`.
//!
//! Conventions. `Y'` is the modulus of the 2-D law ([`effective_modulus`]): `Y` in plane
//! stress (the thesis's law, 4.56) and `Y/(1−ν²)` in plane strain. Both follow from the
//! Williams near-tip field: the opening at `θ = π` is `u·n = (κ+1)(K/2μ)√(r/2π) =
//! (4K/Y')√(r/2π)` (`κ = (3−ν)/(1+ν)` or `3−4ν`), and Irwin's relation is `G = K²/Y'`. The
//! crack of a model lies on a symmetry plane of it (the quarter model of the centre-cracked
//! plate: the crack face is a traction-free part of `x = 0`, the ligament a normal-constrained
//! one), so the model holds half of the tip's neighbourhood and `G_tip = 2 G_model`
//! ([`theta::energy_release_rate`] returns the model's integral; the factor is applied by the
//! caller that knows the symmetry). The tests of both modules check these factors on the exact
//! Williams field.

pub mod extrapolation;
pub mod theta;

pub use extrapolation::{crack_face_intercepts, lls_intercept, CrackFaceSample};
pub use theta::{energy_release_rate, ThetaField};

use serde::Serialize;
use thiserror::Error;

/// The thesis's theta radii `r₁` (Fig. 4.29), for the plate of half-width 1 and `a = 0.2`.
pub const THESIS_THETA_INNER: [f64; 6] = [0.05, 0.06, 0.07, 0.08, 0.09, 0.10];
/// The thesis's theta radii `r₂` (Fig. 4.29).
pub const THESIS_THETA_OUTER: [f64; 6] = [0.12, 0.13, 0.14, 0.15, 0.16, 0.17];
/// The thesis's extrapolation bounds `ε₁` (in units of `h`, Fig. 4.29).
pub const THESIS_EXTRAPOLATION_INNER: [f64; 6] = [1.0, 1.2, 1.4, 1.6, 1.8, 2.0];
/// The thesis's extrapolation bounds `ε₂` (in units of `h`, Fig. 4.29).
pub const THESIS_EXTRAPOLATION_OUTER: [f64; 6] = [2.4, 2.6, 2.8, 3.0, 3.2, 3.4];

/// The modulus `Y'` of Irwin's relation `G = K²/Y'` and of the opening relation (4.59): `Y`
/// in plane stress, `Y/(1−ν²)` in plane strain.
pub fn effective_modulus(young: f64, poisson: f64, plane_strain: bool) -> f64 {
    if plane_strain {
        young / (1.0 - poisson * poisson)
    } else {
        young
    }
}

/// An estimator's values over its parameter pairs, summarised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Statistics {
    /// The mean `K̄` of the values.
    pub mean: f64,
    /// The relative (population) standard deviation `(N⁻¹ Σ (K − K̄)²)^{1/2} / |K̄|`.
    pub rel_std: f64,
    /// The number of values `N`.
    pub pairs: usize,
}

impl Statistics {
    /// The statistics of `values`.
    ///
    /// # Panics
    /// If `values` is empty.
    #[track_caller]
    pub fn of(values: &[f64]) -> Self {
        assert!(!values.is_empty(), "statistics of no values");
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let variance = values.iter().map(|k| (k - mean).powi(2)).sum::<f64>() / n;
        Statistics {
            mean,
            rel_std: variance.sqrt() / mean.abs(),
            pairs: values.len(),
        }
    }
}

/// The stress intensity factor of a run by each estimator of Fig. 4.29, normalised by
/// `σ√(πa)` (the JSON `sif` of a report: keys `theta`, `lls0`, `lls1`, `lls2`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SifReport {
    /// The theta method (4.60)–(4.61) over the `(r₁, r₂)` pairs.
    pub theta: Statistics,
    /// Displacement extrapolation (4.59), LLS of order 0, over the `(ε₁, ε₂)` pairs.
    pub lls0: Statistics,
    /// The same, order 1.
    pub lls1: Statistics,
    /// The same, order 2.
    pub lls2: Statistics,
}

/// A failure of an estimator on a given field.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum FractureError {
    /// No extrapolation interval holds enough crack-face samples for its polynomial.
    #[error(
        "no interval [ε₁h, ε₂h] holds enough crack-face samples for the order-{order} fit of \
         K(r): at most {samples} with distinct r, it needs {needed}; refine the cloud or widen \
         the intervals (`problem.sif.epsilon1`, `problem.sif.epsilon2`)"
    )]
    TooFewSamples {
        order: usize,
        samples: usize,
        needed: usize,
    },
}

#[cfg(test)]
pub(crate) mod williams {
    //! The exact mode-I near-tip field (Williams), to test the estimators on.
    use crate::Point;
    use nalgebra::SMatrix;

    /// The mode-I field of a crack along `−x` with its tip at `tip`: `K`, shear modulus `μ`,
    /// Kolosov constant `κ` (`(3−ν)/(1+ν)` plane stress, `3−4ν` plane strain).
    pub struct Williams {
        pub tip: Point<2>,
        pub k: f64,
        pub mu: f64,
        pub kappa: f64,
    }

    impl Williams {
        fn polar(&self, x: &Point<2>) -> (f64, f64) {
            let d = x - self.tip;
            (d.norm(), d[1].atan2(d[0]))
        }

        /// `u = (K/2μ)√(r/2π) (cos(θ/2)(κ−1+2sin²(θ/2)), sin(θ/2)(κ+1−2cos²(θ/2)))`.
        pub fn displacement(&self, x: &Point<2>) -> Point<2> {
            let (r, t) = self.polar(x);
            let (s, c) = (t / 2.0).sin_cos();
            let a = self.k / (2.0 * self.mu) * (r / (2.0 * std::f64::consts::PI)).sqrt();
            Point::<2>::new(
                a * c * (self.kappa - 1.0 + 2.0 * s * s),
                a * s * (self.kappa + 1.0 - 2.0 * c * c),
            )
        }

        /// `g_kl = ∂_k u_l`, by the chain rule in polar coordinates.
        pub fn gradient(&self, x: &Point<2>) -> SMatrix<f64, 2, 2> {
            let (r, t) = self.polar(x);
            let (s, c) = (t / 2.0).sin_cos();
            let a = self.k / (2.0 * self.mu) * (r / (2.0 * std::f64::consts::PI)).sqrt();
            let u = self.displacement(x);
            // ∂_θ of the angular factors.
            let fx = -0.5 * s * (self.kappa - 1.0 + 2.0 * s * s) + 2.0 * s * c * c;
            let fy = 0.5 * c * (self.kappa + 1.0 - 2.0 * c * c) + 2.0 * s * s * c;
            let (d_r, d_t) = (u / (2.0 * r), Point::<2>::new(a * fx, a * fy));
            let (st, ct) = t.sin_cos();
            let dx = d_r * ct - d_t * (st / r);
            let dy = d_r * st + d_t * (ct / r);
            SMatrix::<f64, 2, 2>::from_rows(&[dx.transpose(), dy.transpose()])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::williams::Williams;
    use super::*;
    use crate::Point;

    #[test]
    fn statistics_are_the_mean_and_the_relative_population_deviation() {
        let s = Statistics::of(&[1.0, 3.0]);
        assert_eq!((s.mean, s.pairs), (2.0, 2));
        assert!((s.rel_std - 0.5).abs() < 1e-15);
    }

    /// The test field itself: its gradient agrees with central differences of its
    /// displacement, and its stress is Williams's, `σ_yy = σ_xx = K/√(2πr)` and `σ_xy = 0`
    /// ahead of the tip, zero traction on the crack faces.
    #[test]
    fn the_williams_field_has_the_stated_gradient_and_stress() {
        let (young, nu) = (2.0, 0.3);
        let mu = young / (2.0 * (1.0 + nu));
        let lambda = young * nu / ((1.0 + nu) * (1.0 - nu));
        let field = Williams {
            tip: Point::<2>::new(0.3, -0.1),
            k: 1.7,
            mu,
            kappa: (3.0 - nu) / (1.0 + nu),
        };
        let stress = |x: &Point<2>| {
            let g = field.gradient(x);
            let e = (g + g.transpose()) * 0.5;
            nalgebra::Matrix2::identity() * (lambda * e.trace()) + e * (2.0 * mu)
        };
        let step = 1e-6;
        for &(r, t) in &[(0.1, 0.3), (0.05, 2.0), (0.2, -1.2), (0.07, -2.9)] {
            let x = field.tip + Point::<2>::new(r * f64::cos(t), r * f64::sin(t));
            let g = field.gradient(&x);
            for k in 0..2 {
                let e = Point::<2>::from_fn(|a, _| if a == k { step } else { 0.0 });
                let fd =
                    (field.displacement(&(x + e)) - field.displacement(&(x - e))) / (2.0 * step);
                for l in 0..2 {
                    assert!((g[(k, l)] - fd[l]).abs() < 1e-7 * g.norm(), "{g} {fd}");
                }
            }
        }
        let r = 0.01;
        let ahead = stress(&(field.tip + Point::<2>::new(r, 0.0)));
        let expected = field.k / (2.0 * std::f64::consts::PI * r).sqrt();
        assert!(
            (ahead[(1, 1)] - expected).abs() < 1e-12 * expected,
            "{ahead}"
        );
        assert!(
            (ahead[(0, 0)] - expected).abs() < 1e-12 * expected,
            "{ahead}"
        );
        assert!(ahead[(0, 1)].abs() < 1e-12 * expected, "{ahead}");
        // On the upper crack face θ → π the traction σ e_y vanishes.
        let face = stress(&(field.tip + Point::<2>::new(-r, 1e-12)));
        assert!(
            (face * Point::<2>::new(0.0, 1.0)).norm() < 1e-9 * expected,
            "{face}"
        );
    }
}
