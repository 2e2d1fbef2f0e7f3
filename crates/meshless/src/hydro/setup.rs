//! The typed `[hydro]` table of a case file and its run: initial conditions (the Taylor–Green
//! vortex, random velocities), the time loop with a CFL step, snapshots and the report.
//!
//! Taylor–Green (2-D, and its `z`-independent extension in 3-D): on the unit periodic box,
//!
//! `v = U e^{−8π²νt} (sin 2πx cos 2πy, −cos 2πx sin 2πy)`,
//! `p = ρ₀U²/4 e^{−16π²νt} (cos 4πx + cos 4πy)`,
//!
//! with `ν = U·1/Re`; the maximum speed decays as `e^{−8π²t/Re}`. The particles start on a
//! Cartesian lattice with this velocity and the density `ρ(P₀ + p)` of the equation of state.
//!
//! Sod's shock tube (`flow = "sod"`, an ideal gas): the periodic double tube of
//! [`RiemannProblem::double_tube`], `(ρ, P) = (1, 1)` on `x < ½` and `(0.125, 0.1)` on
//! `x ≥ ½`, at rest, so that Sod's problem sits at `x = ½` and its mirror image at `x = 0 ≡ 1`
//! and no wall is needed. The particles sit on one Cartesian lattice for both states, with
//! unequal masses `m_i = ρ_i V_i(X)`: the volumes of App. G are geometric (they depend on the
//! positions, not on the masses), so one lattice keeps the cloud regular across the contact
//! and fits the periodic rows in `y` (an equal-mass cloud needs spacings in the ratio
//! `8^{1/D}`, which no lattice of the box fits), and the initial pressure is exactly continuous
//! across the contact. The report's `density_l1_error` is `Σ_i V_i |ρ_i − ρ(x_i, T)| / Σ_i V_i`
//! against the exact solution; the run must end before the waves of the two interfaces meet
//! ([`RiemannProblem::double_tube_end`], 0.1427 for `γ = 1.4`).
//!
//! The Gresho vortex (`flow = "gresho"`, an ideal gas, Gresho & Chan 1990, Liska & Wendroff
//! 2003): about the centre of the unit box, `ρ = ρ₀`, azimuthal speed `U v̂(r)` and pressure
//! `ρ₀U² P̂(r)`, `v̂ = 5r, 2 − 5r, 0` and `P̂ = 5 + 12.5r², 9 + 12.5r² − 20r + 4 ln 5r,
//! 3 + 4 ln 2` on `r < 0.2`, `0.2 ≤ r < 0.4`, `r ≥ 0.4`: `P̂' = v̂²/r`, so the flow is stationary.
//! The report's `velocity_l1_error` is `Σ_i V_i |v_i − v(x_i)| / (U Σ_i V_i)` at the end.

use super::dynamics::{Fluid, Simulation, Space, State, ViscousForm};
use super::eos::{EquationOfState, EquationOfStateKind};
use super::riemann::RiemannProblem;
use crate::cloud::{CloudKind, PointCloud, SplitMix64};
use crate::geometry::Domain;
use crate::kernel::Kernel;
use crate::neighbors::PeriodicBox;
use crate::progress::{Progress, ProgressSink};
use crate::volume::{PeriodicSphVolumes, SphVolumes, VolumeFunction, WallBox, WallSphVolumes};
use crate::{Error, Point, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The unit periodic box, free space or the unit box with walls (names in case files:
/// `periodic`, `free`, `walls`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Boundary {
    /// The particles fill the unit box of a periodic space.
    #[default]
    Periodic,
    /// The particles start in the unit box of free space: a cluster without boundary.
    Free,
    /// The unit box with reflecting walls: mirror ghosts across each face within `h`
    /// ([`crate::volume::WallSphVolumes`]; free-slip, no particle leaves).
    Walls,
}

/// The initial velocity field (names in case files: `taylor-green`, `random`, `rest`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Flow {
    /// The Taylor–Green vortex of amplitude `speed` (module doc), which has an exact solution.
    TaylorGreen,
    /// Independent components uniform in `[−speed, speed]` from `seed`.
    Random,
    /// At rest.
    Rest,
    /// Sod's shock tube as a periodic double tube along `x` (module doc; an ideal gas).
    Sod,
    /// The stationary Gresho vortex (module doc; an ideal gas).
    Gresho,
}

/// The azimuthal speed `v̂(r)` and pressure `P̂(r)` of the unit Gresho vortex (module doc).
pub fn gresho_profile(r: f64) -> (f64, f64) {
    if r < 0.2 {
        (5.0 * r, 5.0 + 12.5 * r * r)
    } else if r < 0.4 {
        (
            2.0 - 5.0 * r,
            9.0 + 12.5 * r * r - 20.0 * r + 4.0 * (5.0 * r).ln(),
        )
    } else {
        (0.0, 3.0 + 4.0 * std::f64::consts::LN_2)
    }
}

/// The Gresho velocity of amplitude `speed` at `x` (in the `x`–`y` plane about the centre of
/// the unit box) and its pressure over `ρ₀U²`.
fn gresho_state<const D: usize>(x: &Point<D>, speed: f64) -> (Point<D>, f64) {
    let (dx, dy) = (x[0] - 0.5, x[1] - 0.5);
    let r = dx.hypot(dy);
    let (v, p) = gresho_profile(r);
    let mut velocity = Point::<D>::zeros();
    if r > 0.0 {
        velocity[0] = -speed * v * dy / r;
        velocity[1] = speed * v * dx / r;
    }
    (velocity, p)
}

/// The settings of one hydrodynamics run (the `[hydro]` table of a case file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HydroSetup {
    /// 2 or 3.
    pub dimension: usize,
    /// Particles of the starting lattice (`m^D`, the nearest lattice to the count).
    pub particles: usize,
    /// `periodic` (the unit box), `free` or `walls` (the unit box with reflecting walls).
    #[serde(default)]
    pub boundary: Boundary,
    /// The initial velocity field.
    pub flow: Flow,
    /// The velocity scale `U`.
    #[serde(default = "one")]
    pub speed: f64,
    /// `Re = U·1/ν`; absent for an inviscid run.
    #[serde(default)]
    pub reynolds: Option<f64>,
    /// The form of the physical viscous force (`morris` or `central`).
    #[serde(default)]
    pub viscous_form: ViscousForm,
    /// The barotropic law.
    #[serde(default)]
    pub equation_of_state: EquationOfStateKind,
    /// `c₀`; default `10 U`.
    #[serde(default)]
    pub sound_speed: Option<f64>,
    /// `ρ₀`.
    #[serde(default = "one")]
    pub density: f64,
    /// `P₀` of the linear and Tait laws.
    #[serde(default)]
    pub background_pressure: f64,
    /// `γ`; default 7 (Tait) or 1.4 (isentropic, ideal gas).
    #[serde(default)]
    pub gamma: Option<f64>,
    /// The end time (give this or `steps`).
    #[serde(default)]
    pub end_time: Option<f64>,
    /// The number of steps (give this or `end_time`).
    #[serde(default)]
    pub steps: Option<usize>,
    /// `Δt ≤ courant · h / max(c + |v|)`.
    #[serde(default = "default_courant")]
    pub courant: f64,
    /// A fixed time step instead of the CFL step.
    #[serde(default)]
    pub time_step: Option<f64>,
    /// The support radius `h` over the lattice spacing.
    #[serde(default = "default_smoothing_ratio")]
    pub smoothing_ratio: f64,
    /// The SPH kernel of the volumes and of the viscous terms.
    #[serde(default)]
    pub kernel: Kernel,
    /// The artificial-viscosity coefficient `α` (Monaghan 1992); 0 for none.
    #[serde(default)]
    pub artificial_viscosity: f64,
    /// The artificial-conductivity coefficient `α_u` (Price 2008, an ideal gas); 0 for none.
    #[serde(default)]
    pub artificial_conductivity: f64,
    /// The ALE shifting coefficient (eq. 3.72; a per-step displacement
    /// `α_s V_i^{(2−D)/D} ∂V_tot/∂x_i`, [`super::Fluid::shifting`]);
    /// 0 for a purely Lagrangian run.
    #[serde(default)]
    pub shifting: f64,
    /// The seed of the random velocities.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Snapshots written over the run (the start and the end included) when an output directory
    /// is given.
    #[serde(default = "default_frames")]
    pub frames: usize,
    /// Times, ascending, in `(0, end_time]`, that the run lands on exactly (the step before
    /// each is shortened) and where the report records the maximum speed
    /// ([`HydroReport::checkpoints`]); empty by default.
    #[serde(default)]
    pub checkpoints: Vec<f64>,
}

fn one() -> f64 {
    1.0
}
fn default_courant() -> f64 {
    0.1
}
fn default_smoothing_ratio() -> f64 {
    3.0
}
fn default_seed() -> u64 {
    1
}
fn default_frames() -> usize {
    20
}

impl HydroSetup {
    /// A periodic Taylor–Green run of `particles` particles at Reynolds number `reynolds` to
    /// `end_time`, with the defaults of every other key.
    pub fn taylor_green(dimension: usize, particles: usize, reynolds: f64, end_time: f64) -> Self {
        HydroSetup {
            dimension,
            particles,
            boundary: Boundary::Periodic,
            flow: Flow::TaylorGreen,
            speed: 1.0,
            reynolds: Some(reynolds),
            viscous_form: ViscousForm::Morris,
            equation_of_state: EquationOfStateKind::Linear,
            sound_speed: None,
            density: 1.0,
            background_pressure: 0.0,
            gamma: None,
            end_time: Some(end_time),
            steps: None,
            courant: default_courant(),
            time_step: None,
            smoothing_ratio: default_smoothing_ratio(),
            kernel: Kernel::default(),
            artificial_viscosity: 0.0,
            artificial_conductivity: 0.0,
            shifting: 0.0,
            seed: default_seed(),
            frames: default_frames(),
            checkpoints: Vec::new(),
        }
    }

    /// Checks every value, naming the key.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a dimension other than 2 or 3, fewer than `4^D`
    /// particles, a non-positive speed, Reynolds number, sound speed, density, Courant number,
    /// time step or smoothing ratio, `γ ≤ 1`, a negative artificial viscosity or shifting, both or neither
    /// of `end_time` and `steps`, a `taylor-green` flow in free space, a `sod` or `gresho` flow
    /// with a barotropic law or in free space, a `sod` run given by `steps` or past the time
    /// its waves meet, or no frame.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &'static str, message: String| Err(Error::InvalidSetting { key, message });
        if !(2..=3).contains(&self.dimension) {
            return bad("dimension", format!("{} is not 2 or 3", self.dimension));
        }
        if self.particles < 4usize.pow(self.dimension as u32) {
            return bad(
                "particles",
                format!("{} is too few (at least 4 per side)", self.particles),
            );
        }
        let positive = [
            ("speed", Some(self.speed)),
            ("reynolds", self.reynolds),
            ("sound_speed", self.sound_speed),
            ("density", Some(self.density)),
            ("courant", Some(self.courant)),
            ("time_step", self.time_step),
            ("smoothing_ratio", Some(self.smoothing_ratio)),
            ("end_time", self.end_time),
        ];
        for (key, value) in positive {
            if let Some(value) = value {
                if !(value.is_finite() && value > 0.0) {
                    return bad(key, format!("{value} is not a positive number"));
                }
            }
        }
        if !self.background_pressure.is_finite() {
            return bad(
                "background_pressure",
                format!("{} is not finite", self.background_pressure),
            );
        }
        if let Some(g) = self.gamma {
            if !(g.is_finite() && g > 1.0) {
                return bad("gamma", format!("{g} is not a number above 1"));
            }
        }
        if !(self.artificial_viscosity.is_finite() && self.artificial_viscosity >= 0.0) {
            return bad(
                "artificial_viscosity",
                format!("{} is not a finite α ≥ 0", self.artificial_viscosity),
            );
        }
        if !(self.artificial_conductivity.is_finite() && self.artificial_conductivity >= 0.0) {
            return bad(
                "artificial_conductivity",
                format!("{} is not a finite α_u ≥ 0", self.artificial_conductivity),
            );
        }
        if !(self.shifting.is_finite() && self.shifting >= 0.0) {
            return bad(
                "shifting",
                format!("{} is not a finite α ≥ 0", self.shifting),
            );
        }
        match (self.end_time, self.steps) {
            (Some(_), Some(_)) => return bad("steps", "give end_time or steps, not both".into()),
            (None, None) => return bad("end_time", "give end_time or steps".into()),
            (None, Some(0)) => return bad("steps", "at least one step is needed".into()),
            _ => {}
        }
        if self.flow == Flow::TaylorGreen && self.boundary == Boundary::Free {
            return bad(
                "flow",
                "the Taylor–Green vortex needs boundary = \"periodic\"".into(),
            );
        }
        if matches!(self.flow, Flow::Sod | Flow::Gresho) {
            let name = if self.flow == Flow::Sod {
                "the Sod shock tube"
            } else {
                "the Gresho vortex"
            };
            if self.equation_of_state != EquationOfStateKind::IdealGas {
                return bad(
                    "equation_of_state",
                    format!(
                        "{name} needs equation_of_state = \"ideal-gas\" (it has {:?}, a \
                         barotropic law)",
                        self.equation_of_state
                    ),
                );
            }
            if self.boundary == Boundary::Free {
                return bad(
                    "boundary",
                    format!("{name} needs boundary = \"periodic\" or \"walls\""),
                );
            }
        }
        if self.flow == Flow::Sod {
            if self.steps.is_some() {
                return bad(
                    "steps",
                    "the Sod shock tube runs to an end_time, not a step count".into(),
                );
            }
            let (limit, when) = if self.boundary == Boundary::Walls {
                (
                    self.sod_problem().wall_tube_end(),
                    "the shock reaches the wall",
                )
            } else {
                (
                    self.sod_problem().double_tube_end(),
                    "the waves of the two interfaces of the periodic tube meet",
                )
            };
            let limit = limit.unwrap_or(0.0);
            if let Some(end) = self.end_time {
                if end > limit {
                    return bad(
                        "end_time",
                        format!("{end} is after {limit:.4}, when {when}"),
                    );
                }
            }
        }
        if self.artificial_conductivity > 0.0
            && self.equation_of_state != EquationOfStateKind::IdealGas
        {
            return bad(
                "artificial_conductivity",
                "artificial conductivity needs equation_of_state = \"ideal-gas\"".into(),
            );
        }
        if self.frames == 0 {
            return bad("frames", "at least one frame is needed".into());
        }
        let mut previous = 0.0;
        for &t in &self.checkpoints {
            if !(t.is_finite() && t > previous) {
                return bad(
                    "checkpoints",
                    format!("{t} is not a finite time after {previous} (times must ascend from 0)"),
                );
            }
            previous = t;
        }
        if let (Some(end), Some(&last)) = (self.end_time, self.checkpoints.last()) {
            if last > end {
                return bad("checkpoints", format!("{last} is after end_time = {end}"));
            }
        }
        let m = self.lattice_side();
        // Walls: h below half the box, so that no ghost's own reflection reaches back.
        if self.boundary == Boundary::Walls && 2.0 * self.smoothing_ratio >= m as f64 {
            return bad(
                "smoothing_ratio",
                format!(
                    "h = {} spacings is not below half the walled box ({m} spacings)",
                    self.smoothing_ratio
                ),
            );
        }
        // Three cells of size h per side of the unit box: the periodic search needs them.
        if self.boundary == Boundary::Periodic && 3.0 * self.smoothing_ratio > m as f64 {
            return bad(
                "smoothing_ratio",
                format!(
                    "h = {} spacings exceeds a third of the periodic box ({m} spacings)",
                    self.smoothing_ratio
                ),
            );
        }
        Ok(())
    }

    fn lattice_side(&self) -> usize {
        ((self.particles as f64).powf(1.0 / self.dimension as f64).round() as usize).max(1)
    }

    /// The kinematic viscosity `ν = U/Re` (0 without a Reynolds number).
    pub fn kinematic_viscosity(&self) -> f64 {
        self.reynolds.map_or(0.0, |re| self.speed / re)
    }

    /// Sod's Riemann problem with this `γ`.
    pub fn sod_problem(&self) -> RiemannProblem {
        RiemannProblem::sod(self.equation_of_state().gamma)
    }

    /// The exact solution of Sod's tube at `(x, t)`: the wall tube with `boundary = "walls"`,
    /// the periodic double tube otherwise ([`RiemannProblem::wall_tube`],
    /// [`RiemannProblem::double_tube`]).
    pub fn sod_exact(&self, x: f64, t: f64) -> Option<super::riemann::GasState> {
        let problem = self.sod_problem();
        if self.boundary == Boundary::Walls {
            problem.wall_tube(x, t)
        } else {
            problem.double_tube(x, t)
        }
    }

    /// The equation of state of these settings.
    pub fn equation_of_state(&self) -> EquationOfState {
        let gamma = self.gamma.unwrap_or(match self.equation_of_state {
            EquationOfStateKind::Isentropic | EquationOfStateKind::IdealGas => 1.4,
            _ => 7.0,
        });
        EquationOfState {
            kind: self.equation_of_state,
            density: self.density,
            sound_speed: self.sound_speed.unwrap_or(10.0 * self.speed),
            background_pressure: self.background_pressure,
            gamma,
        }
    }
}

/// One snapshot for output.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a, const D: usize> {
    /// Its index, from 0.
    pub index: usize,
    /// The time.
    pub time: f64,
    /// `x_i`.
    pub positions: &'a [Point<D>],
    /// `v_i`.
    pub velocities: &'a [Point<D>],
    /// `ρ_i`.
    pub densities: &'a [f64],
    /// `P_i`.
    pub pressures: &'a [f64],
    /// The specific internal energies `e_i` of an ideal gas (empty for a barotropic law).
    pub energies: &'a [f64],
}

/// What a run reports (stable snake_case keys: scripts read them).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HydroReport {
    /// Particles.
    pub particles: usize,
    /// Time steps taken.
    pub steps: usize,
    /// Wall-clock seconds of the time loop.
    pub seconds: f64,
    /// `seconds / (particles · steps)`.
    pub seconds_per_particle_step: f64,
    /// The end time reached.
    pub end_time: f64,
    /// The support radius `h`.
    pub h: f64,
    /// `max_t |Σ m v(t) − Σ m v(0)| / Σ m|v(0)|` (over `Σ m c(0)`, `c` the sound speed, for
    /// a start at rest).
    pub momentum_error: f64,
    /// `max_t |L(t) − L(0)| / Σ m|x − x̄||v|` at `t = 0` (`L` about the initial centre of mass;
    /// `None` in a periodic box, where angular momentum is not conserved).
    pub angular_momentum_error: Option<f64>,
    /// `max_t |H(t) + W(t) − H(0)| / K(0)`: the drift of the energy `H`, corrected by the work
    /// `W` done against viscosity, relative to the initial kinetic energy `K(0)`.
    pub energy_error: f64,
    /// `|s(T)/s(0) − e^{−8π²νT}| / e^{−8π²νT}` for the Taylor–Green vortex, `s` the maximum
    /// particle speed (`None` without an exact solution).
    pub max_speed_error: Option<f64>,
    /// `s(T)/s(0)` (over the largest initial sound speed for a start at rest).
    pub max_speed_ratio: f64,
    /// The exact ratio `e^{−8π²νT}` (Taylor–Green only).
    pub exact_max_speed_ratio: Option<f64>,
    /// `max_i |ρ_i/ρ₀ − 1|` at the end.
    pub density_variation: f64,
    /// `Σ_i V_i |ρ_i − ρ(x_i, T)| / Σ_i V_i` against the exact solution at the end (Sod only).
    pub density_l1_error: Option<f64>,
    /// `Σ_i V_i |v_i − v(x_i)| / (U Σ_i V_i)` against the stationary solution at the end
    /// (Gresho only).
    pub velocity_l1_error: Option<f64>,
    /// The maximum speed at each time of [`HydroSetup::checkpoints`] that the run reached.
    pub checkpoints: Vec<Checkpoint>,
    /// How many times a particle crossed a wall in a drift and was reflected back (0 without
    /// walls; [`Simulation::reflections`]).
    pub wall_reflections: usize,
}

/// The maximum speed at one checkpoint time (stable snake_case keys: scripts read them).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Checkpoint {
    /// The time.
    pub time: f64,
    /// Steps taken so far.
    pub steps: usize,
    /// `s(t)/s(0)`, `s` the maximum particle speed.
    pub max_speed_ratio: f64,
    /// `e^{−8π²νt}` (Taylor–Green only).
    pub exact_max_speed_ratio: Option<f64>,
    /// `|s(t)/s(0) − e^{−8π²νt}| / e^{−8π²νt}` (Taylor–Green only).
    pub max_speed_error: Option<f64>,
}

/// Positions, velocities, densities and (ideal gas; empty otherwise) specific internal energies.
type InitialState<const D: usize> = (Vec<Point<D>>, Vec<Point<D>>, Vec<f64>, Vec<f64>);

fn initial_state<const D: usize>(setup: &HydroSetup) -> Result<InitialState<D>> {
    let side = setup.lattice_side();
    let positions = PointCloud::generate(
        &Domain::<D>::unit_box(),
        CloudKind::Cartesian,
        side.pow(D as u32),
    )?
    .points;
    let u = setup.speed;
    let eos = setup.equation_of_state();
    let mut rng = SplitMix64::new(setup.seed);
    let mut velocities = Vec::with_capacity(positions.len());
    let mut densities = Vec::with_capacity(positions.len());
    let mut energies = Vec::new();
    let gas = eos.is_ideal_gas();
    let g = eos.gamma;
    for x in &positions {
        // Sod and Gresho give density and pressure, hence e = P/((γ−1)ρ).
        match setup.flow {
            Flow::Sod => {
                let problem = setup.sod_problem();
                let s = problem.double_tube(x[0], 0.0).expect("Sod's data are physical");
                velocities.push(Point::zeros());
                densities.push(s.density);
                energies.push(s.pressure / ((g - 1.0) * s.density));
                continue;
            }
            Flow::Gresho => {
                let (v, p) = gresho_state(x, u);
                let p = setup.density * u * u * p;
                velocities.push(v);
                densities.push(setup.density);
                energies.push(p / ((g - 1.0) * setup.density));
                continue;
            }
            _ => {}
        }
        let (v, p) = match setup.flow {
            Flow::TaylorGreen => {
                let (a, b) = (2.0 * PI * x[0], 2.0 * PI * x[1]);
                let mut v = Point::<D>::zeros();
                v[0] = u * a.sin() * b.cos();
                v[1] = -u * a.cos() * b.sin();
                (
                    v,
                    0.25 * setup.density * u * u * ((2.0 * a).cos() + (2.0 * b).cos()),
                )
            }
            Flow::Random => (Point::from_fn(|_, _| u * (2.0 * rng.next_f64() - 1.0)), 0.0),
            Flow::Rest => (Point::zeros(), 0.0),
            Flow::Sod | Flow::Gresho => unreachable!("handled above"),
        };
        let reference = match eos.kind {
            EquationOfStateKind::Isentropic | EquationOfStateKind::IdealGas => {
                eos.pressure(eos.density)
            }
            _ => eos.background_pressure,
        };
        let rho = eos.density_at(reference + p).ok_or_else(|| Error::InvalidSetting {
            key: "sound_speed",
            message: format!(
                "the initial pressure {} has no density under the equation of state",
                reference + p
            ),
        })?;
        velocities.push(v);
        densities.push(rho);
        if gas {
            // On the isentrope through ρ₀: P = Kρ^γ = (γ−1)ρe.
            energies.push(eos.internal_energy(rho));
        }
    }
    Ok((positions, velocities, densities, energies))
}

/// Runs `setup` in dimension `D`; `progress` hears of every step and `frame` receives
/// `setup.frames` snapshots (the first at `t = 0`, the last at the end).
///
/// # Errors
/// As [`HydroSetup::validate`] (and [`Error::InvalidSetting`] for a dimension other than `D`),
/// as the volume function, and whatever `frame` returns.
pub fn run_hydro<const D: usize>(
    setup: &HydroSetup,
    progress: &dyn ProgressSink,
    mut frame: impl FnMut(&Frame<'_, D>) -> Result<()>,
) -> Result<HydroReport> {
    setup.validate()?;
    if setup.dimension != D {
        return Err(Error::InvalidSetting {
            key: "dimension",
            message: format!("{} given, {D} expected", setup.dimension),
        });
    }
    let spacing = 1.0 / setup.lattice_side() as f64;
    let h = setup.smoothing_ratio * spacing;
    match setup.boundary {
        Boundary::Periodic => {
            let b = PeriodicBox::unit();
            let volumes = PeriodicSphVolumes::new(h, setup.kernel, b)?;
            run_with(setup, volumes, Space::Periodic(b), h, progress, &mut frame)
        }
        Boundary::Free => {
            let volumes = SphVolumes::new(h, setup.kernel)?;
            run_with(setup, volumes, Space::Free, h, progress, &mut frame)
        }
        Boundary::Walls => {
            let walls = WallBox::unit();
            let volumes = WallSphVolumes::new(h, setup.kernel, walls)?;
            run_with(setup, volumes, Space::Walls(walls), h, progress, &mut frame)
        }
    }
}

fn run_with<const D: usize, V: VolumeFunction<D>>(
    setup: &HydroSetup,
    volumes: V,
    space: Space<D>,
    h: f64,
    progress: &dyn ProgressSink,
    frame: &mut dyn FnMut(&Frame<'_, D>) -> Result<()>,
) -> Result<HydroReport> {
    let (positions, velocities, densities, energies) = initial_state::<D>(setup)?;
    // m_i = ρ_i V_i(X), exactly: the densities of the first evaluation are the initial ones.
    let masses = volumes
        .volumes(&positions)?
        .iter()
        .zip(&densities)
        .map(|(v, r)| r * v)
        .collect();
    let fluid = Fluid {
        volumes,
        eos: setup.equation_of_state(),
        space,
        kernel: setup.kernel,
        h,
        viscosity: setup.kinematic_viscosity(),
        viscous_form: setup.viscous_form,
        artificial_viscosity: setup.artificial_viscosity,
        shifting: setup.shifting,
        artificial_conductivity: setup.artificial_conductivity,
    };
    let mut sim = Simulation::new(
        fluid,
        State {
            positions,
            velocities,
            masses,
            energies,
        },
    )?;
    let n = sim.state.positions.len();
    let total_mass: f64 = sim.state.masses.iter().sum();
    let centre: Point<D> = sim
        .state
        .positions
        .iter()
        .zip(&sim.state.masses)
        .map(|(x, m)| x * *m)
        .sum::<Point<D>>()
        / total_mass;
    let momentum0 = sim.momentum();
    // A start at rest (Sod) has no momentum or speed to compare with: its scale is the
    // sound speed, Σ m_i c_i and max c_i.
    let at_rest = sim.state.velocities.iter().all(|v| *v == Point::<D>::zeros());
    let sounds = &sim.evaluation.sound_speeds;
    let momentum_scale = if at_rest {
        sim.state.masses.iter().zip(sounds).map(|(m, c)| m * c).sum::<f64>()
    } else {
        sim.state
            .velocities
            .iter()
            .zip(&sim.state.masses)
            .map(|(v, m)| m * v.norm())
            .sum::<f64>()
    }
    .max(f64::MIN_POSITIVE);
    let angular0 = sim.angular_momentum(&centre);
    let angular_scale = sim
        .state
        .positions
        .iter()
        .zip(&sim.state.velocities)
        .zip(&sim.state.masses)
        .map(|((x, v), m)| m * (x - centre).norm() * v.norm())
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let (kinetic0, internal0) = sim.energy();
    let energy0 = kinetic0 + internal0;
    let energy_scale = if kinetic0 > 0.0 { kinetic0 } else { 1.0 };
    let max_speed = |v: &[Point<D>]| v.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let speed0 = if at_rest {
        sounds.iter().copied().fold(0.0, f64::max)
    } else {
        max_speed(&sim.state.velocities)
    };

    let emit = |sim: &Simulation<D, V>,
                index: usize,
                frame: &mut dyn FnMut(&Frame<'_, D>) -> Result<()>| {
        frame(&Frame {
            index,
            time: sim.time,
            positions: &sim.state.positions,
            velocities: &sim.state.velocities,
            densities: &sim.evaluation.densities,
            pressures: &sim.evaluation.pressures,
            energies: &sim.state.energies,
        })
    };
    emit(&sim, 0, frame)?;
    let mut frames_done = 1;
    let (mut momentum_error, mut angular_error, mut energy_error) = (0.0_f64, 0.0_f64, 0.0_f64);
    let clock = std::time::Instant::now();
    let mut steps = 0;
    let mut checkpoints: Vec<Checkpoint> = Vec::new();
    loop {
        let done = match (setup.steps, setup.end_time) {
            (Some(total), _) => steps >= total,
            (None, Some(end)) => sim.time >= end * (1.0 - 1e-12),
            (None, None) => unreachable!("validated: end_time or steps"),
        };
        if done {
            break;
        }
        let mut dt = setup.time_step.unwrap_or_else(|| {
            sim.fluid.stable_time_step(setup.courant, &sim.state, &sim.evaluation)
        });
        if let (None, Some(end)) = (setup.steps, setup.end_time) {
            dt = dt.min(end - sim.time);
        }
        // Land on the next checkpoint exactly: a step that would end past it, or within
        // 1e-12 of it, is cut to it.
        let target = setup.checkpoints.get(checkpoints.len()).copied();
        let landing = target.filter(|&t| sim.time + dt >= t - 1e-12 * t.max(1.0));
        if let Some(t) = landing {
            dt = t - sim.time;
        }
        sim.step(dt)?;
        steps += 1;
        if let Some(t) = landing {
            sim.time = t;
            let ratio = max_speed(&sim.state.velocities) / speed0.max(f64::MIN_POSITIVE);
            let exact = (setup.flow == Flow::TaylorGreen)
                .then(|| (-8.0 * PI * PI * sim.fluid.viscosity * t).exp());
            checkpoints.push(Checkpoint {
                time: t,
                steps,
                max_speed_ratio: ratio,
                exact_max_speed_ratio: exact,
                max_speed_error: exact.map(|e| (ratio - e).abs() / e),
            });
        }
        momentum_error = momentum_error.max((sim.momentum() - momentum0).norm() / momentum_scale);
        angular_error = angular_error.max(
            (sim.angular_momentum(&centre) - angular0).norm()
                / std::f64::consts::SQRT_2
                / angular_scale,
        );
        let (kinetic, internal) = sim.energy();
        energy_error =
            energy_error.max((kinetic + internal + sim.dissipated - energy0).abs() / energy_scale);
        // Frames at equal fractions of the run.
        let fraction = match (setup.steps, setup.end_time) {
            (Some(total), _) => steps as f64 / total as f64,
            (_, Some(end)) => sim.time / end,
            _ => 1.0,
        };
        let last = setup.frames.saturating_sub(1).max(1);
        while frames_done < setup.frames
            && fraction * last as f64 >= frames_done as f64 * (1.0 - 1e-12)
        {
            emit(&sim, frames_done, frame)?;
            frames_done += 1;
        }
        let total = setup.steps.unwrap_or(0).max(steps);
        progress.report(Progress::Step {
            what: "step",
            done: steps,
            total: if setup.steps.is_some() {
                total
            } else {
                ((steps as f64) / fraction.max(1e-12)).ceil() as usize
            },
        });
    }
    let seconds = clock.elapsed().as_secs_f64();
    let ratio = max_speed(&sim.state.velocities) / speed0.max(f64::MIN_POSITIVE);
    let exact = (setup.flow == Flow::TaylorGreen)
        .then(|| (-8.0 * PI * PI * sim.fluid.viscosity * sim.time).exp());
    let rho0 = setup.density;
    let volume_average = |error: &dyn Fn(usize) -> f64| {
        let volumes = &sim.evaluation.volumes;
        let total: f64 = volumes.iter().sum();
        volumes.iter().enumerate().map(|(i, v)| v * error(i)).sum::<f64>() / total
    };
    let density_l1_error = (setup.flow == Flow::Sod).then(|| {
        volume_average(&|i| {
            let exact = setup
                .sod_exact(sim.state.positions[i][0], sim.time)
                .expect("Sod's data are physical");
            (sim.evaluation.densities[i] - exact.density).abs()
        })
    });
    let velocity_l1_error = (setup.flow == Flow::Gresho).then(|| {
        volume_average(&|i| {
            let (exact, _) = gresho_state(&sim.state.positions[i], setup.speed);
            (sim.state.velocities[i] - exact).norm() / setup.speed
        })
    });
    Ok(HydroReport {
        particles: n,
        steps,
        seconds,
        seconds_per_particle_step: seconds / (n as f64 * steps.max(1) as f64),
        end_time: sim.time,
        h,
        momentum_error,
        angular_momentum_error: (setup.boundary == Boundary::Free).then_some(angular_error),
        energy_error,
        max_speed_error: exact.map(|e| (ratio - e).abs() / e),
        max_speed_ratio: ratio,
        exact_max_speed_ratio: exact,
        density_variation: sim
            .evaluation
            .densities
            .iter()
            .map(|r| (r / rho0 - 1.0).abs())
            .fold(0.0, f64::max),
        density_l1_error,
        velocity_l1_error,
        checkpoints,
        wall_reflections: sim.reflections,
    })
}
