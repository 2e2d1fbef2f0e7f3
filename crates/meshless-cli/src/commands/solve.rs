//! `meshless solve CASE.toml`: solve one Poisson case, print the error table (or JSON) and
//! write `solution.vtu` with the solution point field (and the exact solution and the error when
//! the case has an exact solution).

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
    println!(
        "{:?} in {}-D (δ = {})",
        report.formulation, report.dimension, report.stabilisation
    );
    let error = |e: Option<f64>| e.map_or("- (no exact)".to_string(), |e| format!("{e:.4e}"));
    let rows: [(&str, String); 11] = [
        ("n_nodes", report.n_nodes.to_string()),
        ("h", format!("{:.5}", report.h)),
        ("n_cells", report.n_cells.to_string()),
        ("nnz", report.nnz.to_string()),
        ("l2_cloud", error(report.errors.map(|e| e.l2_cloud))),
        ("l2_mesh", error(report.errors.map(|e| e.l2_mesh))),
        ("h1_cloud", error(report.errors.map(|e| e.h1_cloud))),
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
    let solution = run(
        &case,
        args.n.unwrap_or(case.cloud.n),
        case.discretisation.stabilisation,
    )?;
    if let (Some(dir), true) = (&args.out, case.output.files) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let error: Option<Vec<f64>> = solution
            .exact
            .as_ref()
            .map(|exact| solution.values.iter().zip(exact).map(|(u, e)| u - e).collect());
        let mut fields = vec![Field {
            name: "solution",
            values: FieldValues::Scalar(&solution.values),
        }];
        if let (Some(exact), Some(error)) = (&solution.exact, &error) {
            fields.push(Field {
                name: "exact",
                values: FieldValues::Scalar(exact),
            });
            fields.push(Field {
                name: "error",
                values: FieldValues::Scalar(error),
            });
        }
        let path = dir.join("solution.vtu");
        write_point_cloud(&path, &solution.points, &fields)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&solution.report)?);
    } else {
        print_run(&solution.report);
    }
    Ok(())
}
