//! The traversing-edge formulation with a discrete trace: no nodes placed on the boundary
//! (thesis §4.3.4, eqs. 4.35–4.50).
//!
//! A covering cloud `U` with its radius-`h` graph gives the interior nodes
//! `C̊ = {i ∈ U : x_i ∈ Ω}` (4.35) and, for every edge `(i, o)` from an interior node that
//! leaves `Ω` (4.38) — to an outside node, or to an interior node across a hole — a boundary
//! node `x_b = (1 − α_b) x_i + α_b x_o ∈ ∂Ω` (4.39) with its outward normal `n_b`, owned by
//! `i`. Boundary nodes carry no volume and no gradient row and are not unknowns. The gradient
//! (4.41) `V_i ∇_i f = Σ_{j ∈ C} A_ij f_j` is built on this clipped graph (the outside
//! neighbour replaced by `x_b`), and the boundary values are the discrete trace (4.42)
//!
//! `u_b = u_i + (x_b − x_i) · ∇_i u`, `i` the owner of `b`,
//!
//! except on the Dirichlet part, where `u_b = u_D(x_b)` (the space `H¹_{0,D}(C)` of 4.44).
//! Per owner this is a `|B(i) ∖ D|`-square system (static condensation), so `u = P u_C̊ + q`
//! with `P` the prolongation from the interior values and `q` the Dirichlet lift. Problem
//! (4.45) is then the SPD system on the interior nodes
//!
//! `Σ_{i∈C̊} κ ∇_i(Pu + q) · ∇_i(P v) V_i = Σ_{i∈C̊} V_i s_i v_i + Σ_{b∈∂C_N} |Γ_b| g(x_b, ν_b) (P v)_b`
//!
//! for every `v`, plus, when `δ > 0`, the Taylor edge stabilisation (4.33) on the edges of `C`
//! (it vanishes on the trace edges of Neumann nodes, and on affine fields). Compatibility
//! (4.46)–(4.47) — `Σ_{i∈C̊} A_ij = 0` for interior `j`, `A_{i(b),b} = Γ_b` for boundary `b` —
//! is enforced by the least-norm correction ([`crate::ops::correction`]) with these targets;
//! with it and a linear gradient an affine `u` is reproduced exactly (the patch test).
//!
//! Weights (4.48)–(4.49): the volumes are the Shepard integrals
//! `V_i = ∫_Ω W_h(x − x_i)/Σ_{j∈C̊} W_h(x − x_j) dx` on a Cartesian background grid of four
//! points per node spacing and axis, scaled so that `Σ_i V_i = |Ω|` (which removes the error
//! of the grid cells cut by `∂Ω`); the boundary weights are the Shepard integrals
//! `Γ_b = ∫_∂Ω W_h(x − x_b)/Σ_{b'} W_h(x − x_b') n dS` on a fine boundary sample,
//! projected onto Prop. 2.3 (least change) so that the correction is solvable;
//! `ν_b = Γ_b/|Γ_b|` is then the normal the Neumann datum sees. Accurate volumes matter: with
//! uniform ones `|Ω|/|C̊|` the quadrature error of the source on a Halton cloud is a flux
//! imbalance that a small Dirichlet part must absorb (measured: no convergence with the 20°
//! arc of Fig. 4.20).
//!
//! Cracks (Fig. 4.16, [`TraceCloud::with_cracks`]): an edge that crosses a crack before it
//! leaves `Ω` is severed there into a boundary node of each end (same point, opposite normals),
//! so no stencil couples the two faces (the visibility criterion); the faces are sampled on
//! both sides for (4.49), and their data are read on the owner's side
//! ([`TraceCloud::data_point`]). [`assemble_trace_with_cracks`] makes them Neumann unless a
//! predicate makes them Dirichlet.

use super::nitsche::finite;
use super::weak::{taylor_stabilisation, TaylorParams};
use super::{PdeError, PdeResult, PoissonProblem, SquaredSums};
use crate::geometry::{Crack, Domain};
use crate::kernel::{Kernel, Weight};
use crate::neighbors::{neighbor_graph, CellList, NeighborSearch};
use crate::ops::boundary::project_onto_prop_2_3;
use crate::ops::construction::{build_gradient, GradientKind};
use crate::ops::correction::{
    least_norm_correction_with, ConstraintSet, CorrectionError, CorrectionInfo, CorrectionParams,
};
use crate::ops::Operators;
use crate::solve::{OwnStack, SystemSolver};
use crate::sparse::{CsrMatrix, Graph, VecCsr};
use crate::{Error, Point, Result};
use nalgebra::{DMatrix, SMatrix};
use rayon::prelude::*;
use std::sync::Arc;

/// One interior node's clipped row: its interior columns, and the crossings `(x_b, n_b)` of
/// its edges that leave `Ω`.
type ClippedRow<const D: usize> = (Vec<u32>, Vec<(Point<D>, Point<D>, bool)>);

/// Where the data of a crack face are evaluated, relative to the domain's diameter
/// ([`TraceCloud::data_point`]).
pub const CRACK_SIDE_OFFSET: f64 = 1e-12;

/// The first crossing `(t, n)` of the segment `p → q` with a crack, `n` the crack's unit
/// normal oriented along `q − p` (`None` without cracks, or in 3-D where there are none).
fn first_crack_crossing<const D: usize>(
    cracks: &[Crack],
    p: &Point<D>,
    q: &Point<D>,
) -> Option<(f64, Point<D>)> {
    let plane = |x: &Point<D>| Point::<2>::new(x[0], x[1]);
    let (p2, q2) = (plane(p), plane(q));
    cracks
        .iter()
        .filter_map(|crack| {
            let t = crack.crossing(&p2, &q2)?;
            let n = crack.normal();
            let n = if n.dot(&(q2 - p2)) < 0.0 { -n } else { n };
            Some((t, Point::<D>::from_fn(|a, _| n[a])))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// Checks that the interior nodes of `cloud`, linked by the interior columns of the clipped
/// graph, form one connected component: the compatibility (4.47) of a part no edge reaches
/// would rest on its own boundary weights alone, which Prop. 2.3 balances only globally, and
/// the correction's system is singular on it.
///
/// # Errors
/// [`Error::DisconnectedCloud`] naming the first node of the smallest component.
fn check_connected<const D: usize>(cloud: &TraceCloud<D>) -> Result<()> {
    let n = cloud.n_interior;
    let mut component = vec![usize::MAX; n];
    // (size, first node) of each component.
    let mut components: Vec<(usize, usize)> = Vec::new();
    for seed in 0..n {
        if component[seed] != usize::MAX {
            continue;
        }
        let (mut stack, mut size) = (vec![seed], 0);
        component[seed] = components.len();
        while let Some(i) = stack.pop() {
            size += 1;
            for &j in cloud.graph.row(i).iter().filter(|&&j| (j as usize) < n) {
                if component[j as usize] == usize::MAX {
                    component[j as usize] = components.len();
                    stack.push(j as usize);
                }
            }
        }
        components.push((size, seed));
    }
    if components.len() <= 1 {
        return Ok(());
    }
    let largest = components.iter().map(|c| c.0).max().unwrap_or(0);
    let (size, node) = *components.iter().min_by_key(|c| c.0).expect("two components");
    Err(Error::DisconnectedCloud {
        components: components.len(),
        node,
        position: cloud.position(node),
        size,
        largest,
    })
}

/// The cloud `C = C̊ ∪ ∂C` of the trace formulation (4.35)–(4.39).
#[derive(Debug, Clone)]
pub struct TraceCloud<const D: usize> {
    /// The interior nodes (indices `0..n_interior`, in the cover's order), then the boundary
    /// nodes, grouped by owner.
    pub points: Vec<Point<D>>,
    /// `|C̊|`.
    pub n_interior: usize,
    /// The owner `i(b)` of each boundary node `b = n_interior + k` (entry `k`).
    pub owners: Vec<usize>,
    /// The outward unit normal `n_b` of each boundary node.
    pub normals: Vec<Point<D>>,
    /// The clipped graph: row `i ∈ C̊` holds its interior neighbours whose edge stays in `Ω`
    /// and crosses no crack (`i` included) and its own boundary nodes; boundary rows are empty.
    pub graph: Arc<Graph>,
    /// The cracks of the domain (2-D only; empty otherwise).
    pub cracks: Vec<Crack>,
    /// Whether each boundary node (in the order of `owners`) lies on a crack face.
    pub on_crack: Vec<bool>,
    /// How far the data of a crack-face node are evaluated off the crack, on its owner's side
    /// (see [`TraceCloud::data_point`]).
    pub crack_side_offset: f64,
}

impl<const D: usize> TraceCloud<D> {
    /// The trace cloud of the covering nodes `cover` in `domain` with support radius `h`:
    /// interior nodes strictly inside `Ω`, one boundary node at the first crossing of `∂Ω`
    /// of every edge from an interior node that leaves `Ω`.
    ///
    /// # Errors
    /// The neighbour search's ([`neighbor_graph`]: bad `h`, NaN or duplicate nodes);
    /// [`Error::EmptyCloud`] if no cover node is inside `domain`.
    pub fn new(
        cover: &[Point<D>],
        domain: &Domain<D>,
        h: f64,
        search: NeighborSearch,
    ) -> Result<Self> {
        Self::with_cracks(cover, domain, &[], h, search)
    }

    /// The trace cloud of a cracked domain (thesis Fig. 4.16): as [`TraceCloud::new`], and an
    /// edge `(i, o)` whose segment crosses a crack before it leaves `Ω` is severed at the
    /// crossing — `i` gets a boundary node there with the crack's unit normal oriented from
    /// `x_i` towards `x_o` (the outward normal of `i`'s face), and, the graph being symmetric,
    /// `o` (if interior) gets its own node at the same point with the opposite normal. This is
    /// the *visibility* criterion of meshless methods on cracks: a node's support is what it
    /// sees without crossing the crack, so no operator couples the two faces, and the severed
    /// edges end at boundary nodes which carry the crack faces' data. (The smoother
    /// diffraction criterion, which bends supports around a crack tip, is not needed here: the
    /// linear DMLS stencils stay full rank on each side, and the tip is a boundary point of
    /// both faces.)
    ///
    /// # Errors
    /// As [`TraceCloud::new`]; [`Error::Unsupported`] for cracks when `D ≠ 2`.
    pub fn with_cracks(
        cover: &[Point<D>],
        domain: &Domain<D>,
        cracks: &[Crack],
        h: f64,
        search: NeighborSearch,
    ) -> Result<Self> {
        if D != 2 && !cracks.is_empty() {
            return Err(Error::Unsupported(format!(
                "cracks are segments of a 2-D domain, not of a {D}-D one"
            )));
        }
        let graph = neighbor_graph(cover, h, search)?;
        let interior: Vec<usize> = (0..cover.len())
            .filter(|&k| domain.contains_with_margin(&cover[k], 0.0))
            .collect();
        if interior.is_empty() {
            return Err(Error::EmptyCloud);
        }
        let mut index = vec![u32::MAX; cover.len()];
        for (new, &k) in interior.iter().enumerate() {
            index[k] = new as u32;
        }
        let rows: Vec<ClippedRow<D>> = interior
            .par_iter()
            .map(|&k| {
                let p = &cover[k];
                let (mut columns, mut crossings) = (vec![index[k]], Vec::new());
                for &o in graph.row(k).iter().filter(|&&o| o as usize != k) {
                    let q = &cover[o as usize];
                    let inside = index[o as usize] != u32::MAX;
                    let boundary = domain.boundary_crossing(p, q, 0.0).map(|c| (c, false));
                    let crack = first_crack_crossing(cracks, p, q).map(|c| (c, true));
                    let first = match (boundary, crack) {
                        (Some(b), Some(c)) => Some(if c.0 .0 < b.0 .0 { c } else { b }),
                        (b, c) => b.or(c),
                    };
                    match first {
                        Some(((t, normal), on_crack)) => {
                            crossings.push((p + (q - p) * t, normal, on_crack))
                        }
                        None if inside => columns.push(index[o as usize]),
                        // An outside neighbour whose crossing round-off put at t > 1: dropped.
                        None => {}
                    }
                }
                columns.sort_unstable();
                (columns, crossings)
            })
            .collect();
        let n_interior = interior.len();
        let mut points: Vec<Point<D>> = interior.iter().map(|&k| cover[k]).collect();
        let (mut owners, mut normals, mut on_crack) = (Vec::new(), Vec::new(), Vec::new());
        let mut graph_rows = Vec::with_capacity(n_interior);
        for (i, (mut columns, crossings)) in rows.into_iter().enumerate() {
            for (x, n, crack) in crossings {
                columns.push(points.len() as u32);
                points.push(x);
                owners.push(i);
                normals.push(n);
                on_crack.push(crack);
            }
            graph_rows.push(columns);
        }
        graph_rows.resize(points.len(), Vec::new());
        Ok(TraceCloud {
            points,
            n_interior,
            owners,
            normals,
            graph: Arc::new(Graph::from_rows(graph_rows)),
            cracks: cracks.to_vec(),
            on_crack,
            crack_side_offset: CRACK_SIDE_OFFSET * {
                let (lower, upper) = domain.bounding_box();
                (upper - lower).norm()
            },
        })
    }

    /// Where the boundary data (Dirichlet value, Neumann flux, the predicates choosing
    /// between them) of boundary node `k` (its index in `owners`) are evaluated: at `x_b`,
    /// except on a crack face, where the two faces share `x_b` but a solution may jump:
    /// there at `x_b − η n_b`, on the owner's side, with `η` = `crack_side_offset`
    /// ([`CRACK_SIDE_OFFSET`] times the domain's diameter: far above the round-off of
    /// coordinates of order one, so that a jump written with `s/sqrt(s²)` picks its side, and
    /// small enough that a Dirichlet datum moves by less than the patch test's tolerance).
    pub fn data_point(&self, k: usize) -> Point<D> {
        let x = self.points[self.n_interior + k];
        if self.on_crack[k] {
            x - self.normals[k] * self.crack_side_offset
        } else {
            x
        }
    }

    /// `|∂C|`.
    pub fn n_boundary(&self) -> usize {
        self.owners.len()
    }

    /// The position of the covering node behind interior node `i` (for messages).
    fn position(&self, i: usize) -> Vec<f64> {
        self.points[i].as_slice().to_vec()
    }
}

/// The nodal operators of a trace cloud: `V` (zero on boundary nodes), the gradient `A` on the
/// clipped graph, the boundary weights `Γ_b` (vectors, `≈ Γ_b n_b`, projected onto Prop. 2.3).
#[derive(Debug, Clone)]
pub struct TraceOperators<const D: usize> {
    /// The cloud.
    pub cloud: TraceCloud<D>,
    /// `V_i = |Ω|/|C̊|` on interior nodes, 0 on boundary nodes (4.36).
    pub volumes: Vec<f64>,
    /// `A_ij`, rows of boundary nodes empty (4.41).
    pub gradient: VecCsr<D>,
    /// `Γ_b` of each boundary node, as a vector (4.40), in the order of `cloud.owners`.
    pub boundary: Vec<Point<D>>,
    /// What the correction did, if it ran.
    pub correction: Option<CorrectionInfo>,
}

/// The compatibility constraints (4.47): column sums `0` at interior nodes and `Γ_b` at
/// boundary nodes; the defect is weighted by `1/V_j` at interior nodes and by `1/V_{i(b)}` at
/// boundary nodes (which have no volume of their own).
struct TraversingEdges<'a, const D: usize> {
    operators: &'a TraceOperators<D>,
}

impl<const D: usize> ConstraintSet<D> for TraversingEdges<'_, D> {
    fn column_targets(&self) -> Vec<Point<D>> {
        let ops = self.operators;
        let mut targets = vec![Point::zeros(); ops.cloud.n_interior];
        targets.extend_from_slice(&ops.boundary);
        targets
    }

    fn defect_weights(&self) -> Vec<f64> {
        let ops = self.operators;
        let n = ops.cloud.n_interior;
        let mut weights: Vec<f64> = ops.volumes[..n].iter().map(|v| 1.0 / v).collect();
        weights.extend(ops.cloud.owners.iter().map(|&i| 1.0 / ops.volumes[i]));
        weights
    }

    fn target_name(&self) -> &'static str {
        "Σ_b Γ_b"
    }
}

impl<const D: usize> TraceOperators<D> {
    /// The operators of `cloud` in `domain`: Shepard volumes, the gradient `kind` (kernel
    /// `kernel`, support `h`) on the clipped graph (a boundary node gets its owner's volume
    /// in the constructions that weigh neighbours by volume), the Shepard boundary weights,
    /// and the least-norm correction for (4.47) if `correction` is given (the edge weights are
    /// the gradient's own: singular for singular DMLS, the kernel otherwise).
    ///
    /// # Errors
    /// [`CorrectionError::Data`] for a construction that fails (a node whose neighbourhood
    /// cannot support the basis, degenerate boundary weights) and, before a correction,
    /// [`Error::DisconnectedCloud`] for an interior graph in several components; the
    /// correction's.
    pub fn new(
        cloud: TraceCloud<D>,
        domain: &Domain<D>,
        h: f64,
        kind: GradientKind,
        kernel: Kernel,
        correction: Option<&CorrectionParams>,
    ) -> std::result::Result<Self, CorrectionError> {
        Self::new_with(cloud, domain, h, kind, kernel, correction, &OwnStack)
    }

    /// [`TraceOperators::new`] with the correction system solved by `engine`
    /// ([`crate::ops::correction::least_norm_correction_with`]).
    ///
    /// # Errors
    /// As [`TraceOperators::new`].
    pub fn new_with(
        cloud: TraceCloud<D>,
        domain: &Domain<D>,
        h: f64,
        kind: GradientKind,
        kernel: Kernel,
        correction: Option<&CorrectionParams>,
        engine: &dyn SystemSolver,
    ) -> std::result::Result<Self, CorrectionError> {
        let n = cloud.n_interior;
        let interior = shepard_volumes(&cloud.points[..n], domain, h, kernel)?;
        let owned = cloud.owners.iter().map(|&i| interior[i]);
        let construction_volumes: Vec<f64> = interior.iter().copied().chain(owned).collect();
        let gradient = build_gradient(
            kind,
            kernel,
            &cloud.points,
            &cloud.graph,
            &construction_volumes,
            h,
        )?;
        let mut volumes = construction_volumes;
        volumes[n..].fill(0.0);
        let boundary = boundary_weights(&cloud, domain, h, kernel, domain.measure())?;
        let mut operators = TraceOperators {
            cloud,
            volumes,
            gradient,
            boundary,
            correction: None,
        };
        if let Some(params) = correction {
            check_connected(&operators.cloud)?;
            let weight = match kind {
                GradientKind::Dmls { singular: true, .. } => Weight::Singular,
                _ => Weight::Regular(kernel),
            };
            let points = &operators.cloud.points;
            let edge_weight = |i: usize, k: usize| weight.value((points[k] - points[i]).norm() / h);
            let (corrected, info) = least_norm_correction_with(
                &operators.gradient,
                points,
                &operators.volumes,
                edge_weight,
                &TraversingEdges {
                    operators: &operators,
                },
                params,
                engine,
            )?;
            operators.gradient = corrected;
            operators.correction = Some(info);
        }
        Ok(operators)
    }
}

/// The Shepard volumes (4.48) of the interior nodes `points` (module doc): the grid of
/// `domain`'s bounding box with `4 (|Ω|/n)^{−1/D}` cells per unit length, the cell centres in
/// `Ω` weighing `W_h(x − x_i)/Σ_j W_h(x − x_j)` each, scaled to `Σ_i V_i = |Ω|`. Each node
/// gathers its own sum (deterministic for any thread count).
fn shepard_volumes<const D: usize>(
    points: &[Point<D>],
    domain: &Domain<D>,
    h: f64,
    kernel: Kernel,
) -> Result<Vec<f64>> {
    let spacing = (domain.measure() / points.len() as f64).powf(1.0 / D as f64) / 4.0;
    let (lower, upper) = domain.bounding_box();
    let counts: [usize; D] =
        std::array::from_fn(|a| ((upper[a] - lower[a]) / spacing).ceil().max(1.0) as usize);
    let step = Point::<D>::from_fn(|a, _| (upper[a] - lower[a]) / counts[a] as f64);
    let centre = |index: &[usize; D]| {
        Point::<D>::from_fn(|a, _| lower[a] + (index[a] as f64 + 0.5) * step[a])
    };
    let flat = |index: &[usize; D]| (0..D).rev().fold(0, |f, a| f * counts[a] + index[a]);
    let total: usize = counts.iter().product();
    let cells = CellList::new(points, h)?;
    let denominators: Vec<f64> = (0..total)
        .into_par_iter()
        .map(|mut g| {
            let index: [usize; D] = std::array::from_fn(|a| {
                let k = g % counts[a];
                g /= counts[a];
                k
            });
            let x = centre(&index);
            let mut sum = 0.0;
            if domain.contains(&x) {
                cells.for_each_within(&x, |_, r2| sum += kernel.profile(r2.sqrt() / h));
            }
            sum
        })
        .collect();
    let cell = step.iter().product::<f64>();
    let mut volumes: Vec<f64> = points
        .par_iter()
        .map(|x| {
            let range = |a: usize| {
                let lo = ((x[a] - h - lower[a]) / step[a]).floor().max(0.0) as usize;
                let hi = (((x[a] + h - lower[a]) / step[a]).ceil() as usize).min(counts[a]);
                (lo, hi.max(lo))
            };
            let ranges: [(usize, usize); D] = std::array::from_fn(range);
            if ranges.iter().any(|(lo, hi)| lo == hi) {
                return 0.0;
            }
            let mut index: [usize; D] = std::array::from_fn(|a| ranges[a].0);
            let mut volume = 0.0;
            'grid: loop {
                let denominator = denominators[flat(&index)];
                if denominator > 0.0 {
                    let q = (centre(&index) - x).norm() / h;
                    volume += cell * kernel.profile(q) / denominator;
                }
                for a in 0..D {
                    index[a] += 1;
                    if index[a] < ranges[a].1 {
                        continue 'grid;
                    }
                    index[a] = ranges[a].0;
                }
                break;
            }
            volume
        })
        .collect();
    let scale = domain.measure() / volumes.iter().sum::<f64>();
    volumes.iter_mut().for_each(|v| *v *= scale);
    Ok(volumes)
}

/// The Shepard boundary weights (4.49) `Γ_b = ∫_∂Ω φ_b n dS`, `φ_b` the Shepard partition of
/// unity of the boundary nodes, integrated with the boundary sample of
/// `domain` (at least 4 points per boundary node and 8 per `h^{D−1}`) and, at the same
/// spacing, both faces of every crack, projected onto Prop. 2.3 for the total volume
/// `total_volume`. A sample point shares its weight among the nodes within `h` whose normal
/// is within 120° of its own (`n_b · n_x > −1/2`), so that the two faces of a crack, which
/// share their points, integrate separately (elsewhere this excludes nothing at the
/// resolutions a cloud resolves). Each sample point contributes along its own normal, not the
/// node's: near a corner a node shares the measure of both faces, and `Γ_b` then carries the
/// flux of both (with the node's normal, the other face's measure was counted along the wrong
/// direction, an O(1) flux error within `h` of every Neumann corner).
fn boundary_weights<const D: usize>(
    cloud: &TraceCloud<D>,
    domain: &Domain<D>,
    h: f64,
    kernel: Kernel,
    total_volume: f64,
) -> Result<Vec<Point<D>>> {
    let n = cloud.n_interior;
    let nodes = &cloud.points[n..];
    let mut weights = vec![Point::<D>::zeros(); nodes.len()];
    if !nodes.is_empty() {
        let per_h = 8.0 * domain.boundary_measure() / h.powi(D as i32 - 1);
        let count = (4 * nodes.len()).max(per_h.ceil() as usize);
        let mut sample = domain.sample_boundary(count)?;
        let spacing = domain.boundary_measure() / count as f64;
        for crack in &cloud.cracks {
            let (a, b) = (crack.start, crack.end);
            let m = ((b - a).norm() / spacing).ceil().max(1.0) as usize;
            let normal = crack.normal();
            for k in 0..m {
                let x = a + (b - a) * ((k as f64 + 0.5) / m as f64);
                for side in [normal, -normal] {
                    sample.points.push(Point::from_fn(|c, _| x[c]));
                    sample.normals.push(Point::from_fn(|c, _| side[c]));
                    sample.weights.push((b - a).norm() / m as f64);
                }
            }
        }
        let cells = CellList::new(nodes, h)?;
        let mut near: Vec<(usize, f64)> = Vec::new();
        for ((x, normal), w) in sample.points.iter().zip(&sample.normals).zip(&sample.weights) {
            near.clear();
            cells.for_each_within(x, |b, r2| {
                if cloud.normals[b].dot(normal) > -0.5 {
                    near.push((b, kernel.profile(r2.sqrt() / h)));
                }
            });
            let total: f64 = near.iter().map(|(_, v)| v).sum();
            if total > 0.0 {
                for &(b, v) in &near {
                    weights[b] += normal * (w * v / total);
                }
            }
        }
    }
    let rows: Vec<usize> = (n..cloud.points.len()).collect();
    let mut gamma = VecCsr::diagonal(cloud.points.len(), &rows, weights);
    project_onto_prop_2_3(&mut gamma, &cloud.points, total_volume)?;
    Ok(gamma.values().to_vec())
}

/// The linear system (4.45) on the interior nodes and what recovers the full field.
#[derive(Debug, Clone)]
pub struct TraceSystem<const D: usize> {
    /// `Pᵀ K P` (plus the stabilisation), on the interior nodes.
    pub matrix: CsrMatrix,
    /// The right-hand side.
    pub rhs: Vec<f64>,
    /// `P`: the values on `C` from the interior values (`|C| × |C̊|`; identity on `C̊`,
    /// zero rows on the Dirichlet nodes).
    pub prolongation: CsrMatrix,
    /// `q`: the values on `C` of the Dirichlet data (zero on `C̊`).
    pub lift: Vec<f64>,
    /// The condensed gradient `(A P)_ik` on the interior nodes.
    pub condensed_gradient: [CsrMatrix; D],
    /// `(A q)_i`, so that `V_i ∇_i u = (A P u)_i + (A q)_i`.
    pub lift_gradient: Vec<Point<D>>,
    /// Whether each boundary node is on the Dirichlet part.
    pub dirichlet: Vec<bool>,
    /// Pure Neumann (no boundary node is Dirichlet): the trace of a constant is that constant,
    /// so `Pᵀ K P 1 = 0`, and the solve fixes the constant by the zero mean `Σ_i V_i u_i = 0`.
    pub floating_constant: bool,
}

impl<const D: usize> TraceSystem<D> {
    /// `u = P u_C̊ + q` on all of `C` from the interior values.
    pub fn full_field(&self, interior: &[f64]) -> Vec<f64> {
        self.prolongation
            .mul_vec(interior)
            .iter()
            .zip(&self.lift)
            .map(|(p, q)| p + q)
            .collect()
    }

    /// `∇_i u = V_i⁻¹ ((A P u)_i + (A q)_i)` on the interior nodes.
    pub fn gradient_of(&self, interior: &[f64], volumes: &[f64]) -> Vec<Point<D>> {
        let parts: Vec<Vec<f64>> =
            self.condensed_gradient.iter().map(|a| a.mul_vec(interior)).collect();
        (0..interior.len())
            .map(|i| (Point::from_fn(|a, _| parts[a][i]) + self.lift_gradient[i]) / volumes[i])
            .collect()
    }
}

/// A singular condensation system counts as singular below this smallest singular value
/// relative to `max(1, σ_max)` (its identity part has singular values of order one).
pub(crate) const CONDENSATION_TOLERANCE: f64 = 1e-10;

/// One owner's condensed trace: for each of its boundary nodes, the row of `P` over the
/// owner's interior columns and the lift `q_b`.
type OwnerRows = Vec<(Vec<f64>, f64)>;

/// Assembles (4.45) for `problem` on `operators` (module doc): the Dirichlet part is where
/// `problem.is_neumann` fails at `x_b`.
///
/// # Errors
/// [`PdeError::InvalidParameter`] for a non-positive diffusivity or `h`, `δ < 0`, `α ≤ 0`;
/// [`PdeError::SingularCondensation`] for an owner whose trace system cannot be solved;
/// [`PdeError::NonFiniteDatum`] for data that is not finite at a node.
pub fn assemble_trace<const D: usize>(
    operators: &TraceOperators<D>,
    h: f64,
    problem: &PoissonProblem<'_, D>,
    taylor: &TaylorParams,
) -> PdeResult<TraceSystem<D>> {
    assemble_trace_with_cracks(operators, h, problem, &|_| false, taylor)
}

/// [`assemble_trace`] on a cracked cloud: the crack-face nodes are Dirichlet where
/// `crack_dirichlet` holds and Neumann (traction-free unless the problem's flux says
/// otherwise) elsewhere; `problem.is_neumann` chooses on the rest of `∂Ω`. All boundary data
/// of a crack-face node are evaluated on its owner's side ([`TraceCloud::data_point`]).
///
/// # Errors
/// As [`assemble_trace`].
pub fn assemble_trace_with_cracks<const D: usize>(
    operators: &TraceOperators<D>,
    h: f64,
    problem: &PoissonProblem<'_, D>,
    crack_dirichlet: &(dyn Fn(&Point<D>) -> bool + Sync),
    taylor: &TaylorParams,
) -> PdeResult<TraceSystem<D>> {
    super::weak::check_parameters(h, problem.diffusivity, taylor)?;
    let cloud = &operators.cloud;
    let (n, points) = (cloud.n_interior, &cloud.points);
    let data_points: Vec<Point<D>> = (0..cloud.n_boundary()).map(|k| cloud.data_point(k)).collect();
    let dirichlet: Vec<bool> = data_points
        .iter()
        .zip(&cloud.on_crack)
        .map(|(x, &crack)| {
            if crack {
                crack_dirichlet(x)
            } else {
                !(problem.is_neumann)(x)
            }
        })
        .collect();
    let mut values = vec![0.0; cloud.n_boundary()];
    for (k, x) in data_points.iter().enumerate() {
        if dirichlet[k] {
            values[k] = finite("Dirichlet datum", x, (problem.dirichlet)(x))?;
        }
    }
    let owners: Vec<OwnerRows> = (0..n)
        .into_par_iter()
        .map(|i| condense_owner(operators, i, &dirichlet, &values))
        .collect::<PdeResult<_>>()?;

    // P, q, A P and A q, row by row.
    let mut p_rows: Vec<Vec<(u32, f64)>> = (0..n).map(|i| vec![(i as u32, 1.0)]).collect();
    let mut lift = vec![0.0; points.len()];
    let mut condensed_rows = vec![Vec::new(); n];
    let mut lift_gradient = vec![Point::<D>::zeros(); n];
    p_rows.resize(points.len(), Vec::new());
    for (i, rows) in owners.iter().enumerate() {
        let (columns, a) = operators.gradient.row(i);
        let split = columns.partition_point(|&c| (c as usize) < n);
        let mut condensed: Vec<Point<D>> = a[..split].to_vec();
        for ((&b, a_ib), (p, q)) in columns[split..].iter().zip(&a[split..]).zip(rows) {
            for (c, p_bk) in condensed.iter_mut().zip(p) {
                *c += a_ib * *p_bk;
            }
            lift_gradient[i] += a_ib * *q;
            lift[b as usize] = *q;
            p_rows[b as usize] = columns[..split]
                .iter()
                .zip(p)
                .filter(|(_, &v)| v != 0.0)
                .map(|(&k, &v)| (k, v))
                .collect();
        }
        condensed_rows[i] = columns[..split].iter().copied().zip(condensed).collect::<Vec<_>>();
    }
    let prolongation = CsrMatrix::from_rows(n, p_rows);
    let condensed_gradient: [CsrMatrix; D] = std::array::from_fn(|a| {
        CsrMatrix::from_rows(
            n,
            condensed_rows
                .iter()
                .map(|row| row.iter().map(|(k, g)| (*k, g[a])).collect())
                .collect(),
        )
    });

    let kappa = problem.diffusivity;
    let volumes = &operators.volumes[..n];
    let weights: Vec<f64> = volumes.iter().map(|v| kappa / v).collect();
    let pairs: Vec<(&CsrMatrix, &CsrMatrix)> = condensed_gradient.iter().map(|a| (a, a)).collect();
    let mut matrix = CsrMatrix::weighted_gram_sum(&pairs, &weights);
    let mut rhs: Vec<f64> = points[..n]
        .iter()
        .zip(volumes)
        .map(|(x, v)| Ok(v * finite("source", x, (problem.source)(x))?))
        .collect::<PdeResult<_>>()?;
    for (a, component) in condensed_gradient.iter().enumerate() {
        let flux: Vec<f64> = lift_gradient.iter().zip(&weights).map(|(g, w)| w * g[a]).collect();
        for (r, f) in rhs.iter_mut().zip(component.transpose_mul_vec(&flux)) {
            *r -= f;
        }
    }
    let mut neumann = vec![0.0; points.len()];
    for (k, x) in data_points.iter().enumerate() {
        let area = operators.boundary[k].norm();
        if !dirichlet[k] && area > 0.0 {
            let normal = operators.boundary[k] / area;
            neumann[n + k] = area * finite("Neumann datum", x, (problem.neumann)(x, &normal))?;
        }
    }
    for (r, f) in rhs.iter_mut().zip(prolongation.transpose_mul_vec(&neumann)) {
        *r += f;
    }
    if taylor.delta > 0.0 {
        let mut construction_volumes = operators.volumes.clone();
        for (k, &i) in cloud.owners.iter().enumerate() {
            construction_volumes[n + k] = volumes[i];
        }
        let full = Operators::new(
            construction_volumes,
            operators.gradient.clone(),
            VecCsr::zeros(points.len()),
        );
        let s = taylor_stabilisation(&full, points, h, kappa, taylor);
        let ones = vec![1.0; points.len()];
        let sp = CsrMatrix::weighted_gram(&s, &ones, &prolongation);
        matrix = matrix.linear_combination(
            1.0,
            &CsrMatrix::weighted_gram(&prolongation, &ones, &sp),
            1.0,
        );
        for (r, f) in rhs.iter_mut().zip(prolongation.transpose_mul_vec(&s.mul_vec(&lift))) {
            *r -= f;
        }
    }
    Ok(TraceSystem {
        matrix,
        rhs,
        prolongation,
        lift,
        condensed_gradient,
        lift_gradient,
        floating_constant: !dirichlet.contains(&true),
        dirichlet,
    })
}

/// The static condensation of owner `i` (module doc): with `d_b = x_b − x_i` and the free
/// (non-Dirichlet) nodes `F ⊂ B(i)`, solves
/// `u_b − d_b · V_i⁻¹ Σ_{b'∈F} A_ib' u_b' = u_i + d_b · V_i⁻¹ (Σ_{k∈C̊} A_ik u_k + Σ_{b'∈D} A_ib' u_D(x_b'))`
/// for `u_F` in terms of the interior values; a Dirichlet node has `P_b = 0`, `q_b = u_D(x_b)`.
fn condense_owner<const D: usize>(
    operators: &TraceOperators<D>,
    i: usize,
    dirichlet: &[bool],
    values: &[f64],
) -> PdeResult<OwnerRows> {
    let cloud = &operators.cloud;
    let n = cloud.n_interior;
    let (columns, a) = operators.gradient.row(i);
    let split = columns.partition_point(|&c| (c as usize) < n);
    let boundary: Vec<usize> = columns[split..].iter().map(|&b| b as usize - n).collect();
    let mut rows: OwnerRows = boundary.iter().map(|&b| (vec![0.0; split], values[b])).collect();
    let free: Vec<usize> = (0..boundary.len()).filter(|&r| !dirichlet[boundary[r]]).collect();
    if free.is_empty() {
        return Ok(rows);
    }
    let v = operators.volumes[i];
    let x_i = cloud.points[i];
    let offset = |r: usize| (cloud.points[n + boundary[r]] - x_i) / v;
    let known: Point<D> = (0..boundary.len())
        .filter(|&r| dirichlet[boundary[r]])
        .map(|r| a[split + r] * values[boundary[r]])
        .sum();
    let m = free.len();
    let lhs = DMatrix::from_fn(m, m, |r, s| {
        let delta = if r == s { 1.0 } else { 0.0 };
        delta - offset(free[r]).dot(&a[split + free[s]])
    });
    let rhs = DMatrix::from_fn(m, split + 1, |r, c| {
        let d = offset(free[r]);
        if c == split {
            d.dot(&known)
        } else {
            let own = if columns[c] as usize == i { 1.0 } else { 0.0 };
            own + d.dot(&a[c])
        }
    });
    let singular = lhs.singular_values();
    let (smallest, largest) = (singular.min(), singular.max());
    // Written so that a NaN singular value counts as singular.
    if smallest.is_nan() || smallest <= CONDENSATION_TOLERANCE * largest.max(1.0) {
        return Err(PdeError::SingularCondensation {
            node: i,
            position: cloud.position(i),
            boundary_nodes: boundary.len(),
            free_nodes: m,
            smallest_singular_value: smallest,
        });
    }
    let solution = lhs.lu().solve(&rhs).expect("a non-singular condensation system");
    for (r, &f) in free.iter().enumerate() {
        let row = &mut rows[f];
        row.0 = (0..split).map(|c| solution[(r, c)]).collect();
        row.1 = solution[(r, split)];
    }
    Ok(rows)
}

/// The Stokes error (4.50) of the trace formulation,
/// `sup_{v ∈ H¹_{0,D}(C), ‖v‖_{L²(C)} = 1} |Σ_{i∈C̊} V_i ∇_i v − Σ_b Γ_b v_b|`: with
/// `v = P v_C̊` this is `|Σ_k c_k v_k|` with `c = Pᵀ r`, `r_j = Σ_i A_ij − t_j` the defect of
/// (4.47), so the supremum is `(λ_max(Σ_k c_k c_kᵀ / V_k))^{1/2}`.
pub fn stokes_error<const D: usize>(operators: &TraceOperators<D>, system: &TraceSystem<D>) -> f64 {
    let defect = compatibility_defect(operators);
    let c: Vec<Vec<f64>> = (0..D)
        .map(|a| {
            let component: Vec<f64> = defect.iter().map(|r| r[a]).collect();
            system.prolongation.transpose_mul_vec(&component)
        })
        .collect();
    supremum(operators, &c)
}

/// The Stokes error (4.50) with Dirichlet data on all of `∂C`, which needs no problem: `P`
/// vanishes on the boundary nodes, so `c` is the defect of (4.47) at the interior nodes.
pub fn dirichlet_stokes_error<const D: usize>(operators: &TraceOperators<D>) -> f64 {
    let defect = compatibility_defect(operators);
    let n = operators.cloud.n_interior;
    let c: Vec<Vec<f64>> = (0..D).map(|a| defect[..n].iter().map(|r| r[a]).collect()).collect();
    supremum(operators, &c)
}

/// The defect of (4.47), `r_j = Σ_i A_ij − t_j`, on all of `C`.
pub(super) fn compatibility_defect<const D: usize>(operators: &TraceOperators<D>) -> Vec<Point<D>> {
    let n = operators.cloud.n_interior;
    let mut defect = operators.gradient.column_sums();
    for (r, t) in defect[n..].iter_mut().zip(&operators.boundary) {
        *r -= t;
    }
    defect
}

/// `(λ_max(Σ_k c_k c_kᵀ / V_k))^{1/2}` for the components `c[a][k]` on the interior nodes.
fn supremum<const D: usize>(operators: &TraceOperators<D>, c: &[Vec<f64>]) -> f64 {
    let n = operators.cloud.n_interior;
    let mut gram = SMatrix::<f64, D, D>::zeros();
    for (k, v) in operators.volumes[..n].iter().enumerate() {
        let ck = Point::<D>::from_fn(|a, _| c[a][k]);
        gram += ck * ck.transpose() / *v;
    }
    let gram = DMatrix::from_fn(D, D, |r, c| gram[(r, c)]);
    gram.symmetric_eigenvalues().max().max(0.0).sqrt()
}

/// The L² (4.11) and discrete H¹ error sums on the interior nodes of the solution `u` (the
/// interior values), against `value` and `gradient`; the discrete gradient includes the
/// Dirichlet lift.
pub fn error_sums<const D: usize>(
    operators: &TraceOperators<D>,
    system: &TraceSystem<D>,
    u: &[f64],
    value: &dyn Fn(&Point<D>) -> f64,
    gradient: &dyn Fn(&Point<D>) -> Point<D>,
) -> (SquaredSums, SquaredSums) {
    let n = operators.cloud.n_interior;
    let volumes = &operators.volumes[..n];
    let discrete = system.gradient_of(u, volumes);
    let (mut l2, mut h1) = (SquaredSums::default(), SquaredSums::default());
    for (i, x) in operators.cloud.points[..n].iter().enumerate() {
        let (e, g, v) = (value(x), gradient(x), volumes[i]);
        l2 = l2 + SquaredSums::from((v * (e - u[i]).powi(2), v * e * e, v));
        h1 = h1
            + SquaredSums::from((
                v * (g - discrete[i]).norm_squared(),
                v * g.norm_squared(),
                v,
            ));
    }
    (l2, h1)
}
