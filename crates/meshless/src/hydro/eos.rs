//! Barotropic equations of state `P(ρ)` with their specific internal energy `u(ρ)`, related by
//! `P = ρ² u'(ρ)` (thesis App. G, eq. G.8), so that `H = Σ_i m_i (½|v_i|² + u(ρ_i))` is the
//! energy that the momentum equation (G.9) conserves; and the ideal gas `P = (γ−1)ρe`, whose
//! specific internal energy `e_i` each particle carries (its energy equation is in
//! [`super::dynamics`]).

use serde::{Deserialize, Serialize};

/// Which law (names in case files: `linear`, `tait`, `isentropic`, `ideal-gas`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EquationOfStateKind {
    /// Weakly compressible, `P = c₀²(ρ − ρ₀) + P₀`.
    #[default]
    Linear,
    /// Tait (Cole), `P = B((ρ/ρ₀)^γ − 1) + P₀` with `B = ρ₀c₀²/γ`.
    Tait,
    /// Isentropic ideal gas, `P = Kρ^γ` with `K = c₀²/(γρ₀^{γ−1})` (sound speed `c₀` at `ρ₀`).
    Isentropic,
    /// Ideal gas, `P = (γ−1)ρe` with the specific internal energy `e` of each particle
    /// ([`EquationOfState::gas_pressure`]). Where a density alone is given (the barotropic
    /// methods of [`EquationOfState`]) it is the isentrope through `ρ₀` with sound speed `c₀`,
    /// the [`EquationOfStateKind::Isentropic`] law.
    IdealGas,
}

/// A barotropic equation of state with reference density `ρ₀`, sound speed `c₀` at `ρ₀`,
/// background pressure `P₀` (linear and Tait laws) and exponent `γ` (Tait and isentropic).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquationOfState {
    /// The law.
    pub kind: EquationOfStateKind,
    /// `ρ₀`.
    pub density: f64,
    /// `c₀`.
    pub sound_speed: f64,
    /// `P₀` (not used by the isentropic law).
    pub background_pressure: f64,
    /// `γ` (not used by the linear law).
    pub gamma: f64,
}

impl EquationOfState {
    fn tait_b(&self) -> f64 {
        self.density * self.sound_speed * self.sound_speed / self.gamma
    }

    fn isentropic_k(&self) -> f64 {
        self.sound_speed * self.sound_speed / (self.gamma * self.density.powf(self.gamma - 1.0))
    }

    /// `P(ρ)`.
    pub fn pressure(&self, rho: f64) -> f64 {
        let (c, rho0, p0, g) = (
            self.sound_speed,
            self.density,
            self.background_pressure,
            self.gamma,
        );
        match self.kind {
            EquationOfStateKind::Linear => c * c * (rho - rho0) + p0,
            EquationOfStateKind::Tait => self.tait_b() * ((rho / rho0).powf(g) - 1.0) + p0,
            EquationOfStateKind::Isentropic | EquationOfStateKind::IdealGas => {
                self.isentropic_k() * rho.powf(g)
            }
        }
    }

    /// The density of pressure `p`, the inverse of [`EquationOfState::pressure`] (`None` where
    /// the law has no such density).
    pub fn density_at(&self, p: f64) -> Option<f64> {
        let (c, rho0, p0, g) = (
            self.sound_speed,
            self.density,
            self.background_pressure,
            self.gamma,
        );
        let rho = match self.kind {
            EquationOfStateKind::Linear => rho0 + (p - p0) / (c * c),
            EquationOfStateKind::Tait => rho0 * ((p - p0) / self.tait_b() + 1.0).powf(1.0 / g),
            EquationOfStateKind::Isentropic | EquationOfStateKind::IdealGas => {
                (p / self.isentropic_k()).powf(1.0 / g)
            }
        };
        (rho.is_finite() && rho > 0.0).then_some(rho)
    }

    /// The specific internal energy `u(ρ) = ∫ P(s)/s² ds`, zero at `ρ₀` for the linear and Tait
    /// laws and `Kρ^{γ−1}/(γ−1)` for the isentropic one:
    ///
    /// - linear: `u = c₀² ln(ρ/ρ₀) + (c₀²ρ₀ − P₀)(1/ρ − 1/ρ₀)`;
    /// - Tait: `u = B(ρ^{γ−1} − ρ₀^{γ−1})/((γ−1)ρ₀^γ) + (B − P₀)(1/ρ − 1/ρ₀)`.
    pub fn internal_energy(&self, rho: f64) -> f64 {
        let (c, rho0, p0, g) = (
            self.sound_speed,
            self.density,
            self.background_pressure,
            self.gamma,
        );
        match self.kind {
            EquationOfStateKind::Linear => {
                c * c * (rho / rho0).ln() + (c * c * rho0 - p0) * (1.0 / rho - 1.0 / rho0)
            }
            EquationOfStateKind::Tait => {
                let b = self.tait_b();
                b * (rho.powf(g - 1.0) - rho0.powf(g - 1.0)) / ((g - 1.0) * rho0.powf(g))
                    + (b - p0) * (1.0 / rho - 1.0 / rho0)
            }
            EquationOfStateKind::Isentropic | EquationOfStateKind::IdealGas => {
                self.isentropic_k() * rho.powf(g - 1.0) / (g - 1.0)
            }
        }
    }

    /// The sound speed `c(ρ) = √(dP/dρ)`.
    pub fn sound_speed_at(&self, rho: f64) -> f64 {
        let (c, rho0, g) = (self.sound_speed, self.density, self.gamma);
        match self.kind {
            EquationOfStateKind::Linear => c,
            EquationOfStateKind::Tait
            | EquationOfStateKind::Isentropic
            | EquationOfStateKind::IdealGas => c * (rho / rho0).powf(0.5 * (g - 1.0)),
        }
    }

    /// Whether the law is the ideal gas, whose state needs `e` besides `ρ`.
    pub fn is_ideal_gas(&self) -> bool {
        self.kind == EquationOfStateKind::IdealGas
    }

    /// The ideal-gas pressure `(γ−1)ρe`.
    pub fn gas_pressure(&self, rho: f64, e: f64) -> f64 {
        (self.gamma - 1.0) * rho * e
    }

    /// The ideal-gas sound speed `√(γP/ρ) = √(γ(γ−1)e)` (0 for `e ≤ 0`).
    pub fn gas_sound_speed(&self, e: f64) -> f64 {
        (self.gamma * (self.gamma - 1.0) * e).max(0.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pressure_is_rho_squared_du_drho_and_inverts() {
        for kind in [
            EquationOfStateKind::Linear,
            EquationOfStateKind::Tait,
            EquationOfStateKind::Isentropic,
            EquationOfStateKind::IdealGas,
        ] {
            let eos = EquationOfState {
                kind,
                density: 1.3,
                sound_speed: 7.0,
                background_pressure: 2.5,
                gamma: 1.4,
            };
            for rho in [1.1, 1.3, 1.45] {
                let e = 1e-6;
                let du = (eos.internal_energy(rho + e) - eos.internal_energy(rho - e)) / (2.0 * e);
                let p = eos.pressure(rho);
                assert!(
                    (rho * rho * du - p).abs() < 1e-7 * p.abs().max(1.0),
                    "{kind:?}"
                );
                let dp = (eos.pressure(rho + e) - eos.pressure(rho - e)) / (2.0 * e);
                assert!(
                    (dp.sqrt() - eos.sound_speed_at(rho)).abs() < 1e-7,
                    "{kind:?}"
                );
                assert!((eos.density_at(p).unwrap() - rho).abs() < 1e-12, "{kind:?}");
            }
            assert!((eos.sound_speed_at(1.3) - 7.0).abs() < 1e-12);
            if kind == EquationOfStateKind::IdealGas {
                // On its isentrope the gas law gives the barotropic pressure and sound speed.
                let (rho, e) = (1.45, eos.internal_energy(1.45));
                assert!((eos.gas_pressure(rho, e) - eos.pressure(rho)).abs() < 1e-12);
                assert!((eos.gas_sound_speed(e) - eos.sound_speed_at(rho)).abs() < 1e-12);
                assert_eq!(eos.gas_sound_speed(-1.0), 0.0);
            }
        }
    }
}
