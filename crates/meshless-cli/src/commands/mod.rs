//! One module per subcommand.

pub mod cloud;
pub mod common;
pub mod mesh;
pub mod operators;
