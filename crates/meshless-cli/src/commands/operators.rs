//! `meshless operators`: build a triple (volumes, boundary, gradient) and report its consistency
//! and compatibility, for one cloud or a refinement sweep (thesis Fig. 2.4 / Fig. 4.12); with
//! `--consistency`, also the order-1 compatibility of the `efg-vc` mesh sampling (issue 18).

use super::common::{by_name, count, positive, CloudArgs, DomainSpec};
use super::progress::Bar;
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use meshless::geometry::{Crack, Domain};
use meshless::kernel::{Kernel, Weight};
use meshless::neighbors::NeighborSearch;
use meshless::ops::consistent::{Consistency, ConsistentSampling, LinearCompatibility};
use meshless::ops::construction::GradientKind;
use meshless::ops::correction::{CorrectionParams, CorrectionSolver};
use meshless::ops::pipeline::{
    build_operators_with, BoundaryRule, Construction, NodalVolumes, OperatorSetup, OperatorsReport,
};
use meshless::pde::run::{build_mesh, Builders, MeshBuilders};
use meshless::pde::setup::{DomainSetup, MeshBuilder, MeshSetup};
use meshless::smoothing::{default_operators_spacing_factor, SmoothingRule};
use meshless::solve::{OwnStack, SystemSolver};
use meshless::study::log_log_slope;
use meshless::volume::construction::VolumeKind;
use meshless::volume::placement::PlacementInfo;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GradientArg {
    Sph,
    Rsph0,
    Rsph1,
    Dmls,
    Fmls,
    /// The volume-based gradient `A_ij = ∂V_i/∂x_j` of a volume function (`--volumes`).
    Volume,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WeightArg {
    Regular,
    Singular,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VolumesArg {
    Uniform,
    Sph,
    /// Determinant volumes D.14 (with `--gradient volume` only).
    Det,
    /// Determinant volumes D.15 (with `--gradient volume` only).
    DetAffine,
    /// Voronoi cells clipped to a 2-D box (with `--gradient volume` only).
    Voronoi,
    /// RKHS volumes of order 1 on a 2-D box (with `--gradient volume` only).
    Rkhs,
    /// RKHS volumes of order 0, "implicit SPH" (with `--gradient volume` only).
    RkhsImplicit,
}

impl VolumesArg {
    fn volume_kind(self) -> Option<VolumeKind> {
        match self {
            VolumesArg::Uniform => None,
            VolumesArg::Sph => Some(VolumeKind::Sph),
            VolumesArg::Det => Some(VolumeKind::Determinant),
            VolumesArg::DetAffine => Some(VolumeKind::DeterminantAffine),
            VolumesArg::Voronoi => Some(VolumeKind::Voronoi),
            VolumesArg::Rkhs => Some(VolumeKind::Rkhs),
            VolumesArg::RkhsImplicit => Some(VolumeKind::RkhsImplicitSph),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    /// Sparse Cholesky of the correction system.
    Direct,
    /// Jacobi-preconditioned conjugate gradients.
    Cg,
    /// Conjugate gradients preconditioned by smoothed-aggregation AMG with the affine near
    /// null space.
    Amg,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BoundaryArg {
    /// A row of evenly spaced boundary nodes with Γ_i = (|∂Ω|/n_bou) n(x_i).
    Row,
    /// No boundary operator (Γ = 0).
    None,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ConsistencyArg {
    /// The raw MLS gradient.
    None,
    /// Corrected for `p = 1` (Gauss-MLS, eq. 4.20, at the cell points).
    Constant,
    /// Corrected for the linear `p` (issue 18): the defect is round-off.
    Linear,
}

impl From<ConsistencyArg> for Consistency {
    fn from(arg: ConsistencyArg) -> Self {
        match arg {
            ConsistencyArg::None => Consistency::None,
            ConsistencyArg::Constant => Consistency::Constant,
            ConsistencyArg::Linear => Consistency::Linear,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SearchArg {
    CellList,
    KdTree,
}

/// Arguments of `meshless operators`.
#[derive(Debug, Args)]
pub struct OperatorsCommand {
    #[command(flatten)]
    pub cloud: CloudArgs,
    /// Gradient construction.
    #[arg(long, value_enum, default_value = "dmls")]
    pub gradient: GradientArg,
    /// Polynomial order of DMLS/FMLS (1 or 2).
    #[arg(long, default_value_t = 1)]
    pub order: usize,
    /// Least-squares weight of DMLS: the kernel profile, or the singular (1−q)²/q².
    #[arg(long, value_enum, default_value = "regular")]
    pub weight: WeightArg,
    /// Kernel profile (SPH kernel and regular least-squares weight): wendland-c2, wendland-c4
    /// or cubic-spline.
    #[arg(long, value_parser = by_name::<Kernel>, default_value = "wendland-c2")]
    pub kernel: Kernel,
    /// Support radius h = F (|Ω|/(ω_D n))^{1/D}, about F^D neighbours (the convention of case
    /// files' `[smoothing] factor`).
    #[arg(long, value_name = "F", conflicts_with = "h_factor", value_parser = positive, allow_negative_numbers = true)]
    pub support_factor: Option<f64>,
    /// Support radius h = F_s (|Ω|/n)^{1/D}, F_s node spacings (default: 4/√π ≈ 2.26 in 2-D,
    /// i.e. support factor 4, about 16 neighbours; 2.0 in 3-D, about 33).
    #[arg(long, value_name = "F_S", value_parser = positive, allow_negative_numbers = true)]
    pub h_factor: Option<f64>,
    /// Nodal volumes.
    #[arg(long, value_enum, default_value = "uniform")]
    pub volumes: VolumesArg,
    /// Boundary operator.
    #[arg(long, value_enum, default_value = "row")]
    pub boundary: BoundaryArg,
    /// Size of the boundary row (default: |∂Ω| / s^{D−1} for the mean spacing s).
    #[arg(long, value_name = "N", value_parser = count)]
    pub boundary_nodes: Option<usize>,
    /// Project Γ onto the affine set of Prop. 2.3 for the chosen volumes.
    #[arg(long)]
    pub project_boundary: bool,
    /// Neighbour search back end.
    #[arg(long, value_enum, default_value = "cell-list")]
    pub search: SearchArg,
    /// Correct the gradient for compatibility by the least-norm global correction
    /// (Defs. 2.21–2.22), with the gradient's own weight.
    #[arg(long)]
    pub correct: bool,
    /// Partial correction: stop once the Stokes error is at most this (with --correct).
    #[arg(long, value_name = "X", requires = "correct", value_parser = positive, allow_negative_numbers = true)]
    pub stokes_target: Option<f64>,
    /// Solver of the correction system.
    #[arg(long, value_enum, default_value = "direct")]
    pub solver: SolverArg,
    /// Blue-noise clouds (--kind blue-noise): Stokes error at which the placement stops.
    #[arg(long, default_value_t = 1.0, value_parser = positive, allow_negative_numbers = true)]
    pub placement_target: f64,
    /// Comma-separated interior node counts of a refinement sweep.
    #[arg(long, value_delimiter = ',', value_name = "N,N,…", value_parser = count)]
    pub sweep: Option<Vec<usize>>,
    /// Print a JSON report instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Build the trace formulation's operators (thesis §4.3.4) instead: the cloud (`--n`
    /// nodes on average inside the domain, generated on its bounding box widened by h, or
    /// `--cloud`) is a cover clipped to the domain with a boundary node on every edge that
    /// leaves it; reports the counts and the Stokes error (4.50) with Dirichlet data on all of
    /// ∂Ω, crack faces included (`--correct` for the compatible operators). A domain file
    /// (`--domain FILE.toml`) may hold cracks; an edge crossing one is severed.
    #[arg(long, conflicts_with_all = ["sweep", "boundary_nodes", "project_boundary"])]
    pub trace: bool,
    /// Also sample the MLS shape functions of `--order`, `--weight` and `--kernel` at the
    /// points of the `efg-vc` cell rule on an integration mesh of the (box) domain (one
    /// structured triangle per node in 2-D; six Kuhn tetrahedra per box, one box per node, in
    /// 3-D), correct their gradients for `none`, `constant` or `linear`, and report the defect
    /// of the order-1 cell identity (`linear_compatibility`: `stokes_error_linear`, the
    /// largest cell defect and its cell), as `solve` reports it for `efg-vc`.
    #[arg(long, value_enum, conflicts_with = "trace")]
    pub consistency: Option<ConsistencyArg>,
    /// Solve the correction system with PETSc on the ranks of
    /// `mpirun -n N meshless operators … --correct --petsc` (a build with the `petsc` feature);
    /// rank 0 prints the report, with a `petsc` section.
    #[arg(long, requires = "correct", conflicts_with_all = ["sweep", "trace"])]
    pub petsc: bool,
    /// PETSc options, after `--` (with `--petsc`): `-- -ksp_type gmres -pc_type hypre`.
    #[arg(last = true, allow_hyphen_values = true)]
    pub petsc_options: Vec<String>,
}

impl OperatorsCommand {
    fn construction(&self) -> Result<Construction> {
        if !(1..=2).contains(&self.order) {
            bail!("--order must be 1 or 2, got {}", self.order);
        }
        let needs_order = matches!(self.gradient, GradientArg::Dmls | GradientArg::Fmls);
        if !needs_order && self.order != 1 {
            bail!("--order applies to dmls and fmls only");
        }
        if self.weight == WeightArg::Singular && self.gradient != GradientArg::Dmls {
            bail!("--weight singular applies to dmls only");
        }
        let volume_function = !matches!(self.volumes, VolumesArg::Uniform | VolumesArg::Sph);
        if self.gradient == GradientArg::Volume && self.volumes == VolumesArg::Uniform {
            bail!("--gradient volume needs a volume function: --volumes sph, det, det-affine, voronoi, rkhs or rkhs-implicit");
        }
        if volume_function && self.gradient != GradientArg::Volume {
            bail!(
                "--volumes {:?} defines its own gradient: use it with --gradient volume",
                self.volumes
            );
        }
        let gradient = |kind| Construction::Gradient(kind);
        Ok(match self.gradient {
            GradientArg::Sph => gradient(GradientKind::Sph),
            GradientArg::Rsph0 => gradient(GradientKind::Rsph0),
            GradientArg::Rsph1 => gradient(GradientKind::Rsph1),
            GradientArg::Dmls => gradient(GradientKind::Dmls {
                order: self.order,
                singular: self.weight == WeightArg::Singular,
            }),
            GradientArg::Fmls => gradient(GradientKind::Fmls { order: self.order }),
            GradientArg::Volume => Construction::Volume(
                self.volumes.volume_kind().expect("checked above: a volume function"),
            ),
        })
    }

    /// The library's operator set-up of these flags in `d` dimensions.
    fn setup(&self, d: usize) -> Result<OperatorSetup> {
        let smoothing = match (self.support_factor, self.h_factor) {
            (Some(f), _) => SmoothingRule::Neighbours(f),
            (None, Some(f)) => SmoothingRule::Spacing(f),
            (None, None) => SmoothingRule::Spacing(default_operators_spacing_factor(d)),
        };
        let smoothing = smoothing.validated().map_err(|e| {
            let flag = if self.support_factor.is_some() {
                "--support-factor"
            } else {
                "--h-factor"
            };
            anyhow::anyhow!("{flag}: {e}")
        })?;
        let correction = self.correct.then(|| {
            let solver = match self.solver {
                SolverArg::Direct => CorrectionSolver::Direct,
                SolverArg::Cg => CorrectionSolver::ConjugateGradient,
                SolverArg::Amg => CorrectionSolver::Multigrid,
            };
            CorrectionParams::default()
                .with_solver(solver)
                .with_stokes_target(self.stokes_target)
        });
        Ok(OperatorSetup {
            construction: self.construction()?,
            kernel: self.kernel,
            volumes: match self.volumes {
                VolumesArg::Sph => NodalVolumes::Sph,
                _ => NodalVolumes::Uniform,
            },
            boundary: match self.boundary {
                BoundaryArg::Row => BoundaryRule::Row {
                    nodes: self.boundary_nodes,
                    project: self.project_boundary,
                },
                BoundaryArg::None => BoundaryRule::None,
            },
            smoothing,
            search: match self.search {
                SearchArg::CellList => NeighborSearch::CellList,
                SearchArg::KdTree => NeighborSearch::KdTree,
            },
            correction,
        })
    }
}

pub fn run(command: &OperatorsCommand) -> Result<()> {
    if command.petsc {
        return super::petsc::run_operators(command);
    }
    if !command.petsc_options.is_empty() {
        bail!(
            "PETSc options ({}) are given but --petsc is not",
            command.petsc_options.join(" ")
        );
    }
    let (spec, dimension) = command.cloud.resolve()?;
    if command.sweep.is_some() && command.cloud.cloud.is_some() {
        bail!("--sweep generates its clouds; it cannot be combined with --cloud");
    }
    match dimension {
        2 => run_in(command, &spec, &spec.domain::<2>()?, &spec.cracks::<2>()?),
        _ => run_in(command, &spec, &spec.domain::<3>()?, &spec.cracks::<3>()?),
    }
}

/// One build of `command` (no sweep, no trace) with its correction system solved by `engine`:
/// `meshless operators --correct --petsc` on every rank.
#[cfg(feature = "petsc")]
pub fn single_report(command: &OperatorsCommand, engine: &dyn SystemSolver) -> Result<Report> {
    let (spec, dimension) = command.cloud.resolve()?;
    match dimension {
        2 => build_single(
            command,
            &spec,
            &spec.domain::<2>()?,
            &spec.cracks::<2>()?,
            engine,
        ),
        _ => build_single(
            command,
            &spec,
            &spec.domain::<3>()?,
            &spec.cracks::<3>()?,
            engine,
        ),
    }
}

/// Builds the operators of `command` on its cloud of `n` interior nodes of `domain`, the
/// correction solved by `engine`, and reports them.
fn build_report<const D: usize>(
    command: &OperatorsCommand,
    setup: &OperatorSetup,
    spec: &DomainSpec,
    domain: &Domain<D>,
    n: usize,
    engine: &dyn SystemSolver,
) -> Result<Report>
where
    Builders: MeshBuilders<D>,
{
    let bar = Bar::new(command.cloud.quiet);
    let (cloud, placement) = command.cloud.interior(domain, n, command.placement_target, &bar)?;
    if command.cloud.cloud.is_some() {
        cloud.check_inside(domain)?;
    }
    let (cloud, _, operators) = build_operators_with(setup, cloud, domain, engine)?;
    let linear_compatibility = command
        .consistency
        .map(|c| linear_compatibility(command, c, spec, &cloud.points, operators.h))
        .transpose()?;
    Ok(Report {
        operators,
        placement,
        linear_compatibility,
    })
}

#[cfg(feature = "petsc")]
fn build_single<const D: usize>(
    command: &OperatorsCommand,
    spec: &DomainSpec,
    domain: &Domain<D>,
    cracks: &[Crack],
    engine: &dyn SystemSolver,
) -> Result<Report>
where
    Builders: MeshBuilders<D>,
{
    if !cracks.is_empty() {
        bail!("the domain has cracks, which only the trace formulation's operators see (--trace)");
    }
    let setup = command.setup(D)?;
    build_report(command, &setup, spec, domain, command.cloud.n, engine)
}

/// The order-1 compatibility of the `efg-vc` mesh sampling of `points` (`--consistency`):
/// the library's mesh, consistent sampling and corrected gradients.
fn linear_compatibility<const D: usize>(
    command: &OperatorsCommand,
    consistency: ConsistencyArg,
    spec: &DomainSpec,
    points: &[meshless::Point<D>],
    h: f64,
) -> Result<LinearCompatibility>
where
    Builders: MeshBuilders<D>,
{
    let domain = match spec {
        DomainSpec::UnitSquare => DomainSetup::new_box(vec![0.0, 0.0, 1.0, 1.0]),
        DomainSpec::UnitCube => DomainSetup::new_box(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
        DomainSpec::Box(corners) => DomainSetup::new_box(corners.clone()),
        DomainSpec::File(setup) if setup.is_box() => setup.clone(),
        _ => bail!(
            "--consistency samples the shape functions on a mesh of a box domain: use \
             --domain unit-square, unit-cube, box:… or a file with a box"
        ),
    };
    let section = MeshSetup {
        builder: if D == 2 {
            MeshBuilder::Structured
        } else {
            MeshBuilder::Tetrahedra
        },
        ..MeshSetup::cells_per_node(1.0)
    };
    let mesh = build_mesh::<D>(&section, &domain, points.len())?;
    let weight = match command.weight {
        WeightArg::Regular => Weight::Regular(command.kernel),
        WeightArg::Singular => Weight::Singular,
    };
    let sampling = ConsistentSampling::new(&mesh, points, h, command.order, weight)?;
    let consistency = Consistency::from(consistency);
    Ok(sampling
        .corrected(consistency)?
        .linear_compatibility(&sampling, consistency))
}

/// The JSON report of one build: the library's report and the blue-noise placement, if any.
#[derive(Serialize)]
pub struct Report {
    #[serde(flatten)]
    operators: OperatorsReport,
    placement: Option<PlacementInfo>,
    /// With `--consistency` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    linear_compatibility: Option<LinearCompatibility>,
}

/// The JSON report of a sweep: every build and the fitted growth rate of the Stokes error.
#[derive(Serialize)]
struct SweepReport {
    runs: Vec<Report>,
    stokes_slope: Option<f64>,
}

/// The report of `--trace`.
#[derive(Serialize)]
struct TraceReport {
    n_cover: usize,
    n_interior: usize,
    n_boundary_nodes: usize,
    /// The boundary nodes on crack faces (among `n_boundary_nodes`).
    n_crack_nodes: usize,
    h: f64,
    gradient: String,
    stokes_error: f64,
    correction: Option<meshless::ops::correction::CorrectionInfo>,
}

/// `--trace`: the library's trace cloud and operators on a cover of `domain`.
fn run_trace<const D: usize>(
    command: &OperatorsCommand,
    setup: &OperatorSetup,
    domain: &Domain<D>,
    cracks: &[Crack],
) -> Result<()> {
    use meshless::pde::trace::{dirichlet_stokes_error, TraceCloud, TraceOperators};
    let Construction::Gradient(kind) = setup.construction else {
        bail!("--trace builds a nodal gradient (sph, rsph0, rsph1, dmls, fmls), not a volume function");
    };
    let h = setup.smoothing.radius::<D>(domain.measure(), command.cloud.n);
    let (lower, upper) = domain.bounding_box();
    let margin = meshless::Point::<D>::repeat(h);
    let cover_box = Domain::new_box(lower - margin, upper + margin)?;
    let count = (command.cloud.n as f64 * cover_box.measure() / domain.measure()).ceil() as usize;
    let bar = Bar::new(command.cloud.quiet);
    let (cover, _) = command
        .cloud
        .interior(&cover_box, count, command.placement_target, &bar)?;
    let cloud = TraceCloud::with_cracks(&cover.points, domain, cracks, h, setup.search)?;
    let operators = TraceOperators::new(
        cloud,
        domain,
        h,
        kind,
        setup.kernel,
        setup.correction.as_ref(),
    )?;
    let report = TraceReport {
        n_cover: cover.points.len(),
        n_interior: operators.cloud.n_interior,
        n_boundary_nodes: operators.cloud.n_boundary(),
        n_crack_nodes: operators.cloud.on_crack.iter().filter(|&&c| c).count(),
        h,
        gradient: setup.construction.name(),
        stokes_error: dirichlet_stokes_error(&operators),
        correction: operators.correction,
    };
    if command.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("gradient          {}", report.gradient);
        println!("cover nodes       {}", report.n_cover);
        println!("interior nodes    {}", report.n_interior);
        println!("boundary nodes    {}", report.n_boundary_nodes);
        if !cracks.is_empty() {
            println!("on crack faces    {}", report.n_crack_nodes);
        }
        println!("h                 {:.4e}", report.h);
        println!(
            "stokes_error      {:.4e}  (4.50, Dirichlet on all of ∂Ω)",
            report.stokes_error
        );
    }
    Ok(())
}

fn run_in<const D: usize>(
    command: &OperatorsCommand,
    spec: &DomainSpec,
    domain: &Domain<D>,
    cracks: &[Crack],
) -> Result<()>
where
    Builders: MeshBuilders<D>,
{
    let setup = command.setup(D)?;
    if command.trace {
        return run_trace(command, &setup, domain, cracks);
    }
    if !cracks.is_empty() {
        bail!(
            "the domain has cracks, which only the trace formulation's operators see \
             (--trace); the nodal operators would couple the crack's two faces"
        );
    }
    let build = |n: usize| build_report(command, &setup, spec, domain, n, &OwnStack);
    let Some(sizes) = &command.sweep else {
        let report = build(command.cloud.n)?;
        if command.json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            print_report(&report);
        }
        return Ok(());
    };
    if sizes.len() < 2 {
        bail!("--sweep needs at least two node counts");
    }
    if let Some(n) = sizes.iter().find(|&&n| sizes.iter().filter(|&&m| m == n).count() > 1) {
        bail!("--sweep lists {n} twice: the growth rate is fitted over distinct clouds");
    }
    let runs: Vec<Report> = sizes.iter().map(|&n| build(n)).collect::<Result<_>>()?;
    let column =
        |f: fn(&OperatorsReport) -> f64| runs.iter().map(|r| f(&r.operators)).collect::<Vec<_>>();
    let stokes_slope = log_log_slope(&column(|r| r.h), &column(|r| r.stokes_error));
    if command.json {
        let report = SweepReport { runs, stokes_slope };
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{:>9} {:>11} {:>11} {:>11} {:>11} {:>9}",
        "nodes", "h", "stokes", "order0", "order1", "seconds"
    );
    for run in &runs {
        let r = &run.operators;
        println!(
            "{:>9} {:>11.4e} {:>11.4e} {:>11.3e} {:>11.3e} {:>9.3}{}",
            r.n_nodes,
            r.h,
            r.stokes_error,
            r.consistency.order0,
            r.consistency.order1,
            r.timings.total,
            run.linear_compatibility
                .map(|c| format!("   order-1 Stokes {:.4e}", c.stokes_error_linear))
                .unwrap_or_default(),
        );
    }
    match stokes_slope {
        Some(s) => println!("Stokes error ∝ h^{s:.3}"),
        None => println!("Stokes error slope undefined (a Stokes error is zero)"),
    }
    Ok(())
}

/// Prints one build as a table.
pub fn print_report(report: &Report) {
    print_single(&report.operators);
    if let Some(c) = &report.linear_compatibility {
        print_linear_compatibility(c);
    }
}

fn print_linear_compatibility(c: &LinearCompatibility) {
    println!(
        "order-1 Stokes      {:.4e}  ({:?} correction, {} cells; largest cell defect {:.3e} in cell {})",
        c.stokes_error_linear, c.consistency, c.n_cells, c.max_cell_defect, c.worst_cell
    );
}

fn print_single(r: &OperatorsReport) {
    println!("gradient            {}", r.gradient);
    println!(
        "nodes               {} ({} on the boundary row), {}-D",
        r.n_nodes, r.n_boundary, r.dim
    );
    println!("h                   {:.6e}", r.h);
    println!("nnz                 {}", r.nnz);
    let c = &r.consistency;
    let dual = &r.dual_consistency;
    println!(
        "consistency order0  {:.3e}   (dual {:.3e})",
        c.order0, dual.order0
    );
    println!(
        "consistency order1  {:.3e}   (dual {:.3e})",
        c.order1, dual.order1
    );
    if let Some(order2) = c.order2 {
        println!("consistency order2  {order2:.3e}");
    }
    println!("Stokes error        {:.6e}", r.stokes_error);
    println!("column-sum defect   {:.3e}", r.column_sum_defect);
    println!(
        "Prop. 2.3 residuals flux {:.3e}, moment {:.3e}",
        r.prop_2_3.flux, r.prop_2_3.moment
    );
    println!("symmetry defect     {:.3e}", r.symmetry_defect);
    if let (Some(k), Some(node)) = (r.max_local_condition, r.max_local_condition_node) {
        println!("max local condition {k:.3e} (node {node})");
    }
    let t = &r.timings;
    let optional =
        |name: &str, v: Option<f64>| v.map(|v| format!(", {name} {v:.3}s")).unwrap_or_default();
    println!(
        "timings             cloud {:.3}s, neighbours {:.3}s{}{}, gradient {:.3}s{}, diagnostics {:.3}s, total {:.3}s",
        t.cloud,
        t.neighbours,
        optional("volumes", t.volumes),
        optional("boundary", t.boundary),
        t.gradient,
        optional("correction", t.correction),
        t.diagnostics,
        t.total
    );
}
