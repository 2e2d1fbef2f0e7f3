//! SPH (kernel density) volumes `V_i = m_i / ρ_i`, `ρ_i = Σ_j m_j W_h(x_j − x_i)` (thesis
//! Def. 2.19, §3.5), with their analytic node derivatives (eq. 3.67).
//!
//! They do not depend on `Ω`, so `Γ = 0`; the primal gradient is eq. 3.68,
//! `ρ_i ∇_i f = −Σ_j m_j ∇W_h(x_j − x_i)(f_j − f_i)`, and the dual gradient is eq. 3.69 with the
//! corrected factor, `∇*_i f / ρ_i = −Σ_j m_j ∇W_h(x_j − x_i)(f_j/ρ_j² + f_i/ρ_i²)`
//! (the extracted thesis text has `ρ_i ∇*_i f` on the left; the integration tests check the
//! corrected form against `−(∂V/∂X)ᵀ`).

use super::{VolumeFunction, VolumeSensitivities};
use crate::kernel::Kernel;
use crate::neighbors::{neighbor_graph, CellList, NeighborSearch};
use crate::sparse::{Graph, VecCsr};
use crate::{Error, Point, Result};
use rayon::prelude::*;
use std::sync::Arc;

/// SPH volumes with kernel `kernel` of support radius `h` and optional masses (equal masses
/// when `None`).
#[derive(Debug, Clone, PartialEq)]
pub struct SphVolumes {
    h: f64,
    kernel: Kernel,
    masses: Option<Vec<f64>>,
}

/// The SPH volumes of a configuration and the gradient of their total.
#[derive(Debug, Clone, PartialEq)]
pub struct TotalVolumeGradient<const D: usize> {
    /// `V_i = m_i / ρ_i`.
    pub volumes: Vec<f64>,
    /// `∂V_tot/∂x_i = m_i Σ_j m_j (1/ρ_i² + 1/ρ_j²) ∇W_h(x_j − x_i) = −V_i ∇*_i 1`.
    pub gradient: Vec<Point<D>>,
}

impl SphVolumes {
    /// Equal-mass SPH volumes.
    ///
    /// # Errors
    /// [`Error::InvalidLength`] if `h` is not positive and finite.
    pub fn new(h: f64, kernel: Kernel) -> Result<Self> {
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::InvalidLength {
                name: "smoothing length",
                value: h,
            });
        }
        Ok(SphVolumes {
            h,
            kernel,
            masses: None,
        })
    }

    /// The same volumes with node masses `m_i` (the cloud must then have `masses.len()` nodes).
    pub fn with_masses(mut self, masses: Vec<f64>) -> Self {
        self.masses = Some(masses);
        self
    }

    /// The support radius `h`.
    pub fn smoothing_length(&self) -> f64 {
        self.h
    }

    #[track_caller]
    fn check_masses(&self, n: usize) {
        if let Some(m) = &self.masses {
            assert_eq!(m.len(), n, "one mass per node");
        }
    }

    fn mass(&self, j: usize) -> f64 {
        self.masses.as_ref().map_or(1.0, |m| m[j])
    }

    fn densities<const D: usize>(&self, points: &[Point<D>], graph: &Graph) -> Vec<f64> {
        let c = self.kernel.normalisation::<D>(self.h);
        (0..points.len())
            .into_par_iter()
            .map(|i| {
                graph
                    .row(i)
                    .iter()
                    .map(|&j| {
                        let j = j as usize;
                        self.mass(j) * self.kernel.profile((points[j] - points[i]).norm() / self.h)
                    })
                    .sum::<f64>()
                    / c
            })
            .collect()
    }

    /// The volumes and `∂V_tot/∂x_i` in one neighbour pass (the step of the blue-noise flow,
    /// eq. 3.71).
    ///
    /// # Errors
    /// As [`neighbor_graph`].
    ///
    /// # Panics
    /// If masses were given for a different number of nodes.
    pub fn total_volume_gradient<const D: usize>(
        &self,
        points: &[Point<D>],
    ) -> Result<TotalVolumeGradient<D>> {
        self.check_masses(points.len());
        // The checks of the graph-based methods; duplicates show up as coincident neighbours.
        if points.is_empty() {
            return Err(Error::EmptyCloud);
        }
        for (node, p) in points.iter().enumerate() {
            if let Some(&value) = p.iter().find(|c| !c.is_finite()) {
                return Err(Error::NonFiniteCoordinate { node, value });
            }
        }
        // Two sweeps of the cell list, no stored graph: this is the inner loop of placement.
        let cells = CellList::new(points, self.h)?;
        let c = self.kernel.normalisation::<D>(self.h);
        let rho: Vec<f64> = (0..points.len())
            .into_par_iter()
            .map(|i| {
                let mut density = 0.0;
                cells.for_each_within(&points[i], |j, dist2| {
                    density += self.mass(j) * self.kernel.profile(dist2.sqrt() / self.h);
                });
                density / c
            })
            .collect();
        let gradient = (0..points.len())
            .into_par_iter()
            .map(|i| {
                let mut g = Point::<D>::zeros();
                let mut duplicate = None;
                cells.for_each_within(&points[i], |j, dist2| {
                    if j == i {
                        return;
                    }
                    if dist2 == 0.0 {
                        duplicate = Some(j);
                        return;
                    }
                    let r = dist2.sqrt();
                    let dw = self.kernel.derivative(r / self.h) / (c * self.h * r);
                    let pair = self.mass(j) * (1.0 / (rho[i] * rho[i]) + 1.0 / (rho[j] * rho[j]));
                    g += (points[j] - points[i]) * (dw * pair);
                });
                match duplicate {
                    Some(j) => Err(Error::DuplicateNode {
                        first: i.min(j),
                        second: i.max(j),
                    }),
                    None => Ok(g * self.mass(i)),
                }
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<Vec<_>>>()?;
        let volumes = rho.iter().enumerate().map(|(i, r)| self.mass(i) / r).collect();
        Ok(TotalVolumeGradient { volumes, gradient })
    }
}

impl<const D: usize> VolumeFunction<D> for SphVolumes {
    /// # Panics
    /// If masses were given for a different number of nodes.
    fn volumes(&self, points: &[Point<D>]) -> Result<Vec<f64>> {
        self.check_masses(points.len());
        let graph = neighbor_graph(points, self.h, NeighborSearch::CellList)?;
        let rho = self.densities(points, &graph);
        Ok(rho.iter().enumerate().map(|(i, r)| self.mass(i) / r).collect())
    }

    /// `∂V_i/∂x_j = −V_i² (m_j/m_i) ∇W_h(x_j − x_i)` for `j ≠ i` and
    /// `∂V_i/∂x_i = −Σ_{j≠i} ∂V_i/∂x_j` (eq. 3.67); `Γ = 0`.
    ///
    /// # Panics
    /// If masses were given for a different number of nodes.
    fn sensitivities(&self, points: &[Point<D>]) -> Result<VolumeSensitivities<D>> {
        self.check_masses(points.len());
        let graph = Arc::new(neighbor_graph(points, self.h, NeighborSearch::CellList)?);
        let rho = self.densities(points, &graph);
        let volumes: Vec<f64> = rho.iter().enumerate().map(|(i, r)| self.mass(i) / r).collect();
        let c = self.kernel.normalisation::<D>(self.h);
        let node_derivatives = VecCsr::try_from_rows(graph, |i, columns, out| {
            let scale = volumes[i] * volumes[i] / self.mass(i);
            let mut diagonal = Point::<D>::zeros();
            let mut diagonal_slot = None;
            for (k, &j) in columns.iter().enumerate() {
                let j = j as usize;
                if j == i {
                    diagonal_slot = Some(k);
                    continue;
                }
                let (_, dw) = self.kernel.value_and_gradient(&(points[j] - points[i]), self.h, c);
                out[k] = -dw * (scale * self.mass(j));
                diagonal -= out[k];
            }
            out[diagonal_slot.expect("neighbour rows contain their node")] = diagonal;
            Ok::<(), Error>(())
        })?;
        Ok(VolumeSensitivities {
            volumes,
            node_derivatives,
            boundary: VecCsr::zeros(points.len()),
        })
    }

    /// `Some` for equal masses only.
    fn sph_pairs(&self) -> Option<super::SphPairs<D>> {
        self.masses.is_none().then_some(super::SphPairs {
            kernel: self.kernel,
            h: self.h,
            periodic_box: None,
            walls: None,
        })
    }

    /// # Errors
    /// [`Error::Unsupported`] with masses: the inserted node's mass is not defined.
    fn volumes_with_node(&self, points: &[Point<D>], x: &Point<D>) -> Result<Vec<f64>> {
        if self.masses.is_some() {
            return Err(Error::Unsupported(
                "inserting a node into SPH volumes with masses needs the new node's mass".into(),
            ));
        }
        let mut extended = points.to_vec();
        extended.push(*x);
        self.volumes(&extended)
    }
}
