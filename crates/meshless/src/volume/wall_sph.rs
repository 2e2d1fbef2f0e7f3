//! SPH volumes of a box with reflecting walls: `V_i = 1/Σ_k W_h(y_k − x_i)` over the particles
//! and their mirror ghosts (`hydro`'s `boundary = "walls"`).
//!
//! A particle `x_j` within `r` of a face of the box `[a, b]` has a ghost reflected across it,
//! `y = M x_j + t` (`M` the reflection of the axes of the faces, `y_α = 2a_α − x_α` or
//! `2b_α − x_α`; within `r` of an edge or corner also the ghosts reflected across both or all
//! faces). The ghosts continue the cloud by its mirror image, so a particle within `h` of a wall
//! sees a full support: every ghost within `h` of a particle is the image of a particle within
//! `h` of that wall, and the ghosts of all those are present (for `h` below the box's shortest
//! side, when no second reflection reaches back into the support). Ghost positions are
//! functions of the particles, so the volumes are a function `V(X)` of the particles alone and
//! their derivatives carry the chain rule through the ghosts:
//!
//! `∂V_i/∂x_j = −V_i² Σ_{k ∼ j} M_k ∂_y W_h(x_i − y_k)`, summed over `j` itself (`M = I`) and
//! its ghosts `y_k = M_k x_j + t_k`,
//!
//! so that `Σ_j P_j ∂V_j/∂x_i` is the pair sum of free-space SPH over particles and ghosts,
//! each ghost carrying the volume and pressure of its particle: the pressure force of
//! `crate::hydro` with walls is `−∂U/∂x_i` of `U = Σ_i m_i u(m_i/V_i(X))` (the suite checks
//! it by finite differences). The volumes are not translation invariant (the walls are
//! fixed), so momentum is not conserved: the walls push.

use super::{VolumeFunction, VolumeSensitivities};
use crate::kernel::Kernel;
use crate::neighbors::{neighbor_graph, NeighborSearch};
use crate::sparse::{Graph, VecCsr};
use crate::{Error, Point, Result};
use rayon::prelude::*;
use std::sync::Arc;

/// The box `[lower, upper]` of reflecting walls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallBox<const D: usize> {
    lower: Point<D>,
    upper: Point<D>,
}

/// The mirror ghost of a particle: its `source`, the axes it is reflected across (`mirror`,
/// bit `α` for axis `α`) and, among those, the axes reflected across the upper face (`upper`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ghost {
    /// The particle it is the image of.
    pub source: u32,
    /// The reflected axes (bits).
    pub mirror: u8,
    /// The reflected axes whose upper face is the mirror (bits).
    pub upper: u8,
}

impl<const D: usize> WallBox<D> {
    /// The box `[lower, upper]`.
    ///
    /// # Errors
    /// [`Error::InvalidLength`] for a non-finite or empty side.
    pub fn new(lower: Point<D>, upper: Point<D>) -> Result<Self> {
        for a in 0..D {
            let side = upper[a] - lower[a];
            if !(lower[a].is_finite() && upper[a].is_finite() && side > 0.0) {
                return Err(Error::InvalidLength {
                    name: "side of the walled box",
                    value: side,
                });
            }
        }
        Ok(WallBox { lower, upper })
    }

    /// `[0, 1]^D`.
    pub fn unit() -> Self {
        WallBox {
            lower: Point::zeros(),
            upper: Point::repeat(1.0),
        }
    }

    /// The lower corner.
    pub fn lower(&self) -> Point<D> {
        self.lower
    }

    /// The upper corner.
    pub fn upper(&self) -> Point<D> {
        self.upper
    }

    /// Whether `x` lies in the closed box.
    pub fn contains(&self, x: &Point<D>) -> bool {
        (0..D).all(|a| x[a] >= self.lower[a] && x[a] <= self.upper[a])
    }

    /// Reflects a particle at `x` that has crossed a face back into the box, reversing the
    /// normal component of its velocity `v` (specular reflection); whether it had to. The
    /// reflected particle and its ghost are the unreflected particle's ghost and the particle:
    /// the same set of points, so the volumes and the energy do not change.
    pub fn reflect_inside(&self, x: &mut Point<D>, v: &mut Point<D>) -> bool {
        let mut reflected = false;
        for a in 0..D {
            if x[a] < self.lower[a] {
                x[a] = 2.0 * self.lower[a] - x[a];
                v[a] = -v[a];
                reflected = true;
            } else if x[a] > self.upper[a] {
                x[a] = 2.0 * self.upper[a] - x[a];
                v[a] = -v[a];
                reflected = true;
            }
        }
        reflected
    }

    /// The shortest side.
    pub fn shortest_side(&self) -> f64 {
        (self.upper - self.lower).min()
    }

    /// The position of `ghost` of the particle at `x`.
    pub fn image(&self, x: &Point<D>, ghost: &Ghost) -> Point<D> {
        let mut y = *x;
        for a in 0..D {
            if ghost.mirror & (1 << a) != 0 {
                let face = if ghost.upper & (1 << a) != 0 {
                    self.upper[a]
                } else {
                    self.lower[a]
                };
                y[a] = 2.0 * face - x[a];
            }
        }
        y
    }

    /// The ghosts of every particle within `radius` of a face: across each face within
    /// `radius`, and across every combination of such faces on different axes.
    pub fn ghosts(&self, points: &[Point<D>], radius: f64) -> Vec<Ghost> {
        let mut ghosts = Vec::new();
        for (j, x) in points.iter().enumerate() {
            // Per axis: no reflection, and the faces within radius.
            let mut choices: Vec<(u8, u8)> = vec![(0, 0)];
            for a in 0..D {
                let bit = 1u8 << a;
                let mut next = Vec::with_capacity(choices.len() * 3);
                for &(mirror, upper) in &choices {
                    next.push((mirror, upper));
                    if x[a] - self.lower[a] < radius {
                        next.push((mirror | bit, upper));
                    }
                    if self.upper[a] - x[a] < radius {
                        next.push((mirror | bit, upper | bit));
                    }
                }
                choices = next;
            }
            ghosts.extend(choices.into_iter().filter(|&(mirror, _)| mirror != 0).map(
                |(mirror, upper)| Ghost {
                    source: j as u32,
                    mirror,
                    upper,
                },
            ));
        }
        ghosts
    }

    /// The particles followed by the positions of their `ghosts`.
    pub fn extended(&self, points: &[Point<D>], ghosts: &[Ghost]) -> Vec<Point<D>> {
        let mut all = Vec::with_capacity(points.len() + ghosts.len());
        all.extend_from_slice(points);
        all.extend(ghosts.iter().map(|g| self.image(&points[g.source as usize], g)));
        all
    }
}

/// `v` with the components of the axes of `mirror` reversed (`M v`).
pub fn reflect<const D: usize>(v: &Point<D>, mirror: u8) -> Point<D> {
    let mut w = *v;
    for (a, c) in w.iter_mut().enumerate() {
        if mirror & (1 << a) != 0 {
            *c = -*c;
        }
    }
    w
}

/// Equal-mass SPH volumes in a box with reflecting walls (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct WallSphVolumes<const D: usize> {
    h: f64,
    kernel: Kernel,
    walls: WallBox<D>,
}

impl<const D: usize> WallSphVolumes<D> {
    /// The volumes of support radius `h` in `walls`.
    ///
    /// # Errors
    /// [`Error::InvalidLength`] if `h` is not positive and finite; [`Error::OutOfRange`] if it
    /// is not below half the shortest side (a ghost's own reflection would then reach back).
    pub fn new(h: f64, kernel: Kernel, walls: WallBox<D>) -> Result<Self> {
        crate::neighbors::check_smoothing_length(h)?;
        let shortest = walls.shortest_side();
        if h >= 0.5 * shortest {
            return Err(Error::OutOfRange {
                name: "smoothing length over the shortest side of the walled box",
                value: h / shortest,
                range: "(0, 1/2)",
            });
        }
        Ok(WallSphVolumes { h, kernel, walls })
    }

    /// The walls.
    pub fn walls(&self) -> WallBox<D> {
        self.walls
    }

    fn check_inside(&self, points: &[Point<D>]) -> Result<()> {
        match points.iter().position(|x| !self.walls.contains(x)) {
            Some(i) => Err(Error::InvalidSetting {
                key: "boundary",
                message: format!(
                    "particle {i} at {:?} is outside the walled box (a time step too long?)",
                    points[i].as_slice()
                ),
            }),
            None => Ok(()),
        }
    }
}

impl<const D: usize> VolumeFunction<D> for WallSphVolumes<D> {
    /// # Errors
    /// As [`neighbor_graph`], and [`Error::InvalidSetting`] (`boundary`) for a particle
    /// outside the box.
    fn volumes(&self, points: &[Point<D>]) -> Result<Vec<f64>> {
        self.check_inside(points)?;
        let ghosts = self.walls.ghosts(points, self.h);
        let all = self.walls.extended(points, &ghosts);
        let graph = neighbor_graph(&all, self.h, NeighborSearch::CellList)?;
        let c = self.kernel.normalisation::<D>(self.h);
        Ok((0..points.len())
            .into_par_iter()
            .map(|i| {
                let sum: f64 = graph
                    .row(i)
                    .iter()
                    .map(|&k| self.kernel.profile((all[k as usize] - points[i]).norm() / self.h))
                    .sum();
                c / sum
            })
            .collect())
    }

    /// # Errors
    /// As [`WallSphVolumes::volumes`].
    fn sensitivities(&self, points: &[Point<D>]) -> Result<VolumeSensitivities<D>> {
        let volumes = self.volumes(points)?;
        let n = points.len();
        let ghosts = self.walls.ghosts(points, self.h);
        let all = self.walls.extended(points, &ghosts);
        let graph = neighbor_graph(&all, self.h, NeighborSearch::CellList)?;
        let c = self.kernel.normalisation::<D>(self.h);
        // Row i: V_i = 1/Σ_k W_h(y_k − x_i), so ∂V_i/∂y_k = −V_i² ∇W_h(y_k − x_i), folded
        // onto the source with ∂y_k/∂x_j = M_k, and ∂V_i/∂x_i = −Σ_k ∂V_i/∂y_k (plus the
        // folded terms of i's own ghosts).
        let rows: Vec<Vec<(u32, Point<D>)>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let scale = volumes[i] * volumes[i];
                let mut row: Vec<(u32, Point<D>)> = Vec::new();
                let mut diagonal = Point::<D>::zeros();
                for &k in graph.row(i) {
                    let k = k as usize;
                    if k == i {
                        continue;
                    }
                    let (_, dw) = self.kernel.value_and_gradient(&(all[k] - points[i]), self.h, c);
                    let d = -dw * scale;
                    diagonal -= d;
                    let (j, mirror) = if k < n {
                        (k as u32, 0)
                    } else {
                        let g = &ghosts[k - n];
                        (g.source, g.mirror)
                    };
                    row.push((j, reflect(&d, mirror)));
                }
                row.push((i as u32, diagonal));
                row.sort_by_key(|e| e.0);
                let mut merged: Vec<(u32, Point<D>)> = Vec::with_capacity(row.len());
                for (j, d) in row {
                    match merged.last_mut() {
                        Some(last) if last.0 == j => last.1 += d,
                        _ => merged.push((j, d)),
                    }
                }
                merged
            })
            .collect();
        let columns: Vec<Vec<u32>> = rows.iter().map(|r| r.iter().map(|e| e.0).collect()).collect();
        let values: Vec<Point<D>> = rows.into_iter().flatten().map(|e| e.1).collect();
        let node_derivatives = VecCsr::new(Arc::new(Graph::from_rows(columns)), values);
        Ok(VolumeSensitivities {
            volumes,
            node_derivatives,
            boundary: VecCsr::zeros(n),
        })
    }

    fn sph_pairs(&self) -> Option<super::SphPairs<D>> {
        Some(super::SphPairs {
            kernel: self.kernel,
            h: self.h,
            periodic_box: None,
            walls: Some(self.walls),
        })
    }
}
