//! The operator triple `(V, Γ, A)` of a cloud (thesis Ch. 2), built by the library's pipeline
//! [`build_operators`] and held by the Python object `meshless.Operators`.
//!
//! `V_i ∇_i f = Σ_j A_ij f_j` (Def. 2.9), `∮ f u = Σ_ij f_i Γ_ij · u_j` (Def. 2.7),
//! `A*_ij = −A_ji + Γ_ji` (2.30), Stokes error `‖∇*1‖ = (Σ_j V_j |∇*_j 1|²)^{1/2}`.

use crate::arrays::{coordinates, csr_parts, dimension, points, vector};
use crate::cloud::{domain_in, domain_setup};
use crate::errors::{argument, correction};
use meshless::cloud::PointCloud;
use meshless::kernel::{Kernel, Weight};
use meshless::neighbors::NeighborSearch;
use meshless::ops::construction::GradientKind;
use meshless::ops::correction::{correct, CorrectionError, CorrectionParams, CorrectionSolver};
use meshless::ops::diagnostics::{consistency, stokes_error};
use meshless::ops::pipeline::{
    build_operators, BoundaryRule, Construction, NodalVolumes, OperatorSetup, OperatorsReport,
};
use meshless::ops::Operators as Triple;
use meshless::smoothing::{default_operators_spacing_factor, SmoothingRule};
use meshless::volume::construction::VolumeKind;
use meshless::Point;
use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{PyArray1, PyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A built triple in `D` dimensions with what its diagnostics and correction need.
struct Built<const D: usize> {
    points: Vec<Point<D>>,
    operators: Triple<D>,
    weight: Weight,
    report: OperatorsReport,
}

enum AnyBuilt {
    Two(Built<2>),
    Three(Built<3>),
}

/// Runs `$body` with `$b` bound to the [`Built`] of either dimension.
macro_rules! each {
    ($built:expr, $b:ident => $body:expr) => {
        match $built {
            AnyBuilt::Two($b) => $body,
            AnyBuilt::Three($b) => $body,
        }
    };
}

/// Volumes `V_i`, gradient `A_ij` and boundary `Γ_ij` of a cloud, with its diagnostics.
/// Immutable: `correct` returns a new object.
#[pyclass(frozen, module = "meshless._meshless")]
pub struct Operators {
    built: AnyBuilt,
}

/// By serde name, so that the accepted names are the library's (kernels: `wendland-c2`,
/// `wendland-c4`, `cubic-spline`).
fn kernel(name: &str) -> PyResult<Kernel> {
    use serde::de::value::{Error, StrDeserializer};
    use serde::Deserialize;
    Kernel::deserialize(StrDeserializer::<Error>::new(name))
        .map_err(|e| argument(format!("kernel: {e}")))
}

/// The construction and nodal volumes of the names `gradient`, `order`, `weight` and
/// `volumes` (the CLI's `--gradient`, `--order`, `--weight`, `--volumes`).
fn construction(
    gradient: &str,
    order: usize,
    weight: &str,
    volumes: &str,
) -> PyResult<(Construction, NodalVolumes)> {
    if !(1..=2).contains(&order) {
        return Err(argument(format!("order must be 1 or 2, got {order}")));
    }
    let singular = match weight {
        "regular" => false,
        "singular" => true,
        _ => {
            return Err(argument(format!(
                "unknown weight {weight:?}: expected \"regular\" or \"singular\""
            )))
        }
    };
    let volume_function = match volumes {
        "uniform" | "sph" => None,
        "det" => Some(VolumeKind::Determinant),
        "det-affine" => Some(VolumeKind::DeterminantAffine),
        "voronoi" => Some(VolumeKind::Voronoi),
        "rkhs" => Some(VolumeKind::Rkhs),
        "rkhs-implicit" => Some(VolumeKind::RkhsImplicitSph),
        _ => {
            return Err(argument(format!(
                "unknown volumes {volumes:?}: expected uniform, sph, det, det-affine, voronoi, \
                 rkhs or rkhs-implicit"
            )))
        }
    };
    let kind = match gradient {
        "sph" => GradientKind::Sph,
        "rsph0" => GradientKind::Rsph0,
        "rsph1" => GradientKind::Rsph1,
        "dmls" => GradientKind::Dmls { order, singular },
        "fmls" => GradientKind::Fmls { order },
        "volume" => {
            let kind =
                match (volumes, volume_function) {
                    ("sph", _) => VolumeKind::Sph,
                    (_, Some(kind)) => kind,
                    (_, None) => return Err(argument(
                        "gradient \"volume\" needs a volume function: volumes=\"sph\", \"det\", \
                         \"det-affine\", \"voronoi\", \"rkhs\" or \"rkhs-implicit\"",
                    )),
                };
            return Ok((Construction::Volume(kind), NodalVolumes::Uniform));
        }
        _ => {
            return Err(argument(format!(
                "unknown gradient {gradient:?}: expected sph, rsph0, rsph1, dmls, fmls or volume"
            )))
        }
    };
    if order != 1 && !matches!(kind, GradientKind::Dmls { .. } | GradientKind::Fmls { .. }) {
        return Err(argument("order applies to dmls and fmls only"));
    }
    if singular && !matches!(kind, GradientKind::Dmls { .. }) {
        return Err(argument("weight \"singular\" applies to dmls only"));
    }
    if volume_function.is_some() {
        return Err(argument(format!(
            "volumes {volumes:?} defines its own gradient: use it with gradient=\"volume\""
        )));
    }
    let nodal = if volumes == "sph" {
        NodalVolumes::Sph
    } else {
        NodalVolumes::Uniform
    };
    Ok((Construction::Gradient(kind), nodal))
}

/// The support-radius rule of at most one of `h`, `support_factor` and `spacing_factor`.
fn smoothing(
    h: Option<f64>,
    support_factor: Option<f64>,
    spacing_factor: Option<f64>,
    d: usize,
) -> PyResult<SmoothingRule> {
    let (name, rule) = match (h, support_factor, spacing_factor) {
        (Some(h), None, None) => ("h", SmoothingRule::Radius(h)),
        (None, Some(f), None) => ("support_factor", SmoothingRule::Neighbours(f)),
        (None, None, Some(f)) => ("spacing_factor", SmoothingRule::Spacing(f)),
        (None, None, None) => (
            "spacing_factor",
            SmoothingRule::Spacing(default_operators_spacing_factor(d)),
        ),
        _ => {
            return Err(argument(
                "give at most one of h, support_factor and spacing_factor",
            ))
        }
    };
    rule.validated().map_err(|e| argument(format!("{name}: {e}")))
}

/// The boundary nodes `(indices, normals, weights)` given with the points.
struct GivenBoundary<'py> {
    indices: Vec<usize>,
    normals: PyReadonlyArrayDyn<'py, f64>,
    weights: PyReadonlyArrayDyn<'py, f64>,
}

impl GivenBoundary<'_> {
    /// The cloud's boundary row, checked against its `n` nodes.
    fn nodes<const D: usize>(&self, n: usize) -> PyResult<meshless::cloud::BoundaryNodes<D>> {
        let m = self.indices.len();
        let normals = points::<D>(&self.normals, "boundary normals")?;
        if normals.len() != m {
            return Err(argument(format!(
                "boundary normals must be an ({m}, {D}) array, one per boundary index, got {} rows",
                normals.len()
            )));
        }
        let weights = vector(&self.weights, m, "boundary weights")?;
        let mut seen = vec![false; n];
        for (k, &i) in self.indices.iter().enumerate() {
            if i >= n {
                return Err(argument(format!(
                    "boundary index {i} (entry {k}) is not a node: there are {n} points"
                )));
            }
            if std::mem::replace(&mut seen[i], true) {
                return Err(argument(format!("boundary index {i} is given twice")));
            }
            if !weights[k].is_finite() || normals[k].iter().any(|c| !c.is_finite()) {
                return Err(argument(format!(
                    "boundary node {i} (entry {k}) has a non-finite normal or weight"
                )));
            }
        }
        Ok(meshless::cloud::BoundaryNodes {
            indices: self.indices.clone(),
            normals,
            weights,
        })
    }
}

fn build<const D: usize>(
    py: Python<'_>,
    nodes: &PyReadonlyArrayDyn<'_, f64>,
    domain: &meshless::geometry::Domain<D>,
    setup: &OperatorSetup,
    given: Option<&GivenBoundary<'_>>,
) -> PyResult<Built<D>> {
    let mut cloud = PointCloud::new(points::<D>(nodes, "points")?);
    if let Some(given) = given {
        cloud.boundary = given.nodes::<D>(cloud.n_nodes())?;
    }
    let built = py.detach(|| -> Result<_, CorrectionError> {
        cloud.validate()?;
        cloud.check_inside(domain)?;
        build_operators(setup, cloud, domain)
    });
    let (cloud, operators, report) = built.map_err(correction)?;
    Ok(Built {
        points: cloud.points,
        operators,
        weight: setup.correction_weight(),
        report,
    })
}

/// Builds the operators of `points` (an `(n, D)` array) in `domain` (a case file's
/// `[domain]` table as JSON; default the unit box); see `meshless.operators`.
#[pyfunction]
#[pyo3(signature = (
    points, domain=None, gradient="dmls", order=1, weight="regular", kernel_name="wendland-c2",
    volumes="uniform", h=None, support_factor=None, spacing_factor=None, boundary="none",
    boundary_nodes=None, project_boundary=false, boundary_indices=None, boundary_normals=None,
    boundary_weights=None, search="cell-list"
))]
#[allow(clippy::too_many_arguments)]
pub fn operators<'py>(
    py: Python<'py>,
    points: PyReadonlyArrayDyn<'py, f64>,
    domain: Option<&str>,
    gradient: &str,
    order: usize,
    weight: &str,
    kernel_name: &str,
    volumes: &str,
    h: Option<f64>,
    support_factor: Option<f64>,
    spacing_factor: Option<f64>,
    boundary: &str,
    boundary_nodes: Option<usize>,
    project_boundary: bool,
    boundary_indices: Option<Vec<usize>>,
    boundary_normals: Option<PyReadonlyArrayDyn<'py, f64>>,
    boundary_weights: Option<PyReadonlyArrayDyn<'py, f64>>,
    search: &str,
) -> PyResult<Operators> {
    let d = dimension(&points, "points")?;
    let domain_setup = domain_setup(domain, Some(d))?;
    let (construction, nodal_volumes) = construction(gradient, order, weight, volumes)?;
    let given = match (
        boundary,
        boundary_indices,
        boundary_normals,
        boundary_weights,
    ) {
        ("given", Some(indices), Some(normals), Some(weights)) => Some(GivenBoundary {
            indices,
            normals,
            weights,
        }),
        ("row" | "none", None, None, None) => None,
        _ => {
            return Err(argument(format!(
                "unknown boundary {boundary:?}: expected \"none\", \"row\" or a tuple \
                 (indices, normals, weights)"
            )))
        }
    };
    let rule = match boundary {
        "row" => BoundaryRule::Row {
            nodes: boundary_nodes,
            project: project_boundary,
        },
        "given" => BoundaryRule::Given {
            project: project_boundary,
        },
        _ => BoundaryRule::None,
    };
    if boundary_nodes == Some(0) {
        return Err(argument("boundary_nodes must be at least 1"));
    }
    let setup = OperatorSetup {
        construction,
        kernel: kernel(kernel_name)?,
        volumes: nodal_volumes,
        boundary: rule,
        smoothing: smoothing(h, support_factor, spacing_factor, d)?,
        search: match search {
            "cell-list" => NeighborSearch::CellList,
            "kd-tree" => NeighborSearch::KdTree,
            _ => {
                return Err(argument(format!(
                    "unknown search {search:?}: expected \"cell-list\" or \"kd-tree\""
                )))
            }
        },
        correction: None,
    };
    let built = match d {
        2 => AnyBuilt::Two(build::<2>(
            py,
            &points,
            &domain_in::<2>(&domain_setup)?,
            &setup,
            given.as_ref(),
        )?),
        _ => AnyBuilt::Three(build::<3>(
            py,
            &points,
            &domain_in::<3>(&domain_setup)?,
            &setup,
            given.as_ref(),
        )?),
    };
    Ok(Operators { built })
}

fn solver(name: &str) -> PyResult<CorrectionSolver> {
    match name {
        "direct" => Ok(CorrectionSolver::Direct),
        "cg" => Ok(CorrectionSolver::ConjugateGradient),
        "amg" => Ok(CorrectionSolver::Multigrid),
        _ => Err(argument(format!(
            "unknown solver {name:?}: expected \"direct\", \"cg\" or \"amg\""
        ))),
    }
}

fn corrected<const D: usize>(
    py: Python<'_>,
    b: &Built<D>,
    params: &CorrectionParams,
) -> PyResult<Built<D>> {
    py.detach(|| -> Result<_, CorrectionError> {
        let mut operators = b.operators.clone();
        let info = correct(&mut operators, &b.points, b.report.h, b.weight, params)?;
        let report = b.report.after_correction(&operators, &b.points, info);
        Ok(Built {
            points: b.points.clone(),
            operators,
            weight: b.weight,
            report,
        })
    })
    .map_err(correction)
}

type Parts<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyList>);

#[pymethods]
impl Operators {
    /// The nodes `x_i`, an `(n, D)` array (with the boundary row when one was added),
    /// borrowed from the object (read-only).
    #[getter]
    fn points<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        each!(&slf.get().built, b => {
            let view = ArrayView2::from_shape((b.points.len(), dimension_of(&b.points)), coordinates(&b.points))
                .expect("n·D coordinates");
            // SAFETY: the points are owned by `slf`, which the array keeps alive, and never
            // change (the class is frozen).
            Ok(unsafe { PyArray2::borrow_from_array(&view, slf.clone().into_any()) }.into_any())
        })
    }

    /// The nodal volumes `V_i` of `∫_C f = Σ_i V_i f_i` (Def. 2.6), borrowed (read-only).
    #[getter]
    fn volumes<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyAny> {
        each!(&slf.get().built, b => {
            let view = ArrayView1::from(b.operators.volumes.as_slice());
            // SAFETY: as for `points`.
            unsafe { PyArray1::borrow_from_array(&view, slf.clone().into_any()) }.into_any()
        })
    }

    /// The support radius `h`.
    #[getter]
    fn h(&self) -> f64 {
        each!(&self.built, b => b.report.h)
    }

    /// The space dimension `D`.
    #[getter]
    fn dim(&self) -> usize {
        each!(&self.built, b => dimension_of(&b.points))
    }

    /// The report of `meshless operators --json` as a JSON string.
    fn report_json(&self) -> PyResult<String> {
        each!(&self.built, b => serde_json::to_string(&b.report))
            .map_err(|e| argument(e.to_string()))
    }

    /// The Stokes error `‖∇*1‖_{L²(C)} = (Σ_j V_j |∇*_j 1|²)^{1/2}` (thesis eq. 2.36).
    fn stokes_error(&self, py: Python<'_>) -> f64 {
        each!(&self.built, b => py.detach(|| stokes_error(&b.operators)))
    }

    /// Relative consistency residuals `order0`, `order1`, `order2` (DESIGN §3).
    fn consistency<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = each!(&self.built, b => py.detach(|| {
            consistency(&b.operators.gradient, &b.points, &b.operators.volumes, b.report.h)
        }));
        let result = PyDict::new(py);
        result.set_item("order0", c.order0)?;
        result.set_item("order1", c.order1)?;
        result.set_item("order2", c.order2)?;
        Ok(result)
    }

    /// The CSR parts of the gradient `A` (indices borrowed, components split).
    fn gradient_parts<'py>(slf: &Bound<'py, Self>) -> PyResult<Parts<'py>> {
        let container = Some(slf.clone().into_any());
        each!(&slf.get().built, b => csr_parts(slf.py(), &b.operators.gradient, container))
    }

    /// The CSR parts of the boundary operator `Γ`.
    fn boundary_parts<'py>(slf: &Bound<'py, Self>) -> PyResult<Parts<'py>> {
        let container = Some(slf.clone().into_any());
        each!(&slf.get().built, b => csr_parts(slf.py(), &b.operators.boundary, container))
    }

    /// The CSR parts of the dual gradient `A* = (Γ − A)ᵀ` (eq. 2.30), built on demand.
    fn dual_parts<'py>(&self, py: Python<'py>) -> PyResult<Parts<'py>> {
        each!(&self.built, b => {
            let dual = py.detach(|| b.operators.dual_gradient());
            csr_parts(py, &dual, None)
        })
    }

    /// A new triple with the gradient corrected by the least-norm correction (Defs.
    /// 2.21–2.22): full (`Σ_i A_ij = Σ_i Γ_ij` to round-off) or, with `target`, partial,
    /// stopping once the Stokes error is at most `target`.
    #[pyo3(signature = (target=None, solver="direct"))]
    fn correct(&self, py: Python<'_>, target: Option<f64>, solver: &str) -> PyResult<Operators> {
        if let Some(t) = target {
            if !(t > 0.0 && t.is_finite()) {
                return Err(argument(format!(
                    "target must be a positive finite Stokes error, got {t}"
                )));
            }
        }
        let params = CorrectionParams::default()
            .with_solver(self::solver(solver)?)
            .with_stokes_target(target);
        let built = match &self.built {
            AnyBuilt::Two(b) => AnyBuilt::Two(corrected(py, b, &params)?),
            AnyBuilt::Three(b) => AnyBuilt::Three(corrected(py, b, &params)?),
        };
        Ok(Operators { built })
    }
}

fn dimension_of<const D: usize>(_: &[Point<D>]) -> usize {
    D
}
