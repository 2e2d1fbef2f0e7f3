//! The typed description of an elliptic run — domain, cloud, smoothing rule, integration mesh,
//! discretisation, problem data, solver, outputs and an optional refinement study — as plain
//! data that (de)serialises with serde. A TOML case file, a JSON document or a Python dict with
//! the same schema all become a [`Setup`]; [`Setup::validate`] checks it and names the key of
//! anything wrong; [`super::run()`] runs it.
//!
//! Every table refuses unknown keys. Defaults are defined here once: a Halton cloud of 2 500
//! nodes with a boundary row, the neighbour factor of [`crate::smoothing::default_solve_factor`],
//! EFG with Gauss-MLS cell gradients, `γ = 10/h`, no stabilisation, linear MLS with the Wendland
//! C2 weight, and the direct solver in 2-D, CG in 3-D.

use super::elasticity::{ElasticityProblem, Material, Plane, TractionField, VectorField};
use super::exact::{
    BoundaryExpression, CoordinateExpression, DisplacementExpression, ExactDisplacement,
    ExactSolution, ExpressionSolution, Predicate,
};
use super::nitsche::{Formulation, GalerkinFlux, NitscheParams};
use super::sif::SifSetup;
use super::trace_elasticity::Constraint;
use super::weak::TaylorParams;
use super::{BoundaryFlux, PdeError, PdeResult, PointPredicate, PoissonProblem, ScalarField};
use crate::cloud::Placement;
use crate::geometry::{Crack, Domain};
use crate::kernel::{Kernel, Weight};
use crate::ops::consistent::Consistency;
use crate::ops::construction::GradientKind;
use crate::ops::correction::CorrectionParams;
use crate::ops::sfem::CellGradientKind;
use crate::smoothing::{default_solve_factor, SmoothingRule};
use crate::solve::{FillOrdering, SolverKind, SolverParams};
use crate::Point;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A whole run (the schema of a case file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setup {
    /// The domain, a box whose number of corner coordinates sets the dimension.
    #[serde(default)]
    pub domain: DomainSetup,
    /// The nodes.
    #[serde(default)]
    pub cloud: CloudSetup,
    /// The support-radius rule.
    #[serde(default)]
    pub smoothing: SmoothingSetup,
    /// The integration mesh (the Nitsche formulations; the weak form with boundary nodes has
    /// none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<MeshSetup>,
    /// Formulation, penalty, stabilisation and shape functions.
    #[serde(default)]
    pub discretisation: DiscretisationSetup,
    /// The PDE data (`kind = "poisson"`, the default, or `"elasticity"`).
    pub problem: ProblemSetup,
    /// The linear solver.
    #[serde(default)]
    pub solver: SolverSetup,
    /// Output options.
    #[serde(default)]
    pub output: OutputSetup,
    /// A refinement study (run by [`crate::study::convergence`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study: Option<StudySetup>,
}

/// The domain: exactly one of `box`, `ball`, `polygon` and `gmsh` (default: the unit square),
/// with `holes` for a polygon and `cracks` for any 2-D domain.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSetup {
    /// Lower and upper corners, `[x0, y0, x1, y1]` in 2-D or `[x0, y0, z0, x1, y1, z1]` in
    /// 3-D.
    #[serde(rename = "box", default, skip_serializing_if = "Option::is_none")]
    pub corners: Option<Vec<f64>>,
    /// A disk or ball, `{ center = [...], radius = r }`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball: Option<BallSetup>,
    /// The outer loop of a polygon, `[[x, y], ...]` (2-D).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f64; 2]>>,
    /// Holes of the polygon, `[[[x, y], ...], ...]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub holes: Vec<Vec<[f64; 2]>>,
    /// A 2-D gmsh `.msh` 4.1 file whose boundary is the domain: the polygon of its boundary
    /// edges, holes included ([`crate::geometry::Polygon::from_mesh_boundary`]). A relative
    /// path is relative to the case file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gmsh: Option<PathBuf>,
    /// Crack segments `[x0, y0, x1, y1]` inside a 2-D domain.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cracks: Vec<[f64; 4]>,
    /// Disjoint balls cut out of the `box` or the `ball`, `[{ center = [...], radius = r }, ...]`:
    /// strictly inside it, except that a disk may cut the edges of a 2-D box (the quarter plate
    /// with a hole, thesis §4.3.5).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ball_holes: Vec<BallSetup>,
}

/// A ball `{ center = [...], radius = r }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallSetup {
    /// The centre, two or three coordinates.
    pub center: Vec<f64>,
    /// The radius.
    pub radius: f64,
}

impl DomainSetup {
    /// The box `[lower, upper]` given as `[x0, y0, (z0,) x1, y1, (z1)]`.
    pub fn new_box(corners: Vec<f64>) -> Self {
        DomainSetup {
            corners: Some(corners),
            ..DomainSetup::default()
        }
    }

    /// The space dimension: half the number of box coordinates, the length of a ball's
    /// centre, 2 for a polygon, a gmsh boundary (or the default unit square).
    pub fn dimension(&self) -> usize {
        match (&self.corners, &self.ball) {
            (Some(corners), _) => corners.len() / 2,
            (None, Some(ball)) => ball.center.len(),
            (None, None) => 2,
        }
    }

    /// The space dimension, checked to be 2 or 3.
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] naming `domain.box` (a box of neither 4 nor 6 numbers) or
    /// `domain` (any other dimension).
    pub fn checked_dimension(&self) -> PdeResult<usize> {
        match (self.dimension(), &self.corners) {
            (2 | 3, _) => Ok(self.dimension()),
            (_, Some(corners)) => Err(invalid(
                "domain.box",
                format!(
                    "give [x0, y0, x1, y1] or [x0, y0, z0, x1, y1, z1], got {} numbers",
                    corners.len()
                ),
            )),
            (d, None) => Err(invalid(
                "domain",
                format!("the dimension must be 2 or 3, got {d}"),
            )),
        }
    }

    /// Whether the domain is a polygon: `polygon` (with its `holes`) or a `gmsh` boundary,
    /// without cracks.
    pub fn is_polygon(&self) -> bool {
        (self.polygon.is_some() || self.gmsh.is_some())
            && self.ball.is_none()
            && self.corners.is_none()
            && self.ball_holes.is_empty()
            && self.cracks.is_empty()
    }

    /// Whether the domain is a box (the shape every mesh builder takes).
    pub fn is_box(&self) -> bool {
        self.ball.is_none()
            && self.polygon.is_none()
            && self.gmsh.is_none()
            && self.ball_holes.is_empty()
    }

    /// The domain, checked (the dimension must be `D`).
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] naming the `domain.*` key: no or several shapes, a box of
    /// the wrong length or with a lower corner not below the upper one, a bad ball, a
    /// polygon that is not one, holes without a polygon, cracks in 3-D or not inside `Ω`.
    pub fn domain<const D: usize>(&self) -> PdeResult<Domain<D>> {
        let given: Vec<&str> = [
            ("box", self.corners.is_some()),
            ("ball", self.ball.is_some()),
            ("polygon", self.polygon.is_some()),
            ("gmsh", self.gmsh.is_some()),
        ]
        .into_iter()
        .filter_map(|(key, given)| given.then_some(key))
        .collect();
        if given.len() > 1 {
            return Err(invalid(
                "domain",
                format!(
                    "give exactly one of `box`, `ball`, `polygon` and `gmsh`, got {}",
                    given.join(" and ")
                ),
            ));
        }
        if !self.holes.is_empty() && self.polygon.is_none() {
            return Err(invalid(
                "domain.holes",
                "holes are cut out of a `polygon`; give one",
            ));
        }
        if !self.ball_holes.is_empty() && self.corners.is_none() && self.ball.is_none() {
            return Err(invalid(
                "domain.ball_holes",
                "balls are cut out of a `box` or a `ball`; give one",
            ));
        }
        if self.dimension() != D {
            return Err(invalid(
                "domain",
                format!("a {D}-D domain was expected, got {}-D", self.dimension()),
            ));
        }
        let shape = |key: &'static str| move |e: crate::Error| invalid(format!("domain.{key}"), e);
        let domain = match (&self.corners, &self.ball, &self.polygon) {
            (Some(corners), _, _) => {
                if corners.len() != 4 && corners.len() != 6 {
                    return Err(invalid(
                        "domain.box",
                        format!(
                            "give [x0, y0, x1, y1] or [x0, y0, z0, x1, y1, z1], got {} numbers",
                            corners.len()
                        ),
                    ));
                }
                let plain = Domain::new_box(
                    Point::from_fn(|a, _| corners[a]),
                    Point::from_fn(|a, _| corners[D + a]),
                )
                .map_err(shape("box"))?;
                match (self.ball_holes.is_empty(), D) {
                    (true, _) => plain,
                    (false, 2) => perforated_box::<D>(corners, &self.ball_holes)?,
                    (false, _) => ball_holes(plain, &self.ball_holes)?,
                }
            }
            (None, Some(ball), _) => {
                if ball.center.len() != 2 && ball.center.len() != 3 {
                    return Err(invalid(
                        "domain.ball.center",
                        format!("give 2 or 3 coordinates, got {}", ball.center.len()),
                    ));
                }
                if ball.center.iter().any(|c| !c.is_finite()) {
                    return Err(invalid(
                        "domain.ball.center",
                        format!("must be finite, got {:?}", ball.center),
                    ));
                }
                let plain = Domain::new_ball(Point::from_fn(|a, _| ball.center[a]), ball.radius)
                    .map_err(shape("ball.radius"))?;
                if self.ball_holes.is_empty() {
                    plain
                } else {
                    ball_holes(plain, &self.ball_holes)?
                }
            }
            (None, None, Some(outer)) => polygon::<D>(outer, &self.holes)?,
            (None, None, None) => match &self.gmsh {
                Some(file) => gmsh_boundary::<D>(file)?,
                None => Domain::unit_box(),
            },
        };
        if !self.cracks.is_empty() {
            match domain_2d(&domain) {
                Some(planar) => {
                    for (k, c) in self.cracks.iter().enumerate() {
                        let point = |x: f64, y: f64| Point::<2>::new(x, y);
                        Crack::new(k, point(c[0], c[1]), point(c[2], c[3]), &planar)
                            .map_err(shape("cracks"))?;
                    }
                }
                None => {
                    return Err(invalid(
                        "domain.cracks",
                        "cracks are segments of a 2-D domain",
                    ))
                }
            }
        }
        Ok(domain)
    }
}

impl DomainSetup {
    /// The cracks, checked against the domain (empty unless `D = 2`, where [`Self::domain`]
    /// refuses them).
    ///
    /// # Errors
    /// As [`Self::domain`].
    pub fn cracks<const D: usize>(&self) -> PdeResult<Vec<Crack>> {
        let domain = self.domain::<D>()?;
        let Some(planar) = domain_2d(&domain) else {
            return Ok(Vec::new());
        };
        let point = |x: f64, y: f64| Point::<2>::new(x, y);
        self.cracks
            .iter()
            .enumerate()
            .map(|(k, c)| {
                Crack::new(k, point(c[0], c[1]), point(c[2], c[3]), &planar)
                    .map_err(|e| invalid("domain.cracks", e))
            })
            .collect()
    }
}

/// The 2-D view of a `D`-dimensional domain (`None` unless `D = 2`).
fn domain_2d<const D: usize>(domain: &Domain<D>) -> Option<Domain<2>> {
    (D == 2).then(|| match domain {
        Domain::Box { lower, upper } => Domain::Box {
            lower: Point::<2>::new(lower[0], lower[1]),
            upper: Point::<2>::new(upper[0], upper[1]),
        },
        Domain::Ball { centre, radius } => Domain::Ball {
            centre: Point::<2>::new(centre[0], centre[1]),
            radius: *radius,
        },
        Domain::Polygon(p) => Domain::Polygon(p.clone()),
        Domain::PerforatedBox(p) => Domain::PerforatedBox(p.clone()),
        Domain::BallHoles(h) => Domain::BallHoles(h.in_dimension::<2>()),
    })
}

/// The 2-D box `corners` with the disks `holes` cut out, as a `D`-dimensional domain (`D` is 2,
/// checked before).
fn perforated_box<const D: usize>(corners: &[f64], holes: &[BallSetup]) -> PdeResult<Domain<D>> {
    let mut disks = Vec::with_capacity(holes.len());
    for (k, ball) in holes.iter().enumerate() {
        if ball.center.len() != 2 {
            return Err(invalid(
                format!("domain.ball_holes[{k}].center"),
                format!("give 2 coordinates, got {}", ball.center.len()),
            ));
        }
        disks.push(([ball.center[0], ball.center[1]], ball.radius));
    }
    let plate = crate::geometry::PerforatedBox::new(
        [corners[0], corners[1]],
        [corners[2], corners[3]],
        disks,
    )
    .map_err(|e| invalid("domain.ball_holes", e))?;
    Ok(Domain::PerforatedBox(plate))
}

/// `outer` (a box or a ball) with the balls `holes` cut out strictly inside it.
fn ball_holes<const D: usize>(outer: Domain<D>, holes: &[BallSetup]) -> PdeResult<Domain<D>> {
    let mut balls = Vec::with_capacity(holes.len());
    for (k, ball) in holes.iter().enumerate() {
        if ball.center.len() != D {
            return Err(invalid(
                format!("domain.ball_holes[{k}].center"),
                format!("give {D} coordinates, got {}", ball.center.len()),
            ));
        }
        balls.push((Point::from_fn(|a, _| ball.center[a]), ball.radius));
    }
    let holed = crate::geometry::BallHoles::new(outer, balls)
        .map_err(|e| invalid("domain.ball_holes", e))?;
    Ok(Domain::BallHoles(holed))
}

/// The polygon bounded by the boundary of the 2-D mesh in the gmsh `file` (`D` is 2, checked
/// before).
fn gmsh_boundary<const D: usize>(file: &Path) -> PdeResult<Domain<D>> {
    let error =
        |e: crate::mesh::MeshError| invalid("domain.gmsh", format!("{}: {e}", file.display()));
    let mesh = crate::mesh::gmsh::GmshMesh::read(file).map_err(error)?;
    if mesh.dimension() != 2 {
        return Err(invalid(
            "domain.gmsh",
            format!(
                "{}: a {}-D mesh; the boundary of a 2-D mesh bounds a domain",
                file.display(),
                mesh.dimension()
            ),
        ));
    }
    let polygon =
        crate::geometry::Polygon::from_mesh_boundary(&mesh.into_mesh::<2>().map_err(error)?)
            .map_err(error)?;
    Ok(Domain::Polygon(polygon))
}

/// The polygon `outer` with `holes` as a `D`-dimensional domain (`D` is 2, checked before).
fn polygon<const D: usize>(outer: &[[f64; 2]], holes: &[Vec<[f64; 2]>]) -> PdeResult<Domain<D>> {
    let polygon = crate::geometry::Polygon::new(outer.to_vec(), holes.to_vec()).map_err(|e| {
        let key = match e {
            crate::Error::PolygonTooFewVertices { ring: 0, .. }
            | crate::Error::NonFinitePolygonVertex { ring: 0, .. }
            | crate::Error::ZeroAreaPolygon { ring: 0 } => "domain.polygon",
            _ => "domain.holes",
        };
        invalid(key, e)
    })?;
    Ok(Domain::Polygon(polygon))
}

/// The nodes: generated (`kind`, `n`, `seed`, `boundary_nodes`) or read from a CSV `file`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CloudSetup {
    /// Node placement (default `halton`).
    pub kind: Option<Placement>,
    /// Number of interior nodes (default 2 500).
    pub n: Option<usize>,
    /// Seed (random/jittered) or number of skipped points (Halton).
    #[serde(default)]
    pub seed: u64,
    /// Nodes on the boundary row; default `|∂Ω| / s^{D−1}` with `s = (|Ω|/n)^{1/D}`
    /// (`4 √n` on the unit square); 0 for none.
    pub boundary_nodes: Option<usize>,
    /// A CSV file of nodes (header `x,y[,z]`) instead of a generated cloud.
    pub file: Option<PathBuf>,
}

/// The default number of interior nodes.
pub const DEFAULT_NODES: usize = 2500;

impl CloudSetup {
    /// The number of interior nodes to generate.
    pub fn n(&self) -> usize {
        self.n.unwrap_or(DEFAULT_NODES)
    }

    /// The placement to generate.
    pub fn kind(&self) -> Placement {
        self.kind.unwrap_or(Placement::Halton)
    }
}

/// The support radius: at most one of `h`, `factor` and `spacing_factor`
/// ([`crate::smoothing`]); by default `factor` = [`default_solve_factor`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmoothingSetup {
    /// A fixed support radius `h`.
    pub h: Option<f64>,
    /// `h = factor · (|Ω| / (ω_D n))^{1/D}`: about `factor^D` nodes per support.
    pub factor: Option<f64>,
    /// `h = spacing_factor · (|Ω| / n)^{1/D}`.
    pub spacing_factor: Option<f64>,
}

impl SmoothingSetup {
    /// The rule in `d` dimensions.
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] if more than one key is given or the value is not a positive
    /// finite number.
    pub fn rule(&self, d: usize) -> PdeResult<SmoothingRule> {
        let given: Vec<(&str, SmoothingRule)> = [
            ("h", self.h.map(SmoothingRule::Radius)),
            ("factor", self.factor.map(SmoothingRule::Neighbours)),
            (
                "spacing_factor",
                self.spacing_factor.map(SmoothingRule::Spacing),
            ),
        ]
        .into_iter()
        .filter_map(|(key, rule)| rule.map(|r| (key, r)))
        .collect();
        match given.as_slice() {
            [] => Ok(SmoothingRule::Neighbours(default_solve_factor(d))),
            [(key, rule)] => rule.validated().map_err(|e| invalid(format!("smoothing.{key}"), e)),
            _ => Err(invalid(
                "smoothing",
                format!(
                    "give at most one of `h`, `factor` and `spacing_factor`, got {}",
                    given
                        .iter()
                        .map(|(k, _)| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(" and ")
                ),
            )),
        }
    }
}

/// How the integration mesh is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum MeshBuilder {
    /// Right triangles (2-D) or hexahedra (3-D) of a uniform grid.
    Structured,
    /// The six Kuhn tetrahedra of each box of a uniform grid (3-D).
    Tetrahedra,
    /// A constrained Delaunay triangulation with a target size (2-D).
    Delaunay,
}

/// The integration mesh: a builder with exactly one of `size`, `cells_per_node` and `cells`,
/// or a gmsh `file`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSetup {
    /// The builder (default `structured`).
    #[serde(default = "structured")]
    pub builder: MeshBuilder,
    /// Target cell size.
    pub size: Option<f64>,
    /// Cells per node, for studies whose mesh follows the cloud (`size` from `n`).
    pub cells_per_node: Option<f64>,
    /// Grid boxes along each axis (structured builders), e.g. `[250, 250]` for the fixed
    /// mesh of Fig. 4.5.
    pub cells: Option<Vec<usize>>,
    /// A gmsh `.msh` file instead of a builder.
    pub file: Option<PathBuf>,
}

fn structured() -> MeshBuilder {
    MeshBuilder::Structured
}

impl MeshSetup {
    /// Checks the table for a `d`-dimensional domain: a `file`, or exactly one of `size`,
    /// `cells_per_node` and `cells` (positive, `cells` one per axis and not for Delaunay), and a
    /// builder of dimension `d`.
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] naming the key (`mesh`, `mesh.size`, `mesh.cells`,
    /// `mesh.builder`, ...).
    pub fn validate(&self, d: usize) -> PdeResult<()> {
        if self.file.is_some() {
            return Ok(());
        }
        let rules = [
            self.size.is_some(),
            self.cells_per_node.is_some(),
            self.cells.is_some(),
        ];
        if rules.iter().filter(|&&given| given).count() != 1 {
            return Err(invalid(
                "mesh",
                "give exactly one of `size`, `cells_per_node` and `cells` (or a `file`)",
            ));
        }
        for (key, value) in [("size", self.size), ("cells_per_node", self.cells_per_node)] {
            if let Some(v) = value {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(invalid(
                        format!("mesh.{key}"),
                        format!("must be a positive number, got {v}"),
                    ));
                }
            }
        }
        if let Some(cells) = &self.cells {
            if cells.len() != d || cells.contains(&0) {
                return Err(invalid(
                    "mesh.cells",
                    format!("give {d} positive numbers of boxes, one per axis, got {cells:?}"),
                ));
            }
            if self.builder == MeshBuilder::Delaunay {
                return Err(invalid(
                    "mesh.cells",
                    "the Delaunay builder takes a `size` or `cells_per_node`, not `cells`",
                ));
            }
        }
        match (d, self.builder) {
            (3, MeshBuilder::Delaunay) => Err(invalid(
                "mesh.builder",
                "`delaunay` builds 2-D meshes only; use `structured`, `tetrahedra` or a `file` in 3-D",
            )),
            (2, MeshBuilder::Tetrahedra) => Err(invalid(
                "mesh.builder",
                "`tetrahedra` builds 3-D meshes only; use `structured`, `delaunay` or a `file` in 2-D",
            )),
            _ => Ok(()),
        }
    }

    /// A structured mesh with about `ratio` cells per node.
    pub fn cells_per_node(ratio: f64) -> Self {
        MeshSetup {
            builder: MeshBuilder::Structured,
            size: None,
            cells_per_node: Some(ratio),
            cells: None,
            file: None,
        }
    }

    /// A structured mesh with `cells[a]` grid boxes along axis `a`.
    pub fn grid(cells: &[usize]) -> Self {
        MeshSetup {
            cells_per_node: None,
            cells: Some(cells.to_vec()),
            ..Self::cells_per_node(1.0)
        }
    }
}

/// The formulation, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum FormulationName {
    /// Nodal Nitsche with classical mesh-integrated SFEM operators (Def. 4.1, Fig. 4.2).
    NodalSfem,
    /// Nodal Nitsche with volume-based mesh-integrated SFEM operators and the swapped set
    /// `(V, A*, Γᵀ)` (§3.7.2, Fig. 4.2 right column, [`super::nitsche_vsfem`]); Poisson,
    /// linear MLS with a regular weight.
    NodalVsfem,
    /// EFG with Gauss-MLS cell gradients (4.20).
    EfgGauss,
    /// EFG with one-point FMLS cell gradients (4.21).
    EfgFmls,
    /// EFG with one-point DMLS cell gradients (4.22); fails the patch test.
    EfgDmls,
    /// The classical weak form with nodes on the boundary (Def. 4.3, [`super::weak`]): nodal
    /// operators, no mesh.
    WeakBoundaryNodes,
    /// The traversing-edge formulation with a discrete trace (§4.3.4, eq. 4.45,
    /// [`super::trace`]): nodal operators on a clipped covering cloud, no boundary nodes
    /// placed, no mesh.
    Trace,
    /// EFG on a degree-2 cell rule with variationally consistent gradients of order 1
    /// ([`super::consistent`], issue 18; with `order = 2`, third order), for Poisson and
    /// elasticity ([`super::consistent_elasticity`]). The correction is the `consistency` key
    /// (default `linear`).
    EfgVc,
}

impl FormulationName {
    /// The Nitsche formulation it names (`None` for the weak form with boundary nodes).
    pub fn formulation(self) -> Option<Formulation> {
        match self {
            FormulationName::NodalSfem => Some(Formulation::NodalSfem),
            FormulationName::NodalVsfem => Some(Formulation::NodalVsfem),
            FormulationName::EfgGauss => Some(Formulation::Galerkin(CellGradientKind::GaussMls)),
            FormulationName::EfgFmls => Some(Formulation::Galerkin(CellGradientKind::OnePointFmls)),
            FormulationName::EfgDmls => Some(Formulation::Galerkin(CellGradientKind::OnePointDmls)),
            FormulationName::EfgVc => Some(Formulation::Consistent(Consistency::default())),
            FormulationName::WeakBoundaryNodes | FormulationName::Trace => None,
        }
    }
}

/// The nodal gradient of the weak form with boundary nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum NodalGradientName {
    /// Plain SPH (2.44).
    Sph,
    /// SPH renormalised to order 0 (2.49).
    Rsph0,
    /// SPH renormalised to order 1 (2.25–2.26).
    Rsph1,
    /// Linear DMLS (Def. D.5) with the `weight` of the discretisation.
    Dmls,
}

/// The least-norm correction of the weak form with boundary nodes: `"none"`, `"full"`, or a
/// number, the Stokes error `‖∇*1‖` at which a partial correction stops (§4.3.2, Fig. 4.13).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CorrectionSetup {
    /// `none` or `full`.
    Named(CorrectionName),
    /// A Stokes-error target.
    StokesTarget(f64),
}

/// The named corrections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CorrectionName {
    /// The gradient as constructed.
    None,
    /// Full compatibility (Def. 2.22).
    Full,
}

/// The least-squares weight of the MLS shape functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum WeightName {
    /// The kernel profile.
    #[default]
    Regular,
    /// The singular weight `(1 − q)²/q²`.
    Singular,
}

/// Formulation, Nitsche penalty, stabilisation and shape functions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiscretisationSetup {
    /// The formulation (default `efg-gauss`).
    #[serde(default = "efg_gauss")]
    pub formulation: FormulationName,
    /// `c` in `γ = c/h`; `None` for the formulation's default ([`Self::penalty`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub penalty: Option<f64>,
    /// `δ` of the bulk stabilisation (4.15).
    #[serde(default)]
    pub stabilisation: f64,
    /// The kernel profile of the MLS weight (default `wendland-c2`).
    #[serde(default)]
    pub kernel: Kernel,
    /// Regular (the kernel) or singular weight.
    #[serde(default)]
    pub weight: WeightName,
    /// The MLS order (1 or 2).
    #[serde(default = "one_usize")]
    pub order: usize,
    /// The Nitsche flux of the EFG formulations (`owner-cell` or `nodal-reconstruction`).
    #[serde(default)]
    pub flux: GalerkinFlux,
    /// The nodal gradient of `weak-boundary-nodes` and `trace` (default `dmls`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gradient: Option<NodalGradientName>,
    /// The correction of `weak-boundary-nodes` and `trace` (default `none`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correction: Option<CorrectionSetup>,
    /// `δ` of the Taylor edge stabilisation (4.33)–(4.34) of the nodal formulations (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub taylor_delta: Option<f64>,
    /// `α` of the Taylor stabilisation weights (4.34) (default 20).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub taylor_alpha: Option<f64>,
    /// The correction of `efg-vc`: `none`, `constant` or `linear` (default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub consistency: Option<Consistency>,
}

impl Default for DiscretisationSetup {
    fn default() -> Self {
        DiscretisationSetup {
            formulation: efg_gauss(),
            penalty: None,
            stabilisation: 0.0,
            kernel: Kernel::default(),
            weight: WeightName::default(),
            order: 1,
            flux: GalerkinFlux::default(),
            gradient: None,
            correction: None,
            taylor_delta: None,
            taylor_alpha: None,
            consistency: None,
        }
    }
}

fn efg_gauss() -> FormulationName {
    FormulationName::EfgGauss
}

fn one_usize() -> usize {
    1
}

impl DiscretisationSetup {
    /// The MLS weight.
    pub fn weight(&self) -> Weight {
        match self.weight {
            WeightName::Regular => Weight::Regular(self.kernel),
            WeightName::Singular => Weight::Singular,
        }
    }

    /// `c` in the Nitsche penalty `γ = c/h`: the given one, else 200 for `efg-vc` (its
    /// corrected gradients need it: measured coercive from about 100, `c` = 200 and 400 agree
    /// to 1 %; README, "Third order") and the thesis's 10 for the others.
    pub fn penalty(&self) -> f64 {
        self.penalty.unwrap_or(match self.formulation {
            FormulationName::EfgVc => 200.0,
            _ => NitscheParams::DEFAULT_PENALTY,
        })
    }

    /// The Nitsche parameters.
    ///
    /// # Panics
    /// For `weak-boundary-nodes`, which is not a Nitsche formulation.
    pub fn nitsche(&self) -> NitscheParams {
        let formulation = match self.formulation.formulation().expect("a Nitsche formulation") {
            Formulation::Consistent(_) => {
                Formulation::Consistent(self.consistency.unwrap_or_default())
            }
            other => other,
        };
        let mut params = NitscheParams::new(formulation).with_stabilisation(self.stabilisation);
        params.penalty = self.penalty();
        params.galerkin_flux = self.flux;
        params
    }

    /// Whether this is the weak form with boundary nodes.
    pub fn is_weak(&self) -> bool {
        self.formulation == FormulationName::WeakBoundaryNodes
    }

    /// Whether this is the traversing-edge trace formulation.
    pub fn is_trace(&self) -> bool {
        self.formulation == FormulationName::Trace
    }

    /// Whether this is a nodal formulation (no mesh; `gradient`, `correction` and the Taylor
    /// keys): the weak form with boundary nodes or the trace formulation.
    pub fn is_nodal(&self) -> bool {
        self.is_weak() || self.is_trace()
    }

    /// The stabilisation coefficient that a study sweeps: `taylor_delta` for the nodal
    /// formulations, `stabilisation` otherwise.
    pub fn stabilisation(&self) -> f64 {
        if self.is_nodal() {
            self.taylor_delta.unwrap_or(0.0)
        } else {
            self.stabilisation
        }
    }

    /// Sets the coefficient of [`DiscretisationSetup::stabilisation`].
    pub fn set_stabilisation(&mut self, delta: f64) {
        if self.is_nodal() {
            self.taylor_delta = Some(delta);
        } else {
            self.stabilisation = delta;
        }
    }

    /// The Taylor stabilisation of the weak form with boundary nodes.
    pub fn taylor(&self) -> TaylorParams {
        let mut taylor = TaylorParams::new(self.taylor_delta.unwrap_or(0.0));
        taylor.alpha = self.taylor_alpha.unwrap_or(TaylorParams::DEFAULT_ALPHA);
        taylor
    }

    /// The gradient construction of the weak form with boundary nodes.
    pub fn gradient_kind(&self) -> GradientKind {
        match self.gradient.unwrap_or(NodalGradientName::Dmls) {
            NodalGradientName::Sph => GradientKind::Sph,
            NodalGradientName::Rsph0 => GradientKind::Rsph0,
            NodalGradientName::Rsph1 => GradientKind::Rsph1,
            NodalGradientName::Dmls => GradientKind::Dmls {
                order: 1,
                singular: self.weight == WeightName::Singular,
            },
        }
    }

    /// The correction of the weak form with boundary nodes (`None`: uncorrected).
    pub fn correction_params(&self) -> Option<CorrectionParams> {
        match self.correction? {
            CorrectionSetup::Named(CorrectionName::None) => None,
            CorrectionSetup::Named(CorrectionName::Full) => Some(CorrectionParams::default()),
            CorrectionSetup::StokesTarget(target) => {
                Some(CorrectionParams::default().with_stokes_target(Some(target)))
            }
        }
    }
}

/// The `[problem]` table: its `kind` (`poisson` when left out) selects the schema of the
/// other keys.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ProblemSetup {
    /// `kind = "poisson"`.
    Poisson(PoissonSetup),
    /// `kind = "elasticity"`.
    Elasticity(ElasticitySetup),
}

/// The `[problem]` table with its `kind` tag, as serde reads and writes it.
#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
enum TaggedProblem<P, E> {
    Poisson(P),
    Elasticity(E),
}

impl<'de> Deserialize<'de> for ProblemSetup {
    fn deserialize<De: Deserializer<'de>>(deserializer: De) -> Result<Self, De::Error> {
        use serde::de::Error;
        let mut table = serde_json::Map::deserialize(deserializer)?;
        table.entry("kind").or_insert_with(|| "poisson".into());
        let tagged = TaggedProblem::<PoissonSetup, ElasticitySetup>::deserialize(
            serde_json::Value::Object(table),
        )
        .map_err(De::Error::custom)?;
        Ok(match tagged {
            TaggedProblem::Poisson(p) => ProblemSetup::Poisson(p),
            TaggedProblem::Elasticity(e) => ProblemSetup::Elasticity(e),
        })
    }
}

impl Serialize for ProblemSetup {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            // Without a tag, as before elasticity existed.
            ProblemSetup::Poisson(p) => p.serialize(serializer),
            ProblemSetup::Elasticity(e) => {
                TaggedProblem::<(), _>::Elasticity(e).serialize(serializer)
            }
        }
    }
}

impl From<PoissonSetup> for ProblemSetup {
    fn from(p: PoissonSetup) -> Self {
        ProblemSetup::Poisson(p)
    }
}

impl From<ElasticitySetup> for ProblemSetup {
    fn from(e: ElasticitySetup) -> Self {
        ProblemSetup::Elasticity(e)
    }
}

impl ProblemSetup {
    /// Whether the problem has an exact solution (to measure errors against).
    pub fn has_exact(&self) -> bool {
        match self {
            ProblemSetup::Poisson(p) => p.exact.is_some(),
            ProblemSetup::Elasticity(e) => e.exact.is_some(),
        }
    }

    /// Whether the problem asks for a stress concentration (elasticity, trace formulation).
    pub fn has_stress_concentration(&self) -> bool {
        matches!(self, ProblemSetup::Elasticity(e) if e.stress_concentration.is_some())
    }

    /// Whether the problem asks for a stress intensity factor (elasticity, trace formulation).
    pub fn has_sif(&self) -> bool {
        matches!(self, ProblemSetup::Elasticity(e) if e.sif.is_some())
    }

    /// The predicate of the Neumann (for elasticity, traction) part of the boundary.
    pub fn neumann_mut(&mut self) -> &mut Option<String> {
        match self {
            ProblemSetup::Poisson(p) => &mut p.neumann,
            ProblemSetup::Elasticity(e) => &mut e.neumann,
        }
    }

    /// Parses the problem's expressions in `d` dimensions (2 or 3), to check them.
    fn validate(&self, d: usize) -> PdeResult<()> {
        match (self, d) {
            (ProblemSetup::Poisson(p), 2) => p.parse::<2>().map(drop),
            (ProblemSetup::Poisson(p), _) => p.parse::<3>().map(drop),
            (ProblemSetup::Elasticity(e), 2) => e.parse::<2>().map(drop),
            (ProblemSetup::Elasticity(e), _) => e.parse::<3>().map(drop),
        }
    }
}

/// Linear elasticity `−∇·σ(u) = f`, `σ = λ tr(ε) I + 2μ ε`, `u = u_D` on `∂Ω_D`, `σ n = t` on
/// `∂Ω_N` ([`super::elasticity`]): vector data are arrays of `D` expressions, one per
/// component; an `exact` displacement gives the others by symbolic differentiation (each
/// explicit key overrides the derived one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElasticitySetup {
    /// Young's modulus `Y > 0`.
    pub young: f64,
    /// Poisson's ratio `ν ∈ (−1, 1/2)`.
    pub poisson: f64,
    /// The 2-D law, `stress` (default, the thesis's 4.56) or `strain`; not allowed in 3-D.
    pub plane: Option<Plane>,
    /// The exact displacement, `D` expressions in `x, y[, z]`.
    pub exact: Option<Vec<String>>,
    /// The body force `f`, `D` expressions in `x, y[, z]`.
    pub body_force: Option<Vec<String>>,
    /// The prescribed displacement `u_D`, `D` expressions in `x, y[, z]`.
    pub dirichlet_data: Option<Vec<String>>,
    /// The traction `t`, `D` expressions in `x, y[, z]` and `nx, ny[, nz]`.
    pub neumann_data: Option<Vec<String>>,
    /// The traction part of the boundary, e.g. `y >= 0.5` (default: none, all Dirichlet).
    pub neumann: Option<String>,
    /// What the Dirichlet part prescribes: `full` (default), `normal` (a symmetry plane) or
    /// `tangential` (thesis 4.52; the trace formulation only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constrain: Option<Constraint>,
    /// Report `stress_concentration` (the trace, Nitsche and weak-form formulations).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress_concentration: Option<Box<ConcentrationSetup>>,
    /// Report `sif`, the stress intensity factor of a crack tip on a symmetry plane (the
    /// trace formulation in 2-D only, [`super::sif`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sif: Option<SifSetup>,
    /// The parts of `∂Ω_D` whose reactions are reported, one predicate each, e.g.
    /// `["x <= 0", "y <= 0"]` for the two symmetry planes of a quarter model (default: the
    /// whole Dirichlet part as one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reaction_parts: Option<Vec<String>>,
}

/// `stress_concentration`: the peak principal stress divided by `nominal`, by one of two
/// estimators (thesis §4.3.5, Fig. 4.26): `at`, the largest `σ₁` over the nodes (interior and
/// boundary, a boundary node with its recovered stress,
/// [`super::trace_elasticity::stress_fields`]) where the predicate holds; or `point`, `σ₁` of
/// the stress at that point by a degree-`order` least-squares fit of the interior nodal
/// displacements over `radius · h` ([`super::point_stress`]), the estimator that converges on
/// the plate with a hole (README, "The plate with a hole").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConcentrationSetup {
    /// Where the peak is sought, a predicate such as `x^2 + y^2 <= 0.0625`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at: Option<String>,
    /// The point where the peak stress is evaluated, e.g. `[0, 0.2]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<Vec<f64>>,
    /// The support of the `point` fit in units of `h` (default [`POINT_FIT_RADIUS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// The degree of the `point` fit, 1 … 3 (default [`POINT_FIT_ORDER`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<usize>,
    /// The nominal stress `σ` the peak is divided by (non-zero).
    pub nominal: f64,
}

/// The default support of the `point` fit, in units of `h`: measured on the plate with a
/// hole, a cubic fit over `5 h` stays within 1.3 % of the reference from 2 500 nodes on
/// (README, "The plate with a hole").
pub const POINT_FIT_RADIUS: f64 = 5.0;
/// The default degree of the `point` fit.
pub const POINT_FIT_ORDER: usize = 3;

impl ConcentrationSetup {
    /// The largest principal stress over the nodes where `at` holds.
    pub fn at(at: &str, nominal: f64) -> Self {
        ConcentrationSetup {
            at: Some(at.into()),
            point: None,
            radius: None,
            order: None,
            nominal,
        }
    }

    /// The principal stress at `point` by the default fit.
    pub fn point(point: &[f64], nominal: f64) -> Self {
        ConcentrationSetup {
            at: None,
            point: Some(point.to_vec()),
            radius: None,
            order: None,
            nominal,
        }
    }
}

/// A parsed `stress_concentration` estimator ([`ConcentrationSetup`]).
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum ConcentrationEstimator<const D: usize> {
    /// The largest `σ₁` over the nodes where the predicate holds.
    Largest(Box<Predicate<D>>),
    /// `σ₁` at `point` by the fit of degree `order` over `radius · h`.
    Point {
        point: Point<D>,
        radius: f64,
        order: usize,
    },
}

impl ElasticitySetup {
    /// The parts of `reaction_parts`, parsed, with their expressions (`None`: the whole
    /// Dirichlet part).
    ///
    /// # Errors
    /// [`PdeError::Expression`] naming `problem.reaction_parts` for a predicate that does not
    /// parse; [`PdeError::InvalidSetup`] naming it for an empty list.
    pub fn reaction_parts<const D: usize>(&self) -> PdeResult<Option<Vec<(String, Predicate<D>)>>> {
        let Some(parts) = &self.reaction_parts else {
            return Ok(None);
        };
        if parts.is_empty() {
            return Err(invalid(
                "problem.reaction_parts",
                "give at least one predicate, or leave the key out for the whole Dirichlet part",
            ));
        }
        parts
            .iter()
            .map(|text| {
                Predicate::<D>::parse(text)
                    .map(|p| (text.clone(), p))
                    .map_err(|error| PdeError::Expression {
                        key: "problem.reaction_parts".into(),
                        error,
                    })
            })
            .collect::<PdeResult<Vec<_>>>()
            .map(Some)
    }

    /// The estimator and nominal stress of `stress_concentration`, parsed.
    ///
    /// # Errors
    /// [`PdeError::Expression`] naming `problem.stress_concentration.at`;
    /// [`PdeError::InvalidSetup`] naming `problem.stress_concentration.nominal` unless it is
    /// finite and non-zero, `problem.stress_concentration` unless exactly one of `at` and
    /// `point` is given, `.point` without `D` finite coordinates, `.radius` unless positive
    /// and finite, `.order` outside 1 … 3, and `.radius` or `.order` with `at`.
    pub fn concentration<const D: usize>(
        &self,
    ) -> PdeResult<Option<(ConcentrationEstimator<D>, f64)>> {
        let Some(c) = &self.stress_concentration else {
            return Ok(None);
        };
        let key = |k: &str| format!("problem.stress_concentration.{k}");
        if !(c.nominal.is_finite() && c.nominal != 0.0) {
            return Err(invalid(
                key("nominal"),
                format!("must be a finite, non-zero stress, got {}", c.nominal),
            ));
        }
        let estimator = match (&c.at, &c.point) {
            (Some(at), None) => {
                if let Some(k) = [("radius", c.radius.is_some()), ("order", c.order.is_some())]
                    .iter()
                    .find_map(|(k, given)| given.then_some(*k))
                {
                    return Err(invalid(
                        key(k),
                        "belongs to a `point` estimator, not to `at`",
                    ));
                }
                let at = Predicate::<D>::parse(at).map_err(|error| PdeError::Expression {
                    key: key("at"),
                    error,
                })?;
                ConcentrationEstimator::Largest(Box::new(at))
            }
            (None, Some(point)) => {
                if point.len() != D || point.iter().any(|c| !c.is_finite()) {
                    return Err(invalid(
                        key("point"),
                        format!("give {D} finite coordinates, got {point:?}"),
                    ));
                }
                let radius = c.radius.unwrap_or(POINT_FIT_RADIUS);
                if !(radius > 0.0 && radius.is_finite()) {
                    return Err(invalid(
                        key("radius"),
                        format!("must be a positive number of h, got {radius}"),
                    ));
                }
                let order = c.order.unwrap_or(POINT_FIT_ORDER);
                if !(1..=3).contains(&order) {
                    return Err(invalid(
                        key("order"),
                        format!("must be 1, 2 or 3, got {order}"),
                    ));
                }
                ConcentrationEstimator::Point {
                    point: Point::<D>::from_column_slice(point),
                    radius,
                    order,
                }
            }
            _ => {
                return Err(invalid(
                    "problem.stress_concentration",
                    "give exactly one of `at` (the largest nodal σ₁ where a predicate holds) \
                     and `point` (σ₁ at a point)",
                ))
            }
        };
        Ok(Some((estimator, c.nominal)))
    }
}

impl ElasticitySetup {
    /// The plane-stress (in 2-D) problem of `young` and `poisson` whose exact displacement is
    /// `exact`, Dirichlet everywhere.
    pub fn exact(young: f64, poisson: f64, exact: &[&str]) -> Self {
        ElasticitySetup {
            young,
            poisson,
            plane: None,
            exact: Some(exact.iter().map(|e| e.to_string()).collect()),
            body_force: None,
            dirichlet_data: None,
            neumann_data: None,
            neumann: None,
            constrain: None,
            stress_concentration: None,
            sif: None,
            reaction_parts: None,
        }
    }

    /// The same with the traction part `predicate` (e.g. `y >= 0.5`).
    pub fn with_neumann(mut self, predicate: &str) -> Self {
        self.neumann = Some(predicate.to_string());
        self
    }
}

/// The exact displacement (if any) of an elasticity set-up and its problem data.
pub type ParsedElasticity<const D: usize> = (
    Option<Arc<DisplacementExpression<D>>>,
    ElasticityProblem<'static, D>,
);

/// Checks that the array of key `problem.{key}` has one expression per component.
fn check_components<const D: usize>(key: &str, texts: &[String]) -> PdeResult<()> {
    if texts.len() == D {
        Ok(())
    } else {
        Err(invalid(
            format!("problem.{key}"),
            format!(
                "give {D} expressions, one per displacement component, got {}",
                texts.len()
            ),
        ))
    }
}

impl ElasticitySetup {
    /// The material, the expressions parsed, and every datum given or derivable.
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] for a bad material ([`Material::new`]), `plane` in 3-D, an
    /// array of the wrong length or a missing datum; [`PdeError::Expression`] for an
    /// expression that does not parse.
    pub fn parse<const D: usize>(&self) -> PdeResult<ParsedElasticity<D>> {
        if D == 3 && self.plane.is_some() {
            return Err(invalid(
                "problem.plane",
                "plane stress or strain is a 2-D law; remove `plane` in 3-D",
            ));
        }
        let material = Material::new(self.young, self.poisson, D, self.plane.unwrap_or_default())?;
        let expression = |key: &'static str| {
            move |error| PdeError::Expression {
                key: format!("problem.{key}"),
                error,
            }
        };
        let exact = match &self.exact {
            Some(texts) => {
                check_components::<D>("exact", texts)?;
                let parsed = DisplacementExpression::<D>::parse(texts);
                Some(Arc::new(parsed.map_err(expression("exact"))?))
            }
            None => None,
        };
        let vector = |key: &'static str, texts: &Option<Vec<String>>| {
            texts
                .as_deref()
                .map(|texts| {
                    check_components::<D>(key, texts)?;
                    texts
                        .iter()
                        .map(|t| CoordinateExpression::<D>::parse(t))
                        .collect::<Result<Vec<_>, _>>()
                        .map_err(expression(key))
                })
                .transpose()
        };
        let body_force = vector("body_force", &self.body_force)?;
        let dirichlet = vector("dirichlet_data", &self.dirichlet_data)?;
        let traction = self
            .neumann_data
            .as_deref()
            .map(|texts| {
                check_components::<D>("neumann_data", texts)?;
                texts
                    .iter()
                    .map(|t| BoundaryExpression::<D>::parse(t))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(expression("neumann_data"))
            })
            .transpose()?;
        let part = self
            .neumann
            .as_deref()
            .map(Predicate::<D>::parse)
            .transpose()
            .map_err(expression("neumann"))?;
        if traction.is_some() && part.is_none() {
            return Err(invalid(
                "problem.neumann_data",
                "given but no traction part: add `neumann = \"<predicate>\"`",
            ));
        }

        let missing = |key: &str| {
            invalid(
                format!("problem.{key}"),
                "needed when there is no `exact` displacement to derive it from",
            )
        };
        let evaluate = |e: Vec<CoordinateExpression<D>>| -> VectorField<'static, D> {
            Box::new(move |x| Point::from_fn(|l, _| e[l].evaluate(x)))
        };
        let body_force: VectorField<'static, D> = match (body_force, &exact) {
            (Some(f), _) => evaluate(f),
            (None, Some(u)) => {
                let u = Arc::clone(u);
                Box::new(move |x| material.body_force(&u.hessians(x)))
            }
            (None, None) => return Err(missing("body_force")),
        };
        let dirichlet: VectorField<'static, D> = match (dirichlet, &exact) {
            (Some(g), _) => evaluate(g),
            (None, Some(u)) => {
                let u = Arc::clone(u);
                Box::new(move |x| u.displacement(x))
            }
            (None, None) => return Err(missing("dirichlet_data")),
        };
        let traction: TractionField<'static, D> = match (traction, &exact) {
            (Some(t), _) => Box::new(move |x, n| Point::from_fn(|l, _| t[l].evaluate(x, n))),
            (None, Some(u)) => {
                let u = Arc::clone(u);
                Box::new(move |x, n| material.stress(&u.gradient(x)) * n)
            }
            (None, None) if part.is_some() => return Err(missing("neumann_data")),
            (None, None) => Box::new(|_, _| Point::zeros()),
        };
        let problem = ElasticityProblem {
            material,
            body_force,
            dirichlet,
            traction,
            is_neumann: Box::new(move |x| part.as_ref().is_some_and(|p| p.holds(x))),
            constraint: self.constrain.unwrap_or_default(),
            traction_is_data: self.neumann_data.is_some(),
        };
        Ok((exact, problem))
    }
}

/// The PDE `−∇·(κ∇u) = s`, `u = u_D` on `∂Ω_D`, `κ∇u·n = g` on `∂Ω_N`: either an exact
/// solution from which `s`, `u_D` and `g` are derived symbolically, or the data given
/// explicitly (each explicit key overrides the derived one; without `exact` no error can be
/// measured).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoissonSetup {
    /// The constant diffusivity `κ` (default 1).
    #[serde(default = "one")]
    pub diffusivity: f64,
    /// The exact solution in `x, y[, z]`.
    pub exact: Option<String>,
    /// The source `s` in `x, y[, z]`.
    pub source: Option<String>,
    /// The Dirichlet value `u_D` in `x, y[, z]`.
    pub dirichlet_data: Option<String>,
    /// The Neumann flux `g` in `x, y[, z]` and the outward normal `nx, ny[, nz]`.
    pub neumann_data: Option<String>,
    /// The Neumann part of the boundary, e.g. `y >= 0.5` (default: none, all Dirichlet).
    pub neumann: Option<String>,
    /// The Dirichlet part of the crack faces, e.g. `x < 0.25` (default: none, the crack faces
    /// are Neumann: traction-free, `g = 0`, unless `exact` or `neumann_data` gives a flux).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crack_dirichlet: Option<String>,
}

fn one() -> f64 {
    1.0
}

impl PoissonSetup {
    /// The problem whose exact solution is `exact`, Dirichlet everywhere, `κ = 1`.
    pub fn exact(exact: &str) -> Self {
        PoissonSetup {
            diffusivity: 1.0,
            exact: Some(exact.to_string()),
            source: None,
            dirichlet_data: None,
            neumann_data: None,
            neumann: None,
            crack_dirichlet: None,
        }
    }

    /// The same with the Neumann part `predicate` (e.g. `y >= 0.5`).
    pub fn with_neumann(mut self, predicate: &str) -> Self {
        self.neumann = Some(predicate.to_string());
        self
    }
}

/// The linear solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSetup {
    /// Default: `direct` in 2-D, `cg` in 3-D (where Cholesky fill makes it 12–28× slower at
    /// 10⁴–5·10⁴ nodes, BENCHMARKS.md).
    pub kind: Option<SolverKind>,
    /// The relative residual to reach.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// The Krylov iteration limit.
    #[serde(default = "default_iterations")]
    pub max_iterations: usize,
    /// Fill-reducing ordering of the direct solver's Cholesky factor: `amd` or `metis` (nested
    /// dissection). Default: `amd` in 2-D, `metis` in 3-D, where its smaller factor pays for
    /// the ordering (measured 23 % faster at 2.4·10⁴ nodes, BENCHMARKS.md "Fill-reducing
    /// orderings"; in 2-D the serial ordering costs more than the factorisation saves).
    #[serde(default)]
    pub ordering: Option<FillOrdering>,
}

impl Default for SolverSetup {
    fn default() -> Self {
        SolverSetup {
            kind: None,
            tolerance: default_tolerance(),
            max_iterations: default_iterations(),
            ordering: None,
        }
    }
}

fn default_tolerance() -> f64 {
    SolverParams::default().tolerance
}

fn default_iterations() -> usize {
    SolverParams::default().max_iterations
}

impl SolverSetup {
    /// The solver parameters in `d` dimensions.
    pub fn params(&self, d: usize) -> SolverParams {
        let default = if d == 2 {
            SolverKind::Direct
        } else {
            SolverKind::Cg
        };
        let mut params = SolverParams::with_kind(self.kind.unwrap_or(default));
        params.tolerance = self.tolerance;
        params.max_iterations = self.max_iterations;
        params.ordering = self.ordering.unwrap_or(if d == 3 {
            FillOrdering::Metis
        } else {
            FillOrdering::Amd
        });
        params
    }
}

/// Output options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSetup {
    /// Write the `.vtu` files (solve) and `convergence.png` (study) into the output directory.
    #[serde(default = "yes")]
    pub files: bool,
}

impl Default for OutputSetup {
    fn default() -> Self {
        OutputSetup { files: true }
    }
}

fn yes() -> bool {
    true
}

/// A refinement study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySetup {
    /// The interior cloud sizes of the sweep.
    pub sizes: Vec<usize>,
    /// Stabilisation coefficients `δ` to sweep (default: `discretisation.stabilisation` only).
    pub stabilisations: Option<Vec<f64>>,
}

fn invalid(key: impl Into<String>, message: impl ToString) -> PdeError {
    PdeError::InvalidSetup {
        key: key.into(),
        message: message.to_string(),
    }
}

impl Setup {
    /// A set-up with the given mesh and problem and every other table at its default (the unit
    /// square; change `domain.corners` for a 3-D box).
    pub fn new(mesh: MeshSetup, problem: impl Into<ProblemSetup>) -> Self {
        Setup {
            domain: DomainSetup::default(),
            cloud: CloudSetup::default(),
            smoothing: SmoothingSetup::default(),
            mesh: Some(mesh),
            discretisation: DiscretisationSetup::default(),
            problem: problem.into(),
            solver: SolverSetup::default(),
            output: OutputSetup::default(),
            study: None,
        }
    }

    /// The space dimension.
    pub fn dimension(&self) -> usize {
        self.domain.dimension()
    }

    /// Makes relative file paths (`cloud.file`, `mesh.file`, `domain.gmsh`) relative to `base`, the directory
    /// of the case file.
    pub fn resolve_paths(&mut self, base: &Path) {
        let mesh_file = self.mesh.as_mut().and_then(|m| m.file.as_mut());
        let domain_file = self.domain.gmsh.as_mut();
        for file in [self.cloud.file.as_mut(), mesh_file, domain_file]
            .into_iter()
            .flatten()
        {
            if file.is_relative() {
                *file = base.join(&*file);
            }
        }
    }

    /// Checks every value that does not need the data: the box, conflicting keys, ranges,
    /// the expressions.
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] or [`PdeError::Expression`] naming the key.
    pub fn validate(&self) -> PdeResult<()> {
        let d = self.domain.checked_dimension()?;
        match d {
            2 => self.domain.domain::<2>().map(drop)?,
            _ => self.domain.domain::<3>().map(drop)?,
        }
        self.validate_cloud()?;
        self.smoothing.rule(d)?;
        self.validate_mesh()?;
        self.validate_discretisation()?;
        self.problem.validate(d)?;
        self.validate_trace_elasticity(d)?;
        self.validate_solver()?;
        if let Some(study) = &self.study {
            study.validate()?;
        }
        Ok(())
    }

    fn validate_cloud(&self) -> PdeResult<()> {
        let cloud = &self.cloud;
        if cloud.file.is_some() {
            for (key, given) in [
                ("kind", cloud.kind.is_some()),
                ("n", cloud.n.is_some()),
                ("boundary_nodes", cloud.boundary_nodes.is_some()),
            ] {
                if given {
                    return Err(invalid(
                        format!("cloud.{key}"),
                        "a cloud `file` gives the nodes; remove `kind`, `n` and `boundary_nodes`",
                    ));
                }
            }
        }
        if cloud.kind == Some(Placement::BlueNoise) {
            return Err(invalid(
                "cloud.kind",
                "blue-noise clouds are placed by `meshless cloud --kind blue-noise --out FILE.csv`; \
                 give that file as `cloud.file`",
            ));
        }
        if cloud.n == Some(0) {
            return Err(invalid("cloud.n", "a cloud needs at least one node"));
        }
        Ok(())
    }

    fn validate_mesh(&self) -> PdeResult<()> {
        let weak = self.discretisation.is_nodal();
        let mesh = match (&self.mesh, weak) {
            (Some(_), true) => {
                return Err(invalid(
                    "mesh",
                    "the nodal formulations (`weak-boundary-nodes`, `trace`) integrate on the \
                     cloud, not on a mesh; remove the [mesh] table",
                ))
            }
            (None, true) => return Ok(()),
            (None, false) => {
                return Err(invalid(
                    "mesh",
                    format!(
                        "the formulation {:?} integrates on a mesh: add a [mesh] table",
                        self.discretisation.formulation
                    ),
                ))
            }
            (Some(mesh), false) => mesh,
        };
        let polygon = self.domain.is_polygon()
            && mesh.builder == MeshBuilder::Delaunay
            && mesh.file.is_none();
        if !(self.domain.is_box() || polygon) {
            return Err(invalid(
                "domain",
                "the mesh formulations take a `box` domain, or a 2-D `polygon` (with `holes`, \
                 or a `gmsh` boundary) meshed by `[mesh] builder = \"delaunay\"`; a ball or a \
                 box with `ball_holes` needs `formulation = \"weak-boundary-nodes\"` or \
                 `\"trace\"`",
            ));
        }
        mesh.validate(self.dimension())
    }

    fn validate_discretisation(&self) -> PdeResult<()> {
        let disc = &self.discretisation;
        if !(disc.penalty() > 0.0 && disc.penalty().is_finite()) {
            return Err(invalid(
                "discretisation.penalty",
                format!("must be a positive number, got {}", disc.penalty()),
            ));
        }
        check_delta("discretisation.stabilisation", disc.stabilisation)?;
        self.validate_weak()?;
        self.validate_consistent()?;
        self.validate_vsfem()?;
        if !(1..=2).contains(&disc.order) {
            return Err(invalid(
                "discretisation.order",
                format!("the MLS order must be 1 or 2, got {}", disc.order),
            ));
        }
        Ok(())
    }

    /// `nodal-vsfem`: the Poisson problem with linear MLS and a regular weight (the
    /// node-position derivatives of [`crate::ops::mls_position`]).
    fn validate_vsfem(&self) -> PdeResult<()> {
        let disc = &self.discretisation;
        if disc.formulation != FormulationName::NodalVsfem {
            return Ok(());
        }
        if matches!(self.problem, ProblemSetup::Elasticity(_)) {
            return Err(invalid(
                "discretisation.formulation",
                "`nodal-vsfem` is implemented for the Poisson problem only",
            ));
        }
        if disc.order != 1 {
            return Err(invalid(
                "discretisation.order",
                format!(
                    "`nodal-vsfem` needs linear MLS (order = 1), got {}",
                    disc.order
                ),
            ));
        }
        if disc.weight().is_singular() {
            return Err(invalid(
                "discretisation.weight",
                "`nodal-vsfem` needs a regular weight (the node-position derivatives of the \
                 singular-weight MLS are not defined at nodes)",
            ));
        }
        Ok(())
    }

    /// The keys of `efg-vc`: `consistency` only with it.
    fn validate_consistent(&self) -> PdeResult<()> {
        let disc = &self.discretisation;
        let consistent = disc.formulation == FormulationName::EfgVc;
        if disc.consistency.is_some() && !consistent {
            return Err(invalid(
                "discretisation.consistency",
                "only for `formulation = \"efg-vc\"`",
            ));
        }
        Ok(())
    }

    /// The keys of the weak form with boundary nodes: only with it, in range, and not the
    /// Nitsche-only `stabilisation`; a cloud without a boundary row refused; cracks refused by
    /// every formulation but `trace`, and `problem.crack_dirichlet` without cracks.
    fn validate_weak(&self) -> PdeResult<()> {
        let disc = &self.discretisation;
        let weak_keys = [
            ("gradient", disc.gradient.is_some()),
            ("correction", disc.correction.is_some()),
            ("taylor_delta", disc.taylor_delta.is_some()),
            ("taylor_alpha", disc.taylor_alpha.is_some()),
        ];
        if !self.domain.cracks.is_empty() && !disc.is_trace() {
            return Err(invalid(
                "domain.cracks",
                "cracks need `formulation = \"trace\"` (thesis §4.3.4, Fig. 4.16), the only \
                 formulation here with crack faces",
            ));
        }
        if !self.domain.cracks.is_empty() && matches!(self.problem, ProblemSetup::Elasticity(_)) {
            return Err(invalid(
                "domain.cracks",
                "the trace formulation has crack faces for Poisson problems only; elasticity \
                 on a cracked domain is not implemented yet",
            ));
        }
        if let ProblemSetup::Poisson(poisson) = &self.problem {
            if poisson.crack_dirichlet.is_some() && self.domain.cracks.is_empty() {
                return Err(invalid(
                    "problem.crack_dirichlet",
                    "selects crack faces, but the domain has no `cracks`",
                ));
            }
        }
        if !disc.is_nodal() {
            return match weak_keys.iter().find(|(_, given)| *given) {
                Some((key, _)) => Err(invalid(
                    format!("discretisation.{key}"),
                    "only for `formulation = \"weak-boundary-nodes\"` or `\"trace\"`",
                )),
                None => Ok(()),
            };
        }
        if disc.stabilisation != 0.0 {
            return Err(invalid(
                "discretisation.stabilisation",
                "the nodal formulations are stabilised by `taylor_delta` (4.33)",
            ));
        }
        if let Some(delta) = disc.taylor_delta {
            check_delta("discretisation.taylor_delta", delta)?;
        }
        if let Some(alpha) = disc.taylor_alpha {
            if !(alpha > 0.0 && alpha.is_finite()) {
                return Err(invalid(
                    "discretisation.taylor_alpha",
                    format!("must be a positive number, got {alpha}"),
                ));
            }
        }
        if let Some(CorrectionSetup::StokesTarget(target)) = disc.correction {
            if !(target > 0.0 && target.is_finite()) {
                return Err(invalid(
                    "discretisation.correction",
                    format!(
                        "a Stokes-error target must be a positive number (or \"none\", \
                         \"full\"), got {target}"
                    ),
                ));
            }
        }
        if disc.order != 1 {
            return Err(invalid(
                "discretisation.order",
                "the nodal formulations use linear gradients (order 1)",
            ));
        }
        if disc.is_trace() {
            if self.cloud.boundary_nodes.is_some() {
                return Err(invalid(
                    "cloud.boundary_nodes",
                    "the trace formulation places its boundary nodes on the edges that leave \
                     the domain (4.39); remove `boundary_nodes`",
                ));
            }
            return Ok(());
        }
        if self.cloud.boundary_nodes == Some(0) {
            return Err(invalid(
                "cloud.boundary_nodes",
                "the weak form with boundary nodes needs a boundary row",
            ));
        }
        Ok(())
    }

    /// The mechanics keys of elasticity: a partial `constrain` and `sif` (2-D only, checked
    /// against the domain) for the trace formulation and the Nitsche formulations of
    /// [`super::elasticity`], `stress_concentration` for those and the weak form.
    fn validate_trace_elasticity(&self, d: usize) -> PdeResult<()> {
        let ProblemSetup::Elasticity(e) = &self.problem else {
            return Ok(());
        };
        let partial = e.constrain.is_some_and(|c| c != Constraint::Full);
        let trace = self.discretisation.is_trace();
        let nitsche = matches!(
            self.discretisation.formulation.formulation(),
            Some(Formulation::NodalSfem | Formulation::Galerkin(_))
        );
        let weak = self.discretisation.is_weak();
        const TRACE_NITSCHE: &str = "`formulation = \"trace\"` (thesis §4.3.5) and the \
             Nitsche formulations `nodal-sfem`, `efg-gauss`, `efg-fmls`, `efg-dmls` (thesis §4.1.3)";
        let keys = [
            ("constrain", partial, trace || nitsche, TRACE_NITSCHE),
            (
                "stress_concentration",
                e.stress_concentration.is_some(),
                trace || nitsche || weak,
                "the trace, Nitsche (`nodal-sfem`, `efg-gauss`, `efg-fmls`, `efg-dmls`) and \
                 `weak-boundary-nodes` formulations",
            ),
            ("sif", e.sif.is_some(), trace || nitsche, TRACE_NITSCHE),
        ];
        if let Some((key, _, _, readers)) = keys.iter().find(|(_, given, read, _)| *given && !*read)
        {
            return Err(invalid(
                format!("problem.{key}"),
                format!("only for {readers}"),
            ));
        }
        if let Some(sif) = &e.sif {
            if d != 2 {
                return Err(invalid(
                    "problem.sif",
                    "the stress intensity factor of a crack tip is a 2-D quantity",
                ));
            }
            sif.check(&self.domain.domain::<2>()?)?;
        }
        match d {
            2 => e.concentration::<2>().map(drop),
            _ => e.concentration::<3>().map(drop),
        }
    }

    fn validate_solver(&self) -> PdeResult<()> {
        let solver = &self.solver;
        if !(solver.tolerance > 0.0 && solver.tolerance < 1.0) {
            return Err(invalid(
                "solver.tolerance",
                format!("must be in (0, 1), got {}", solver.tolerance),
            ));
        }
        if solver.max_iterations == 0 {
            return Err(invalid("solver.max_iterations", "must be at least 1"));
        }
        Ok(())
    }
}

fn check_delta(key: &str, delta: f64) -> PdeResult<()> {
    if delta >= 0.0 && delta.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            key,
            format!("the stabilisation δ must be a non-negative number, got {delta}"),
        ))
    }
}

impl StudySetup {
    /// At least two distinct sizes, at least one valid `δ`.
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] naming `study.sizes` or `study.stabilisations`.
    pub fn validate(&self) -> PdeResult<()> {
        check_sizes(&self.sizes)?;
        if let Some(deltas) = &self.stabilisations {
            check_deltas(deltas)?;
        }
        Ok(())
    }
}

/// Checks the cloud sizes of a study: at least two, all positive and distinct.
///
/// # Errors
/// [`PdeError::InvalidSetup`] naming `study.sizes`.
pub fn check_sizes(sizes: &[usize]) -> PdeResult<()> {
    if sizes.len() < 2 {
        return Err(invalid(
            "study.sizes",
            "a study needs at least two cloud sizes",
        ));
    }
    if sizes.contains(&0) {
        return Err(invalid("study.sizes", "cloud sizes must be positive"));
    }
    let mut sorted = sizes.to_vec();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(invalid(
            "study.sizes",
            format!(
                "the size {} appears twice: a rate is fitted over distinct clouds",
                w[0]
            ),
        ));
    }
    Ok(())
}

/// Checks the stabilisation coefficients of a study: at least one, each `δ ≥ 0`.
///
/// # Errors
/// [`PdeError::InvalidSetup`] naming `study.stabilisations`.
pub fn check_deltas(deltas: &[f64]) -> PdeResult<()> {
    if deltas.is_empty() {
        return Err(invalid(
            "study.stabilisations",
            "give at least one δ (or leave the key out)",
        ));
    }
    deltas
        .iter()
        .try_for_each(|&d| check_delta("study.stabilisations", d))
}

/// The exact solution (if any) of a set-up and its problem data.
pub type ParsedPoisson<const D: usize> = (
    Option<Arc<ExpressionSolution<D>>>,
    PoissonProblem<'static, D>,
);

impl PoissonSetup {
    /// The Dirichlet part of the crack faces (`crack_dirichlet`; none if absent).
    ///
    /// # Errors
    /// [`PdeError::Expression`] for a predicate that does not parse.
    pub fn crack_dirichlet<const D: usize>(&self) -> PdeResult<PointPredicate<'static, D>> {
        let part = self
            .crack_dirichlet
            .as_deref()
            .map(Predicate::<D>::parse)
            .transpose()
            .map_err(|error| PdeError::Expression {
                key: "problem.crack_dirichlet".into(),
                error,
            })?;
        Ok(Box::new(move |x| part.as_ref().is_some_and(|p| p.holds(x))))
    }

    /// Parses the expressions and checks that every datum is given or derivable.
    ///
    /// # Errors
    /// [`PdeError::Expression`] for an expression that does not parse, and
    /// [`PdeError::InvalidSetup`] for a missing datum or a bad diffusivity.
    pub fn parse<const D: usize>(&self) -> PdeResult<ParsedPoisson<D>> {
        let kappa = self.diffusivity;
        if !(kappa > 0.0 && kappa.is_finite()) {
            return Err(invalid(
                "problem.diffusivity",
                format!("must be a positive number, got {kappa}"),
            ));
        }
        let expression = |key: &'static str| {
            move |error| PdeError::Expression {
                key: format!("problem.{key}"),
                error,
            }
        };
        let exact = self
            .exact
            .as_deref()
            .map(ExpressionSolution::<D>::parse)
            .transpose()
            .map_err(expression("exact"))?
            .map(Arc::new);
        let coordinate = |key: &'static str, text: &Option<String>| {
            text.as_deref()
                .map(CoordinateExpression::<D>::parse)
                .transpose()
                .map_err(expression(key))
        };
        let source = coordinate("source", &self.source)?;
        let dirichlet = coordinate("dirichlet_data", &self.dirichlet_data)?;
        let flux = self
            .neumann_data
            .as_deref()
            .map(BoundaryExpression::<D>::parse)
            .transpose()
            .map_err(expression("neumann_data"))?;
        let part = self
            .neumann
            .as_deref()
            .map(Predicate::<D>::parse)
            .transpose()
            .map_err(expression("neumann"))?;
        if flux.is_some() && part.is_none() {
            return Err(invalid(
                "problem.neumann_data",
                "given but no Neumann part: add `neumann = \"<predicate>\"`",
            ));
        }

        let missing = |key: &str| {
            invalid(
                format!("problem.{key}"),
                "needed when there is no `exact` solution to derive it from",
            )
        };
        let source: ScalarField<'static, D> = match (source, &exact) {
            (Some(s), _) => Box::new(move |x| s.evaluate(x)),
            (None, Some(u)) => {
                let u = Arc::clone(u);
                Box::new(move |x| -kappa * u.laplacian(x))
            }
            (None, None) => return Err(missing("source")),
        };
        let dirichlet: ScalarField<'static, D> = match (dirichlet, &exact) {
            (Some(g), _) => Box::new(move |x| g.evaluate(x)),
            (None, Some(u)) => {
                let u = Arc::clone(u);
                Box::new(move |x| u.value(x))
            }
            (None, None) => return Err(missing("dirichlet_data")),
        };
        let neumann: BoundaryFlux<'static, D> = match (flux, &exact) {
            (Some(g), _) => Box::new(move |x, n| g.evaluate(x, n)),
            (None, Some(u)) => {
                let u = Arc::clone(u);
                Box::new(move |x, n| kappa * u.gradient(x).dot(n))
            }
            (None, None) if part.is_some() => return Err(missing("neumann_data")),
            (None, None) => Box::new(|_, _| 0.0),
        };
        let problem = PoissonProblem {
            diffusivity: kappa,
            source,
            dirichlet,
            neumann,
            is_neumann: Box::new(move |x| part.as_ref().is_some_and(|p| p.holds(x))),
        };
        Ok((exact, problem))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimal() -> Setup {
        let mut mesh = MeshSetup::cells_per_node(1.0);
        mesh.cells_per_node = None;
        mesh.size = Some(0.05);
        Setup::new(mesh, PoissonSetup::exact("x*y"))
    }

    fn key_of(setup: &Setup) -> String {
        match setup.validate() {
            Err(PdeError::InvalidSetup { key, .. }) | Err(PdeError::Expression { key, .. }) => key,
            other => panic!("expected an invalid set-up, got {other:?}"),
        }
    }

    #[test]
    fn a_minimal_setup_is_valid() {
        minimal().validate().unwrap();
    }

    #[test]
    fn bad_values_name_their_key() {
        let mut s = minimal();
        s.smoothing.h = Some(0.1);
        s.smoothing.factor = Some(4.0);
        assert_eq!(key_of(&s), "smoothing");
        let mut s = minimal();
        s.smoothing.factor = Some(f64::NAN);
        assert_eq!(key_of(&s), "smoothing.factor");
        let mut s = minimal();
        s.cloud.file = Some("nodes.csv".into());
        s.cloud.n = Some(100);
        assert_eq!(key_of(&s), "cloud.n");
        let mut s = minimal();
        s.mesh.as_mut().unwrap().cells_per_node = Some(2.0);
        assert_eq!(key_of(&s), "mesh");
        let mut s = minimal();
        s.mesh.as_mut().unwrap().size = None;
        s.mesh.as_mut().unwrap().cells_per_node = Some(0.0);
        assert_eq!(key_of(&s), "mesh.cells_per_node");
        let mut s = minimal();
        s.solver.tolerance = 10.0;
        assert_eq!(key_of(&s), "solver.tolerance");
        let mut s = minimal();
        s.discretisation.order = 3;
        assert_eq!(key_of(&s), "discretisation.order");
        let mut s = minimal();
        s.problem = PoissonSetup::exact("sin(").into();
        assert_eq!(key_of(&s), "problem.exact");
        let mut s = minimal();
        s.study = Some(StudySetup {
            sizes: vec![400, 900, 400],
            stabilisations: None,
        });
        assert_eq!(key_of(&s), "study.sizes");
    }

    #[test]
    fn the_schema_round_trips_through_json() {
        let s = minimal();
        let text = serde_json::to_string(&s).unwrap();
        let back: Setup = serde_json::from_str(&text).unwrap();
        assert_eq!(back, s);
    }
}
