//! RKHS volumes of order `m = 0` on `Ω = R^D` (thesis App. E.1, "implicit SPH"): with the
//! normalised radial kernel `W_h`, `K_ij = W_h(x_j − x_i)` and `I_i = ∫ W_h = 1`, the volumes
//! solve `Σ_j K_ij V_j = 1` (eq. E.13), and the Jacobi-like sweep of eq. E.15 started from a
//! constant gives the SPH volumes after one step.
//!
//! The volume function is non-local (dense `K⁻¹`): `∂V/∂x_{j,a} = −K⁻¹ (∂_{x_{j,a}} K) V`, where
//! `∂_{x_j} K` lives in row and column `j`. It is meant for moderate sizes (a dense Cholesky
//! factorisation, `O(n³)`). Being defined on `R^D`, it does not depend on `Ω`: `Γ = 0`.

use super::{VolumeFunction, VolumeSensitivities};
use crate::kernel::Kernel;
use crate::sparse::{Graph, VecCsr};
use crate::{Error, Point, Result};
use nalgebra::DMatrix;
use std::sync::Arc;

/// RKHS volumes `K V = 1` of a unit-integral radial kernel of support `h` (eq. E.13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RkhsVolumes {
    h: f64,
    kernel: Kernel,
}

impl RkhsVolumes {
    /// # Errors
    /// [`Error::InvalidLength`] if `h` is not positive and finite.
    pub fn new(h: f64, kernel: Kernel) -> Result<Self> {
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::InvalidLength {
                name: "smoothing length",
                value: h,
            });
        }
        Ok(RkhsVolumes { h, kernel })
    }

    /// The kernel matrix `K_ij = W_h(x_j − x_i)` and its Cholesky factor.
    fn factor<const D: usize>(
        &self,
        points: &[Point<D>],
    ) -> Result<nalgebra::linalg::Cholesky<f64, nalgebra::Dyn>> {
        if points.is_empty() {
            return Err(Error::EmptyCloud);
        }
        let c = self.kernel.normalisation::<D>(self.h);
        let n = points.len();
        let k = DMatrix::from_fn(n, n, |i, j| {
            self.kernel.profile((points[j] - points[i]).norm() / self.h) / c
        });
        k.cholesky().ok_or_else(|| {
            Error::Unsupported(format!(
                "the kernel matrix of {n} nodes is not positive definite (duplicate nodes, or a \
                 kernel that is not positive definite in {D} dimensions)"
            ))
        })
    }
}

impl<const D: usize> VolumeFunction<D> for RkhsVolumes {
    /// # Errors
    /// [`Error::EmptyCloud`]; [`Error::Unsupported`] if `K` is not positive definite.
    fn volumes(&self, points: &[Point<D>]) -> Result<Vec<f64>> {
        let factor = self.factor(points)?;
        let ones = nalgebra::DVector::from_element(points.len(), 1.0);
        Ok(factor.solve(&ones).iter().copied().collect())
    }

    /// # Errors
    /// As [`VolumeFunction::volumes`].
    fn sensitivities(&self, points: &[Point<D>]) -> Result<VolumeSensitivities<D>> {
        let factor = self.factor(points)?;
        let n = points.len();
        let v = factor.solve(&nalgebra::DVector::from_element(n, 1.0));
        let c = self.kernel.normalisation::<D>(self.h);
        // Column (j, a) of the right-hand side: (∂_{x_{j,a}} K) V.
        let mut rhs = DMatrix::<f64>::zeros(n, n * D);
        for j in 0..n {
            for k in 0..n {
                if k == j {
                    continue;
                }
                let (_, dw) = self.kernel.value_and_gradient(&(points[j] - points[k]), self.h, c);
                for a in 0..D {
                    rhs[(k, j * D + a)] += dw[a] * v[j];
                    rhs[(j, j * D + a)] += dw[a] * v[k];
                }
            }
        }
        factor.solve_mut(&mut rhs);
        let graph = Arc::new(Graph::from_rows(vec![(0..n as u32).collect(); n]));
        let values = (0..n)
            .flat_map(|i| {
                let rhs = &rhs;
                (0..n).map(move |j| Point::<D>::from_fn(|a, _| -rhs[(i, j * D + a)]))
            })
            .collect();
        Ok(VolumeSensitivities {
            volumes: v.iter().copied().collect(),
            node_derivatives: VecCsr::new(graph, values),
            boundary: VecCsr::zeros(n),
        })
    }
}

/// One sweep of eq. E.15, `V⁺_i = (1 − Σ_j (V_j − V_i) W_ij) / Σ_j W_ij`, over the graph of
/// radius `h` (self included, as the convergence argument needs; digest flag 4). From a
/// constant `V`, one sweep gives the SPH volumes `1/Σ_j W_ij`; the fixed point is `K⁻¹ 1`.
///
/// # Panics
/// If the lengths of `points`, `graph` and `volumes` disagree.
#[track_caller]
pub fn implicit_sph_sweep<const D: usize>(
    points: &[Point<D>],
    graph: &Graph,
    h: f64,
    kernel: Kernel,
    volumes: &[f64],
) -> Vec<f64> {
    assert_eq!(points.len(), graph.n_rows(), "one graph row per node");
    assert_eq!(points.len(), volumes.len(), "one volume per node");
    let c = kernel.normalisation::<D>(h);
    (0..points.len())
        .map(|i| {
            let (mut density, mut defect) = (0.0, 0.0);
            for &j in graph.row(i) {
                let j = j as usize;
                let w = kernel.profile((points[j] - points[i]).norm() / h) / c;
                density += w;
                defect += (volumes[j] - volumes[i]) * w;
            }
            (1.0 - defect) / density
        })
        .collect()
}
