//! TOML case files of `meshless solve` and `meshless study`, and the Poisson pipeline they run:
//! cloud → h → integration mesh → MLS sampling → Nitsche assembly → solve → errors.
//!
//! Unknown keys are errors (every table is `deny_unknown_fields`); TOML errors name the line
//! and key, and expression errors name the key.

use anyhow::{bail, Context, Result};
use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::mesh::delaunay::{triangulate, PlanarDomain, TriangulationParams};
use meshless::mesh::gmsh::GmshMesh;
use meshless::mesh::{structured, Mesh};
use meshless::ops::sfem::{CellGradientKind, MeshSampling};
use meshless::pde::{
    assemble, error_norms, ErrorNorms, ExpressionSolution, Formulation, NitscheParams,
    PoissonProblem, Predicate,
};
use meshless::solve::{solve, SolverKind, SolverParams};
use meshless::Point;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A whole case file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// The domain (a 2-D box).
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
    /// Lower and upper corners `[x0, y0, x1, y1]` (default: the unit square).
    #[serde(rename = "box", default = "unit_square")]
    pub corners: [f64; 4],
}

fn unit_square() -> [f64; 4] {
    [0.0, 0.0, 1.0, 1.0]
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

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmoothingSection {
    /// A fixed support radius `h`.
    pub h: Option<f64>,
    /// `h = factor · sqrt(|Ω|/(π n))` (thesis: 4, about 16 neighbours).
    #[serde(default = "default_factor")]
    pub factor: f64,
}

impl Default for SmoothingSection {
    fn default() -> Self {
        SmoothingSection {
            h: None,
            factor: default_factor(),
        }
    }
}

fn default_factor() -> f64 {
    4.0
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshBuilder {
    /// Right triangles of a uniform grid.
    Structured,
    /// A constrained Delaunay triangulation with a target size.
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

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemSection {
    /// The constant diffusivity `κ`.
    #[serde(default = "one")]
    pub diffusivity: f64,
    /// The exact solution in `x, y`; source, Dirichlet and Neumann data are derived from it.
    pub exact: String,
    /// The Neumann part of the boundary, e.g. `y >= 0.5` (default: none, all Dirichlet).
    pub neumann: Option<String>,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    #[serde(default = "direct")]
    pub kind: SolverKind,
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    #[serde(default = "default_iterations")]
    pub max_iterations: usize,
}

impl Default for SolverSection {
    fn default() -> Self {
        SolverSection {
            kind: direct(),
            tolerance: default_tolerance(),
            max_iterations: default_iterations(),
        }
    }
}

fn direct() -> SolverKind {
    SolverKind::Direct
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
        ExpressionSolution::<2>::parse(&self.problem.exact).context("problem.exact")?;
        if let Some(p) = &self.problem.neumann {
            Predicate::<2>::parse(p).context("problem.neumann")?;
        }
        let [x0, y0, x1, y1] = self.domain.corners;
        if !(x1 > x0 && y1 > y0) {
            bail!(
                "domain.box: need x0 < x1 and y0 < y1, got {:?}",
                self.domain.corners
            );
        }
        if self.mesh.file.is_none()
            && self.mesh.size.is_none() == self.mesh.cells_per_node.is_none()
        {
            bail!("mesh: give exactly one of `size` and `cells_per_node` (or a `file`)");
        }
        if let Some(study) = &self.study {
            if study.sizes.len() < 2 {
                bail!("study.sizes: a study needs at least two cloud sizes");
            }
        }
        Ok(())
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
    pub n_nodes: usize,
    pub h: f64,
    pub n_cells: usize,
    pub nnz: usize,
    pub stabilisation: f64,
    pub errors: ErrorNorms,
    pub solver: SolverReport,
    pub timings: Timings,
}

/// A solved case: the report and the fields for output.
pub struct Solution {
    pub report: RunReport,
    pub points: Vec<Point<2>>,
    pub values: Vec<f64>,
    pub exact: Vec<f64>,
}

/// Runs the case with `n` interior nodes (overriding `cloud.n`).
pub fn run(case: &Case, n: usize) -> Result<Solution> {
    let start = Instant::now();
    let [x0, y0, x1, y1] = case.domain.corners;
    let (lower, upper) = (Point::<2>::new(x0, y0), Point::<2>::new(x1, y1));
    let domain = Domain::new_box(lower, upper)?;

    let cloud = match &case.cloud.file {
        Some(path) => meshless::io::csv::read::<2>(path)?,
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
    let h = case.smoothing.h.unwrap_or_else(|| {
        case.smoothing.factor * (domain.measure() / (std::f64::consts::PI * n_nodes as f64)).sqrt()
    });
    let cloud_s = start.elapsed().as_secs_f64();

    let phase = Instant::now();
    let mesh = build_mesh(&case.mesh, lower, upper, n_nodes)?;
    let mesh_s = phase.elapsed().as_secs_f64();

    let phase = Instant::now();
    let sampling = MeshSampling::new(&mesh, &points, h, 1, Weight::default())?;
    let shape_functions_s = phase.elapsed().as_secs_f64();

    let phase = Instant::now();
    let exact = ExpressionSolution::<2>::parse(&case.problem.exact)?;
    let neumann = case
        .problem
        .neumann
        .as_deref()
        .map(Predicate::<2>::parse)
        .transpose()?;
    let problem =
        PoissonProblem::manufactured(&exact, case.problem.diffusivity, move |x: &Point<2>| {
            neumann.as_ref().is_some_and(|p| p.holds(x))
        });
    let formulation = match case.discretisation.formulation {
        FormulationName::NodalSfem => Formulation::NodalSfem,
        FormulationName::EfgGauss => Formulation::Galerkin(CellGradientKind::GaussMls),
        FormulationName::EfgFmls => Formulation::Galerkin(CellGradientKind::OnePointFmls),
        FormulationName::EfgDmls => Formulation::Galerkin(CellGradientKind::OnePointDmls),
    };
    let mut params =
        NitscheParams::new(formulation).with_stabilisation(case.discretisation.stabilisation);
    params.penalty = case.discretisation.penalty;
    let system = assemble(&sampling, &points, h, &problem, &params)?;
    let assembly_s = phase.elapsed().as_secs_f64();

    let phase = Instant::now();
    let mut solver = SolverParams::with_kind(case.solver.kind);
    solver.tolerance = case.solver.tolerance;
    solver.max_iterations = case.solver.max_iterations;
    let (values, info) =
        solve(&system.matrix, &system.rhs, &solver).map_err(meshless::Error::from)?;
    let solve_s = phase.elapsed().as_secs_f64();

    let phase = Instant::now();
    let errors = error_norms(
        &sampling,
        &system.volumes,
        &system.nodal_gradient,
        &points,
        &values,
        &exact,
    );
    let exact_values: Vec<f64> = points
        .iter()
        .map(|x| meshless::pde::ExactSolution::value(&exact, x))
        .collect();
    let errors_s = phase.elapsed().as_secs_f64();

    Ok(Solution {
        report: RunReport {
            formulation: case.discretisation.formulation,
            n_nodes,
            h,
            n_cells: mesh.n_cells(),
            nnz: system.matrix.nnz(),
            stabilisation: case.discretisation.stabilisation,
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
        points,
        values,
        exact: exact_values,
    })
}

fn build_mesh(
    section: &MeshSection,
    lower: Point<2>,
    upper: Point<2>,
    n_nodes: usize,
) -> Result<Mesh<2>> {
    if let Some(path) = &section.file {
        let parsed =
            GmshMesh::read(path).with_context(|| format!("mesh.file {}", path.display()))?;
        return Ok(parsed.into_mesh::<2>()?);
    }
    let area = (upper - lower).product();
    let size = match (section.size, section.cells_per_node) {
        (Some(size), _) => size,
        // Structured triangles have area size²/2, Delaunay ones about size²·√3/4.
        (None, Some(ratio)) => {
            let per_cell = area / (ratio * n_nodes as f64);
            match section.builder {
                MeshBuilder::Structured => (2.0 * per_cell).sqrt(),
                MeshBuilder::Delaunay => (4.0 * per_cell / 3f64.sqrt()).sqrt(),
            }
        }
        (None, None) => unreachable!("validated: size or cells_per_node"),
    };
    if !(size > 0.0 && size.is_finite()) {
        bail!("mesh.size must be a positive number, got {size}");
    }
    Ok(match section.builder {
        MeshBuilder::Structured => {
            // An even number of cells per side puts the mid-lines (such as y = 1/2) on faces.
            let cells = |length: f64| 2 * ((length / size / 2.0).ceil() as usize).max(1);
            structured::triangles(
                lower,
                upper,
                [cells(upper.x - lower.x), cells(upper.y - lower.y)],
                None,
            )?
        }
        MeshBuilder::Delaunay => triangulate(
            &PlanarDomain::Box { lower, upper },
            TriangulationParams::with_size(size),
        )?,
    })
}
