//! Mesh benchmarks (issue 4): constrained Delaunay triangulation of the unit disk at 10⁵ and
//! 10⁶ triangles (topology and geometry included), and the geometry with vertex derivatives
//! of a 10⁶-triangle mesh and of 10⁵ jittered hexahedra. Run with `cargo bench -p meshless-bench --bench mesh`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use meshless::mesh::delaunay::{triangulate, PlanarDomain, TriangulationParams};
use meshless::mesh::derivatives::cell_vertex_derivatives;
use meshless::mesh::structured::{self, Jitter};
use meshless::mesh::Geometry;
use meshless::Point;
use std::hint::black_box;
use std::time::Duration;

/// Target sizes giving about 10⁵ and 10⁶ triangles in the unit disk (measured: the refined
/// mesh has about 11.2/h² triangles with the default 25° bound).
const SIZES: [(&str, f64); 2] = [("1e5", 0.010_58), ("1e6", 0.003_347)];

fn unit_disk() -> PlanarDomain {
    PlanarDomain::Disk {
        centre: Point::<2>::zeros(),
        radius: 1.0,
    }
}

fn triangulation(c: &mut Criterion) {
    let mut group = c.benchmark_group("triangulate_unit_disk");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    for (label, size) in SIZES {
        let cells = triangulate(&unit_disk(), TriangulationParams::with_size(size))
            .unwrap()
            .n_cells();
        eprintln!("triangulate_unit_disk/{label}: {cells} triangles");
        group.bench_with_input(BenchmarkId::from_parameter(label), &size, |b, &size| {
            b.iter(|| {
                triangulate(
                    &unit_disk(),
                    TriangulationParams::with_size(black_box(size)),
                )
                .unwrap()
            })
        });
    }
    group.finish();
}

fn geometry_with_derivatives(c: &mut Criterion) {
    let mesh = triangulate(&unit_disk(), TriangulationParams::with_size(SIZES[1].1)).unwrap();
    eprintln!("geometry benches: {} triangles", mesh.n_cells());
    let mut group = c.benchmark_group("geometry_1e6_triangles");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    group.bench_function("moments", |b| {
        b.iter(|| Geometry::compute(mesh.topology(), black_box(mesh.vertices())).unwrap())
    });
    group.bench_function("vertex_derivatives", |b| {
        b.iter(|| cell_vertex_derivatives(black_box(&mesh)))
    });
    group.finish();
}

fn hexahedral_geometry_with_derivatives(c: &mut Criterion) {
    // 46³ ≈ 10⁵ jittered hexahedra: non-planar faces, so the derivatives take the dual-number route.
    let jitter = Some(Jitter {
        amplitude: 0.2,
        seed: 1,
    });
    let mesh = structured::hexahedra(
        Point::<3>::zeros(),
        Point::<3>::new(1.0, 1.0, 1.0),
        [46; 3],
        jitter,
    )
    .unwrap();
    let mut group = c.benchmark_group("geometry_1e5_hexahedra");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    group.bench_function("moments", |b| {
        b.iter(|| Geometry::compute(mesh.topology(), black_box(mesh.vertices())).unwrap())
    });
    group.bench_function("vertex_derivatives", |b| {
        b.iter(|| cell_vertex_derivatives(black_box(&mesh)))
    });
    group.finish();
}

criterion_group!(
    benches,
    triangulation,
    geometry_with_derivatives,
    hexahedral_geometry_with_derivatives
);
criterion_main!(benches);
