//! One entry point for every volume function, selected by value (as the CLI does).

use super::{
    volume_operators, DeterminantBasis, DeterminantVolumes, RkhsDomainVolumes, RkhsVolumes,
    SphVolumes, VoronoiVolumes,
};
use crate::geometry::Domain;
use crate::kernel::Kernel;
use crate::ops::Operators;
use crate::sparse::VecCsr;
use crate::{Error, Point, Result};
use std::str::FromStr;

/// Largest cloud [`build_volume_operators`] gives to the dense RKHS volumes (`n²` coefficients,
/// `O(n³)` factorisations).
pub const RKHS_MAX_NODES: usize = 4000;

/// A volume function of thesis Ch. 3 / App. D.4, E, F.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VolumeKind {
    /// SPH volumes `m_i/ρ_i` (§3.5).
    Sph,
    /// Determinant volumes D.14 on the frozen graph of radius `h`.
    Determinant,
    /// Determinant volumes D.15 (affine basis) on the frozen graph of radius `h`.
    DeterminantAffine,
    /// Voronoi volumes clipped to a 2-D box or polygon (App. F).
    Voronoi,
    /// RKHS volumes of order 1 on a 2-D box or polygon (App. E, Def. E.3), dense, compatible.
    Rkhs,
    /// RKHS volumes of order 0 on `R^D`, `K V = 1` (App. E.1, "implicit SPH"), dense.
    RkhsImplicitSph,
}

impl VolumeKind {
    /// Every kind, in the order of the names.
    pub const ALL: [VolumeKind; 6] = [
        VolumeKind::Sph,
        VolumeKind::Determinant,
        VolumeKind::DeterminantAffine,
        VolumeKind::Voronoi,
        VolumeKind::Rkhs,
        VolumeKind::RkhsImplicitSph,
    ];

    /// Whether the kind is defined in 2-D only (on a box or polygon).
    pub fn is_planar(self) -> bool {
        matches!(self, VolumeKind::Voronoi | VolumeKind::Rkhs)
    }

    /// The name [`FromStr`] accepts.
    pub fn name(self) -> &'static str {
        match self {
            VolumeKind::Sph => "sph",
            VolumeKind::Determinant => "det",
            VolumeKind::DeterminantAffine => "det-affine",
            VolumeKind::Voronoi => "voronoi",
            VolumeKind::Rkhs => "rkhs",
            VolumeKind::RkhsImplicitSph => "rkhs-implicit",
        }
    }
}

impl FromStr for VolumeKind {
    type Err = Error;

    /// # Errors
    /// [`Error::Unsupported`] naming the accepted values.
    fn from_str(s: &str) -> Result<Self> {
        VolumeKind::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            let names: Vec<&str> = VolumeKind::ALL.iter().map(|k| k.name()).collect();
            Error::Unsupported(format!(
                "unknown volume function {s:?}; expected one of {}",
                names.join(", ")
            ))
        })
    }
}

/// The volume-based triple (Defs. 3.4, 3.6, 3.7) of `kind` on `points` in `domain`, with
/// kernel `kernel` of support `h` (SPH, RKHS, and the frozen weights of the determinant
/// volumes; Voronoi uses neither).
///
/// # Errors
/// As the volume functions; [`Error::Unsupported`] for a planar kind outside 2-D or on a ball,
/// and for the RKHS kinds on more than [`RKHS_MAX_NODES`] nodes.
pub fn build_volume_operators<const D: usize>(
    kind: VolumeKind,
    points: &[Point<D>],
    domain: &Domain<D>,
    h: f64,
    kernel: Kernel,
) -> Result<Operators<D>> {
    match kind {
        VolumeKind::Sph => volume_operators(&SphVolumes::new(h, kernel)?, points),
        VolumeKind::Determinant | VolumeKind::DeterminantAffine => {
            let basis = if kind == VolumeKind::Determinant {
                DeterminantBasis::Centred
            } else {
                DeterminantBasis::Affine
            };
            volume_operators(
                &DeterminantVolumes::from_kernel(points, h, kernel, basis)?,
                points,
            )
        }
        VolumeKind::Rkhs | VolumeKind::RkhsImplicitSph if points.len() > RKHS_MAX_NODES => {
            Err(Error::Unsupported(format!(
                "RKHS volumes are dense: {} nodes is more than the {RKHS_MAX_NODES} allowed",
                points.len()
            )))
        }
        VolumeKind::RkhsImplicitSph => volume_operators(&RkhsVolumes::new(h, kernel)?, points),
        VolumeKind::Rkhs => planar_operators(points, domain, |domain, points| {
            volume_operators(&RkhsDomainVolumes::new(domain, h, kernel)?, points)
        }),
        VolumeKind::Voronoi => planar_operators(points, domain, |domain, points| {
            volume_operators(&VoronoiVolumes::new(domain)?, points)
        }),
    }
}

/// A 2-D construction for a `D` that is 2 at run time: the points, domain and coefficients are
/// copied between `R^D` and `R^2`.
fn planar_operators<const D: usize>(
    points: &[Point<D>],
    domain: &Domain<D>,
    build: impl FnOnce(&Domain<2>, &[Point<2>]) -> Result<Operators<2>>,
) -> Result<Operators<D>> {
    if D != 2 {
        return Err(Error::Unsupported(format!(
            "this volume function is implemented in 2-D only, not {D}-D"
        )));
    }
    let plane = |p: &Point<D>| Point::<2>::new(p[0], p[1]);
    let domain = match domain {
        Domain::Box { lower, upper } => Domain::Box {
            lower: plane(lower),
            upper: plane(upper),
        },
        Domain::Polygon(polygon) => Domain::Polygon(polygon.clone()),
        Domain::Ball { .. } | Domain::PerforatedBox(_) | Domain::BallHoles(_) => {
            return Err(Error::Unsupported(
                "this volume function needs a polygonal domain (box or polygon), not a ball or \
                 a box or ball with holes"
                    .into(),
            ))
        }
    };
    let planar: Vec<Point<2>> = points.iter().map(plane).collect();
    let ops = build(&domain, &planar)?;
    let lift = |a: &VecCsr<2>| {
        let values = a.values().iter().map(|v| Point::<D>::from_fn(|k, _| v[k])).collect();
        VecCsr::new(a.graph().clone(), values)
    };
    Ok(Operators::new(
        ops.volumes.clone(),
        lift(&ops.gradient),
        lift(&ops.boundary),
    ))
}
