//! The Poisson problem in 3-D with Nitsche boundary conditions, timed phase by phase.
//!
//! `u = sin(πx) sin(πy) sin(πz)` on the unit cube, Dirichlet on `z < 1/2`, Neumann on
//! `z ≥ 1/2`; `n` Halton nodes plus a boundary row of `6 n^{2/3}` nodes (one node spacing
//! apart, like the interior); support radius `h = 2.2 (|Ω|/N)^{1/3}` with `N` all nodes (about
//! `4π/3 · 2.2³ ≈ 45` neighbours in the interior, the 3-D analogue of the 2-D
//! `h = 4 (|Ω|/(π N))^{1/2}`, 16 neighbours; 2.0 already leaves some boundary-row node with a
//! negative SFEM volume, see `tests/poisson_3d.rs`); an `m³` hexahedral (or Kuhn tetrahedral) integration
//! mesh with about `cells` cells per node, `m` even so that `z = 1/2` lies on mesh faces.
//!
//! ```text
//! cargo run --release -p meshless --features hand-run --example poisson_3d -- [--n 10000] [--mesh hex|tet]
//!     [--cells CELLS_PER_NODE] [--factor H_FACTOR] [--formulation gauss|fmls|dmls|sfem]
//!     [--delta DELTA] [--solver direct|cg]
//! ```
//!
//! It runs the library pipeline ([`meshless::pde::run`]) and prints one line per phase (wall
//! seconds) and the relative errors.

use meshless::pde::setup::{DomainSetup, FormulationName, MeshBuilder, MeshSetup, PoissonSetup};
use meshless::pde::{run, Setup};
use meshless::progress::Silent;
use meshless::solve::SolverKind;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut n = 10_000usize;
    let mut tetrahedral = false;
    let mut cells_per_node = 1.0f64;
    let mut factor = 2.2f64;
    let mut formulation = FormulationName::EfgGauss;
    let mut delta = 10.0f64;
    let mut solver = SolverKind::Cg;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = || args.next().ok_or(format!("{arg} needs a value"));
        match arg.as_str() {
            "--n" => n = value()?.parse()?,
            "--mesh" => {
                tetrahedral = match value()?.as_str() {
                    "hex" => false,
                    "tet" => true,
                    other => return Err(format!("unknown mesh {other} (hex, tet)").into()),
                }
            }
            "--cells" => cells_per_node = value()?.parse()?,
            "--factor" => factor = value()?.parse()?,
            "--delta" => delta = value()?.parse()?,
            "--formulation" => {
                formulation = match value()?.as_str() {
                    "gauss" => FormulationName::EfgGauss,
                    "fmls" => FormulationName::EfgFmls,
                    "dmls" => FormulationName::EfgDmls,
                    "sfem" => FormulationName::NodalSfem,
                    other => return Err(format!("unknown formulation {other}").into()),
                }
            }
            "--solver" => {
                solver = match value()?.as_str() {
                    "direct" => SolverKind::Direct,
                    "cg" => SolverKind::Cg,
                    other => return Err(format!("unknown solver {other} (direct, cg)").into()),
                }
            }
            other => return Err(format!("unknown argument {other}").into()),
        }
    }

    // m³ boxes with about `cells_per_node` cells per node, m even.
    let n_boundary = (6.0 * (n as f64).powf(2.0 / 3.0)) as usize;
    let cells = cells_per_node * (n + n_boundary) as f64 / if tetrahedral { 6.0 } else { 1.0 };
    let m = (2.0 * (cells.cbrt() / 2.0).round()).max(2.0) as usize;
    let mut mesh = MeshSetup::grid(&[m, m, m]);
    if tetrahedral {
        mesh.builder = MeshBuilder::Tetrahedra;
    }
    let problem = PoissonSetup::exact("sin(PI*x) * sin(PI*y) * sin(PI*z)").with_neumann("z >= 0.5");
    let mut setup = Setup::new(mesh, problem);
    setup.domain = DomainSetup::new_box(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    setup.cloud.n = Some(n);
    setup.cloud.boundary_nodes = Some(n_boundary);
    setup.smoothing.spacing_factor = Some(factor);
    setup.discretisation.formulation = formulation;
    setup.discretisation.stabilisation = delta;
    setup.solver.kind = Some(solver);

    let solution = run::<3>(&setup, &Silent)?;
    let report = &solution.report;
    let t = &report.timings;
    let errors = report.errors.expect("the set-up has an exact solution");
    let per_row = report.nnz as f64 / report.n_nodes as f64;
    let solver = &report.solver;
    for (phase, seconds, detail) in [
        (
            "cloud",
            t.cloud_s,
            format!("{} nodes, h = {:.4}", report.n_nodes, report.h),
        ),
        (
            "mesh",
            t.mesh_s,
            format!("{m}³ boxes, {} cells", report.n_cells),
        ),
        ("sampling", t.shape_functions_s, String::new()),
        (
            "assembly",
            t.assembly_s,
            format!(
                "{formulation:?}, δ = {delta}: {} nonzeros ({per_row:.0} per row)",
                report.nnz
            ),
        ),
        (
            "solve",
            t.solve_s,
            format!(
                "{} ({} iterations, residual {:.1e})",
                solver.kind, solver.iterations, solver.residual
            ),
        ),
        (
            "errors",
            t.errors_s,
            format!(
                "relative L² cloud {:?}, L² mesh {:?}, H¹ cloud {:?}",
                errors.l2_cloud, errors.l2_mesh, errors.h1_cloud
            ),
        ),
        ("total", t.total_s, String::new()),
    ] {
        println!("{phase:<10} {seconds:>8.3} s   {detail}");
    }
    Ok(())
}
