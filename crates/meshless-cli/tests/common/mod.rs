//! Running the `meshless` binary from the integration tests.

use serde_json::Value;
use std::process::{Command, Output};

/// Runs the binary with `args`.
pub fn meshless(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_meshless"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Runs, expects success, and parses stdout as JSON.
pub fn json(args: &[&str]) -> Value {
    let out = meshless(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON on stdout")
}
