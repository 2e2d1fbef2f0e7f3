//! One entry point for every gradient construction, selected by value (as the CLI and the
//! studies do).

use super::mls::{dmls, fmls};
use super::sph::{renormalise_order0, renormalise_order1, sph_gradient};
use crate::kernel::{Kernel, Weight};
use crate::sparse::{Graph, VecCsr};
use crate::{Point, Result};
use std::sync::Arc;

/// A gradient construction of thesis Ch. 2 / App. D.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GradientKind {
    /// Plain SPH (eq. 2.44).
    Sph,
    /// SPH renormalised to order 0 (eq. 2.49).
    Rsph0,
    /// SPH renormalised to order 1 (eqs. 2.25–2.26).
    Rsph1,
    /// DMLS of order 1 or 2 (Def. D.5), regular or singular weight.
    Dmls { order: usize, singular: bool },
    /// FMLS of order 1 or 2 (Def. D.6).
    Fmls { order: usize },
}

impl GradientKind {
    /// The polynomial order the construction reproduces (0 for plain SPH, which reproduces
    /// nothing: it is reported as order 0 so that only `order0` is meaningful).
    pub fn order(self) -> usize {
        match self {
            GradientKind::Sph | GradientKind::Rsph0 => 0,
            GradientKind::Rsph1 => 1,
            GradientKind::Dmls { order, .. } | GradientKind::Fmls { order } => order,
        }
    }
}

/// Builds the gradient `A` of the given kind with kernel profile `kernel` (the SPH kernel, or
/// the regular least-squares weight). A row of `graph` without columns (a node without a
/// gradient row, such as a boundary node of the trace formulation, thesis eq. 4.41) stays
/// empty.
///
/// # Errors
/// As the individual constructions ([`dmls`], [`fmls`], [`renormalise_order1`]).
///
/// # Panics
/// If the lengths of `points`, `graph` and `volumes` disagree.
pub fn build_gradient<const D: usize>(
    kind: GradientKind,
    kernel: Kernel,
    points: &[Point<D>],
    graph: &Arc<Graph>,
    volumes: &[f64],
    h: f64,
) -> Result<VecCsr<D>> {
    match kind {
        GradientKind::Sph => sph_gradient(points, graph, volumes, h, kernel),
        GradientKind::Rsph0 => {
            renormalise_order0(&sph_gradient(points, graph, volumes, h, kernel)?)
        }
        GradientKind::Rsph1 => renormalise_order1(
            &sph_gradient(points, graph, volumes, h, kernel)?,
            points,
            volumes,
        ),
        GradientKind::Dmls { order, singular } => {
            let weight = if singular {
                Weight::Singular
            } else {
                Weight::Regular(kernel)
            };
            dmls(points, graph, volumes, h, order, weight)
        }
        GradientKind::Fmls { order } => fmls(points, graph, volumes, h, order, kernel),
    }
}
