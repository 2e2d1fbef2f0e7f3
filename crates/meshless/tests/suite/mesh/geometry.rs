//! Volumes, centroids and first moments (thesis §1.2, digest §2 and §7.3).

use super::common::*;
use meshless::mesh::delaunay::{triangulate, PlanarDomain, TriangulationParams};
use meshless::mesh::exterior;
use meshless::mesh::{Geometry, Mesh, Topology};
use meshless::Point;
use nalgebra::{Rotation2, Rotation3, SMatrix, Vector3};

/// `max_C ‖Σ_F o(F, C) Γ(F)‖ / h^{N−1}` over the cells.
fn closure_defect<const N: usize>(mesh: &Mesh<N>, h: f64) -> f64 {
    let g = mesh.geometry();
    (0..mesh.n_cells())
        .map(|c| {
            let sum: Point<N> = mesh
                .topology()
                .facets(N, c)
                .map(|(f, o)| g.vector_area(f) * f64::from(o))
                .sum();
            sum.norm() / h.powi(N as i32 - 1)
        })
        .fold(0.0, f64::max)
}

#[test]
fn closure_holds_for_every_cell() {
    assert!(closure_defect(&disk(0.05), 0.05) < 1e-13);
    assert!(closure_defect(&jittered_quads(8, 1), 0.125) < 1e-13);
    assert!(closure_defect(&jittered_hexes(4, 2), 0.25) < 1e-13);
    assert!(closure_defect(&tetrahedra(3, 3), 0.33) < 1e-13);
}

/// `max_C ‖Σ_F o M_F − V I‖_max / V` (with `M_F` the face first moment, or `Γ_F x_Fᵀ`).
fn divergence_defect<const N: usize>(mesh: &Mesh<N>, use_first_moment: bool) -> f64 {
    let g = mesh.geometry();
    (0..mesh.n_cells())
        .map(|c| {
            let mut sum = SMatrix::<f64, N, N>::zeros();
            for (f, o) in mesh.topology().facets(N, c) {
                let m = if use_first_moment {
                    g.face_first_moment(f)
                } else {
                    g.vector_area(f) * g.centroid(N - 1, f).transpose()
                };
                sum += m * f64::from(o);
            }
            let v = mesh.cell_volume(c);
            max_abs(&(sum - SMatrix::<f64, N, N>::identity() * v)) / v
        })
        .fold(0.0, f64::max)
}

#[test]
fn divergence_identity_with_planar_faces() {
    // Σ_F o Γ_F x_Fᵀ = V I holds with planar faces: every 2-D mesh, tetrahedra, unjittered hexes.
    assert!(divergence_defect(&disk(0.05), false) < 1e-12);
    assert!(divergence_defect(&jittered_quads(8, 4), false) < 1e-12);
    assert!(divergence_defect(&tetrahedra(3, 5), false) < 1e-12);
    let grid = meshless::mesh::structured::hexahedra(
        p3(0.0, 0.0, 0.0),
        p3(1.0, 2.0, 3.0),
        [3, 2, 2],
        None,
    )
    .unwrap();
    assert!(divergence_defect(&grid, false) < 1e-12);
}

#[test]
fn divergence_identity_with_non_planar_faces_needs_the_face_first_moment() {
    let mesh = jittered_hexes(4, 6);
    // Σ_F o M_F = V I holds exactly (digest §3.4 [FLAG], measured 2e-16 there) ...
    let exact = divergence_defect(&mesh, true);
    assert!(exact < 1e-12, "Σ o M_F − V I: {exact:e}");
    // ... while Γ_F x_Fᵀ misses the part of M_F orthogonal to Γ_F: the digest measured a
    // relative defect of 5e-2–1e-1 at ±0.2h noise; we require it to be visibly nonzero.
    let planar_formula = divergence_defect(&mesh, false);
    assert!(
        planar_formula > 1e-3,
        "Γ x_Fᵀ defect {planar_formula:e} should expose non-planarity"
    );
}

#[test]
fn volumes_sum_to_the_domain_measure() {
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    let box_triangles =
        meshless::mesh::structured::triangles(p2(-1.0, 0.5), p2(2.0, 1.5), [7, 5], jitter(7))
            .unwrap();
    assert!(rel(box_triangles.volume(), 3.0) < 1e-14);
    assert!(rel(jittered_quads(9, 8).volume(), 1.0) < 1e-14);
    assert!(rel(jittered_hexes(5, 9).volume(), 1.0) < 1e-13);
    assert!(rel(tetrahedra(3, 10).volume(), 1.0) < 1e-13);
    let polygon = PlanarDomain::Polygon {
        outer: vec![
            p2(0.0, 0.0),
            p2(2.0, 0.0),
            p2(2.0, 1.0),
            p2(1.0, 1.5),
            p2(0.0, 1.0),
        ],
        holes: vec![
            vec![p2(0.5, 0.4), p2(0.8, 0.4), p2(0.7, 0.8)],
            vec![p2(1.2, 0.3), p2(1.6, 0.3), p2(1.6, 0.7)],
        ],
    };
    let mesh = triangulate(&polygon, TriangulationParams::with_size(0.05)).unwrap();
    assert!(
        rel(mesh.volume(), polygon.area()) < 1e-13,
        "{} vs {}",
        mesh.volume(),
        polygon.area()
    );
    // The boundary is exact too: outer perimeter plus both hole perimeters.
    let perimeter = |l: &[Point<2>]| {
        (0..l.len())
            .map(|i| (l[(i + 1) % l.len()] - l[i]).norm())
            .sum::<f64>()
    };
    let PlanarDomain::Polygon { outer, holes } = &polygon else {
        unreachable!()
    };
    let expected = perimeter(outer) + holes.iter().map(|h| perimeter(h)).sum::<f64>();
    assert!(rel(mesh.boundary_measure(), expected) < 1e-13);
    // The disk is approximated by an inscribed polygon: the error is O(h²) and shrinks ≈ 4×
    // when h halves.
    let area = std::f64::consts::PI * 0.16;
    let e1 = area - disk(0.04).volume();
    let e2 = area - disk(0.02).volume();
    assert!(
        e1 > 0.0 && e2 > 0.0 && e1 < 0.04 * 0.04 && (e1 / e2) > 3.0 && (e1 / e2) < 5.5,
        "{e1:e} {e2:e}"
    );
}

#[test]
fn boundary_only_formula_gives_the_total_volume() {
    // Σ_C V(C) = (1/n) Σ_{F ⊂ ∂M} x_F · Γ_F^out (digest §7.3 item 4), with non-planar faces.
    let mesh = perturbed(&jittered_hexes(3, 11), 0.05, 12);
    let g = mesh.geometry();
    let boundary: f64 = mesh
        .outward_boundary_faces()
        .iter()
        .map(|(f, gamma)| g.centroid(2, *f).dot(gamma))
        .sum();
    assert!((boundary / 3.0 - mesh.volume()).abs() < 1e-13);
}

#[test]
fn recursion_equals_the_signed_tuple_decomposition() {
    // Eqs. 1.26–1.28: V(C) = Σ_t o_d(t) V(t), m₁(C) = Σ_t o_d(t) V(t) x(t), with the simplex of
    // tuple t spanned by the centroids of its cells.
    let mesh = perturbed(&jittered_hexes(2, 13), 0.08, 14);
    let t = mesh.topology();
    let g = mesh.geometry();
    let mut volume = vec![0.0; mesh.n_cells()];
    let mut moment = vec![Point::<3>::zeros(); mesh.n_cells()];
    for tuple in t.tuples() {
        let x: Vec<Point<3>> = (0..=3).map(|p| g.centroid(p, tuple.cell(p))).collect();
        let v = (x[2] - x[3]).cross(&(x[1] - x[2])).dot(&(x[0] - x[1])) / 6.0;
        let o = f64::from(t.tuple_orientation(&tuple, 3));
        let c = tuple.cell(3);
        volume[c] += o * v;
        moment[c] += (x[0] + x[1] + x[2] + x[3]) * (o * v / 4.0);
    }
    for c in 0..mesh.n_cells() {
        assert!(
            (volume[c] - g.signed_volume(c)).abs() < 1e-15,
            "cell {c}: {} vs {}",
            volume[c],
            g.signed_volume(c)
        );
        assert!((moment[c] / volume[c] - g.centroid(3, c)).norm() < 1e-14);
    }
}

#[test]
fn unit_cells_simplices_and_polygons_have_textbook_geometry() {
    let cube = meshless::mesh::structured::hexahedra(
        p3(0.0, 0.0, 0.0),
        p3(1.0, 1.0, 1.0),
        [1, 1, 1],
        None,
    )
    .unwrap();
    assert!((cube.volume() - 1.0).abs() < 1e-15);
    assert!((cube.geometry().centroid(3, 0) - p3(0.5, 0.5, 0.5)).norm() < 1e-15);
    // Simplices: the centroid is the vertex mean (Prop. 1.12).
    let tets = tetrahedra(2, 15);
    for c in 0..tets.n_cells() {
        let mean: Point<3> = tets
            .topology()
            .cell_vertices(c)
            .iter()
            .map(|&v| tets.vertices()[v])
            .sum::<Point<3>>()
            / 4.0;
        assert!((tets.geometry().centroid(3, c) - mean).norm() < 1e-15);
    }
    // Polygons: the shoelace formulas.
    let quads = jittered_quads(5, 16);
    for c in 0..quads.n_cells() {
        let x: Vec<Point<2>> = quads
            .topology()
            .cell_vertices(c)
            .iter()
            .map(|&v| quads.vertices()[v])
            .collect();
        let m = x.len();
        let cross = |i: usize| x[i].perp(&x[(i + 1) % m]);
        let area: f64 = (0..m).map(cross).sum::<f64>() / 2.0;
        let centroid: Point<2> =
            (0..m).map(|i| (x[i] + x[(i + 1) % m]) * cross(i)).sum::<Point<2>>() / (6.0 * area);
        assert!((quads.cell_volume(c) - area).abs() < 1e-16);
        assert!((quads.geometry().centroid(2, c) - centroid).norm() < 1e-15);
    }
}

#[test]
fn non_planar_face_centroid_matches_the_closed_form() {
    // Digest §2.6 [DERIVED]: x_F = (I + ½νν^T) b / (3|Γ|²) with
    // b = Σ_i [Γ·(x_i × x_{i+1})] (x_i + x_{i+1})/2.
    let mesh = perturbed(&jittered_hexes(2, 17), 0.1, 18);
    let g = mesh.geometry();
    let t = mesh.topology();
    for face in 0..t.n_faces() {
        // Recover the face's vertex cycle in its reference orientation from its signed edges.
        let mut arrows: Vec<(usize, usize)> = t
            .facets(2, face)
            .map(|(e, o)| {
                let ends: Vec<(usize, i8)> = t.facets(1, e).collect();
                let (tail, head) = if ends[0].1 < 0 {
                    (ends[0].0, ends[1].0)
                } else {
                    (ends[1].0, ends[0].0)
                };
                if o > 0 {
                    (tail, head)
                } else {
                    (head, tail)
                }
            })
            .collect();
        let n_edges = arrows.len();
        let mut cycle = vec![arrows[0].0];
        while cycle.len() < n_edges {
            let last = *cycle.last().unwrap();
            let next = arrows.iter().position(|a| a.0 == last).unwrap();
            cycle.push(arrows.swap_remove(next).1);
        }
        let x: Vec<Vector3<f64>> = cycle.iter().map(|&v| mesh.vertices()[v]).collect();
        let m = x.len();
        let gamma: Vector3<f64> =
            (0..m).map(|i| x[i].cross(&x[(i + 1) % m])).sum::<Vector3<f64>>() / 2.0;
        assert!(
            (gamma - g.vector_area(face)).norm() < 1e-15,
            "{gamma} vs {}",
            g.vector_area(face)
        );
        let b: Vector3<f64> = (0..m)
            .map(|i| (x[i] + x[(i + 1) % m]) * (0.5 * gamma.dot(&x[i].cross(&x[(i + 1) % m]))))
            .sum();
        let nu = gamma.normalize();
        let closed = (nalgebra::Matrix3::identity() + nu * nu.transpose() * 0.5) * b
            / (3.0 * gamma.norm_squared());
        assert!((closed - g.centroid(2, face)).norm() < 1e-14, "face {face}");
    }
}

#[test]
fn geometry_is_translation_and_rotation_covariant() {
    let mesh = perturbed(&jittered_hexes(3, 19), 0.05, 20);
    let q = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
    let shift = p3(10.0, -3.0, 0.5);
    let moved: Vec<_> = mesh.vertices().iter().map(|x| q * x + shift).collect();
    let g = mesh.geometry();
    let h = Geometry::compute(mesh.topology(), &moved).unwrap();
    for c in 0..mesh.n_cells() {
        assert!((h.signed_volume(c) - g.signed_volume(c)).abs() < 1e-13 * g.signed_volume(c).abs());
        assert!((h.centroid(3, c) - (q * g.centroid(3, c) + shift)).norm() < 1e-13);
    }
    for f in 0..mesh.topology().n_faces() {
        assert!((h.vector_area(f) - q * g.vector_area(f)).norm() < 1e-14);
        assert!((h.centroid(2, f) - (q * g.centroid(2, f) + shift)).norm() < 1e-13);
    }
    // A reflection flips the signed volumes.
    let mirrored: Vec<_> = mesh.vertices().iter().map(|x| p3(-x.x, x.y, x.z)).collect();
    let r = Geometry::compute(mesh.topology(), &mirrored).unwrap();
    assert!((0..mesh.n_cells()).all(|c| (r.signed_volume(c) + g.signed_volume(c)).abs() < 1e-15));
    // 2-D: rotation of a Delaunay disk.
    let d = disk(0.1);
    let q2 = Rotation2::new(0.7);
    let moved: Vec<_> = d.vertices().iter().map(|x| q2 * x + p2(-4.0, 1.0)).collect();
    let h = Geometry::compute(d.topology(), &moved).unwrap();
    for c in 0..d.n_cells() {
        assert!((h.signed_volume(c) - d.geometry().signed_volume(c)).abs() < 1e-14);
        assert!(
            (h.centroid(2, c) - (q2 * d.geometry().centroid(2, c) + p2(-4.0, 1.0))).norm() < 1e-13
        );
    }
}

#[test]
fn surface_meshes_in_r3_measure_area_and_face_centroids() {
    // A 2-D mesh embedded in R^3 (d < N): a tilted square split into triangles.
    let flat =
        meshless::mesh::structured::triangles(p2(0.0, 0.0), p2(2.0, 1.0), [4, 3], jitter(21))
            .unwrap();
    let q = Rotation3::from_euler_angles(0.4, 0.9, -0.2);
    let lifted: Vec<Point<3>> = flat.vertices().iter().map(|x| q * p3(x.x, x.y, 0.0)).collect();
    let topology = Topology::from_polygons(
        lifted.len(),
        &(0..flat.n_cells())
            .map(|c| flat.topology().cell_vertices(c).to_vec())
            .collect::<Vec<_>>(),
    )
    .unwrap();
    let surface = Mesh::new(lifted, topology).unwrap();
    assert!((surface.volume() - 2.0).abs() < 1e-14);
    assert!((surface.boundary_measure() - 6.0).abs() < 1e-14);
    for c in 0..surface.n_cells() {
        let x = flat.geometry().centroid(2, c);
        assert!((surface.geometry().centroid(2, c) - q * p3(x.x, x.y, 0.0)).norm() < 1e-14);
        // The 2-form of a planar face is ± the area times the plane's unit bivector.
        let v = surface.geometry().moments(2, c).volume;
        assert!((exterior::inner(&v, &v).sqrt() - flat.cell_volume(c)).abs() < 1e-15);
    }
}
