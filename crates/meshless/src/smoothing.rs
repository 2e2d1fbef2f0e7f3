//! The support-radius rule, written once: how the smoothing length `h` (the kernel's support
//! radius, DESIGN §3) follows the density of a cloud.
//!
//! With `n` nodes in a domain of measure `|Ω|`, the node spacing is `s = (|Ω|/n)^{1/D}` and a
//! ball of radius `h` holds about `ω_D h^D n / |Ω|` nodes (`ω_D` the volume of the unit ball).
//! The rule is one of
//! - [`SmoothingRule::Neighbours`] `F`: `h = F (|Ω|/(ω_D n))^{1/D}`, so that a support holds
//!   about `F^D` nodes whatever `D` — the convention of case files (`[smoothing] factor`) and
//!   of `meshless operators --support-factor`;
//! - [`SmoothingRule::Spacing`] `F_s`: `h = F_s s`, the alternative (`--h-factor` of
//!   `meshless operators`, `[smoothing] spacing_factor`); `F = F_s ω_D^{1/D}`, so the 2-D
//!   default `F_s = 4/√π` is `F = 4`, the thesis's 16 neighbours;
//! - [`SmoothingRule::Radius`]: a fixed `h`.

use crate::geometry::unit_ball_volume;
use crate::{Error, Result};

/// The default neighbour factor `F` of a Poisson solve in `d` dimensions: 4 in 2-D (about 16
/// neighbours, thesis §4.2) and 3.55 in 3-D (about 45; smaller supports give boundary nodes
/// negative SFEM volumes, see `tests/poisson_3d.rs`).
pub fn default_solve_factor(d: usize) -> f64 {
    if d == 2 {
        4.0
    } else {
        3.55
    }
}

/// The default spacing factor `F_s` of `meshless operators` in `d` dimensions: `4/√π` in 2-D
/// (16 neighbours) and 2 in 3-D (about 33).
pub fn default_operators_spacing_factor(d: usize) -> f64 {
    if d == 2 {
        4.0 / std::f64::consts::PI.sqrt()
    } else {
        2.0
    }
}

/// How the support radius `h` follows the cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SmoothingRule {
    /// A fixed support radius.
    Radius(f64),
    /// `h = F (|Ω|/(ω_D n))^{1/D}`: about `F^D` nodes per support.
    Neighbours(f64),
    /// `h = F_s (|Ω|/n)^{1/D}`: `F_s` node spacings.
    Spacing(f64),
}

impl SmoothingRule {
    /// The rule's parameter, checked: a positive finite number.
    ///
    /// # Errors
    /// [`Error::InvalidLength`] naming the parameter.
    pub fn validated(self) -> Result<Self> {
        let (name, value) = match self {
            SmoothingRule::Radius(h) => ("the support radius h", h),
            SmoothingRule::Neighbours(f) => ("the support factor", f),
            SmoothingRule::Spacing(f) => ("the spacing factor", f),
        };
        if value > 0.0 && value.is_finite() {
            Ok(self)
        } else {
            Err(Error::InvalidLength { name, value })
        }
    }

    /// The support radius for `n_nodes` nodes in `D` dimensions in a domain of measure
    /// `measure`.
    pub fn radius<const D: usize>(self, measure: f64, n_nodes: usize) -> f64 {
        let root = |volume: f64| volume.powf(1.0 / D as f64);
        match self {
            SmoothingRule::Radius(h) => h,
            SmoothingRule::Neighbours(f) => {
                f * root(measure / (unit_ball_volume(D) * n_nodes as f64))
            }
            SmoothingRule::Spacing(f) => f * root(measure / n_nodes as f64),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_factors_describe_the_same_radius() {
        // 2-D: F_s = 4/√π is F = 4; 3-D: F = F_s ω_3^{1/3}.
        let (measure, n) = (2.0, 900);
        let spacing = SmoothingRule::Spacing(default_operators_spacing_factor(2));
        let neighbours = SmoothingRule::Neighbours(4.0);
        let (a, b) = (
            spacing.radius::<2>(measure, n),
            neighbours.radius::<2>(measure, n),
        );
        assert!((a - b).abs() <= 1e-15 * a, "{a} {b}");
        let f = 2.0 * unit_ball_volume(3).cbrt();
        let (a, b) = (
            SmoothingRule::Spacing(2.0).radius::<3>(measure, n),
            SmoothingRule::Neighbours(f).radius::<3>(measure, n),
        );
        assert!((a - b).abs() <= 1e-15 * a, "{a} {b}");
        assert_eq!(SmoothingRule::Radius(0.1).radius::<3>(measure, n), 0.1);
    }

    #[test]
    fn bad_parameters_are_refused() {
        for rule in [
            SmoothingRule::Radius(0.0),
            SmoothingRule::Neighbours(-1.0),
            SmoothingRule::Spacing(f64::NAN),
        ] {
            assert!(matches!(rule.validated(), Err(Error::InvalidLength { .. })));
        }
    }
}
