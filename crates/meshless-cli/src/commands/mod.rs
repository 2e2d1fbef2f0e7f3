//! One module per subcommand.

pub mod ale;
pub mod case;
pub mod cloud;
pub mod common;
pub mod hydro;
pub mod mesh;
pub mod operators;
pub mod petsc;
pub mod plot;
pub mod progress;
pub mod solve;
pub mod study;
