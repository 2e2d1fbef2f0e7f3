//! Node placement for approximate compatibility (thesis §3.6): since
//! `V_i ∇*_i 1 = −∂V_tot/∂x_i` (Cor. 3.12), moving the nodes up the gradient of the total SPH
//! volume lowers the Stokes error `‖∇*1‖_{L²(C)}` and spreads the nodes evenly ("blue noise").
//!
//! - [`optimise_placement`]: the gradient flow `dx_i/dt = ∂V_tot/∂x_i` (eq. 3.71), explicit
//!   Euler steps whose length adapts (grown after an accepted step, halved and retried when
//!   `V_tot` would not increase or a node would leave `Ω`), so `V_tot` increases monotonically;
//!   it stops at a Stokes-error target.
//! - [`blue_noise`]: Halton nodes inside motionless confinement layers, then
//!   [`optimise_placement`] (the setting of Fig. 3.4).
//! - [`shifting_velocity`] (ALE shifting, eq. 3.72) and [`background_pressure_step`]
//!   (eq. 3.73) for Lagrangian schemes.
//!
//! The thesis gives no step size, kernel, `h` or layer spacing, and does not say whether the
//! confinement nodes enter the Stokes norm (digest flag 8). Here the layers are lattice nodes at
//! the mean spacing `(|Ω|/n)^{1/D}` and the norm runs over the movable nodes only (the layer
//! nodes cannot move, so their defect could never vanish).

use super::sph::SphVolumes;
use crate::cloud::{CloudKind, PointCloud};
use crate::geometry::Domain;
use crate::kernel::Kernel;
use crate::progress::{Progress, ProgressSink};
use crate::sum::deterministic_reduce;
use crate::{Error, Point, Result};
use rayon::prelude::*;
use serde::Serialize;

/// Stopping and step rules of [`optimise_placement`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct PlacementParams {
    /// Stop once the Stokes error of the movable nodes is at most this.
    pub stokes_target: f64,
    /// Give up after this many accepted steps.
    pub max_iterations: usize,
    /// Displacement of the fastest node in the first step, in units of `h`.
    pub initial_displacement: f64,
}

impl Default for PlacementParams {
    fn default() -> Self {
        PlacementParams {
            stokes_target: 1.0,
            max_iterations: 100_000,
            initial_displacement: 0.02,
        }
    }
}

/// What [`optimise_placement`] did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlacementInfo {
    /// Accepted steps.
    pub iterations: usize,
    /// Trial steps rejected (and retried with half the step).
    pub rejected_steps: usize,
    /// Stokes error of the movable nodes before the first step.
    pub stokes_initial: f64,
    /// Stokes error of the movable nodes at the end.
    pub stokes_final: f64,
    /// `V_tot` (all nodes) before the first step.
    pub total_volume_initial: f64,
    /// `V_tot` (all nodes) at the end.
    pub total_volume_final: f64,
    /// Whether the target was reached.
    pub converged: bool,
}

/// The Stokes error `(Σ_i |g_i|²/V_i)^{1/2}` over the first `n_movable` nodes, with
/// `g = ∂V_tot/∂x = −V ∇*1`.
pub(crate) fn stokes_error_of<const D: usize>(
    volumes: &[f64],
    gradient: &[Point<D>],
    n_movable: usize,
) -> f64 {
    gradient[..n_movable]
        .iter()
        .zip(volumes)
        .map(|(g, v)| g.norm_squared() / v)
        .sum::<f64>()
        .sqrt()
}

/// Moves the first `n_movable` nodes of `points` up the gradient of the total SPH volume
/// (eq. 3.71) until their Stokes error `‖∇*1‖` reaches `params.stokes_target`; the other nodes
/// stay fixed. Each accepted step increases `V_tot` and keeps every movable node in `domain`;
/// `progress` hears of each accepted step.
///
/// # Errors
/// As [`SphVolumes::total_volume_gradient`]; [`Error::Unsupported`] if a movable node starts
/// outside `domain`.
///
/// # Panics
/// If `n_movable > points.len()`.
pub fn optimise_placement<const D: usize>(
    sph: &SphVolumes,
    points: &mut [Point<D>],
    n_movable: usize,
    domain: &Domain<D>,
    params: &PlacementParams,
    progress: &dyn ProgressSink,
) -> Result<PlacementInfo> {
    assert!(n_movable <= points.len(), "more movable nodes than nodes");
    if let Some(node) = points[..n_movable].iter().position(|p| !domain.contains(p)) {
        return Err(Error::Unsupported(format!(
            "movable node {node} starts outside the domain"
        )));
    }
    let mut state = sph.total_volume_gradient(points)?;
    let mut total: f64 = state.volumes.iter().sum();
    let mut stokes = stokes_error_of(&state.volumes, &state.gradient, n_movable);
    let mut info = PlacementInfo {
        iterations: 0,
        rejected_steps: 0,
        stokes_initial: stokes,
        stokes_final: stokes,
        total_volume_initial: total,
        total_volume_final: total,
        converged: stokes <= params.stokes_target,
    };
    let h = sph.smoothing_length();
    let fastest = |g: &[Point<D>]| g[..n_movable].iter().map(|g| g.norm()).fold(0.0, f64::max);
    let mut step =
        params.initial_displacement * h / fastest(&state.gradient).max(f64::MIN_POSITIVE);
    let mut trial = points.to_vec();
    while !info.converged && info.iterations < params.max_iterations {
        // Below this step the displacement is lost in the coordinates' round-off.
        if step * fastest(&state.gradient) < 1e-13 * h {
            break;
        }
        trial[..n_movable]
            .par_iter_mut()
            .zip(&points[..n_movable])
            .zip(&state.gradient[..n_movable])
            .for_each(|((t, x), g)| *t = x + g * step);
        let inside = trial[..n_movable].par_iter().all(|p| domain.contains(p));
        let next = if inside {
            Some(sph.total_volume_gradient(&trial)?)
        } else {
            None
        };
        match next {
            Some(next) if next.volumes.iter().sum::<f64>() > total => {
                // Barzilai–Borwein: with s = Δx = τ g_old and y = Δg, the step −s·s/s·y is
                // the inverse of the curvature of V_tot along s (negative near a maximum).
                // A fixed association: a work-stealing reduction would change the last bits of
                // the step, and so the cloud, from one run to the next.
                let (ss, sy) = deterministic_reduce(
                    n_movable,
                    (0.0, 0.0),
                    |i| {
                        let (old, new) = (state.gradient[i], next.gradient[i]);
                        (
                            old.norm_squared() * step * step,
                            old.dot(&(new - old)) * step,
                        )
                    },
                    |a, b| (a.0 + b.0, a.1 + b.1),
                );
                step = if sy < 0.0 {
                    (-ss / sy).min(4.0 * step)
                } else {
                    2.0 * step
                };
                points[..n_movable].copy_from_slice(&trial[..n_movable]);
                total = next.volumes.iter().sum();
                stokes = stokes_error_of(&next.volumes, &next.gradient, n_movable);
                state = next;
                info.iterations += 1;
                progress.report(Progress::Step {
                    what: "step",
                    done: info.iterations,
                    total: params.max_iterations,
                });
                info.converged = stokes <= params.stokes_target;
            }
            _ => {
                info.rejected_steps += 1;
                step *= 0.5;
            }
        }
    }
    info.stokes_final = stokes;
    info.total_volume_final = total;
    Ok(info)
}

/// Settings of [`blue_noise`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct BlueNoiseParams {
    /// Number of confinement layers around `Ω` (two in Fig. 3.4).
    pub layers: usize,
    /// `h` divided by the mean spacing `(|Ω|/n)^{1/D}`.
    pub smoothing_ratio: f64,
    /// The SPH kernel.
    pub kernel: Kernel,
    /// Stopping and step rules.
    pub placement: PlacementParams,
    /// Halton points skipped by the starting cloud (the seed of a blue-noise cloud).
    pub halton_skip: u64,
}

impl Default for BlueNoiseParams {
    fn default() -> Self {
        BlueNoiseParams {
            halton_skip: 0,
            layers: 2,
            smoothing_ratio: 2.5,
            kernel: Kernel::WendlandC2,
            placement: PlacementParams::default(),
        }
    }
}

/// A blue-noise cloud: the optimised interior nodes and the motionless layers around `Ω`.
#[derive(Debug, Clone, PartialEq)]
pub struct BlueNoiseCloud<const D: usize> {
    /// The `n` optimised nodes, all in `Ω`.
    pub interior: PointCloud<D>,
    /// The confinement layers (outside `Ω`).
    pub layers: Vec<Point<D>>,
    /// The smoothing length used.
    pub h: f64,
    /// What the optimisation did.
    pub info: PlacementInfo,
}

/// The summary the CLI prints for a blue-noise cloud (stable snake_case keys).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BlueNoiseReport {
    /// Number of optimised nodes.
    pub n: usize,
    /// Accepted ascent steps.
    pub iterations: usize,
    /// Stokes error of the Halton start.
    pub stokes_initial: f64,
    /// Stokes error at the end.
    pub stokes_final: f64,
    /// Separation distance of the optimised nodes (Def. 2.2).
    pub separation: f64,
    /// Fill distance of the optimised nodes in `Ω` (Def. 2.2, estimated on a lattice).
    pub fill: f64,
}

impl<const D: usize> BlueNoiseCloud<D> {
    /// This cloud, if its placement reached the Stokes-error `target` it was placed with
    /// (`params.placement.stokes_target` of [`blue_noise`]).
    ///
    /// # Errors
    /// [`Error::PlacementNotConverged`] if the placement stopped above `target`.
    pub fn converged(self, target: f64) -> Result<Self> {
        if self.info.converged {
            Ok(self)
        } else {
            Err(Error::PlacementNotConverged {
                stokes: self.info.stokes_final,
                iterations: self.info.iterations,
                target,
            })
        }
    }

    /// The report of this cloud in `domain`.
    ///
    /// # Errors
    /// As [`PointCloud::separation_distance`] and [`PointCloud::fill_distance`].
    pub fn report(&self, domain: &Domain<D>) -> Result<BlueNoiseReport> {
        Ok(BlueNoiseReport {
            n: self.interior.n_nodes(),
            iterations: self.info.iterations,
            stokes_initial: self.info.stokes_initial,
            stokes_final: self.info.stokes_final,
            separation: self.interior.separation_distance()?,
            fill: self.interior.fill_distance(domain)?,
        })
    }
}

/// `n` Halton nodes in `domain` inside `params.layers` motionless layers, moved by
/// [`optimise_placement`] (thesis §3.6, Fig. 3.4).
///
/// # Errors
/// As [`PointCloud::generate`] and [`optimise_placement`]; [`Error::InvalidLength`] for a
/// non-positive smoothing ratio.
pub fn blue_noise<const D: usize>(
    domain: &Domain<D>,
    n: usize,
    params: &BlueNoiseParams,
    progress: &dyn ProgressSink,
) -> Result<BlueNoiseCloud<D>> {
    if !(params.smoothing_ratio.is_finite() && params.smoothing_ratio > 0.0) {
        return Err(Error::InvalidLength {
            name: "smoothing ratio",
            value: params.smoothing_ratio,
        });
    }
    let start = CloudKind::Halton {
        skip: params.halton_skip,
    };
    let interior = PointCloud::generate(domain, start, n)?;
    let spacing = (domain.measure() / n as f64).powf(1.0 / D as f64);
    let layers = confinement_layers(domain, spacing, params.layers);
    let h = params.smoothing_ratio * spacing;
    let sph = SphVolumes::new(h, params.kernel)?;
    let mut points = interior.points;
    points.extend_from_slice(&layers);
    let info = optimise_placement(&sph, &mut points, n, domain, &params.placement, progress)?;
    points.truncate(n);
    Ok(BlueNoiseCloud {
        interior: PointCloud::new(points),
        layers,
        h,
        info,
    })
}

/// The nodes of a lattice of spacing about `spacing`, aligned with the bounding box of `domain`,
/// that lie outside `domain` within `layers` spacings of it (for a box: exactly `layers` rows of
/// cell centres around it).
pub fn confinement_layers<const D: usize>(
    domain: &Domain<D>,
    spacing: f64,
    layers: usize,
) -> Vec<Point<D>> {
    let (lower, upper) = domain.bounding_box();
    let counts: [usize; D] =
        std::array::from_fn(|a| (((upper[a] - lower[a]) / spacing).round() as usize).max(1));
    let steps = Point::<D>::from_fn(|a, _| (upper[a] - lower[a]) / counts[a] as f64);
    let reach = layers as f64 * steps.max();
    let layers = layers as i64;
    let mut index: [i64; D] = [-layers; D];
    let mut out = Vec::new();
    loop {
        let p = Point::<D>::from_fn(|a, _| lower[a] + (index[a] as f64 + 0.5) * steps[a]);
        let near = match domain {
            Domain::Box { .. } => true,
            Domain::Ball { centre, radius } => (p - centre).norm() < radius + reach,
            Domain::Polygon(polygon) => polygon.distance_to_boundary([p[0], p[1]]) < reach,
            Domain::PerforatedBox(plate) => plate.distance_to_boundary([p[0], p[1]]) < reach,
            Domain::BallHoles(holed) => holed.signed_distance(&p).abs() < reach,
        };
        if near && !domain.contains(&p) {
            out.push(p);
        }
        let mut a = 0;
        loop {
            if a == D {
                return out;
            }
            index[a] += 1;
            if index[a] < counts[a] as i64 + layers {
                break;
            }
            index[a] = -layers;
            a += 1;
        }
    }
}

/// The ALE shifting velocity `c_i = −α V_i ∇*_i 1 = α ∂V_tot/∂x_i` of eq. 3.72, to be added
/// to the material velocity: `dx_i/dt = v_i + c_i`.
///
/// # Errors
/// As [`SphVolumes::total_volume_gradient`].
pub fn shifting_velocity<const D: usize>(
    sph: &SphVolumes,
    points: &[Point<D>],
    alpha: f64,
) -> Result<Vec<Point<D>>> {
    Ok(sph
        .total_volume_gradient(points)?
        .gradient
        .into_iter()
        .map(|g| g * alpha)
        .collect())
}

/// One symplectic-Euler step of the background-pressure form of eq. 3.73,
/// `m_i dv_i/dt = f_i − β V_i ∇*_i 1`, `dx_i/dt = v_i`, for the first `n_movable` nodes
/// (`f` are the other forces, evaluated by the caller at the current positions).
/// With dissipative `f` the energy `Σ_i ½ m_i |v_i|² − β V_tot` decreases (digest flag on 3.74:
/// the masses belong in the kinetic term).
///
/// # Errors
/// As [`SphVolumes::total_volume_gradient`].
///
/// # Panics
/// If the lengths of `points`, `velocities`, `masses` and `forces` disagree or
/// `n_movable > points.len()`.
#[allow(clippy::too_many_arguments)]
pub fn background_pressure_step<const D: usize>(
    sph: &SphVolumes,
    points: &mut [Point<D>],
    velocities: &mut [Point<D>],
    masses: &[f64],
    forces: &[Point<D>],
    beta: f64,
    dt: f64,
    n_movable: usize,
) -> Result<()> {
    let n = points.len();
    assert!(
        velocities.len() == n && masses.len() == n && forces.len() == n && n_movable <= n,
        "one velocity, mass and force per node"
    );
    let g = sph.total_volume_gradient(points)?.gradient;
    for i in 0..n_movable {
        velocities[i] += (forces[i] + g[i] * beta) * (dt / masses[i]);
        points[i] += velocities[i] * dt;
    }
    Ok(())
}
