//! The forces of App. G for SPH volumes, evaluated pair by pair on a neighbour list that is
//! reused over several steps (a Verlet list with a skin).
//!
//! For equal-mass SPH volumes `V_i = 1/Σ_j W_ij` ([`crate::volume::SphPairs`]) the node
//! derivatives are pair terms, `∂V_j/∂x_i = −V_j² ∇_i W_ij` (`j ≠ i`) and
//! `∂V_i/∂x_i = −Σ_{j≠i} V_i² ∇_i W_ij`, with `∇_i W_ij = ∇W_h(x_i − x_j)`, so the sums of
//! [`super::Fluid::evaluate`] over the sparse `∂V/∂X` become, per particle,
//!
//! `Σ_j P_j ∂V_j/∂x_i = −Σ_{j≠i} (P_i V_i² + P_j V_j²) ∇_i W_ij`,
//! `∂V_tot/∂x_i = −Σ_{j≠i} (V_i² + V_j²) ∇_i W_ij`,
//!
//! gathered per particle, in parallel, with no sparse matrix built: a first pass over the
//! neighbour list sums the volumes and keeps, per particle, the pairs within `h` with
//! `x_ij` and their kernel gradient factor; a second pass over those pairs gathers the
//! pressure, shifting and viscous forces. The result is [`super::Fluid::evaluate`]'s up to
//! round-off (the suite checks it to 1e-12); every pair term is exactly antisymmetric, so
//! momentum is conserved as before.
//!
//! The neighbour list holds the pairs within `h + s` (skin `s =` [`SKIN_RATIO`]` · h`, less where a periodic
//! box is too small for it) of the positions it was built at, and is rebuilt as soon as a
//! particle has moved `s/2` or more from there: until then every pair within `h` is on it
//! (`|x_ij| ≥ |x_ij^0| − |δ_i| − |δ_j| > h + s − s`), and the kernel vanishes beyond `h`.

use super::dynamics::{Evaluation, Fluid, PairForce, Space, Thermo, ViscousForm};
use crate::neighbors::{neighbor_graph, periodic_neighbor_graph, NeighborSearch};
use crate::sparse::Graph;
use crate::volume::wall_sph::{reflect, Ghost};
use crate::volume::{SphPairs, VolumeFunction, WallBox};
use crate::{Error, Point, Result};
use rayon::prelude::*;

/// The skin of the neighbour list over `h`.
pub const SKIN_RATIO: f64 = 0.2;

/// A neighbour list of radius `h + skin` and the positions it was built at, with, per
/// particle, the pairs found within `h` by the last evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct PairList<const D: usize> {
    graph: Graph,
    reference: Vec<Point<D>>,
    skin: f64,
    builds: usize,
    near: Vec<Vec<Near<D>>>,
    /// The mirror ghosts of a walled box (listed after the particles in `graph`), empty
    /// otherwise.
    ghosts: Vec<Ghost>,
}

/// A pair `(i, j)` within `h`: `j` (the source of a wall ghost), the axes the partner is
/// mirrored across (0 for `j` itself), `x_ij = x_i − x_j` and `∇_i W_ij = x_ij · gradient`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Near<const D: usize> {
    j: u32,
    mirror: u8,
    gradient: f64,
    xij: Point<D>,
}

impl<const D: usize> PairList<D> {
    /// How many times the list has been built.
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// The skin `s`: pairs within `h + s` are listed.
    pub fn skin(&self) -> f64 {
        self.skin
    }

    fn skin_for(pairs: &SphPairs<D>) -> f64 {
        let skin = SKIN_RATIO * pairs.h;
        match pairs.periodic_box {
            // The periodic search needs three cells of the radius per side.
            Some(b) => skin.min(b.lengths().min() / 3.0 - pairs.h).max(0.0),
            None => skin,
        }
    }

    fn build(pairs: &SphPairs<D>, points: &[Point<D>], builds: usize) -> Result<Self> {
        let skin = Self::skin_for(pairs);
        let radius = pairs.h + skin;
        let mut ghosts = Vec::new();
        let graph = match (pairs.periodic_box, pairs.walls) {
            (Some(b), _) => periodic_neighbor_graph(points, radius, b)?,
            (None, Some(walls)) => {
                // Every particle within h + s of a wall has its ghosts listed: until the list is
                // rebuilt, a ghost within h of a particle belongs to one of them.
                ghosts = walls.ghosts(points, radius);
                let all = walls.extended(points, &ghosts);
                neighbor_graph(&all, radius, NeighborSearch::CellList)?
            }
            (None, None) => neighbor_graph(points, radius, NeighborSearch::CellList)?,
        };
        Ok(PairList {
            graph,
            reference: points.to_vec(),
            skin,
            builds: builds + 1,
            near: vec![Vec::new(); points.len()],
            ghosts,
        })
    }

    /// Whether every pair within `h` of `points` is on the list: the same particles, none
    /// moved by `s/2` or more since the build.
    fn covers(&self, space: &Space<D>, points: &[Point<D>]) -> bool {
        if points.len() != self.reference.len() || self.skin == 0.0 {
            return false;
        }
        let limit = 0.25 * self.skin * self.skin;
        points
            .par_iter()
            .zip(&self.reference)
            .all(|(x, x0)| space.separation(x0, x).norm_squared() < limit)
    }
}

impl<const D: usize, V: VolumeFunction<D>> Fluid<D, V> {
    /// The SPH pair structure of the volumes when the pair evaluation applies: SPH volumes in
    /// this fluid's space with this fluid's kernel and `h`; `None` otherwise.
    pub fn sph_pairs(&self) -> Option<SphPairs<D>> {
        let pairs = self.volumes.sph_pairs()?;
        let same_space = match (self.space, pairs.periodic_box, pairs.walls) {
            (Space::Free, None, None) => true,
            (Space::Periodic(a), Some(b), None) => a == b,
            (Space::Walls(a), None, Some(b)) => a == b,
            _ => false,
        };
        (same_space && pairs.h == self.h && pairs.kernel == self.kernel).then_some(pairs)
    }

    /// [`Fluid::evaluate_with_thermo`] for a barotropic law.
    ///
    /// # Errors
    /// As [`Fluid::evaluate_with_thermo`].
    ///
    /// # Panics
    /// If the three slices differ in length.
    #[track_caller]
    pub fn evaluate_with(
        &self,
        list: &mut Option<PairList<D>>,
        positions: &[Point<D>],
        velocities: &[Point<D>],
        masses: &[f64],
    ) -> Result<Evaluation<D>> {
        self.evaluate_with_thermo(list, positions, velocities, masses, Thermo::Barotropic)
    }

    /// [`Fluid::evaluate_thermo`], pair by pair on `list` where [`Fluid::sph_pairs`] applies
    /// (building or rebuilding `list` when it does not cover `positions`), through the sparse
    /// `∂V/∂X` otherwise (`list` is then left alone).
    ///
    /// # Errors
    /// As [`Fluid::evaluate_thermo`]; [`Error::DuplicateNode`] for two particles at the same
    /// place.
    ///
    /// # Panics
    /// If the three slices differ in length.
    #[track_caller]
    pub fn evaluate_with_thermo(
        &self,
        list: &mut Option<PairList<D>>,
        positions: &[Point<D>],
        velocities: &[Point<D>],
        masses: &[f64],
        thermo: Thermo<'_>,
    ) -> Result<Evaluation<D>> {
        let Some(pairs) = self.sph_pairs() else {
            return self.evaluate_thermo(positions, velocities, masses, thermo);
        };
        if let Space::Walls(walls) = self.space {
            if let Some(i) = positions.iter().position(|x| !walls.contains(x)) {
                return Err(Error::InvalidSetting {
                    key: "boundary",
                    message: format!(
                        "particle {i} at {:?} has left the walled box (a time step too long?)",
                        positions[i].as_slice()
                    ),
                });
            }
        }
        assert_eq!(
            positions.len(),
            velocities.len(),
            "one velocity per particle"
        );
        assert_eq!(positions.len(), masses.len(), "one mass per particle");
        if !list.as_ref().is_some_and(|l| l.covers(&self.space, positions)) {
            let builds = list.as_ref().map_or(0, PairList::builds);
            *list = Some(PairList::build(&pairs, positions, builds)?);
        }
        let list = list.as_mut().expect("built above");
        self.evaluate_pairs(list, positions, velocities, masses, thermo)
    }

    fn evaluate_pairs(
        &self,
        list: &mut PairList<D>,
        x: &[Point<D>],
        v: &[Point<D>],
        m: &[f64],
        thermo: Thermo<'_>,
    ) -> Result<Evaluation<D>> {
        let (kernel, h, space) = (self.kernel, self.h, self.space);
        let (h2, inverse_h) = (h * h, 1.0 / h);
        let c = kernel.normalisation::<D>(h);
        let inverse_ch = 1.0 / (c * h);
        // V_i = c / Σ_j W(|x_ij|/h), the node itself included; the pairs within h and their
        // kernel gradients are kept for the force pass. In a box the positions are wrapped
        // first (the time loop keeps them wrapped: then this copies them), so that the
        // nearest image is one comparison per axis.
        let graph = &list.graph;
        let wrapped: Vec<Point<D>>;
        let (x_in, periodic) = match space {
            Space::Free | Space::Walls(_) => (x, None),
            Space::Periodic(b) => {
                wrapped = x.par_iter().map(|p| b.wrap(p)).collect();
                (&wrapped[..], Some(b))
            }
        };
        let n = x.len();
        let walls = match space {
            Space::Walls(b) => Some(b),
            _ => None,
        };
        let ghosts = &list.ghosts;
        // The partner k of the graph: its particle, the mirror and x_k − x_i.
        let partner = |i: usize, k: usize| -> (usize, u8, Point<D>) {
            if k < n {
                let d = x_in[k] - x_in[i];
                (k, 0, periodic.map_or(d, |b| b.minimum_image_within(&d)))
            } else {
                let g = &ghosts[k - n];
                let walls: WallBox<D> = walls.expect("ghosts only in a walled box");
                let s = g.source as usize;
                (s, g.mirror, walls.image(&x_in[s], g) - x_in[i])
            }
        };
        let volumes: Vec<f64> = list
            .near
            .par_iter_mut()
            .enumerate()
            .map(|(i, near)| {
                near.clear();
                let mut sum = 0.0;
                for &k in graph.row(i) {
                    // x_ij = x_i − x_j, exactly antisymmetric in (i, j) between particles.
                    let (j, mirror, d) = partner(i, k as usize);
                    let xij = -d;
                    let r2 = xij.norm_squared();
                    if r2 >= h2 {
                        continue;
                    }
                    if k as usize == i {
                        sum += kernel.profile(0.0);
                        continue;
                    }
                    if r2 == 0.0 {
                        return Err(Error::DuplicateNode {
                            first: i.min(j),
                            second: i.max(j),
                        });
                    }
                    let r = r2.sqrt();
                    let q = r * inverse_h;
                    sum += kernel.profile(q);
                    near.push(Near {
                        j: j as u32,
                        mirror,
                        gradient: kernel.derivative(q) * inverse_ch / r,
                        xij,
                    });
                }
                Ok(c / sum)
            })
            .collect::<Result<_>>()?;
        let densities: Vec<f64> = m.iter().zip(&volumes).map(|(m, v)| m / v).collect();
        let (pressures, energies, sound_speeds) = self.thermodynamics(&densities, thermo)?;
        let squares: Vec<(f64, f64)> = volumes
            .iter()
            .zip(&pressures)
            .map(|(v, p)| (v * v, p * v * v))
            .collect();
        let viscous = self.viscosity > 0.0;
        let artificial = self.artificial_viscosity > 0.0;
        let eta2 = 0.0025 * h2;
        let central = 2.0 * (D as f64 + 2.0);
        let record = self.records_pairs();
        let rows: Vec<([Point<D>; 3], f64, Vec<PairForce<D>>)> = list
            .near
            .par_iter()
            .enumerate()
            .map(|(i, near)| {
                let (mut pressure, mut shift, mut friction) = (
                    Point::<D>::zeros(),
                    Point::<D>::zeros(),
                    Point::<D>::zeros(),
                );
                let mut heat = 0.0;
                let mut recorded = Vec::new();
                for n in near {
                    let (j, xij) = (n.j as usize, n.xij);
                    let grad = xij * n.gradient;
                    pressure -= grad * (squares[i].1 + squares[j].1);
                    shift -= grad * (squares[i].0 + squares[j].0);
                    if !(viscous || artificial) {
                        continue;
                    }
                    // The viscous pair terms of Fluid::evaluate (dynamics module doc).
                    let r2 = xij.norm_squared();
                    let vij = v[i] - reflect(&v[j], n.mirror);
                    let approach = vij.dot(&xij) / (r2 + eta2);
                    let mut scale = 0.0;
                    let mut pair = Point::<D>::zeros();
                    if viscous {
                        let mu = self.viscosity * 0.5 * (densities[i] + densities[j]);
                        match self.viscous_form {
                            ViscousForm::Central => {
                                scale += central * mu * (volumes[i] * volumes[j]) * approach;
                            }
                            ViscousForm::Morris => {
                                let radial = xij.dot(&grad) / (r2 + eta2);
                                pair = vij * (2.0 * mu * (volumes[i] * volumes[j]) * radial);
                            }
                        }
                    }
                    if artificial && approach < 0.0 {
                        let sound = 0.5 * (sound_speeds[i] + sound_speeds[j]);
                        let pi = -self.artificial_viscosity * sound * (0.5 * h) * approach
                            / (0.5 * (densities[i] + densities[j]));
                        scale -= (m[i] * m[j]) * pi;
                    }
                    pair += grad * scale;
                    friction += pair;
                    heat -= 0.5 * pair.dot(&vij);
                    if record {
                        recorded.push(PairForce {
                            j: n.j,
                            mirror: n.mirror,
                            force: pair,
                        });
                    }
                }
                ([pressure, shift, friction], heat, recorded)
            })
            .collect();
        let pressure_forces = rows.iter().map(|r| r.0[0]).collect();
        let total_volume_gradient = rows.iter().map(|r| r.0[1]).collect();
        let viscous_forces: Vec<Point<D>> = rows.iter().map(|r| r.0[2]).collect();
        let heating = rows.iter().map(|r| r.1).collect();
        let conduction = if self.artificial_conductivity > 0.0 && !energies.is_empty() {
            let alpha = self.artificial_conductivity;
            list.near
                .par_iter()
                .enumerate()
                .map(|(i, near)| {
                    let mut rate = 0.0;
                    for n in near {
                        let j = n.j as usize;
                        let rho = 0.5 * (densities[i] + densities[j]);
                        let signal = ((pressures[i] - pressures[j]).abs() / rho).sqrt();
                        // ê_ij·∇_i W_ij = |x_ij| · gradient factor (negative).
                        let radial = n.xij.norm() * n.gradient;
                        rate += m[i] * m[j] * alpha * signal * (energies[i] - energies[j]) * radial
                            / rho;
                    }
                    rate
                })
                .collect()
        } else {
            Vec::new()
        };
        let viscous_pairs = if record {
            rows.into_iter().map(|r| r.2).collect()
        } else {
            Vec::new()
        };
        let dissipation = -v.iter().zip(&viscous_forces).map(|(v, f)| v.dot(f)).sum::<f64>();
        Ok(Evaluation {
            volumes,
            densities,
            pressures,
            energies,
            sound_speeds,
            pressure_forces,
            viscous_forces,
            dissipation,
            heating,
            total_volume_gradient,
            viscous_pairs,
            conduction,
        })
    }

    /// The pressure forces `−Σ_{j≠i} (P_i V_i² + P_j V_j²) ∇_i W_ij` for `pressures` over the
    /// pairs of the last evaluation on `list` (its volumes `volumes`).
    pub(crate) fn pair_pressure_forces(
        &self,
        list: &PairList<D>,
        volumes: &[f64],
        pressures: &[f64],
    ) -> Vec<Point<D>> {
        let squares: Vec<f64> = volumes.iter().zip(pressures).map(|(v, p)| p * v * v).collect();
        list.near
            .par_iter()
            .enumerate()
            .map(|(i, near)| {
                let mut f = Point::<D>::zeros();
                for n in near {
                    f -= n.xij * (n.gradient * (squares[i] + squares[n.j as usize]));
                }
                f
            })
            .collect()
    }
}
