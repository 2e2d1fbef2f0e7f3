//! The exact solution of the Riemann problem of the 1-D Euler equations of an ideal gas
//! (Toro, *Riemann Solvers and Numerical Methods for Fluid Dynamics*, 3rd ed., ch. 4), and the
//! periodic double shock tube of `flow = "sod"`.
//!
//! Left state `W_L = (ρ_L, u_L, p_L)` for `x < 0`, right state `W_R` for `x > 0` at `t = 0`.
//! The star pressure `p*` is the root of
//!
//! `f(p) = f_L(p) + f_R(p) + u_R − u_L = 0`,
//!
//! `f_K(p) = (p − p_K) √(A_K / (p + B_K))` for a shock (`p > p_K`), `A_K = 2/((γ+1)ρ_K)`,
//! `B_K = (γ−1)p_K/(γ+1)`; `f_K(p) = 2c_K/(γ−1) ((p/p_K)^{(γ−1)/(2γ)} − 1)` for a rarefaction
//! (Toro 4.6–4.7), found by Newton's method from the two-rarefaction guess (f is increasing and
//! concave, so the iteration converges monotonically); `u* = ½(u_L + u_R) + ½(f_R(p*) − f_L(p*))`.
//! The solution is self-similar in `ξ = x/t` and [`RiemannProblem::sample`] returns it: the
//! outer states, the star states either side of the contact (shock: Toro 4.50/4.57, rarefaction:
//! the isentrope `ρ*_K = ρ_K (p*/p_K)^{1/γ}`), and the inside of a rarefaction fan (Toro 4.56,
//! 4.63).

/// A 1-D ideal-gas state: density, velocity, pressure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasState {
    /// `ρ`.
    pub density: f64,
    /// `u`.
    pub velocity: f64,
    /// `p`.
    pub pressure: f64,
}

impl GasState {
    /// The sound speed `√(γp/ρ)`.
    pub fn sound_speed(&self, gamma: f64) -> f64 {
        (gamma * self.pressure / self.density).sqrt()
    }
}

/// A Riemann problem of an ideal gas of exponent `γ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RiemannProblem {
    /// The state on `x < 0`.
    pub left: GasState,
    /// The state on `x > 0`.
    pub right: GasState,
    /// `γ > 1`.
    pub gamma: f64,
}

/// The star region of a Riemann problem: the pressure and velocity between the two outer
/// waves, and the densities either side of the contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StarState {
    /// `p*`.
    pub pressure: f64,
    /// `u*`, the speed of the contact.
    pub velocity: f64,
    /// `ρ*_L`, left of the contact.
    pub density_left: f64,
    /// `ρ*_R`, right of the contact.
    pub density_right: f64,
}

impl RiemannProblem {
    /// Sod's shock tube: `(ρ, u, p) = (1, 0, 1)` left, `(0.125, 0, 0.1)` right.
    pub fn sod(gamma: f64) -> Self {
        RiemannProblem {
            left: GasState {
                density: 1.0,
                velocity: 0.0,
                pressure: 1.0,
            },
            right: GasState {
                density: 0.125,
                velocity: 0.0,
                pressure: 0.1,
            },
            gamma,
        }
    }

    /// `f_K(p)` and `f_K'(p)` of the wave on the side of state `k`.
    fn wave_function(&self, p: f64, k: &GasState) -> (f64, f64) {
        let g = self.gamma;
        if p > k.pressure {
            let a = 2.0 / ((g + 1.0) * k.density);
            let b = (g - 1.0) / (g + 1.0) * k.pressure;
            let root = (a / (p + b)).sqrt();
            let value = (p - k.pressure) * root;
            (value, root * (1.0 - 0.5 * (p - k.pressure) / (p + b)))
        } else {
            let c = k.sound_speed(g);
            let ratio = p / k.pressure;
            let value = 2.0 * c / (g - 1.0) * (ratio.powf(0.5 * (g - 1.0) / g) - 1.0);
            let slope = ratio.powf(-0.5 * (g + 1.0) / g) / (k.density * c);
            (value, slope)
        }
    }

    /// The star state, or `None` when the data make a vacuum (`2(c_L + c_R)/(γ−1) ≤ u_R − u_L`)
    /// or are not physical (a non-positive density or pressure, `γ ≤ 1`).
    pub fn star(&self) -> Option<StarState> {
        let g = self.gamma;
        let (l, r) = (&self.left, &self.right);
        let physical = |s: &GasState| {
            s.density > 0.0 && s.pressure > 0.0 && s.density.is_finite() && s.pressure.is_finite()
        };
        if !(g > 1.0 && g.is_finite() && physical(l) && physical(r)) {
            return None;
        }
        let (cl, cr) = (l.sound_speed(g), r.sound_speed(g));
        let du = r.velocity - l.velocity;
        if 2.0 * (cl + cr) / (g - 1.0) <= du {
            return None;
        }
        // The two-rarefaction guess (Toro 4.46): exact when both waves are rarefactions.
        let z = 0.5 * (g - 1.0) / g;
        let guess = ((cl + cr - 0.5 * (g - 1.0) * du)
            / (cl / l.pressure.powf(z) + cr / r.pressure.powf(z)))
        .powf(1.0 / z);
        let mut p = guess.max(1e-12 * l.pressure.min(r.pressure));
        for _ in 0..100 {
            let (fl, dl) = self.wave_function(p, l);
            let (fr, dr) = self.wave_function(p, r);
            let next = (p - (fl + fr + du) / (dl + dr)).max(1e-14 * p);
            let change = (next - p).abs() / (0.5 * (next + p));
            p = next;
            if change < 1e-15 {
                break;
            }
        }
        let (fl, _) = self.wave_function(p, l);
        let (fr, _) = self.wave_function(p, r);
        let u = 0.5 * (l.velocity + r.velocity) + 0.5 * (fr - fl);
        let behind = |k: &GasState| {
            let ratio = p / k.pressure;
            if ratio > 1.0 {
                let q = (g - 1.0) / (g + 1.0);
                k.density * (ratio + q) / (q * ratio + 1.0)
            } else {
                k.density * ratio.powf(1.0 / g)
            }
        };
        Some(StarState {
            pressure: p,
            velocity: u,
            density_left: behind(l),
            density_right: behind(r),
        })
    }

    /// The speeds of the leftmost and the rightmost wave fronts (a shock or the head of a
    /// rarefaction), `None` as for [`RiemannProblem::star`].
    pub fn extreme_speeds(&self) -> Option<(f64, f64)> {
        let star = self.star()?;
        let g = self.gamma;
        let shock = |k: &GasState| {
            k.sound_speed(g)
                * (0.5 * (g + 1.0) / g * star.pressure / k.pressure + 0.5 * (g - 1.0) / g).sqrt()
        };
        let (l, r) = (&self.left, &self.right);
        let left = if star.pressure > l.pressure {
            l.velocity - shock(l)
        } else {
            l.velocity - l.sound_speed(g)
        };
        let right = if star.pressure > r.pressure {
            r.velocity + shock(r)
        } else {
            r.velocity + r.sound_speed(g)
        };
        Some((left, right))
    }

    /// The solution at `ξ = x/t` (`ξ = ±∞` gives the initial states), `None` as for
    /// [`RiemannProblem::star`].
    pub fn sample(&self, xi: f64) -> Option<GasState> {
        let star = self.star()?;
        let g = self.gamma;
        let (p, u) = (star.pressure, star.velocity);
        let (l, r) = (&self.left, &self.right);
        let state = |density, velocity, pressure| GasState {
            density,
            velocity,
            pressure,
        };
        let exponent = 2.0 / (g - 1.0);
        let fan = 2.0 / (g + 1.0);
        let result = if xi <= u {
            let c = l.sound_speed(g);
            if p > l.pressure {
                let speed = l.velocity
                    - c * (0.5 * (g + 1.0) / g * p / l.pressure + 0.5 * (g - 1.0) / g).sqrt();
                if xi <= speed {
                    *l
                } else {
                    state(star.density_left, u, p)
                }
            } else {
                let head = l.velocity - c;
                let tail = u - c * (p / l.pressure).powf(0.5 * (g - 1.0) / g);
                if xi <= head {
                    *l
                } else if xi >= tail {
                    state(star.density_left, u, p)
                } else {
                    let base = fan + (g - 1.0) / ((g + 1.0) * c) * (l.velocity - xi);
                    state(
                        l.density * base.powf(exponent),
                        fan * (c + 0.5 * (g - 1.0) * l.velocity + xi),
                        l.pressure * base.powf(g * exponent),
                    )
                }
            }
        } else {
            let c = r.sound_speed(g);
            if p > r.pressure {
                let speed = r.velocity
                    + c * (0.5 * (g + 1.0) / g * p / r.pressure + 0.5 * (g - 1.0) / g).sqrt();
                if xi >= speed {
                    *r
                } else {
                    state(star.density_right, u, p)
                }
            } else {
                let head = r.velocity + c;
                let tail = u + c * (p / r.pressure).powf(0.5 * (g - 1.0) / g);
                if xi >= head {
                    *r
                } else if xi <= tail {
                    state(star.density_right, u, p)
                } else {
                    let base = fan - (g - 1.0) / ((g + 1.0) * c) * (r.velocity - xi);
                    state(
                        r.density * base.powf(exponent),
                        fan * (-c + 0.5 * (g - 1.0) * r.velocity + xi),
                        r.pressure * base.powf(g * exponent),
                    )
                }
            }
        };
        Some(result)
    }

    /// The periodic double tube on `[0, 1)` of `flow = "sod"`: the left state on `[0, ½)`, the
    /// right state on `[½, 1)`, so that the problem itself sits at `x = ½` and its mirror
    /// image at `x = 0 ≡ 1`; the solution at `(x, t)` while the waves of the two interfaces
    /// have not met (`t ≤ ¼ / max |wave speed|`, [`RiemannProblem::double_tube_end`]).
    pub fn double_tube(&self, x: f64, t: f64) -> Option<GasState> {
        let x = x.rem_euclid(1.0);
        let at = |offset: f64| {
            if t > 0.0 {
                self.sample(offset / t)
            } else {
                self.sample(if offset < 0.0 {
                    f64::NEG_INFINITY
                } else {
                    f64::INFINITY
                })
            }
        };
        if (0.25..0.75).contains(&x) {
            at(x - 0.5)
        } else {
            // The mirror image: the left state lies right of x = 0.
            let offset = if x >= 0.75 { x - 1.0 } else { x };
            at(-offset).map(|s| GasState {
                velocity: -s.velocity,
                ..s
            })
        }
    }

    /// The tube `[0, 1]` between two walls of `flow = "sod"` with `boundary = "walls"`: the
    /// left state on `[0, ½)`, the right state on `[½, 1]`, the solution at `(x, t)` while no
    /// wave has reached a wall (`t ≤ ½ / max |wave speed|`, [`RiemannProblem::wall_tube_end`]).
    pub fn wall_tube(&self, x: f64, t: f64) -> Option<GasState> {
        let offset = x - 0.5;
        if t > 0.0 {
            self.sample(offset / t)
        } else {
            self.sample(if offset < 0.0 {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            })
        }
    }

    /// The time at which the fastest wave of the wall tube reaches a wall (half the tube over
    /// the fastest wave speed).
    pub fn wall_tube_end(&self) -> Option<f64> {
        let (left, right) = self.extreme_speeds()?;
        Some(0.5 / left.abs().max(right.abs()))
    }

    /// The time at which the fastest waves of the two interfaces of the double tube meet
    /// (a quarter of the box over the fastest wave speed).
    pub fn double_tube_end(&self) -> Option<f64> {
        let (left, right) = self.extreme_speeds()?;
        Some(0.25 / left.abs().max(right.abs()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sod_star_state_is_the_textbook_one() {
        // Toro Table 4.2, test 1 (Sod): p* = 0.30313, u* = 0.92745, ρ*L = 0.42632,
        // ρ*R = 0.26557.
        let star = RiemannProblem::sod(1.4).star().unwrap();
        assert!((star.pressure - 0.30313).abs() < 1e-4, "{star:?}");
        assert!((star.velocity - 0.92745).abs() < 1e-4, "{star:?}");
        assert!((star.density_left - 0.42632).abs() < 1e-4, "{star:?}");
        assert!((star.density_right - 0.26557).abs() < 1e-4, "{star:?}");
        // The shock speed of Sod's problem, 1.75216.
        let (left, right) = RiemannProblem::sod(1.4).extreme_speeds().unwrap();
        assert!((right - 1.75216).abs() < 1e-4, "{right}");
        assert!((left + 1.4f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn the_double_tube_conserves_mass_momentum_and_energy() {
        // ∫ρ, ∫ρu, ∫(½ρu² + p/(γ−1)) over the periodic box stay at their initial values
        // (0.5625, 0, 1.375): a wrong star state, fan or shock speed breaks one of them.
        let problem = RiemannProblem::sod(1.4);
        let end = problem.double_tube_end().unwrap();
        assert!((end - 0.25 / 1.75216).abs() < 1e-4);
        let n = 400_000;
        for t in [0.0, 0.05, 0.1, end] {
            let (mut mass, mut momentum, mut energy) = (0.0, 0.0, 0.0);
            for k in 0..n {
                let s = problem.double_tube((k as f64 + 0.5) / n as f64, t).unwrap();
                mass += s.density / n as f64;
                momentum += s.density * s.velocity / n as f64;
                energy += (0.5 * s.density * s.velocity * s.velocity + s.pressure / 0.4) / n as f64;
            }
            assert!((mass - 0.5625).abs() < 1e-5, "t = {t}: mass {mass}");
            assert!(momentum.abs() < 1e-5, "t = {t}: momentum {momentum}");
            assert!((energy - 1.375).abs() < 1e-5, "t = {t}: energy {energy}");
        }
    }

    #[test]
    fn the_fan_joins_its_neighbours_continuously_and_vacuum_is_refused() {
        let problem = RiemannProblem::sod(1.4);
        let star = problem.star().unwrap();
        let c = 1.4f64.sqrt();
        let tail = star.velocity - c * (star.pressure).powf(0.2 / 1.4);
        let eps = 1e-9;
        for (a, b) in [(-c - eps, -c + eps), (tail - eps, tail + eps)] {
            let (sa, sb) = (problem.sample(a).unwrap(), problem.sample(b).unwrap());
            assert!((sa.density - sb.density).abs() < 1e-7, "{sa:?} {sb:?}");
            assert!((sa.velocity - sb.velocity).abs() < 1e-7);
            assert!((sa.pressure - sb.pressure).abs() < 1e-7);
        }
        // Two strong rarefactions pulling apart faster than 2(c_L + c_R)/(γ−1).
        let mut apart = problem;
        apart.left.velocity = -10.0;
        apart.right.velocity = 10.0;
        assert!(apart.star().is_none() && apart.sample(0.0).is_none());
        assert!(RiemannProblem::sod(1.0).star().is_none());
    }
}
