//! Clouds (thesis Def. 2.1): generated nodes in a domain and their quality metrics
//! (separation and fill distance, Def. 2.2).

use crate::arrays::{dimension, points_to_numpy};
use crate::errors::{argument, data, pde, SolverError};
use meshless::cloud::{Placement, PointCloud};
use meshless::geometry::Domain;
use meshless::pde::setup::DomainSetup;
use meshless::progress::Silent;
use meshless::volume::placement::{blue_noise, BlueNoiseParams};
use numpy::{PyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The domain of a case file's `[domain]` table, given as JSON (`None`: the unit box of
/// `dimension`, or the unit square).
///
/// # Errors
/// A `ValueError` naming the key of a bad value, or the dimension mismatch.
pub fn domain_setup(json: Option<&str>, dimension: Option<usize>) -> PyResult<DomainSetup> {
    let setup = match json {
        Some(text) => serde_json::from_str::<DomainSetup>(text)
            .map_err(|e| argument(format!("domain: {e}")))?,
        None => match dimension {
            Some(3) => DomainSetup::new_box(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
            _ => DomainSetup::default(),
        },
    };
    if let Some(d) = dimension {
        if setup.dimension() != d {
            return Err(argument(format!(
                "domain: the domain is {}-dimensional but the points have {d} coordinates",
                setup.dimension()
            )));
        }
    }
    if !(2..=3).contains(&setup.dimension()) {
        return Err(argument(format!(
            "domain: only 2-D and 3-D domains are supported, not {}-D",
            setup.dimension()
        )));
    }
    Ok(setup)
}

/// The domain in `D` dimensions.
pub fn domain_in<const D: usize>(setup: &DomainSetup) -> PyResult<Domain<D>> {
    setup.domain::<D>().map_err(|e| pde(e, None))
}

fn placement(kind: &str) -> PyResult<Placement> {
    use serde::de::value::{Error, StrDeserializer};
    use serde::Deserialize;
    Placement::deserialize(StrDeserializer::<Error>::new(kind))
        .map_err(|e| argument(format!("kind: {e}")))
}

/// `n` nodes of placement `kind` in the domain (Morton order), as an `(n, D)` array. Blue
/// noise (thesis §3.6, Fig. 3.4) starts from Halton nodes (skipping `seed`) inside `layers`
/// motionless confinement layers and maximises `V_tot` until the Stokes error is at most
/// `stokes_target` (or `max_iterations` steps, then a `SolverError`).
#[pyfunction]
#[pyo3(signature = (
    domain=None, kind="halton", n=2500, seed=0, jitter=0.5, layers=2, stokes_target=1.0,
    max_iterations=100_000
))]
#[allow(clippy::too_many_arguments)]
pub fn cloud<'py>(
    py: Python<'py>,
    domain: Option<&str>,
    kind: &str,
    n: usize,
    seed: u64,
    jitter: f64,
    layers: usize,
    stokes_target: f64,
    max_iterations: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let setup = domain_setup(domain, None)?;
    let placement = placement(kind)?;
    if !(stokes_target > 0.0 && stokes_target.is_finite()) {
        return Err(argument(format!(
            "stokes_target must be a positive number, got {stokes_target}"
        )));
    }
    let request = Request {
        placement,
        n,
        seed,
        jitter,
        layers,
        stokes_target,
        max_iterations,
    };
    match setup.dimension() {
        2 => generate::<2>(py, &setup, &request),
        _ => generate::<3>(py, &setup, &request),
    }
}

/// The arguments of [`cloud`] after parsing.
struct Request {
    placement: Placement,
    n: usize,
    seed: u64,
    jitter: f64,
    layers: usize,
    stokes_target: f64,
    max_iterations: usize,
}

fn generate<'py, const D: usize>(
    py: Python<'py>,
    setup: &DomainSetup,
    request: &Request,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let domain = domain_in::<D>(setup)?;
    let n = request.n;
    let cloud = if request.placement == Placement::BlueNoise {
        let mut params = BlueNoiseParams::default();
        params.halton_skip = request.seed;
        params.layers = request.layers;
        params.placement.stokes_target = request.stokes_target;
        params.placement.max_iterations = request.max_iterations;
        let placed = py
            .detach(|| blue_noise(&domain, n, &params, &Silent)?.converged(request.stokes_target));
        placed.map_err(placement_error)?.interior
    } else {
        let kind = request.placement.kind(request.seed, request.jitter);
        py.detach(|| PointCloud::generate(&domain, kind, n)).map_err(data)?
    };
    Ok(points_to_numpy(py, cloud.points))
}

/// A placement that stopped above its target is a `SolverError` (an iteration that did not
/// converge); its other errors are data errors.
fn placement_error(error: meshless::Error) -> PyErr {
    match error {
        meshless::Error::PlacementNotConverged { .. } => SolverError::new_err(error.to_string()),
        _ => data(error),
    }
}

/// Separation distance `d_s`, fill distance `d_f` and `d_f / d_s` of the nodes in the domain
/// (Def. 2.2), under the keys of `meshless cloud --json`.
#[pyfunction]
#[pyo3(signature = (points, domain=None))]
pub fn cloud_quality<'py>(
    py: Python<'py>,
    points: PyReadonlyArrayDyn<'py, f64>,
    domain: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = dimension(&points, "points")?;
    let setup = domain_setup(domain, Some(d))?;
    fn measure<const D: usize>(
        py: Python<'_>,
        nodes: &PyReadonlyArrayDyn<'_, f64>,
        setup: &DomainSetup,
    ) -> PyResult<(f64, f64)> {
        let domain = domain_in::<D>(setup)?;
        let cloud = PointCloud::new(crate::arrays::points::<D>(nodes, "points")?);
        py.detach(|| {
            Ok::<_, meshless::Error>((cloud.separation_distance()?, cloud.fill_distance(&domain)?))
        })
        .map_err(data)
    }
    let (separation, fill) = match d {
        2 => measure::<2>(py, &points, &setup)?,
        _ => measure::<3>(py, &points, &setup)?,
    };
    let report = PyDict::new(py);
    report.set_item("separation", separation)?;
    report.set_item("fill", fill)?;
    report.set_item("quasi_uniformity", fill / separation)?;
    Ok(report)
}
