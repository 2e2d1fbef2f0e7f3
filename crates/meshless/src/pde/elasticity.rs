//! Linear elasticity `−∇·σ(u) = f` in `Ω`, `u = u_D` on `∂Ω_D`, `σ(u) n = t` on `∂Ω_N`, with
//! `σ = λ tr(ε) I + 2μ ε`, `ε = (∇u + ∇uᵀ)/2` (thesis §4.1.3, eqs. 4.6–4.9 and 4.55–4.56),
//! discretised by the symmetric Nitsche method on the mesh-sampled MLS reconstruction of
//! [`super::nitsche`] — the same formulations, faces, penalty and stabilisation, applied to a
//! displacement with `D` unknowns per node stored node by node (`u_{D j + l}` is component
//! `l` of node `j`).
//!
//! With a gradient `G_k` (rows: integration points `p` of volume `V_p`, the cells for EFG and
//! the nodes for the nodal form), `(∇u)_{kl}(p) = ∂_k u_l = Σ_j (G_k)_{pj} u_{j,l} / V_p`
//! (4.51). Writing `B^{kl}` for `G_k` acting on component `l`, `E^{kl} = (B^{kl} + B^{lk})/2`
//! and `Div = Σ_k B^{kk}`:
//! - bulk (4.9): `K = Σ_p V_p ε_p : H : ε_p = Σ_{kl} E^{klᵀ} diag(2μ/V) E^{kl} + Divᵀ diag(λ/V) Div`;
//! - stress: `σ_{kl}(p) = (S^{kl} u)_p / V_p` with `S^{kl} = λ δ_{kl} Div + 2μ E^{kl}`;
//! - Nitsche flux, one row per face and component: `(F u)_{F,l} = Σ_k Γ_k(F) (R S^{kl} u)_F`,
//!   `σ Γ(F)` at the face, where `R` takes `V_p σ_p` to the face: the owner cell
//!   (`R_{F,c(F)} = 1/V(c(F))`), or the nodal reconstruction `Φ_F diag(1/V_i) Φ_C^ᵀ` (EFG
//!   with [`super::GalerkinFlux::NodalReconstruction`]), or `Φ_F diag(1/V_i)` (nodal form);
//! - `K + (−ΦᵀΠF − FᵀΠΦ + γ ΦᵀΠ|Γ|Φ)` with `Φ = Φ_F ⊗ I_D`, `Π` block-diagonal with the
//!   projector `Π_F` of each face onto the directions `∂Ω_D` prescribes ([`Constraint`]: `I`,
//!   `P⊥ = n⊗n` on a symmetry plane, or `P∥ = I − n⊗n`; 0 on `∂Ω_N`), and the penalty
//!   `γ = c (λ + 2μ)/h`: the Poisson one `c/h` scaled by the P-wave modulus, the largest
//!   eigenvalue of `H` on symmetric tensors, as coercivity needs (digest §(c) \[INF\]);
//! - stabilisation (4.15) on each component with weights `δ 2μ V_i / h²` (digest §(c)
//!   \[INF\]: the thesis gives only the Poisson scaling);
//! - `b = b_f + Φᵀ|Γ|(I − Π) t + γ ΦᵀΠ|Γ| u_D − FᵀΠ u_D`, the body force by the one-point rule
//!   at the cell centroids (EFG) or `V_j f(x_j)` (nodal form): on `∂Ω_D` the traction loads
//!   the free directions only (the tangential traction of a symmetry plane, usually 0), the
//!   prescribed ones carry the reaction.
//!
//! With a partial `Π` the symmetric Nitsche form (4.8) is that of `Π u = Π u_D`, `(I − Π) σ n =
//! (I − Π) t` on `∂Ω_D`: an exact solution satisfies it (consistency), and an affine field is
//! reproduced by the linearly consistent gradients (the patch test).

use super::exact::ExactDisplacement;
use super::nitsche::{
    boundary_terms, cell_to_face, check_parameters, finite, nitsche_terms, nodal_to_face,
    nodal_volumes, Faces, Stabilisation,
};
use super::trace_elasticity::Constraint;
use super::{Formulation, LinearSystem, NitscheParams, PdeError, PdeResult, PointPredicate};
use crate::ops::sfem::MeshSampling;
use crate::sparse::{CsrMatrix, GramSum};
use crate::Point;
use nalgebra::{Matrix3, SMatrix};
use serde::{Deserialize, Serialize};

/// A vector field `f(x)` of problem data.
pub type VectorField<'a, const D: usize> = Box<dyn Fn(&Point<D>) -> Point<D> + Sync + 'a>;
/// A boundary traction `t(x, n)` given the outward unit normal `n`.
pub type TractionField<'a, const D: usize> =
    Box<dyn Fn(&Point<D>, &Point<D>) -> Point<D> + Sync + 'a>;

/// The 2-D reduction of the 3-D law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Plane {
    /// Plane stress `σ_zz = 0`, the thesis's 2-D law (4.56): `λ = Yν/((1+ν)(1−ν))`.
    #[default]
    Stress,
    /// Plane strain `ε_zz = 0`: `λ = Yν/((1+ν)(1−2ν))`, `σ_zz = ν (σ_xx + σ_yy)`.
    Strain,
}

/// An isotropic linear elastic material: Young's modulus `Y`, Poisson's ratio `ν` and the Lamé
/// coefficients of the law in its dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Young's modulus `Y > 0`.
    pub young: f64,
    /// Poisson's ratio `ν ∈ (−1, 1/2)`.
    pub poisson: f64,
    /// `λ` of the law `σ = λ tr(ε) I + 2μ ε` (4.56).
    pub lambda: f64,
    /// The shear modulus `μ = Y/(2(1+ν))`.
    pub mu: f64,
    /// The 2-D reduction (`None` in 3-D).
    pub plane: Option<Plane>,
}

impl Material {
    /// The material of `young` and `poisson` in `dimension` (2 or 3); `plane` is used in 2-D
    /// only. (4.56): `λ = Yν/((1+ν)(1−(d−1)ν))` with `d = 2` for plane stress and `d = 3` for
    /// plane strain and 3-D; `μ = Y/(2(1+ν))`.
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] naming `problem.young` unless `Y` is positive and finite, or
    /// `problem.poisson` unless `−1 < ν < 1/2` (the range where `H` is positive definite).
    pub fn new(young: f64, poisson: f64, dimension: usize, plane: Plane) -> PdeResult<Self> {
        if !(young > 0.0 && young.is_finite()) {
            return Err(PdeError::InvalidSetup {
                key: "problem.young".into(),
                message: format!("Young's modulus must be a positive number, got {young}"),
            });
        }
        if !(poisson > -1.0 && poisson < 0.5) {
            return Err(PdeError::InvalidSetup {
                key: "problem.poisson".into(),
                message: format!(
                    "Poisson's ratio must lie in (−1, 0.5) for a stable material, got {poisson}"
                ),
            });
        }
        let plane = (dimension == 2).then_some(plane);
        let d = match plane {
            Some(Plane::Stress) => 2.0,
            _ => 3.0,
        };
        Ok(Material {
            young,
            poisson,
            lambda: young * poisson / ((1.0 + poisson) * (1.0 - (d - 1.0) * poisson)),
            mu: young / (2.0 * (1.0 + poisson)),
            plane,
        })
    }

    /// `σ = λ tr(ε) I + 2μ ε` of the displacement gradient `g` (`g_kl = ∂_k u_l`).
    pub fn stress<const D: usize>(&self, g: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
        let strain = (g + g.transpose()) * 0.5;
        SMatrix::identity() * (self.lambda * strain.trace()) + strain * (2.0 * self.mu)
    }

    /// The body force `f = −∇·σ(u)` of a displacement with component Hessians `h`
    /// (`h[l]_{km} = ∂_k ∂_m u_l`): `f_l = −((λ + μ) ∂_l ∇·u + μ Δu_l)`.
    pub fn body_force<const D: usize>(&self, h: &[SMatrix<f64, D, D>; D]) -> Point<D> {
        Point::from_fn(|l, _| {
            let grad_div: f64 = (0..D).map(|m| h[m][(l, m)]).sum();
            -((self.lambda + self.mu) * grad_div + self.mu * h[l].trace())
        })
    }

    /// The stress as a 3-D tensor: itself in 3-D, with `σ_zz = 0` (plane stress) or
    /// `σ_zz = ν (σ_xx + σ_yy)` (plane strain) in 2-D.
    fn stress_3d<const D: usize>(&self, sigma: &SMatrix<f64, D, D>) -> Matrix3<f64> {
        let mut full = Matrix3::zeros();
        full.view_mut((0, 0), (D, D)).copy_from(sigma);
        if self.plane == Some(Plane::Strain) {
            full[(2, 2)] = self.poisson * sigma.trace();
        }
        full
    }

    /// The von Mises stress `(3/2 s:s)^{1/2}` of the deviator `s` of the 3-D stress.
    pub fn von_mises<const D: usize>(&self, sigma: &SMatrix<f64, D, D>) -> f64 {
        let full = self.stress_3d(sigma);
        let deviator = full - Matrix3::identity() * (full.trace() / 3.0);
        (1.5 * deviator.norm_squared()).sqrt()
    }
}

/// The principal stresses of `sigma` (its eigenvalues), largest first.
pub fn principal_stresses<const D: usize>(sigma: &SMatrix<f64, D, D>) -> Point<D> {
    // A dynamic copy: nalgebra's fixed-size eigensolver is not generic over `D`.
    let dynamic = nalgebra::DMatrix::from_column_slice(D, D, sigma.as_slice());
    let mut values: Vec<f64> = dynamic.symmetric_eigenvalues().iter().copied().collect();
    values.sort_by(|a, b| b.total_cmp(a));
    Point::from_fn(|a, _| values[a])
}

/// The infinitesimal rigid-body motions of the cloud, interleaved: the `D` translations `e_l`
/// and the `D(D−1)/2` rotations `u_a = −(x − x̄)_b`, `u_b = (x − x̄)_a` (`a < b`) about the
/// centroid `x̄` — the kernel of the bulk stiffness, the near null space AMG needs.
pub fn rigid_body_modes<const D: usize>(points: &[Point<D>]) -> Vec<Vec<f64>> {
    let centroid = points.iter().sum::<Point<D>>() / points.len().max(1) as f64;
    let mut modes: Vec<Vec<f64>> = (0..D)
        .map(|l| (0..D * points.len()).map(|r| f64::from(r % D == l)).collect())
        .collect();
    for a in 0..D {
        for b in a + 1..D {
            let mut mode = vec![0.0; D * points.len()];
            for (i, x) in points.iter().enumerate() {
                mode[D * i + a] = -(x[b] - centroid[b]);
                mode[D * i + b] = x[a] - centroid[a];
            }
            modes.push(mode);
        }
    }
    modes
}

/// Data of `−∇·σ(u) = f` in `Ω`, `u = u_D` on `∂Ω_D`, `σ(u) n = t` on `∂Ω_N` (4.6).
pub struct ElasticityProblem<'a, const D: usize> {
    /// The material.
    pub material: Material,
    /// The body force `f(x)`.
    pub body_force: VectorField<'a, D>,
    /// The prescribed displacement `u_D(x)`.
    pub dirichlet: VectorField<'a, D>,
    /// The traction `t(x, n)` at `x` with outward unit normal `n`.
    pub traction: TractionField<'a, D>,
    /// Whether a boundary point (a face centroid) belongs to `∂Ω_N`; the rest is `∂Ω_D`.
    pub is_neumann: PointPredicate<'a, D>,
    /// What `∂Ω_D` prescribes: the whole displacement, or its normal or tangential part (the
    /// other part of the traction is then data, `(I − Π) t`).
    pub constraint: Constraint,
    /// Whether `traction` is given data (not derived from an exact displacement): it must then
    /// vanish in the prescribed directions of `∂Ω_D`, where the traction is a reaction.
    pub traction_is_data: bool,
}

impl<'a, const D: usize> ElasticityProblem<'a, D> {
    /// The problem whose solution is `exact`: `f = −∇·σ(u)`, `u_D = u`, `t = σ(u) n`.
    pub fn manufactured(
        exact: &'a dyn ExactDisplacement<D>,
        material: Material,
        is_neumann: impl Fn(&Point<D>) -> bool + Sync + 'a,
    ) -> Self {
        ElasticityProblem {
            material,
            body_force: Box::new(move |x| material.body_force(&exact.hessians(x))),
            dirichlet: Box::new(move |x| exact.displacement(x)),
            traction: Box::new(move |x, n| material.stress(&exact.gradient(x)) * n),
            is_neumann: Box::new(is_neumann),
            constraint: Constraint::Full,
            traction_is_data: false,
        }
    }

    /// The same problem with `∂Ω_D` prescribing only the directions of `constraint`.
    pub fn with_constraint(mut self, constraint: Constraint) -> Self {
        self.constraint = constraint;
        self
    }
}

/// Assembles the Nitsche system of `problem` on the cloud `points` sampled on `sampling`
/// (module doc); the unknowns are interleaved, `D` per node.
///
/// # Errors
/// As [`super::assemble`], with Young's modulus in place of the diffusivity;
/// [`PdeError::InvalidSetup`] naming `problem.neumann_data` for a traction given on a
/// prescribed direction of `∂Ω_D`.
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
) -> PdeResult<LinearSystem<D>> {
    if let Formulation::Consistent(consistency) = params.formulation {
        return super::consistent_elasticity::assemble(
            sampling,
            points,
            h,
            problem,
            params,
            consistency,
        );
    }
    let parts = NitscheParts::new(sampling, points, h, problem, params)?;
    let material = &problem.material;
    let bulk = parts
        .strain
        .stiffness_terms(GramSum::new(), material, &parts.point_volumes);
    let ones = vec![1.0; parts.phi_prescribed.n_rows()];
    let areas: Vec<f64> = parts
        .faces
        .areas
        .iter()
        .flat_map(|&a| std::iter::repeat_n(a, D))
        .collect();
    let stabilisation = (params.stabilisation > 0.0).then(|| {
        let delta = params.stabilisation * 2.0 * material.mu;
        Stabilisation::new(sampling, &parts.volumes, delta, h).kron_identity(D)
    });
    let mut sum = nitsche_terms(
        bulk,
        &parts.phi_prescribed,
        &ones,
        &areas,
        &parts.flux_prescribed,
        parts.gamma,
    );
    if let Some(s) = &stabilisation {
        sum = s.add_to(sum);
    }
    let matrix = sum.assemble();

    let boundary = boundary_terms(
        &parts.phi_prescribed,
        &parts.flux_prescribed,
        &parts.data.penalty,
        &parts.data.prescribed,
    );
    let traction = parts.phi_faces.transpose_mul_vec(&parts.data.traction);
    let mut rhs = parts.body_force;
    for ((b, g), t) in rhs.iter_mut().zip(&boundary).zip(&traction) {
        *b += g + t;
    }
    Ok(LinearSystem {
        matrix,
        rhs,
        volumes: parts.volumes,
        nodal_gradient: parts.nodal_gradient.into(),
        // A pure-traction problem is refused ([`PdeError::PureTraction`]).
        floating_constant: false,
    })
}

/// The force each face of `∂Ω_D` exerts on the body, `R_F = Π_F (σ_h Γ(F) − γ |Γ_F| (u_h −
/// u_D)(x_F))` — the Nitsche traction on the prescribed directions, with its centroid `x_F`:
/// the discrete `∫_F σ n` on those directions. Testing the discrete equations with a rigid-body
/// motion `v` (reproduced by the linearly consistent shape functions, of zero discrete strain,
/// annihilated by the stabilisation) gives the global equilibrium
/// `Σ_F R_F · v(x_F) + Σ_c V_c f(x_c) · v(x_c) + Σ_F |Γ_F| (I − Π_F) t_F · v(x_F) = 0`,
/// force and moment, to the solver's accuracy.
///
/// # Errors
/// As [`assemble`].
///
/// # Panics
/// If `points.len()` differs from the number of nodes of `sampling` or `u` does not hold `D`
/// values per node.
#[track_caller]
pub fn face_reactions<const D: usize>(
    sampling: &MeshSampling<D>,
    points: &[Point<D>],
    h: f64,
    problem: &ElasticityProblem<'_, D>,
    params: &NitscheParams,
    u: &[f64],
) -> PdeResult<Vec<(Point<D>, Point<D>)>> {
    assert_eq!(u.len(), D * points.len(), "{D} values per node");
    let parts = NitscheParts::new(sampling, points, h, problem, params)?;
    let flux = parts.flux_prescribed.mul_vec(u);
    let values = parts.phi_prescribed.mul_vec(u);
    Ok(sampling
        .boundary_faces
        .iter()
        .enumerate()
        .filter(|(k, _)| !parts.faces.neumann[*k])
        .map(|(k, f)| {
            let force = Point::<D>::from_fn(|l, _| {
                let r = D * k + l;
                flux[r]
                    - parts.gamma * parts.faces.areas[k] * (values[r] - parts.data.prescribed[r])
            });
            (f.centroid, force)
        })
        .collect())
}

/// The pieces of the Nitsche system (module doc) that the assembly and the reactions share.
struct NitscheParts<const D: usize> {
    volumes: Vec<f64>,
    nodal_gradient: [CsrMatrix; D],
    faces: Faces,
    strain: StrainOperators<D>,
    /// `V_p` of the integration points.
    point_volumes: Vec<f64>,
    /// `Φ = Φ_F ⊗ I_D`.
    phi_faces: CsrMatrix,
    /// `ΠΦ`.
    phi_prescribed: CsrMatrix,
    /// `ΠF`.
    flux_prescribed: CsrMatrix,
    data: FaceData<D>,
    gamma: f64,
    /// `b_f`.
    body_force: Vec<f64>,
}

impl<const D: usize> NitscheParts<D> {
    #[track_caller]
    fn new(
        sampling: &MeshSampling<D>,
        points: &[Point<D>],
        h: f64,
        problem: &ElasticityProblem<'_, D>,
        params: &NitscheParams,
    ) -> PdeResult<Self> {
        assert_eq!(
            points.len(),
            sampling.n_nodes(),
            "one point per sampled node"
        );
        let material = &problem.material;
        check_parameters(sampling, h, ("Young's modulus", material.young), params)?;
        let volumes = nodal_volumes(sampling, points)?;
        let nodal_gradient = sampling.nodal_gradient_components();
        let faces = Faces::new(sampling, &problem.is_neumann);
        if faces.all_neumann() {
            return Err(PdeError::PureTraction {
                faces: faces.neumann.len(),
            });
        }
        let (gradient, point_volumes, restriction, body_force) = match params.formulation {
            Formulation::NodalSfem => (
                nodal_gradient.clone(),
                volumes.clone(),
                nodal_to_face(sampling, &volumes),
                nodal_body_force(points, &volumes, problem)?,
            ),
            Formulation::Galerkin(kind) => (
                sampling.cell_gradient(kind)?.into_owned(),
                sampling.cell_volumes.clone(),
                cell_to_face(sampling, &volumes, params.galerkin_flux),
                galerkin_body_force(sampling, problem)?,
            ),
            Formulation::Consistent(_) => {
                unreachable!("assembled by super::consistent_elasticity")
            }
            Formulation::NodalVsfem => {
                return Err(PdeError::InvalidSetup {
                    key: "discretisation.formulation".into(),
                    message: "`nodal-vsfem` is implemented for the Poisson problem only".into(),
                })
            }
        };
        let strain = StrainOperators::new(&gradient);
        let flux = strain.traction(material, &restriction, sampling);
        let gamma = params.penalty * (material.lambda + 2.0 * material.mu) / h;
        let phi_faces = sampling.boundary_values.kron_identity(D);
        let data = face_data(sampling, &faces, problem, gamma)?;
        // ΠΦ and ΠF: the Nitsche terms act on the prescribed directions only (ΠᵀΠ = Π).
        let projector = block_diagonal(&data.projectors);
        let ones = vec![1.0; projector.n_rows()];
        Ok(NitscheParts {
            phi_prescribed: CsrMatrix::weighted_gram(&projector, &ones, &phi_faces),
            flux_prescribed: CsrMatrix::weighted_gram(&projector, &ones, &flux),
            volumes,
            nodal_gradient,
            faces,
            strain,
            point_volumes,
            phi_faces,
            data,
            gamma,
            body_force,
        })
    }
}

/// The strain operators `E^{kl}` and the divergence `Div` of a gradient `G_k` acting on an
/// interleaved displacement (module doc).
pub(crate) struct StrainOperators<const D: usize> {
    /// `E^{kl}`, row-major in `(k, l)`.
    strain: Vec<CsrMatrix>,
    /// `Div = Σ_k B^{kk}`.
    divergence: CsrMatrix,
}

impl<const D: usize> StrainOperators<D> {
    pub(crate) fn new(gradient: &[CsrMatrix; D]) -> Self {
        // B^{kl}: ∂_k of component l.
        let b = |k: usize, l: usize| gradient[k].on_component(D, l);
        let strain = (0..D * D)
            .map(|kl| {
                let (k, l) = (kl / D, kl % D);
                b(k, l).linear_combination(0.5, &b(l, k), 0.5)
            })
            .collect();
        let divergence = (1..D).fold(b(0, 0), |div, k| div.linear_combination(1.0, &b(k, k), 1.0));
        StrainOperators { strain, divergence }
    }

    /// `Σ_{kl} E^{klᵀ} diag(2μ/V) E^{kl} + Divᵀ diag(λ/V) Div`.
    pub(crate) fn stiffness(&self, material: &Material, volumes: &[f64]) -> CsrMatrix {
        self.stiffness_terms(GramSum::new(), material, volumes).assemble()
    }

    /// `sum` plus the terms of [`StrainOperators::stiffness`], to be assembled in one pass
    /// with the Nitsche terms.
    pub(crate) fn stiffness_terms<'a>(
        &'a self,
        sum: GramSum<'a>,
        material: &Material,
        volumes: &[f64],
    ) -> GramSum<'a> {
        let shear: Vec<f64> = volumes.iter().map(|v| 2.0 * material.mu / v).collect();
        let dilatation: Vec<f64> = volumes.iter().map(|v| material.lambda / v).collect();
        self.strain.iter().fold(sum, |sum, e| sum.gram(e, &shear, e)).gram(
            &self.divergence,
            &dilatation,
            &self.divergence,
        )
    }

    /// `S^{kl} = λ δ_{kl} Div + 2μ E^{kl}`.
    pub(crate) fn stress(&self, material: &Material, k: usize, l: usize) -> CsrMatrix {
        let strain = &self.strain[k * D + l];
        let shear = strain.scale_rows(&vec![2.0 * material.mu; strain.n_rows()]);
        if k == l {
            shear.linear_combination(1.0, &self.divergence, material.lambda)
        } else {
            shear
        }
    }

    /// The flux `F`, row `D F + l` = `(σ Γ(F))_l = Σ_k Γ_k(F) (R S^{kl} u)_F`.
    fn traction(
        &self,
        material: &Material,
        restriction: &CsrMatrix,
        sampling: &MeshSampling<D>,
    ) -> CsrMatrix {
        let restriction_t = restriction.transpose();
        let ones = vec![1.0; restriction.n_cols()];
        let mut flux: Option<CsrMatrix> = None;
        for l in 0..D {
            for k in 0..D {
                let along: Vec<f64> =
                    sampling.boundary_faces.iter().map(|f| f.vector_area[k]).collect();
                let at_faces =
                    CsrMatrix::weighted_gram(&restriction_t, &ones, &self.stress(material, k, l))
                        .scale_rows(&along);
                // Rows F → D F + l.
                let placed = at_faces.transpose().on_component(D, l).transpose();
                flux = Some(match flux {
                    None => placed,
                    Some(total) => total.linear_combination(1.0, &placed, 1.0),
                });
            }
        }
        flux.expect("D ≥ 1")
    }
}

/// Nodal body force `b_{j,l} = V_j f_l(x_j)`.
fn nodal_body_force<const D: usize>(
    points: &[Point<D>],
    volumes: &[f64],
    problem: &ElasticityProblem<'_, D>,
) -> PdeResult<Vec<f64>> {
    let mut b = Vec::with_capacity(D * points.len());
    for (x, v) in points.iter().zip(volumes) {
        let f = (problem.body_force)(x);
        for l in 0..D {
            b.push(v * finite("body force", x, f[l])?);
        }
    }
    Ok(b)
}

/// Galerkin one-point body force `b_{j,l} = Σ_c V(c) f_l(x_c) φ_j(x_c)`.
fn galerkin_body_force<const D: usize>(
    sampling: &MeshSampling<D>,
    problem: &ElasticityProblem<'_, D>,
) -> PdeResult<Vec<f64>> {
    let weighted = nodal_body_force(&sampling.cell_centroids, &sampling.cell_volumes, problem)?;
    Ok(sampling.cell_values.kron_identity(D).transpose_mul_vec(&weighted))
}

/// The boundary data of the faces, `D` rows per face.
struct FaceData<const D: usize> {
    /// `|Γ| t` on `∂Ω_N`, `|Γ| (I − Π) t` on `∂Ω_D`: the traction where it is data.
    traction: Vec<f64>,
    /// `γ |Γ| Π u_D` on `∂Ω_D`, 0 on `∂Ω_N`.
    penalty: Vec<f64>,
    /// `Π u_D` on `∂Ω_D`, 0 on `∂Ω_N`.
    prescribed: Vec<f64>,
    /// `Π` of each face: the projector of [`Constraint`] at its normal on `∂Ω_D`, 0 on `∂Ω_N`.
    projectors: Vec<SMatrix<f64, D, D>>,
}

/// The face data of `problem` (module doc), with the traction given as data refused where it
/// has a component in a prescribed direction.
fn face_data<const D: usize>(
    sampling: &MeshSampling<D>,
    faces: &Faces,
    problem: &ElasticityProblem<'_, D>,
    gamma: f64,
) -> PdeResult<FaceData<D>> {
    let n = sampling.boundary_faces.len();
    let mut data = FaceData {
        traction: vec![0.0; D * n],
        penalty: vec![0.0; D * n],
        prescribed: vec![0.0; D * n],
        projectors: vec![SMatrix::zeros(); n],
    };
    for (k, f) in sampling.boundary_faces.iter().enumerate() {
        let area = faces.areas[k];
        let normal = f.vector_area / area;
        let neumann = faces.neumann[k];
        // A derived traction is not evaluated where the whole displacement is prescribed.
        let traction =
            if neumann || problem.traction_is_data || problem.constraint != Constraint::Full {
                let t = (problem.traction)(&f.centroid, &normal);
                Point::<D>::from_iterator(
                    t.iter()
                        .map(|&c| finite("traction", &f.centroid, c))
                        .collect::<PdeResult<Vec<_>>>()?,
                )
            } else {
                Point::zeros()
            };
        let free = if neumann {
            traction
        } else {
            let projector = problem.constraint.projector(&normal);
            let reaction = projector * traction;
            if problem.traction_is_data && reaction.norm() > 1e-12 * traction.norm().max(1.0) {
                return Err(PdeError::InvalidSetup {
                    key: "problem.neumann_data".into(),
                    message: format!(
                        "a traction is given on the Dirichlet part at {:?}: its component {:?} \
                         lies in the directions `constrain = {:?}` prescribes, where the \
                         traction is a reaction, not data; make the traction vanish there or \
                         put that part in `neumann`",
                        f.centroid.as_slice(),
                        reaction.as_slice(),
                        problem.constraint
                    ),
                });
            }
            let u = (problem.dirichlet)(&f.centroid);
            for l in 0..D {
                finite("prescribed displacement", &f.centroid, u[l])?;
            }
            let prescribed = projector * u;
            for l in 0..D {
                data.penalty[D * k + l] = gamma * area * prescribed[l];
                data.prescribed[D * k + l] = prescribed[l];
            }
            data.projectors[k] = projector;
            traction - reaction
        };
        for l in 0..D {
            data.traction[D * k + l] = area * free[l];
        }
    }
    Ok(data)
}

/// The block-diagonal matrix of the `D × D` blocks `blocks`.
fn block_diagonal<const D: usize>(blocks: &[SMatrix<f64, D, D>]) -> CsrMatrix {
    let rows = blocks
        .iter()
        .enumerate()
        .flat_map(|(k, block)| {
            (0..D).map(move |a| {
                (0..D)
                    .filter(|&b| block[(a, b)] != 0.0)
                    .map(|b| ((D * k + b) as u32, block[(a, b)]))
                    .collect()
            })
        })
        .collect();
    CsrMatrix::from_rows(D * blocks.len(), rows)
}

/// The stress at the nodes and the quantities an engineer reads from it.
#[derive(Debug, Clone, PartialEq)]
pub struct StressFields<const D: usize> {
    /// `σ_i = σ(∇_i u)` with the nodal SFEM gradient `∇_i u = V_i⁻¹ Σ_j A_ij u_j`.
    pub stress: Vec<SMatrix<f64, D, D>>,
    /// The von Mises stress of `σ_i` ([`Material::von_mises`]).
    pub von_mises: Vec<f64>,
    /// The principal stresses of `σ_i`, largest first.
    pub principal: Vec<Point<D>>,
}

impl<const D: usize> StressFields<D> {
    /// The node of the largest first principal stress and that stress (the first node on a
    /// tie; `(0, −∞)` without nodes).
    pub fn largest_principal(&self) -> (usize, f64) {
        self.principal.iter().map(|p| p[0]).enumerate().fold(
            (0, f64::NEG_INFINITY),
            |best, (k, p)| if p > best.1 { (k, p) } else { best },
        )
    }

    /// The stress fields of the interleaved displacement `u` with the nodal gradient and
    /// volumes of `system`.
    ///
    /// # Panics
    /// If `u` does not hold `D` values per node of `system`.
    #[track_caller]
    pub fn at_nodes(material: &Material, system: &LinearSystem<D>, u: &[f64]) -> Self {
        let n = system.volumes.len();
        assert_eq!(u.len(), D * n, "{D} values per node");
        // derivatives[k * D + l][i] = V_i ∂_k u_l at node i.
        let derivatives: Vec<Vec<f64>> = (0..D * D)
            .map(|kl| {
                let component: Vec<f64> = u.iter().skip(kl % D).step_by(D).copied().collect();
                system.nodal_gradient.mul_vec(kl / D, &component)
            })
            .collect();
        let stress: Vec<SMatrix<f64, D, D>> = (0..n)
            .map(|i| {
                let g = SMatrix::from_fn(|k, l| derivatives[k * D + l][i] / system.volumes[i]);
                material.stress(&g)
            })
            .collect();
        StressFields {
            von_mises: stress.iter().map(|s| material.von_mises(s)).collect(),
            principal: stress.iter().map(principal_stresses).collect(),
            stress,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lame_coefficients_follow_eq_4_56() {
        let plane_stress = Material::new(1.0, 0.25, 2, Plane::Stress).unwrap();
        assert!((plane_stress.lambda - 0.25 / (1.25 * 0.75)).abs() < 1e-15);
        assert!((plane_stress.mu - 0.4).abs() < 1e-15);
        let solid = Material::new(1.0, 0.25, 3, Plane::Stress).unwrap();
        assert_eq!(solid.plane, None);
        assert!((solid.lambda - 0.25 / (1.25 * 0.5)).abs() < 1e-15);
        let strain = Material::new(1.0, 0.25, 2, Plane::Strain).unwrap();
        assert_eq!(strain.lambda, solid.lambda);
    }

    #[test]
    fn stress_invariants_of_simple_states() {
        let m = Material::new(2.0, 0.3, 3, Plane::Stress).unwrap();
        // Uniaxial stress σ e_x⊗e_x: von Mises σ, principal (σ, 0, 0).
        let sigma = SMatrix::<f64, 3, 3>::from_diagonal(&Point::<3>::new(5.0, 0.0, 0.0));
        assert!((m.von_mises(&sigma) - 5.0).abs() < 1e-12);
        assert_eq!(principal_stresses(&sigma), Point::<3>::new(5.0, 0.0, 0.0));
        // Pure shear τ: von Mises √3 τ, principal ±τ.
        let shear = SMatrix::<f64, 2, 2>::new(0.0, 2.0, 2.0, 0.0);
        let plane = Material::new(2.0, 0.3, 2, Plane::Stress).unwrap();
        assert!((plane.von_mises(&shear) - 2.0 * 3f64.sqrt()).abs() < 1e-12);
        let p = principal_stresses(&shear);
        assert!((p[0] - 2.0).abs() < 1e-12 && (p[1] + 2.0).abs() < 1e-12);
        // Plane strain adds σ_zz = ν(σ_xx + σ_yy): equibiaxial σ gives |σ − σ_zz|.
        let strain = Material::new(2.0, 0.3, 2, Plane::Strain).unwrap();
        let biaxial = SMatrix::<f64, 2, 2>::identity();
        assert!((strain.von_mises(&biaxial) - 0.4).abs() < 1e-12);
    }

    #[test]
    fn the_body_force_is_minus_the_divergence_of_the_stress() {
        use crate::pde::exact::DisplacementExpression;
        let m = Material::new(3.0, 0.2, 2, Plane::Stress).unwrap();
        let u =
            DisplacementExpression::<2>::parse(&["x^2*y".into(), "sin(x) + y^3".into()]).unwrap();
        let x = Point::<2>::new(0.4, -0.3);
        let eps = 1e-5;
        let divergence: Point<2> = (0..2)
            .map(|k| {
                let e = Point::<2>::from_fn(|a, _| if a == k { eps } else { 0.0 });
                let ds = (m.stress(&u.gradient(&(x + e))) - m.stress(&u.gradient(&(x - e))))
                    / (2.0 * eps);
                ds.row(k).transpose()
            })
            .sum();
        assert!((m.body_force(&u.hessians(&x)) + divergence).norm() < 1e-7);
    }

    #[test]
    fn bad_materials_name_their_key() {
        let key = |r: PdeResult<Material>| match r {
            Err(PdeError::InvalidSetup { key, .. }) => key,
            other => panic!("expected an error, got {other:?}"),
        };
        assert_eq!(
            key(Material::new(0.0, 0.3, 2, Plane::Stress)),
            "problem.young"
        );
        assert_eq!(
            key(Material::new(f64::NAN, 0.3, 2, Plane::Stress)),
            "problem.young"
        );
        assert_eq!(
            key(Material::new(1.0, 0.5, 3, Plane::Stress)),
            "problem.poisson"
        );
        assert_eq!(
            key(Material::new(1.0, -1.0, 2, Plane::Strain)),
            "problem.poisson"
        );
    }
}
