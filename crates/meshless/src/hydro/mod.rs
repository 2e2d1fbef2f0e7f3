//! Lagrangian hydrodynamics with the operators of a volume function (thesis App. G).
//!
//! Particles of constant mass `m_i = ρ_i V_i(X)` move with `dx_i/dt = v_i` and
//! `m_i dv_i/dt = Σ_j P_j ∂V_j/∂x_i + F^ν_i` (G.9), where `V` is any
//! [`crate::volume::VolumeFunction`] (SPH volumes in a periodic box or in free space by
//! default), `P` a barotropic [`EquationOfState`] or an ideal gas `P = (γ−1)ρe` whose energies
//! `e_i` follow the compatible energy equation `m_i de_i/dt = −P_i Σ_j ∂V_i/∂x_j · v_j + q_i`
//! ([`dynamics`]), and `F^ν` a momentum-conserving viscous
//! force ([`dynamics`]; its central form conserves angular momentum too). Velocity Verlet advances them;
//! [`run_hydro`] runs a typed [`HydroSetup`] (the `[hydro]` table of `meshless hydro`) and
//! reports the conservation errors and, against exact solutions, the error of the decay of the
//! maximum speed (Taylor–Green), the L¹ density error (Sod's shock tube, exact Riemann solution
//! in [`riemann`]) and the L¹ velocity error (the stationary Gresho vortex).
//!
//! Optional ALE shifting (eq. 3.72) keeps a stretched cloud regular ([`Fluid::shifting`]).
//!
//! For SPH volumes the time loop evaluates the forces pair by pair on a neighbour list reused
//! over several steps ([`pairs`]), the same forces to round-off without the sparse `∂V/∂X`.
//!
//! With viscosity the heat of each kick uses its time-centred velocities, so the energy error
//! stays `O(Δt²)` ([`dynamics`]).
//!
//! `Space::Walls` is the unit box with reflecting walls: mirror ghosts of the particles within
//! `h` of each face in the SPH volumes ([`crate::volume::WallSphVolumes`]) and in the pair
//! forces, and specular reflection of a particle that crosses a face. Artificial conductivity
//! (Price 2008, [`Fluid::artificial_conductivity`]) smooths contact discontinuities and
//! conserves energy exactly.

pub mod dynamics;
pub mod eos;
pub mod pairs;
pub mod riemann;
pub mod setup;

pub use dynamics::{Evaluation, Fluid, Simulation, Space, State, Thermo, ViscousForm};
pub use eos::{EquationOfState, EquationOfStateKind};
pub use pairs::PairList;
pub use riemann::{GasState, RiemannProblem, StarState};
pub use setup::{
    gresho_profile, run_hydro, Boundary, Checkpoint, Flow, Frame, HydroReport, HydroSetup,
};
