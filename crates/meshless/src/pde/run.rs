//! The pipeline of an elliptic run, in the order of the thesis's experiments:
//! cloud → support radius → integration mesh → MLS sampling → assembly → solve → errors.
//!
//! [`Discretisation::build`] makes the first four from a [`Setup`]; [`solve_sampled`] runs the
//! algebra of any [`EllipticProblem`] on it; [`run`] does both for the problem of a set-up
//! (Poisson or elasticity) and returns a typed [`RunReport`] with the fields ([`Solution`]). Every front end
//! (CLI, examples, tests, Python) calls these rather than re-writing the chain.

use super::elasticity::{self, ElasticityProblem, Material, StressFields};
use super::exact::{ExactDisplacement, ExactSolution, Shifted};
use super::nitsche::finite;
use super::setup::{DomainSetup, MeshBuilder, MeshSetup, ProblemSetup, Setup};
use super::trace_elasticity::MechanicsReport;
use super::weak::assemble_weak;
use super::{
    assemble, cloud_sums, displacement_error_norms, error_norms, ErrorNorms, Formulation,
    FormulationName, LinearSystem, NitscheParams, PdeError, PdeResult, PoissonProblem,
};
use crate::cloud::{default_boundary_nodes, PointCloud};
use crate::geometry::Domain;
use crate::io::vtk::{write_mesh, write_point_cloud, Field, FieldValues};
use crate::mesh::delaunay::{triangulate, PlanarDomain, TriangulationParams};
use crate::mesh::gmsh::GmshMesh;
use crate::mesh::{structured, Mesh, MeshError};
use crate::neighbors::NeighborSearch;
use crate::ops::correction::CorrectionError;
use crate::ops::pipeline::{
    build_operators_with, BoundaryRule, Construction, NodalVolumes, OperatorSetup,
};
use crate::ops::sfem::{CentroidDerivatives, MeshSampling};
use crate::progress::{Progress, ProgressSink};
use crate::solve::{OwnStack, SolveInfo, SolverParams, SystemSolver};
use crate::sparse::CsrMatrix;
use crate::sum::deterministic_sum;
use crate::Point;
use nalgebra::SMatrix;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a problem adds to the shared pipeline: its assembly on a sampled cloud and its error
/// measures. A scalar problem has one unknown per node; a vector problem (elasticity) `D`,
/// interleaved node by node, and brings its own assembly and norms — not another pipeline.
pub trait EllipticProblem<const D: usize> {
    /// Unknowns per node.
    const COMPONENTS: usize;

    /// The linear system on `sampling`.
    ///
    /// # Errors
    /// The assembly's own ([`PdeError`]).
    fn assemble(
        &self,
        sampling: &MeshSampling<D>,
        points: &[Point<D>],
        h: f64,
        params: &NitscheParams,
    ) -> PdeResult<LinearSystem<D>>;

    /// The near null space of the operator without boundary conditions, given to the AMG
    /// solver: the constants (one vector of `COMPONENTS` values per node).
    fn near_null_space(&self, points: &[Point<D>]) -> Vec<Vec<f64>> {
        vec![vec![1.0; Self::COMPONENTS * points.len()]]
    }
}

impl<const D: usize> EllipticProblem<D> for PoissonProblem<'_, D> {
    const COMPONENTS: usize = 1;

    fn assemble(
        &self,
        sampling: &MeshSampling<D>,
        points: &[Point<D>],
        h: f64,
        params: &NitscheParams,
    ) -> PdeResult<LinearSystem<D>> {
        assemble(sampling, points, h, self, params)
    }
}

impl<const D: usize> EllipticProblem<D> for ElasticityProblem<'_, D> {
    const COMPONENTS: usize = D;

    fn assemble(
        &self,
        sampling: &MeshSampling<D>,
        points: &[Point<D>],
        h: f64,
        params: &NitscheParams,
    ) -> PdeResult<LinearSystem<D>> {
        elasticity::assemble(sampling, points, h, self, params)
    }

    /// The rigid-body motions ([`elasticity::rigid_body_modes`]).
    fn near_null_space(&self, points: &[Point<D>]) -> Vec<Vec<f64>> {
        elasticity::rigid_body_modes(points)
    }
}

/// A cloud, its support radius, an integration mesh and the MLS shape functions sampled on it.
#[derive(Debug, Clone)]
pub struct Discretisation<const D: usize> {
    /// The nodes (interior and boundary row).
    pub points: Vec<Point<D>>,
    /// The support radius.
    pub h: f64,
    /// The integration mesh.
    pub mesh: Mesh<D>,
    /// The shape functions sampled on the mesh.
    pub sampling: MeshSampling<D>,
    /// Wall seconds of the cloud, mesh and sampling phases.
    pub seconds: [f64; 3],
}

/// Refuses a support radius at least the diameter of the domain's bounding box: every support
/// would then hold every node, and the system would be dense and its operators meaningless
/// (issue 16, class 4).
fn check_support_fits<const D: usize>(h: f64, domain: &Domain<D>) -> PdeResult<()> {
    let (lower, upper) = domain.bounding_box();
    let diameter = (upper - lower).norm();
    if h >= diameter {
        return Err(PdeError::InvalidSetup {
            key: "smoothing".into(),
            message: format!(
                "the support radius h = {h} is not smaller than the domain's diameter \
                 {diameter}: every support would cover the whole domain (a dense, meaningless \
                 system); give a smaller `h` or `factor`, or more nodes"
            ),
        });
    }
    Ok(())
}

/// The mesh builders of a space dimension (2 and 3 are the dimensions with builders).
pub trait MeshBuilders<const D: usize> {
    /// The mesh of the builder of `section` for `domain` — a box, or in 2-D with the Delaunay
    /// builder a polygon with holes (its edges are constrained) — where `cell_size(fill)` is
    /// the target size of a cell of volume `fill · size^D`.
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] for a builder of the other dimension or a domain it cannot
    /// mesh (naming `domain`), and the builders'.
    fn build(
        section: &MeshSetup,
        domain: &Domain<D>,
        cell_size: &dyn Fn(f64) -> f64,
    ) -> PdeResult<Mesh<D>>;
}

/// The builders of [`MeshBuilders`], for `D` = 2 and 3.
#[derive(Debug, Clone, Copy)]
pub struct Builders;

impl<const D: usize> Discretisation<D>
where
    Builders: MeshBuilders<D>,
{
    /// The discretisation of `setup` (which must be `D`-dimensional and valid), reporting each
    /// phase to `progress`.
    ///
    /// # Errors
    /// Bad cloud data, a cloud file of another dimension, a mesh that cannot be built, a
    /// centroid too poorly supported for the MLS basis.
    ///
    /// # Panics
    /// If `setup.dimension() != D`.
    pub fn build(setup: &Setup, progress: &dyn ProgressSink) -> PdeResult<Self> {
        let (points, h, mesh, [cloud_s, mesh_s]) = cloud_and_mesh::<D>(setup, progress)?;
        progress.report(Progress::Phase("shape functions"));
        let phase = Instant::now();
        let disc = &setup.discretisation;
        // Only the one-point cell gradients and the volume-based SFEM use derivatives at the
        // centroids; skipping them saves a third of the sampling time.
        let derivatives = match disc.formulation {
            FormulationName::EfgFmls | FormulationName::EfgDmls | FormulationName::NodalVsfem => {
                CentroidDerivatives::Sampled
            }
            FormulationName::EfgGauss
            | FormulationName::NodalSfem
            | FormulationName::EfgVc
            | FormulationName::WeakBoundaryNodes
            | FormulationName::Trace => CentroidDerivatives::Skipped,
        };
        let mut sampling =
            MeshSampling::build(&mesh, &points, h, disc.order, disc.weight(), derivatives)?;
        if disc.formulation == FormulationName::EfgVc {
            sampling = sampling.with_consistent(&mesh, &points, h, disc.order, disc.weight())?;
        }
        if disc.formulation == FormulationName::NodalVsfem {
            sampling = sampling.with_volume_sfem(&mesh, &points, h, disc.order, disc.weight())?;
        }
        Ok(Discretisation {
            points,
            h,
            mesh,
            sampling,
            seconds: [cloud_s, mesh_s, phase.elapsed().as_secs_f64()],
        })
    }
}

/// The first two phases of [`Discretisation::build`]: the nodes, the support radius and the
/// integration mesh of `setup` (`D`-dimensional and valid), with the seconds of each phase —
/// what a run that samples the shape functions by pieces ([`super::piece`]) starts from.
///
/// # Errors
/// As [`Discretisation::build`], the sampling's aside.
///
/// # Panics
/// If `setup.dimension() != D`.
#[allow(clippy::type_complexity)]
pub fn cloud_and_mesh<const D: usize>(
    setup: &Setup,
    progress: &dyn ProgressSink,
) -> PdeResult<(Vec<Point<D>>, f64, Mesh<D>, [f64; 2])>
where
    Builders: MeshBuilders<D>,
{
    assert_eq!(setup.dimension(), D, "a {D}-D set-up");
    let start = Instant::now();
    progress.report(Progress::Phase("cloud"));
    let domain = setup.domain.domain::<D>()?;
    let cloud = cloud(setup, &domain)?;
    cloud.validate()?;
    let points = cloud.points;
    let rule = setup.smoothing.rule(D)?;
    let h = rule.radius::<D>(domain.measure(), points.len());
    check_support_fits(h, &domain)?;
    let cloud_s = start.elapsed().as_secs_f64();

    progress.report(Progress::Phase("mesh"));
    let phase = Instant::now();
    let section = setup.mesh.as_ref().ok_or_else(|| PdeError::InvalidSetup {
        key: "mesh".into(),
        message: "this formulation integrates on a mesh: add a [mesh] table".into(),
    })?;
    let mesh = build_mesh(section, &setup.domain, points.len())?;
    Ok((points, h, mesh, [cloud_s, phase.elapsed().as_secs_f64()]))
}

/// The integration mesh of a `[mesh]` table on `domain`: read from the table's `file` (a box
/// domain), or built with the cell size of `size`, `cells` or `cells_per_node · n_nodes` cells
/// (on a box, or by the Delaunay builder on a 2-D polygon, [`MeshBuilders::build`]).
///
/// # Errors
/// [`PdeError::InvalidSetup`] for a bad table ([`MeshSetup::validate`]), a domain the mesh
/// cannot cover or not `D`-dimensional, and an unreadable file; the builders' errors.
pub fn build_mesh<const D: usize>(
    section: &MeshSetup,
    domain: &DomainSetup,
    n_nodes: usize,
) -> PdeResult<Mesh<D>>
where
    Builders: MeshBuilders<D>,
{
    section.validate(D)?;
    let is_box = domain.is_box();
    let domain = domain.domain::<D>()?;
    match &section.file {
        Some(_) if !is_box => Err(not_meshable(
            "a mesh file is the integration mesh of a `box` domain",
        )),
        Some(path) => read_mesh(path),
        None => {
            let size = |fill| cell_size(section, domain.measure(), n_nodes, fill, D);
            Builders::build(section, &domain, &size)
        }
    }
}

/// The nodes of `setup`: read from its file, or generated with a boundary row.
fn cloud<const D: usize>(setup: &Setup, domain: &Domain<D>) -> PdeResult<PointCloud<D>> {
    let section = &setup.cloud;
    let interior = interior_cloud(setup, domain)?;
    if section.file.is_some() {
        return Ok(interior);
    }
    let n = interior.n_nodes();
    let row = section
        .boundary_nodes
        .unwrap_or_else(|| default_boundary_nodes(domain, n));
    Ok(if row > 0 {
        interior.with_boundary_row(domain, row)?
    } else {
        interior
    })
}

/// The nodes of `setup` without a boundary row: read from its file (checked to lie in the
/// domain), or generated in `domain` by rejection from a covering sequence or lattice of its
/// bounding box.
fn interior_cloud<const D: usize>(setup: &Setup, domain: &Domain<D>) -> PdeResult<PointCloud<D>> {
    let section = &setup.cloud;
    if let Some(path) = &section.file {
        let dimension = crate::io::csv::dimension(path)?;
        if dimension != D {
            return Err(PdeError::InvalidSetup {
                key: "cloud.file".into(),
                message: format!(
                    "{} holds {dimension}-D nodes but the domain is {D}-D",
                    path.display()
                ),
            });
        }
        let cloud = crate::io::csv::read::<D>(path)?;
        cloud.check_inside(domain)?;
        return Ok(cloud);
    }
    let kind = section.kind().kind(section.seed, 0.5);
    Ok(PointCloud::generate(domain, kind, section.n())?)
}

/// The cell size of a builder: `size`, or the one giving `cells_per_node · n_nodes` cells of
/// volume `measure / cells` each, a cell holding `fill` times `size^D`.
fn cell_size(section: &MeshSetup, measure: f64, n_nodes: usize, fill: f64, d: usize) -> f64 {
    match (section.size, section.cells_per_node) {
        (Some(size), _) => size,
        (None, Some(ratio)) => (measure / (ratio * n_nodes as f64) / fill).powf(1.0 / d as f64),
        (None, None) => unreachable!("MeshSetup::validate requires a mesh rule"),
    }
}

/// Boxes along each axis: `cells`, or an even number per side of length `extent[a]` for the
/// cell size (so that mid-planes such as `y = 1/2` lie on faces).
fn boxes<const D: usize>(
    section: &MeshSetup,
    extent: Point<D>,
    size: impl Fn() -> f64,
) -> [usize; D] {
    match &section.cells {
        Some(cells) => std::array::from_fn(|a| cells[a]),
        None => {
            let size = size();
            std::array::from_fn(|a| 2 * ((extent[a] / size / 2.0).ceil() as usize).max(1))
        }
    }
}

/// A domain the mesh builders cannot cover, naming `domain`.
fn not_meshable(message: &str) -> PdeError {
    PdeError::InvalidSetup {
        key: "domain".into(),
        message: message.into(),
    }
}

/// `domain` if it is a box.
fn box_of<const D: usize>(domain: &Domain<D>) -> PdeResult<(Point<D>, Point<D>)> {
    match domain {
        Domain::Box { lower, upper } => Ok((*lower, *upper)),
        _ => Err(not_meshable(
            "a mesh is built on a `box` domain, or on a 2-D `polygon` (holes and `gmsh` \
             boundaries included) by `builder = \"delaunay\"`",
        )),
    }
}

fn wrong_dimension(message: &str) -> PdeError {
    PdeError::InvalidSetup {
        key: "mesh.builder".into(),
        message: message.into(),
    }
}

fn read_mesh<const D: usize>(path: &Path) -> PdeResult<Mesh<D>> {
    let in_file = |e: MeshError| PdeError::InvalidSetup {
        key: "mesh.file".into(),
        message: format!("{}: {e}", path.display()),
    };
    GmshMesh::read(path)
        .and_then(GmshMesh::into_mesh::<D>)
        .map_err(in_file)
}

impl MeshBuilders<2> for Builders {
    fn build(
        section: &MeshSetup,
        domain: &Domain<2>,
        cell_size: &dyn Fn(f64) -> f64,
    ) -> PdeResult<Mesh<2>> {
        // Structured triangles have area size²/2, Delaunay ones about size²·√3/4.
        let delaunay = |planar| {
            triangulate(
                &planar,
                TriangulationParams::with_size(cell_size(3f64.sqrt() / 4.0)),
            )
        };
        Ok(match section.builder {
            MeshBuilder::Structured => {
                let (lower, upper) = box_of(domain)?;
                let cells = boxes(section, upper - lower, || cell_size(0.5));
                structured::triangles(lower, upper, cells, None)?
            }
            MeshBuilder::Tetrahedra => {
                return Err(wrong_dimension("`tetrahedra` builds 3-D meshes only"))
            }
            MeshBuilder::Delaunay => match domain {
                Domain::Polygon(polygon) => {
                    let ring = |l: &Vec<[f64; 2]>| l.iter().map(|&p| Point::<2>::from(p)).collect();
                    let (outer, holes) = polygon.loops().split_first().expect("an outer loop");
                    delaunay(PlanarDomain::Polygon {
                        outer: ring(outer),
                        holes: holes.iter().map(ring).collect(),
                    })?
                }
                _ => {
                    let (lower, upper) = box_of(domain)?;
                    delaunay(PlanarDomain::Box { lower, upper })?
                }
            },
        })
    }
}

impl MeshBuilders<3> for Builders {
    fn build(
        section: &MeshSetup,
        domain: &Domain<3>,
        cell_size: &dyn Fn(f64) -> f64,
    ) -> PdeResult<Mesh<3>> {
        // A hexahedron has volume size³, each of its six Kuhn tetrahedra size³/6.
        let (lower, upper) = box_of(domain)?;
        Ok(match section.builder {
            MeshBuilder::Structured => {
                let cells = boxes(section, upper - lower, || cell_size(1.0));
                structured::hexahedra(lower, upper, cells, None)?
            }
            MeshBuilder::Tetrahedra => {
                let cells = boxes(section, upper - lower, || cell_size(1.0 / 6.0));
                structured::tetrahedra(lower, upper, cells, None)?
            }
            MeshBuilder::Delaunay => {
                return Err(wrong_dimension("`delaunay` builds 2-D meshes only"))
            }
        })
    }
}

/// The assembled system of a problem, its solution and what the solver did.
#[derive(Debug, Clone)]
pub struct SampledSolution<const D: usize> {
    /// The assembled system.
    pub system: LinearSystem<D>,
    /// The nodal values (`COMPONENTS` per node).
    pub values: Vec<f64>,
    /// The solver's report.
    pub solver: SolveInfo,
    /// How the free constant of a pure Neumann problem was fixed (`None` otherwise).
    pub mean_constraint: Option<MeanConstraint>,
    /// Wall seconds of the assembly and the solve.
    pub seconds: [f64; 2],
}

impl<const D: usize> SampledSolution<D> {
    /// The error norms against `exact` ([`error_norms`]).
    pub fn errors(
        &self,
        sampling: &MeshSampling<D>,
        points: &[Point<D>],
        exact: &dyn ExactSolution<D>,
    ) -> ErrorNorms {
        error_norms(
            sampling,
            &self.system.volumes,
            &self.system.nodal_gradient,
            points,
            &self.values,
            exact,
        )
    }
}

impl<const D: usize> SampledSolution<D> {
    /// The error norms of a displacement against `exact` ([`displacement_error_norms`]).
    pub fn displacement_errors(
        &self,
        sampling: &MeshSampling<D>,
        points: &[Point<D>],
        exact: &dyn ExactDisplacement<D>,
    ) -> ErrorNorms {
        displacement_error_norms(
            Some(sampling),
            &self.system.volumes,
            &self.system.nodal_gradient,
            points,
            &self.values,
            exact,
        )
    }
}

/// Assembles and solves `problem` on a sampled cloud.
///
/// # Errors
/// The assembly's ([`EllipticProblem::assemble`]) and the solver's ([`PdeError::Solve`]).
pub fn solve_sampled<const D: usize, P: EllipticProblem<D>>(
    problem: &P,
    sampling: &MeshSampling<D>,
    points: &[Point<D>],
    h: f64,
    params: &NitscheParams,
    solver: &SolverParams,
    progress: &dyn ProgressSink,
) -> PdeResult<SampledSolution<D>> {
    solve_sampled_with(
        problem, sampling, points, h, params, solver, &OwnStack, progress,
    )
}

/// [`solve_sampled`] with the systems solved by `engine`.
///
/// # Errors
/// As [`solve_sampled`].
#[allow(clippy::too_many_arguments)]
pub fn solve_sampled_with<const D: usize, P: EllipticProblem<D>>(
    problem: &P,
    sampling: &MeshSampling<D>,
    points: &[Point<D>],
    h: f64,
    params: &NitscheParams,
    solver: &SolverParams,
    engine: &dyn SystemSolver,
    progress: &dyn ProgressSink,
) -> PdeResult<SampledSolution<D>> {
    progress.report(Progress::Phase("assembly"));
    let phase = Instant::now();
    let system = problem.assemble(sampling, points, h, params)?;
    let assembly_s = phase.elapsed().as_secs_f64();
    progress.report(Progress::Phase("solve"));
    let phase = Instant::now();
    let near_null = problem.near_null_space(points);
    let (values, info, mean_constraint) = if system.floating_constant {
        let (values, info, constraint) =
            solve_zero_mean(&system.matrix, &system.rhs, &system.volumes, solver, engine)?;
        (values, info, Some(constraint))
    } else {
        let (values, info) = engine.solve(&system.matrix, &system.rhs, solver, &near_null)?;
        (values, info, None)
    };
    Ok(SampledSolution {
        system,
        values,
        solver: info,
        mean_constraint,
        seconds: [assembly_s, phase.elapsed().as_secs_f64()],
    })
}

/// The constant of a pure Neumann problem, fixed by the zero mean `Σ_i V_i u_i = 0`
/// (issue 16, class 4); errors are measured against the exact solution with its own mean
/// removed the same way.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanConstraint {
    /// Always `"zero-mean"`: `Σ_i V_i u_i = 0`.
    pub constraint: &'static str,
    /// The discrete compatibility defect of the data, `|Σ_i b_i| / Σ_i |b_i|` (zero for data
    /// that satisfy `∫ s + ∫ g = 0` exactly); the part of `b` along the constants is removed
    /// before the solve.
    pub data_defect: f64,
}

/// Solves a pure Neumann system `K u = b` with `K 1 = 0`: `b` is projected onto the range of
/// `K` (`b − 1 (1·b)/n`, the orthogonal complement of the constants), one node is pinned to
/// zero (the reduced matrix is SPD, so every solver applies, and the pinned row holds by
/// `1ᵀ K = 0`), and the constant is then shifted to `Σ_i V_i u_i = 0`.
///
/// # Errors
/// The solver's ([`PdeError::Solve`]).
fn solve_zero_mean(
    matrix: &CsrMatrix,
    rhs: &[f64],
    volumes: &[f64],
    solver: &SolverParams,
    engine: &dyn SystemSolver,
) -> PdeResult<(Vec<f64>, SolveInfo, MeanConstraint)> {
    let n = rhs.len();
    let sum = deterministic_sum(n, |i| rhs[i]);
    let magnitude: f64 = rhs.iter().map(|b| b.abs()).sum();
    let data_defect = if magnitude > 0.0 {
        sum.abs() / magnitude
    } else {
        0.0
    };
    let pin = 0;
    let mut rhs: Vec<f64> = rhs.iter().map(|b| b - sum / n as f64).collect();
    rhs[pin] = 0.0;
    let matrix = matrix.pinned(&[pin]);
    let (mut values, info) = engine.solve(&matrix, &rhs, solver, &[vec![1.0; n]])?;
    let mean = volume_mean(&values, volumes);
    values.iter_mut().for_each(|u| *u -= mean);
    Ok((
        values,
        info,
        MeanConstraint {
            constraint: "zero-mean",
            data_defect,
        },
    ))
}

/// `u − c` with `c` the volume mean of `u` over `points`: the exact solution fixed as a pure
/// Neumann solve fixes its constant ([`solve_zero_mean`]).
///
/// # Errors
/// [`PdeError::NonFiniteDatum`] where `u` is not finite at a node.
fn zero_mean_exact<'a, const D: usize>(
    u: &'a dyn ExactSolution<D>,
    points: &[Point<D>],
    volumes: &[f64],
) -> PdeResult<Shifted<'a, D>> {
    let values = Exact::Scalar(u).at(points)?;
    Ok(Shifted {
        exact: u,
        shift: volume_mean(&values, volumes),
    })
}

/// The volume-weighted mean `Σ_i V_i u_i / Σ_i V_i`.
fn volume_mean(u: &[f64], volumes: &[f64]) -> f64 {
    deterministic_sum(u.len(), |i| volumes[i] * u[i])
        / deterministic_sum(volumes.len(), |i| volumes[i])
}

/// Wall time of each phase, in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timings {
    pub cloud_s: f64,
    pub mesh_s: f64,
    pub shape_functions_s: f64,
    pub assembly_s: f64,
    pub solve_s: f64,
    pub errors_s: f64,
    pub total_s: f64,
}

/// The PDE a run solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum ProblemKind {
    /// `−∇·(κ∇u) = s`.
    Poisson,
    /// `−∇·σ(u) = f`.
    Elasticity,
}

/// The report of one run (its JSON keys are stable: scripts read them).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    pub problem: ProblemKind,
    pub formulation: FormulationName,
    pub dimension: usize,
    pub n_nodes: usize,
    pub h: f64,
    pub n_cells: usize,
    pub nnz: usize,
    pub stabilisation: f64,
    /// The Stokes error `‖∇*1‖_{L²(C)}` of the nodal operators (the weak form with boundary
    /// nodes; for the trace formulation its eq. 4.50; absent for the mesh formulations).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_error: Option<f64>,
    /// The order-1 Stokes error of `efg-vc`: the defect of the cell identity
    /// `∫ ∇̃φ p + ∫ φ ∇p = ∮ φ p n` for linear `p`
    /// ([`crate::ops::consistent::CorrectedGradients::linear_stokes_error`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_error_linear: Option<f64>,
    /// The interior nodes `|C̊|` (the unknowns) of the trace formulation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n_interior: Option<usize>,
    /// The boundary nodes `|∂C|` of the trace formulation (one per edge leaving `Ω`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n_boundary_nodes: Option<usize>,
    /// `null` when the set-up has no exact solution.
    pub errors: Option<ErrorNorms>,
    /// Present for a pure Neumann problem: how its constant was fixed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_constraint: Option<MeanConstraint>,
    /// Elasticity (trace and Nitsche formulations): stress concentration, reactions, the largest
    /// principal stress and where it occurs (keys at the top level of the report).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub mechanics: Option<MechanicsReport>,
    pub solver: SolveInfo,
    pub timings: Timings,
}

/// A solved set-up: the report and the fields for output.
#[derive(Debug, Clone)]
pub struct Solution<const D: usize> {
    /// The report.
    pub report: RunReport,
    /// The nodes.
    pub points: Vec<Point<D>>,
    /// Unknowns per node: 1 (Poisson) or `D` (elasticity, a displacement).
    pub components: usize,
    /// The nodal values, `components` per node, interleaved.
    pub values: Vec<f64>,
    /// The exact solution at the nodes, if the set-up has one (laid out as `values`).
    pub exact: Option<Vec<f64>>,
    /// The integration mesh (`None` for the weak form with boundary nodes).
    pub mesh: Option<Mesh<D>>,
    /// The MLS reconstruction `⟨u⟩(x_c)` at the cell centroids (what `l2_mesh` integrates;
    /// empty without a mesh).
    pub reconstruction: Vec<f64>,
    /// The exact solution at the cell centroids, if the set-up has one.
    pub exact_cells: Option<Vec<f64>>,
    /// The stress at the nodes (elasticity).
    pub stress: Option<StressFields<D>>,
}

/// The exact solution of a run, scalar or vector.
#[derive(Clone, Copy)]
enum Exact<'a, const D: usize> {
    Scalar(&'a dyn ExactSolution<D>),
    Displacement(&'a dyn ExactDisplacement<D>),
}

impl<const D: usize> Exact<'_, D> {
    /// The exact values at `points`, interleaved as the unknowns.
    fn at(&self, points: &[Point<D>]) -> PdeResult<Vec<f64>> {
        let mut values = Vec::with_capacity(points.len());
        for x in points {
            match self {
                Exact::Scalar(u) => values.push(finite("exact solution", x, u.value(x))?),
                Exact::Displacement(u) => {
                    for value in u.displacement(x).iter() {
                        values.push(finite("exact solution", x, *value)?);
                    }
                }
            }
        }
        Ok(values)
    }

    fn errors(
        &self,
        solved: &SampledSolution<D>,
        sampling: &MeshSampling<D>,
        points: &[Point<D>],
    ) -> ErrorNorms {
        match self {
            Exact::Scalar(u) => solved.errors(sampling, points, *u),
            Exact::Displacement(u) => solved.displacement_errors(sampling, points, *u),
        }
    }
}

/// Runs the problem of `setup` (Poisson or elasticity) in `D` dimensions.
///
/// # Errors
/// [`Setup::validate`]'s, [`Discretisation::build`]'s and [`solve_sampled`]'s.
///
/// # Panics
/// If `setup.dimension() != D`.
pub fn run<const D: usize>(setup: &Setup, progress: &dyn ProgressSink) -> PdeResult<Solution<D>>
where
    Builders: MeshBuilders<D>,
{
    run_with(setup, progress, &OwnStack)
}

/// [`run`] with every linear system solved by `engine` (PETSc in `meshless-petsc`).
///
/// # Errors
/// As [`run`].
///
/// # Panics
/// If `setup.dimension() != D`.
pub fn run_with<const D: usize>(
    setup: &Setup,
    progress: &dyn ProgressSink,
    engine: &dyn SystemSolver,
) -> PdeResult<Solution<D>>
where
    Builders: MeshBuilders<D>,
{
    let start = Instant::now();
    setup.validate()?;
    if setup.discretisation.is_weak() {
        return run_weak(setup, progress, engine, start);
    }
    if setup.discretisation.is_trace() {
        return run_trace(setup, progress, engine, start);
    }
    let disc = Discretisation::<D>::build(setup, progress)?;
    match &setup.problem {
        ProblemSetup::Poisson(poisson) => {
            let (exact, problem) = poisson.parse::<D>()?;
            let exact = exact.as_deref().map(|u| Exact::Scalar(u));
            finish(setup, disc, &problem, exact, None, start, progress, engine)
        }
        ProblemSetup::Elasticity(elasticity) => {
            let (exact, problem) = elasticity.parse::<D>()?;
            let exact = exact.as_deref().map(|u| Exact::Displacement(u));
            let mechanics = |disc: &Discretisation<D>, solved: &SampledSolution<D>, stress: &_| {
                super::nitsche_mechanics::mechanics(
                    setup, elasticity, &problem, disc, solved, stress,
                )
            };
            let material = Some((problem.material, &mechanics as &Mechanics<'_, D>));
            finish(
                setup, disc, &problem, exact, material, start, progress, engine,
            )
        }
    }
}

/// What an elasticity run reports beyond the errors ([`super::nitsche_mechanics`]).
type Mechanics<'a, const D: usize> = dyn Fn(&Discretisation<D>, &SampledSolution<D>, &StressFields<D>) -> PdeResult<MechanicsReport>
    + 'a;

/// Solves `problem` on `disc` and measures it: the part of [`run`] every problem shares
/// (an elasticity problem brings its material and mechanics).
#[allow(clippy::too_many_arguments)]
fn finish<const D: usize, P: EllipticProblem<D>>(
    setup: &Setup,
    disc: Discretisation<D>,
    problem: &P,
    exact: Option<Exact<'_, D>>,
    material: Option<(Material, &Mechanics<'_, D>)>,
    start: Instant,
    progress: &dyn ProgressSink,
    engine: &dyn SystemSolver,
) -> PdeResult<Solution<D>> {
    let params = setup.discretisation.nitsche();
    let solved = solve_sampled_with(
        problem,
        &disc.sampling,
        &disc.points,
        disc.h,
        &params,
        &setup.solver.params(D),
        engine,
        progress,
    )?;

    progress.report(Progress::Phase("errors"));
    let phase = Instant::now();
    // A pure Neumann solution has zero mean: compare with the exact one fixed the same way.
    let shifted;
    let exact = match (exact, &solved.mean_constraint) {
        (Some(Exact::Scalar(u)), Some(_)) => {
            shifted = zero_mean_exact(u, &disc.points, &solved.system.volumes)?;
            Some(Exact::Scalar(&shifted as &dyn ExactSolution<D>))
        }
        (exact, _) => exact,
    };
    let exact_values = exact.map(|u| u.at(&disc.points)).transpose()?;
    let exact_cells = exact.map(|u| u.at(&disc.sampling.cell_centroids)).transpose()?;
    let errors = exact.map(|u| u.errors(&solved, &disc.sampling, &disc.points));
    let reconstruction = disc
        .sampling
        .cell_values
        .kron_identity(P::COMPONENTS)
        .mul_vec(&solved.values);
    let stress = material.map(|(m, _)| StressFields::at_nodes(&m, &solved.system, &solved.values));
    let mechanics = match (material, &stress) {
        (Some((_, mechanics)), Some(stress)) => Some(mechanics(&disc, &solved, stress)?),
        _ => None,
    };
    let stokes_error_linear = match (&disc.sampling.consistent, params.formulation) {
        (Some(rules), Formulation::Consistent(consistency)) => {
            Some(rules.corrected(consistency)?.linear_stokes_error(rules))
        }
        _ => None,
    };
    let errors_s = phase.elapsed().as_secs_f64();

    let [cloud_s, mesh_s, shape_functions_s] = disc.seconds;
    let [assembly_s, solve_s] = solved.seconds;
    let report = RunReport {
        problem: match setup.problem {
            ProblemSetup::Poisson(_) => ProblemKind::Poisson,
            ProblemSetup::Elasticity(_) => ProblemKind::Elasticity,
        },
        formulation: setup.discretisation.formulation,
        dimension: D,
        n_nodes: disc.points.len(),
        h: disc.h,
        n_cells: disc.mesh.n_cells(),
        nnz: solved.system.matrix.nnz(),
        stabilisation: params.stabilisation,
        stokes_error: None,
        stokes_error_linear,
        n_interior: None,
        n_boundary_nodes: None,
        errors,
        mean_constraint: solved.mean_constraint,
        mechanics,
        solver: solved.solver,
        timings: Timings {
            cloud_s,
            mesh_s,
            shape_functions_s,
            assembly_s,
            solve_s,
            errors_s,
            total_s: start.elapsed().as_secs_f64(),
        },
    };
    Ok(Solution {
        report,
        points: disc.points,
        components: P::COMPONENTS,
        values: solved.values,
        exact: exact_values,
        mesh: Some(disc.mesh),
        reconstruction,
        exact_cells,
        stress,
    })
}

/// The weak form with boundary nodes ([`super::weak`]): the interior cloud, the nodal triple
/// of [`build_operators_with`] (uniform volumes, the boundary row projected onto Prop. 2.3, the
/// gradient and its correction), assembly, solve and the cloud error norms.
fn run_weak<const D: usize>(
    setup: &Setup,
    progress: &dyn ProgressSink,
    engine: &dyn SystemSolver,
    start: Instant,
) -> PdeResult<Solution<D>> {
    progress.report(Progress::Phase("cloud"));
    let domain = setup.domain.domain::<D>()?;
    let interior = interior_cloud(setup, &domain)?;
    let row = setup
        .cloud
        .boundary_nodes
        .unwrap_or_else(|| default_boundary_nodes(&domain, interior.n_nodes()));
    let rule = setup.smoothing.rule(D)?;
    check_support_fits(
        rule.radius::<D>(domain.measure(), interior.n_nodes() + row),
        &domain,
    )?;
    let disc = &setup.discretisation;
    let operator_setup = OperatorSetup {
        construction: Construction::Gradient(disc.gradient_kind()),
        kernel: disc.kernel,
        volumes: NodalVolumes::Uniform,
        boundary: BoundaryRule::Row {
            nodes: Some(row),
            project: true,
        },
        smoothing: rule,
        search: NeighborSearch::default(),
        correction: disc.correction_params(),
    };
    let cloud_s = start.elapsed().as_secs_f64();

    progress.report(Progress::Phase("operators"));
    let phase = Instant::now();
    let (cloud, operators, operators_report) =
        build_operators_with(&operator_setup, interior, &domain, engine).map_err(|e| match e {
            CorrectionError::Data(e) => PdeError::Data(e),
            CorrectionError::Solve(e) => PdeError::Solve(e),
        })?;
    cloud.validate()?;
    let h = operators_report.h;
    let operators_s = phase.elapsed().as_secs_f64();

    let poisson = match &setup.problem {
        ProblemSetup::Poisson(poisson) => poisson,
        ProblemSetup::Elasticity(elasticity) => {
            return super::weak_elasticity::run(
                setup,
                elasticity,
                cloud,
                &operators,
                &operators_report,
                [cloud_s, operators_s],
                progress,
                engine,
                start,
            )
        }
    };
    progress.report(Progress::Phase("assembly"));
    let phase = Instant::now();
    let (exact, problem) = poisson.parse::<D>()?;
    let taylor = disc.taylor();
    let system = assemble_weak(
        &operators,
        &cloud.points,
        &cloud.boundary,
        h,
        &problem,
        &taylor,
    )?;
    let assembly_s = phase.elapsed().as_secs_f64();
    progress.report(Progress::Phase("solve"));
    let phase = Instant::now();
    let ones = vec![1.0; system.rhs.len()];
    let (values, solver) = engine.solve(
        &system.matrix,
        &system.rhs,
        &setup.solver.params(D),
        &[ones],
    )?;
    let solve_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("errors"));
    let phase = Instant::now();
    let exact_values = exact
        .as_deref()
        .map(|u| {
            cloud
                .points
                .iter()
                .map(|x| finite("exact solution", x, u.value(x)))
                .collect::<PdeResult<Vec<f64>>>()
        })
        .transpose()?;
    let errors = exact.as_deref().map(|u| {
        let (l2, h1) = cloud_sums(
            &system.volumes,
            &system.nodal_gradient,
            &cloud.points,
            &values,
            u,
        );
        ErrorNorms::from_sums(l2, None, h1)
    });
    let errors_s = phase.elapsed().as_secs_f64();
    let report = RunReport {
        problem: ProblemKind::Poisson,
        formulation: disc.formulation,
        dimension: D,
        n_nodes: cloud.n_nodes(),
        h,
        n_cells: 0,
        nnz: system.matrix.nnz(),
        stabilisation: taylor.delta,
        stokes_error: Some(operators_report.stokes_error),
        stokes_error_linear: None,
        n_interior: None,
        n_boundary_nodes: None,
        errors,
        mean_constraint: None,
        mechanics: None,
        solver,
        timings: Timings {
            cloud_s,
            mesh_s: 0.0,
            shape_functions_s: operators_s,
            assembly_s,
            solve_s,
            errors_s,
            total_s: start.elapsed().as_secs_f64(),
        },
    };
    Ok(Solution {
        report,
        points: cloud.points,
        values,
        exact: exact_values,
        components: 1,
        mesh: None,
        reconstruction: Vec::new(),
        exact_cells: None,
        stress: None,
    })
}

/// The covering cloud of the trace formulation and its support radius: the set-up's file, or
/// `cloud.n` interior nodes on average — the cloud kind on the domain's bounding box widened
/// by `h` on every side (so that every edge leaving `Ω` is captured), with
/// `n · |box| / |Ω|` nodes; `h` follows the smoothing rule for `n` nodes in `Ω` (for a file,
/// for its nodes inside `Ω`).
pub(super) fn trace_cover<const D: usize>(
    setup: &Setup,
    domain: &Domain<D>,
) -> PdeResult<(Vec<Point<D>>, f64)> {
    let section = &setup.cloud;
    let rule = setup.smoothing.rule(D)?;
    let (cover, n) = match &section.file {
        Some(path) => {
            let dimension = crate::io::csv::dimension(path)?;
            if dimension != D {
                return Err(PdeError::InvalidSetup {
                    key: "cloud.file".into(),
                    message: format!(
                        "{} holds {dimension}-D nodes but the domain is {D}-D",
                        path.display()
                    ),
                });
            }
            let cover = crate::io::csv::read::<D>(path)?;
            cover.validate()?;
            let inside = cover
                .points
                .iter()
                .filter(|x| domain.contains_with_margin(x, 0.0))
                .count();
            if inside == 0 {
                let (lower, upper) = domain.bounding_box();
                return Err(PdeError::InvalidSetup {
                    key: "cloud.file".into(),
                    message: format!(
                        "none of the {} nodes of {} lies inside the domain (bounding box {:?} \
                         to {:?}): the cover must contain it",
                        cover.points.len(),
                        path.display(),
                        lower.as_slice(),
                        upper.as_slice()
                    ),
                });
            }
            (cover.points, inside)
        }
        None => {
            let n = section.n();
            let h = rule.radius::<D>(domain.measure(), n);
            let (lower, upper) = domain.bounding_box();
            let margin = Point::<D>::repeat(h);
            let cover_box = Domain::new_box(lower - margin, upper + margin)?;
            let count = (n as f64 * cover_box.measure() / domain.measure()).ceil() as usize;
            let kind = section.kind().kind(section.seed, 0.5);
            (PointCloud::generate(&cover_box, kind, count)?.points, n)
        }
    };
    let h = rule.radius::<D>(domain.measure(), n);
    check_support_fits(h, domain)?;
    Ok((cover, h))
}

/// The trace formulation ([`super::trace`]): the covering cloud clipped to the domain with a
/// boundary node on every edge that leaves it, the nodal operators and their correction for
/// (4.47), static condensation, assembly (4.45), solve, the interior error norms and the Stokes
/// error (4.50). The solution holds the interior nodes, then the boundary nodes with their
/// trace values.
fn run_trace<const D: usize>(
    setup: &Setup,
    progress: &dyn ProgressSink,
    engine: &dyn SystemSolver,
    start: Instant,
) -> PdeResult<Solution<D>> {
    use super::trace::{
        assemble_trace_with_cracks, error_sums, stokes_error, TraceCloud, TraceOperators,
    };
    progress.report(Progress::Phase("cloud"));
    let poisson = match &setup.problem {
        ProblemSetup::Poisson(poisson) => poisson,
        ProblemSetup::Elasticity(elasticity) => {
            return super::trace_elasticity::run(setup, elasticity, progress, engine, start)
        }
    };
    let (exact, problem) = poisson.parse::<D>()?;
    let crack_dirichlet = poisson.crack_dirichlet::<D>()?;
    let domain = setup.domain.domain::<D>()?;
    let cracks = setup.domain.cracks::<D>()?;
    let (cover, h) = trace_cover(setup, &domain)?;
    let cloud = TraceCloud::with_cracks(&cover, &domain, &cracks, h, NeighborSearch::default())?;
    let cloud_s = start.elapsed().as_secs_f64();

    progress.report(Progress::Phase("operators"));
    let phase = Instant::now();
    let disc = &setup.discretisation;
    let correction = disc.correction_params();
    let operators = TraceOperators::new_with(
        cloud,
        &domain,
        h,
        disc.gradient_kind(),
        disc.kernel,
        correction.as_ref(),
        engine,
    )
    .map_err(|e| match e {
        CorrectionError::Data(e) => PdeError::Data(e),
        CorrectionError::Solve(e) => PdeError::Solve(e),
    })?;
    let operators_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("assembly"));
    let phase = Instant::now();
    let taylor = disc.taylor();
    let system = assemble_trace_with_cracks(&operators, h, &problem, &crack_dirichlet, &taylor)?;
    let assembly_s = phase.elapsed().as_secs_f64();
    progress.report(Progress::Phase("solve"));
    let phase = Instant::now();
    let n = operators.cloud.n_interior;
    let volumes = &operators.volumes[..n];
    let params = setup.solver.params(D);
    let (interior, solver, mean_constraint) = if system.floating_constant {
        let (values, info, constraint) =
            solve_zero_mean(&system.matrix, &system.rhs, volumes, &params, engine)?;
        (values, info, Some(constraint))
    } else {
        let ones = vec![1.0; system.rhs.len()];
        let (values, info) = engine.solve(&system.matrix, &system.rhs, &params, &[ones])?;
        (values, info, None)
    };
    let solve_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("errors"));
    let phase = Instant::now();
    let points = operators.cloud.points.clone();
    // A pure Neumann solution has zero mean: compare with the exact one fixed the same way.
    let shifted;
    let exact = match (exact.as_deref(), &mean_constraint) {
        (Some(u), Some(_)) => {
            shifted = zero_mean_exact(u, &points[..n], volumes)?;
            Some(&shifted as &dyn ExactSolution<D>)
        }
        (exact, _) => exact.map(|u| u as &dyn ExactSolution<D>),
    };
    // Boundary nodes at their data points: a crack-face node sees its own face's value.
    let sided: Vec<Point<D>> = (0..points.len())
        .map(|k| match k.checked_sub(n) {
            Some(b) => operators.cloud.data_point(b),
            None => points[k],
        })
        .collect();
    let exact_values = exact
        .map(|u| {
            sided
                .iter()
                .map(|x| finite("exact solution", x, u.value(x)))
                .collect::<PdeResult<Vec<f64>>>()
        })
        .transpose()?;
    let errors = exact.map(|u| {
        let (l2, h1) = error_sums(&operators, &system, &interior, &|x| u.value(x), &|x| {
            u.gradient(x)
        });
        ErrorNorms::from_sums(l2, None, h1)
    });
    let stokes = stokes_error(&operators, &system);
    let errors_s = phase.elapsed().as_secs_f64();
    let cloud = &operators.cloud;
    let report = RunReport {
        problem: ProblemKind::Poisson,
        formulation: disc.formulation,
        dimension: D,
        n_nodes: cloud.n_interior,
        h,
        n_cells: 0,
        nnz: system.matrix.nnz(),
        stabilisation: taylor.delta,
        stokes_error: Some(stokes),
        stokes_error_linear: None,
        n_interior: Some(cloud.n_interior),
        n_boundary_nodes: Some(cloud.n_boundary()),
        errors,
        mean_constraint,
        mechanics: None,
        solver,
        timings: Timings {
            cloud_s,
            mesh_s: 0.0,
            shape_functions_s: operators_s,
            assembly_s,
            solve_s,
            errors_s,
            total_s: start.elapsed().as_secs_f64(),
        },
    };
    Ok(Solution {
        report,
        values: system.full_field(&interior),
        points,
        exact: exact_values,
        components: 1,
        mesh: None,
        reconstruction: Vec::new(),
        exact_cells: None,
        stress: None,
    })
}

impl<const D: usize> Solution<D> {
    /// Writes `solution.vtu` (the nodes with the `solution` field — `displacement`, a vector,
    /// for elasticity, with `stress` (tensor), `von_mises` and `principal_stress` (largest
    /// first) — and `exact` and `error` when there is an exact solution) and, when there is an
    /// integration mesh, `reconstruction.vtu` (the mesh with the solution, exact and error
    /// fields as cell data, the reconstruction at the centroids) into `dir`, which must exist.
    /// Returns the paths written.
    ///
    /// # Errors
    /// [`PdeError::Data`] with the I/O failure.
    pub fn write_vtu(&self, dir: &Path) -> PdeResult<Vec<PathBuf>> {
        let nodes = dir.join("solution.vtu");
        let mut node_arrays = self.arrays(&self.values, self.exact.as_deref());
        if let Some(stress) = &self.stress {
            node_arrays.push(("stress", Array::Tensor(stress.stress.clone())));
            node_arrays.push(("von_mises", Array::Scalar(stress.von_mises.clone())));
            node_arrays.push(("principal_stress", Array::Vector(stress.principal.clone())));
        }
        write_point_cloud(&nodes, &self.points, &fields(&node_arrays))?;
        let Some(mesh) = &self.mesh else {
            return Ok(vec![nodes]);
        };
        let cells = dir.join("reconstruction.vtu");
        let cell_arrays = self.arrays(&self.reconstruction, self.exact_cells.as_deref());
        write_mesh(&cells, mesh, &[], &fields(&cell_arrays))?;
        Ok(vec![nodes, cells])
    }

    /// Writes the nodes `nodes` (a range of node indices) with the fields of
    /// `solution.vtu` to `path`: one rank's piece of a distributed run, indexed by a `.pvtu`
    /// ([`crate::io::vtk::write_pvtu`]). Returns each field's name and component count.
    ///
    /// # Errors
    /// [`PdeError::Data`] with the I/O failure.
    ///
    /// # Panics
    /// If `nodes` reaches past the last node.
    pub fn write_vtu_piece(
        &self,
        path: &Path,
        nodes: std::ops::Range<usize>,
    ) -> PdeResult<Vec<(&'static str, usize)>> {
        let c = self.components;
        let dofs = nodes.start * c..nodes.end * c;
        let exact = self.exact.as_deref().map(|e| &e[dofs.clone()]);
        let mut arrays = self.arrays(&self.values[dofs], exact);
        if let Some(stress) = &self.stress {
            let r = nodes.clone();
            arrays.push(("stress", Array::Tensor(stress.stress[r.clone()].to_vec())));
            arrays.push((
                "von_mises",
                Array::Scalar(stress.von_mises[r.clone()].to_vec()),
            ));
            arrays.push((
                "principal_stress",
                Array::Vector(stress.principal[r].to_vec()),
            ));
        }
        write_point_cloud(path, &self.points[nodes], &fields(&arrays))?;
        Ok(arrays
            .iter()
            .map(|(name, array)| {
                let components = match array {
                    Array::Scalar(_) => 1,
                    Array::Vector(_) => 3,
                    Array::Tensor(_) => 9,
                };
                (*name, components)
            })
            .collect())
    }

    /// The solution, and `exact` and `error = values − exact` when `exact` is known, as scalars
    /// or (`D` components) vectors.
    fn arrays(&self, values: &[f64], exact: Option<&[f64]>) -> Vec<(&'static str, Array<D>)> {
        let array = |v: Vec<f64>| {
            if self.components == 1 {
                Array::Scalar(v)
            } else {
                Array::Vector(v.chunks(D).map(Point::from_column_slice).collect())
            }
        };
        let name = if self.components == 1 {
            "solution"
        } else {
            "displacement"
        };
        let mut arrays = vec![(name, array(values.to_vec()))];
        if let Some(exact) = exact {
            let error = values.iter().zip(exact).map(|(u, e)| u - e).collect();
            arrays.push(("exact", array(exact.to_vec())));
            arrays.push(("error", array(error)));
        }
        arrays
    }
}

/// An owned array of one value per node or cell.
enum Array<const D: usize> {
    Scalar(Vec<f64>),
    Vector(Vec<Point<D>>),
    Tensor(Vec<SMatrix<f64, D, D>>),
}

/// The named arrays as VTK fields.
fn fields<'a, const D: usize>(arrays: &'a [(&'static str, Array<D>)]) -> Vec<Field<'a, D>> {
    arrays
        .iter()
        .map(|(name, array)| Field {
            name,
            values: match array {
                Array::Scalar(v) => FieldValues::Scalar(v),
                Array::Vector(v) => FieldValues::Vector(v),
                Array::Tensor(v) => FieldValues::Tensor(v),
            },
        })
        .collect()
}
