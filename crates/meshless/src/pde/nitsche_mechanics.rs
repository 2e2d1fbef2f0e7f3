//! The engineering quantities of a Nitsche elasticity run ([`super::elasticity`], thesis
//! §4.1.3), in the report the trace formulation writes ([`MechanicsReport`]): the reaction of
//! the Dirichlet part, the largest principal stress, the stress concentration of
//! `[problem.stress_concentration]` (read off the displacement `u_h(x_i)` at the nodes, as the
//! trace formulation reads its nodal displacements) and, with `[problem.sif]`, the stress
//! intensity factor of a crack tip on a symmetry plane (§4.4, [`super::sif`]).
//!
//! The theta integral (4.60) is evaluated with the formulation's own quadrature: the cells of
//! EFG, `Σ_c V_c [σ_ij u_{i,k} θ_{k,j} − ½ σ_ij ε_ij θ_{k,k}](x_c)` with the cell gradient
//! `∇u(c) = V_c⁻¹ (G u)_c` of the bulk term (4.19), or the nodes of the nodal form with the SFEM
//! gradient (4.27). The displacement extrapolation (4.59) reads the MLS reconstruction
//! `u_h(x_b) = Σ_j φ_j(x_b) u_j` at the nodes of the boundary row on the crack face (the MLS
//! shape functions do not interpolate, so the nodal unknowns are not the displacement there).

use super::elasticity::{face_reactions, ElasticityProblem, Plane, StressFields};
use super::nitsche::{Formulation, NitscheParams};
use super::run::{Discretisation, SampledSolution};
use super::setup::{ElasticitySetup, Setup};
use super::sif::SolvedField;
use super::trace_elasticity::{part_reactions, stress_concentration, MechanicsReport};
use super::PdeResult;
use crate::Point;
use nalgebra::SMatrix;

/// The mechanics of the solved Nitsche run `solved` of `problem` on `disc` (module doc), with
/// the nodal stress fields `stress`.
///
/// # Errors
/// A `[problem.sif]` that does not fit the domain ([`super::sif::SifSetup::check`]), too few
/// crack-face samples for an extrapolation, and [`face_reactions`]'s.
pub(super) fn mechanics<const D: usize>(
    setup: &Setup,
    elasticity: &ElasticitySetup,
    problem: &ElasticityProblem<'_, D>,
    disc: &Discretisation<D>,
    solved: &SampledSolution<D>,
    stress: &StressFields<D>,
) -> PdeResult<MechanicsReport> {
    let params: NitscheParams = setup.discretisation.nitsche();
    let domain = setup.domain.domain::<D>()?;
    let crack = elasticity.sif.as_ref().map(|s| s.check(&domain)).transpose()?;
    let concentration = elasticity.concentration::<D>()?;
    let u = &solved.values;
    let sampling = &disc.sampling;
    let material = &problem.material;

    // efg-vc evaluates its Nitsche flux at the face points of its own rule, which
    // `face_reactions` does not see: no reaction is reported for it (yet).
    let parts = elasticity.reaction_parts::<D>()?;
    let reactions = if matches!(params.formulation, Formulation::Consistent(_)) {
        Vec::new()
    } else {
        let faces = face_reactions(sampling, &disc.points, disc.h, problem, &params, u)?;
        let centroids: Vec<Point<D>> = faces.iter().map(|(x, _)| *x).collect();
        part_reactions(&parts, "face centroid", &centroids, |part| {
            Ok(faces.iter().filter(|(x, _)| part(x)).map(|(_, force)| force).sum())
        })?
    };
    let (k_max, max_principal) = stress.largest_principal();

    // The displacement at the nodes, `u_h(x_i) = Σ_j φ_j(x_i) u_j` (the MLS shape functions do
    // not interpolate: the unknowns are not the nodal displacements).
    let displacement = sampling.node_values.kron_identity(D).mul_vec(u);
    let stress_concentration = stress_concentration(
        concentration,
        (&disc.points, &displacement),
        (&disc.points, stress),
        disc.h,
        setup.discretisation.kernel,
        material,
    )?;
    let sif = crack
        .map(|crack| {
            // The quadrature of the bulk term: the cells (EFG) or the nodes (nodal form).
            let (points, volumes, gradient) = match params.formulation {
                Formulation::Galerkin(kind) => (
                    sampling.cell_centroids.clone(),
                    sampling.cell_volumes.clone(),
                    sampling.cell_gradient(kind)?.into_owned(),
                ),
                _ => (
                    disc.points.clone(),
                    solved.system.volumes.clone(),
                    solved.system.nodal_gradient.assembled(),
                ),
            };
            let gradients = displacement_gradients(&gradient, &volumes, u);
            let stresses: Vec<SMatrix<f64, D, D>> =
                gradients.iter().map(|g| material.stress(g)).collect();
            let field = SolvedField {
                points: &points,
                volumes: &volumes,
                gradients: &gradients,
                stress: &stresses,
                samples: &disc.points,
                displacement: &displacement,
                h: disc.h,
            };
            let plane_strain = material.plane == Some(Plane::Strain);
            crack.estimate(&field, material.young, material.poisson, plane_strain)
        })
        .transpose()?;
    Ok(MechanicsReport {
        stress_concentration,
        reactions,
        reaction_parts: parts.map(|p| p.into_iter().map(|(text, _)| text).collect()),
        max_principal_stress: max_principal,
        max_principal_at: disc.points[k_max].as_slice().to_vec(),
        sif,
    })
}

/// `∇u(x_p) = V_p⁻¹ (G u)_p` (`(∇u)_{kl} = ∂_k u_l`) of the interleaved displacement `u` at the
/// rows `p` of the gradient `G_k`.
fn displacement_gradients<const D: usize>(
    gradient: &[crate::sparse::CsrMatrix; D],
    volumes: &[f64],
    u: &[f64],
) -> Vec<SMatrix<f64, D, D>> {
    // derivatives[k * D + l][p] = V_p ∂_k u_l.
    let derivatives: Vec<Vec<f64>> = (0..D * D)
        .map(|kl| {
            let component: Vec<f64> = u.iter().skip(kl % D).step_by(D).copied().collect();
            gradient[kl / D].mul_vec(&component)
        })
        .collect();
    (0..volumes.len())
        .map(|p| SMatrix::from_fn(|k, l| derivatives[k * D + l][p] / volumes[p]))
        .collect()
}
