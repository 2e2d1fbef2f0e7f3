//! Elliptic problems on point clouds: the Poisson problem `−∇·(κ∇u) = s` with Dirichlet and
//! Neumann parts of the boundary (thesis §4.1–4.2), its nodal and Galerkin Nitsche
//! discretisations ([`nitsche`]), linear elasticity on the same discretisations
//! ([`elasticity`], §4.1.3), manufactured solutions ([`exact`]), error norms
//! ([`norms`]), and the pipeline every front end runs: a typed [`Setup`] ([`setup`]) and its
//! [`run()`] ([`mod@run`]); and the classical weak form with nodes on the boundary ([`weak`],
//! Def. 4.3), and the traversing-edge formulation with a discrete trace ([`trace`], §4.3.4;
//! for elasticity [`trace_elasticity`], §4.3.5).

pub mod consistent;
pub mod consistent_elasticity;
pub mod elasticity;
pub mod error;
pub mod exact;
pub mod nitsche;
pub mod nitsche_mechanics;
pub mod nitsche_vsfem;
pub mod norms;
pub mod piece;
pub mod point_stress;
pub mod run;
pub mod setup;
pub mod sif;
pub mod trace;
pub mod trace_elasticity;
pub mod weak;
pub mod weak_elasticity;

pub use elasticity::{ElasticityProblem, Material, Plane, StressFields};
pub use error::{PdeError, PdeResult};
pub use exact::{
    Affine, AffineDisplacement, BoundaryExpression, CoordinateExpression, DisplacementExpression,
    ExactDisplacement, ExactSolution, ExpressionError, ExpressionSolution, Predicate, Shifted,
    SineProduct,
};
pub use nitsche::{assemble, Formulation, GalerkinFlux, LinearSystem, NitscheParams};
pub use norms::{
    cloud_sums, displacement_error_norms, error_norms, AbsoluteErrors, ErrorNorms, SquaredSums,
    RELATIVE_NORM_FLOOR,
};
pub use run::{
    run, run_with, solve_sampled, solve_sampled_with, Discretisation, EllipticProblem,
    MeanConstraint, RunReport, SampledSolution, Solution, Timings,
};
pub use setup::{ElasticitySetup, FormulationName, ProblemSetup, Setup};
pub use trace_elasticity::{Constraint, MechanicsReport};

use crate::Point;

/// A scalar field `f(x)` of problem data.
pub type ScalarField<'a, const D: usize> = Box<dyn Fn(&Point<D>) -> f64 + Sync + 'a>;
/// A boundary flux `g(x, n)` given the outward unit normal `n`.
pub type BoundaryFlux<'a, const D: usize> = Box<dyn Fn(&Point<D>, &Point<D>) -> f64 + Sync + 'a>;
/// A predicate on points.
pub type PointPredicate<'a, const D: usize> = Box<dyn Fn(&Point<D>) -> bool + Sync + 'a>;

/// Data of `−∇·(κ∇u) = s` in `Ω`, `u = u_D` on `∂Ω_D`, `κ∇u·n = g` on `∂Ω_N` (4.1), with a
/// constant scalar diffusivity `κ`.
pub struct PoissonProblem<'a, const D: usize> {
    /// The diffusivity `κ > 0`.
    pub diffusivity: f64,
    /// The source `s(x)`.
    pub source: ScalarField<'a, D>,
    /// The Dirichlet value `u_D(x)`.
    pub dirichlet: ScalarField<'a, D>,
    /// The Neumann flux `g(x, n)` at `x` with outward unit normal `n`.
    pub neumann: BoundaryFlux<'a, D>,
    /// Whether a boundary point (a face centroid) belongs to `∂Ω_N`; the rest is `∂Ω_D`.
    pub is_neumann: PointPredicate<'a, D>,
}

impl<'a, const D: usize> PoissonProblem<'a, D> {
    /// The problem whose solution is `exact`: `s = −κ Δu`, `u_D = u`, `g = κ ∇u · n`.
    pub fn manufactured(
        exact: &'a dyn ExactSolution<D>,
        diffusivity: f64,
        is_neumann: impl Fn(&Point<D>) -> bool + Sync + 'a,
    ) -> Self {
        PoissonProblem {
            diffusivity,
            source: Box::new(move |x| -diffusivity * exact.laplacian(x)),
            dirichlet: Box::new(move |x| exact.value(x)),
            neumann: Box::new(move |x, n| diffusivity * exact.gradient(x).dot(n)),
            is_neumann: Box::new(is_neumann),
        }
    }
}
