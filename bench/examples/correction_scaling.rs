//! One-shot scaling run of the least-norm correction (thesis Defs. 2.21–2.22) of an order-1
//! singular-weight DMLS gradient on Halton clouds in the unit square, the Ch. 4 set-up.
//!
//! `cargo run --release -p meshless-bench --features hand-run --example correction_scaling -- SOLVER N [TARGET]`
//! with `SOLVER` = `direct`, `cg` or `amg`, `N` interior nodes and an optional partial-correction
//! Stokes target; prints one line of JSON. For `amg`, the environment variables `AMG_STRENGTH`
//! and `AMG_SWEEPS` override the hierarchy's strength threshold and smoothing sweeps; for
//! `direct`, `ORDERING` = `amd` (default) or `metis` picks the fill-reducing ordering (the JSON's
//! `correction.factor` reports it with the factor size and phase times). Run it under
//! `/usr/bin/time -v` for peak memory. `DIM=3` runs the same set-up in the unit cube
//! ([`meshless_bench::HaltonBox`], about 33 neighbours). For `amg` the hierarchy defaults to
//! `AmgParams::fourth_order()`; `AMG_DEGREE` (prolongator smoothing steps), `AMG_CHEBYSHEV`
//! (Chebyshev degree, 0 = Gauss–Seidel), `AMG_CYCLE` (1 = V, 2 = W), `AMG_MAX_COARSE` and
//! `AMG_MAX_LEVELS` override it (`AMG_DEGREE=1 AMG_CHEBYSHEV=0 AMG_CYCLE=1` is the
//! second-order `AmgParams::default()`).
//! Expected runtime: 1 s at N = 10⁴, 5 s at 10⁵, 3 min at 10⁶ (direct, 2 cores).

use anyhow::{bail, Context, Result};
use meshless::kernel::Weight;
use meshless::ops::correction::{correct, CorrectionParams, CorrectionSolver};
use meshless::ops::diagnostics::consistency;
use meshless::ops::Operators;
use meshless::solve::FillOrdering;
use meshless::Point;
use meshless_bench::{HaltonBox, HaltonSquare};
use std::time::Instant;

fn main() -> Result<()> {
    let arguments: Vec<String> = std::env::args().skip(1).collect();
    let solver = match arguments.first().map(String::as_str) {
        Some("direct") => CorrectionSolver::Direct,
        Some("cg") => CorrectionSolver::ConjugateGradient,
        Some("amg") => CorrectionSolver::Multigrid,
        other => bail!("first argument must be `direct`, `cg` or `amg`, got {other:?}"),
    };
    let n: usize = arguments.get(1).context("second argument: N")?.parse()?;
    let target: Option<f64> = arguments.get(2).map(|t| t.parse()).transpose()?;
    let mut params = CorrectionParams::default()
        .with_solver(solver)
        .with_stokes_target(target);
    if let Ok(strength) = std::env::var("AMG_STRENGTH") {
        params.amg.strength = strength.parse().context("AMG_STRENGTH")?;
    }
    if let Ok(ordering) = std::env::var("ORDERING") {
        params = params.with_ordering(match ordering.as_str() {
            "amd" => FillOrdering::Amd,
            "metis" => FillOrdering::Metis,
            other => bail!("ORDERING must be `amd` or `metis`, got {other:?}"),
        });
    }
    if let Ok(sweeps) = std::env::var("AMG_SWEEPS") {
        params.amg.sweeps = sweeps.parse().context("AMG_SWEEPS")?;
    }
    if let Ok(v) = std::env::var("AMG_DEGREE") {
        params.amg.prolongator_degree = v.parse().context("AMG_DEGREE")?;
    }
    if let Ok(v) = std::env::var("AMG_CHEBYSHEV") {
        params.amg.chebyshev = v.parse().context("AMG_CHEBYSHEV")?;
    }
    if let Ok(v) = std::env::var("AMG_CYCLE") {
        params.amg.cycle = v.parse().context("AMG_CYCLE")?;
    }
    if let Ok(v) = std::env::var("AMG_MAX_COARSE") {
        params.amg.max_coarse = v.parse().context("AMG_MAX_COARSE")?;
    }
    if let Ok(v) = std::env::var("AMG_MAX_LEVELS") {
        params.amg.max_levels = v.parse().context("AMG_MAX_LEVELS")?;
    }
    let weight = Weight::Singular;
    let clock = Instant::now();
    match std::env::var("DIM").as_deref() {
        Err(_) | Ok("2") => {
            let p = HaltonSquare::new(n, weight);
            let build = clock.elapsed().as_secs_f64();
            run(p.operators, &p.points, p.h, build, solver, &params)
        }
        Ok("3") => {
            let p = HaltonBox::<3>::new(n, weight);
            let build = clock.elapsed().as_secs_f64();
            run(p.operators, &p.points, p.h, build, solver, &params)
        }
        Ok(other) => bail!("DIM must be 2 or 3, got {other:?}"),
    }
}

/// Corrects the gradient of one set-up and prints the JSON line.
fn run<const D: usize>(
    mut operators: Operators<D>,
    points: &[Point<D>],
    h: f64,
    build_seconds: f64,
    solver: CorrectionSolver,
    params: &CorrectionParams,
) -> Result<()> {
    let info = correct(&mut operators, points, h, Weight::Singular, params)?;
    let c = consistency(&operators.gradient, points, &operators.volumes, h);
    let report = serde_json::json!({
        "solver": solver,
        "dimension": D,
        "n_nodes": points.len(),
        "n_edges": operators.gradient.nnz(),
        "build_gradient_seconds": build_seconds,
        "correction": info,
        "consistency_after": c,
    });
    println!("{report}");
    Ok(())
}
