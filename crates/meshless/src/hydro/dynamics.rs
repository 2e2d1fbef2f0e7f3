//! The particle system of App. G and its leapfrog integrator.
//!
//! Particle `i` carries a constant mass `m_i = ρ_i V_i(X)` (mass conservation, G.1–G.3), so its
//! density is `ρ_i = m_i / V_i(X)` with the volumes of any [`VolumeFunction`]. The momentum
//! equation (G.9), the Euler–Lagrange equation of `L = Σ_i m_i(½|v_i|² − u(ρ_i))` (G.8), is
//!
//! `m_i dv_i/dt = Σ_j P_j ∂V_j/∂x_i + F^ν_i`,
//!
//! with `P_j = ρ_j² u'(ρ_j)` from a barotropic [`EquationOfState`]. The extracted thesis text
//! writes (G.4) as `ρ dv/dt = −∇*·σ`; the sign is the other one, `ρ_i dv_i/dt = −∇*_i P`, as
//! the variational form (G.9) shows. For SPH volumes `V_i = 1/Σ_j W_ij` it is the
//! number-density form `F_i = −Σ_j (P_i V_i² + P_j V_j²) ∇_i W_ij`.
//!
//! Conservation (no boundary): `Σ_i F_i = Σ_j P_j Σ_i ∂V_j/∂x_i = 0` because `V` is
//! translation invariant (G.5), `Σ_i x_i × F_i = 0` because it is rotation invariant (G.6),
//! and `H = Σ_i m_i(½|v_i|² + u(ρ_i))` is constant because `d(m_i u_i)/dt = −P_i dV_i/dt`,
//! `dV_i/dt = Σ_j ∂V_i/∂x_j · v_j` (G.3).
//!
//! The viscous force `F^ν` is pairwise antisymmetric, so it conserves momentum; two forms:
//!
//! - [`ViscousForm::Morris`] (Morris et al. 1997), the default:
//!   `F^ν_i = Σ_j 2 μ_ij V_i V_j (x_ij · ∇_i W_ij)/(r_ij² + η²) v_ij`, `μ_ij = ν(ρ_i + ρ_j)/2`,
//!   which tends to `μ∇²v`. It involves only second moments of the cloud, which are isotropic on
//!   a Cartesian lattice, so it is accurate there (1–2 % at `h = 3Δx`); its pair forces are
//!   along `v_ij`, not `x_ij`, so it does not conserve angular momentum.
//! - [`ViscousForm::Central`] (Monaghan 2005, Español & Revenga 2003):
//!   `F^ν_i = Σ_j 2(D+2) μ_ij V_i V_j (v_ij · x_ij)/(r_ij² + η²) ∇_i W_ij`, which tends to
//!   `μ(∇²v + 2∇(∇·v))`. Its pair forces are central, so it conserves angular momentum too
//!   (G.6), but it involves fourth moments, which a square lattice does not make isotropic: at
//!   `h = 3Δx` it under-estimates the shear viscosity by 13 % whatever the resolution (measured
//!   by the suite's shear test).
//! - artificial viscosity (Monaghan 1992), for shocks: `F^Π_i = −Σ_j m_i m_j Π_ij ∇_i W_ij`,
//!   `Π_ij = −α c̄_ij μ_ij / ρ̄_ij` with `μ_ij = (h/2) v_ij·x_ij/(r_ij² + η²)` for approaching
//!   pairs (`v_ij·x_ij < 0`), zero otherwise.
//!
//! Here `x_ij = x_i − x_j` (the nearest image in a periodic box), `v_ij = v_i − v_j`, `h` the
//! support radius and `η² = 0.0025 h²` (PySPH's `0.01 h_SPH²` with `h_SPH = h/2`).
//!
//! **Ideal gas** (`P_i = (γ−1)ρ_i e_i`, [`EquationOfStateKind::IdealGas`]): each particle
//! carries its specific internal energy `e_i`. App. G's Lagrangian (G.8) with `u` replaced by
//! `e_i(ρ_i, s_i)` at constant specific entropy `s_i` gives the same momentum equation (G.9),
//! `P_i = ρ_i² ∂e_i/∂ρ_i`, and, from `dρ_i/dt = −(ρ_i/V_i) dV_i/dt` (mass conservation G.1–G.3)
//! and the first law `de = (P/ρ²) dρ`, the compatible energy equation
//!
//! `m_i de_i/dt = −P_i dV_i/dt + q_i = −P_i Σ_j ∂V_i/∂x_j · v_j + q_i`,
//!
//! with `q_i = −½ Σ_j f_ij · v_ij` the heat of the viscous pair forces `f_ij = −f_ji` (physical
//! and artificial). The semi-discrete system conserves `H = Σ_i (½ m_i|v_i|² + m_i e_i)`
//! exactly: `dH/dt = Σ_i v_i · Σ_j P_j ∂V_j/∂x_i − Σ_i P_i Σ_j ∂V_i/∂x_j · v_j
//! + Σ_i v_i · F^ν_i + Σ_i q_i`, where the first two sums are the same double sum and
//! `Σ_i q_i = −½ Σ_ij f_ij · (v_i − v_j) = −Σ_i v_i · F^ν_i` by antisymmetry. For SPH volumes
//! `−P_i dV_i/dt = P_i V_i² Σ_j v_ij · ∇_i W_ij`, the classical SPH energy equation of the
//! number-density form. The step integrates the adiabatic part exactly along the drift
//! (`e_i ∝ V_i^{1−γ}`, i.e. `P_i/ρ_i^γ` constant), so without viscosity the step is the
//! symplectic leapfrog of the Hamiltonian `H(X)` and the energy error is bounded and `O(Δt²)`.
//!
//! **Viscous heat with a second-order energy error.** A kick of length `τ = ½Δt` changes
//! `½m_i|v_i|²` by exactly `τ F_i · v̄_i`, `v̄ = ½(v + v')` its time-centred velocity; for the
//! pairwise viscous part `Σ_i F^ν_i · v̄_i = ½ Σ_ij f_ij · (v̄_i − v̄_j)`, so the kick's heat
//! `τ q̄_i`, `q̄_i = −½ Σ_j f_ij · (v̄_i − v̄_j)` ([`Evaluation::kick_heating`]), makes
//! `Σ ½m|v|² + m e` change by exactly zero for the viscous forces, whatever `τ`. (With the
//! velocities of the force evaluation instead, each kick leaves an `O(τ²)` residue and the
//! energy error is first order.) The pressure part must stay the leapfrog of one energy: the
//! drift keeps the entropic functions `A_i` that the pressures of the kick before it had, and
//! the kick after it uses the pressures at the drift's end with the same `A_i`. So both heats
//! of a step go into `e_i` at its end, at fixed positions, and the pressures and pressure
//! forces are recomputed from the heated energies before the next step's first kick. Each step
//! is then the symplectic leapfrog of `H` with one set of `A_i` plus exactly
//! energy-conserving viscous kicks and heat, and the energy error is `O(Δt²)` (the suite
//! measures a ratio ≈ 4 when `Δt` is halved, artificial viscosity on). For a barotropic law the
//! same centred work is summed into [`Simulation::dissipated`].
//!
//! The integrator is velocity Verlet (kick–drift–kick leapfrog), symplectic and time-reversible
//! for the inviscid system, so the energy error is bounded and `O(Δt²)`; it conserves momentum
//! and angular momentum exactly in exact arithmetic. Velocity-dependent (viscous) forces of a
//! step's end are evaluated with the half-step velocity.

use super::eos::{EquationOfState, EquationOfStateKind};
use super::pairs::PairList;
use crate::kernel::Kernel;
use crate::neighbors::PeriodicBox;
use crate::sparse::Graph;
use crate::volume::wall_sph::reflect;
use crate::volume::{VolumeFunction, WallBox};
use crate::{Error, Point, Result};
use rayon::prelude::*;

/// Where the particles move: free space (a cluster without boundary) or a periodic box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Space<const D: usize> {
    /// `R^D`, no boundary.
    Free,
    /// A periodic box (positions are kept wrapped into it).
    Periodic(PeriodicBox<D>),
    /// A box of reflecting walls: the volumes and forces include the particles' mirror ghosts
    /// ([`crate::volume::WallSphVolumes`]; the pair evaluation only).
    Walls(WallBox<D>),
}

impl<const D: usize> Space<D> {
    /// `x_j − x_i`, the nearest image in a periodic box.
    pub fn separation(&self, xi: &Point<D>, xj: &Point<D>) -> Point<D> {
        match self {
            Space::Free | Space::Walls(_) => xj - xi,
            Space::Periodic(b) => b.minimum_image(&(xj - xi)),
        }
    }

    fn wrap(&self, x: &Point<D>) -> Point<D> {
        match self {
            Space::Free | Space::Walls(_) => *x,
            Space::Periodic(b) => b.wrap(x),
        }
    }
}

/// Which physical viscous force (module doc; names in case files: `morris`, `central`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViscousForm {
    /// Morris et al. (1997): accurate on lattices, conserves momentum.
    #[default]
    Morris,
    /// Monaghan (2005): central, conserves momentum and angular momentum.
    Central,
}

/// The model: volumes, equation of state, space, viscous kernel and coefficients.
#[derive(Debug, Clone)]
pub struct Fluid<const D: usize, V> {
    /// The volume function `V_i(X)`.
    pub volumes: V,
    /// `P(ρ)` and `u(ρ)`.
    pub eos: EquationOfState,
    /// Free space or a periodic box.
    pub space: Space<D>,
    /// The kernel of the viscous terms.
    pub kernel: Kernel,
    /// Its support radius `h`.
    pub h: f64,
    /// The kinematic viscosity `ν ≥ 0`.
    pub viscosity: f64,
    /// The form of the physical viscous force.
    pub viscous_form: ViscousForm,
    /// The artificial-viscosity coefficient `α ≥ 0`.
    pub artificial_viscosity: f64,
    /// The ALE shifting coefficient `α_s ≥ 0` (eq. 3.72): each step moves particle `i` by
    /// `α_s V_i^{(2−D)/D} ∂V_tot/∂x_i = −α_s V_i^{2/D} ∇*_i 1` besides `Δt v_i`, towards a
    /// compatible cloud; velocities are not corrected, so shifting trades exact energy
    /// conservation for order. In 2-D this is the thesis's `α_s V_i ∇*_i 1`; the factor
    /// `V_i^{(2−D)/D}` (one over the particle spacing in 3-D) makes the shift a length in any
    /// dimension, so one `α_s` moves particles by the same fraction of their spacing in 2-D
    /// and 3-D (without it the 3-D Taylor–Green vortex at 24³ was 48 % off at t = 1).
    pub shifting: f64,
    /// The artificial-conductivity coefficient `α_u ≥ 0` (Price 2008; an ideal gas, pair
    /// evaluation only): `m_i de_i/dt += Σ_j m_i m_j α_u v^u_ij (e_i − e_j) ê_ij·∇_i W_ij / ρ̄_ij`,
    /// `v^u_ij = sqrt(|P_i − P_j|/ρ̄_ij)`, `ρ̄_ij = ½(ρ_i + ρ_j)`. Each pair term is antisymmetric
    /// in `(i, j)` (a wall ghost carries its particle's `e`, and the pairs `(i, Mj)` and `(j, Mi)`
    /// are mirror images), so `Σ_i m_i de_i/dt` of it is zero and total energy is conserved
    /// exactly; `ê·∇W < 0`, so heat flows from hot to cold. It smooths the pressure blip of a
    /// contact discontinuity.
    pub artificial_conductivity: f64,
}

/// Positions, velocities and (constant) masses.
#[derive(Debug, Clone, PartialEq)]
pub struct State<const D: usize> {
    /// `x_i`.
    pub positions: Vec<Point<D>>,
    /// `v_i`.
    pub velocities: Vec<Point<D>>,
    /// `m_i = ρ_i V_i(X)`.
    pub masses: Vec<f64>,
    /// The specific internal energies `e_i` of an ideal gas (empty for a barotropic law).
    pub energies: Vec<f64>,
}

/// The thermodynamic input of an evaluation besides the densities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Thermo<'a> {
    /// None: a barotropic law `P(ρ)`.
    Barotropic,
    /// The specific internal energies `e_i` of an ideal gas at the evaluated positions.
    Energies(&'a [f64]),
    /// The entropic functions `A_i = P_i/ρ_i^γ` of an ideal gas, constant along an adiabatic
    /// motion: `e_i = A_i ρ_i^{γ−1}/(γ−1)` at the evaluated densities.
    Entropies(&'a [f64]),
}

/// The fields and forces of one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation<const D: usize> {
    /// `V_i(X)`.
    pub volumes: Vec<f64>,
    /// `ρ_i = m_i / V_i`.
    pub densities: Vec<f64>,
    /// `P(ρ_i)`, or `(γ−1)ρ_i e_i` for an ideal gas.
    pub pressures: Vec<f64>,
    /// The specific internal energies `e_i` of an ideal gas (empty for a barotropic law).
    pub energies: Vec<f64>,
    /// The sound speeds `c_i`.
    pub sound_speeds: Vec<f64>,
    /// `Σ_j P_j ∂V_j/∂x_i`.
    pub pressure_forces: Vec<Point<D>>,
    /// `F^ν_i + F^Π_i`.
    pub viscous_forces: Vec<Point<D>>,
    /// `−Σ_i v_i · (F^ν_i + F^Π_i) ≥ 0`, the rate at which viscosity removes energy.
    pub dissipation: f64,
    /// `q_i = −½ Σ_j f_ij · v_ij`, the heat of the viscous pair forces on particle `i`
    /// (`Σ_i q_i` is the dissipation); an ideal gas adds it to `m_i de_i/dt`.
    pub heating: Vec<f64>,
    /// `∂V_tot/∂x_i = Σ_j ∂V_j/∂x_i`, the direction of ALE shifting.
    pub total_volume_gradient: Vec<Point<D>>,
    /// `m_i de_i/dt` of artificial conductivity ([`Fluid::artificial_conductivity`]; empty
    /// without it).
    pub conduction: Vec<f64>,
    /// The viscous pair forces `f_ij` on each particle `i` (ideal gas with viscosity only;
    /// empty otherwise), from which a kick computes its heat
    /// ([`Evaluation::kick_heating`]).
    pub viscous_pairs: Vec<Vec<PairForce<D>>>,
}

/// One viscous pair force `f_ij` on particle `i` (physical and artificial).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairForce<const D: usize> {
    /// The particle `j` (the source of a wall ghost).
    pub j: u32,
    /// For a wall ghost of `j`: the axes (bits) across which it is mirrored, whose velocity
    /// components are reversed; 0 for `j` itself.
    pub mirror: u8,
    /// `f_ij`.
    pub force: Point<D>,
}

impl<const D: usize> Evaluation<D> {
    /// The heat of a kick whose velocities go from `v` to `v'` under these forces:
    /// `q̄_i = −½ Σ_j f_ij · (v̄_i − v̄_j)` with the kick's time-centred velocities
    /// `v̄ = ½(v + v')` (`v̄_j` mirrored for a wall ghost). Over a kick of length `τ`,
    /// `½m_i|v'_i|² − ½m_i|v_i|² = τ F_i · v̄_i` exactly (`v'_i − v_i = τF_i/m_i`), and
    /// `Σ_i F^ν_i · v̄_i = Σ_ij f_ij · v̄_i = ½ Σ_ij f_ij · (v̄_i − v̄_j)` by `f_ji = −f_ij`,
    /// so the viscous part of the kinetic energy change is `−τ Σ_i q̄_i`: adding `τ q̄_i` to
    /// `m_i e_i` makes `Σ ½m|v|² + m e` change by exactly zero for the viscous forces
    /// (module doc). Zero for every particle when no pair forces were recorded.
    ///
    /// # Panics
    /// If `mid` has not one velocity per particle.
    pub fn kick_heating(&self, mid: &[Point<D>]) -> Vec<f64> {
        if self.viscous_pairs.is_empty() {
            return vec![0.0; mid.len()];
        }
        assert_eq!(
            mid.len(),
            self.viscous_pairs.len(),
            "one velocity per particle"
        );
        self.viscous_pairs
            .par_iter()
            .enumerate()
            .map(|(i, pairs)| {
                pairs
                    .iter()
                    .map(|p| -0.5 * p.force.dot(&(mid[i] - reflect(&mid[p.j as usize], p.mirror))))
                    .sum()
            })
            .collect()
    }

    /// `Σ_j P_j ∂V_j/∂x_i + F^ν_i`, node by node.
    pub fn total_forces(&self) -> Vec<Point<D>> {
        self.pressure_forces
            .iter()
            .zip(&self.viscous_forces)
            .map(|(p, v)| p + v)
            .collect()
    }
}

impl<const D: usize, V> Fluid<D, V> {
    /// The thermodynamic input that `state` gives this fluid's law.
    pub fn thermo_of<'a>(&self, state: &'a State<D>) -> Thermo<'a> {
        if self.eos.is_ideal_gas() {
            Thermo::Energies(&state.energies)
        } else {
            Thermo::Barotropic
        }
    }

    /// Pressures, specific internal energies (ideal gas; empty otherwise) and sound speeds at
    /// `densities`.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] (`equation_of_state`) for an ideal gas without one energy or
    /// entropic function per particle.
    pub fn thermodynamics(
        &self,
        densities: &[f64],
        thermo: Thermo<'_>,
    ) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let eos = &self.eos;
        let n = densities.len();
        if eos.kind != EquationOfStateKind::IdealGas {
            let pressures = densities.iter().map(|&r| eos.pressure(r)).collect();
            let sounds = densities.iter().map(|&r| eos.sound_speed_at(r)).collect();
            return Ok((pressures, Vec::new(), sounds));
        }
        let g = eos.gamma;
        let energies: Vec<f64> = match thermo {
            Thermo::Energies(e) if e.len() == n => e.to_vec(),
            Thermo::Entropies(a) if a.len() == n => densities
                .iter()
                .zip(a)
                .map(|(r, a)| a * r.powf(g - 1.0) / (g - 1.0))
                .collect(),
            _ => {
                return Err(Error::InvalidSetting {
                    key: "equation_of_state",
                    message: format!(
                        "an ideal gas needs the specific internal energy of each of the {n} \
                         particles"
                    ),
                })
            }
        };
        let pressures = densities
            .iter()
            .zip(&energies)
            .map(|(&r, &e)| eos.gas_pressure(r, e))
            .collect();
        let sounds = energies.iter().map(|&e| eos.gas_sound_speed(e)).collect();
        Ok((pressures, energies, sounds))
    }
}

impl<const D: usize, V: VolumeFunction<D>> Fluid<D, V> {
    /// [`Fluid::evaluate_thermo`] for a barotropic law.
    ///
    /// # Errors
    /// As [`Fluid::evaluate_thermo`] (an ideal gas needs its energies).
    ///
    /// # Panics
    /// If the three slices differ in length.
    #[track_caller]
    pub fn evaluate(
        &self,
        positions: &[Point<D>],
        velocities: &[Point<D>],
        masses: &[f64],
    ) -> Result<Evaluation<D>> {
        self.evaluate_thermo(positions, velocities, masses, Thermo::Barotropic)
    }

    /// Volumes, densities, pressures and forces at `positions` with `velocities`.
    ///
    /// The viscous sums run over the stencil of `∂V/∂X`: for SPH volumes the pairs within `h`
    /// (one neighbour search per evaluation).
    ///
    /// # Errors
    /// As [`VolumeFunction::sensitivities`] and [`Fluid::thermodynamics`].
    ///
    /// # Panics
    /// If the three slices differ in length.
    #[track_caller]
    pub fn evaluate_thermo(
        &self,
        positions: &[Point<D>],
        velocities: &[Point<D>],
        masses: &[f64],
        thermo: Thermo<'_>,
    ) -> Result<Evaluation<D>> {
        assert_eq!(
            positions.len(),
            velocities.len(),
            "one velocity per particle"
        );
        assert_eq!(positions.len(), masses.len(), "one mass per particle");
        let sensitivities = self.volumes.sensitivities(positions)?;
        let volumes = sensitivities.volumes;
        let densities: Vec<f64> = masses.iter().zip(&volumes).map(|(m, v)| m / v).collect();
        let (pressures, energies, sound_speeds) = self.thermodynamics(&densities, thermo)?;
        // F_i = Σ_j P_j ∂V_j/∂x_i: row j of ∂V/∂X scattered with weight P_j (a transposed
        // product without building the transpose).
        let derivatives = &sensitivities.node_derivatives;
        let mut pressure_forces = vec![Point::<D>::zeros(); positions.len()];
        let mut total_volume_gradient = vec![Point::<D>::zeros(); positions.len()];
        for (j, p) in pressures.iter().enumerate() {
            let (columns, values) = derivatives.row(j);
            for (&i, d) in columns.iter().zip(values) {
                pressure_forces[i as usize] += d * *p;
                total_volume_gradient[i as usize] += d;
            }
        }
        if self.artificial_conductivity > 0.0 {
            return Err(Error::InvalidSetting {
                key: "artificial_conductivity",
                message: "artificial conductivity is evaluated pair by pair only: use SPH volumes"
                    .into(),
            });
        }
        let viscous = self.viscosity > 0.0 || self.artificial_viscosity > 0.0;
        if viscous && matches!(self.space, Space::Walls(_)) {
            return Err(Error::InvalidSetting {
                key: "boundary",
                message: "the viscous forces of walls (with the ghosts' velocities) are \
                          evaluated pair by pair only: use SPH volumes"
                    .into(),
            });
        }
        let (viscous_forces, heating, viscous_pairs) = if viscous {
            let graph = derivatives.graph();
            let fields = [&volumes[..], &densities, &sound_speeds];
            self.viscous_forces(graph, positions, velocities, masses, fields)
        } else {
            (
                vec![Point::zeros(); positions.len()],
                vec![0.0; positions.len()],
                Vec::new(),
            )
        };
        let dissipation = -velocities
            .iter()
            .zip(&viscous_forces)
            .map(|(v, f)| v.dot(f))
            .sum::<f64>();
        Ok(Evaluation {
            volumes,
            densities,
            pressures,
            energies,
            sound_speeds,
            pressure_forces,
            viscous_forces,
            dissipation,
            heating,
            total_volume_gradient,
            viscous_pairs,
            conduction: Vec::new(),
        })
    }

    /// Whether evaluations record the viscous pair forces: an ideal gas with viscosity,
    /// whose kicks compute their heat from them ([`Evaluation::kick_heating`]).
    pub fn records_pairs(&self) -> bool {
        self.eos.is_ideal_gas() && (self.viscosity > 0.0 || self.artificial_viscosity > 0.0)
    }

    /// The viscous forces and their heat `q_i = −½ Σ_j f_ij · v_ij`; `fields` are the
    /// volumes, densities and sound speeds.
    fn viscous_forces(
        &self,
        graph: &Graph,
        x: &[Point<D>],
        v: &[Point<D>],
        m: &[f64],
        [volumes, rho, sounds]: [&[f64]; 3],
    ) -> ViscousRows<D> {
        let c = self.kernel.normalisation::<D>(self.h);
        let record = self.records_pairs();
        let eta2 = 0.0025 * self.h * self.h;
        let central = 2.0 * (D as f64 + 2.0);
        (0..x.len())
            .into_par_iter()
            .map(|i| {
                let (mut f, mut heat) = (Point::<D>::zeros(), 0.0);
                let mut recorded = Vec::new();
                for &j in graph.row(i) {
                    let j = j as usize;
                    if j == i {
                        continue;
                    }
                    // Every factor is symmetric in (i, j) and ∇_i W_ij is antisymmetric, so the
                    // pair forces cancel exactly.
                    let xij = -self.space.separation(&x[i], &x[j]);
                    let (_, grad) = self.kernel.value_and_gradient(&xij, self.h, c);
                    let vij = v[i] - v[j];
                    let approach = vij.dot(&xij) / (xij.norm_squared() + eta2);
                    let mut scale = 0.0;
                    let mut pair = Point::<D>::zeros();
                    if self.viscosity > 0.0 {
                        let mu = self.viscosity * 0.5 * (rho[i] + rho[j]);
                        match self.viscous_form {
                            ViscousForm::Central => {
                                scale += central * mu * (volumes[i] * volumes[j]) * approach;
                            }
                            ViscousForm::Morris => {
                                let radial = xij.dot(&grad) / (xij.norm_squared() + eta2);
                                pair = vij * (2.0 * mu * (volumes[i] * volumes[j]) * radial);
                            }
                        }
                    }
                    if self.artificial_viscosity > 0.0 && approach < 0.0 {
                        let sound = 0.5 * (sounds[i] + sounds[j]);
                        let pi = -self.artificial_viscosity * sound * (0.5 * self.h) * approach
                            / (0.5 * (rho[i] + rho[j]));
                        scale -= (m[i] * m[j]) * pi;
                    }
                    pair += grad * scale;
                    f += pair;
                    heat -= 0.5 * pair.dot(&vij);
                    if record {
                        recorded.push(PairForce {
                            j: j as u32,
                            mirror: 0,
                            force: pair,
                        });
                    }
                }
                (f, heat, recorded)
            })
            .collect::<Vec<_>>()
            .into_iter()
            .fold(
                (Vec::new(), Vec::new(), Vec::new()),
                |(mut f, mut q, mut p), (fi, qi, pi)| {
                    f.push(fi);
                    q.push(qi);
                    if record {
                        p.push(pi);
                    }
                    (f, q, p)
                },
            )
    }

    /// Sets the specific internal energies of `eval` (an ideal gas at the evaluated
    /// positions) to `energies` and recomputes the pressures, sound speeds and pressure forces
    /// from them (pair by pair on `list` where it applies, through `∂V/∂X` otherwise); the
    /// viscous forces are left as they are.
    ///
    /// # Errors
    /// As [`VolumeFunction::sensitivities`] on the sparse path.
    pub fn reheat(
        &self,
        list: Option<&PairList<D>>,
        positions: &[Point<D>],
        energies: &[f64],
        eval: &mut Evaluation<D>,
    ) -> Result<()> {
        let eos = self.eos;
        eval.energies.clear();
        eval.energies.extend_from_slice(energies);
        for (i, e) in energies.iter().enumerate() {
            eval.pressures[i] = eos.gas_pressure(eval.densities[i], *e);
            eval.sound_speeds[i] = eos.gas_sound_speed(*e);
        }
        match (list, self.sph_pairs()) {
            (Some(list), Some(_)) => {
                eval.pressure_forces =
                    self.pair_pressure_forces(list, &eval.volumes, &eval.pressures);
            }
            _ => {
                let derivatives = self.volumes.sensitivities(positions)?.node_derivatives;
                let mut forces = vec![Point::<D>::zeros(); positions.len()];
                for (j, p) in eval.pressures.iter().enumerate() {
                    let (columns, values) = derivatives.row(j);
                    for (&i, d) in columns.iter().zip(values) {
                        forces[i as usize] += d * *p;
                    }
                }
                eval.pressure_forces = forces;
            }
        }
        Ok(())
    }

    /// The largest stable step: `Δt = courant · h / max_i(c_i + |v_i|)`, and with viscosity at
    /// most `h²/(32ν)` (Morris et al. 1997's `0.125 h_SPH²/ν` with `h_SPH = h/2`).
    pub fn stable_time_step(&self, courant: f64, state: &State<D>, eval: &Evaluation<D>) -> f64 {
        let signal = state
            .velocities
            .iter()
            .zip(&eval.sound_speeds)
            .map(|(v, &c)| c + v.norm())
            .fold(0.0, f64::max);
        let mut dt = courant * self.h / signal.max(f64::MIN_POSITIVE);
        if self.viscosity > 0.0 {
            dt = dt.min(self.h * self.h / (32.0 * self.viscosity));
        }
        dt
    }

    /// `H = Σ_i m_i(½|v_i|² + u(ρ_i))` (`u(ρ_i)` is `e_i` for an ideal gas): (kinetic,
    /// internal).
    pub fn energy(&self, state: &State<D>, eval: &Evaluation<D>) -> (f64, f64) {
        let kinetic = state
            .velocities
            .iter()
            .zip(&state.masses)
            .map(|(v, m)| 0.5 * m * v.norm_squared())
            .sum();
        let internal = if self.eos.is_ideal_gas() {
            state.energies.iter().zip(&state.masses).map(|(e, m)| m * e).sum()
        } else {
            eval.densities
                .iter()
                .zip(&state.masses)
                .map(|(&r, m)| m * self.eos.internal_energy(r))
                .sum()
        };
        (kinetic, internal)
    }
}

/// Adds the conductive `m_i de_i/dt` to the heat of a kick (nothing without conduction).
fn add_conduction(heat: &mut [f64], conduction: &[f64]) {
    for (q, c) in heat.iter_mut().zip(conduction) {
        *q += c;
    }
}

/// The heat `q̄_i` of a kick from `before` to `after` (ideal gas; empty otherwise) and the work
/// `Σ_i F^ν_i · v̄_i` of its viscous forces with the time-centred `v̄ = ½(before + after)`
/// ([`Evaluation::kick_heating`]).
fn kick_heat<const D: usize>(
    eval: &Evaluation<D>,
    before: &[Point<D>],
    after: &[Point<D>],
    gas: bool,
) -> (Vec<f64>, f64) {
    let mid: Vec<Point<D>> = before.iter().zip(after).map(|(a, b)| (a + b) * 0.5).collect();
    let work = mid.iter().zip(&eval.viscous_forces).map(|(v, f)| v.dot(f)).sum();
    let heat = if gas {
        eval.kick_heating(&mid)
    } else {
        Vec::new()
    };
    (heat, work)
}

/// The viscous forces, their heat and (when recorded) the pair forces, particle by particle.
type ViscousRows<const D: usize> = (Vec<Point<D>>, Vec<f64>, Vec<Vec<PairForce<D>>>);

/// A running simulation: the fluid, its state at time `time`, the forces there, and the energy
/// removed by viscosity so far.
#[derive(Debug, Clone)]
pub struct Simulation<const D: usize, V> {
    /// The model.
    pub fluid: Fluid<D, V>,
    /// The particles.
    pub state: State<D>,
    /// Fields and forces at the current state.
    pub evaluation: Evaluation<D>,
    /// The time.
    pub time: f64,
    /// `−Σ_kicks τ Σ_i F^ν_i · v̄_i` so far, the viscous work with each kick's time-centred
    /// velocity ([`Evaluation::kick_heating`]), so that `H + dissipated` changes by no viscous
    /// term (0 for an ideal gas, whose internal energy takes up that heat).
    pub dissipated: f64,
    /// The neighbour list of the pair evaluation ([`Fluid::evaluate_with`]), kept between
    /// steps.
    pub pairs: Option<PairList<D>>,
    /// How many times a particle crossed a wall in a drift and was reflected back
    /// ([`crate::volume::WallBox::reflect_inside`]).
    pub reflections: usize,
}

impl<const D: usize, V: VolumeFunction<D>> Simulation<D, V> {
    /// Starts at `time = 0` (positions are wrapped into a periodic box). Forces are evaluated
    /// by [`Fluid::evaluate_with`]: pair by pair on a reused neighbour list for SPH volumes.
    ///
    /// # Errors
    /// As [`Fluid::evaluate_with`].
    pub fn new(fluid: Fluid<D, V>, mut state: State<D>) -> Result<Self> {
        for x in &mut state.positions {
            *x = fluid.space.wrap(x);
        }
        let mut pairs = None;
        let evaluation = fluid.evaluate_with_thermo(
            &mut pairs,
            &state.positions,
            &state.velocities,
            &state.masses,
            fluid.thermo_of(&state),
        )?;
        Ok(Simulation {
            fluid,
            state,
            evaluation,
            time: 0.0,
            dissipated: 0.0,
            pairs,
            reflections: 0,
        })
    }

    /// One kick–drift–kick step of length `dt`:
    /// `v ← v + ½Δt a(x, v)`, `x ← x + Δt v`, `v ← v + ½Δt a(x, v)`; for an ideal gas also
    /// `e ← e (V(x_old)/V(x_new))^{γ−1}` (the adiabatic energy equation, exactly) over the
    /// drift and, at the end, `e ← e + ½Δt (q̄¹ + q̄²)/m` with the heats of the two kicks at
    /// their time-centred velocities, after which the pressure forces are recomputed
    /// (module doc).
    ///
    /// # Errors
    /// As [`Fluid::evaluate_with_thermo`]; the state is then left at the drifted positions.
    pub fn step(&mut self, dt: f64) -> Result<()> {
        let gas = self.fluid.eos.is_ideal_gas();
        let g = self.fluid.eos.gamma;
        let space = self.fluid.space;
        let shifting = self.fluid.shifting;
        // The entropic functions A_i = P_i/ρ_i^γ that the drift keeps: those of the pressures
        // of this kick's forces.
        let entropies: Vec<f64> = if gas {
            let eval = &self.evaluation;
            self.state
                .energies
                .iter()
                .zip(&eval.densities)
                .map(|(e, rho)| (g - 1.0) * e / rho.powf(g - 1.0))
                .collect()
        } else {
            Vec::new()
        };
        let mut heat = self.half_kick(dt, gas);
        let state = &mut self.state;
        let shifts = &self.evaluation.total_volume_gradient;
        let volumes = &self.evaluation.volumes;
        let exponent = (2.0 - D as f64) / D as f64;
        state
            .positions
            .par_iter_mut()
            .zip(&state.velocities)
            .zip(shifts.par_iter().zip(volumes))
            .for_each(|((x, v), (g, volume))| {
                let shift = g * (shifting * volume.powf(exponent));
                *x = space.wrap(&(*x + *v * dt + shift));
            });
        if let Space::Walls(walls) = space {
            // Mirror ghosts are a soft wall (the kernel gradient between a particle and its own
            // ghost vanishes at the wall), so a fast particle can cross it: it is reflected
            // back specularly, which leaves the set of particles and ghosts as it was.
            for (x, v) in state.positions.iter_mut().zip(&mut state.velocities) {
                if walls.reflect_inside(x, v) {
                    self.reflections += 1;
                }
            }
        }
        let thermo = if gas {
            Thermo::Entropies(&entropies)
        } else {
            Thermo::Barotropic
        };
        self.evaluation = self.fluid.evaluate_with_thermo(
            &mut self.pairs,
            &state.positions,
            &state.velocities,
            &state.masses,
            thermo,
        )?;
        let second = self.half_kick(dt, gas);
        let state = &mut self.state;
        if gas {
            // The heat of both half kicks goes in now, at fixed positions, and the pressure
            // forces follow it: the next drift keeps the entropies of the next first kick.
            for (q, q2) in heat.iter_mut().zip(&second) {
                *q += q2;
            }
            let energies: Vec<f64> = self
                .evaluation
                .energies
                .iter()
                .zip(&heat)
                .zip(&state.masses)
                .map(|((e, q), m)| e + 0.5 * dt * q / m)
                .collect();
            if self.fluid.records_pairs() || self.fluid.artificial_conductivity > 0.0 {
                self.fluid.reheat(
                    self.pairs.as_ref(),
                    &state.positions,
                    &energies,
                    &mut self.evaluation,
                )?;
            }
            state.energies = energies;
        }
        self.time += dt;
        Ok(())
    }

    /// The half kick `v_i += F_i Δt/(2 m_i)` with the current forces; returns each particle's
    /// heat of it (the viscous heat at the kick's time-centred velocities, plus conduction),
    /// and for a barotropic law adds the viscous work to [`Simulation::dissipated`].
    fn half_kick(&mut self, dt: f64, gas: bool) -> Vec<f64> {
        let state = &mut self.state;
        let before = state.velocities.clone();
        let forces = self.evaluation.total_forces();
        state
            .velocities
            .par_iter_mut()
            .zip(forces.par_iter().zip(&state.masses))
            .for_each(|(v, (f, m))| *v += f * (0.5 * dt / m));
        let (mut heat, work) = kick_heat(&self.evaluation, &before, &state.velocities, gas);
        add_conduction(&mut heat, &self.evaluation.conduction);
        if !gas {
            self.dissipated -= 0.5 * dt * work;
        }
        heat
    }

    /// `Σ_i m_i v_i`.
    pub fn momentum(&self) -> Point<D> {
        self.state
            .velocities
            .iter()
            .zip(&self.state.masses)
            .map(|(v, m)| v * *m)
            .sum()
    }

    /// The angular momentum about `centre`, `L_ab = Σ_i m_i (r_a v_b − r_b v_a)`,
    /// `r = x_i − centre` (the bivector form of `Σ m r × v`, any dimension).
    pub fn angular_momentum(&self, centre: &Point<D>) -> nalgebra::SMatrix<f64, D, D> {
        self.state
            .positions
            .iter()
            .zip(&self.state.velocities)
            .zip(&self.state.masses)
            .map(|((x, v), m)| {
                let r = x - centre;
                (r * v.transpose() - v * r.transpose()) * *m
            })
            .sum()
    }

    /// `(kinetic, internal)` energy now.
    pub fn energy(&self) -> (f64, f64) {
        self.fluid.energy(&self.state, &self.evaluation)
    }
}
