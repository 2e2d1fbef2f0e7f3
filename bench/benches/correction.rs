//! Least-norm correction of an order-1 singular-weight DMLS gradient on Halton clouds in the
//! unit square (thesis Ch. 4 set-up), against the cost of building the gradient itself.
//!
//! `cargo bench -p meshless-bench --bench correction`. The one-shot scaling run up to 10⁶
//! nodes, with iterations and memory, is `examples/correction_scaling.rs`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use meshless::kernel::Weight;
use meshless::ops::correction::{correct, CorrectionParams, CorrectionSolver};
use meshless_bench::HaltonSquare;
use std::hint::black_box;
use std::time::Duration;

fn correction(c: &mut Criterion) {
    let weight = Weight::Singular;
    let mut group = c.benchmark_group("correction");
    group.sample_size(10).warm_up_time(Duration::from_secs(1));
    for n in [10_000, 100_000] {
        group.measurement_time(Duration::from_secs(if n > 10_000 { 120 } else { 10 }));
        group.bench_with_input(BenchmarkId::new("build_gradient", n), &n, |b, &n| {
            b.iter(|| black_box(HaltonSquare::new(n, weight)))
        });
        let problem = HaltonSquare::new(n, weight);
        let mut runs = vec![("full_direct", CorrectionSolver::Direct, None)];
        if n <= 10_000 {
            // CG needs O(n) iterations in 2-D (12 000 for a full correction at 1e4 nodes), so
            // only the partial correction of Fig. 4.13 to a Stokes error of 1 is timed.
            runs.push(("partial_cg", CorrectionSolver::ConjugateGradient, Some(1.0)));
            runs.push(("partial_direct", CorrectionSolver::Direct, Some(1.0)));
        }
        for (name, solver, target) in runs {
            let params = CorrectionParams::default()
                .with_solver(solver)
                .with_stokes_target(target);
            let id = BenchmarkId::new(name, n);
            group.bench_with_input(id, &problem, |b, problem| {
                b.iter_batched(
                    || problem.operators.clone(),
                    |mut operators| {
                        correct(&mut operators, &problem.points, problem.h, weight, &params)
                            .expect("the set-up satisfies Prop. 2.3")
                    },
                    criterion::BatchSize::LargeInput,
                )
            });
        }
    }
    group.finish();
}

criterion_group!(benches, correction);
criterion_main!(benches);
