//! Relative error norms of a nodal solution against an exact one.

use super::exact::{ExactDisplacement, ExactSolution};
use crate::ops::sfem::MeshSampling;
use crate::sparse::CsrMatrix;
use crate::Point;
use rayon::prelude::*;

/// Relative errors of a discrete solution.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ErrorNorms {
    /// Cloud-integrated relative L² error (4.11):
    /// `(Σ_i V_i (u(x_i) − u_i)² / Σ_i V_i u(x_i)²)^{1/2}`.
    pub l2_cloud: f64,
    /// Mesh-integrated relative L² error of the MLS reconstruction (4.16) with the one-point
    /// centroid rule: `(Σ_c V(c) (u(x_c) − ⟨u⟩(x_c))² / Σ_c V(c) u(x_c)²)^{1/2}`.
    pub l2_mesh: f64,
    /// Relative discrete H¹ semi-norm with the nodal SFEM gradient `∇_i u = V_i⁻¹ Σ_j A_ij u_j`:
    /// `(Σ_i V_i ‖∇u(x_i) − ∇_i u‖² / Σ_i V_i ‖∇u(x_i)‖²)^{1/2}`.
    pub h1_cloud: f64,
}

/// The two weighted sums of squares behind a relative norm: `Σ w (u − u_h)²` and `Σ w u²`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SquaredSums {
    /// `Σ w (u − u_h)²`.
    pub error: f64,
    /// `Σ w u²`.
    pub norm: f64,
}

impl From<(f64, f64)> for SquaredSums {
    fn from((error, norm): (f64, f64)) -> Self {
        SquaredSums { error, norm }
    }
}

impl SquaredSums {
    /// `(error / norm)^{1/2}`, or the absolute `error^{1/2}` for a zero norm.
    fn relative(self) -> f64 {
        if self.norm > 0.0 {
            (self.error / self.norm).sqrt()
        } else {
            self.error.sqrt()
        }
    }
}

impl ErrorNorms {
    /// The norms from their sums of squares (every problem, scalar or vector, reports through
    /// this one rule).
    pub fn from_sums(l2_cloud: SquaredSums, l2_mesh: SquaredSums, h1_cloud: SquaredSums) -> Self {
        ErrorNorms {
            l2_cloud: l2_cloud.relative(),
            l2_mesh: l2_mesh.relative(),
            h1_cloud: h1_cloud.relative(),
        }
    }
}

impl std::ops::Add for SquaredSums {
    type Output = SquaredSums;
    fn add(self, other: SquaredSums) -> SquaredSums {
        SquaredSums {
            error: self.error + other.error,
            norm: self.norm + other.norm,
        }
    }
}

/// The error norms of the nodal values `u` on `points` against `exact`.
///
/// # Panics
/// If the lengths of `points`, `u`, `volumes` and the gradient rows disagree.
#[track_caller]
pub fn error_norms<const D: usize>(
    sampling: &MeshSampling<D>,
    volumes: &[f64],
    nodal_gradient: &[CsrMatrix; D],
    points: &[Point<D>],
    u: &[f64],
    exact: &dyn ExactSolution<D>,
) -> ErrorNorms {
    let [l2_cloud, l2_mesh, h1_cloud] = field_sums(
        sampling,
        volumes,
        nodal_gradient,
        points,
        u,
        &|x| exact.value(x),
        &|x| exact.gradient(x),
    );
    ErrorNorms::from_sums(l2_cloud, l2_mesh, h1_cloud)
}

/// The error norms of a displacement `u` (`D` components per node, interleaved) against
/// `exact`: each sum of squares of [`ErrorNorms`] summed over the components, i.e. with the
/// Euclidean norm of the displacement and the Frobenius norm of its gradient.
///
/// # Panics
/// If `u.len() != D points.len()` or the other lengths disagree.
#[track_caller]
pub fn displacement_error_norms<const D: usize>(
    sampling: &MeshSampling<D>,
    volumes: &[f64],
    nodal_gradient: &[CsrMatrix; D],
    points: &[Point<D>],
    u: &[f64],
    exact: &dyn ExactDisplacement<D>,
) -> ErrorNorms {
    assert_eq!(u.len(), D * points.len(), "{D} values per node");
    let [l2_cloud, l2_mesh, h1_cloud] = (0..D)
        .map(|l| {
            let component: Vec<f64> = u.iter().skip(l).step_by(D).copied().collect();
            field_sums(
                sampling,
                volumes,
                nodal_gradient,
                points,
                &component,
                &|x| exact.displacement(x)[l],
                &|x| exact.gradient(x).column(l).into_owned(),
            )
        })
        .fold([SquaredSums::default(); 3], |total, sums| {
            std::array::from_fn(|k| total[k] + sums[k])
        });
    ErrorNorms::from_sums(l2_cloud, l2_mesh, h1_cloud)
}

/// The sums of squares `[l2_cloud, l2_mesh, h1_cloud]` of one scalar field `u` against the
/// exact `value` and `gradient`.
#[track_caller]
fn field_sums<const D: usize>(
    sampling: &MeshSampling<D>,
    volumes: &[f64],
    nodal_gradient: &[CsrMatrix; D],
    points: &[Point<D>],
    u: &[f64],
    value: &(dyn Fn(&Point<D>) -> f64 + Sync),
    gradient: &(dyn Fn(&Point<D>) -> Point<D> + Sync),
) -> [SquaredSums; 3] {
    assert_eq!(points.len(), u.len(), "one value per node");
    assert_eq!(volumes.len(), u.len(), "one volume per node");
    let add = |a: (f64, f64), b: (f64, f64)| (a.0 + b.0, a.1 + b.1);
    let l2_cloud = SquaredSums::from(
        (0..u.len())
            .into_par_iter()
            .map(|i| {
                let e = value(&points[i]);
                (volumes[i] * (e - u[i]).powi(2), volumes[i] * e * e)
            })
            .reduce(|| (0.0, 0.0), add),
    );
    let reconstruction = sampling.cell_values.mul_vec(u);
    let l2_mesh = SquaredSums::from(
        (0..sampling.n_cells())
            .into_par_iter()
            .map(|c| {
                let e = value(&sampling.cell_centroids[c]);
                let v = sampling.cell_volumes[c];
                (v * (e - reconstruction[c]).powi(2), v * e * e)
            })
            .reduce(|| (0.0, 0.0), add),
    );
    let components: Vec<Vec<f64>> = nodal_gradient.iter().map(|a| a.mul_vec(u)).collect();
    let h1_cloud = SquaredSums::from(
        (0..u.len())
            .into_par_iter()
            .map(|i| {
                let g = gradient(&points[i]);
                let discrete = Point::<D>::from_fn(|a, _| components[a][i] / volumes[i]);
                (
                    volumes[i] * (g - discrete).norm_squared(),
                    volumes[i] * g.norm_squared(),
                )
            })
            .reduce(|| (0.0, 0.0), add),
    );
    [l2_cloud, l2_mesh, h1_cloud]
}
