//! Linear elasticity in the classical weak form with boundary nodes (thesis Def. 4.3,
//! §4.3.1–4.3.2, with the elasticity of §4.1.3): on the cloud, nodal operators `(V, Γ, A)` and
//! boundary row of [`super::weak`], find the displacement `u` with `u_i = u_D(x_i)` on the
//! Dirichlet nodes and, for every component of every free node `i`,
//!
//! `Σ_j K_ij u_j = V_i f(x_i) + [i ∈ ∂C_N] |γ_i| t(x_i, γ_i/|γ_i|)`, `γ_i = Σ_j Γ_ij`,
//!
//! with the stiffness (4.55) `K = Σ_k V_k ε_k : H : ε_k` over all nodes `k` and the nodal
//! gradient `V_k (∇_k u)_{ab} = Σ_j (A_kj)_a u_{j,b}`, plus the Taylor edge stabilisation
//! (4.33) per component with the stiffness `2μ` in place of the diffusivity (as the trace
//! formulation, [`super::trace_elasticity`]). The Dirichlet rows and columns are eliminated
//! (every component: a symmetry plane is the trace and Nitsche formulations' `constrain`),
//! which keeps `K` symmetric positive definite. With a linearly consistent, compatible gradient
//! (`Σ_k A_ki = Σ_k Γ_ki`, the least-norm correction) an affine displacement satisfies every
//! row exactly, component by component as in Prop. 4.2: the patch test.
//!
//! The reaction of a Dirichlet part is the residual `K u − F` of its rows before the
//! elimination, the force the supports exert: since `K` annihilates the translations, the
//! reactions of all the Dirichlet nodes balance the applied loads exactly.

use super::elasticity::{rigid_body_modes, ElasticityProblem, StrainOperators, StressFields};
use super::nitsche::{finite, LinearSystem};
use super::norms::displacement_error_norms;
use super::run::{ProblemKind, RunReport, Solution, Timings};
use super::setup::{ElasticitySetup, Setup};
use super::trace_elasticity::{
    exact_displacements, part_reactions, stress_concentration, MechanicsReport,
};
use super::weak::{
    check_parameters, dirichlet_nodes, eliminate, taylor_stabilisation, TaylorParams,
};
use super::PdeResult;
use crate::cloud::{BoundaryNodes, PointCloud};
use crate::ops::pipeline::OperatorsReport;
use crate::ops::sfem::components;
use crate::ops::Operators;
use crate::progress::{Progress, ProgressSink};
use crate::solve::SystemSolver;
use crate::sparse::CsrMatrix;
use crate::Point;
use std::time::Instant;

/// The weak-form elasticity system and what the reactions need.
#[derive(Debug, Clone)]
pub struct WeakElasticSystem<const D: usize> {
    /// The eliminated system (`D` unknowns per node, interleaved), the volumes and the nodal
    /// gradient.
    pub system: LinearSystem<D>,
    /// `K` before the elimination.
    pub stiffness: CsrMatrix,
    /// `F`: `V_i f(x_i)` at every node plus the traction of the Neumann nodes.
    pub load: Vec<f64>,
    /// Whether each node is a Dirichlet node.
    pub dirichlet: Vec<bool>,
}

/// Assembles the weak form of `problem` on `operators` (module doc).
///
/// # Errors
/// [`PdeError::InvalidParameter`](super::PdeError::InvalidParameter) for a bad `h` or Taylor
/// parameter, [`PdeError::NonPositiveVolume`](super::PdeError::NonPositiveVolume),
/// [`PdeError::NoDirichletNode`](super::PdeError::NoDirichletNode), and
/// [`PdeError::NonFiniteDatum`](super::PdeError::NonFiniteDatum) for data that is not finite
/// at a node.
///
/// # Panics
/// If `points` does not hold one point per node of `operators`.
pub fn assemble_weak_elasticity<const D: usize>(
    operators: &Operators<D>,
    points: &[Point<D>],
    boundary: &BoundaryNodes<D>,
    h: f64,
    problem: &ElasticityProblem<'_, D>,
    taylor: &TaylorParams,
) -> PdeResult<WeakElasticSystem<D>> {
    assert_eq!(points.len(), operators.n_nodes(), "one point per node");
    let material = &problem.material;
    check_parameters(h, material.young, taylor)?;
    let volumes = &operators.volumes;
    let dirichlet = dirichlet_nodes(volumes, points, boundary, &problem.is_neumann)?;
    let gradient = components(&operators.gradient);
    let mut stiffness = StrainOperators::new(&gradient).stiffness(material, volumes);
    if taylor.delta > 0.0 {
        let s = taylor_stabilisation(operators, points, h, 2.0 * material.mu, taylor);
        stiffness = stiffness.linear_combination(1.0, &s.kron_identity(D), 1.0);
    }

    let mut load = vec![0.0; D * points.len()];
    for (i, x) in points.iter().enumerate() {
        let f = (problem.body_force)(x);
        for l in 0..D {
            load[D * i + l] = volumes[i] * finite("body force", x, f[l])?;
        }
    }
    let flux = operators.boundary.row_sums();
    let mut lift = vec![0.0; D * points.len()];
    for &i in &boundary.indices {
        let x = &points[i];
        if dirichlet[i] {
            let u = (problem.dirichlet)(x);
            for l in 0..D {
                lift[D * i + l] = finite("prescribed displacement", x, u[l])?;
            }
        } else {
            let area = flux[i].norm();
            if area > 0.0 {
                let t = (problem.traction)(x, &(flux[i] / area));
                for l in 0..D {
                    load[D * i + l] += area * finite("traction", x, t[l])?;
                }
            }
        }
    }
    let fixed: Vec<bool> = dirichlet.iter().flat_map(|&d| std::iter::repeat_n(d, D)).collect();
    let lifted = stiffness.mul_vec(&lift);
    let rhs: Vec<f64> = (0..load.len())
        .map(|r| {
            if fixed[r] {
                lift[r]
            } else {
                load[r] - lifted[r]
            }
        })
        .collect();
    Ok(WeakElasticSystem {
        system: LinearSystem {
            matrix: eliminate(&stiffness, &fixed),
            rhs,
            volumes: volumes.clone(),
            nodal_gradient: gradient.into(),
            floating_constant: false,
        },
        stiffness,
        load,
        dirichlet,
    })
}

/// The reaction `Σ_{i ∈ part} (K u − F)_i` of the Dirichlet nodes where `part` holds.
fn reaction<const D: usize>(
    system: &WeakElasticSystem<D>,
    points: &[Point<D>],
    residual: &[f64],
    part: &dyn Fn(&Point<D>) -> bool,
) -> Point<D> {
    let mut force = Point::<D>::zeros();
    for (i, x) in points.iter().enumerate() {
        if system.dirichlet[i] && part(x) {
            force += Point::<D>::from_column_slice(&residual[D * i..D * i + D]);
        }
    }
    force
}

/// Solves the elasticity set-up `elasticity` of `setup` on the weak-form cloud and operators
/// built by [`super::run`] (`cloud_s`, `operators_s`: their wall seconds): assembly, solve
/// (the rigid-body motions as the near null space), the cloud error norms, the stress at
/// every node and the mechanics of [`MechanicsReport`] (reactions, stress concentration, the
/// largest principal stress).
#[allow(clippy::too_many_arguments)]
pub(super) fn run<const D: usize>(
    setup: &Setup,
    elasticity: &ElasticitySetup,
    cloud: PointCloud<D>,
    operators: &Operators<D>,
    operators_report: &OperatorsReport,
    [cloud_s, operators_s]: [f64; 2],
    progress: &dyn ProgressSink,
    engine: &dyn SystemSolver,
    start: Instant,
) -> PdeResult<Solution<D>> {
    let (exact, problem) = elasticity.parse::<D>()?;
    let concentration = elasticity.concentration::<D>()?;
    let parts = elasticity.reaction_parts::<D>()?;
    let disc = &setup.discretisation;
    let h = operators_report.h;
    progress.report(Progress::Phase("assembly"));
    let phase = Instant::now();
    let taylor = disc.taylor();
    let weak = assemble_weak_elasticity(
        operators,
        &cloud.points,
        &cloud.boundary,
        h,
        &problem,
        &taylor,
    )?;
    let assembly_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("solve"));
    let phase = Instant::now();
    let near_null = rigid_body_modes(&cloud.points);
    let (values, solver) = engine.solve(
        &weak.system.matrix,
        &weak.system.rhs,
        &setup.solver.params(D),
        &near_null,
    )?;
    let solve_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("errors"));
    let phase = Instant::now();
    let points = &cloud.points;
    let material = &problem.material;
    let exact_values = exact.as_deref().map(|u| exact_displacements(u, points)).transpose()?;
    let errors = exact.as_deref().map(|u| {
        let system = &weak.system;
        displacement_error_norms(
            None,
            &system.volumes,
            &system.nodal_gradient,
            points,
            &values,
            u,
        )
    });
    let stress = StressFields::at_nodes(material, &weak.system, &values);
    let residual: Vec<f64> = weak
        .stiffness
        .mul_vec(&values)
        .iter()
        .zip(&weak.load)
        .map(|(k, f)| k - f)
        .collect();
    let dirichlet_points: Vec<Point<D>> = (0..points.len())
        .filter(|&i| weak.dirichlet[i])
        .map(|i| points[i])
        .collect();
    let (k_max, max_principal) = stress.largest_principal();
    let mechanics = MechanicsReport {
        stress_concentration: stress_concentration(
            concentration,
            (points, &values),
            (points, &stress),
            h,
            disc.kernel,
            material,
        )?,
        reactions: part_reactions(&parts, "Dirichlet node", &dirichlet_points, |part| {
            Ok(reaction(&weak, points, &residual, part))
        })?,
        reaction_parts: parts.map(|p| p.into_iter().map(|(text, _)| text).collect()),
        max_principal_stress: max_principal,
        max_principal_at: points[k_max].as_slice().to_vec(),
        sif: None,
    };
    let errors_s = phase.elapsed().as_secs_f64();
    let report = RunReport {
        problem: ProblemKind::Elasticity,
        formulation: disc.formulation,
        dimension: D,
        n_nodes: cloud.n_nodes(),
        h,
        n_cells: 0,
        nnz: weak.system.matrix.nnz(),
        stabilisation: taylor.delta,
        stokes_error: Some(operators_report.stokes_error),
        stokes_error_linear: None,
        n_interior: None,
        n_boundary_nodes: None,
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
        points: cloud.points,
        values,
        exact: exact_values,
        components: D,
        mesh: None,
        reconstruction: Vec::new(),
        exact_cells: None,
        stress: Some(stress),
    })
}
