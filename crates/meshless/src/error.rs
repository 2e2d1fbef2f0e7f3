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
    /// A parameter lies outside its accepted range (stated as an interval, e.g. `[0, 1]`).
    #[error("{name} must be in {range}, got {value}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        range: &'static str,
    },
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
    /// More nodes than the `u32` indices of a neighbour graph can address.
    #[error("{nodes} nodes exceed the neighbour graph's index range (at most {limit})")]
    TooManyNodes { nodes: usize, limit: usize },
    /// A row of a neighbour graph that does not contain its own node.
    #[error("row {row} of the neighbour graph does not contain node {row}")]
    MissingDiagonal { row: usize },
    /// A box whose corners are not finite with `lower < upper` in coordinate `axis`.
    #[error(
        "a box needs finite corners with lower < upper in every coordinate; coordinate {axis} \
         has lower {lower} and upper {upper}"
    )]
    InvalidBox { axis: usize, lower: f64, upper: f64 },
    /// A polygon loop (`ring` 0 is the outer loop, `k ≥ 1` hole `k`) with fewer than 3 vertices.
    #[error(
        "polygon loop {ring} (0 = outer loop, k = hole k) has {vertices} vertices, fewer than 3"
    )]
    PolygonTooFewVertices { ring: usize, vertices: usize },
    /// A polygon vertex with a NaN or infinite coordinate.
    #[error(
        "polygon loop {ring} (0 = outer loop, k = hole k): vertex {vertex} is not finite ({value})"
    )]
    NonFinitePolygonVertex {
        ring: usize,
        vertex: usize,
        value: f64,
    },
    /// A polygon loop of zero signed area.
    #[error("polygon loop {ring} (0 = outer loop, k = hole k) has zero area")]
    ZeroAreaPolygon { ring: usize },
    /// A bad value of a setting outside the PDE set-up (e.g. the `[ale]` table), naming the key.
    #[error("{key}: {message}")]
    InvalidSetting { key: &'static str, message: String },
    /// A count (of nodes, of boundary nodes, …) below its minimum.
    #[error("{name} must be at least {minimum}, got {value}")]
    InvalidCount {
        name: &'static str,
        value: usize,
        minimum: usize,
    },
    /// A mesh cell that VTK cannot represent.
    #[error("cell {cell}: VTK export of a {dimension}-cell with {vertices} vertices")]
    UnsupportedVtkCell {
        cell: usize,
        dimension: usize,
        vertices: usize,
    },
    /// A node outside the declared domain by more than the containment tolerance.
    #[error(
        "node {node} at {position:?} lies {distance:.3e} outside the domain (tolerance \
         {tolerance:.3e})"
    )]
    NodeOutsideDomain {
        node: usize,
        position: Vec<f64>,
        distance: f64,
        tolerance: f64,
    },
    /// A request whose estimated memory exceeds the limit.
    #[error(
        "{request} needs about {} of memory, above the limit of {} (set the limit with \
         MESHLESS_MEMORY_LIMIT, e.g. 64GiB)",
        crate::memory::format_bytes(*estimate),
        crate::memory::format_bytes(*limit)
    )]
    MemoryLimit {
        request: String,
        estimate: u64,
        limit: u64,
    },
    /// A node whose weighted least-squares problem is too ill-conditioned to trust.
    #[error(
        "node {node}: its weighted least-squares problem ({neighbours} neighbour(s), \
         {basis_size} basis functions) has condition number {condition:.3e}, above the limit \
         {limit:.1e}; increase the smoothing length or lower the order"
    )]
    IllConditionedMoments {
        node: usize,
        neighbours: usize,
        basis_size: usize,
        condition: f64,
        limit: f64,
    },
    /// A crack segment that does not lie in its domain.
    #[error("crack {crack} at {position:?}: {reason}; a crack must lie inside the domain")]
    CrackOutsideDomain {
        crack: usize,
        position: Vec<f64>,
        reason: String,
    },
    /// A blue-noise placement that stopped before reaching its Stokes-error target.
    #[error(
        "blue-noise placement stopped at Stokes error {stokes:.3e} after {iterations} steps, \
         above the target {target:e}"
    )]
    PlacementNotConverged {
        stokes: f64,
        iterations: usize,
        target: f64,
    },
    /// A cloud whose neighbour graph (clipped to the domain) falls into several components:
    /// the operators of a part no edge reaches cannot be made compatible on their own.
    #[error(
        "the cloud falls into {components} unconnected parts: node {node} at {position:?} \
         belongs to one of {size} node(s), the largest has {largest}; increase h, fill the gap \
         in the cloud, or remove the isolated nodes"
    )]
    DisconnectedCloud {
        components: usize,
        node: usize,
        position: Vec<f64>,
        size: usize,
        largest: usize,
    },
    /// A cell whose quadrature points do not span the linear functions (a sliver): the Gram
    /// matrix of the variationally consistent correction ([`crate::ops::consistent`]) is
    /// singular or too ill-conditioned to solve.
    #[error(
        "integration cell {cell}: the Gram matrix of the consistent gradient correction has \
         condition number {condition:.3e}, above the limit {limit:.1e} (a sliver cell); \
         remesh with better-shaped cells"
    )]
    SingularCellCorrection {
        cell: usize,
        condition: f64,
        limit: f64,
    },
    /// An output directory that cannot be written.
    #[error("cannot write to {path}: {message}")]
    NotWritable { path: String, message: String },
}

/// Result alias of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;
