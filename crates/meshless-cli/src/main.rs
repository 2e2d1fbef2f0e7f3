//! `meshless`: command-line front end. Bad input exits with code 2 and a message saying what
//! was wrong and where.

mod commands;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "meshless",
    version,
    about = "Compatible meshless discretisation on point clouds"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate a point cloud and report its separation and fill distance.
    Cloud(commands::cloud::CloudCommand),
    /// Build volumes, boundary and gradient operators and report consistency and compatibility.
    Operators(commands::operators::OperatorsCommand),
    /// Build a mesh of a named domain or import a gmsh file; report its size and quality.
    Mesh(commands::mesh::MeshArgs),
    /// Solve the Poisson case of a TOML file; report errors, solver and timings; write solution.vtu.
    Solve(commands::solve::SolveArgs),
    /// Run a case over a list of cloud sizes; report the table and rates; write convergence.png.
    Study(commands::study::StudyArgs),
    /// Advect a cloud by a flow with ALE shifting; report the Stokes error against α and h.
    Ale(commands::ale::AleArgs),
    /// Run Lagrangian hydrodynamics with volume operators; report conservation and errors.
    Hydro(commands::hydro::HydroArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Cloud(command) => commands::cloud::run(&command),
        Command::Operators(command) => commands::operators::run(&command),
        Command::Mesh(args) => commands::mesh::run(args),
        Command::Solve(args) => commands::solve::run_solve(&args),
        Command::Study(args) => commands::study::run_study(&args),
        Command::Ale(args) => commands::ale::run_ale(&args),
        Command::Hydro(args) => commands::hydro::run_hydro_command(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(2)
        }
    }
}
