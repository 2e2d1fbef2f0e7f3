//! The names of the node placements, declared once for case files, the command line and
//! scripts, and the default size of a boundary row.

use super::CloudKind;
use crate::geometry::Domain;

/// How the nodes of a generated cloud are placed, by name (`cartesian`, `halton`,
/// `hammersley`, `random`, `jittered`, `blue-noise`); [`Placement::kind`] adds the seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Placement {
    /// [`CloudKind::Cartesian`].
    Cartesian,
    /// [`CloudKind::Halton`], skipping `seed` points.
    Halton,
    /// [`CloudKind::Hammersley`].
    Hammersley,
    /// [`CloudKind::Random`] with `seed`.
    Random,
    /// [`CloudKind::Jittered`] with `seed`.
    Jittered,
    /// Halton nodes moved by volume maximisation (thesis §3.6,
    /// [`crate::volume::placement::blue_noise`]); [`Placement::kind`] is its Halton start.
    BlueNoise,
}

impl Placement {
    /// The generator: `seed` seeds random and jittered clouds and is the number of skipped
    /// Halton points; `jitter` is the jitter amplitude in half-spacings.
    pub fn kind(self, seed: u64, jitter: f64) -> CloudKind {
        match self {
            Placement::Cartesian => CloudKind::Cartesian,
            Placement::Halton | Placement::BlueNoise => CloudKind::Halton { skip: seed },
            Placement::Hammersley => CloudKind::Hammersley,
            Placement::Random => CloudKind::Random { seed },
            Placement::Jittered => CloudKind::Jittered {
                amplitude: jitter,
                seed,
            },
        }
    }
}

/// The default size of a boundary row: the boundary measure over the node spacing `s^{D−1}`,
/// `s = (|Ω|/n)^{1/D}` (`4√n` on the unit square, as in thesis §4.3.1).
pub fn default_boundary_nodes<const D: usize>(domain: &Domain<D>, n_interior: usize) -> usize {
    let spacing = (domain.measure() / n_interior as f64).powf(1.0 / D as f64);
    (domain.boundary_measure() / spacing.powi(D as i32 - 1))
        .round()
        .max(1.0) as usize
}
