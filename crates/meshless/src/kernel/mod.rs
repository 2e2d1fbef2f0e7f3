//! Kernel profiles `W(q)` on the support `q = r/h ∈ [0, 1]`, their `D`-dimensional
//! normalisation, and the least-squares weights built from them.
//!
//! As an SPH kernel a profile is normalised (thesis eq. 2.46):
//! `W_h(x) = W(‖x‖/h) / c_D`, `c_D = h^D S_{D−1} ∫_0^1 W(q) q^{D−1} dq`, so `∫ W_h = 1`. As a
//! least-squares weight it is used as is.

use crate::geometry::unit_sphere_area;
use crate::Point;

/// A compactly supported radial kernel profile on `[0, 1]` (names in case files and on the
/// command line: `wendland-c2`, `wendland-c4`, `cubic-spline`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kernel {
    /// Wendland C2: `(1 − q)^4 (4q + 1)`.
    #[default]
    WendlandC2,
    /// Wendland C4: `(1 − q)^6 (35q² + 18q + 3)`.
    WendlandC4,
    /// The cubic B-spline `M_4` rescaled to support `[0, 1]`:
    /// `(2 − 2q)³ − 4(1 − 2q)³` for `q < ½`, `(2 − 2q)³` for `½ ≤ q < 1`.
    CubicSpline,
}

impl Kernel {
    /// The profile `W(q)`; zero for `q ≥ 1`.
    pub fn profile(self, q: f64) -> f64 {
        if q >= 1.0 {
            return 0.0;
        }
        let s = 1.0 - q;
        match self {
            Kernel::WendlandC2 => s.powi(4) * (4.0 * q + 1.0),
            Kernel::WendlandC4 => s.powi(6) * (35.0 * q * q + 18.0 * q + 3.0),
            Kernel::CubicSpline => {
                let outer = (2.0 * s).powi(3);
                if q < 0.5 {
                    outer - 4.0 * (1.0 - 2.0 * q).powi(3)
                } else {
                    outer
                }
            }
        }
    }

    /// The derivative `W'(q)`; zero for `q ≥ 1`.
    pub fn derivative(self, q: f64) -> f64 {
        if q >= 1.0 {
            return 0.0;
        }
        let s = 1.0 - q;
        match self {
            Kernel::WendlandC2 => -20.0 * q * s.powi(3),
            Kernel::WendlandC4 => -56.0 * q * s.powi(5) * (5.0 * q + 1.0),
            Kernel::CubicSpline => {
                let outer = -6.0 * (2.0 * s).powi(2);
                if q < 0.5 {
                    outer + 24.0 * (1.0 - 2.0 * q).powi(2)
                } else {
                    outer
                }
            }
        }
    }

    /// Breakpoints of the piecewise-polynomial profile inside `(0, 1)`.
    fn breakpoints(self) -> &'static [f64] {
        match self {
            Kernel::CubicSpline => &[0.5],
            Kernel::WendlandC2 | Kernel::WendlandC4 => &[],
        }
    }

    /// The moment `m_k = ∫_0^1 W(q) q^k dq`, by Gauss–Legendre quadrature on each polynomial
    /// piece (exact: the pieces have degree at most 8, the rule is exact to degree 19).
    pub fn moment(self, k: i32) -> f64 {
        let mut edges = vec![0.0];
        edges.extend_from_slice(self.breakpoints());
        edges.push(1.0);
        edges
            .windows(2)
            .map(|piece| {
                let (a, b) = (piece[0], piece[1]);
                GAUSS_LEGENDRE_10
                    .iter()
                    .map(|&(x, w)| {
                        let q = 0.5 * (a + b) + 0.5 * (b - a) * x;
                        0.5 * (b - a) * w * self.profile(q) * q.powi(k)
                    })
                    .sum::<f64>()
            })
            .sum()
    }

    /// The normalisation `c_D(W) = h^D S_{D−1} m_{D−1}(W)` of thesis eq. 2.46.
    pub fn normalisation<const D: usize>(self, h: f64) -> f64 {
        h.powi(D as i32) * unit_sphere_area(D) * self.moment(D as i32 - 1)
    }

    /// The normalised SPH kernel `W_h(x)` and its gradient `∇W_h(x)`, given `c = c_D(W)`.
    pub fn value_and_gradient<const D: usize>(
        self,
        x: &Point<D>,
        h: f64,
        c: f64,
    ) -> (f64, Point<D>) {
        let r = x.norm();
        let q = r / h;
        let value = self.profile(q) / c;
        let gradient = if r > 0.0 {
            x * (self.derivative(q) / (c * h * r))
        } else {
            Point::zeros()
        };
        (value, gradient)
    }
}

/// A least-squares weight `w(q)`, regular (a kernel profile) or singular (`w(0) = ∞`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Weight {
    /// A kernel profile, finite at the centre.
    Regular(Kernel),
    /// The singular weight `(1 − q)^2 / q^2`, infinite at `q = 0`; it gives MLS the delta
    /// property and makes DMLS interpolate at its centre (thesis App. D, Prop. 2.5).
    Singular,
}

impl Default for Weight {
    fn default() -> Self {
        Weight::Regular(Kernel::WendlandC2)
    }
}

impl Weight {
    /// Whether `w(0) = ∞`.
    pub fn is_singular(self) -> bool {
        matches!(self, Weight::Singular)
    }

    /// `w(q)`; `+∞` at `q = 0` for a singular weight, zero for `q ≥ 1`.
    pub fn value(self, q: f64) -> f64 {
        match self {
            Weight::Regular(kernel) => kernel.profile(q),
            Weight::Singular if q >= 1.0 => 0.0,
            Weight::Singular => ((1.0 - q) / q).powi(2),
        }
    }

    /// `w'(q)` (for `q > 0` in the singular case).
    pub fn derivative(self, q: f64) -> f64 {
        match self {
            Weight::Regular(kernel) => kernel.derivative(q),
            Weight::Singular if q >= 1.0 => 0.0,
            Weight::Singular => -2.0 * (1.0 - q) / (q * q * q),
        }
    }
}

/// Ten-point Gauss–Legendre nodes and weights on `[−1, 1]`.
pub(crate) const GAUSS_LEGENDRE_10: [(f64, f64); 10] = [
    (-0.973_906_528_517_171_7, 0.066_671_344_308_688_14),
    (-0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (-0.679_409_568_299_024_4, 0.219_086_362_515_982_04),
    (-0.433_395_394_129_247_2, 0.269_266_719_309_996_35),
    (-0.148_874_338_981_631_2, 0.295_524_224_714_752_87),
    (0.148_874_338_981_631_2, 0.295_524_224_714_752_87),
    (0.433_395_394_129_247_2, 0.269_266_719_309_996_35),
    (0.679_409_568_299_024_4, 0.219_086_362_515_982_04),
    (0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (0.973_906_528_517_171_7, 0.066_671_344_308_688_14),
];

#[cfg(test)]
mod tests {
    use super::*;

    const KERNELS: [Kernel; 3] = [Kernel::WendlandC2, Kernel::WendlandC4, Kernel::CubicSpline];

    #[test]
    fn wendland_c2_moment_has_closed_form() {
        // m_1 = 1/14, so c_2 = π h² / 7 (digest §6).
        assert!((Kernel::WendlandC2.moment(1) - 1.0 / 14.0).abs() < 1e-15);
        let c = Kernel::WendlandC2.normalisation::<2>(1.0);
        assert!((c - std::f64::consts::PI / 7.0).abs() < 1e-14);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for kernel in KERNELS {
            for k in 1..40 {
                let q = k as f64 / 40.0 - 0.013;
                let fd = (kernel.profile(q + 1e-6) - kernel.profile(q - 1e-6)) / 2e-6;
                assert!(
                    (fd - kernel.derivative(q)).abs() < 1e-6 * (1.0 + fd.abs()),
                    "{kernel:?} {q}"
                );
            }
        }
        for q in [0.1, 0.4, 0.8] {
            let w = Weight::Singular;
            let fd = (w.value(q + 1e-7) - w.value(q - 1e-7)) / 2e-7;
            assert!((fd - w.derivative(q)).abs() < 1e-5 * fd.abs());
        }
    }

    #[test]
    fn profiles_are_continuous_decreasing_and_vanish_at_one() {
        for kernel in KERNELS {
            assert!(kernel.profile(1.0).abs() < 1e-15 && kernel.profile(1.0 - 1e-9) < 1e-12);
            assert!(kernel.derivative(0.0).abs() < 1e-15, "smooth at the centre");
            let values: Vec<f64> = (0..=100).map(|k| kernel.profile(k as f64 / 100.0)).collect();
            assert!(values.windows(2).all(|w| w[1] <= w[0]), "{kernel:?}");
        }
        // The spline's two pieces meet at q = 1/2.
        let k = Kernel::CubicSpline;
        assert!((k.profile(0.5 - 1e-12) - k.profile(0.5)).abs() < 1e-9);
    }

    /// Midpoint sum of `W_h` over a lattice covering the support.
    fn lattice_integral<const D: usize>(kernel: Kernel, h: f64, cells: usize) -> f64 {
        let c = kernel.normalisation::<D>(h);
        let step = 2.0 * h / cells as f64;
        let total = cells.pow(D as u32);
        (0..total)
            .map(|flat| {
                let mut rest = flat;
                let x = Point::<D>::from_fn(|_, _| {
                    let k = rest % cells;
                    rest /= cells;
                    -h + (k as f64 + 0.5) * step
                });
                kernel.value_and_gradient(&x, h, c).0
            })
            .sum::<f64>()
            * step.powi(D as i32)
    }

    #[test]
    fn normalised_kernels_integrate_to_one_in_2d_and_3d() {
        // Midpoint rule on a lattice: error O(step²) ≈ 1e-4 at these sizes.
        for kernel in KERNELS {
            assert!(
                (lattice_integral::<2>(kernel, 0.7, 400) - 1.0).abs() < 2e-4,
                "{kernel:?}"
            );
            assert!(
                (lattice_integral::<3>(kernel, 0.7, 120) - 1.0).abs() < 2e-3,
                "{kernel:?}"
            );
        }
    }

    #[test]
    fn singular_weight_is_flagged() {
        assert!(Weight::Singular.is_singular() && Weight::Singular.value(0.0).is_infinite());
        assert!(!Weight::Regular(Kernel::WendlandC2).is_singular());
    }
}
