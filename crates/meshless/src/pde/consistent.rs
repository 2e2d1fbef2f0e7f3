//! EFG Nitsche for Poisson with variationally consistent cell gradients of order 1
//! ([`crate::ops::consistent`]): with quadratic MLS it passes the quadratic patch test and
//! converges at third order in L² (issue 18; the order-1 analogue of Gauss-MLS, eq. 4.20).
//!
//! With cell points `x_q` (weights `w_q`), boundary face points `x_e` (weights `w_e`, outward
//! normals `n_e`, from [`crate::mesh::cell_rules`]) and the corrected gradients `∇̃φ_j`, the
//! symmetric Nitsche system `K u = b` (4.19, 4.24) is
//! - `K_ij = Σ_q w_q κ ∇̃φ_i·∇̃φ_j − Σ_{e∈D} w_e [φ_i (F φ_j) + (F φ_i) φ_j] + γ Σ_{e∈D} w_e φ_i φ_j`,
//!   with the flux `(F φ_j)(x_e) = κ ∇̃φ_j(x_e)·n_e` of the owner cell's correction and
//!   `γ = c/h`;
//! - `b_i = Σ_q w_q s(x_q) φ_i(x_q) + Σ_{e∈N} w_e g φ_i + Σ_{e∈D} w_e u_D (γ φ_i − F φ_i)`,
//!
//! plus the stabilisation (4.15) if `δ > 0`. Every term uses the points of the correction, so
//! a quadratic `u` (constant source) satisfies the discrete equations exactly: `∇̃u = ∇u`, and
//! the identity of the correction turns `Σ_q w_q ∇̃φ_i·∇u` into the source and boundary terms.
//! The report's cloud norms weigh node `i` by the positive Shepard volume `V_i` of
//! [`crate::ops::consistent::ConsistentSampling::volumes`] and take the MLS gradient at the
//! node, `∇_i u = Σ_j ∇φ_j(x_i) u_j`, exact on quadratics (the Gauss-MLS nodal gradient of
//! the other formulations is exact on affine fields only).
//!
//! The Nitsche penalty: on Halton clouds with quadratic MLS (Wendland C², ~30 neighbours) the
//! thesis's `c = 10` and `c = 40` leave `K` indefinite at some sizes (non-monotone errors);
//! `c = 200` and `c = 400` agree to 1 % at every size measured, so `efg-vc` defaults to
//! `c = 200` (README, "Third order").

use super::nitsche::{
    boundary_terms, check_parameters, finite, nitsche_terms, Faces, LinearSystem, NitscheParams,
    Stabilisation,
};
use super::{PdeError, PdeResult, PoissonProblem};
use crate::ops::consistent::{Consistency, ConsistentSampling};
use crate::ops::sfem::MeshSampling;
use crate::sparse::{CsrMatrix, GramSum};
use crate::Point;

/// Assembles the system of the module doc with the correction `consistency`.
///
/// # Errors
/// [`PdeError::InvalidSetup`] if `sampling` was built without
/// [`MeshSampling::with_consistent`]; the parameter checks of [`super::nitsche::assemble`];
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
    problem: &PoissonProblem<'_, D>,
    params: &NitscheParams,
    consistency: Consistency,
) -> PdeResult<LinearSystem<D>> {
    assert_eq!(
        points.len(),
        sampling.n_nodes(),
        "one point per sampled node"
    );
    let quadrature = cell_points(sampling)?;
    check_parameters(
        sampling,
        h,
        ("the diffusivity", problem.diffusivity),
        params,
    )?;
    let gradients = quadrature.corrected(consistency)?;
    let kappa = problem.diffusivity;
    let weights = &quadrature.rules.weights;
    let volumes = positive_volumes(quadrature, points)?;
    let nodal_gradient: [CsrMatrix; D] =
        std::array::from_fn(|a| quadrature.node_gradients[a].scale_rows(&volumes));
    let kappa_weights: Vec<f64> = weights.iter().map(|w| kappa * w).collect();
    let bulk = gradients
        .cells
        .iter()
        .fold(GramSum::new(), |sum, g| sum.gram(g, &kappa_weights, g));

    let faces = Faces::new(sampling, &problem.is_neumann);
    let boundary = quadrature.boundary_points();
    let phi = quadrature.boundary_values();
    let areas: Vec<f64> = boundary.iter().map(|(_, _, n)| n.norm()).collect();
    let dirichlet: Vec<f64> = boundary
        .iter()
        .map(|(k, _, _)| if faces.neumann[*k] { 0.0 } else { 1.0 })
        .collect();
    // F_{e,j} = κ w_e n_e · ∇̃φ_j(x_e).
    let flux = (0..D)
        .map(|a| {
            let along: Vec<f64> = boundary.iter().map(|(_, _, n)| kappa * n[a]).collect();
            gradients.boundary[a].scale_rows(&along)
        })
        .reduce(|total, m| total.linear_combination(1.0, &m, 1.0))
        .expect("D ≥ 1");
    let gamma = params.penalty / h;
    let stabilisation = (params.stabilisation > 0.0)
        .then(|| Stabilisation::new(sampling, &volumes, params.stabilisation, h));
    let mut sum = nitsche_terms(bulk, &phi, &dirichlet, &areas, &flux, gamma);
    if let Some(s) = &stabilisation {
        sum = s.add_to(sum);
    }
    let matrix = sum.assemble();

    let source: Vec<f64> = quadrature
        .rules
        .points
        .iter()
        .zip(weights)
        .map(|(x, w)| Ok(w * finite("source", x, (problem.source)(x))?))
        .collect::<PdeResult<_>>()?;
    let mut rhs = quadrature.values.transpose_mul_vec(&source);
    let mut face_data = vec![0.0; boundary.len()];
    let mut dirichlet_values = vec![0.0; boundary.len()];
    for (e, (k, x, n)) in boundary.iter().enumerate() {
        if faces.neumann[*k] {
            let g = (problem.neumann)(x, &(n / areas[e]));
            face_data[e] = areas[e] * finite("Neumann datum", x, g)?;
        } else {
            let u_d = finite("Dirichlet datum", x, (problem.dirichlet)(x))?;
            face_data[e] = gamma * areas[e] * u_d;
            dirichlet_values[e] = u_d;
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
        floating_constant: faces.all_neumann(),
    })
}

/// The shape functions of `sampling` at the points of the consistent cell rule.
///
/// # Errors
/// [`PdeError::InvalidSetup`] if `sampling` was built without
/// [`MeshSampling::with_consistent`].
pub(super) fn cell_points<const D: usize>(
    sampling: &MeshSampling<D>,
) -> PdeResult<&ConsistentSampling<D>> {
    sampling.consistent.as_deref().ok_or_else(|| PdeError::InvalidSetup {
        key: "discretisation.formulation".into(),
        message: "the consistent formulation needs the shape functions at its cell points \
                  (MeshSampling::with_consistent)"
            .into(),
    })
}

/// The Shepard volumes of `quadrature`, each checked positive.
///
/// # Errors
/// [`PdeError::NonPositiveVolume`] naming the first node whose volume is not positive.
pub(super) fn positive_volumes<const D: usize>(
    quadrature: &ConsistentSampling<D>,
    points: &[Point<D>],
) -> PdeResult<Vec<f64>> {
    let volumes = quadrature.volumes.clone();
    if let Some(i) = volumes.iter().position(|v| v.is_nan() || *v <= 0.0) {
        return Err(PdeError::NonPositiveVolume {
            node: i,
            position: points[i].as_slice().to_vec(),
            volume: volumes[i],
        });
    }
    Ok(volumes)
}
