//! One-shot scaling run of the least-norm correction (thesis Defs. 2.21–2.22) of an order-1
//! singular-weight DMLS gradient on Halton clouds in the unit square, the Ch. 4 set-up.
//!
//! `cargo run --release -p meshless-bench --features hand-run --example correction_scaling -- SOLVER N [TARGET]`
//! with `SOLVER` = `direct`, `cg` or `amg`, `N` interior nodes and an optional partial-correction
//! Stokes target; prints one line of JSON. For `amg`, the environment variables `AMG_STRENGTH`
//! and `AMG_SWEEPS` override the hierarchy's strength threshold and smoothing sweeps; for
//! `direct`, `ORDERING` = `amd` (default) or `metis` picks the fill-reducing ordering (the JSON's
//! `correction.factor` reports it with the factor size and phase times). Run it under
//! `/usr/bin/time -v` for peak memory.
//! Expected runtime: 1 s at N = 10⁴, 5 s at 10⁵, 3 min at 10⁶ (direct, 2 cores).

use anyhow::{bail, Context, Result};
use meshless::kernel::Weight;
use meshless::ops::correction::{correct, CorrectionParams, CorrectionSolver};
use meshless::ops::diagnostics::consistency;
use meshless::solve::FillOrdering;
use meshless_bench::HaltonSquare;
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
    let weight = Weight::Singular;
    let clock = Instant::now();
    let mut problem = HaltonSquare::new(n, weight);
    let build_seconds = clock.elapsed().as_secs_f64();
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
    let info = correct(
        &mut problem.operators,
        &problem.points,
        problem.h,
        weight,
        &params,
    )?;
    let c = consistency(
        &problem.operators.gradient,
        &problem.points,
        &problem.operators.volumes,
        problem.h,
    );
    let report = serde_json::json!({
        "solver": solver,
        "n_nodes": problem.points.len(),
        "n_edges": problem.operators.gradient.nnz(),
        "build_gradient_seconds": build_seconds,
        "correction": info,
        "consistency_after": c,
    });
    println!("{report}");
    Ok(())
}
