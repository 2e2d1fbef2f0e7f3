//! Failures of a problem set-up, its assembly or its run. The pipeline sits on top of the
//! library, so this type wraps the errors of the modules below it (data, mesh, solver); they
//! never wrap it.

use super::exact::ExpressionError;
use crate::mesh::MeshError;
use crate::solve::SolveError;
use thiserror::Error;

/// A failed set-up, assembly or run of an elliptic problem.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum PdeError {
    /// Bad cloud, operator or geometry data.
    #[error(transparent)]
    Data(#[from] crate::Error),
    /// A mesh that cannot be built, read or measured.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The linear solve failed or did not converge.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A set-up value out of range or inconsistent with another (`key` names it as in a case
    /// file, e.g. `mesh.size`).
    #[error("{key}: {message}")]
    InvalidSetup { key: String, message: String },
    /// An expression of the problem data that cannot be used (`key` names the datum).
    /// (The parse error is a field, not a `#[source]`: the message already holds it, and a
    /// chain printer such as the CLI's would print it twice.)
    #[error("{key}: {error}")]
    Expression { key: String, error: ExpressionError },
    /// A numeric parameter of the discretisation that is not in its range.
    #[error("{name} must be {range}, got {value}")]
    InvalidParameter {
        name: &'static str,
        range: &'static str,
        value: f64,
    },
    /// A node whose SFEM volume `V_i = Σ_c V(c) φ_i(x_c)` (2.77) is not positive.
    #[error(
        "node {node} at {position:?} has SFEM volume {volume:.3e} ≤ 0: its linear MLS shape \
         function is mostly negative on the integration cells (typically a node in a corner); \
         add a boundary row of nodes, increase h, or refine the integration mesh (a cloud too \
         fine for its mesh is under-integrated)"
    )]
    NonPositiveVolume {
        node: usize,
        position: Vec<f64>,
        volume: f64,
    },
    /// Without stabilisation the unknowns enter only through the sampled values of the
    /// integration mesh; fewer samples than unknowns make the system singular.
    #[error(
        "the unstabilised system is singular: its {unknowns} unknowns enter only through \
         {samples} sampled values of the integration mesh; refine the mesh or set a \
         stabilisation δ > 0"
    )]
    SingularUnstabilisedSystem { unknowns: usize, samples: usize },
    /// A datum (source, boundary value, exact solution) that is NaN or infinite where it was
    /// evaluated.
    #[error(
        "the {datum} is {value} at {position:?}: the problem data must be finite on the domain"
    )]
    NonFiniteDatum {
        datum: &'static str,
        position: Vec<f64>,
        value: f64,
    },
    /// Elasticity with tractions on the whole boundary: the displacement is defined only up to
    /// a rigid-body motion.
    #[error(
        "the traction part covers the whole boundary ({faces} faces): the displacement is \
         defined only up to a rigid-body motion; give a Dirichlet part (e.g. narrow \
         `problem.neumann`)"
    )]
    PureTraction { faces: usize },
    /// No boundary node of the weak form with boundary nodes is Dirichlet: the solution is
    /// defined only up to a constant.
    #[error(
        "no boundary node is Dirichlet ({boundary_nodes} boundary nodes, all Neumann): the \
         solution is defined only up to a constant; narrow `problem.neumann` so that it leaves \
         some boundary nodes Dirichlet"
    )]
    NoDirichletNode { boundary_nodes: usize },
    /// An owner of the trace formulation whose condensation system (thesis §4.3.4, static
    /// condensation of the trace unknowns) is singular: its interior neighbours and Dirichlet
    /// nodes do not determine its gradient.
    #[error(
        "interior node {node} at {position:?} cannot condense its trace: the system of its \
         {free_nodes} non-Dirichlet boundary nodes (of {boundary_nodes}) is singular (smallest \
         singular value {smallest_singular_value:.3e}); its gradient rests on its own boundary \
         nodes only — add interior nodes near it, increase h, or make that part of the \
         boundary Dirichlet"
    )]
    SingularCondensation {
        node: usize,
        position: Vec<f64>,
        boundary_nodes: usize,
        free_nodes: usize,
        smallest_singular_value: f64,
    },
    /// A stress intensity factor estimator that cannot be evaluated on the solved field.
    #[error(transparent)]
    Fracture(#[from] crate::fracture::FractureError),
    /// A run of a refinement study failed (the run's error is a field, not a `#[source]`,
    /// for the reason given at [`PdeError::Expression`]).
    #[error("cloud size {n}, δ = {stabilisation}: {error}")]
    StudyRun {
        n: usize,
        stabilisation: f64,
        error: Box<PdeError>,
    },
}

/// Result alias of the elliptic pipeline.
pub type PdeResult<T> = std::result::Result<T, PdeError>;
