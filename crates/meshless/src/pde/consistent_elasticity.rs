//! EFG Nitsche for linear elasticity with variationally consistent cell gradients of order 1
//! ([`crate::ops::consistent`]): the vector form of [`super::consistent`] (issue 18, item 5).
//! With quadratic MLS it reproduces quadratic displacements (constant body force) to
//! round-off and converges at third order in L².
//!
//! The correction acts on each scalar shape function, so every displacement component uses
//! the same corrected gradients `∇̃φ_j`. With the cell points `x_q` (weights `w_q`) as the
//! integration points `p` of [`super::elasticity`] (`V_p = w_q`, `G_k = diag(w) ∇̃_k`), its
//! strain operators `E^{kl}`, `Div` and stresses `S^{kl} = λ δ_kl Div + 2μ E^{kl}` give
//! - bulk (4.9): `K = Σ_q w_q ε̃(u)(x_q) : H : ε̃(v)(x_q)`, `ε̃ = (∇̃u + ∇̃uᵀ)/2`;
//! - Nitsche flux at a boundary face point `x_e` (weight `w_e`, outward unit normal `n_e`),
//!   with the owner cell's correction: `(F u)_{e,l} = w_e Σ_k n_{e,k} σ̃_kl(u)(x_e)`;
//! - `K − Φᵀ[D]F − Fᵀ[D]Φ + γ Φᵀ[D] w Φ` with `Φ = Φ_e ⊗ I_D` and `γ = c (λ + 2μ)/h`, plus
//!   the stabilisation (4.15) on each component with weights `δ 2μ V_i/h²` (as
//!   [`super::elasticity`]);
//! - `b_{j,l} = Σ_q w_q f_l(x_q) φ_j(x_q) + Σ_{e∈N} w_e t_l φ_j(x_e)
//!   + Σ_{e∈D} w_e u_{D,l} (γ φ_j(x_e)) − (Fᵀ[D] u_D)_{j,l}`.
//!
//! Every term uses the points of the correction, so a quadratic displacement satisfies the
//! discrete equations exactly: `∇̃u = ∇u` for each component, and the identity of the
//! correction turns `Σ_q w_q σ(u) : ∇̃v` into the body-force and boundary terms. Stresses and
//! the cloud norms use the MLS gradient at the nodes and the Shepard volumes, as
//! [`super::consistent`] does.
//!
//! The penalty: with the P-wave modulus `λ + 2μ` in `γ`, the Poisson default `c = 200`
//! ([`super::setup`]) serves here too. Measured with `δ = 0` on Halton clouds of 1 128 … 8 360
//! nodes: `c = 10` and `40` give non-monotone errors (an indefinite `K`), `c = 200` and `400`
//! agree to 1 % (README, "Third order", elasticity).

use super::consistent::{cell_points, positive_volumes};
use super::elasticity::{ElasticityProblem, StrainOperators};
use super::nitsche::{
    boundary_terms, check_parameters, finite, nitsche_terms, Faces, LinearSystem, NitscheParams,
    Stabilisation,
};
use super::{PdeError, PdeResult};
use crate::ops::consistent::Consistency;
use crate::ops::sfem::MeshSampling;
use crate::sparse::{CsrMatrix, GramSum};
use crate::Point;

/// Assembles the system of the module doc with the correction `consistency`; the unknowns are
/// interleaved, `D` per node.
///
/// # Errors
/// [`PdeError::InvalidSetup`] if `sampling` was built without
/// [`MeshSampling::with_consistent`]; the parameter checks of [`super::nitsche::assemble`]
/// with Young's modulus; [`PdeError::PureTraction`] without a Dirichlet face;
/// [`crate::Error::SingularCellCorrection`] for a sliver cell; [`PdeError::NonPositiveVolume`]
/// for a node with `V_i ≤ 0`; [`PdeError::NonFiniteDatum`] for a datum that is not finite.
///
/// # Panics
/// If `points.len()` differs from the number of nodes of `sampling`.
#[track_caller]
pub fn assemble<const D: usize>(
    sampling: &MeshSampling<D>,
    points: &[Point<D>],
    h: f64,
    problem: &ElasticityProblem<'_, D>,
    params: &NitscheParams,
    consistency: Consistency,
) -> PdeResult<LinearSystem<D>> {
    assert_eq!(
        points.len(),
        sampling.n_nodes(),
        "one point per sampled node"
    );
    let quadrature = cell_points(sampling)?;
    let material = &problem.material;
    check_parameters(sampling, h, ("Young's modulus", material.young), params)?;
    let faces = Faces::new(sampling, &problem.is_neumann);
    if faces.all_neumann() {
        return Err(PdeError::PureTraction {
            faces: faces.neumann.len(),
        });
    }
    let gradients = quadrature.corrected(consistency)?;
    let volumes = positive_volumes(quadrature, points)?;
    let nodal_gradient: [CsrMatrix; D] =
        std::array::from_fn(|a| quadrature.node_gradients[a].scale_rows(&volumes));

    let weights = &quadrature.rules.weights;
    let weighted: [CsrMatrix; D] = std::array::from_fn(|a| gradients.cells[a].scale_rows(weights));
    let strain = StrainOperators::new(&weighted);
    let bulk = strain.stiffness_terms(GramSum::new(), material, weights);

    let boundary = quadrature.boundary_points();
    // |w_e n_e| and the outward unit normal of each boundary point.
    let areas: Vec<f64> = boundary.iter().map(|(_, _, n)| n.norm()).collect();
    let flux = traction(
        &StrainOperators::new(&gradients.boundary),
        problem,
        &boundary,
    );
    let gamma = params.penalty * (material.lambda + 2.0 * material.mu) / h;
    let phi = quadrature.boundary_values().kron_identity(D);
    let per_component =
        |v: &[f64]| -> Vec<f64> { v.iter().flat_map(|&x| std::iter::repeat_n(x, D)).collect() };
    let dirichlet: Vec<f64> = boundary
        .iter()
        .map(|(k, _, _)| if faces.neumann[*k] { 0.0 } else { 1.0 })
        .collect();
    let stabilisation = (params.stabilisation > 0.0).then(|| {
        let delta = params.stabilisation * 2.0 * material.mu;
        Stabilisation::new(sampling, &volumes, delta, h).kron_identity(D)
    });
    let mut sum = nitsche_terms(
        bulk,
        &phi,
        &per_component(&dirichlet),
        &per_component(&areas),
        &flux,
        gamma,
    );
    if let Some(s) = &stabilisation {
        sum = s.add_to(sum);
    }
    let matrix = sum.assemble();

    let mut force = Vec::with_capacity(D * weights.len());
    for (x, w) in quadrature.rules.points.iter().zip(weights) {
        let f = (problem.body_force)(x);
        for l in 0..D {
            force.push(w * finite("body force", x, f[l])?);
        }
    }
    let mut rhs = quadrature.values.kron_identity(D).transpose_mul_vec(&force);
    let mut face_data = vec![0.0; D * boundary.len()];
    let mut dirichlet_values = vec![0.0; D * boundary.len()];
    for (e, (k, x, n)) in boundary.iter().enumerate() {
        if faces.neumann[*k] {
            let t = (problem.traction)(x, &(n / areas[e]));
            for l in 0..D {
                face_data[D * e + l] = areas[e] * finite("traction", x, t[l])?;
            }
        } else {
            let u = (problem.dirichlet)(x);
            for l in 0..D {
                let u_l = finite("prescribed displacement", x, u[l])?;
                face_data[D * e + l] = gamma * areas[e] * u_l;
                dirichlet_values[D * e + l] = u_l;
            }
        }
    }
    let boundary_rhs = boundary_terms(&phi, &flux, &face_data, &dirichlet_values);
    for (b, g) in rhs.iter_mut().zip(&boundary_rhs) {
        *b += g;
    }
    Ok(LinearSystem {
        matrix,
        rhs,
        volumes,
        nodal_gradient: nodal_gradient.into(),
        // A pure-traction problem is refused above.
        floating_constant: false,
    })
}

/// The flux `F`, row `D e + l` = `Σ_k (w_e n_e)_k σ̃_kl(x_e)`, from the strain operators of the
/// corrected gradients at the boundary points `(face, x_e, w_e n_e)`.
fn traction<const D: usize>(
    strain: &StrainOperators<D>,
    problem: &ElasticityProblem<'_, D>,
    boundary: &[(usize, Point<D>, Point<D>)],
) -> CsrMatrix {
    let mut flux: Option<CsrMatrix> = None;
    for l in 0..D {
        for k in 0..D {
            let along: Vec<f64> = boundary.iter().map(|(_, _, n)| n[k]).collect();
            let at_points = strain.stress(&problem.material, k, l).scale_rows(&along);
            // Rows e → D e + l.
            let placed = at_points.transpose().on_component(D, l).transpose();
            flux = Some(match flux {
                None => placed,
                Some(total) => total.linear_combination(1.0, &placed, 1.0),
            });
        }
    }
    flux.expect("D ≥ 1")
}
