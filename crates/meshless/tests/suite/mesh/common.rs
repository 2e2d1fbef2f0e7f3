//! Meshes shared by the tests.

use meshless::mesh::delaunay::{triangulate, PlanarDomain, TriangulationParams};
use meshless::mesh::structured::{self, Jitter};
use meshless::mesh::Mesh;
use meshless::Point;

pub fn p2(x: f64, y: f64) -> Point<2> {
    Point::<2>::new(x, y)
}

pub fn p3(x: f64, y: f64, z: f64) -> Point<3> {
    Point::<3>::new(x, y, z)
}

pub fn jitter(seed: u64) -> Option<Jitter> {
    Some(Jitter {
        amplitude: 0.25,
        seed,
    })
}

pub fn disk(size: f64) -> Mesh<2> {
    triangulate(
        &PlanarDomain::Disk {
            centre: p2(0.5, 0.5),
            radius: 0.4,
        },
        TriangulationParams::with_size(size),
    )
    .expect("disk triangulation")
}

pub fn jittered_quads(n: usize, seed: u64) -> Mesh<2> {
    structured::quadrilaterals(p2(0.0, 0.0), p2(1.0, 1.0), [n, n], jitter(seed)).expect("quads")
}

pub fn jittered_triangles(n: usize, seed: u64) -> Mesh<2> {
    structured::triangles(p2(0.0, 0.0), p2(1.0, 1.0), [n, n], jitter(seed)).expect("triangles")
}

pub fn jittered_hexes(n: usize, seed: u64) -> Mesh<3> {
    structured::hexahedra(
        p3(0.0, 0.0, 0.0),
        p3(1.0, 1.0, 1.0),
        [n, n, n],
        jitter(seed),
    )
    .expect("hexes")
}

/// A deterministic pseudo-random sequence in [−1, 1].
pub struct Noise(u64);

impl Noise {
    pub fn new(seed: u64) -> Self {
        Self(
            seed.wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407),
        )
    }
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Moves every vertex (boundary ones included) by up to `amplitude` per coordinate.
pub fn perturbed<const N: usize>(mesh: &Mesh<N>, amplitude: f64, seed: u64) -> Mesh<N> {
    let mut noise = Noise::new(seed);
    let vertices = mesh
        .vertices()
        .iter()
        .map(|x| x + Point::<N>::from_fn(|_, _| amplitude * noise.next()))
        .collect();
    Mesh::new(vertices, mesh.topology().clone()).expect("small perturbation keeps the mesh valid")
}

/// The Kuhn subdivision of each cube of an `n³` grid of the unit cube into six tetrahedra,
/// with interior vertices jittered by a tenth of the spacing.
pub fn tetrahedra(n: usize, seed: u64) -> Mesh<3> {
    structured::tetrahedra(
        p3(0.0, 0.0, 0.0),
        p3(1.0, 1.0, 1.0),
        [n, n, n],
        Some(Jitter {
            amplitude: 0.1,
            seed,
        }),
    )
    .expect("Kuhn tetrahedra")
}

/// Largest absolute entry.
pub fn max_abs<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> f64 {
    m.iter().fold(0.0, |a: f64, b| a.max(b.abs()))
}
