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
//! cargo run --release -p meshless --example poisson_3d -- [--n 10000] [--mesh hex|tet]
//!     [--cells CELLS_PER_NODE] [--factor H_FACTOR] [--formulation gauss|fmls|dmls|sfem]
//!     [--delta DELTA] [--solver direct|cg]
//! ```
//!
//! It prints one line per phase (wall seconds) and the relative errors.

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::mesh::structured;
use meshless::ops::sfem::{CellGradientKind, MeshSampling};
use meshless::pde::{
    assemble, error_norms, Formulation, NitscheParams, PoissonProblem, SineProduct,
};
use meshless::solve::{solve, SolverKind, SolverParams};
use meshless::Point;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut n = 10_000usize;
    let mut tetrahedral = false;
    let mut cells_per_node = 1.0f64;
    let mut factor = 2.2f64;
    let mut formulation = Formulation::Galerkin(CellGradientKind::GaussMls);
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
                    "gauss" => Formulation::Galerkin(CellGradientKind::GaussMls),
                    "fmls" => Formulation::Galerkin(CellGradientKind::OnePointFmls),
                    "dmls" => Formulation::Galerkin(CellGradientKind::OnePointDmls),
                    "sfem" => Formulation::NodalSfem,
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
    let total = Instant::now();
    let mut clock = Instant::now();
    let mut phase = |name: &str, detail: String| {
        println!(
            "{name:<10} {:>8.3} s   {detail}",
            clock.elapsed().as_secs_f64()
        );
        clock = Instant::now();
    };

    let domain = Domain::<3>::unit_box();
    let n_boundary = (6.0 * (n as f64).powf(2.0 / 3.0)) as usize;
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)?
        .with_boundary_row(&domain, n_boundary)?;
    let h = factor * (1.0 / cloud.n_nodes() as f64).cbrt();
    let points = cloud.points;
    phase("cloud", format!("{} nodes, h = {h:.4}", points.len()));

    let cells = cells_per_node * points.len() as f64 / if tetrahedral { 6.0 } else { 1.0 };
    let m = (2.0 * (cells.cbrt() / 2.0).round()).max(2.0) as usize;
    let (lower, upper) = (Point::<3>::zeros(), Point::<3>::repeat(1.0));
    let mesh = if tetrahedral {
        structured::tetrahedra(lower, upper, [m, m, m], None)?
    } else {
        structured::hexahedra(lower, upper, [m, m, m], None)?
    };
    phase("mesh", format!("{m}³ boxes, {} cells", mesh.n_cells()));

    let sampling = MeshSampling::new(&mesh, &points, h, 1, Weight::default())?;
    phase(
        "sampling",
        format!(
            "{:.1} nodes per cell centroid",
            sampling.cell_values.nnz() as f64 / sampling.n_cells() as f64
        ),
    );

    let pi = std::f64::consts::PI;
    let exact = SineProduct {
        wave_numbers: Point::<3>::repeat(pi),
    };
    let problem = PoissonProblem::manufactured(&exact, 1.0, |x: &Point<3>| x.z >= 0.5);
    let params = NitscheParams::new(formulation).with_stabilisation(delta);
    let system = assemble(&sampling, &points, h, &problem, &params)?;
    phase(
        "assembly",
        format!(
            "{:?}, δ = {delta}: {} nonzeros ({:.0} per row)",
            formulation,
            system.matrix.nnz(),
            system.matrix.nnz() as f64 / points.len() as f64
        ),
    );

    let (u, info) = solve(
        &system.matrix,
        &system.rhs,
        &SolverParams::with_kind(solver),
    )?;
    phase(
        "solve",
        format!(
            "{} ({} iterations, residual {:.1e})",
            info.kind, info.iterations, info.residual
        ),
    );

    let errors = error_norms(
        &sampling,
        &system.volumes,
        &system.nodal_gradient,
        &points,
        &u,
        &exact,
    );
    phase(
        "errors",
        format!(
            "L² cloud {:.3e}, L² mesh {:.3e}, H¹ cloud {:.3e}",
            errors.l2_cloud, errors.l2_mesh, errors.h1_cloud
        ),
    );
    println!("total      {:>8.3} s", total.elapsed().as_secs_f64());
    Ok(())
}
