//! Displacement extrapolation (thesis eq. 4.59, Fig. 4.29): on the crack face at distance `r`
//! from the tip, the opening relation of the Williams field gives
//!
//! `K(r) = (Y'/4) √(2π/r) |u·n|`,
//!
//! which tends to `K` as `r → 0` (`Y' = Y` in plane stress, `Y/(1−ν²)` in plane strain,
//! [`super::effective_modulus`]). Near the tip the discrete displacement is least accurate and
//! the factor `√(1/r)` amplifies its error; far from it `K(r)` departs from its limit. The
//! thesis therefore fits a least-squares (LLS, App. D.1) polynomial of order 0, 1 or 2 to the
//! samples with `ε₁h ≤ r ≤ ε₂h` and evaluates it at `r = 0`, for each pair `(ε₁, ε₂)`.
//! The fit is unweighted (digest §(d) \[INF\]).

use super::FractureError;
use nalgebra::{DMatrix, DVector};

/// One sample of the crack face: its distance `r` from the tip and the normal displacement
/// `|u·n|` there (half the crack opening).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrackFaceSample {
    /// `r = |x − x_tip|`.
    pub distance: f64,
    /// `|u·n|`.
    pub opening: f64,
}

impl CrackFaceSample {
    /// `K(r) = (Y'/4) √(2π/r) |u·n|` with the modulus `Y'` (4.59).
    pub fn intensity(&self, modulus: f64) -> f64 {
        0.25 * modulus * (2.0 * std::f64::consts::PI / self.distance).sqrt() * self.opening
    }
}

/// The value at `r = 0` of the least-squares polynomial of degree `order` through the points
/// `(r_k, y_k)`: `c₀` of `min_c Σ_k (Σ_p c_p r_k^p − y_k)²`, solved by an SVD of the
/// Vandermonde matrix in `r / max r`. `None` when fewer than `order + 1` of the `r_k` are
/// distinct (relative to `1e-12 max r`), where the fit is not unique.
///
/// # Panics
/// If `r` and `y` differ in length.
#[track_caller]
pub fn lls_intercept(r: &[f64], y: &[f64], order: usize) -> Option<f64> {
    assert_eq!(r.len(), y.len(), "one value per abscissa");
    let scale = r.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    if distinct(r, 1e-12 * scale) < order + 1 {
        return None;
    }
    let scale = if scale > 0.0 { scale } else { 1.0 };
    let vandermonde = DMatrix::from_fn(r.len(), order + 1, |k, p| (r[k] / scale).powi(p as i32));
    let svd = vandermonde.svd(true, true);
    let coefficients = svd.solve(&DVector::from_column_slice(y), 0.0).ok()?;
    Some(coefficients[0])
}

/// The number of values of `r` that differ by more than `tolerance`.
fn distinct(r: &[f64], tolerance: f64) -> usize {
    let mut sorted = r.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup_by(|a, b| (*a - *b).abs() <= tolerance);
    sorted.len()
}

/// The extrapolated `K` of the pairs `(ε₁, ε₂) ∈ inner × outer` (row-major in `inner`): the
/// [`lls_intercept`] of order `order` through `(r, K(r))` for the samples with
/// `ε₁h ≤ r ≤ ε₂h`. A pair whose interval holds fewer than `order + 1` samples with distinct
/// `r` has no fit and is left out (on a cloud the crack-face nodes are irregularly spaced, so
/// a narrow interval such as `[2h, 2.4h]` can hold a single node); the statistics of
/// [`super::Statistics`] count the pairs that remain.
///
/// # Errors
/// [`FractureError::TooFewSamples`] if no pair has enough samples.
pub fn crack_face_intercepts(
    samples: &[CrackFaceSample],
    modulus: f64,
    h: f64,
    inner: &[f64],
    outer: &[f64],
    order: usize,
) -> Result<Vec<f64>, FractureError> {
    let mut values = Vec::with_capacity(inner.len() * outer.len());
    let mut most = 0;
    for &epsilon1 in inner {
        for &epsilon2 in outer {
            let (r, k): (Vec<f64>, Vec<f64>) = samples
                .iter()
                .filter(|s| epsilon1 * h <= s.distance && s.distance <= epsilon2 * h)
                .map(|s| (s.distance, s.intensity(modulus)))
                .unzip();
            most = most.max(distinct(&r, 1e-12 * epsilon2 * h));
            values.extend(lls_intercept(&r, &k, order));
        }
    }
    if values.is_empty() {
        return Err(FractureError::TooFewSamples {
            order,
            samples: most,
            needed: order + 1,
        });
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::super::williams::Williams;
    use super::*;
    use crate::Point;

    /// LLS of order `p` is exact on polynomials of degree `≤ p` (to 1e-12 relative) and is
    /// the least-squares fit otherwise: order 0 is the mean.
    #[test]
    fn lls_is_exact_on_polynomials_of_its_order() {
        let r: Vec<f64> = (0..9)
            .map(|k| 0.02 + 0.013 * k as f64 + 0.001 * (k % 3) as f64)
            .collect();
        let polynomials: [&dyn Fn(f64) -> f64; 3] = [&|_| 1.3, &|r| 1.3 - 4.0 * r, &|r| {
            1.3 - 4.0 * r + 25.0 * r * r
        }];
        for (degree, p) in polynomials.iter().enumerate() {
            let y: Vec<f64> = r.iter().map(|&r| p(r)).collect();
            for order in degree..3 {
                let c = lls_intercept(&r, &y, order).unwrap();
                assert!(
                    (c - 1.3).abs() < 1e-12,
                    "degree {degree}, order {order}: {c}"
                );
            }
            if degree > 0 {
                let c = lls_intercept(&r, &y, degree - 1).unwrap();
                assert!(
                    (c - 1.3).abs() > 1e-3,
                    "degree {degree}, order {}: {c}",
                    degree - 1
                );
            }
        }
        let mean = r.iter().map(|r| r * r).sum::<f64>() / r.len() as f64;
        let y: Vec<f64> = r.iter().map(|r| r * r).collect();
        assert!((lls_intercept(&r, &y, 0).unwrap() - mean).abs() < 1e-15);
    }

    #[test]
    fn lls_needs_as_many_distinct_abscissae_as_coefficients() {
        assert_eq!(lls_intercept(&[0.1, 0.1, 0.1], &[1.0, 2.0, 3.0], 1), None);
        assert_eq!(lls_intercept(&[0.1, 0.2], &[1.0, 2.0], 2), None);
        assert!((lls_intercept(&[0.1, 0.2], &[1.0, 2.0], 1).unwrap()).abs() < 1e-12);
        let samples = [CrackFaceSample {
            distance: 0.05,
            opening: 1.0,
        }];
        let error = crack_face_intercepts(&samples, 1.0, 0.02, &[1.0], &[3.0], 1).unwrap_err();
        let expected = FractureError::TooFewSamples {
            order: 1,
            samples: 1,
            needed: 2,
        };
        assert_eq!(error, expected);
        // A pair without enough samples is left out, the others remain.
        let two = [0.05, 0.055].map(|distance| CrackFaceSample {
            distance,
            opening: 1.0,
        });
        let values = crack_face_intercepts(&two, 1.0, 0.02, &[1.0, 2.6], &[3.0], 1).unwrap();
        assert_eq!(values.len(), 1);
    }

    /// On the crack face of the exact Williams field `K(r)` is constant and equal to `K`:
    /// the opening relation (4.59) with `Y' = Y` in plane stress and `Y/(1−ν²)` in plane
    /// strain, so every order and pair recovers `K` to round-off.
    #[test]
    fn the_opening_relation_recovers_k_from_the_williams_field() {
        let (young, nu, k) = (3.0, 0.25, 0.8);
        let mu = young / (2.0 * (1.0 + nu));
        for (plane_strain, kappa) in [(false, (3.0 - nu) / (1.0 + nu)), (true, 3.0 - 4.0 * nu)] {
            let field = Williams {
                tip: Point::<2>::zeros(),
                k,
                mu,
                kappa,
            };
            let samples: Vec<CrackFaceSample> = (1..60)
                .map(|j| {
                    let r = 0.002 * j as f64;
                    // The upper face, θ → π: the opening is u_y.
                    let u = field.displacement(&Point::<2>::new(-r, 1e-14));
                    CrackFaceSample {
                        distance: r,
                        opening: u[1].abs(),
                    }
                })
                .collect();
            let modulus = super::super::effective_modulus(young, nu, plane_strain);
            for order in 0..3 {
                let values =
                    crack_face_intercepts(&samples, modulus, 0.01, &[1.0, 2.0], &[2.4, 3.4], order)
                        .unwrap();
                assert_eq!(values.len(), 4);
                for v in values {
                    assert!((v - k).abs() < 1e-10 * k, "{plane_strain} {order}: {v}");
                }
            }
        }
    }
}
