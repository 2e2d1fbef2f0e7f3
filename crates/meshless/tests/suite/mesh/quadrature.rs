//! Mesh quadrature (thesis §1.3): exactness on affine functions, convergence rates, the Gauss
//! divergence and eq. 1.42.

use super::common::*;
use meshless::mesh::quadrature::{
    boundary_vertex_integral_derivatives, gauss_divergence, gauss_divergence_first_moment,
    nodal_simplex_integral, one_point_integral,
};
use meshless::mesh::{Geometry, Mesh};
use meshless::Point;
use nalgebra::SMatrix;

fn affine2(x: &Point<2>) -> f64 {
    1.5 - 2.0 * x.x + 0.75 * x.y
}

fn affine3(x: &Point<3>) -> f64 {
    -0.5 + x.x + 3.0 * x.y - 2.0 * x.z
}

#[test]
fn one_point_and_nodal_rules_are_exact_on_affine_functions() {
    // On the unit square/cube, ∫ affine = affine(centre).
    let exact2 = affine2(&p2(0.5, 0.5));
    let exact3 = affine3(&p3(0.5, 0.5, 0.5));
    assert!((one_point_integral(&jittered_quads(7, 1), affine2) - exact2).abs() < 1e-14);
    assert!((one_point_integral(&jittered_triangles(7, 2), affine2) - exact2).abs() < 1e-14);
    assert!(
        (nodal_simplex_integral(&jittered_triangles(7, 2), affine2).unwrap() - exact2).abs()
            < 1e-14
    );
    let hexes = jittered_hexes(4, 3);
    assert!((one_point_integral(&hexes, affine3) - exact3).abs() < 1e-14);
    let tets = tetrahedra(3, 4);
    assert!((one_point_integral(&tets, affine3) - exact3).abs() < 1e-14);
    assert!((nodal_simplex_integral(&tets, affine3).unwrap() - exact3).abs() < 1e-14);
    // On the polygonal disk both rules agree to round-off (both are exact on each triangle).
    let d = disk(0.05);
    assert!(
        (one_point_integral(&d, affine2) - nodal_simplex_integral(&d, affine2).unwrap()).abs()
            < 1e-14
    );
    // The nodal rule refuses non-simplices.
    assert!(nodal_simplex_integral(&jittered_quads(2, 5), affine2).is_err());
}

/// Least-squares slope of log(error) against log(h).
fn fitted_rate(h: &[f64], e: &[f64]) -> f64 {
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = e.iter().map(|v| v.ln()).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

#[test]
fn quadrature_converges_at_second_order_on_smooth_functions() {
    // Bramble–Hilbert with m = 2 (Props 1.16, 1.17): O(h²) on jittered meshes.
    let f2 = |x: &Point<2>| (1.3 * x.x).exp() * (std::f64::consts::PI * x.y).sin();
    let exact2 = ((1.3f64).exp() - 1.0) / 1.3 * 2.0 / std::f64::consts::PI;
    let sizes = [6, 12, 24, 48];
    let h: Vec<f64> = sizes.iter().map(|&n| 1.0 / n as f64).collect();
    let quads: Vec<f64> = sizes
        .iter()
        .map(|&n| (one_point_integral(&jittered_quads(n, 6), f2) - exact2).abs())
        .collect();
    let tris: Vec<f64> = sizes
        .iter()
        .map(|&n| (nodal_simplex_integral(&jittered_triangles(n, 7), f2).unwrap() - exact2).abs())
        .collect();
    let (rq, rt) = (fitted_rate(&h, &quads), fitted_rate(&h, &tris));
    assert!(rq >= 1.9, "one-point rule rate {rq} ({quads:?})");
    assert!(rt >= 1.9, "nodal rule rate {rt} ({tris:?})");
    let f3 = |x: &Point<3>| (x.x * x.y).cos() + x.z * x.z * x.x;
    // ∫_0^1∫_0^1 cos(xy) dx dy = Si(1) = 0.946083070367183; ∫ z² x = 1/6.
    let exact3 = 0.946_083_070_367_183 + 1.0 / 6.0;
    let sizes3 = [3, 6, 12];
    let h3: Vec<f64> = sizes3.iter().map(|&n| 1.0 / n as f64).collect();
    let hex: Vec<f64> = sizes3
        .iter()
        .map(|&n| (one_point_integral(&jittered_hexes(n, 8), f3) - exact3).abs())
        .collect();
    let tet: Vec<f64> = sizes3
        .iter()
        .map(|&n| (nodal_simplex_integral(&tetrahedra(n, 9), f3).unwrap() - exact3).abs())
        .collect();
    let (rh, rtet) = (fitted_rate(&h3, &hex), fitted_rate(&h3, &tet));
    assert!(rh >= 1.9, "hexahedral one-point rate {rh} ({hex:?})");
    assert!(rtet >= 1.9, "tetrahedral nodal rate {rtet} ({tet:?})");
}

#[test]
fn gauss_divergence_is_exact_on_affine_fields() {
    let a2 = SMatrix::<f64, 2, 2>::new(1.0, -2.0, 0.5, 3.0);
    let u2 = |x: &Point<2>| a2 * x + p2(0.3, -0.1);
    let quads = jittered_quads(6, 10);
    for c in 0..quads.n_cells() {
        let v = quads.cell_volume(c);
        assert!((gauss_divergence(&quads, c, u2) - v * a2.trace()).abs() < 1e-14 * v.max(1e-2));
    }
    let a3 = SMatrix::<f64, 3, 3>::new(1.0, -2.0, 0.5, 3.0, 0.2, -1.0, 0.7, 0.1, -0.4);
    let u3 = |x: &Point<3>| a3 * x + p3(0.3, -0.1, 2.0);
    let hexes = perturbed(&jittered_hexes(3, 11), 0.05, 12);
    let mut plain_defect: f64 = 0.0;
    for c in 0..hexes.n_cells() {
        let v = hexes.cell_volume(c);
        let corrected = gauss_divergence_first_moment(&hexes, c, u3, |_| a3);
        assert!((corrected - v * a3.trace()).abs() < 1e-13 * v, "cell {c}");
        plain_defect =
            plain_defect.max((gauss_divergence(&hexes, c, u3) - v * a3.trace()).abs() / v);
    }
    // eq. 1.38 alone is not exact with non-planar faces (digest §3.4 [FLAG]).
    assert!(
        plain_defect > 1e-4,
        "plain one-point Gauss defect {plain_defect:e}"
    );
}

fn check_eq_1_42<const N: usize>(
    mesh: &Mesh<N>,
    f: impl Fn(&Point<N>) -> f64 + Sync + Copy,
    scale: f64,
) {
    // FD of the one-point integral Σ_C V(C) f(x(C)), which equals ∫ f for affine f.
    let derivative = boundary_vertex_integral_derivatives(mesh, f);
    let t = mesh.topology();
    let boundary = t.boundary_cells(0);
    let step = 1e-6;
    let integral = |x: &[Point<N>]| {
        let g = Geometry::compute(t, x).unwrap();
        (0..mesh.n_cells())
            .map(|c| g.signed_volume(c) * f(&g.centroid(N, c)))
            .sum::<f64>()
    };
    for k in 0..t.n_vertices() {
        if !boundary[k] {
            assert_eq!(derivative[k], Point::<N>::zeros());
            continue;
        }
        for j in 0..N {
            let mut x = mesh.vertices().to_vec();
            x[k][j] += step;
            let plus = integral(&x);
            x[k][j] -= 2.0 * step;
            let minus = integral(&x);
            let fd = (plus - minus) / (2.0 * step);
            // FD-limited: cancellation error ~1e-16/step relative to the integral.
            assert!(
                (derivative[k][j] - fd).abs() < 1e-8 * scale,
                "vertex {k}, coordinate {j}: {} vs {fd}",
                derivative[k][j]
            );
        }
    }
}

#[test]
fn boundary_vertex_derivative_is_exact_on_affine_functions() {
    // Prop. 1.18 (eq. 1.42) against finite differences, in 2-D (perturbed quadrilaterals and a
    // Delaunay disk) and 3-D with non-planar boundary faces (all hexahedron vertices moved).
    check_eq_1_42(&perturbed(&jittered_quads(3, 13), 0.03, 14), affine2, 1.0);
    check_eq_1_42(&disk(0.2), affine2, 1.0);
    check_eq_1_42(&perturbed(&jittered_hexes(2, 15), 0.04, 16), affine3, 1.0);
    check_eq_1_42(&tetrahedra(1, 17), affine3, 1.0);
    // f ≡ 1 gives the derivative of the volume: the sum over boundary vertices of
    // ∂|Ω|/∂x_k · e equals the boundary measure change under a uniform normal-free translation,
    // i.e. zero.
    let mesh = perturbed(&jittered_quads(4, 18), 0.03, 19);
    let total: Point<2> = boundary_vertex_integral_derivatives(&mesh, |_| 1.0).iter().sum();
    assert!(
        total.norm() < 1e-14,
        "translating the mesh does not change its volume"
    );
}
