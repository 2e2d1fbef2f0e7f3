//! The Rust side of the Python binding's overhead benchmark (`bench/python/operators_overhead.py`):
//! the same call a Rust user makes for `meshless.operators(points, gradient="dmls",
//! spacing_factor=F)` — the points checked (`PointCloud::validate`, `check_inside` the unit
//! box) and the pipeline `ops::pipeline::build_operators` (DMLS order 1, regular Wendland C²
//! weight, uniform volumes, no boundary, `h` by the spacing rule), timed as one wall-clock span.
//!
//! `cargo run --release -p meshless-bench --features hand-run --example operators_call -- POINTS F REPETITIONS`
//! with `POINTS` a raw little-endian `f64` file of `(n, 2)` coordinates (numpy's
//! `points.tofile(POINTS)`); prints one line of JSON per repetition: the whole call and the
//! pipeline's own `timings.total`, in seconds, and `nnz`.

use anyhow::{Context, Result};
use meshless::cloud::PointCloud;
use meshless::geometry::Domain;
use meshless::kernel::Kernel;
use meshless::neighbors::NeighborSearch;
use meshless::ops::construction::GradientKind;
use meshless::ops::pipeline::{
    build_operators, BoundaryRule, Construction, NodalVolumes, OperatorSetup,
};
use meshless::smoothing::SmoothingRule;
use meshless::Point;
use std::time::Instant;

fn main() -> Result<()> {
    let arguments: Vec<String> = std::env::args().skip(1).collect();
    let path = arguments.first().context("first argument: the points file")?;
    let factor: f64 = arguments
        .get(1)
        .context("second argument: the spacing factor")?
        .parse()?;
    let repetitions: usize = arguments.get(2).map_or(Ok(1), |r| r.parse())?;
    let bytes = std::fs::read(path).with_context(|| format!("reading {path}"))?;
    let coordinates: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
        .collect();
    let points: Vec<Point<2>> = coordinates
        .chunks_exact(2)
        .map(|x| Point::<2>::new(x[0], x[1]))
        .collect();
    let setup = OperatorSetup {
        construction: Construction::Gradient(GradientKind::Dmls {
            order: 1,
            singular: false,
        }),
        kernel: Kernel::WendlandC2,
        volumes: NodalVolumes::Uniform,
        boundary: BoundaryRule::None,
        smoothing: SmoothingRule::Spacing(factor),
        search: NeighborSearch::CellList,
        correction: None,
    };
    let domain = Domain::<2>::unit_box();
    for _ in 0..repetitions {
        let input = points.clone();
        let clock = Instant::now();
        let cloud = PointCloud::new(input);
        cloud.validate()?;
        cloud.check_inside(&domain)?;
        let (_, operators, report) = build_operators(&setup, cloud, &domain)?;
        let call = clock.elapsed().as_secs_f64();
        println!(
            "{{\"call\": {call}, \"pipeline\": {}, \"nnz\": {}}}",
            report.timings.total,
            operators.gradient.nnz()
        );
        drop(operators);
    }
    Ok(())
}
