//! One-shot measurement of the solvers of `meshless::solve` on a 2-D Poisson matrix: the
//! 5-point Laplacian on an `M × M` grid (Dirichlet) or the EFG (Gauss-MLS Galerkin, Nitsche,
//! Dirichlet everywhere, `u = sin 4πx sin 8πy`) system of `N` Halton nodes plus a boundary row
//! with one quadrilateral per node and `h = 2.6 / √n`.
//!
//! `cargo run --release -p meshless-bench --features hand-run --example amg_poisson -- laplacian M | efg N
//! [SOLVER…]` with `SOLVER` among `amg` (default), `cg`, `direct`; prints one line of JSON per
//! solver (iterations, levels, operator complexity, set-up and solve seconds). The environment
//! variables `AMG_STRENGTH` and `AMG_SWEEPS` override the hierarchy's parameters. Expected runtime
//! at 2.5·10⁵ unknowns: 2 s (Laplacian, AMG), 30 s (EFG assembly and AMG).

use anyhow::{bail, Context, Result};
use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::mesh::structured;
use meshless::ops::sfem::{CellGradientKind, MeshSampling};
use meshless::pde::{assemble, Formulation, NitscheParams, PoissonProblem, SineProduct};
use meshless::solve::{
    conjugate_gradient, solve, AmgParams, AmgPreconditioner, KrylovParams, ResidualNorm,
    SolverKind, SolverParams,
};
use meshless::sparse::CsrMatrix;
use meshless::Point;
use std::time::Instant;

fn laplacian(m: usize) -> CsrMatrix {
    let rows = (0..m * m)
        .map(|i| {
            let (x, y) = (i % m, i / m);
            let mut row = vec![(i as u32, 4.0)];
            if x > 0 {
                row.push((i as u32 - 1, -1.0));
            }
            if x + 1 < m {
                row.push((i as u32 + 1, -1.0));
            }
            if y > 0 {
                row.push(((i - m) as u32, -1.0));
            }
            if y + 1 < m {
                row.push(((i + m) as u32, -1.0));
            }
            row
        })
        .collect();
    CsrMatrix::from_rows(m * m, rows)
}

fn efg(n: usize) -> Result<(CsrMatrix, Vec<f64>)> {
    let domain = Domain::<2>::unit_box();
    let n_boundary = (4.0 * (n as f64).sqrt()) as usize;
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)?
        .with_boundary_row(&domain, n_boundary)?;
    let h = 2.6 / (cloud.n_nodes() as f64).sqrt();
    let m = (cloud.n_nodes() as f64).sqrt().round() as usize;
    let mesh = structured::quadrilaterals(Point::zeros(), Point::repeat(1.0), [m, m], None)?;
    let sampling = MeshSampling::new(&mesh, &cloud.points, h, 1, Weight::default())?;
    let pi = std::f64::consts::PI;
    let exact = SineProduct {
        wave_numbers: Point::<2>::new(4.0 * pi, 8.0 * pi),
    };
    let problem = PoissonProblem::manufactured(&exact, 1.0, |_: &Point<2>| false);
    let params = NitscheParams::new(Formulation::Galerkin(CellGradientKind::GaussMls))
        .with_stabilisation(10.0);
    let system = assemble(&sampling, &cloud.points, h, &problem, &params)?;
    Ok((system.matrix, system.rhs))
}

fn main() -> Result<()> {
    let arguments: Vec<String> = std::env::args().skip(1).collect();
    let size: usize = arguments.get(1).context("second argument: M or N")?.parse()?;
    let clock = Instant::now();
    let (k, b) = match arguments.first().map(String::as_str) {
        Some("laplacian") => {
            let k = laplacian(size);
            let b = (0..k.n_rows()).map(|i| ((i % 17) as f64).sin()).collect();
            (k, b)
        }
        Some("efg") => efg(size)?,
        other => bail!("first argument must be `laplacian` or `efg`, got {other:?}"),
    };
    let build_seconds = clock.elapsed().as_secs_f64();
    let solvers: Vec<&str> = match arguments.len() {
        0..=2 => vec!["amg"],
        _ => arguments[2..].iter().map(String::as_str).collect(),
    };
    for solver in solvers {
        let report = match solver {
            "amg" => {
                let mut amg_params = AmgParams::default();
                if let Ok(strength) = std::env::var("AMG_STRENGTH") {
                    amg_params.strength = strength.parse().context("AMG_STRENGTH")?;
                }
                if let Ok(sweeps) = std::env::var("AMG_SWEEPS") {
                    amg_params.sweeps = sweeps.parse().context("AMG_SWEEPS")?;
                }
                let clock = Instant::now();
                let amg = AmgPreconditioner::new(&k, &[vec![1.0; b.len()]], &amg_params)?;
                let setup_seconds = clock.elapsed().as_secs_f64();
                let clock = Instant::now();
                let norm_b = ResidualNorm::Euclidean.of(&b);
                let params = KrylovParams {
                    target: 1e-10 * norm_b,
                    max_iterations: 1000,
                    norm: ResidualNorm::Euclidean,
                    null_space: None,
                };
                let s = conjugate_gradient(&k, &amg, &b, &params)?;
                serde_json::json!({
                    "solver": "amg",
                    "iterations": s.iterations,
                    "relative_residual": s.residual_norm / norm_b,
                    "levels": amg.amg.n_levels(),
                    "operator_complexity": amg.amg.operator_complexity(),
                    "strength": amg_params.strength,
                    "sweeps": amg_params.sweeps,
                    "setup_seconds": setup_seconds,
                    "solve_seconds": clock.elapsed().as_secs_f64(),
                })
            }
            "cg" | "direct" => {
                let kind = if solver == "cg" {
                    SolverKind::Cg
                } else {
                    SolverKind::Direct
                };
                let (_, info) = solve(&k, &b, &SolverParams::with_kind(kind))?;
                serde_json::json!({ "solver": solver, "info": info })
            }
            other => bail!("unknown solver {other}"),
        };
        let report = serde_json::json!({
            "matrix": arguments[0],
            "n": k.n_rows(),
            "nnz": k.nnz(),
            "build_seconds": build_seconds,
            "result": report,
        });
        println!("{report}");
    }
    Ok(())
}
