//! `meshless solve CASE.toml --petsc [-- PETSc options]` and
//! `meshless operators … --correct --petsc [-- PETSc options]`: the case, or the correction
//! system, on PETSc across the ranks of `mpirun` (the `meshless-petsc` crate, the CLI's `petsc`
//! feature). Rank 0 prints the report and any error; the other ranks print nothing and exit
//! with the same status.

use super::operators::OperatorsCommand;
use super::solve::SolveArgs;
use anyhow::Result;
use meshless::pde::Setup;

/// Runs the distributed solve.
#[cfg(feature = "petsc")]
pub fn run_solve(setup: &Setup, args: &SolveArgs) -> Result<()> {
    use super::common::prepare_out_dir;
    use super::progress::Bar;
    use meshless_petsc::{solve_case, Error, Session};

    let out = args.out.as_deref().filter(|_| setup.output.files);
    if let Some(dir) = out {
        prepare_out_dir(dir)?;
    }
    let session = Session::initialize(&args.petsc_options)?;
    let rank = session.rank();
    let result =
        solve_case(&session, setup, &Bar::new(args.quiet || rank != 0), out).and_then(|run| {
            match session.unused_options()? {
                unused if unused.is_empty() => Ok(run),
                unused => Err(Error::UnusedOptions(unused.join(", "))),
            }
        });
    drop(session);
    match result {
        Ok(run) if rank == 0 => {
            if args.json {
                println!("{}", serde_json::to_string_pretty(&run)?);
            } else {
                super::solve::print_run(&run.report);
                let p = &run.petsc;
                println!("  {:<16}{:>14}", "ranks", p.ranks);
                for solve in &p.solves {
                    println!(
                        "  {:<16}{:>14}",
                        "petsc",
                        format!(
                            "{}+{} ({})",
                            solve.ksp_type, solve.pc_type, solve.converged_reason
                        )
                    );
                    println!(
                        "  {:<16}{:>14}",
                        "rows per rank",
                        format!("{:?}", solve.rows_per_rank)
                    );
                }
            }
            Ok(())
        }
        Ok(_) => Ok(()),
        Err(e) if rank == 0 => Err(e.into()),
        // Every rank fails alike (the pipeline is replicated); rank 0 says why.
        Err(_) => std::process::exit(2),
    }
}

/// Builds the operators with the correction system on PETSc; rank 0 prints the report with a
/// `petsc` section.
#[cfg(feature = "petsc")]
pub fn run_operators(command: &OperatorsCommand) -> Result<()> {
    use meshless_petsc::{Error, PetscReport, PetscSolver, Session};
    use serde::Serialize;

    #[derive(Serialize)]
    struct DistributedOperators {
        #[serde(flatten)]
        report: super::operators::Report,
        petsc: PetscReport,
    }

    let start = std::time::Instant::now();
    let session = Session::initialize(&command.petsc_options)?;
    let rank = session.rank();
    let solver = PetscSolver::new(&session);
    let result = super::operators::single_report(command, &solver).and_then(|report| {
        let petsc = PetscReport::gather(&session, &solver, start, Vec::new())?;
        match session.unused_options()? {
            unused if unused.is_empty() => Ok(DistributedOperators { report, petsc }),
            unused => Err(Error::UnusedOptions(unused.join(", ")).into()),
        }
    });
    drop(solver);
    drop(session);
    match result {
        Ok(run) if rank == 0 => {
            if command.json {
                println!("{}", serde_json::to_string_pretty(&run)?);
            } else {
                super::operators::print_report(&run.report);
                println!("ranks               {}", run.petsc.ranks);
                if let Some(solve) = run.petsc.solves.first() {
                    println!(
                        "petsc               {}+{} ({}), {} solves, rows per rank {:?}",
                        solve.ksp_type,
                        solve.pc_type,
                        solve.converged_reason,
                        run.petsc.solves.len(),
                        solve.rows_per_rank
                    );
                }
            }
            Ok(())
        }
        Ok(_) => Ok(()),
        Err(e) if rank == 0 => Err(e),
        // Every rank fails alike (the build is replicated); rank 0 says why.
        Err(_) => std::process::exit(2),
    }
}

/// Without the `petsc` feature: the error that says how to get it.
#[cfg(not(feature = "petsc"))]
pub fn run_solve(_setup: &Setup, _args: &SolveArgs) -> Result<()> {
    not_built("solve CASE --petsc")
}

/// Without the `petsc` feature: the error that says how to get it.
#[cfg(not(feature = "petsc"))]
pub fn run_operators(_command: &OperatorsCommand) -> Result<()> {
    not_built("operators … --correct --petsc")
}

#[cfg(not(feature = "petsc"))]
fn not_built(command: &str) -> Result<()> {
    anyhow::bail!(
        "this meshless was built without the `petsc` feature: install PETSc and MPI \
         (`bash .ci/install-petsc`) and build with `cargo build --release -p meshless-cli \
         --features petsc`, then run `mpirun -n N meshless {command}`"
    )
}
