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

/// The error and its causes joined by `: `, each cause left out when the message before it
/// already ends with it (the library's messages embed their sources, so `{:#}` would print
/// them twice).
fn chain_message(error: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if !message.ends_with(&text) {
            if !message.is_empty() {
                message.push_str(": ");
            }
            message.push_str(&text);
        }
    }
    message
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
            eprintln!("error: {}", chain_message(&error));
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::chain_message;

    #[test]
    fn a_cause_the_message_already_holds_is_printed_once() {
        /// An error whose message embeds its source, as the library's do.
        #[derive(Debug)]
        struct Outer(std::io::Error);
        impl std::fmt::Display for Outer {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "correction system: {}", self.0)
            }
        }
        impl std::error::Error for Outer {
            fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
                Some(&self.0)
            }
        }
        let inner = std::io::Error::other("singular");
        let error = anyhow::Error::new(Outer(inner)).context("in case.toml");
        assert_eq!(
            chain_message(&error),
            "in case.toml: correction system: singular"
        );
    }
}
