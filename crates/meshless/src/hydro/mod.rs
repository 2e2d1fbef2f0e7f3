//! Lagrangian hydrodynamics with the operators of a volume function (thesis App. G).
//!
//! Particles of constant mass `m_i = ρ_i V_i(X)` move with `dx_i/dt = v_i` and
//! `m_i dv_i/dt = Σ_j P_j ∂V_j/∂x_i + F^ν_i` (G.9), where `V` is any
//! [`crate::volume::VolumeFunction`] (SPH volumes in a periodic box or in free space by
//! default), `P` a barotropic [`EquationOfState`] and `F^ν` a momentum-conserving viscous
//! force ([`dynamics`]; its central form conserves angular momentum too). Velocity Verlet advances them;
//! [`run_hydro`] runs a typed [`HydroSetup`] (the `[hydro]` table of `meshless hydro`) and
//! reports the conservation errors and, for the Taylor–Green vortex, the error of the decay of
//! the maximum speed.
//!
//! Optional ALE shifting (eq. 3.72) keeps a stretched cloud regular ([`Fluid::shifting`]).
//!
//! For SPH volumes the time loop evaluates the forces pair by pair on a neighbour list reused
//! over several steps ([`pairs`]), the same forces to round-off without the sparse `∂V/∂X`.
//!
//! Not built: walls, the energy equation of a non-barotropic ideal gas (so no Sod shock tube
//! yet), the Gresho vortex.

pub mod dynamics;
pub mod eos;
pub mod pairs;
pub mod setup;

pub use dynamics::{Evaluation, Fluid, Simulation, Space, State, ViscousForm};
pub use eos::{EquationOfState, EquationOfStateKind};
pub use pairs::PairList;
pub use setup::{run_hydro, Boundary, Checkpoint, Flow, Frame, HydroReport, HydroSetup};
