//! SPH volumes of a periodic box, `V_i = 1/Σ_j W_h(x_j − x_i)` with the nearest periodic image
//! of every neighbour (the equal-mass [`super::SphVolumes`] of a cloud repeated periodically),
//! with their node derivatives (eq. 3.67):
//!
//! `∂V_i/∂x_j = −V_i² ∇W_h(x_j − x_i)` for `j ≠ i`, `∂V_i/∂x_i = −Σ_{j≠i} ∂V_i/∂x_j`.
//!
//! They do not depend on a domain, so `Γ = 0`, and they are invariant under translations, so
//! every row of `∂V/∂X` sums to zero, `Σ_j ∂V_i/∂x_j = 0`: this is what makes the pressure
//! forces of App. G sum to zero (`crate::hydro`).

use super::{VolumeFunction, VolumeSensitivities};
use crate::kernel::Kernel;
use crate::neighbors::{periodic_neighbor_graph, PeriodicBox};
use crate::sparse::{Graph, VecCsr};
use crate::{Error, Point, Result};
use rayon::prelude::*;
use std::sync::Arc;

/// Equal-mass SPH volumes in a periodic box, kernel `kernel` of support radius `h`.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicSphVolumes<const D: usize> {
    h: f64,
    kernel: Kernel,
    periodic_box: PeriodicBox<D>,
}

impl<const D: usize> PeriodicSphVolumes<D> {
    /// The volumes of support radius `h` in `periodic_box`.
    ///
    /// # Errors
    /// [`Error::InvalidLength`] if `h` is not positive and finite; [`Error::OutOfRange`] if it
    /// exceeds a third of the shortest side.
    pub fn new(h: f64, kernel: Kernel, periodic_box: PeriodicBox<D>) -> Result<Self> {
        crate::neighbors::check_smoothing_length(h)?;
        let shortest = periodic_box.lengths().min();
        if h > shortest / 3.0 {
            return Err(Error::OutOfRange {
                name: "smoothing length over the shortest periodic side",
                value: h / shortest,
                range: "(0, 1/3]",
            });
        }
        Ok(PeriodicSphVolumes {
            h,
            kernel,
            periodic_box,
        })
    }

    fn separation(&self, points: &[Point<D>], i: usize, j: usize) -> Point<D> {
        self.periodic_box.minimum_image(&(points[j] - points[i]))
    }

    fn volumes_on(&self, points: &[Point<D>], graph: &Graph) -> Vec<f64> {
        let c = self.kernel.normalisation::<D>(self.h);
        (0..points.len())
            .into_par_iter()
            .map(|i| {
                let density: f64 = graph
                    .row(i)
                    .iter()
                    .map(|&j| {
                        let d = self.separation(points, i, j as usize);
                        self.kernel.profile(d.norm() / self.h)
                    })
                    .sum();
                c / density
            })
            .collect()
    }
}

impl<const D: usize> VolumeFunction<D> for PeriodicSphVolumes<D> {
    fn volumes(&self, points: &[Point<D>]) -> Result<Vec<f64>> {
        let graph = periodic_neighbor_graph(points, self.h, self.periodic_box)?;
        Ok(self.volumes_on(points, &graph))
    }

    fn sensitivities(&self, points: &[Point<D>]) -> Result<VolumeSensitivities<D>> {
        let graph = Arc::new(periodic_neighbor_graph(points, self.h, self.periodic_box)?);
        let volumes = self.volumes_on(points, &graph);
        let c = self.kernel.normalisation::<D>(self.h);
        let node_derivatives = VecCsr::try_from_rows(graph, |i, columns, out| {
            let mut diagonal = Point::<D>::zeros();
            let mut diagonal_slot = None;
            for (k, &j) in columns.iter().enumerate() {
                let j = j as usize;
                if j == i {
                    diagonal_slot = Some(k);
                    continue;
                }
                let d = self.separation(points, i, j);
                let (_, dw) = self.kernel.value_and_gradient(&d, self.h, c);
                out[k] = -dw * (volumes[i] * volumes[i]);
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

    fn sph_pairs(&self) -> Option<super::SphPairs<D>> {
        Some(super::SphPairs {
            kernel: self.kernel,
            h: self.h,
            periodic_box: Some(self.periodic_box),
            walls: None,
        })
    }

    /// # Errors
    /// [`Error::Unsupported`]: Sibson insertion is not defined for periodic volumes here.
    fn volumes_with_node(&self, _: &[Point<D>], _: &Point<D>) -> Result<Vec<f64>> {
        Err(Error::Unsupported(
            "inserting a node into periodic SPH volumes is not implemented".into(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::SplitMix64;

    fn jittered(m: usize, seed: u64) -> Vec<Point<2>> {
        let mut rng = SplitMix64::new(seed);
        let dx = 1.0 / m as f64;
        (0..m * m)
            .map(|k| {
                let (a, b) = ((k % m) as f64, (k / m) as f64);
                Point::<2>::new(
                    (a + 0.5 + 0.4 * (rng.next_f64() - 0.5)) * dx,
                    (b + 0.5 + 0.4 * (rng.next_f64() - 0.5)) * dx,
                )
            })
            .collect()
    }

    #[test]
    fn a_lattice_has_equal_volumes_summing_to_the_box() {
        let m = 12;
        let points: Vec<Point<2>> = (0..m * m)
            .map(|k| {
                Point::<2>::new(
                    ((k % m) as f64 + 0.5) / m as f64,
                    ((k / m) as f64 + 0.5) / m as f64,
                )
            })
            .collect();
        let volumes =
            PeriodicSphVolumes::new(3.0 / m as f64, Kernel::WendlandC2, PeriodicBox::unit())
                .unwrap()
                .volumes(&points)
                .unwrap();
        // Every node sees the same neighbourhood; the kernel sum is a quadrature of ∫W = 1.
        for v in &volumes {
            assert!((v - volumes[0]).abs() < 1e-14 * volumes[0]);
        }
        let total: f64 = volumes.iter().sum();
        assert!((total - 1.0).abs() < 0.02, "{total}");
    }

    #[test]
    fn node_derivatives_match_finite_differences_across_the_box() {
        let points = jittered(8, 5);
        let volumes =
            PeriodicSphVolumes::new(0.3, Kernel::WendlandC2, PeriodicBox::unit()).unwrap();
        let s = volumes.sensitivities(&points).unwrap();
        let e = 1e-6;
        // Node 0 sits in a corner: its neighbours are images across both sides.
        for j in [0, 3, 9] {
            for a in 0..2 {
                let mut plus = points.clone();
                let mut minus = points.clone();
                plus[j][a] += e;
                minus[j][a] -= e;
                let vp = volumes.volumes(&plus).unwrap();
                let vm = volumes.volumes(&minus).unwrap();
                for i in 0..points.len() {
                    let fd = (vp[i] - vm[i]) / (2.0 * e);
                    let exact = s.node_derivatives.get(i, j)[a];
                    assert!(
                        (fd - exact).abs() < 1e-7 * s.volumes[i] / 0.3,
                        "{i} {j} {a}: {fd} {exact}"
                    );
                }
            }
        }
        // Translation invariance: each row sums to zero.
        for r in s.node_derivatives.row_sums() {
            assert!(r.norm() < 1e-12 * s.volumes[0] / 0.3);
        }
    }
}
