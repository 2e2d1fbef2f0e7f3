//! The theta method (thesis eqs. 4.60–4.61, after Destuynder et al.): the energy release rate
//! is the derivative of the potential energy under a virtual advance `θ` of the crack,
//!
//! `G = ∫_Ω σ_ij u_{i,k} θ_{k,j} − ½ σ_ij ε_ij θ_{k,k} dV = K²/Y'`,
//!
//! a domain form of the J-integral in which `θ` enters only through its gradient, so only the
//! annulus where `θ` varies contributes, away from the tip. Discretely (digest §(d)),
//! `G ≈ Σ_{i∈C̊} V_i [σ_ij u_{i,k} θ_{k,j} − ½ σ_ij ε_ij θ_{k,k}]_i` with the nodal gradient
//! `∇_i u`, the nodal stress `σ_i` and the analytic `∇θ(x_i)`.
//!
//! The field (4.61), with `r = |x − x_tip|`, `e` the unit direction of crack advance and
//! `s = (r − r₁)/(r₂ − r₁)`: `θ = q(r) e` with `q = 1` for `r ≤ r₁`, `(1 − s²)²` for
//! `r₁ < r < r₂` and `0` beyond — `C¹`, of compact support, tangent to the crack faces.

use crate::Point;
use nalgebra::SMatrix;

/// The virtual crack advance `θ` of (4.61).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThetaField<const D: usize> {
    tip: Point<D>,
    direction: Point<D>,
    inner: f64,
    outer: f64,
}

impl<const D: usize> ThetaField<D> {
    /// The field of the tip `tip`, advancing along `direction` (normalised here), equal to
    /// `direction` inside `r₁ = inner` and zero beyond `r₂ = outer`.
    ///
    /// # Panics
    /// Unless `0 < inner < outer` (finite) and `direction` is non-zero: the case file's
    /// values are checked when the set-up is validated.
    #[track_caller]
    pub fn new(tip: Point<D>, direction: Point<D>, inner: f64, outer: f64) -> Self {
        assert!(
            inner > 0.0 && inner < outer && outer.is_finite(),
            "theta radii must satisfy 0 < r1 < r2, got {inner}, {outer}"
        );
        let length = direction.norm();
        assert!(length > 0.0 && length.is_finite(), "a zero crack direction");
        ThetaField {
            tip,
            direction: direction / length,
            inner,
            outer,
        }
    }

    /// The profile `q(r)` and its derivative `q'(r) = −4 s (1 − s²)/(r₂ − r₁)`.
    fn profile(&self, r: f64) -> (f64, f64) {
        if r <= self.inner {
            (1.0, 0.0)
        } else if r >= self.outer {
            (0.0, 0.0)
        } else {
            let width = self.outer - self.inner;
            let s = (r - self.inner) / width;
            let t = 1.0 - s * s;
            (t * t, -4.0 * s * t / width)
        }
    }

    /// `θ(x) = q(r) e`.
    pub fn value(&self, x: &Point<D>) -> Point<D> {
        self.direction * self.profile((x - self.tip).norm()).0
    }

    /// `(∇θ)_{jk} = ∂_j θ_k = q'(r) (x − x_tip)_j / r · e_k` (zero off the annulus).
    pub fn gradient(&self, x: &Point<D>) -> SMatrix<f64, D, D> {
        let d = x - self.tip;
        let r = d.norm();
        let (_, slope) = self.profile(r);
        if slope == 0.0 {
            return SMatrix::zeros();
        }
        (d / r) * self.direction.transpose() * slope
    }
}

/// The discrete energy release rate `Σ_i V_i [σ_ij u_{i,k} θ_{k,j} − ½ σ_ij ε_ij θ_{k,k}]`
/// (module doc) over the nodes `points` with volumes `volumes`, displacement gradients
/// `gradients` (`g_kl = ∂_k u_l`) and stresses `stresses`: with `T = ∇θ` (`T_jk = ∂_j θ_k`)
/// the bracket is `tr(σ T g) − ½ (σ : ε) tr T`. On a model that holds half of the tip's
/// neighbourhood (the crack on a symmetry plane) this is half of the tip's `G`.
///
/// # Panics
/// If the slices differ in length.
#[track_caller]
pub fn energy_release_rate<const D: usize>(
    points: &[Point<D>],
    volumes: &[f64],
    gradients: &[SMatrix<f64, D, D>],
    stresses: &[SMatrix<f64, D, D>],
    theta: &ThetaField<D>,
) -> f64 {
    let n = points.len();
    assert!(
        volumes.len() == n && gradients.len() == n && stresses.len() == n,
        "one volume, gradient and stress per node"
    );
    let mut g_total = 0.0;
    for i in 0..n {
        let t = theta.gradient(&points[i]);
        if t == SMatrix::<f64, D, D>::zeros() {
            continue;
        }
        let (g, sigma) = (&gradients[i], &stresses[i]);
        let strain = (g + g.transpose()) * 0.5;
        let work = (sigma * t * g).trace();
        let energy = 0.5 * sigma.component_mul(&strain).sum() * t.trace();
        g_total += volumes[i] * (work - energy);
    }
    g_total
}

#[cfg(test)]
mod tests {
    use super::super::williams::Williams;
    use super::super::{effective_modulus, THESIS_THETA_INNER, THESIS_THETA_OUTER};
    use super::*;
    use nalgebra::{Matrix2, Rotation2};

    /// `θ` is `e` inside `r₁`, zero beyond `r₂`, and its gradient agrees with central
    /// differences of its value everywhere (to 1e-7 relative), in 2-D and 3-D.
    #[test]
    fn the_theta_field_and_its_gradient_agree_with_finite_differences() {
        let theta = ThetaField::<2>::new(
            Point::<2>::new(0.0, 0.2),
            Point::<2>::new(0.0, 2.0),
            0.05,
            0.12,
        );
        assert_eq!(
            theta.value(&Point::<2>::new(0.03, 0.2)),
            Point::<2>::new(0.0, 1.0)
        );
        assert_eq!(
            theta.value(&Point::<2>::new(0.13, 0.2)),
            Point::<2>::zeros()
        );
        let step = 1e-7;
        for &(r, a) in &[
            (0.02, 0.3),
            (0.06, 1.0),
            (0.08, -0.5),
            (0.11, 2.5),
            (0.2, 1.0),
        ] {
            let x = Point::<2>::new(r * f64::cos(a), 0.2 + r * f64::sin(a));
            let g = theta.gradient(&x);
            for j in 0..2 {
                let e = Point::<2>::from_fn(|k, _| if k == j { step } else { 0.0 });
                let fd = (theta.value(&(x + e)) - theta.value(&(x - e))) / (2.0 * step);
                for k in 0..2 {
                    assert!(
                        (g[(j, k)] - fd[k]).abs() < 1e-7 * (1.0 + g.norm()),
                        "{g} {fd}"
                    );
                }
            }
        }
        let theta = ThetaField::<3>::new(
            Point::<3>::zeros(),
            Point::<3>::new(1.0, 1.0, 0.0),
            0.1,
            0.3,
        );
        let x = Point::<3>::new(0.1, 0.05, 0.12);
        let g = theta.gradient(&x);
        for j in 0..3 {
            let e = Point::<3>::from_fn(|k, _| if k == j { step } else { 0.0 });
            let fd = (theta.value(&(x + e)) - theta.value(&(x - e))) / (2.0 * step);
            for k in 0..3 {
                assert!(
                    (g[(j, k)] - fd[k]).abs() < 1e-7 * (1.0 + g.norm()),
                    "{g} {fd}"
                );
            }
        }
    }

    /// The exact Williams mode-I field, rotated into the thesis's
    /// frame (tip at `(0, a)`, crack along the `y` axis, advance `e_y`), sampled at the
    /// centres of a Cartesian grid of spacing 0.002 (volume `0.002²`) with its exact gradient
    /// and stress: on the whole disk around the tip the theta integral is `K²/Y'` and on the
    /// half `x > 0` (the quarter model's side of the symmetry plane) half of it, for every
    /// thesis pair `(r₁, r₂)` and both plane laws — within 3 per mille.
    #[test]
    fn the_theta_integral_of_the_williams_field_recovers_its_k() {
        let (young, nu, k) = (1.0, 0.3, 0.9);
        let mu = young / (2.0 * (1.0 + nu));
        let tip = Point::<2>::new(0.0, 0.2);
        // Local frame: advance e'_x ↦ e_y.
        let rotation = Rotation2::new(std::f64::consts::FRAC_PI_2);
        let spacing = 0.002;
        let m = (0.18 / spacing) as i32;
        let offsets: Vec<Point<2>> = (-m..m)
            .flat_map(|i| {
                (-m..m).map(move |j| Point::<2>::new(i as f64 + 0.5, j as f64 + 0.5) * spacing)
            })
            .collect();
        for plane_strain in [false, true] {
            let (kappa, lambda) = if plane_strain {
                (3.0 - 4.0 * nu, young * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)))
            } else {
                (
                    (3.0 - nu) / (1.0 + nu),
                    young * nu / ((1.0 + nu) * (1.0 - nu)),
                )
            };
            let field = Williams {
                tip: Point::<2>::zeros(),
                k,
                mu,
                kappa,
            };
            let points: Vec<Point<2>> = offsets.iter().map(|d| tip + d).collect();
            // g_kl = ∂_k u_l transforms as R g' Rᵀ.
            let gradients: Vec<Matrix2<f64>> = offsets
                .iter()
                .map(|d| {
                    let local = rotation.inverse() * d;
                    rotation.matrix() * field.gradient(&local) * rotation.matrix().transpose()
                })
                .collect();
            let stresses: Vec<Matrix2<f64>> = gradients
                .iter()
                .map(|g| {
                    let e = (g + g.transpose()) * 0.5;
                    Matrix2::identity() * (lambda * e.trace()) + e * (2.0 * mu)
                })
                .collect();
            let volumes = vec![spacing * spacing; points.len()];
            let expected = k * k / effective_modulus(young, nu, plane_strain);
            let half: Vec<usize> = (0..points.len()).filter(|&i| points[i][0] > 0.0).collect();
            let pick = |v: &[Matrix2<f64>]| half.iter().map(|&i| v[i]).collect::<Vec<_>>();
            let half_points: Vec<Point<2>> = half.iter().map(|&i| points[i]).collect();
            for r1 in THESIS_THETA_INNER {
                for r2 in THESIS_THETA_OUTER {
                    let theta = ThetaField::new(tip, Point::<2>::new(0.0, 1.0), r1, r2);
                    let full =
                        energy_release_rate(&points, &volumes, &gradients, &stresses, &theta);
                    assert!(
                        (full / expected - 1.0).abs() < 3e-3,
                        "plane strain {plane_strain}, ({r1}, {r2}): G = {full}, K²/Y' = {expected}"
                    );
                    let model = energy_release_rate(
                        &half_points,
                        &volumes[..half.len()],
                        &pick(&gradients),
                        &pick(&stresses),
                        &theta,
                    );
                    assert!(
                        (2.0 * model / expected - 1.0).abs() < 3e-3,
                        "{model} {expected}"
                    );
                }
            }
        }
    }
}
