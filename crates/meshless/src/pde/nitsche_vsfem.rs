//! The nodal Nitsche form (4.12) with the volume-based mesh-integrated SFEM operators
//! ([`crate::ops::volume_sfem`], thesis §3.7.2 and §4.2.1, Figs 4.2 and 4.4): formulation
//! `nodal-vsfem`.
//!
//! **Which gradient is consistent (decided by the patch test).** The primal set
//! `(V, A, Γ)` of the volume function has a gradient of order 0 only (`Σ_j A_ij x_jᵀ ≠ V_i I`,
//! linear MLS is not affine-covariant), so the patch test of Prop. 4.1 fails with it
//! (L² cloud error 9.8 % on the suite's test; it asserts > 1 %). Its dual
//! `A* = −Aᵀ + Γᵀ` is
//! first-order consistent, so the formulation uses the swapped set `(V, ∇' = A*, Γ' = Γᵀ)`,
//! compatible because `Σ_j A_ij = 0`; with it the patch test holds to round-off (≤ 1e-10),
//! as the digest argued. [`VsfemGradient::Primal`] keeps the other choice for that comparison.
//!
//! With `κ` the diffusivity, `∂M_D`, `∂M_N` the boundary vertices assigned by
//! `is_neumann(x_v)` (they partition the boundary vertices, L.9640), and
//! `Γ^D_ij = Σ_{v∈∂M_D} φ_j(x_v) ∂V_i/∂x_v`:
//! - bulk `K_jk = Σ_i κ A*_ij · A*_ik / V_i`;
//! - Nitsche consistency `B_kj = Σ_i (κ A*_ik / V_i) · Γ^D_ji`, the flux in the left slot; the
//!   matrix gets `−(B + Bᵀ)`;
//! - penalty: face-based (2.79) `γ Φᵀ[D]|Γ|Φ` with `γ = c/h`, as for classical SFEM;
//! - stabilisation (4.15) `w_i = δ V_i / h²`, as for classical SFEM;
//! - Neumann, (3.92)-type: `b_j += Σ_{v∈∂M_N} F(x_v) · ∂V_j/∂x_v`, with `F` a continuous
//!   flux, `F·n = g`. It is read from the boundary flux `g(x, n)` as
//!   `F_a(x) = g(x, e_a)`, exact when `g` is linear in `n` (`g = κ∇u·n` of a manufactured
//!   problem, or a case file's `neumann_data` written as a flux dotted with `nx, ny[, nz]`);
//!   any other datum is refused (`check_flux_is_linear`);
//! - Dirichlet, (1.42)-type: `b_k −= Σ_{v∈∂M_D} Σ_i φ_i(x_v) (κ A*_ik/V_i) · d_v` with
//!   `d_v = ∂/∂x_v ∫_Ω u_D` by eq. 1.42 (exact for affine `u_D`, which is what makes the patch
//!   test exact: `Σ_j (∂V_j/∂x_v) u_j` is the same derivative of the one-point rule), plus the
//!   face penalty `γ Φᵀ[D]|Γ| u_D`;
//! - source `b_j = V_j s(x_j)`.
//!
//! Under-integration (a cloud too fine for the mesh) is reported by the solver: see
//! [`super::run`] and the suite.

use super::nitsche::{finite, nodal_volumes, Faces, LinearSystem, NitscheParams, Stabilisation};
use super::PoissonProblem;
use super::{PdeError, PdeResult};
use crate::mesh::quadrature::boundary_vertex_integral_derivatives;
use crate::ops::sfem::MeshSampling;
use crate::ops::volume_sfem::VolumeSfem;
use crate::sparse::{CsrMatrix, GramSum};
use crate::Point;

/// Which gradient of the volume-based SFEM operators the Nitsche form uses (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum VsfemGradient {
    /// The swapped set `(V, A*, Γᵀ)`: first-order consistent, passes the patch test.
    Dual,
    /// The primal set `(V, A, Γ)`: order 0, fails the patch test (kept for that test).
    Primal,
}

/// Assembles the `nodal-vsfem` system with the consistent (dual) gradient.
///
/// # Errors
/// As [`assemble_with`].
///
/// # Panics
/// As [`assemble_with`].
pub fn assemble<const D: usize>(
    sampling: &MeshSampling<D>,
    points: &[Point<D>],
    h: f64,
    problem: &PoissonProblem<'_, D>,
    params: &NitscheParams,
) -> PdeResult<LinearSystem<D>> {
    assemble_with(sampling, points, h, problem, params, VsfemGradient::Dual)
}

/// Assembles the Nitsche system of `problem` with the volume-based SFEM operators of
/// `sampling` and the gradient `gradient` (module doc).
///
/// # Errors
/// [`PdeError::InvalidSetup`] (key `discretisation.formulation`) if `sampling` carries no
/// volume-based operators ([`MeshSampling::with_volume_sfem`]); the parameter, volume and
/// datum errors of [`super::assemble`].
///
/// # Panics
/// If `points.len()` differs from the number of nodes of `sampling`.
#[track_caller]
pub fn assemble_with<const D: usize>(
    sampling: &MeshSampling<D>,
    points: &[Point<D>],
    h: f64,
    problem: &PoissonProblem<'_, D>,
    params: &NitscheParams,
    gradient: VsfemGradient,
) -> PdeResult<LinearSystem<D>> {
    assert_eq!(
        points.len(),
        sampling.n_nodes(),
        "one point per sampled node"
    );
    let vs: &VolumeSfem<D> =
        sampling
            .volume_sfem
            .as_deref()
            .ok_or_else(|| PdeError::InvalidSetup {
                key: "discretisation.formulation".into(),
                message: "`nodal-vsfem` needs the volume-based SFEM operators: build the sampling \
                  with `MeshSampling::with_volume_sfem`"
                    .into(),
            })?;
    super::nitsche::check_parameters(
        sampling,
        h,
        ("the diffusivity", problem.diffusivity),
        params,
    )?;
    let volumes = nodal_volumes(sampling, points)?;
    let kappa = problem.diffusivity;
    let mesh = &vs.mesh;
    let vertices = mesh.vertices();
    let neumann_vertex: Vec<bool> = vertices
        .iter()
        .zip(&vs.boundary_vertices)
        .map(|(x, &b)| b && (problem.is_neumann)(x))
        .collect();
    let dirichlet_vertex: Vec<bool> = neumann_vertex
        .iter()
        .zip(&vs.boundary_vertices)
        .map(|(&n, &b)| b && !n)
        .collect();
    let grad = match gradient {
        VsfemGradient::Dual => vs.dual(),
        VsfemGradient::Primal => vs.primal(),
    };
    // Γ' restricted to ∂M_D, right slot = the trace: Γᵀ for the swapped set, Γ for the primal.
    let boundary_d = vs.boundary_on(&dirichlet_vertex);
    let boundary_d: [CsrMatrix; D] = match gradient {
        VsfemGradient::Dual => std::array::from_fn(|a| boundary_d[a].transpose()),
        VsfemGradient::Primal => boundary_d,
    };
    let weights: Vec<f64> = volumes.iter().map(|v| kappa / v).collect();
    let minus: Vec<f64> = weights.iter().map(|w| -w).collect();
    let faces = Faces::new(sampling, &problem.is_neumann);
    let gamma = params.penalty / h;
    let penalty_weights: Vec<f64> = faces
        .dirichlet()
        .iter()
        .zip(&faces.areas)
        .map(|(d, s)| gamma * d * s)
        .collect();
    let phi_faces = &sampling.boundary_values;
    let stabilisation = (params.stabilisation > 0.0)
        .then(|| Stabilisation::new(sampling, &volumes, params.stabilisation, h));
    // Bulk `Σ_a A'_aᵀ diag(κ/V) A'_a`, consistency `C = Σ_a A'_aᵀ diag(κ/V) Γ'_a` and its
    // transpose, penalty and stabilisation, in one pass.
    let mut sum = grad
        .iter()
        .zip(&boundary_d)
        .fold(GramSum::new(), |sum, (g, b)| {
            sum.gram(g, &weights, g).gram(g, &minus, b).gram(b, &minus, g)
        })
        .gram(phi_faces, &penalty_weights, phi_faces);
    if let Some(s) = &stabilisation {
        sum = s.add_to(sum);
    }
    let matrix = sum.assemble();

    // Source.
    let mut rhs: Vec<f64> = points
        .iter()
        .zip(&volumes)
        .map(|(x, v)| Ok(v * finite("source", x, (problem.source)(x))?))
        .collect::<PdeResult<_>>()?;
    // Neumann: the flux F(x) = Σ_a g(x, e_a) e_a.
    let flux_at = |x: &Point<D>| -> PdeResult<Point<D>> {
        let mut f = Point::<D>::zeros();
        for a in 0..D {
            let e = Point::<D>::from_fn(|b, _| f64::from(u8::from(a == b)));
            f[a] = finite("Neumann datum", x, (problem.neumann)(x, &e))?;
        }
        Ok(f)
    };
    check_flux_is_linear(sampling, &faces, &problem.neumann, &flux_at)?;
    match gradient {
        VsfemGradient::Dual => {
            let mut f = vec![vec![0.0; vertices.len()]; D];
            for (v, x) in vertices.iter().enumerate().filter(|(v, _)| neumann_vertex[*v]) {
                for (fa, value) in f.iter_mut().zip(flux_at(x)?.iter()) {
                    fa[v] = *value;
                }
            }
            for (e, fa) in vs.vertex_volume_derivatives.iter().zip(&f) {
                add(&mut rhs, &e.transpose_mul_vec(fa), 1.0);
            }
        }
        VsfemGradient::Primal => {
            let boundary_n = vs.boundary_on(&neumann_vertex);
            let mut f = vec![vec![0.0; points.len()]; D];
            for (i, x) in points.iter().enumerate() {
                for (fa, value) in f.iter_mut().zip(flux_at(x)?.iter()) {
                    fa[i] = *value;
                }
            }
            for (g, fa) in boundary_n.iter().zip(&f) {
                add(&mut rhs, &g.transpose_mul_vec(fa), 1.0);
            }
        }
    }
    // Dirichlet: b_k −= Σ_i (κ G_ik / V_i) · r_i, with r the Dirichlet linear form per node.
    let r: Vec<Vec<f64>> = match gradient {
        VsfemGradient::Dual => {
            // r_i = Σ_{v∈∂M_D} φ_i(x_v) d_v, d_v = ∂/∂x_v ∫_Ω u_D (eq. 1.42).
            let d = boundary_vertex_integral_derivatives(mesh, |x| (problem.dirichlet)(x));
            let mut dv = vec![vec![0.0; vertices.len()]; D];
            for v in (0..vertices.len()).filter(|&v| dirichlet_vertex[v]) {
                for (dva, value) in dv.iter_mut().zip(d[v].iter()) {
                    dva[v] = finite("Dirichlet datum", &vertices[v], *value)?;
                }
            }
            dv.iter().map(|c| vs.vertex_values.transpose_mul_vec(c)).collect()
        }
        VsfemGradient::Primal => {
            // r_i = Σ_{v∈∂M_D} ∂V_i/∂x_v u_D(x_v).
            let mut u = vec![0.0; vertices.len()];
            for v in (0..vertices.len()).filter(|&v| dirichlet_vertex[v]) {
                u[v] = finite(
                    "Dirichlet datum",
                    &vertices[v],
                    (problem.dirichlet)(&vertices[v]),
                )?;
            }
            (0..D)
                .map(|a| vs.vertex_volume_derivatives[a].transpose_mul_vec(&u))
                .collect()
        }
    };
    for (g, ra) in grad.iter().zip(&r) {
        let scaled: Vec<f64> = ra.iter().zip(&weights).map(|(r, w)| r * w).collect();
        add(&mut rhs, &g.transpose_mul_vec(&scaled), -1.0);
    }
    // Face penalty on ∂Ω_D.
    let mut face_data = vec![0.0; faces.areas.len()];
    for (k, f) in sampling.boundary_faces.iter().enumerate() {
        if !faces.neumann[k] {
            face_data[k] = penalty_weights[k]
                * finite(
                    "Dirichlet datum",
                    &f.centroid,
                    (problem.dirichlet)(&f.centroid),
                )?;
        }
    }
    add(&mut rhs, &phi_faces.transpose_mul_vec(&face_data), 1.0);
    Ok(LinearSystem {
        matrix,
        rhs,
        volumes,
        nodal_gradient: grad.into(),
        floating_constant: faces.all_neumann(),
    })
}

fn add(target: &mut [f64], values: &[f64], scale: f64) {
    for (t, v) in target.iter_mut().zip(values) {
        *t += scale * v;
    }
}

/// The Neumann term reads the datum as the flux `F_a(x) = g(x, e_a)`, which is the datum only if
/// `g` is linear in the normal, `g(x, n) = F(x) · n`; checked at the centroid of every Neumann
/// face with its unit normal, so that a datum such as a constant `g = 1` is refused, not turned
/// into the wrong flux.
///
/// # Errors
/// [`PdeError::InvalidSetup`] naming `problem.neumann_data` at the first face where
/// `|g(x, n) − F(x)·n| > 1e-8 max(1, |F(x)|)`.
fn check_flux_is_linear<const D: usize>(
    sampling: &MeshSampling<D>,
    faces: &Faces,
    neumann: &dyn Fn(&Point<D>, &Point<D>) -> f64,
    flux_at: &dyn Fn(&Point<D>) -> PdeResult<Point<D>>,
) -> PdeResult<()> {
    for (face, _) in sampling.boundary_faces.iter().zip(&faces.neumann).filter(|(_, &n)| n) {
        let (x, area) = (&face.centroid, face.vector_area.norm());
        if area == 0.0 {
            continue;
        }
        let normal = face.vector_area / area;
        let (g, f) = (neumann(x, &normal), flux_at(x)?);
        if (g - f.dot(&normal)).abs() > 1e-8 * f.norm().max(1.0) {
            return Err(PdeError::InvalidSetup {
                key: "problem.neumann_data".into(),
                message: format!(
                    "`nodal-vsfem` reads the Neumann datum as a flux dotted with the normal, \
                     g(x, n) = F(x)·n with F_a = g(x, e_a); at {:?} with n = {:?} the datum is \
                     {g} but F·n = {}: write it linear in `nx, ny[, nz]` (e.g. `2*nx - ny`)",
                    x.as_slice(),
                    normal.as_slice(),
                    f.dot(&normal)
                ),
            });
        }
    }
    Ok(())
}
