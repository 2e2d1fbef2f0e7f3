//! Problems from case files: one run ([`meshless::pde::run`]) or a refinement study
//! ([`meshless::study::convergence`]) of a [`Setup`] read from a TOML file or from a Python
//! dict with the same schema (as JSON), returning the CLI's JSON report and the fields.

use crate::arrays::{field_to_numpy, points_to_numpy};
use crate::errors::{argument, pde};
use meshless::pde::run::{Builders, MeshBuilders};
use meshless::pde::{run, Setup};
use meshless::progress::Silent;
use meshless::study::convergence;
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

/// A validated set-up from a TOML file `path` or a JSON document `json` (paths in it taken
/// from `base`), with the CLI's messages (`case.toml: …`, `in case.toml: mesh.size: …`).
fn setup(path: Option<&str>, json: Option<&str>, base: Option<&str>) -> PyResult<Setup> {
    match (path, json) {
        (Some(path), None) => {
            let path = Path::new(path);
            let text = std::fs::read_to_string(path)
                .map_err(|e| PyOSError::new_err(format!("reading {}: {e}", path.display())))?;
            let mut setup: Setup =
                toml::from_str(&text).map_err(|e| argument(format!("{}: {e}", path.display())))?;
            setup.resolve_paths(path.parent().unwrap_or(Path::new(".")));
            setup
                .validate()
                .map_err(|e| pde(e, Some(&format!("in {}", path.display()))))?;
            Ok(setup)
        }
        (None, Some(json)) => {
            let mut setup: Setup =
                serde_json::from_str(json).map_err(|e| argument(format!("case: {e}")))?;
            setup.resolve_paths(&base.map_or_else(|| PathBuf::from("."), PathBuf::from));
            setup.validate().map_err(|e| pde(e, None))?;
            Ok(setup)
        }
        _ => Err(argument(
            "give exactly one of a case file path and a case dict",
        )),
    }
}

/// One run in `D` dimensions: the report as JSON and the fields (moved into numpy).
fn solve_in<'py, const D: usize>(
    py: Python<'py>,
    setup: &Setup,
    out: Option<&str>,
) -> PyResult<(String, Bound<'py, PyDict>)>
where
    Builders: MeshBuilders<D>,
{
    let out = out.filter(|_| setup.output.files).map(PathBuf::from);
    if let Some(dir) = &out {
        std::fs::create_dir_all(dir)
            .map_err(|e| PyOSError::new_err(format!("creating {}: {e}", dir.display())))?;
        meshless::io::atomic::check_writable_dir(dir).map_err(crate::errors::data)?;
    }
    let solution = py
        .detach(|| {
            let solution = run::<D>(setup, &Silent)?;
            if let Some(dir) = &out {
                solution.write_vtu(dir)?;
            }
            Ok::<_, meshless::pde::PdeError>(solution)
        })
        .map_err(|e| pde(e, None))?;
    let report = serde_json::to_string(&solution.report).map_err(|e| argument(e.to_string()))?;
    let fields = PyDict::new(py);
    let components = solution.components;
    fields.set_item("points", points_to_numpy(py, solution.points))?;
    fields.set_item("solution", field_to_numpy(py, solution.values, components))?;
    if let Some(exact) = solution.exact {
        fields.set_item("exact", field_to_numpy(py, exact, components))?;
    }
    if solution.mesh.is_some() {
        fields.set_item(
            "reconstruction",
            field_to_numpy(py, solution.reconstruction, components),
        )?;
        if let Some(exact) = solution.exact_cells {
            fields.set_item("exact_cells", field_to_numpy(py, exact, components))?;
        }
    }
    if let Some(stress) = solution.stress {
        fields.set_item("von_mises", field_to_numpy(py, stress.von_mises, 1))?;
    }
    Ok((report, fields))
}

/// Solves the case of the TOML file `path` or the JSON document `json` (with `n` interior
/// nodes if given; writing `solution.vtu` and `reconstruction.vtu` into `out` if given), as
/// `meshless solve --json`: returns the report as JSON and the fields as arrays.
#[pyfunction]
#[pyo3(signature = (path=None, json=None, base=None, n=None, out=None))]
pub fn solve_case<'py>(
    py: Python<'py>,
    path: Option<&str>,
    json: Option<&str>,
    base: Option<&str>,
    n: Option<usize>,
    out: Option<&str>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let mut setup = setup(path, json, base)?;
    if let Some(n) = n {
        setup.cloud.n = Some(n);
    }
    match setup.dimension() {
        2 => solve_in::<2>(py, &setup, out),
        _ => solve_in::<3>(py, &setup, out),
    }
}

/// The refinement study of a case (its `[study]` sizes and stabilisations unless `sizes` or
/// `stabilisations` are given), as `meshless study --json`: the report as JSON.
#[pyfunction]
#[pyo3(signature = (path=None, json=None, base=None, sizes=None, stabilisations=None))]
pub fn study(
    py: Python<'_>,
    path: Option<&str>,
    json: Option<&str>,
    base: Option<&str>,
    sizes: Option<Vec<usize>>,
    stabilisations: Option<Vec<f64>>,
) -> PyResult<String> {
    let setup = setup(path, json, base)?;
    let (sizes, deltas) = (sizes.as_deref(), stabilisations.as_deref());
    let report = py
        .detach(|| match setup.dimension() {
            2 => convergence::<2>(&setup, sizes, deltas, &Silent),
            _ => convergence::<3>(&setup, sizes, deltas, &Silent),
        })
        .map_err(|e| pde(e, path.map(|p| p.to_string()).as_deref()))?;
    serde_json::to_string(&report).map_err(|e| argument(e.to_string()))
}
