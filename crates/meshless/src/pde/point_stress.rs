//! The stress at a point from a local least-squares fit of the nodal displacements: the
//! estimator of a peak stress, `[problem.stress_concentration] point = [...]` (thesis §4.3.5,
//! the plate with a hole of Figs 4.25–4.26).
//!
//! With the nodes `x_j` within `R` of the point `p`, the scaled offsets `ξ_j = (x_j − p)/R`,
//! the complete monomial basis `m(ξ)` of degree `k` and the kernel weights `w_j = W(|ξ_j|)`,
//! each displacement component is fitted by
//!
//! `c_l = argmin_c Σ_j w_j (m(ξ_j)·c − u_{j,l})²`,
//!
//! and the displacement gradient at `p` is the fit's linear coefficient, `∂_a u_l(p) =
//! c_{l,e_a} / R`; the stress is `σ(p) = λ tr ε I + 2μ ε` of it (eq. 4.56 in 2-D). The fit is
//! exact on displacements of degree `≤ k`, so its error at `p` is `O(R^k |∇^{k+1} u|)` plus
//! the nodal error, averaged over the support.
//!
//! Why the displacement and not the nodal stresses: at a stress concentration the stress
//! varies over `h` by as much as the peak itself (Kirsch: `∂_r σ_θθ = −7σ/a` at the hole), and
//! the nodal stresses `σ(∇_i u)` carry the `O(h²|∇³u|)` error of the gradient's own linear fit,
//! so a fit of them — and the largest of them — lands 5–15 % off at the thesis's size on the
//! plate with a hole, from one cloud to the next. A cubic fit of the displacements over `5 h`
//! takes one derivative and averages the nodal noise over about 150 nodes. Only interior
//! nodes enter: the boundary nodes carry the trace `u_i + ∇_i u·(x_b − x_i)` of their owner,
//! which adds that same gradient error (measured: ±10–35 % with them).

use super::elasticity::Material;
use super::{PdeError, PdeResult};
use crate::kernel::Kernel;
use crate::Point;
use nalgebra::{DMatrix, SMatrix};

/// The exponents of the complete monomial basis of degree `order` in `D` variables, the
/// constant first, then the `D` linear ones in axis order.
fn exponents<const D: usize>(order: usize) -> Vec<[usize; D]> {
    let mut all: Vec<[usize; D]> = vec![[0; D]];
    for degree in 1..=order {
        let mut current = vec![[0usize; D]];
        for _ in 0..degree {
            let mut next = Vec::new();
            for e in &current {
                // Non-decreasing axis sequences: each monomial once.
                let last = (0..D).rev().find(|&a| e[a] > 0).unwrap_or(0);
                for a in last..D {
                    let mut f = *e;
                    f[a] += 1;
                    next.push(f);
                }
            }
            current = next;
        }
        all.extend(current);
    }
    all
}

/// The stress `σ(p)` of the displacement `u` (`D` values per node of `points`) by the
/// degree-`order` least-squares fit over the nodes within `radius` of `p` (module doc).
///
/// # Errors
/// [`PdeError::InvalidSetup`] naming `problem.stress_concentration.radius` when the nodes
/// within `radius` cannot determine a fit of degree `order` (fewer nodes than monomials or a
/// rank-deficient moment matrix).
///
/// # Panics
/// If `u` does not hold `D` values per point, or `order` is 0.
#[track_caller]
pub fn stress_at_point<const D: usize>(
    points: &[Point<D>],
    u: &[f64],
    p: &Point<D>,
    radius: f64,
    order: usize,
    kernel: Kernel,
    material: &Material,
) -> PdeResult<SMatrix<f64, D, D>> {
    assert_eq!(u.len(), D * points.len(), "D displacement values per node");
    assert!(order >= 1, "a fit of degree at least 1 has a gradient");
    let basis = exponents::<D>(order);
    let near: Vec<(usize, Point<D>, f64)> = points
        .iter()
        .enumerate()
        .filter_map(|(j, x)| {
            let xi = (x - p) / radius;
            let w = kernel.profile(xi.norm());
            (w > 0.0).then_some((j, xi, w))
        })
        .collect();
    let unresolved = |why: String| PdeError::InvalidSetup {
        key: "problem.stress_concentration.radius".into(),
        message: format!(
            "the fit of degree {order} at {:?} over radius {radius:.4}: {why}; increase \
             `radius` (in units of h) or lower `order`",
            p.as_slice()
        ),
    };
    if near.len() < basis.len() {
        return Err(unresolved(format!(
            "{} nodes within the radius, {} monomials",
            near.len(),
            basis.len()
        )));
    }
    // √w_j m(ξ_j) as rows; the right-hand sides √w_j u_{j,l}.
    let rows = DMatrix::<f64>::from_fn(near.len(), basis.len(), |r, c| {
        let (_, xi, w) = &near[r];
        w.sqrt()
            * basis[c]
                .iter()
                .enumerate()
                .map(|(a, &e)| xi[a].powi(e as i32))
                .product::<f64>()
    });
    let values = DMatrix::<f64>::from_fn(near.len(), D, |r, l| {
        let (j, _, w) = &near[r];
        w.sqrt() * u[D * j + l]
    });
    let svd = rows.svd(true, true);
    let (smallest, largest) = (svd.singular_values.min(), svd.singular_values.max());
    if smallest.is_nan() || smallest <= 1e-10 * largest {
        return Err(unresolved(format!(
            "rank-deficient moment matrix (singular values {smallest:.2e} … {largest:.2e})"
        )));
    }
    let coefficients = svd.solve(&values, 0.0).expect("an SVD with both factors computed");
    // The linear monomials ξ_a follow the constant: ∂_a u_l = c_{1+a, l} / R.
    let gradient = SMatrix::<f64, D, D>::from_fn(|a, l| coefficients[(1 + a, l)] / radius);
    Ok(material.stress(&gradient))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pde::Plane;

    fn halton(k: usize, base: usize) -> f64 {
        let (mut f, mut r, mut i) = (1.0, 0.0, k);
        while i > 0 {
            f /= base as f64;
            r += f * (i % base) as f64;
            i /= base;
        }
        r
    }

    #[test]
    fn the_basis_is_complete_and_each_monomial_appears_once() {
        assert_eq!(exponents::<2>(3).len(), 10);
        assert_eq!(exponents::<3>(2).len(), 10);
        assert_eq!(exponents::<2>(1), vec![[0, 0], [1, 0], [0, 1]]);
        let mut cubic = exponents::<3>(3);
        assert_eq!(cubic.len(), 20);
        cubic.sort();
        cubic.dedup();
        assert_eq!(cubic.len(), 20);
    }

    /// A displacement of degree `order` is fitted exactly, so the stress at the point is
    /// the exact one to round-off (1e-10 relative), also at a point on the edge of the nodes.
    #[test]
    fn a_polynomial_displacement_gives_its_exact_stress() {
        let material = Material::new(2.0, 0.3, 2, Plane::Stress).unwrap();
        let points: Vec<Point<2>> = (1..400)
            .map(|k| Point::<2>::new(halton(k, 2), halton(k, 3)))
            .collect();
        let field = |x: &Point<2>| {
            Point::<2>::new(
                0.3 * x[0] - 0.2 * x[1] + x[0] * x[0] * x[1] - 0.5 * x[1].powi(3),
                0.1 + 0.4 * x[1] + x[0] * x[1] * x[1] + 0.7 * x[0].powi(3),
            )
        };
        let gradient = |x: &Point<2>| {
            // (a, l) = ∂_a u_l.
            SMatrix::<f64, 2, 2>::new(
                0.3 + 2.0 * x[0] * x[1],
                x[1] * x[1] + 2.1 * x[0] * x[0],
                -0.2 + x[0] * x[0] - 1.5 * x[1] * x[1],
                0.4 + 2.0 * x[0] * x[1],
            )
        };
        let u: Vec<f64> = points
            .iter()
            .flat_map(|x| field(x).iter().copied().collect::<Vec<_>>())
            .collect();
        for p in [Point::<2>::new(0.5, 0.5), Point::<2>::new(0.0, 0.2)] {
            let sigma =
                stress_at_point(&points, &u, &p, 0.3, 3, Kernel::WendlandC2, &material).unwrap();
            let exact = material.stress(&gradient(&p));
            assert!(
                (sigma - exact).norm() <= 1e-10 * exact.norm(),
                "{sigma} vs {exact}"
            );
        }
    }

    #[test]
    fn too_few_nodes_name_the_radius() {
        let material = Material::new(1.0, 0.3, 2, Plane::Stress).unwrap();
        // Two nodes for three monomials; ten nodes on a line for a plane.
        let pair = vec![Point::<2>::new(0.0, 0.0), Point::<2>::new(0.1, 0.0)];
        let line: Vec<Point<2>> = (0..10).map(|k| Point::<2>::new(0.05 * k as f64, 0.0)).collect();
        for (points, order) in [(pair, 1), (line, 1)] {
            let u = vec![0.0; 2 * points.len()];
            let error = stress_at_point(
                &points,
                &u,
                &Point::<2>::zeros(),
                1.0,
                order,
                Kernel::WendlandC2,
                &material,
            )
            .unwrap_err();
            assert!(
                matches!(&error, PdeError::InvalidSetup { key, .. }
                    if key == "problem.stress_concentration.radius"),
                "{error}"
            );
        }
    }
}
