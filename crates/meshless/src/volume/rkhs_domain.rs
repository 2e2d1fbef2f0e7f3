//! RKHS volumes of order `m = 1` on a 2-D box or polygon (thesis App. E, Def. E.3):
//! `(V; λ) = D⁻¹ (I; |Ω|)`, `D = [K 1; 1ᵀ 0]`, `K_ij = W_h(x_j − x_i)`,
//! `I_i = ∫_Ω W_h(y − x_i) dy`. The lower block `λ` is a multiplier, not zero (digest flag 3).
//!
//! The volumes integrate constants exactly, `Σ_i V_i = |Ω|` for every configuration, so the dual
//! gradient is exact on constants (compatibility, Prop. E.2). They depend on `Ω` through `I`:
//! the boundary density is the RKHS shape function, `φ_i = [D⁻¹ ψ]_i` with
//! `ψ(y) = (W_h(y − x_k); 1)`, and with `Ψ_j = φ_j I` the boundary operator is
//! `Γ_ij = ∮ φ_i φ_j n dS` (Def. 3.6; symmetric). Node derivatives with `Ω` fixed
//! [derived, digest §6.3]: `D ∂z = ∂b − (∂D) z` with `∂_{x_j} I_j = −∮ W_h(y − x_j) n dS`.
//!
//! The kernel integrals are boundary integrals, so any polygon (holes included) is exact up to
//! quadrature: with `Φ(r) = ∫_0^r W_h(s) s ds`, the field `F(y) = (y − x) Φ(r)/r²` has
//! `∇·F = W_h(y − x)`, hence `I(x) = ∮ F·n dS`; on an edge `(y − x)·n = d` is constant, the part
//! beyond the support is an exact angle, and the rest uses Gauss–Legendre on intervals graded
//! towards the foot of `x` (the integrand has branch points at distance `|d|` from it).
//! Dense: `O(n³)`, for moderate sizes.

use super::{VolumeFunction, VolumeSensitivities};
use crate::geometry::Domain;
use crate::kernel::{Kernel, GAUSS_LEGENDRE_10};
use crate::sparse::{Graph, VecCsr};
use crate::{Error, Point, Result};
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::sync::Arc;

/// RKHS volumes of order 1 on a polygonal domain of the plane.
#[derive(Debug, Clone, PartialEq)]
pub struct RkhsDomainVolumes {
    h: f64,
    kernel: Kernel,
    /// `c_2(W)`: `W_h(x) = W(‖x‖/h)/c`.
    normalisation: f64,
    /// Oriented boundary edges: the outward normal is the direction turned clockwise.
    edges: Vec<(Point<2>, Point<2>)>,
    measure: f64,
}

/// `∫_u^v f` by 10-point Gauss–Legendre.
fn gauss(u: f64, v: f64, f: impl Fn(f64) -> f64) -> f64 {
    let (m, r) = (0.5 * (u + v), 0.5 * (v - u));
    GAUSS_LEGENDRE_10.iter().map(|&(x, w)| w * f(m + r * x)).sum::<f64>() * r
}

/// `∫_u^v f` for `0 ≤ u < v`, with `f` analytic except for branch points at distance `scale`
/// from 0: Gauss–Legendre on `[0, s], [s, 2s], [2s, 4s], …` clipped to `[u, v]`.
fn graded(u: f64, v: f64, scale: f64, f: impl Fn(f64) -> f64) -> f64 {
    let mut total = 0.0;
    let (mut a, mut b) = (0.0, scale.max(v * 1e-14));
    while a < v {
        let (lo, hi) = (a.max(u), b.min(v));
        if lo < hi {
            total += gauss(lo, hi, &f);
        }
        a = b;
        b *= 2.0;
    }
    total
}

/// `∫_α^β f(|t|)` for an even integrand, split at 0 and graded towards it.
fn graded_even(alpha: f64, beta: f64, scale: f64, f: impl Fn(f64) -> f64 + Copy) -> f64 {
    if alpha >= 0.0 {
        graded(alpha, beta, scale, f)
    } else if beta <= 0.0 {
        graded(-beta, -alpha, scale, f)
    } else {
        graded(0.0, -alpha, scale, f) + graded(0.0, beta, scale, f)
    }
}

impl RkhsDomainVolumes {
    /// RKHS volumes of order 1 on `domain` with the normalised kernel `kernel` of support `h`.
    ///
    /// # Errors
    /// [`Error::InvalidLength`] for a bad `h`; [`Error::Unsupported`] for a ball.
    pub fn new(domain: &Domain<2>, h: f64, kernel: Kernel) -> Result<Self> {
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::InvalidLength {
                name: "smoothing length",
                value: h,
            });
        }
        let loops = domain.polygon_loops().ok_or_else(|| {
            Error::Unsupported(
                "RKHS domain volumes need a polygonal domain (box or polygon), not a ball".into(),
            )
        })?;
        let edges = loops
            .iter()
            .flat_map(|ring| (0..ring.len()).map(move |k| (ring[k], ring[(k + 1) % ring.len()])))
            .collect();
        Ok(RkhsDomainVolumes {
            h,
            kernel,
            normalisation: kernel.normalisation::<2>(h),
            edges,
            measure: domain.measure(),
        })
    }

    fn kernel_value(&self, r: f64) -> f64 {
        self.kernel.profile(r / self.h) / self.normalisation
    }

    /// `Φ(r) = ∫_0^r W_h(s) s ds` (exact: piecewise polynomial, split at the spline's knot).
    fn radial_primitive(&self, r: f64) -> f64 {
        let q = (r / self.h).min(1.0);
        let moment = |a: f64, b: f64| gauss(a, b, |s| self.kernel.profile(s) * s);
        let inner = if q > 0.5 {
            moment(0.0, 0.5) + moment(0.5, q)
        } else {
            moment(0.0, q)
        };
        inner * self.h * self.h / self.normalisation
    }

    /// Foot parameter, signed distance and unit normal of `x` relative to an edge.
    fn edge_frame(a: &Point<2>, b: &Point<2>, x: &Point<2>) -> (f64, f64, f64, Point<2>) {
        let length = (b - a).norm();
        let tangent = (b - a) / length;
        let normal = Point::<2>::new(tangent[1], -tangent[0]);
        ((x - a).dot(&tangent), (a - x).dot(&normal), length, normal)
    }

    /// Whether the support of `W_h(· − x)` meets `∂Ω`.
    fn touches_boundary(&self, x: &Point<2>) -> bool {
        self.edges.iter().any(|(a, b)| {
            let (foot, _, length, _) = Self::edge_frame(a, b, x);
            let nearest = a + (b - a) * (foot.clamp(0.0, length) / length);
            (nearest - x).norm() < self.h
        })
    }

    /// `I(x) = ∫_Ω W_h(y − x) dy = ∮ F·n dS`.
    pub fn kernel_integral(&self, x: &Point<2>) -> f64 {
        let h = self.h;
        let outer = self.radial_primitive(h);
        self.edges
            .iter()
            .map(|(a, b)| {
                let (foot, d, length, _) = Self::edge_frame(a, b, x);
                if d == 0.0 {
                    return 0.0;
                }
                let (lo, hi) = (-foot, length - foot);
                let angle = |u: f64, v: f64| outer * ((v / d).atan() - (u / d).atan());
                if d.abs() >= h {
                    return angle(lo, hi);
                }
                let reach = (h * h - d * d).sqrt();
                let (inner_lo, inner_hi) = (lo.max(-reach), hi.min(reach));
                let mut total = 0.0;
                if lo < inner_lo {
                    total += angle(lo, inner_lo.min(hi));
                }
                if inner_hi < hi {
                    total += angle(inner_hi.max(lo), hi);
                }
                if inner_lo < inner_hi {
                    total += graded_even(inner_lo, inner_hi, d.abs(), |t| {
                        let r2 = d * d + t * t;
                        d * self.radial_primitive(r2.sqrt()) / r2
                    });
                }
                total
            })
            .sum()
    }

    /// `∮ W_h(y − x) n dS`, so that `∂I(x)/∂x = −` this.
    pub fn kernel_boundary_flux(&self, x: &Point<2>) -> Point<2> {
        let h = self.h;
        self.edges
            .iter()
            .map(|(a, b)| {
                let (foot, d, length, normal) = Self::edge_frame(a, b, x);
                if d.abs() >= h {
                    return Point::zeros();
                }
                let reach = (h * h - d * d).sqrt();
                let (lo, hi) = ((-foot).max(-reach), (length - foot).min(reach));
                if lo >= hi {
                    return Point::zeros();
                }
                let value = graded_even(lo, hi, d.abs(), |t| {
                    self.kernel_value((d * d + t * t).sqrt())
                });
                normal * value
            })
            .sum()
    }

    /// `∮ W_h(y − x) W_h(y − z) n dS` (Gauss–Legendre on the pieces between the feet and the
    /// support circles of both nodes).
    fn kernel_pair_flux(&self, x: &Point<2>, z: &Point<2>) -> Point<2> {
        let h = self.h;
        self.edges
            .iter()
            .map(|(a, b)| {
                let (foot_x, dx, length, normal) = Self::edge_frame(a, b, x);
                let (foot_z, dz, _, _) = Self::edge_frame(a, b, z);
                if dx.abs() >= h || dz.abs() >= h {
                    return Point::zeros();
                }
                let (rx, rz) = ((h * h - dx * dx).sqrt(), (h * h - dz * dz).sqrt());
                let lo = 0.0f64.max(foot_x - rx).max(foot_z - rz);
                let hi = length.min(foot_x + rx).min(foot_z + rz);
                if lo >= hi {
                    return Point::zeros();
                }
                let mut cuts = vec![lo, hi];
                cuts.extend([foot_x, foot_z].into_iter().filter(|&s| lo < s && s < hi));
                cuts.sort_by(f64::total_cmp);
                let integrand = |s: f64| {
                    let (tx, tz) = (s - foot_x, s - foot_z);
                    self.kernel_value((dx * dx + tx * tx).sqrt())
                        * self.kernel_value((dz * dz + tz * tz).sqrt())
                };
                let value: f64 = cuts
                    .windows(2)
                    .flat_map(|w| {
                        let step = (w[1] - w[0]) / 4.0;
                        (0..4).map(move |k| (w[0] + k as f64 * step, w[0] + (k + 1) as f64 * step))
                    })
                    .map(|(u, v)| gauss(u, v, integrand))
                    .sum();
                normal * value
            })
            .sum()
    }

    /// The saddle-point matrix `D = [K 1; 1ᵀ 0]` and its LU factorisation.
    fn factor(
        &self,
        points: &[Point<2>],
    ) -> Result<nalgebra::linalg::LU<f64, nalgebra::Dyn, nalgebra::Dyn>> {
        if points.is_empty() {
            return Err(Error::EmptyCloud);
        }
        let n = points.len();
        let d = DMatrix::from_fn(n + 1, n + 1, |i, j| match (i < n, j < n) {
            (true, true) => self.kernel_value((points[j] - points[i]).norm()),
            (false, false) => 0.0,
            _ => 1.0,
        });
        let lu = d.lu();
        if !lu.is_invertible() {
            return Err(Error::Unsupported(format!(
                "the RKHS saddle-point matrix of {n} nodes is singular (duplicate nodes?)"
            )));
        }
        Ok(lu)
    }

    fn right_hand_side(&self, points: &[Point<2>]) -> nalgebra::DVector<f64> {
        let integrals: Vec<f64> = points.par_iter().map(|x| self.kernel_integral(x)).collect();
        nalgebra::DVector::from_fn(points.len() + 1, |i, _| {
            if i < points.len() {
                integrals[i]
            } else {
                self.measure
            }
        })
    }
}

impl VolumeFunction<2> for RkhsDomainVolumes {
    /// # Errors
    /// [`Error::EmptyCloud`]; [`Error::Unsupported`] if `D` is singular.
    fn volumes(&self, points: &[Point<2>]) -> Result<Vec<f64>> {
        let lu = self.factor(points)?;
        let z = lu.solve(&self.right_hand_side(points)).expect("checked invertible");
        Ok(z.iter().take(points.len()).copied().collect())
    }

    /// # Errors
    /// As [`VolumeFunction::volumes`].
    fn sensitivities(&self, points: &[Point<2>]) -> Result<VolumeSensitivities<2>> {
        let n = points.len();
        let lu = self.factor(points)?;
        let z = lu.solve(&self.right_hand_side(points)).expect("checked invertible");
        let fluxes: Vec<Point<2>> =
            points.par_iter().map(|x| self.kernel_boundary_flux(x)).collect();
        let c = self.normalisation;
        // Column (j, a): (∂D) z − ∂b, so that ∂z = −D⁻¹ (column).
        let mut rhs = DMatrix::<f64>::zeros(n + 1, 2 * n);
        for j in 0..n {
            for a in 0..2 {
                rhs[(j, 2 * j + a)] += fluxes[j][a];
            }
            for k in (0..n).filter(|&k| k != j) {
                let (_, dw) = self.kernel.value_and_gradient(&(points[j] - points[k]), self.h, c);
                for a in 0..2 {
                    rhs[(k, 2 * j + a)] += dw[a] * z[j];
                    rhs[(j, 2 * j + a)] += dw[a] * z[k];
                }
            }
        }
        let solved = lu.solve(&rhs).expect("checked invertible");
        let dense = Arc::new(Graph::from_rows(vec![(0..n as u32).collect(); n]));
        let node_values = (0..n)
            .flat_map(|i| {
                let solved = &solved;
                (0..n).map(move |j| Point::<2>::new(-solved[(i, 2 * j)], -solved[(i, 2 * j + 1)]))
            })
            .collect();
        // Γ = P B̃ Pᵀ, P = rows 1..n of D⁻¹, B̃ = [B c; cᵀ 0], B_kl = ∮ W_k W_l n, c_k = ∮ W_k n.
        let inverse = lu.try_inverse().expect("checked invertible");
        let near: Vec<usize> = (0..n).filter(|&k| self.touches_boundary(&points[k])).collect();
        let pairs: Vec<(usize, usize, Point<2>)> = near
            .par_iter()
            .flat_map_iter(|&k| {
                near.iter()
                    .filter(move |&&l| l >= k && (points[l] - points[k]).norm() < 2.0 * self.h)
                    .map(move |&l| (k, l, self.kernel_pair_flux(&points[k], &points[l])))
            })
            .collect();
        let mut boundary_values = vec![Point::<2>::zeros(); n * n];
        for a in 0..2 {
            let mut b = DMatrix::<f64>::zeros(n + 1, n + 1);
            for &(k, l, value) in &pairs {
                b[(k, l)] = value[a];
                b[(l, k)] = value[a];
            }
            for k in 0..n {
                b[(k, n)] = fluxes[k][a];
                b[(n, k)] = fluxes[k][a];
            }
            let p = inverse.rows(0, n);
            let gamma = p * b * p.transpose();
            for (entry, value) in boundary_values.iter_mut().zip(gamma.transpose().iter()) {
                entry[a] = *value;
            }
        }
        Ok(VolumeSensitivities {
            volumes: z.iter().take(n).copied().collect(),
            node_derivatives: VecCsr::new(dense.clone(), node_values),
            boundary: VecCsr::new(dense, boundary_values),
        })
    }
}
