//! `meshless operators`: build a triple (volumes, boundary, gradient) and report its consistency
//! and compatibility, for one cloud or a refinement sweep (thesis Fig. 2.4 / Fig. 4.12).

use super::common::{default_boundary_nodes, CloudArgs};
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use meshless::geometry::Domain;
use meshless::kernel::Kernel;
use meshless::kernel::Weight;
use meshless::neighbors::{neighbor_graph, NeighborSearch};
use meshless::ops::construction::{build_gradient, GradientKind};
use meshless::ops::correction::{correct, CorrectionParams, CorrectionSolver};
use meshless::ops::diagnostics::{diagnose, local_condition};
use meshless::ops::{boundary, volumes, Operators};
use meshless::sparse::VecCsr;
use meshless::study::log_log_slope;
use meshless::volume::construction::{build_volume_operators, VolumeKind};
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::Instant;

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
pub enum KernelArg {
    WendlandC2,
    WendlandC4,
    CubicSpline,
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
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BoundaryArg {
    /// A row of evenly spaced boundary nodes with Γ_i = (|∂Ω|/n_bou) n(x_i).
    Row,
    /// No boundary operator (Γ = 0).
    None,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SearchArg {
    CellList,
    KdTree,
}

/// What builds the gradient: a construction of Ch. 2 / App. D, or a volume function (Ch. 3).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Construction {
    Gradient(GradientKind),
    Volume(VolumeKind),
}

impl Construction {
    fn name(self) -> String {
        match self {
            Construction::Gradient(kind) => format!("{kind:?}"),
            Construction::Volume(kind) => format!("Volume {{ volumes: {} }}", kind.name()),
        }
    }

    /// The polynomial order whose consistency residual is worth reporting.
    fn order(self) -> usize {
        match self {
            Construction::Gradient(kind) => kind.order(),
            Construction::Volume(_) => 1,
        }
    }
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
    /// Kernel profile (SPH kernel and regular least-squares weight).
    #[arg(long, value_enum, default_value = "wendland-c2")]
    pub kernel: KernelArg,
    /// Smoothing length h = F (|Ω|/n)^{1/D} (default: 4/√π ≈ 2.26 in 2-D, about 16 neighbours;
    /// 2.0 in 3-D, about 33).
    #[arg(long, value_name = "F")]
    pub h_factor: Option<f64>,
    /// Nodal volumes.
    #[arg(long, value_enum, default_value = "uniform")]
    pub volumes: VolumesArg,
    /// Boundary operator.
    #[arg(long, value_enum, default_value = "row")]
    pub boundary: BoundaryArg,
    /// Size of the boundary row (default: |∂Ω| / s^{D−1} for the mean spacing s).
    #[arg(long, value_name = "N")]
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
    #[arg(long, value_name = "X")]
    pub stokes_target: Option<f64>,
    /// Solver of the correction system.
    #[arg(long, value_enum, default_value = "direct")]
    pub solver: SolverArg,
    /// Blue-noise clouds (--kind blue-noise): Stokes error at which the placement stops.
    #[arg(long, default_value_t = 1.0)]
    pub placement_target: f64,
    /// Comma-separated interior node counts of a refinement sweep.
    #[arg(long, value_delimiter = ',', value_name = "N,N,…")]
    pub sweep: Option<Vec<usize>>,
    /// Print a JSON report instead of a table.
    #[arg(long)]
    pub json: bool,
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
        if self.stokes_target.is_some() && !self.correct {
            bail!("--stokes-target applies to --correct");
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

    fn kernel(&self) -> Kernel {
        match self.kernel {
            KernelArg::WendlandC2 => Kernel::WendlandC2,
            KernelArg::WendlandC4 => Kernel::WendlandC4,
            KernelArg::CubicSpline => Kernel::CubicSpline,
        }
    }
}

pub fn run(command: &OperatorsCommand) -> Result<()> {
    let (spec, dimension) = command.cloud.resolve()?;
    if let Some(factor) = command.h_factor {
        if !(factor.is_finite() && factor > 0.0) {
            bail!("--h-factor must be a positive number, got {factor}");
        }
    }
    if command.sweep.is_some() && command.cloud.cloud.is_some() {
        bail!("--sweep generates its clouds; it cannot be combined with --cloud");
    }
    match dimension {
        2 => run_in(command, &spec.domain::<2>()?),
        _ => run_in(command, &spec.domain::<3>()?),
    }
}

fn run_in<const D: usize>(command: &OperatorsCommand, domain: &Domain<D>) -> Result<()> {
    let Some(sizes) = &command.sweep else {
        let report = build_and_diagnose(command, domain, command.cloud.n)?;
        if command.json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            print_single(&report);
        }
        return Ok(());
    };
    if sizes.len() < 2 {
        bail!("--sweep needs at least two node counts");
    }
    let runs: Vec<Value> = sizes
        .iter()
        .map(|&n| build_and_diagnose(command, domain, n))
        .collect::<Result<_>>()?;
    let column = |key: &str| {
        runs.iter()
            .map(|r| r[key].as_f64().unwrap_or(f64::NAN))
            .collect::<Vec<_>>()
    };
    let slope = log_log_slope(&column("h"), &column("stokes_error"));
    let report = json!({ "runs": runs, "stokes_slope": slope });
    if command.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{:>9} {:>11} {:>11} {:>11} {:>11} {:>9}",
            "nodes", "h", "stokes", "order0", "order1", "seconds"
        );
        for r in &runs {
            println!(
                "{:>9} {:>11.4e} {:>11.4e} {:>11.3e} {:>11.3e} {:>9.3}",
                r["n_nodes"].as_u64().unwrap_or(0),
                r["h"].as_f64().unwrap_or(f64::NAN),
                r["stokes_error"].as_f64().unwrap_or(f64::NAN),
                r["consistency"]["order0"].as_f64().unwrap_or(f64::NAN),
                r["consistency"]["order1"].as_f64().unwrap_or(f64::NAN),
                r["timings"]["total"].as_f64().unwrap_or(f64::NAN),
            );
        }
        match slope {
            Some(s) => println!("Stokes error ∝ h^{s:.3}"),
            None => println!("Stokes error slope undefined (a Stokes error is zero)"),
        }
    }
    Ok(())
}

/// Builds the triple on a cloud of `n` interior nodes and returns the JSON report.
fn build_and_diagnose<const D: usize>(
    command: &OperatorsCommand,
    domain: &Domain<D>,
    n: usize,
) -> Result<Value> {
    let construction = command.construction()?;
    let kernel = command.kernel();
    let start = Instant::now();
    let mut timings = serde_json::Map::new();
    let mut lap = {
        let mut last = Instant::now();
        move |name: &str, timings: &mut serde_json::Map<String, Value>| {
            timings.insert(name.into(), json!(last.elapsed().as_secs_f64()));
            last = Instant::now();
        }
    };

    let (mut cloud, placement) = command.cloud.interior(domain, n, command.placement_target)?;
    if command.cloud.cloud.is_some() {
        cloud.check_inside(domain)?;
    }
    let n_interior = cloud.n_nodes();
    if command.boundary == BoundaryArg::Row {
        let count = command
            .boundary_nodes
            .unwrap_or_else(|| default_boundary_nodes(domain, n_interior));
        cloud = cloud.with_boundary_row(domain, count)?;
    }
    lap("cloud", &mut timings);

    let n_nodes = cloud.n_nodes();
    let factor = command.h_factor.unwrap_or(if D == 2 {
        4.0 / std::f64::consts::PI.sqrt()
    } else {
        2.0
    });
    let h = factor * (domain.measure() / n_nodes as f64).powf(1.0 / D as f64);
    let search = match command.search {
        SearchArg::CellList => NeighborSearch::CellList,
        SearchArg::KdTree => NeighborSearch::KdTree,
    };
    let graph = Arc::new(neighbor_graph(&cloud.points, h, search)?);
    lap("neighbours", &mut timings);

    let mut condition = None;
    let mut operators = match construction {
        Construction::Volume(kind) => {
            // Volumes, gradient and boundary all follow from the volume function (Ch. 3).
            let operators = build_volume_operators(kind, &cloud.points, domain, h, kernel)?;
            lap("gradient", &mut timings);
            operators
        }
        Construction::Gradient(kind) => {
            let v = match command.volumes {
                VolumesArg::Sph => volumes::sph(&cloud.points, &graph, h, kernel, None),
                _ => volumes::uniform(n_nodes, domain.measure()),
            };
            lap("volumes", &mut timings);
            let mut gamma = match command.boundary {
                BoundaryArg::Row => boundary::boundary_row(&cloud),
                BoundaryArg::None => VecCsr::zeros(n_nodes),
            };
            if command.project_boundary {
                boundary::project_onto_prop_2_3(&mut gamma, &cloud.points, v.iter().sum())?;
            }
            lap("boundary", &mut timings);
            let gradient = build_gradient(kind, kernel, &cloud.points, &graph, &v, h)?;
            lap("gradient", &mut timings);
            condition = local_condition(kind, kernel, &cloud.points, &graph, h)?;
            Operators::new(v, gradient, gamma)
        }
    };

    let correction = if command.correct {
        let weight = match construction {
            Construction::Gradient(GradientKind::Dmls { singular: true, .. }) => Weight::Singular,
            _ => Weight::Regular(kernel),
        };
        let solver = match command.solver {
            SolverArg::Direct => CorrectionSolver::Direct,
            SolverArg::Cg => CorrectionSolver::ConjugateGradient,
        };
        let params = CorrectionParams::default()
            .with_solver(solver)
            .with_stokes_target(command.stokes_target);
        let info = correct(&mut operators, &cloud.points, h, weight, &params)?;
        lap("correction", &mut timings);
        Some(info)
    } else {
        None
    };

    let nnz = operators.gradient.nnz();
    let diagnostics = diagnose(&operators, &cloud.points, h);
    lap("diagnostics", &mut timings);
    timings.insert("total".into(), json!(start.elapsed().as_secs_f64()));

    let consistency = |c: meshless::ops::diagnostics::Consistency| {
        let mut object = json!({ "order0": c.order0, "order1": c.order1 });
        if construction.order() >= 2 {
            object["order2"] = json!(c.order2);
        }
        object
    };
    Ok(json!({
        "n_nodes": n_nodes,
        "n_boundary": cloud.boundary.indices.len(),
        "dim": D,
        "h": h,
        "nnz": nnz,
        "gradient": construction.name(),
        "correction": correction,
        "placement": placement,
        "consistency": consistency(diagnostics.consistency),
        "dual_consistency": diagnostics.dual_consistency,
        "stokes_error": diagnostics.stokes_error,
        "column_sum_defect": diagnostics.column_sum_defect,
        "prop_2_3": diagnostics.prop_2_3,
        "symmetry_defect": diagnostics.symmetry_defect,
        "max_local_condition": condition.map(|c| c.condition),
        "max_local_condition_node": condition.map(|c| c.node),
        "timings": timings,
    }))
}

fn print_single(r: &Value) {
    let number = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    println!(
        "gradient            {}",
        r["gradient"].as_str().unwrap_or("")
    );
    println!(
        "nodes               {} ({} on the boundary row), {}-D",
        r["n_nodes"], r["n_boundary"], r["dim"]
    );
    println!("h                   {:.6e}", number(&r["h"]));
    println!("nnz                 {}", r["nnz"]);
    for key in ["order0", "order1", "order2"] {
        if let Some(v) = r["consistency"].get(key) {
            println!(
                "consistency {key}  {:.3e}   (dual {:.3e})",
                number(v),
                number(&r["dual_consistency"][key])
            );
        }
    }
    println!("Stokes error        {:.6e}", number(&r["stokes_error"]));
    println!(
        "column-sum defect   {:.3e}",
        number(&r["column_sum_defect"])
    );
    println!(
        "Prop. 2.3 residuals flux {:.3e}, moment {:.3e}",
        number(&r["prop_2_3"]["flux"]),
        number(&r["prop_2_3"]["moment"])
    );
    println!("symmetry defect     {:.3e}", number(&r["symmetry_defect"]));
    if let Some(k) = r["max_local_condition"].as_f64() {
        println!(
            "max local condition {k:.3e} (node {})",
            r["max_local_condition_node"]
        );
    }
    if let Some(timings) = r["timings"].as_object() {
        let parts: Vec<String> = timings
            .iter()
            .map(|(k, v)| format!("{k} {:.3}s", number(v)))
            .collect();
        println!("timings             {}", parts.join(", "));
    }
}
