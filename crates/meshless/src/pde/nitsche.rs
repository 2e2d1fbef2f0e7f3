//! The symmetric Nitsche discretisations of the Poisson problem on a mesh-sampled MLS
//! reconstruction: the nodal operator form (Def. 4.1, assembly §3.2 of the digest) with the
//! classical mesh-integrated SFEM triple, and meshless Galerkin (EFG, §4.2.2) with a cell
//! gradient ([`CellGradientKind`]).
//!
//! Both forms share one boundary representation, the boundary faces `F` of the integration
//! mesh, each assigned to `∂Ω_N` or `∂Ω_D` by its centroid, and one flux operator `F_{F,k}`
//! with `(F u)_F ≈ κ ∇u(x_F) · Γ(F)`:
//! - nodal: `(F u)_F = Σ_i φ_i(x_F) Γ(F) · κ ∇_i u`, `V_i ∇_i u = Σ_k A_ik u_k`, which makes
//!   `Σ_F [F∈D] (F u)_F ⟨v⟩(x_F)` the bilinear form `∮_{∂C_D} (κ∇u) v` of the SFEM operator (2.79)
//!   with the flux in the left slot;
//! - Galerkin: the gradient of the cell `c(F)` owning the face,
//!   `(F u)_F = κ Γ(F) · Σ_k A_{c(F),k} u_k / V(c(F))` (digest §4, option (a): a constant
//!   left field reduces the bilinear form to the linear one, keeping the patch test); or, with
//!   [`GalerkinFlux::NodalReconstruction`], the nodal field of identity (4.23) reconstructed at
//!   `x_F` (same errors to < 1% on the Fig. 4.5 test).
//!
//! The system `K u = b` is, with `Φ_{F,j} = φ_j(x_F)`, `γ = c/h` and `[D]`, `[N]` the face
//! indicators,
//! - `K = K_bulk − Φᵀ[D]F − Fᵀ[D]Φ + γ Φᵀ[D]|Γ|Φ + S`,
//! - nodal bulk (4.27): `K_jk = Σ_i κ A_ij · A_ik / V_i`; Galerkin bulk (4.19):
//!   `K_jk = Σ_c κ A_{c,j} · A_{c,k} / V(c)`;
//! - stabilisation (4.15): `S = (I − Φ_C)ᵀ diag(δ V_i / h²) (I − Φ_C)` with
//!   `(Φ_C)_ij = φ_j(x_i)`; it vanishes on reproduced (affine) fields;
//! - `b = b_s + Φᵀ[N]|Γ| g + γ Φᵀ[D]|Γ| u_D − Fᵀ[D] u_D` (4.24), with the scalar face area
//!   `|Γ(F)|` in the linear forms and `g` evaluated at `x_F` with `n = Γ(F)/|Γ(F)|`;
//! - source: nodal `b_j = V_j s(x_j)`; Galerkin one-point rule `b_j = Σ_c V(c) s(x_c) φ_j(x_c)`.

use super::PoissonProblem;
use super::{PdeError, PdeResult};
use crate::ops::consistent::Consistency;
use crate::ops::sfem::{CellGradientKind, MeshSampling, NodalGradient};
use crate::sparse::{CsrMatrix, GramSum};
use crate::Point;

/// Which discretisation of the Nitsche form to assemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Formulation {
    /// The nodal operator form (Def. 4.1) with classical mesh-integrated SFEM operators.
    NodalSfem,
    /// The nodal operator form with the volume-based mesh-integrated SFEM operators and the
    /// swapped set `(V, A*, Γᵀ)` ([`super::nitsche_vsfem`], §3.7.2, Fig. 4.2 right column).
    NodalVsfem,
    /// Meshless Galerkin with the given cell gradient (§4.2.2).
    Galerkin(CellGradientKind),
    /// Meshless Galerkin on a degree-2 cell rule with variationally consistent gradients
    /// ([`super::consistent`], issue 18; elasticity: [`super::consistent_elasticity`]).
    Consistent(Consistency),
}

/// How the Galerkin formulations evaluate the Nitsche flux `κ ∇u · Γ(F)` on a boundary face
/// (the thesis only says that the bilinear boundary uses take the SFEM operator (2.79), which
/// acts on nodal fields; digest §4 \[FLAG\]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum GalerkinFlux {
    /// The gradient of the cell owning the face, `Σ_k A_{c(F),k} u_k / V(c(F))` (digest §4,
    /// option (a)).
    #[default]
    OwnerCell,
    /// The nodal field of identity (4.23), `V_i ∇_i u = Σ_c φ_i(x_c) Σ_k A_{c,k} u_k`,
    /// reconstructed at the face, `Σ_i φ_i(x_F) ∇_i u`: the SFEM boundary operator (2.79) with
    /// this nodal flux in the left slot (option (b)). For Gauss MLS, `∇_i` is the nodal SFEM
    /// gradient. Both options reduce to the linear form on a constant flux, keeping the patch
    /// test.
    NodalReconstruction,
}

/// Parameters of the Nitsche discretisation.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct NitscheParams {
    /// The formulation.
    pub formulation: Formulation,
    /// `c` in the penalty `γ = c/h` (thesis: 10).
    pub penalty: f64,
    /// `δ` in the bulk stabilisation weights `w_i = δ V_i / h²` (4.15); 0 disables it.
    pub stabilisation: f64,
    /// The Nitsche flux of the Galerkin formulations (ignored by [`Formulation::NodalSfem`]).
    pub galerkin_flux: GalerkinFlux,
}

impl NitscheParams {
    /// The thesis's penalty coefficient `c` of `γ = c/h`.
    pub const DEFAULT_PENALTY: f64 = 10.0;

    /// `formulation` with `c = 10` and no stabilisation.
    pub fn new(formulation: Formulation) -> Self {
        NitscheParams {
            formulation,
            penalty: Self::DEFAULT_PENALTY,
            stabilisation: 0.0,
            galerkin_flux: GalerkinFlux::OwnerCell,
        }
    }

    /// The same with stabilisation coefficient `δ`.
    pub fn with_stabilisation(mut self, delta: f64) -> Self {
        self.stabilisation = delta;
        self
    }
}

/// An assembled linear system with the nodal volumes used.
#[derive(Debug, Clone)]
pub struct LinearSystem<const D: usize> {
    /// `K`, symmetric.
    pub matrix: CsrMatrix,
    /// `b`.
    pub rhs: Vec<f64>,
    /// The SFEM nodal volumes `V_i` (2.77); for the owner-cell EFG form, the positive nodal
    /// weights of [`nodal_weights`] (`V_i` where it is positive).
    pub volumes: Vec<f64>,
    /// The nodal SFEM gradient components `A_ij` (also used by the discrete H¹ norm); factored
    /// for the EFG forms, which need it only for the norms.
    pub nodal_gradient: NodalGradient<D>,
    /// Pure Neumann: the constants are the null space of `K` (`K 1 = 0` by the partition of
    /// unity) and the solve fixes them by the zero mean `Σ_i V_i u_i = 0`
    /// ([`super::run::solve_sampled`]).
    pub floating_constant: bool,
}

/// Assembles the Nitsche system of `problem` on the cloud `points` sampled on `sampling`:
/// bulk, Nitsche boundary terms, stabilisation and right-hand side (module doc).
///
/// # Errors
/// [`PdeError::InvalidParameter`] if `h`, the penalty or the diffusivity is not a positive
/// finite number or `δ < 0`; [`PdeError::SingularUnstabilisedSystem`] if `δ = 0` on a mesh too
/// coarse for the cloud ([`MeshSampling::rank_bound`] below the number of nodes);
/// [`PdeError::NonPositiveVolume`] if a nodal SFEM volume is not positive (for the owner-cell EFG
/// form: if a node has no positive weight, [`nodal_weights`]);
/// [`PdeError::NonFiniteDatum`] if the source or a boundary datum is NaN or infinite where it
/// is evaluated.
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
) -> PdeResult<LinearSystem<D>> {
    assert_eq!(
        points.len(),
        sampling.n_nodes(),
        "one point per sampled node"
    );
    if let Formulation::Consistent(consistency) = params.formulation {
        return super::consistent::assemble(sampling, points, h, problem, params, consistency);
    }
    if params.formulation == Formulation::NodalVsfem {
        return super::nitsche_vsfem::assemble(sampling, points, h, problem, params);
    }
    check_parameters(
        sampling,
        h,
        ("the diffusivity", problem.diffusivity),
        params,
    )?;
    // The owner-cell EFG form uses the nodal volumes only as weights (stabilisation, norms,
    // zero mean), where a positive fallback is sound; the nodal forms divide by them.
    let volumes = match (params.formulation, params.galerkin_flux) {
        (Formulation::Galerkin(_), GalerkinFlux::OwnerCell) => nodal_weights(sampling, points)?,
        _ => nodal_volumes(sampling, points)?,
    };
    // The nodal form's bulk needs the nodal gradient's matrices; the EFG forms keep it factored.
    let nodal_matrices = (params.formulation == Formulation::NodalSfem)
        .then(|| sampling.nodal_gradient_components());
    let faces = Faces::new(sampling, &problem.is_neumann);
    let floating_constant = faces.all_neumann();
    let kappa = problem.diffusivity;
    // The bulk's gradient (rows the integration points) and weights κ/V, the flux and the source.
    let galerkin_gradient;
    let (gradient, bulk_weights, flux, mut rhs) = match params.formulation {
        Formulation::NodalSfem => {
            let nodal = nodal_matrices.as_ref().expect("formed for the nodal form");
            (
                nodal,
                volumes.iter().map(|v| kappa / v).collect::<Vec<f64>>(),
                scalar_flux(sampling, nodal, &nodal_to_face(sampling, &volumes), kappa),
                points
                    .iter()
                    .zip(&volumes)
                    .map(|(x, v)| Ok(v * finite("source", x, (problem.source)(x))?))
                    .collect::<PdeResult<_>>()?,
            )
        }
        Formulation::Galerkin(kind) => {
            galerkin_gradient = sampling.cell_gradient(kind)?;
            (
                &*galerkin_gradient,
                sampling.cell_volumes.iter().map(|v| kappa / v).collect(),
                scalar_flux(
                    sampling,
                    &galerkin_gradient,
                    &cell_to_face(sampling, &volumes, params.galerkin_flux),
                    kappa,
                ),
                galerkin_source(sampling, problem)?,
            )
        }
        Formulation::Consistent(_) => unreachable!("assembled by super::consistent above"),
        Formulation::NodalVsfem => unreachable!("assembled by super::nitsche_vsfem above"),
    };
    let gamma = params.penalty / h;
    let stabilisation = (params.stabilisation > 0.0)
        .then(|| Stabilisation::new(sampling, &volumes, params.stabilisation, h));
    // Nodal bulk (4.27) `Σ_i κ A_ij · A_ik / V_i`, Galerkin bulk (4.19) `Σ_c κ A_{c,j} · A_{c,k}
    // / V(c)`, the Nitsche terms and the stabilisation, in one pass.
    let bulk = gradient
        .iter()
        .fold(GramSum::new(), |sum, g| sum.gram(g, &bulk_weights, g));
    let mut sum = nitsche_terms(
        bulk,
        &sampling.boundary_values,
        &faces.dirichlet(),
        &faces.areas,
        &flux,
        gamma,
    );
    if let Some(s) = &stabilisation {
        sum = s.add_to(sum);
    }
    let matrix = sum.assemble();
    let boundary = boundary_rhs(sampling, &faces, &flux, problem, gamma)?;
    for (b, g) in rhs.iter_mut().zip(&boundary) {
        *b += g;
    }
    Ok(LinearSystem {
        matrix,
        rhs,
        volumes,
        nodal_gradient: nodal_matrices.map_or_else(|| sampling.nodal_gradient(), Into::into),
        floating_constant,
    })
}

/// Checks that `h`, the penalty and the material `modulus` (name, value) are positive, that
/// `δ ≥ 0`, and that an unstabilised system can be regular.
pub(super) fn check_parameters<const D: usize>(
    sampling: &MeshSampling<D>,
    h: f64,
    modulus: (&'static str, f64),
    params: &NitscheParams,
) -> PdeResult<()> {
    check_values(h, modulus, params)?;
    let kind = match params.formulation {
        Formulation::NodalSfem => CellGradientKind::GaussMls,
        Formulation::Galerkin(kind) => kind,
        // Several points per cell: no rank bound is known to be binding.
        Formulation::Consistent(_) => return Ok(()),
        // The node-position derivatives put a diagonal term in A*: no rank bound binds;
        // under-integration shows in the solve instead (super::nitsche_vsfem).
        Formulation::NodalVsfem => return Ok(()),
    };
    let samples = sampling.rank_bound(kind);
    if params.stabilisation == 0.0 && samples < sampling.n_nodes() {
        return Err(PdeError::SingularUnstabilisedSystem {
            unknowns: sampling.n_nodes(),
            samples,
        });
    }
    Ok(())
}

/// Checks that `h`, the penalty and the material `modulus` (name, value) are positive and
/// finite and that `δ ≥ 0`.
pub(super) fn check_values(
    h: f64,
    modulus: (&'static str, f64),
    params: &NitscheParams,
) -> PdeResult<()> {
    for (name, value) in [
        ("h", h),
        ("the penalty coefficient", params.penalty),
        modulus,
    ] {
        if !(value > 0.0 && value.is_finite()) {
            return Err(PdeError::InvalidParameter {
                name,
                range: "positive and finite",
                value,
            });
        }
    }
    if !(params.stabilisation >= 0.0 && params.stabilisation.is_finite()) {
        return Err(PdeError::InvalidParameter {
            name: "the stabilisation δ",
            range: "non-negative and finite",
            value: params.stabilisation,
        });
    }
    Ok(())
}

/// The SFEM nodal volumes (2.77), each checked positive.
///
/// # Errors
/// [`PdeError::NonPositiveVolume`] naming the first node whose volume is not positive.
pub(super) fn nodal_volumes<const D: usize>(
    sampling: &MeshSampling<D>,
    points: &[Point<D>],
) -> PdeResult<Vec<f64>> {
    let volumes = sampling.volumes();
    if let Some(i) = volumes.iter().position(|v| v.is_nan() || *v <= 0.0) {
        return Err(PdeError::NonPositiveVolume {
            node: i,
            position: points[i].as_slice().to_vec(),
            volume: volumes[i],
        });
    }
    Ok(volumes)
}

/// The nodal weights of the owner-cell EFG form (the stabilisation (4.15) `δ ω_i / h²`, the
/// nodal norms and the zero mean): the SFEM volume `ω_i = V_i = Σ_c φ_i(x_c) V(c)` (2.77)
/// where it is positive, else the mass of the shape function on the cells,
/// `ω_i = Σ_c |φ_i(x_c)| V(c)`.
///
/// The stabilisation `Σ_i ω_i (u_i − (Φ_C u)_i)²` is a nodal quadrature of
/// `∫ (u − Π u)²`: any positive weights of the size of a node's share of `Ω` keep it
/// positive semi-definite and vanishing on the reproduced (affine) fields, so the patch test
/// and the consistency of the form do not depend on them; a negative weight would make it
/// indefinite. With narrow supports (about 9 nodes each) and one cell per node, a linear MLS
/// shape function can be mostly negative on the few centroids of its support (`V_i ≤ 0`) at
/// a few nodes, near corners or inside; `Σ_c |φ_i(x_c)| V(c) ≥ |V_i|` is the natural positive
/// measure of the same support (equal to `V_i` when `φ_i ≥ 0` at every centroid). Every
/// cloud with positive SFEM volumes keeps `ω = V` exactly.
///
/// # Errors
/// [`PdeError::NonPositiveVolume`] naming the first node no centroid sees (`ω_i = 0`).
pub(super) fn nodal_weights<const D: usize>(
    sampling: &MeshSampling<D>,
    points: &[Point<D>],
) -> PdeResult<Vec<f64>> {
    let weights = sampling.volumes();
    if weights.iter().all(|v| *v > 0.0) {
        return Ok(weights);
    }
    let mut mass = vec![0.0; sampling.n_nodes()];
    for (c, volume) in sampling.cell_volumes.iter().enumerate() {
        let (nodes, values) = sampling.cell_values.row(c);
        for (&j, phi) in nodes.iter().zip(values) {
            mass[j as usize] += phi.abs() * volume;
        }
    }
    weights_from_sums(weights, &mass, points)
}

/// The nodal weights of [`nodal_weights`] from their two cell sums, `V_i = Σ_c φ_i(x_c) V(c)`
/// (`volumes`) and `Σ_c |φ_i(x_c)| V(c)` (`masses`): `V_i` where positive, else the mass.
/// The sums may come from pieces of the cells ([`super::piece`]).
///
/// # Errors
/// [`PdeError::NonPositiveVolume`] naming the first node no centroid sees.
///
/// # Panics
/// If the lengths differ.
pub fn weights_from_sums<const D: usize>(
    volumes: Vec<f64>,
    masses: &[f64],
    points: &[Point<D>],
) -> PdeResult<Vec<f64>> {
    assert_eq!(volumes.len(), masses.len(), "one mass per volume");
    assert_eq!(volumes.len(), points.len(), "one volume per node");
    let mut weights = volumes;
    for (w, m) in weights.iter_mut().zip(masses) {
        if w.is_nan() || *w <= 0.0 {
            *w = *m;
        }
    }
    if let Some(i) = weights.iter().position(|w| w.is_nan() || *w <= 0.0) {
        return Err(PdeError::NonPositiveVolume {
            node: i,
            position: points[i].as_slice().to_vec(),
            volume: weights[i],
        });
    }
    Ok(weights)
}

/// The boundary faces split into `∂Ω_N` and `∂Ω_D`, with their scalar areas `|Γ(F)|`.
pub(super) struct Faces {
    /// Whether each face is on `∂Ω_N`.
    pub neumann: Vec<bool>,
    /// `|Γ(F)|` for each face.
    pub areas: Vec<f64>,
}

impl Faces {
    /// The faces of `sampling`, assigned to `∂Ω_N` where `is_neumann` holds at the centroid.
    pub fn new<const D: usize>(
        sampling: &MeshSampling<D>,
        is_neumann: &dyn Fn(&Point<D>) -> bool,
    ) -> Self {
        let faces = &sampling.boundary_faces;
        Faces {
            neumann: faces.iter().map(|f| is_neumann(&f.centroid)).collect(),
            areas: faces.iter().map(|f| f.vector_area.norm()).collect(),
        }
    }

    /// No face is Dirichlet: the Neumann part is the whole boundary.
    pub fn all_neumann(&self) -> bool {
        self.neumann.iter().all(|&n| n)
    }

    /// `[D]`: 1 on Dirichlet faces, 0 on Neumann faces.
    pub fn dirichlet(&self) -> Vec<f64> {
        self.neumann.iter().map(|&n| if n { 0.0 } else { 1.0 }).collect()
    }
}

/// The scalar Nitsche flux `(F u)_F = κ Γ(F) · (R G u)_F`, with `G` the gradient (one matrix
/// per component, rows the integration points `p`, `(G u)_p = V_p ∇u(p)`) and `R` the
/// restriction of `V_p ∇u(p)` to `∇u` at the faces ([`nodal_to_face`], [`cell_to_face`]).
fn scalar_flux<const D: usize>(
    sampling: &MeshSampling<D>,
    gradient: &[CsrMatrix; D],
    restriction: &CsrMatrix,
    kappa: f64,
) -> CsrMatrix {
    gradient
        .iter()
        .enumerate()
        .fold(GramSum::new(), |sum, (a, grad)| {
            let along: Vec<f64> = face_components(sampling, a).iter().map(|g| kappa * g).collect();
            sum.product(restriction.scale_rows(&along), grad)
        })
        .assemble()
}

/// `R` of the nodal form, `Φ_F diag(1/V_i)`: `∇u(x_F) = Σ_i φ_i(x_F) ∇_i u`, the SFEM
/// boundary operator (2.79) with the nodal flux in the left slot.
pub(super) fn nodal_to_face<const D: usize>(
    sampling: &MeshSampling<D>,
    volumes: &[f64],
) -> CsrMatrix {
    let reciprocals: Vec<f64> = volumes.iter().map(|v| 1.0 / v).collect();
    sampling
        .boundary_values
        .transpose()
        .scale_rows(&reciprocals)
        .transpose()
}

/// `R` of the EFG fluxes ([`GalerkinFlux`]), from `V(c) ∇u(c)` at the cells to `∇u` at the
/// boundary faces: the owner cell, `R_{F,c(F)} = 1/V(c(F))`, or the nodal field of identity
/// (4.23) reconstructed at the face, `R = Φ_F diag(1/V_i) Φ_Cᵀ`.
pub(super) fn cell_to_face<const D: usize>(
    sampling: &MeshSampling<D>,
    volumes: &[f64],
    flux: GalerkinFlux,
) -> CsrMatrix {
    match flux {
        GalerkinFlux::OwnerCell => {
            let rows = sampling
                .boundary_faces
                .iter()
                .map(|f| vec![(f.cell as u32, 1.0 / sampling.cell_volumes[f.cell])])
                .collect();
            CsrMatrix::from_rows(sampling.n_cells(), rows)
        }
        GalerkinFlux::NodalReconstruction => CsrMatrix::weighted_gram(
            &sampling.boundary_values.transpose(),
            &volumes.iter().map(|v| 1.0 / v).collect::<Vec<f64>>(),
            &sampling.cell_values.transpose(),
        ),
    }
}

/// Galerkin one-point source: `b_j = Σ_c V(c) s(x_c) φ_j(x_c)`.
fn galerkin_source<const D: usize>(
    sampling: &MeshSampling<D>,
    problem: &PoissonProblem<'_, D>,
) -> PdeResult<Vec<f64>> {
    let source: Vec<f64> = sampling
        .cell_centroids
        .iter()
        .zip(&sampling.cell_volumes)
        .map(|(x, v)| Ok(v * finite("source", x, (problem.source)(x))?))
        .collect::<PdeResult<_>>()?;
    Ok(sampling.cell_values.transpose_mul_vec(&source))
}

/// `value` if finite, else [`PdeError::NonFiniteDatum`] naming `datum` and the point.
pub(crate) fn finite<const D: usize>(
    datum: &'static str,
    x: &Point<D>,
    value: f64,
) -> PdeResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PdeError::NonFiniteDatum {
            datum,
            position: x.as_slice().to_vec(),
            value,
        })
    }
}

/// Component `a` of the boundary faces' vector areas `Γ(F)`.
fn face_components<const D: usize>(sampling: &MeshSampling<D>, a: usize) -> Vec<f64> {
    sampling.boundary_faces.iter().map(|f| f.vector_area[a]).collect()
}

/// Adds the Nitsche terms `− Φᵀ[D]F − Fᵀ[D]Φ + γ Φᵀ[D]|Γ|Φ` to `sum` (the bulk), with one row
/// of `Φ` (face values), of `F` (fluxes) and of `[D]` and `|Γ|` per boundary datum: per face
/// for a scalar unknown, per face and component for a vector one.
pub(super) fn nitsche_terms<'a>(
    sum: GramSum<'a>,
    phi_faces: &'a CsrMatrix,
    dirichlet: &[f64],
    areas: &[f64],
    flux: &'a CsrMatrix,
    gamma: f64,
) -> GramSum<'a> {
    let minus: Vec<f64> = dirichlet.iter().map(|d| -d).collect();
    let penalty: Vec<f64> = dirichlet.iter().zip(areas).map(|(d, s)| gamma * d * s).collect();
    sum.gram(phi_faces, &minus, flux)
        .gram(flux, &minus, phi_faces)
        .gram(phi_faces, &penalty, phi_faces)
}

/// The stabilisation (4.15) `S = (I − Φ_C)ᵀ diag(δ V_i / h²) (I − Φ_C)`, kept as its factors
/// so that it is assembled with the other terms.
pub(super) struct Stabilisation {
    /// `I − Φ_C`, `(Φ_C)_ij = φ_j(x_i)`.
    defect: CsrMatrix,
    /// `δ V_i / h²`.
    weights: Vec<f64>,
}

impl Stabilisation {
    /// `S` of the nodes of `sampling` with volumes `V_i`.
    pub fn new<const D: usize>(
        sampling: &MeshSampling<D>,
        volumes: &[f64],
        delta: f64,
        h: f64,
    ) -> Self {
        let identity = CsrMatrix::diagonal(&vec![1.0; sampling.n_nodes()]);
        Stabilisation {
            defect: identity.linear_combination(1.0, &sampling.node_values, -1.0),
            weights: volumes.iter().map(|v| delta * v / (h * h)).collect(),
        }
    }

    /// `S ⊗ I_d`, acting on `d`-component fields stored node by node:
    /// `(Δ ⊗ I)ᵀ (W ⊗ I) (Δ ⊗ I) = (Δᵀ W Δ) ⊗ I`.
    pub fn kron_identity(self, d: usize) -> Self {
        Stabilisation {
            defect: self.defect.kron_identity(d),
            weights: self.weights.iter().flat_map(|&w| std::iter::repeat_n(w, d)).collect(),
        }
    }

    /// `sum + S`.
    pub fn add_to<'a>(&'a self, sum: GramSum<'a>) -> GramSum<'a> {
        sum.gram(&self.defect, &self.weights, &self.defect)
    }
}

/// The boundary part of `b`: `Φᵀ[N]|Γ| g + γ Φᵀ[D]|Γ| u_D − Fᵀ[D] u_D` (4.24).
fn boundary_rhs<const D: usize>(
    sampling: &MeshSampling<D>,
    faces: &Faces,
    flux: &CsrMatrix,
    problem: &PoissonProblem<'_, D>,
    gamma: f64,
) -> PdeResult<Vec<f64>> {
    let n_faces = sampling.boundary_faces.len();
    let mut face_data = vec![0.0; n_faces];
    let mut dirichlet_values = vec![0.0; n_faces];
    for (k, f) in sampling.boundary_faces.iter().enumerate() {
        let area = faces.areas[k];
        if faces.neumann[k] {
            let normal = f.vector_area / area;
            let g = (problem.neumann)(&f.centroid, &normal);
            face_data[k] = area * finite("Neumann datum", &f.centroid, g)?;
        } else {
            let u_d = finite(
                "Dirichlet datum",
                &f.centroid,
                (problem.dirichlet)(&f.centroid),
            )?;
            face_data[k] = gamma * area * u_d;
            dirichlet_values[k] = u_d;
        }
    }
    Ok(boundary_terms(
        &sampling.boundary_values,
        flux,
        &face_data,
        &dirichlet_values,
    ))
}

/// `Φᵀ d − Fᵀ u_D`: the boundary part of `b` from the face data `d` (`|Γ| g` on Neumann rows,
/// `γ |Γ| u_D` on Dirichlet rows) and the Dirichlet values `u_D` (0 on Neumann rows).
pub(super) fn boundary_terms(
    phi_faces: &CsrMatrix,
    flux: &CsrMatrix,
    face_data: &[f64],
    dirichlet_values: &[f64],
) -> Vec<f64> {
    let boundary = phi_faces.transpose_mul_vec(face_data);
    let transposed = flux.transpose_mul_vec(dirichlet_values);
    boundary.iter().zip(&transposed).map(|(g, t)| g - t).collect()
}
