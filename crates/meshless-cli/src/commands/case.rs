//! TOML case files of `meshless solve` and `meshless study`, and the Poisson pipeline they run:
//! cloud → h → integration mesh → MLS sampling → Nitsche assembly → solve → errors, in 2-D or
//! 3-D (set by the number of box corners).
//!
//! Unknown keys are errors (every table is `deny_unknown_fields`); TOML errors name the line
//! and key, and expression errors name the key.

use anyhow::{anyhow, bail, Context, Result};
use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::mesh::delaunay::{triangulate, PlanarDomain, TriangulationParams};
use meshless::mesh::gmsh::GmshMesh;
use meshless::mesh::{structured, Mesh};
use meshless::ops::sfem::{CellGradientKind, MeshSampling};
use meshless::pde::{
    assemble, error_norms, BoundaryExpression, BoundaryFlux, CoordinateExpression, ErrorNorms,
    ExactSolution, ExpressionSolution, Formulation, NitscheParams, PoissonProblem, Predicate,
    ScalarField,
};
use meshless::solve::{solve, SolverKind, SolverParams};
use meshless::Point;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// A whole case file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// The domain, a box whose number of corner coordinates sets the dimension.
    #[serde(default)]
    pub domain: DomainSection,
    /// The nodes.
    pub cloud: CloudSection,
    /// The smoothing length rule.
    #[serde(default)]
    pub smoothing: SmoothingSection,
    /// The integration mesh.
    pub mesh: MeshSection,
    /// Formulation, penalty and stabilisation.
    #[serde(default)]
    pub discretisation: DiscretisationSection,
    /// The PDE data.
    pub problem: ProblemSection,
    /// The linear solver.
    #[serde(default)]
    pub solver: SolverSection,
    /// Output options.
    #[serde(default)]
    pub output: OutputSection,
    /// A refinement study (used by `meshless study`).
    pub study: Option<StudySection>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSection {
    /// Lower and upper corners, `[x0, y0, x1, y1]` in 2-D or `[x0, y0, z0, x1, y1, z1]` in
    /// 3-D (default: the unit square).
    #[serde(rename = "box", default = "unit_square")]
    pub corners: Vec<f64>,
}

impl Default for DomainSection {
    fn default() -> Self {
        DomainSection {
            corners: unit_square(),
        }
    }
}

fn unit_square() -> Vec<f64> {
    vec![0.0, 0.0, 1.0, 1.0]
}

impl DomainSection {
    /// The space dimension: half the number of corner coordinates.
    pub fn dimension(&self) -> usize {
        self.corners.len() / 2
    }

    fn corners<const D: usize>(&self) -> (Point<D>, Point<D>) {
        (
            Point::from_fn(|a, _| self.corners[a]),
            Point::from_fn(|a, _| self.corners[D + a]),
        )
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CloudKindName {
    Cartesian,
    Halton,
    Hammersley,
    Random,
    Jittered,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CloudSection {
    /// Node placement.
    #[serde(default = "halton")]
    pub kind: CloudKindName,
    /// Number of interior nodes.
    #[serde(default = "default_n")]
    pub n: usize,
    /// Seed (random/jittered) or number of skipped points (Halton).
    #[serde(default)]
    pub seed: u64,
    /// Nodes on the boundary row; default `4 √n` on the unit square (0 for none).
    pub boundary_nodes: Option<usize>,
    /// A CSV file of nodes (header `x,y`) instead of a generated cloud.
    pub file: Option<PathBuf>,
}

fn halton() -> CloudKindName {
    CloudKindName::Halton
}

fn default_n() -> usize {
    2500
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmoothingSection {
    /// A fixed support radius `h`.
    pub h: Option<f64>,
    /// `h = factor · (|Ω| / (ω_D n))^{1/D}` with `ω_D` the volume of the unit ball, so that a
    /// support holds about `factor^D` nodes (default 4 in 2-D, the thesis's 16 neighbours, and
    /// 3.55 in 3-D, about 45: smaller supports give boundary nodes negative SFEM volumes, see
    /// `tests/poisson_3d.rs`).
    pub factor: Option<f64>,
}

impl SmoothingSection {
    /// The support radius for `n_nodes` nodes in a domain of measure `measure`.
    fn radius<const D: usize>(&self, measure: f64, n_nodes: usize) -> f64 {
        let (unit_ball, default_factor) = match D {
            2 => (std::f64::consts::PI, 4.0),
            _ => (4.0 / 3.0 * std::f64::consts::PI, 3.55),
        };
        self.h.unwrap_or_else(|| {
            self.factor.unwrap_or(default_factor)
                * (measure / (unit_ball * n_nodes as f64)).powf(1.0 / D as f64)
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshBuilder {
    /// Right triangles (2-D) or hexahedra (3-D) of a uniform grid.
    Structured,
    /// The six Kuhn tetrahedra of each box of a uniform grid (3-D).
    Tetrahedra,
    /// A constrained Delaunay triangulation with a target size (2-D).
    Delaunay,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSection {
    /// The builder (ignored when `file` is given).
    #[serde(default = "structured_builder")]
    pub builder: MeshBuilder,
    /// Target cell size.
    pub size: Option<f64>,
    /// Cells per node, for studies whose mesh follows the cloud (`size` from `n`).
    pub cells_per_node: Option<f64>,
    /// A gmsh `.msh` file instead of a builder.
    pub file: Option<PathBuf>,
}

fn structured_builder() -> MeshBuilder {
    MeshBuilder::Structured
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FormulationName {
    /// Nodal Nitsche with classical mesh-integrated SFEM operators (Def. 4.1, Fig. 4.2).
    NodalSfem,
    /// EFG with Gauss-MLS cell gradients (4.20).
    EfgGauss,
    /// EFG with one-point FMLS cell gradients (4.21).
    EfgFmls,
    /// EFG with one-point DMLS cell gradients (4.22); fails the patch test.
    EfgDmls,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiscretisationSection {
    #[serde(default = "efg_gauss")]
    pub formulation: FormulationName,
    /// `c` in `γ = c/h`.
    #[serde(default = "default_penalty")]
    pub penalty: f64,
    /// `δ` of the bulk stabilisation (4.15).
    #[serde(default)]
    pub stabilisation: f64,
}

impl Default for DiscretisationSection {
    fn default() -> Self {
        DiscretisationSection {
            formulation: efg_gauss(),
            penalty: default_penalty(),
            stabilisation: 0.0,
        }
    }
}

fn efg_gauss() -> FormulationName {
    FormulationName::EfgGauss
}

fn default_penalty() -> f64 {
    10.0
}

/// The PDE `−∇·(κ∇u) = s`, `u = u_D` on `∂Ω_D`, `κ∇u·n = g` on `∂Ω_N`: either an exact solution
/// from which `s`, `u_D` and `g` are derived symbolically, or the data given explicitly (each
/// explicit key overrides the derived one; without `exact` no error can be measured).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemSection {
    /// The constant diffusivity `κ`.
    #[serde(default = "one")]
    pub diffusivity: f64,
    /// The exact solution in `x, y[, z]`.
    pub exact: Option<String>,
    /// The source `s` in `x, y[, z]`.
    pub source: Option<String>,
    /// The Dirichlet value `u_D` in `x, y[, z]`.
    pub dirichlet_data: Option<String>,
    /// The Neumann flux `g` in `x, y[, z]` and the outward normal `nx, ny[, nz]`.
    pub neumann_data: Option<String>,
    /// The Neumann part of the boundary, e.g. `y >= 0.5` (default: none, all Dirichlet).
    pub neumann: Option<String>,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    /// Default: `direct` in 2-D, `cg` in 3-D (where Cholesky fill makes it 12–28× slower at
    /// 10⁴–5·10⁴ nodes, BENCHMARKS.md).
    pub kind: Option<SolverKind>,
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    #[serde(default = "default_iterations")]
    pub max_iterations: usize,
}

impl Default for SolverSection {
    fn default() -> Self {
        SolverSection {
            kind: None,
            tolerance: default_tolerance(),
            max_iterations: default_iterations(),
        }
    }
}

fn default_tolerance() -> f64 {
    1e-10
}

fn default_iterations() -> usize {
    20_000
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Write `solution.vtu` (solve) and `convergence.png` (study) into `--out`.
    #[serde(default = "yes")]
    pub files: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection { files: true }
    }
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySection {
    /// The interior cloud sizes of the sweep.
    pub sizes: Vec<usize>,
    /// Stabilisation coefficients `δ` to sweep (default: `discretisation.stabilisation` only).
    pub stabilisations: Option<Vec<f64>>,
}

impl Case {
    /// Reads and validates a case file.
    ///
    /// # Errors
    /// TOML syntax, unknown keys, wrong types (with line and key), bad expressions.
    pub fn read(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut case: Case =
            toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let base = path.parent().unwrap_or(Path::new("."));
        for file in [&mut case.cloud.file, &mut case.mesh.file].into_iter().flatten() {
            if file.is_relative() {
                *file = base.join(&*file);
            }
        }
        case.validate().with_context(|| format!("in {}", path.display()))?;
        Ok(case)
    }

    fn validate(&self) -> Result<()> {
        let corners = &self.domain.corners;
        let dimension = self.domain.dimension();
        if corners.len() != 4 && corners.len() != 6 {
            bail!(
                "domain.box: give [x0, y0, x1, y1] or [x0, y0, z0, x1, y1, z1], got {} numbers",
                corners.len()
            );
        }
        let ordered =
            |a: usize| corners[a].partial_cmp(&corners[dimension + a]) == Some(Ordering::Less);
        if !(0..dimension).all(ordered) {
            bail!("domain.box: each lower corner coordinate must be below the upper one, got {corners:?}");
        }
        match dimension {
            2 => self.problem.parse::<2>().map(drop)?,
            _ => self.problem.parse::<3>().map(drop)?,
        }
        if self.mesh.file.is_none()
            && self.mesh.size.is_none() == self.mesh.cells_per_node.is_none()
        {
            bail!("mesh: give exactly one of `size` and `cells_per_node` (or a `file`)");
        }
        if self.mesh.file.is_none() {
            match (dimension, self.mesh.builder) {
                (3, MeshBuilder::Delaunay) => bail!("mesh.builder: `delaunay` builds 2-D meshes only; use `structured`, `tetrahedra` or a `file` in 3-D"),
                (2, MeshBuilder::Tetrahedra) => bail!("mesh.builder: `tetrahedra` builds 3-D meshes only; use `structured`, `delaunay` or a `file` in 2-D"),
                _ => {}
            }
        }
        if let Some(study) = &self.study {
            if study.sizes.len() < 2 {
                bail!("study.sizes: a study needs at least two cloud sizes");
            }
            if study.stabilisations.as_ref().is_some_and(|d| d.is_empty()) {
                bail!("study.stabilisations: give at least one δ (or leave the key out)");
            }
        }
        Ok(())
    }
}

/// The exact solution (if any) of a case and its problem data.
type ParsedProblem<const D: usize> = (
    Option<Arc<ExpressionSolution<D>>>,
    PoissonProblem<'static, D>,
);

impl ProblemSection {
    /// Parses the expressions and checks that every datum is given or derivable.
    fn parse<const D: usize>(&self) -> Result<ParsedProblem<D>> {
        let kappa = self.diffusivity;
        if !(kappa > 0.0 && kappa.is_finite()) {
            bail!("problem.diffusivity must be a positive number, got {kappa}");
        }
        let exact = self
            .exact
            .as_deref()
            .map(ExpressionSolution::<D>::parse)
            .transpose()
            .context("problem.exact")?
            .map(Arc::new);
        let coordinate = |key: &str, text: &Option<String>| {
            text.as_deref()
                .map(CoordinateExpression::<D>::parse)
                .transpose()
                .with_context(|| format!("problem.{key}"))
        };
        let source = coordinate("source", &self.source)?;
        let dirichlet = coordinate("dirichlet_data", &self.dirichlet_data)?;
        let flux = self
            .neumann_data
            .as_deref()
            .map(BoundaryExpression::<D>::parse)
            .transpose()
            .context("problem.neumann_data")?;
        let part = self
            .neumann
            .as_deref()
            .map(Predicate::<D>::parse)
            .transpose()
            .context("problem.neumann")?;
        if flux.is_some() && part.is_none() {
            bail!("problem.neumann_data is given but no Neumann part: add `neumann = \"<predicate>\"`");
        }

        let missing = |key: &str| {
            anyhow!("problem.{key}: needed when there is no `exact` solution to derive it from")
        };
        let source: ScalarField<'static, D> = match (source, &exact) {
            (Some(s), _) => Box::new(move |x| s.evaluate(x)),
            (None, Some(u)) => {
                let u = Arc::clone(u);
                Box::new(move |x| -kappa * u.laplacian(x))
            }
            (None, None) => return Err(missing("source")),
        };
        let dirichlet: ScalarField<'static, D> = match (dirichlet, &exact) {
            (Some(g), _) => Box::new(move |x| g.evaluate(x)),
            (None, Some(u)) => {
                let u = Arc::clone(u);
                Box::new(move |x| u.value(x))
            }
            (None, None) => return Err(missing("dirichlet_data")),
        };
        let neumann: BoundaryFlux<'static, D> = match (flux, &exact) {
            (Some(g), _) => Box::new(move |x, n| g.evaluate(x, n)),
            (None, Some(u)) => {
                let u = Arc::clone(u);
                Box::new(move |x, n| kappa * u.gradient(x).dot(n))
            }
            (None, None) if part.is_some() => return Err(missing("neumann_data")),
            (None, None) => Box::new(|_, _| 0.0),
        };
        let problem = PoissonProblem {
            diffusivity: kappa,
            source,
            dirichlet,
            neumann,
            is_neumann: Box::new(move |x| part.as_ref().is_some_and(|p| p.holds(x))),
        };
        Ok((exact, problem))
    }
}

/// Wall time of each phase, in seconds.
#[derive(Debug, Clone, Serialize)]
pub struct Timings {
    pub cloud_s: f64,
    pub mesh_s: f64,
    pub shape_functions_s: f64,
    pub assembly_s: f64,
    pub solve_s: f64,
    pub errors_s: f64,
    pub total_s: f64,
}

/// What the linear solver did.
#[derive(Debug, Clone, Serialize)]
pub struct SolverReport {
    pub kind: String,
    pub iterations: usize,
    pub residual: f64,
}

/// The report of one solve (JSON keys are stable).
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    pub formulation: FormulationName,
    pub dimension: usize,
    pub n_nodes: usize,
    pub h: f64,
    pub n_cells: usize,
    pub nnz: usize,
    pub stabilisation: f64,
    /// `null` when the case has no exact solution.
    pub errors: Option<ErrorNorms>,
    pub solver: SolverReport,
    pub timings: Timings,
}

/// A solved case: the report and the nodal fields for output (2-D points have `z = 0`).
pub struct Solution {
    pub report: RunReport,
    pub points: Vec<Point<3>>,
    pub values: Vec<f64>,
    /// The exact solution at the nodes, if the case has one.
    pub exact: Option<Vec<f64>>,
}

/// Runs the case with `n` interior nodes (overriding `cloud.n`) and stabilisation `δ`
/// (overriding `discretisation.stabilisation`).
pub fn run(case: &Case, n: usize, delta: f64) -> Result<Solution> {
    match case.domain.dimension() {
        2 => run_in::<2>(case, n, delta, build_mesh_2d),
        _ => run_in::<3>(case, n, delta, build_mesh_3d),
    }
}

/// The integration mesh of a box `[lower, upper]` for `n_nodes` nodes.
type MeshBuilderFn<const D: usize> = fn(&MeshSection, Point<D>, Point<D>, usize) -> Result<Mesh<D>>;

fn run_in<const D: usize>(
    case: &Case,
    n: usize,
    delta: f64,
    build_mesh: MeshBuilderFn<D>,
) -> Result<Solution> {
    let start = Instant::now();
    let (lower, upper) = case.domain.corners::<D>();
    let domain = Domain::new_box(lower, upper)?;

    let cloud = match &case.cloud.file {
        Some(path) => {
            let dimension = meshless::io::csv::dimension(path)?;
            if dimension != D {
                bail!(
                    "cloud.file {} holds {dimension}-D nodes but the domain is {D}-D",
                    path.display()
                );
            }
            meshless::io::csv::read::<D>(path)?
        }
        None => {
            let kind = match case.cloud.kind {
                CloudKindName::Cartesian => CloudKind::Cartesian,
                CloudKindName::Halton => CloudKind::Halton {
                    skip: case.cloud.seed,
                },
                CloudKindName::Hammersley => CloudKind::Hammersley,
                CloudKindName::Random => CloudKind::Random {
                    seed: case.cloud.seed,
                },
                CloudKindName::Jittered => CloudKind::Jittered {
                    amplitude: 0.5,
                    seed: case.cloud.seed,
                },
            };
            let interior = PointCloud::generate(&domain, kind, n)?;
            let row = case
                .cloud
                .boundary_nodes
                .unwrap_or_else(|| super::common::default_boundary_nodes(&domain, n));
            if row > 0 {
                interior.with_boundary_row(&domain, row)?
            } else {
                interior
            }
        }
    };
    cloud.validate()?;
    let points = cloud.points;
    let n_nodes = points.len();
    let h = case.smoothing.radius::<D>(domain.measure(), n_nodes);
    let cloud_s = start.elapsed().as_secs_f64();

    let phase = Instant::now();
    let mesh = build_mesh(&case.mesh, lower, upper, n_nodes)?;
    let mesh_s = phase.elapsed().as_secs_f64();

    let phase = Instant::now();
    let sampling = MeshSampling::new(&mesh, &points, h, 1, Weight::default())?;
    let shape_functions_s = phase.elapsed().as_secs_f64();

    let phase = Instant::now();
    let (exact, problem) = case.problem.parse::<D>()?;
    let formulation = match case.discretisation.formulation {
        FormulationName::NodalSfem => Formulation::NodalSfem,
        FormulationName::EfgGauss => Formulation::Galerkin(CellGradientKind::GaussMls),
        FormulationName::EfgFmls => Formulation::Galerkin(CellGradientKind::OnePointFmls),
        FormulationName::EfgDmls => Formulation::Galerkin(CellGradientKind::OnePointDmls),
    };
    let mut params = NitscheParams::new(formulation).with_stabilisation(delta);
    params.penalty = case.discretisation.penalty;
    let system = assemble(&sampling, &points, h, &problem, &params)?;
    let assembly_s = phase.elapsed().as_secs_f64();

    let phase = Instant::now();
    let default_solver = if D == 2 {
        SolverKind::Direct
    } else {
        SolverKind::Cg
    };
    let mut solver = SolverParams::with_kind(case.solver.kind.unwrap_or(default_solver));
    solver.tolerance = case.solver.tolerance;
    solver.max_iterations = case.solver.max_iterations;
    let (values, info) =
        solve(&system.matrix, &system.rhs, &solver).map_err(meshless::Error::from)?;
    let solve_s = phase.elapsed().as_secs_f64();

    let phase = Instant::now();
    let errors = exact.as_deref().map(|u| {
        error_norms(
            &sampling,
            &system.volumes,
            &system.nodal_gradient,
            &points,
            &values,
            u,
        )
    });
    let exact_values = exact.as_deref().map(|u| points.iter().map(|x| u.value(x)).collect());
    let errors_s = phase.elapsed().as_secs_f64();

    Ok(Solution {
        report: RunReport {
            formulation: case.discretisation.formulation,
            dimension: D,
            n_nodes,
            h,
            n_cells: mesh.n_cells(),
            nnz: system.matrix.nnz(),
            stabilisation: delta,
            errors,
            solver: SolverReport {
                kind: info.kind.to_string(),
                iterations: info.iterations,
                residual: info.residual,
            },
            timings: Timings {
                cloud_s,
                mesh_s,
                shape_functions_s,
                assembly_s,
                solve_s,
                errors_s,
                total_s: start.elapsed().as_secs_f64(),
            },
        },
        points: points
            .iter()
            .map(|x| Point::<3>::from_fn(|a, _| if a < D { x[a] } else { 0.0 }))
            .collect(),
        values,
        exact: exact_values,
    })
}

/// The cell size of a builder: `size`, or the one giving `cells_per_node · n_nodes` cells of
/// volume `measure / cells` each, a cell holding `fill` times `size^D`.
fn cell_size(
    section: &MeshSection,
    measure: f64,
    n_nodes: usize,
    fill: f64,
    d: i32,
) -> Result<f64> {
    let size = match (section.size, section.cells_per_node) {
        (Some(size), _) => size,
        (None, Some(ratio)) => (measure / (ratio * n_nodes as f64) / fill).powf(1.0 / d as f64),
        (None, None) => bail!("mesh: give `size` or `cells_per_node`"),
    };
    if !(size > 0.0 && size.is_finite()) {
        bail!("mesh.size must be a positive number, got {size}");
    }
    Ok(size)
}

/// An even number of cells per side of `length`, so that mid-planes (such as y = 1/2) lie on
/// faces.
fn cells_along(length: f64, size: f64) -> usize {
    2 * ((length / size / 2.0).ceil() as usize).max(1)
}

fn build_mesh_2d(
    section: &MeshSection,
    lower: Point<2>,
    upper: Point<2>,
    n_nodes: usize,
) -> Result<Mesh<2>> {
    if let Some(path) = &section.file {
        return read_mesh(path);
    }
    let area = (upper - lower).product();
    // Structured triangles have area size²/2, Delaunay ones about size²·√3/4.
    Ok(match section.builder {
        MeshBuilder::Structured => {
            let size = cell_size(section, area, n_nodes, 0.5, 2)?;
            structured::triangles(
                lower,
                upper,
                [
                    cells_along(upper.x - lower.x, size),
                    cells_along(upper.y - lower.y, size),
                ],
                None,
            )?
        }
        MeshBuilder::Tetrahedra => bail!("mesh.builder: `tetrahedra` builds 3-D meshes only"),
        MeshBuilder::Delaunay => triangulate(
            &PlanarDomain::Box { lower, upper },
            TriangulationParams::with_size(cell_size(
                section,
                area,
                n_nodes,
                3f64.sqrt() / 4.0,
                2,
            )?),
        )?,
    })
}

fn build_mesh_3d(
    section: &MeshSection,
    lower: Point<3>,
    upper: Point<3>,
    n_nodes: usize,
) -> Result<Mesh<3>> {
    if let Some(path) = &section.file {
        return read_mesh(path);
    }
    let volume = (upper - lower).product();
    let extent = upper - lower;
    let cells = |size: f64| [0, 1, 2].map(|a| cells_along(extent[a], size));
    // A hexahedron has volume size³, each of its six Kuhn tetrahedra size³/6.
    Ok(match section.builder {
        MeshBuilder::Structured => {
            let size = cell_size(section, volume, n_nodes, 1.0, 3)?;
            structured::hexahedra(lower, upper, cells(size), None)?
        }
        MeshBuilder::Tetrahedra => {
            let size = cell_size(section, volume, n_nodes, 1.0 / 6.0, 3)?;
            structured::tetrahedra(lower, upper, cells(size), None)?
        }
        MeshBuilder::Delaunay => bail!("mesh.builder: `delaunay` builds 2-D meshes only"),
    })
}

fn read_mesh<const D: usize>(path: &Path) -> Result<Mesh<D>> {
    let parsed = GmshMesh::read(path).with_context(|| format!("mesh.file {}", path.display()))?;
    parsed
        .into_mesh::<D>()
        .with_context(|| format!("mesh.file {}", path.display()))
}
