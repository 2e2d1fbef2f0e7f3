//! `meshless solve CASE.toml`: solve one Poisson or elasticity case, print the error table (or
//! JSON) and write `solution.vtu` (the nodes) and `reconstruction.vtu` (the integration mesh)
//! with the solution (or displacement and stress) fields, and the exact solution and the error
//! when the case has an exact solution.

use super::case;
use super::common::prepare_out_dir;
use super::progress::Bar;
use anyhow::Result;
use clap::Args;
use meshless::pde::run::{Builders, MeshBuilders};
use meshless::pde::{run, RunReport, Setup};
use std::path::PathBuf;

/// Arguments of `meshless solve`.
#[derive(Args, Debug)]
pub struct SolveArgs {
    /// The TOML case file.
    case: PathBuf,
    /// Print a JSON document instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Directory for solution.vtu and reconstruction.vtu (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the number of interior nodes of the case.
    #[arg(long)]
    n: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Solve with PETSc on the ranks of `mpirun -n N meshless solve CASE --petsc` (a build
    /// with the `petsc` feature); writes `solution.pvtu` and one `solution-<rank>.vtu` a rank.
    #[arg(long)]
    pub petsc: bool,
    /// PETSc options, after `--` (with `--petsc`): `-- -ksp_type gmres -pc_type hypre`.
    #[arg(last = true, allow_hyphen_values = true)]
    pub petsc_options: Vec<String>,
}

/// Prints one run as a table.
pub fn print_run(report: &RunReport) {
    println!(
        "{:?}, {:?} in {}-D (δ = {})",
        report.problem, report.formulation, report.dimension, report.stabilisation
    );
    let error = |e: Option<Option<f64>>| match e {
        None => "- (no exact)".to_string(),
        Some(None) => "- (exact ≈ 0)".to_string(),
        Some(Some(e)) => format!("{e:.4e}"),
    };
    let absolute = |e: Option<f64>| e.map_or("-".to_string(), |e| format!("{e:.4e}"));
    let mut rows: Vec<(&str, String)> = vec![
        ("n_nodes", report.n_nodes.to_string()),
        ("h", format!("{:.5}", report.h)),
        ("n_cells", report.n_cells.to_string()),
        ("nnz", report.nnz.to_string()),
        ("l2_cloud", error(report.errors.map(|e| e.l2_cloud))),
        (
            "l2_mesh",
            match report.errors {
                Some(e) if e.absolute.l2_mesh.is_none() => "- (no mesh)".into(),
                errors => error(errors.map(|e| e.l2_mesh)),
            },
        ),
        ("h1_cloud", error(report.errors.map(|e| e.h1_cloud))),
        (
            "l2_abs",
            absolute(report.errors.map(|e| e.absolute.l2_cloud)),
        ),
        ("solver", report.solver.kind.to_string()),
        ("iterations", report.solver.iterations.to_string()),
        ("residual", format!("{:.2e}", report.solver.residual)),
        ("total_s", format!("{:.3}", report.timings.total_s)),
    ];
    // Rows that only some runs have: the constant of a pure Neumann problem, the counts and
    // Stokes error of the trace formulation, and its mechanics for elasticity.
    let mechanics = report.mechanics.as_ref();
    let optional = [
        (
            "constant",
            report.mean_constraint.map(|c| c.constraint.to_string()),
        ),
        ("n_interior", report.n_interior.map(|n| n.to_string())),
        (
            "n_boundary_nodes",
            report.n_boundary_nodes.map(|n| n.to_string()),
        ),
        (
            "stokes_error",
            report.stokes_error.map(|e| format!("{e:.4e}")),
        ),
        (
            "σ_max/σ",
            mechanics
                .and_then(|m| m.stress_concentration)
                .map(|c| format!("{c:.4}")),
        ),
        (
            "max_principal",
            mechanics.map(|m| {
                let at: Vec<String> =
                    m.max_principal_at.iter().map(|c| format!("{c:.4}")).collect();
                format!("{:.4e} at ({})", m.max_principal_stress, at.join(", "))
            }),
        ),
    ];
    rows.extend(optional.into_iter().filter_map(|(name, value)| Some((name, value?))));
    // One row per part of `reaction_parts` (the whole Dirichlet part without it).
    if let Some(m) = mechanics {
        for (k, reaction) in m.reactions.iter().enumerate() {
            let r: Vec<String> = reaction.iter().map(|c| format!("{c:.4e}")).collect();
            let part = m.reaction_parts.as_ref().map(|p| format!("{}: ", p[k]));
            rows.push((
                "reaction",
                format!("{}({})", part.unwrap_or_default(), r.join(", ")),
            ));
        }
    }
    // K/(σ√(πa)) by each estimator: mean over its pairs ± relative standard deviation.
    if let Some(sif) = mechanics.and_then(|m| m.sif.as_ref()) {
        let estimators = [
            ("sif theta", &sif.theta),
            ("sif lls0", &sif.lls0),
            ("sif lls1", &sif.lls1),
            ("sif lls2", &sif.lls2),
        ];
        for (name, s) in estimators {
            rows.push((name, format!("{:.4} ± {:.2}%", s.mean, 100.0 * s.rel_std)));
        }
    }
    for (name, value) in rows {
        println!("  {name:<16}{value:>14}");
    }
}

/// Runs `meshless solve`.
pub fn run_solve(args: &SolveArgs) -> Result<()> {
    let mut setup = case::read(&args.case)?;
    if let Some(n) = args.n {
        setup.cloud.n = Some(n);
    }
    if args.petsc {
        return super::petsc::run_solve(&setup, args);
    }
    if !args.petsc_options.is_empty() {
        anyhow::bail!(
            "PETSc options ({}) are given but --petsc is not",
            args.petsc_options.join(" ")
        );
    }
    let report = match setup.dimension() {
        2 => solve_in::<2>(&setup, args)?,
        _ => solve_in::<3>(&setup, args)?,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_run(&report);
    }
    Ok(())
}

fn solve_in<const D: usize>(setup: &Setup, args: &SolveArgs) -> Result<RunReport>
where
    Builders: MeshBuilders<D>,
{
    let out = args.out.as_ref().filter(|_| setup.output.files);
    if let Some(dir) = out {
        prepare_out_dir(dir)?;
    }
    let solution = run::<D>(setup, &Bar::new(args.quiet))?;
    if let Some(dir) = out {
        solution.write_vtu(dir)?;
    }
    Ok(solution.report)
}
