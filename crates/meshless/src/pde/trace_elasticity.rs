//! Linear elasticity in the traversing-edge formulation with a discrete trace (thesis §4.3.5,
//! eqs. 4.51–4.56), on the cloud and operators of the scalar one ([`super::trace`]).
//!
//! The displacement gradient (4.51) is `V_i (∇_i u)_{kl} = Σ_{j∈C} (A_ij)_k u_{j,l}` with the
//! compatible gradient of [`TraceOperators`]; each boundary node `b` of owner `i` carries the
//! trace of each component (4.52)–(4.53),
//!
//! `û_b = u_i + (∇_i u)ᵀ (x_b − x_i)`,
//!
//! except in the directions a Dirichlet part prescribes: with the projector `Π_b` onto them —
//! `I` ([`Constraint::Full`]), `P⊥ = n_b ⊗ n_b` ([`Constraint::Normal`], a symmetry plane) or
//! `P∥ = I − n_b ⊗ n_b` ([`Constraint::Tangential`]) — the boundary value is
//!
//! `u_b = Π_b u_D(x_b) + (I − Π_b) û_b`.
//!
//! `û_b` involves the owner's other boundary values, so each owner solves a `D|B(i)|`-square
//! system (the static condensation of [`super::trace`] with `D × D` blocks
//! `δ_{bb'} I − (d_b · A_ib') (I − Π_b)`, `d_b = (x_b − x_i)/V_i`); together this is
//! `u = P u_C̊ + q` (`P` the prolongation of the interior displacements, `q` the lift of the
//! data). Problem (4.54) is then the SPD system on the interior nodes
//!
//! `Pᵀ K P u_C̊ = Σ_{i∈C̊} V_i f(x_i)·v_i + Pᵀ t_Γ − Pᵀ K q`,
//!
//! with `K = Σ_{i∈C̊} V_i ε_i : H : ε_i` (4.55, [`super::elasticity`]'s bulk stiffness on all of
//! `C`) and `t_Γ` holding `|Γ_b| t(x_b, ν_b)` at every boundary node: the prolongation only
//! sees its free directions `(I − Π_b) t`, which are the `Σ_{b∈N⊥} Γ_b g⊥ n_b·v_b +
//! Σ_{b∈N∥} Γ_b g∥·v_b` of (4.54). The Taylor edge stabilisation (4.33) applies to each
//! component with the stiffness `2μ` in place of the diffusivity (digest §(c) \[INF\]).
//!
//! With the corrected gradient (4.47) and an affine displacement, every `∇_i u` is exact, so is
//! every trace, and the discrete equations hold with constant stress: the patch test.
//!
//! The stress of a boundary node is recovered from the interior nodal stresses by a linear MLS
//! fit ([`stress_fields`]); the reaction of a Dirichlet part is the work-conjugate residual of
//! the discrete equations on its prescribed directions ([`reaction`]), the discrete
//! `∫_{∂Ω_D} σ n`, which balances the applied loads exactly.

use super::elasticity::{principal_stresses, rigid_body_modes, ElasticityProblem, Material, Plane};
use super::exact::{ExactDisplacement, Predicate};
use super::nitsche::finite;
use super::point_stress::stress_at_point;
use super::run::{ProblemKind, RunReport, Solution, Timings};
use super::setup::{ConcentrationEstimator, ElasticitySetup, Setup};
use super::sif::SolvedField;
use super::trace::{TraceCloud, TraceOperators, CONDENSATION_TOLERANCE};
use super::weak::{taylor_stabilisation, TaylorParams};
use super::{ErrorNorms, PdeError, PdeResult, SquaredSums, StressFields};
use crate::fracture::SifReport;
use crate::kernel::{Kernel, Weight};
use crate::neighbors::{CellList, NeighborSearch};
use crate::ops::correction::CorrectionError;
use crate::ops::mls::shape_functions;
use crate::ops::Operators;
use crate::progress::{Progress, ProgressSink};
use crate::solve::SystemSolver;
use crate::sparse::{CsrMatrix, VecCsr};
use crate::Point;
use nalgebra::{DMatrix, SMatrix};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The displacement directions a Dirichlet part prescribes (thesis 4.52).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Constraint {
    /// The whole displacement, `u_b = u_D(x_b)`.
    #[default]
    Full,
    /// The normal displacement only, `n_b · u_b = n_b · u_D(x_b)` (a symmetry plane, `P⊥`);
    /// the tangential traction is data.
    Normal,
    /// The tangential displacement only, `P∥ u_b = P∥ u_D(x_b)`; the normal traction is data.
    Tangential,
}

impl Constraint {
    /// The projector `Π` onto the prescribed directions at the unit normal `n`.
    pub fn projector<const D: usize>(self, n: &Point<D>) -> SMatrix<f64, D, D> {
        let normal = n * n.transpose();
        match self {
            Constraint::Full => SMatrix::identity(),
            Constraint::Normal => normal,
            Constraint::Tangential => SMatrix::identity() - normal,
        }
    }
}

/// The linear system (4.54) on the interior displacements and what recovers the full field.
#[derive(Debug, Clone)]
pub struct TraceElasticSystem<const D: usize> {
    /// `Pᵀ K P` plus the stabilisation, `D` unknowns per interior node, interleaved.
    pub matrix: CsrMatrix,
    /// The right-hand side.
    pub rhs: Vec<f64>,
    /// `P` (`D|C| × D|C̊|`): identity on the interior nodes.
    pub prolongation: CsrMatrix,
    /// `q` (`D|C|`): the prescribed part `Π_b u_D(x_b)`, propagated by the condensation.
    pub lift: Vec<f64>,
    /// Whether each boundary node lies on the Dirichlet part.
    pub dirichlet: Vec<bool>,
    /// `Π_b` of each boundary node (zero off the Dirichlet part).
    pub projectors: Vec<SMatrix<f64, D, D>>,
    /// `K` on all of `C` (plus the stabilisation), before condensation.
    pub stiffness: CsrMatrix,
    /// The load on all of `C`: `V_i f(x_i)` at the interior nodes, `|Γ_b| (I − Π_b) t` at the
    /// boundary nodes.
    pub load: Vec<f64>,
}

impl<const D: usize> TraceElasticSystem<D> {
    /// `u = P u_C̊ + q` on all of `C` from the interior displacements.
    pub fn full_field(&self, interior: &[f64]) -> Vec<f64> {
        let mut u = self.prolongation.mul_vec(interior);
        u.iter_mut().zip(&self.lift).for_each(|(u, q)| *u += q);
        u
    }
}

/// One owner's condensed boundary nodes: for each, the `D` rows of `P` over the owner's
/// interior columns (`D` per column, interleaved) and the `D` entries of `q`.
type OwnerBlocks = Vec<(Vec<Vec<f64>>, Vec<f64>)>;

/// Assembles (4.54) for `problem` on `operators` (module doc). The Dirichlet part is where
/// `problem.is_neumann` fails at `x_b`; `problem.constraint` says what it prescribes. With
/// `problem.traction_is_data` (a traction given, not derived from an exact displacement) the
/// traction must vanish in the prescribed directions of the Dirichlet part: there it is a
/// reaction.
///
/// # Errors
/// [`PdeError::InvalidParameter`] for a non-positive `h` or `α`, or `δ < 0`;
/// [`PdeError::NoDirichletNode`] if no boundary node is Dirichlet;
/// [`PdeError::InvalidSetup`] naming `problem.neumann_data` for a traction given on a
/// prescribed direction; [`PdeError::SingularCondensation`] for an owner whose trace system
/// cannot be solved; [`PdeError::NonFiniteDatum`] for data that is not finite at a node.
pub fn assemble_trace_elasticity<const D: usize>(
    operators: &TraceOperators<D>,
    h: f64,
    problem: &ElasticityProblem<'_, D>,
    taylor: &TaylorParams,
) -> PdeResult<TraceElasticSystem<D>> {
    let (constraint, traction_is_data) = (problem.constraint, problem.traction_is_data);
    let material = &problem.material;
    super::weak::check_parameters(h, material.young, taylor)?;
    let cloud = &operators.cloud;
    let (n, points) = (cloud.n_interior, &cloud.points);
    let dirichlet: Vec<bool> = points[n..].iter().map(|x| !(problem.is_neumann)(x)).collect();
    if !dirichlet.contains(&true) {
        return Err(PdeError::NoDirichletNode {
            boundary_nodes: cloud.n_boundary(),
        });
    }
    // Π_b (zero off the Dirichlet part), Π_b u_D(x_b), and |Γ_b| t(x_b, ν_b).
    let mut projectors = vec![SMatrix::<f64, D, D>::zeros(); cloud.n_boundary()];
    let mut prescribed = vec![Point::<D>::zeros(); cloud.n_boundary()];
    let mut tractions = vec![0.0; D * points.len()];
    for (k, x) in points[n..].iter().enumerate() {
        let area = operators.boundary[k].norm();
        let traction = if area > 0.0 {
            let t = (problem.traction)(x, &(operators.boundary[k] / area));
            Point::<D>::from_iterator(
                t.iter()
                    .map(|&c| finite("traction", x, c))
                    .collect::<PdeResult<Vec<_>>>()?,
            )
        } else {
            Point::zeros()
        };
        if dirichlet[k] {
            projectors[k] = constraint.projector(&cloud.normals[k]);
            let u = (problem.dirichlet)(x);
            for l in 0..D {
                finite("prescribed displacement", x, u[l])?;
            }
            prescribed[k] = projectors[k] * u;
            let reaction = projectors[k] * traction;
            if traction_is_data && reaction.norm() > 1e-12 * traction.norm().max(1.0) {
                return Err(PdeError::InvalidSetup {
                    key: "problem.neumann_data".into(),
                    message: format!(
                        "a traction is given on the Dirichlet part at {:?}: its component \
                         {:?} lies in the directions `constrain = {constraint:?}` prescribes, \
                         where the traction is a reaction, not data; make the traction vanish \
                         there or put that part in `neumann`",
                        x.as_slice(),
                        reaction.as_slice()
                    ),
                });
            }
        }
        // Only the free directions load the body; the prescribed ones carry the reaction.
        let free = (SMatrix::<f64, D, D>::identity() - projectors[k]) * traction;
        for l in 0..D {
            tractions[D * (n + k) + l] = area * free[l];
        }
    }
    let (prolongation, lift) = condense(operators, &projectors, &prescribed)?;

    // The bulk stiffness on all of C (rows: the interior nodes), then Pᵀ K P and −Pᵀ K q.
    let gradient: [CsrMatrix; D] = std::array::from_fn(|a| {
        CsrMatrix::from_rows(
            points.len(),
            (0..n)
                .map(|i| {
                    let (columns, values) = operators.gradient.row(i);
                    columns.iter().zip(values).map(|(&c, g)| (c, g[a])).collect()
                })
                .collect(),
        )
    });
    let strain = super::elasticity::StrainOperators::new(&gradient);
    let mut stiffness = strain.stiffness(material, &operators.volumes[..n]);
    if taylor.delta > 0.0 {
        let mut construction_volumes = operators.volumes.clone();
        for (k, &i) in cloud.owners.iter().enumerate() {
            construction_volumes[n + k] = operators.volumes[i];
        }
        let full = Operators::new(
            construction_volumes,
            operators.gradient.clone(),
            VecCsr::zeros(points.len()),
        );
        let s = taylor_stabilisation(&full, points, h, 2.0 * material.mu, taylor);
        stiffness = stiffness.linear_combination(1.0, &s.kron_identity(D), 1.0);
    }
    let ones = vec![1.0; D * points.len()];
    let kp = CsrMatrix::weighted_gram(&stiffness, &ones, &prolongation);
    let matrix = CsrMatrix::weighted_gram(&prolongation, &ones, &kp);

    let mut rhs = vec![0.0; D * n];
    for (i, x) in points[..n].iter().enumerate() {
        let f = (problem.body_force)(x);
        for l in 0..D {
            rhs[D * i + l] = operators.volumes[i] * finite("body force", x, f[l])?;
        }
    }
    let mut load = tractions;
    load[..D * n].copy_from_slice(&rhs);
    let kq = stiffness.mul_vec(&lift);
    let net: Vec<f64> = load.iter().zip(&kq).map(|(f, k)| f - k).collect();
    let rhs = prolongation.transpose_mul_vec(&net);
    Ok(TraceElasticSystem {
        matrix,
        rhs,
        prolongation,
        lift,
        dirichlet,
        projectors,
        stiffness,
        load,
    })
}

/// The Stokes error (4.50) of the elastic trace system, for vector test functions `v = P w`
/// (`w` on the interior nodes, `P` the prolongation with its constrained directions): the
/// defect `r_j = Σ_i A_ij − t_j` of (4.47) acts on `v` as the `D × D` tensor
/// `ℓ(v)_{da} = Σ_j r_{j,d} v_{j,a} = c_{da}·w` with `c_{da} = Pᵀ (r_{·,d} ⊗ e_a)`, so
/// `sup_{‖w‖_{L²(C̊)} = 1} |ℓ(v)|_F = (λ_max(G))^{1/2}`,
/// `G_{(da),(d'a')} = Σ_{k∈C̊} c_{da,k} · c_{d'a',k} / V_k`. With the Dirichlet part on all of
/// `∂C` (`P` vanishes there) it is the scalar [`super::trace::dirichlet_stokes_error`].
pub fn stokes_error<const D: usize>(
    operators: &TraceOperators<D>,
    system: &TraceElasticSystem<D>,
) -> f64 {
    let defect = super::trace::compatibility_defect(operators);
    let c: Vec<Vec<f64>> = (0..D * D)
        .map(|da| {
            let (d, a) = (da / D, da % D);
            let mut tensor = vec![0.0; D * defect.len()];
            for (j, r) in defect.iter().enumerate() {
                tensor[D * j + a] = r[d];
            }
            system.prolongation.transpose_mul_vec(&tensor)
        })
        .collect();
    let volumes = &operators.volumes[..operators.cloud.n_interior];
    let gram = DMatrix::<f64>::from_fn(D * D, D * D, |r, s| {
        volumes
            .iter()
            .enumerate()
            .map(|(k, v)| (0..D).map(|l| c[r][D * k + l] * c[s][D * k + l]).sum::<f64>() / v)
            .sum()
    });
    gram.symmetric_eigenvalues().max().max(0.0).sqrt()
}

/// The prolongation `P` and the lift `q` of the prescribed parts `prescribed` (`Π_b u_D(x_b)`)
/// with the projectors `projectors`, owner by owner ([`condense_owner`]).
fn condense<const D: usize>(
    operators: &TraceOperators<D>,
    projectors: &[SMatrix<f64, D, D>],
    prescribed: &[Point<D>],
) -> PdeResult<(CsrMatrix, Vec<f64>)> {
    let (n, size) = (operators.cloud.n_interior, operators.cloud.points.len());
    let owners: Vec<OwnerBlocks> = (0..n)
        .into_par_iter()
        .map(|i| condense_owner(operators, i, projectors, prescribed))
        .collect::<PdeResult<_>>()?;
    let mut p_rows: Vec<Vec<(u32, f64)>> = (0..D * n).map(|r| vec![(r as u32, 1.0)]).collect();
    p_rows.resize(D * size, Vec::new());
    let mut lift = vec![0.0; D * size];
    for (i, blocks) in owners.iter().enumerate() {
        let (columns, _) = operators.gradient.row(i);
        let split = columns.partition_point(|&c| (c as usize) < n);
        for (&b, (rows, q)) in columns[split..].iter().zip(blocks) {
            for l in 0..D {
                let r = D * b as usize + l;
                lift[r] = q[l];
                p_rows[r] = (0..D * split)
                    .filter(|&c| rows[l][c] != 0.0)
                    .map(|c| ((D * columns[c / D] as usize + c % D) as u32, rows[l][c]))
                    .collect();
            }
        }
    }
    Ok((CsrMatrix::from_rows(D * n, p_rows), lift))
}

/// The static condensation of owner `i` (module doc): with `s_{bc} = d_b · A_ic` (plus 1 for
/// `c = i`), `s_{bb'} = d_b · A_ib'` and `F_b = I − Π_b`, solves
/// `u_b − Σ_{b'} s_{bb'} F_b u_b' = F_b Σ_{c∈C̊} s_{bc} u_c + Π_b u_D(x_b)` for the owner's
/// boundary displacements in terms of its interior neighbours'.
fn condense_owner<const D: usize>(
    operators: &TraceOperators<D>,
    i: usize,
    projectors: &[SMatrix<f64, D, D>],
    prescribed: &[Point<D>],
) -> PdeResult<OwnerBlocks> {
    let cloud = &operators.cloud;
    let n = cloud.n_interior;
    let (columns, a) = operators.gradient.row(i);
    let split = columns.partition_point(|&c| (c as usize) < n);
    let boundary: Vec<usize> = columns[split..].iter().map(|&b| b as usize - n).collect();
    let m = boundary.len();
    if m == 0 {
        return Ok(Vec::new());
    }
    let v = operators.volumes[i];
    let x_i = cloud.points[i];
    let offset = |r: usize| (cloud.points[n + boundary[r]] - x_i) / v;
    let free = |r: usize| SMatrix::<f64, D, D>::identity() - projectors[boundary[r]];
    let mut lhs = DMatrix::<f64>::identity(D * m, D * m);
    let mut rhs = DMatrix::<f64>::zeros(D * m, D * split + 1);
    for r in 0..m {
        let (d, f) = (offset(r), free(r));
        for s in 0..m {
            let block = f * d.dot(&a[split + s]);
            for (k, l) in (0..D).flat_map(|k| (0..D).map(move |l| (k, l))) {
                lhs[(D * r + k, D * s + l)] -= block[(k, l)];
            }
        }
        for c in 0..split {
            let own = if columns[c] as usize == i { 1.0 } else { 0.0 };
            let block = f * (own + d.dot(&a[c]));
            for (k, l) in (0..D).flat_map(|k| (0..D).map(move |l| (k, l))) {
                rhs[(D * r + k, D * c + l)] = block[(k, l)];
            }
        }
        for k in 0..D {
            rhs[(D * r + k, D * split)] = prescribed[boundary[r]][k];
        }
    }
    let singular = lhs.singular_values();
    let (smallest, largest) = (singular.min(), singular.max());
    // Written so that a NaN singular value counts as singular.
    if smallest.is_nan() || smallest <= CONDENSATION_TOLERANCE * largest.max(1.0) {
        return Err(PdeError::SingularCondensation {
            node: i,
            position: x_i.as_slice().to_vec(),
            boundary_nodes: m,
            free_nodes: boundary
                .iter()
                .filter(|&&b| projectors[b] == SMatrix::<f64, D, D>::zeros())
                .count(),
            smallest_singular_value: smallest,
        });
    }
    let solution = lhs.lu().solve(&rhs).expect("a non-singular condensation system");
    Ok((0..m)
        .map(|r| {
            let rows = (0..D)
                .map(|k| (0..D * split).map(|c| solution[(D * r + k, c)]).collect())
                .collect();
            let q = (0..D).map(|k| solution[(D * r + k, D * split)]).collect();
            (rows, q)
        })
        .collect())
}

/// The displacement gradients `(∇_i u)_{kl} = V_i⁻¹ Σ_j (A_ij)_k u_{j,l}` of the full field `u`
/// (`D` values per node of `C`) at the interior nodes.
pub fn displacement_gradients<const D: usize>(
    operators: &TraceOperators<D>,
    u: &[f64],
) -> Vec<SMatrix<f64, D, D>> {
    (0..operators.cloud.n_interior)
        .map(|i| {
            let (columns, a) = operators.gradient.row(i);
            let mut g = SMatrix::<f64, D, D>::zeros();
            for (&j, a_ij) in columns.iter().zip(a) {
                let u_j = Point::<D>::from_column_slice(&u[D * j as usize..D * j as usize + D]);
                g += a_ij * u_j.transpose();
            }
            g / operators.volumes[i]
        })
        .collect()
}

/// The support of the stress recovery at the boundary nodes, in units of `h`: a linear fit
/// from one side of `∂Ω` needs more than the gradient's support (at `1.0 h` the moment matrix
/// of some boundary nodes is singular on the plate with a hole); measured on the plate, `1.5 h`
/// gives the steadiest peak under refinement (README, "The plate with a hole").
pub const RECOVERY_SUPPORT: f64 = 1.5;

/// The stress fields at every node of `C`: `σ_i = σ(∇_i u)` at the interior nodes and, at
/// each boundary node, the linear MLS reconstruction of the interior nodal stresses,
/// `σ_b = Σ_{i∈C̊} φ_i(x_b) σ_i` (kernel weight, support [`RECOVERY_SUPPORT`]` · h`): a
/// least-squares recovery of the stress on `∂Ω`, where the peaks of a stress concentration
/// lie. (The owner's stress sits at `x_i`, up to `h` inside, and misses the peak; the discrete
/// trace (4.42) of the stress field, `σ_i + (x_b − x_i) · ∇_i σ`, reaches it but amplifies the
/// nodal noise: ±0.3 on the plate's `σ_max/σ` from one cloud to the next.)
///
/// # Errors
/// [`PdeError::Data`] for a boundary node whose interior neighbours cannot support a linear
/// fit.
pub fn stress_fields<const D: usize>(
    operators: &TraceOperators<D>,
    material: &Material,
    gradients: &[SMatrix<f64, D, D>],
    h: f64,
    kernel: Kernel,
) -> PdeResult<StressFields<D>> {
    let n = operators.cloud.n_interior;
    let interior = &operators.cloud.points[..n];
    let mut stress: Vec<SMatrix<f64, D, D>> =
        gradients.iter().map(|g| material.stress(g)).collect();
    let radius = RECOVERY_SUPPORT * h;
    let cells = CellList::new(interior, radius)?;
    let recovered: Vec<SMatrix<f64, D, D>> = operators.cloud.points[n..]
        .par_iter()
        .map(|x| {
            let phi = shape_functions(&cells, interior, x, radius, 1, Weight::Regular(kernel))?;
            Ok(phi.nodes.iter().zip(&phi.values).map(|(&j, v)| stress[j] * *v).sum())
        })
        .collect::<crate::Result<_>>()?;
    stress.extend(recovered);
    Ok(StressFields {
        von_mises: stress.iter().map(|s| material.von_mises(s)).collect(),
        principal: stress.iter().map(principal_stresses).collect(),
        stress,
    })
}

/// The reaction of the Dirichlet nodes in `part` (module doc): with the residual
/// `r = K u − F` of the full field `u` on all of `C` and, for each axis `l`, the field
/// `w_l = Q(Π_b e_l)` that the condensation makes of the datum `e_l` on those nodes (zero
/// interior values), `R_l = r · w_l` (`K u = F + R`), the force the supports exert on the
/// body, the discrete `∫ σ n` over the part. Since `Pᵀ r = 0`, `w_l + P e_l = e_l` and
/// `K e_l = 0` (the gradient is consistent, the stabilisation vanishes on constants), the
/// reactions of all the Dirichlet nodes balance the applied loads exactly:
/// `R = −Σ_i V_i f_i − Σ_b |Γ_b| (I − Π_b) t_b`.
///
/// # Errors
/// The condensation's ([`PdeError::SingularCondensation`]; it succeeded in the assembly).
pub fn reaction<const D: usize>(
    operators: &TraceOperators<D>,
    system: &TraceElasticSystem<D>,
    u: &[f64],
    part: &dyn Fn(&Point<D>) -> bool,
) -> PdeResult<Point<D>> {
    let n = operators.cloud.n_interior;
    let residual: Vec<f64> = system
        .stiffness
        .mul_vec(u)
        .iter()
        .zip(&system.load)
        .map(|(k, f)| k - f)
        .collect();
    let mut force = Point::<D>::zeros();
    for l in 0..D {
        let prescribed: Vec<Point<D>> = (0..operators.cloud.n_boundary())
            .map(|k| {
                if system.dirichlet[k] && part(&operators.cloud.points[n + k]) {
                    system.projectors[k] * Point::<D>::from_fn(|a, _| f64::from(a == l))
                } else {
                    Point::zeros()
                }
            })
            .collect();
        let (_, w) = condense(operators, &system.projectors, &prescribed)?;
        force[l] = residual.iter().zip(&w).map(|(r, w)| r * w).sum::<f64>();
    }
    Ok(force)
}

/// The reaction of each part (`None`: the whole Dirichlet part, one vector) by `reaction`,
/// from the points of `∂Ω_D` that carry it (`what` names them in the error).
///
/// # Errors
/// [`PdeError::InvalidSetup`] naming `problem.reaction_parts` for a part that holds none of
/// `points` (its reaction would be a silent zero); `reaction`'s.
pub(super) fn part_reactions<const D: usize>(
    parts: &Option<Vec<(String, Predicate<D>)>>,
    what: &str,
    points: &[Point<D>],
    reaction: impl Fn(&dyn Fn(&Point<D>) -> bool) -> PdeResult<Point<D>>,
) -> PdeResult<Vec<Vec<f64>>> {
    let Some(parts) = parts else {
        return Ok(vec![reaction(&|_| true)?.as_slice().to_vec()]);
    };
    parts
        .iter()
        .map(|(text, part)| {
            if !points.iter().any(|x| part.holds(x)) {
                return Err(PdeError::InvalidSetup {
                    key: "problem.reaction_parts".into(),
                    message: format!("`{text}` holds at no {what} of the Dirichlet part"),
                });
            }
            Ok(reaction(&|x| part.holds(x))?.as_slice().to_vec())
        })
        .collect()
}

/// The L² and discrete H¹ error sums on the interior nodes of the displacement `u` (all of
/// `C`, `D` per node) with gradients `gradients`, against `exact`.
fn error_sums<const D: usize>(
    operators: &TraceOperators<D>,
    u: &[f64],
    gradients: &[SMatrix<f64, D, D>],
    exact: &dyn ExactDisplacement<D>,
) -> (SquaredSums, SquaredSums) {
    let (mut l2, mut h1) = (SquaredSums::default(), SquaredSums::default());
    for (i, x) in operators.cloud.points[..operators.cloud.n_interior]
        .iter()
        .enumerate()
    {
        let v = operators.volumes[i];
        let (e, g) = (exact.displacement(x), exact.gradient(x));
        let u_i = Point::<D>::from_column_slice(&u[D * i..D * i + D]);
        l2 = l2 + SquaredSums::from((v * (e - u_i).norm_squared(), v * e.norm_squared(), v));
        h1 = h1
            + SquaredSums::from((
                v * (g - gradients[i]).norm_squared(),
                v * g.norm_squared(),
                v,
            ));
    }
    (l2, h1)
}

/// The engineering quantities of a trace elasticity run, in its report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MechanicsReport {
    /// The peak `σ₁ / σ_nominal` of `problem.stress_concentration`: the largest over the
    /// nodes of `at`, or at `point` ([`super::point_stress`]); absent without that table.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stress_concentration: Option<f64>,
    /// The reaction `∫ σ n` of each part of `reaction_parts` (without it, one vector for the
    /// whole Dirichlet part; none for `efg-vc`, whose face rule the reaction does not
    /// integrate yet).
    pub reactions: Vec<Vec<f64>>,
    /// The predicates of `problem.reaction_parts`, in the order of `reactions` (absent when
    /// the whole Dirichlet part is one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reaction_parts: Option<Vec<String>>,
    /// The largest principal stress over all nodes.
    pub max_principal_stress: f64,
    /// Where it occurs.
    pub max_principal_at: Vec<f64>,
    /// The stress intensity factor `K/(σ√(πa))` by each estimator of Fig. 4.29 (absent
    /// without `problem.sif`, [`super::sif`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sif: Option<SifReport>,
}

/// `max σ₁` over the nodes of `C` where `at` holds (`None` if none does).
pub fn largest_principal<const D: usize>(
    points: &[Point<D>],
    stress: &StressFields<D>,
    at: &Predicate<D>,
) -> Option<f64> {
    points
        .iter()
        .zip(&stress.principal)
        .filter(|(x, _)| at.holds(x))
        .map(|(_, p)| p[0])
        .reduce(f64::max)
}

/// The exact displacement `u` at `points`, `D` values per point, interleaved.
///
/// # Errors
/// [`PdeError::NonFiniteDatum`] where it is not finite.
pub(super) fn exact_displacements<const D: usize>(
    u: &dyn ExactDisplacement<D>,
    points: &[Point<D>],
) -> PdeResult<Vec<f64>> {
    let mut values = Vec::with_capacity(D * points.len());
    for x in points {
        for c in u.displacement(x).iter() {
            values.push(finite("exact solution", x, *c)?);
        }
    }
    Ok(values)
}

/// The peak `σ₁ / σ_nominal` of `problem.stress_concentration` (`None` without one): the
/// largest nodal principal stress of `stress` at the points `at` holds
/// ([`ConcentrationEstimator::Largest`]), or the largest principal stress at `point` of the
/// least-squares fit ([`stress_at_point`]) of the nodal displacements `displacement` of `nodes`
/// ([`ConcentrationEstimator::Point`], radius in units of `h`).
///
/// # Errors
/// [`stress_at_point`]'s, for a fit its nodes cannot determine.
pub(super) fn stress_concentration<const D: usize>(
    concentration: Option<(ConcentrationEstimator<D>, f64)>,
    (nodes, displacement): (&[Point<D>], &[f64]),
    (stress_points, stress): (&[Point<D>], &StressFields<D>),
    h: f64,
    kernel: Kernel,
    material: &Material,
) -> PdeResult<Option<f64>> {
    let Some((estimator, nominal)) = concentration else {
        return Ok(None);
    };
    let peak = match estimator {
        ConcentrationEstimator::Largest(at) => largest_principal(stress_points, stress, &at),
        ConcentrationEstimator::Point {
            point,
            radius,
            order,
        } => Some(
            principal_stresses(&stress_at_point(
                nodes,
                displacement,
                &point,
                radius * h,
                order,
                kernel,
                material,
            )?)[0],
        ),
    };
    Ok(peak.map(|p| p / nominal))
}

/// The trace formulation of an elasticity set-up: the trace cloud and corrected operators of
/// [`super::trace`], the condensed system (4.54), solve (the rigid-body motions as the near
/// null space), the interior error norms, the stress at every node, the reaction of the
/// Dirichlet part, the stress concentration and the stress intensity factor. The solution holds the interior nodes, then
/// the boundary nodes with their trace displacements.
pub(super) fn run<const D: usize>(
    setup: &Setup,
    elasticity: &ElasticitySetup,
    progress: &dyn ProgressSink,
    engine: &dyn SystemSolver,
    start: Instant,
) -> PdeResult<Solution<D>> {
    progress.report(Progress::Phase("cloud"));
    let (exact, problem) = elasticity.parse::<D>()?;
    let concentration = elasticity.concentration::<D>()?;
    let domain = setup.domain.domain::<D>()?;
    let crack = elasticity.sif.as_ref().map(|s| s.check(&domain)).transpose()?;
    let (cover, h) = super::run::trace_cover(setup, &domain)?;
    let cloud = TraceCloud::new(&cover, &domain, h, NeighborSearch::default())?;
    let cloud_s = start.elapsed().as_secs_f64();

    progress.report(Progress::Phase("operators"));
    let phase = Instant::now();
    let disc = &setup.discretisation;
    let correction = disc.correction_params();
    let operators = TraceOperators::new_with(
        cloud,
        &domain,
        h,
        disc.gradient_kind(),
        disc.kernel,
        correction.as_ref(),
        engine,
    )
    .map_err(|e| match e {
        CorrectionError::Data(e) => PdeError::Data(e),
        CorrectionError::Solve(e) => PdeError::Solve(e),
    })?;
    let operators_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("assembly"));
    let phase = Instant::now();
    let taylor = disc.taylor();
    let system = assemble_trace_elasticity(&operators, h, &problem, &taylor)?;
    let assembly_s = phase.elapsed().as_secs_f64();
    progress.report(Progress::Phase("solve"));
    let phase = Instant::now();
    let n = operators.cloud.n_interior;
    let near_null = rigid_body_modes(&operators.cloud.points[..n]);
    let (interior, solver) = engine.solve(
        &system.matrix,
        &system.rhs,
        &setup.solver.params(D),
        &near_null,
    )?;
    let solve_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("errors"));
    let phase = Instant::now();
    let points = operators.cloud.points.clone();
    let values = system.full_field(&interior);
    let gradients = displacement_gradients(&operators, &values);
    let stress = stress_fields(&operators, &problem.material, &gradients, h, disc.kernel)?;
    let exact_values = exact
        .as_deref()
        .map(|u| exact_displacements(u, &points))
        .transpose()?;
    let errors = exact.as_deref().map(|u| {
        let (l2, h1) = error_sums(&operators, &values, &gradients, u);
        ErrorNorms::from_sums(l2, None, h1)
    });
    let (k_max, max_principal) = stress.largest_principal();
    let material = &problem.material;
    let sif = crack
        .map(|crack| {
            let field = SolvedField {
                points: &points[..n],
                volumes: &operators.volumes[..n],
                gradients: &gradients,
                stress: &stress.stress[..n],
                samples: &points[n..],
                displacement: &values[D * n..],
                h,
            };
            let plane_strain = material.plane == Some(Plane::Strain);
            crack.estimate(&field, material.young, material.poisson, plane_strain)
        })
        .transpose()?;
    let parts = elasticity.reaction_parts::<D>()?;
    let dirichlet_points: Vec<Point<D>> = (0..operators.cloud.n_boundary())
        .filter(|&k| system.dirichlet[k])
        .map(|k| operators.cloud.points[operators.cloud.n_interior + k])
        .collect();
    let mechanics = MechanicsReport {
        stress_concentration: stress_concentration(
            concentration,
            (&points[..n], &values[..D * n]),
            (&points, &stress),
            h,
            disc.kernel,
            material,
        )?,
        reactions: part_reactions(&parts, "Dirichlet node", &dirichlet_points, |part| {
            reaction(&operators, &system, &values, part)
        })?,
        reaction_parts: parts
            .as_ref()
            .map(|p| p.iter().map(|(text, _)| text.clone()).collect()),
        max_principal_stress: max_principal,
        max_principal_at: points[k_max].as_slice().to_vec(),
        sif,
    };
    let stokes = stokes_error(&operators, &system);
    let errors_s = phase.elapsed().as_secs_f64();
    let cloud = &operators.cloud;
    let report = RunReport {
        problem: ProblemKind::Elasticity,
        formulation: disc.formulation,
        dimension: D,
        n_nodes: cloud.n_interior,
        h,
        n_cells: 0,
        nnz: system.matrix.nnz(),
        stabilisation: taylor.delta,
        stokes_error: Some(stokes),
        stokes_error_linear: None,
        n_interior: Some(cloud.n_interior),
        n_boundary_nodes: Some(cloud.n_boundary()),
        errors,
        mean_constraint: None,
        mechanics: Some(mechanics),
        solver,
        timings: Timings {
            cloud_s,
            mesh_s: 0.0,
            shape_functions_s: operators_s,
            assembly_s,
            solve_s,
            errors_s,
            total_s: start.elapsed().as_secs_f64(),
        },
    };
    Ok(Solution {
        report,
        values,
        points,
        exact: exact_values,
        components: D,
        mesh: None,
        reconstruction: Vec::new(),
        exact_cells: None,
        stress: Some(stress),
    })
}
