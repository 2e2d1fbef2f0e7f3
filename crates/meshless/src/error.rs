//! The library's error type: every failure that depends on data or user input.

use thiserror::Error;

/// A data-dependent failure of a `meshless` computation.
///
/// Each variant carries what a user needs to find the culprit: a node index, a neighbour count,
/// a file line.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// The cloud has no nodes.
    #[error("the point cloud is empty")]
    EmptyCloud,
    /// A coordinate is NaN or infinite.
    #[error("node {node} has a non-finite coordinate ({value})")]
    NonFiniteCoordinate { node: usize, value: f64 },
    /// Two nodes share the same position.
    #[error("nodes {first} and {second} are at the same position")]
    DuplicateNode { first: usize, second: usize },
    /// A length parameter (smoothing length, spacing) is not a positive finite number.
    #[error("{name} must be a positive finite number, got {value}")]
    InvalidLength { name: &'static str, value: f64 },
    /// A node's neighbourhood cannot support the least-squares basis.
    #[error(
        "node {node} cannot support a basis of {basis_size} functions: it has {neighbours} \
         neighbour(s) within h and its moment matrix is singular; increase the smoothing length"
    )]
    SingularMomentMatrix {
        node: usize,
        neighbours: usize,
        basis_size: usize,
    },
    /// A renormalisation matrix `Σ_j A_ij ⊗ (x_j − x_i)` is not invertible.
    #[error("node {node} has a singular renormalisation matrix ({neighbours} neighbour(s))")]
    SingularRenormalisation { node: usize, neighbours: usize },
    /// A parameter combination the construction does not define.
    #[error("{0}")]
    Unsupported(String),
    /// Malformed input file.
    #[error("{file}:{line}: {message}")]
    Parse {
        file: String,
        line: usize,
        message: String,
    },
    /// An I/O failure while reading or writing a file.
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    /// The volume/boundary pair cannot admit a compatible, linearly consistent gradient.
    #[error("Prop. 2.3 fails: {condition} (residual {residual:.3e})")]
    IncompatibleIntegration { condition: String, residual: f64 },
    /// A gradient that a construction requires to be linearly consistent is not.
    #[error(
        "the gradient is not linearly consistent at node {node} (relative residual {residual:.3e})"
    )]
    NotLinearlyConsistent { node: usize, residual: f64 },
    /// A cell or face centroid (or a node) of an integration mesh that sees too few nodes for
    /// the MLS basis.
    #[error(
        "the centroid of {what} {index} at {position:?} sees {neighbours} node(s) within \
         h = {h}: too few for an order-{order} MLS basis; increase h or the cloud size"
    )]
    UnsupportedSample {
        what: &'static str,
        index: usize,
        position: Vec<f64>,
        neighbours: usize,
        h: f64,
        order: usize,
    },
}

/// Result alias of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;
