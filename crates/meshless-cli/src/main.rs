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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Cloud(command) => commands::cloud::run(command),
        Command::Operators(command) => commands::operators::run(command),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(2)
        }
    }
}
