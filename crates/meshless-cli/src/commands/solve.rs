//! `meshless solve CASE.toml`: solve one Poisson case, print the error table (or JSON) and
//! write `solution.vtu` with the solution, exact and error point fields.

use super::case::{run, Case, RunReport};
use anyhow::{Context, Result};
use clap::Args;
use meshless::io::vtk::{write_point_cloud, Field, FieldValues};
use std::path::PathBuf;

/// Arguments of `meshless solve`.
#[derive(Args, Debug)]
pub struct SolveArgs {
    /// The TOML case file.
    case: PathBuf,
    /// Print a JSON document instead of a table.
    #[arg(long)]
    json: bool,
    /// Directory for solution.vtu (created if missing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the number of interior nodes of the case.
    #[arg(long)]
    n: Option<usize>,
}

/// Prints one run as a table.
pub fn print_run(report: &RunReport) {
    println!("{:?} (δ = {})", report.formulation, report.stabilisation);
    let rows: [(&str, String); 11] = [
        ("n_nodes", report.n_nodes.to_string()),
        ("h", format!("{:.5}", report.h)),
        ("n_cells", report.n_cells.to_string()),
        ("nnz", report.nnz.to_string()),
        ("l2_cloud", format!("{:.4e}", report.errors.l2_cloud)),
        ("l2_mesh", format!("{:.4e}", report.errors.l2_mesh)),
        ("h1_cloud", format!("{:.4e}", report.errors.h1_cloud)),
        ("solver", report.solver.kind.clone()),
        ("iterations", report.solver.iterations.to_string()),
        ("residual", format!("{:.2e}", report.solver.residual)),
        ("total_s", format!("{:.3}", report.timings.total_s)),
    ];
    for (name, value) in rows {
        println!("  {name:<12}{value:>14}");
    }
}

/// Runs `meshless solve`.
pub fn run_solve(args: &SolveArgs) -> Result<()> {
    let case = Case::read(&args.case)?;
    let solution = run(&case, args.n.unwrap_or(case.cloud.n))?;
    if let (Some(dir), true) = (&args.out, case.output.files) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let error: Vec<f64> = solution
            .values
            .iter()
            .zip(&solution.exact)
            .map(|(u, e)| u - e)
            .collect();
        let path = dir.join("solution.vtu");
        write_point_cloud(
            &path,
            &solution.points,
            &[
                Field {
                    name: "solution",
                    values: FieldValues::Scalar(&solution.values),
                },
                Field {
                    name: "exact",
                    values: FieldValues::Scalar(&solution.exact),
                },
                Field {
                    name: "error",
                    values: FieldValues::Scalar(&error),
                },
            ],
        )
        .with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&solution.report)?);
    } else {
        print_run(&solution.report);
    }
    Ok(())
}
