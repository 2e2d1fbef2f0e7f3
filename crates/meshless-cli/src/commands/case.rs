//! TOML case files of `meshless solve` and `meshless study`: read one into the library's typed
//! [`Setup`] and check it. The schema, its defaults and its checks live in
//! [`meshless::pde::setup`]; every table refuses unknown keys, TOML errors name the line and
//! key, and set-up errors name the key.

use anyhow::{Context, Result};
use meshless::pde::Setup;
use std::path::Path;

/// Reads and validates a case file; relative `file` paths are taken from its directory.
///
/// # Errors
/// TOML syntax, unknown keys, wrong types (with line and key), bad values and expressions
/// (with the key).
pub fn read(path: &Path) -> Result<Setup> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut setup: Setup =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    setup.resolve_paths(path.parent().unwrap_or(Path::new(".")));
    setup.validate().with_context(|| format!("in {}", path.display()))?;
    Ok(setup)
}
