//! The operator pipeline of `meshless operators` and of scripts: neighbours → volumes →
//! boundary → gradient (or a volume function's whole triple) → optional least-norm
//! correction → diagnostics, with a typed report of what came out and how long each phase
//! took.

use super::construction::{build_gradient, GradientKind};
use super::correction::{correct, correct_with, CorrectionError, CorrectionInfo, CorrectionParams};
use super::diagnostics::{
    diagnose, local_condition, Consistency, DualConsistency, Prop23Residuals,
};
use super::{boundary, volumes, Operators};
use crate::cloud::PointCloud;
use crate::geometry::Domain;
use crate::kernel::{Kernel, Weight};
use crate::neighbors::{neighbor_graph, NeighborSearch};
use crate::smoothing::SmoothingRule;
use crate::solve::SystemSolver;
use crate::sparse::VecCsr;
use crate::volume::construction::{build_volume_operators, VolumeKind};
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// What builds the gradient: a construction of Ch. 2 / App. D, or a volume function (Ch. 3),
/// which gives volumes, gradient and boundary at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Construction {
    /// A gradient construction on given volumes and boundary.
    Gradient(GradientKind),
    /// The triple of a volume function.
    Volume(VolumeKind),
}

impl Construction {
    /// The name in reports.
    pub fn name(self) -> String {
        match self {
            Construction::Gradient(kind) => format!("{kind:?}"),
            Construction::Volume(kind) => format!("Volume {{ volumes: {} }}", kind.name()),
        }
    }

    /// The polynomial order whose consistency residual is worth reporting.
    pub fn order(self) -> usize {
        match self {
            Construction::Gradient(kind) => kind.order(),
            Construction::Volume(_) => 1,
        }
    }
}

/// The nodal volumes of a gradient construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodalVolumes {
    /// `|Ω|/n`.
    Uniform,
    /// SPH volumes `m/ρ` (2.47).
    Sph,
}

/// The boundary operator of a gradient construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundaryRule {
    /// A row of `nodes` (default [`crate::cloud::default_boundary_nodes`]) evenly spaced
    /// boundary nodes with `Γ_i = (|∂Ω|/n_bou) n(x_i)` (4.32), optionally projected onto the
    /// conditions of Prop. 2.3.
    Row { nodes: Option<usize>, project: bool },
    /// The boundary nodes the cloud already carries ([`PointCloud::boundary`], e.g. given by a
    /// script) with `Γ_i = w_i n(x_i)` (4.32), optionally projected onto Prop. 2.3.
    Given { project: bool },
    /// No boundary operator (`Γ = 0`).
    None,
}

/// Everything [`build_operators`] needs besides the cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatorSetup {
    /// The gradient construction.
    pub construction: Construction,
    /// The kernel profile (SPH kernel and regular least-squares weight).
    pub kernel: Kernel,
    /// The nodal volumes (ignored by a volume function).
    pub volumes: NodalVolumes,
    /// The boundary (a volume function has its own; a row still adds its nodes).
    pub boundary: BoundaryRule,
    /// The support radius.
    pub smoothing: SmoothingRule,
    /// The neighbour search.
    pub search: NeighborSearch,
    /// The least-norm correction, if any.
    pub correction: Option<CorrectionParams>,
}

impl OperatorSetup {
    /// The edge weight of the least-norm correction: the gradient's own (singular for a
    /// singular-weight DMLS gradient, which makes the corrected gradient Chiu's, Prop. 2.5;
    /// the kernel profile otherwise).
    pub fn correction_weight(&self) -> Weight {
        match self.construction {
            Construction::Gradient(GradientKind::Dmls { singular: true, .. }) => Weight::Singular,
            _ => Weight::Regular(self.kernel),
        }
    }
}

impl OperatorsReport {
    /// The report of `operators` after a change of the gradient (a correction `info` applied
    /// after the build): its diagnostics on `points` recomputed, the rest kept.
    pub fn after_correction<const D: usize>(
        &self,
        operators: &Operators<D>,
        points: &[crate::Point<D>],
        info: CorrectionInfo,
    ) -> Self {
        let diagnostics = diagnose(operators, points, self.h);
        let Consistency {
            order0,
            order1,
            order2,
        } = diagnostics.consistency;
        OperatorsReport {
            correction: Some(info),
            consistency: ReportedConsistency {
                order0,
                order1,
                order2: self.consistency.order2.map(|_| order2),
            },
            dual_consistency: diagnostics.dual_consistency,
            stokes_error: diagnostics.stokes_error,
            column_sum_defect: diagnostics.column_sum_defect,
            prop_2_3: diagnostics.prop_2_3,
            symmetry_defect: diagnostics.symmetry_defect,
            ..self.clone()
        }
    }
}

/// Wall seconds of each phase (`None` for a phase that did not run).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct OperatorTimings {
    pub cloud: f64,
    pub neighbours: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volumes: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary: Option<f64>,
    pub gradient: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub correction: Option<f64>,
    pub diagnostics: f64,
    pub total: f64,
}

/// The consistency residuals worth reporting: order 2 only for an order-2 construction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReportedConsistency {
    pub order0: f64,
    pub order1: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order2: Option<f64>,
}

/// The report of one operator build (its JSON keys are stable: scripts read them).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OperatorsReport {
    pub n_nodes: usize,
    pub n_boundary: usize,
    pub dim: usize,
    pub h: f64,
    pub nnz: usize,
    pub gradient: String,
    pub correction: Option<CorrectionInfo>,
    pub consistency: ReportedConsistency,
    pub dual_consistency: DualConsistency,
    pub stokes_error: f64,
    pub column_sum_defect: f64,
    pub prop_2_3: Prop23Residuals,
    pub symmetry_defect: f64,
    /// The worst condition number of the local least-squares problems (MLS constructions).
    pub max_local_condition: Option<f64>,
    /// The node where it occurs.
    pub max_local_condition_node: Option<usize>,
    pub timings: OperatorTimings,
}

/// Builds the triple of `setup` on the interior nodes `cloud` of `domain` (adding the boundary
/// row of [`BoundaryRule::Row`]), corrects it if asked, and diagnoses it.
///
/// # Errors
/// [`CorrectionError::Data`] for the constructions' failures (a node that cannot support the
/// basis, bad volumes or boundary data); the correction's ([`CorrectionError::Solve`]).
pub fn build_operators<const D: usize>(
    setup: &OperatorSetup,
    cloud: PointCloud<D>,
    domain: &Domain<D>,
) -> Result<(PointCloud<D>, Operators<D>, OperatorsReport), CorrectionError> {
    build_operators_on(setup, cloud, domain, None)
}

/// [`build_operators`] with the correction system solved by `engine`
/// ([`crate::ops::correction::correct_with`]).
///
/// # Errors
/// As [`build_operators`].
pub fn build_operators_with<const D: usize>(
    setup: &OperatorSetup,
    cloud: PointCloud<D>,
    domain: &Domain<D>,
    engine: &dyn SystemSolver,
) -> Result<(PointCloud<D>, Operators<D>, OperatorsReport), CorrectionError> {
    build_operators_on(setup, cloud, domain, Some(engine))
}

fn build_operators_on<const D: usize>(
    setup: &OperatorSetup,
    mut cloud: PointCloud<D>,
    domain: &Domain<D>,
    engine: Option<&dyn SystemSolver>,
) -> Result<(PointCloud<D>, Operators<D>, OperatorsReport), CorrectionError> {
    let start = Instant::now();
    let mut last = Instant::now();
    let mut lap = move || {
        let seconds = last.elapsed().as_secs_f64();
        last = Instant::now();
        seconds
    };
    let mut timings = OperatorTimings::default();
    let kernel = setup.kernel;
    if let BoundaryRule::Row { nodes, .. } = setup.boundary {
        let n_interior = cloud.n_nodes();
        let count =
            nodes.unwrap_or_else(|| crate::cloud::default_boundary_nodes(domain, n_interior));
        cloud = cloud.with_boundary_row(domain, count)?;
    }
    timings.cloud = lap();

    let n_nodes = cloud.n_nodes();
    let h = setup.smoothing.radius::<D>(domain.measure(), n_nodes);
    let graph = Arc::new(neighbor_graph(&cloud.points, h, setup.search)?);
    timings.neighbours = lap();

    let mut condition = None;
    let mut operators = match setup.construction {
        Construction::Volume(kind) => {
            let operators = build_volume_operators(kind, &cloud.points, domain, h, kernel)?;
            timings.gradient = lap();
            operators
        }
        Construction::Gradient(kind) => {
            let v = match setup.volumes {
                NodalVolumes::Sph => volumes::sph(&cloud.points, &graph, h, kernel, None),
                NodalVolumes::Uniform => volumes::uniform(n_nodes, domain.measure()),
            };
            timings.volumes = Some(lap());
            let mut gamma = match setup.boundary {
                BoundaryRule::Row { .. } | BoundaryRule::Given { .. } => {
                    boundary::boundary_row(&cloud)
                }
                BoundaryRule::None => VecCsr::zeros(n_nodes),
            };
            if let BoundaryRule::Row { project: true, .. } | BoundaryRule::Given { project: true } =
                setup.boundary
            {
                boundary::project_onto_prop_2_3(&mut gamma, &cloud.points, v.iter().sum())?;
            }
            timings.boundary = Some(lap());
            let gradient = build_gradient(kind, kernel, &cloud.points, &graph, &v, h)?;
            condition = local_condition(kind, kernel, &cloud.points, &graph, h)?;
            timings.gradient = lap();
            Operators::new(v, gradient, gamma)
        }
    };

    let correction = match &setup.correction {
        Some(params) => {
            let weight = setup.correction_weight();
            let info = match engine {
                Some(engine) => {
                    correct_with(&mut operators, &cloud.points, h, weight, params, engine)?
                }
                None => correct(&mut operators, &cloud.points, h, weight, params)?,
            };
            timings.correction = Some(lap());
            Some(info)
        }
        None => None,
    };

    let nnz = operators.gradient.nnz();
    let diagnostics = diagnose(&operators, &cloud.points, h);
    timings.diagnostics = lap();
    timings.total = start.elapsed().as_secs_f64();
    let Consistency {
        order0,
        order1,
        order2,
    } = diagnostics.consistency;
    let report = OperatorsReport {
        n_nodes,
        n_boundary: cloud.boundary.indices.len(),
        dim: D,
        h,
        nnz,
        gradient: setup.construction.name(),
        correction,
        consistency: ReportedConsistency {
            order0,
            order1,
            order2: (setup.construction.order() >= 2).then_some(order2),
        },
        dual_consistency: diagnostics.dual_consistency,
        stokes_error: diagnostics.stokes_error,
        column_sum_defect: diagnostics.column_sum_defect,
        prop_2_3: diagnostics.prop_2_3,
        symmetry_defect: diagnostics.symmetry_defect,
        max_local_condition: condition.map(|c| c.condition),
        max_local_condition_node: condition.map(|c| c.node),
        timings,
    };
    Ok((cloud, operators, report))
}
