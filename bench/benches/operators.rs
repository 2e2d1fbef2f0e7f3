//! Neighbour search and DMLS order-1 construction on Halton clouds (issue 2 benchmarks).
//!
//! 2-D: 10⁴, 10⁵, 10⁶ nodes with about 20 neighbours (h = 2.52 (|Ω|/n)^{1/2});
//! 3-D: 10⁵ nodes with about 33 neighbours (h = 2.0 (|Ω|/n)^{1/3}).
//! Run: `cargo bench -p meshless-bench --bench operators`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::neighbors::{neighbor_graph, NeighborSearch};
use meshless::ops::mls::dmls;
use meshless::ops::volumes;
use meshless::Point;
use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

fn halton<const D: usize>(n: usize) -> Vec<Point<D>> {
    PointCloud::generate(&Domain::<D>::unit_box(), CloudKind::Halton { skip: 0 }, n)
        .unwrap()
        .points
}

fn bench_dimension<const D: usize>(c: &mut Criterion, sizes: &[usize], factor: f64) {
    let mut group = c.benchmark_group(format!("{D}d"));
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    for &n in sizes {
        let points = halton::<D>(n);
        let h = factor * (1.0 / n as f64).powf(1.0 / D as f64);
        for (name, search) in [
            ("neighbours/cell-list", NeighborSearch::CellList),
            ("neighbours/kd-tree", NeighborSearch::KdTree),
        ] {
            group.bench_with_input(BenchmarkId::new(name, n), &points, |b, p| {
                b.iter(|| black_box(neighbor_graph(p, h, search).unwrap()))
            });
        }
        let graph = Arc::new(neighbor_graph(&points, h, NeighborSearch::CellList).unwrap());
        let v = volumes::uniform(n, 1.0);
        group.bench_with_input(BenchmarkId::new("dmls1", n), &points, |b, p| {
            b.iter(|| black_box(dmls(p, &graph, &v, h, 1, Weight::default()).unwrap()))
        });
        group.bench_with_input(BenchmarkId::new("dmls1+search", n), &points, |b, p| {
            b.iter(|| {
                let graph = Arc::new(neighbor_graph(p, h, NeighborSearch::CellList).unwrap());
                black_box(dmls(p, &graph, &v, h, 1, Weight::default()).unwrap())
            })
        });
    }
    group.finish();
}

fn operators(c: &mut Criterion) {
    bench_dimension::<2>(c, &[10_000, 100_000, 1_000_000], 2.52);
    bench_dimension::<3>(c, &[100_000], 2.0);
}

criterion_group!(benches, operators);
criterion_main!(benches);
