//! Relative and absolute error norms of a nodal solution against an exact one (sums in a
//! fixed order: bit-identical for any number of threads).

use super::exact::{ExactDisplacement, ExactSolution};
use crate::ops::sfem::{MeshSampling, NodalGradient};
use crate::sum::deterministic_reduce;
use crate::Point;

/// Relative errors of a discrete solution, and the absolute errors behind them.
///
/// A relative norm is `null` (`None`) when the exact solution's norm is below
/// [`RELATIVE_NORM_FLOOR`]: dividing by a norm of round-off size gives numbers like 10¹⁶ that
/// mean nothing (issue 16, class 6). The absolute errors are always reported.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ErrorNorms {
    /// Cloud-integrated relative L² error (4.11):
    /// `(Σ_i V_i (u(x_i) − u_i)² / Σ_i V_i u(x_i)²)^{1/2}`.
    pub l2_cloud: Option<f64>,
    /// Mesh-integrated relative L² error of the MLS reconstruction (4.16) with the one-point
    /// centroid rule: `(Σ_c V(c) (u(x_c) − ⟨u⟩(x_c))² / Σ_c V(c) u(x_c)²)^{1/2}`; also `None`
    /// for a formulation without an integration mesh (the weak form with boundary nodes).
    pub l2_mesh: Option<f64>,
    /// Relative discrete H¹ semi-norm with the nodal SFEM gradient `∇_i u = V_i⁻¹ Σ_j A_ij u_j`:
    /// `(Σ_i V_i ‖∇u(x_i) − ∇_i u‖² / Σ_i V_i ‖∇u(x_i)‖²)^{1/2}`.
    pub h1_cloud: Option<f64>,
    /// The numerators alone: `(Σ w (u − u_h)²)^{1/2}` of each norm.
    pub absolute: AbsoluteErrors,
}

/// Absolute errors: the numerators of [`ErrorNorms`], in the units of `u` (times
/// `|Ω|^{1/2}`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AbsoluteErrors {
    pub l2_cloud: f64,
    /// `None` without an integration mesh.
    pub l2_mesh: Option<f64>,
    pub h1_cloud: f64,
}

/// The smallest root-mean-square of the exact field, `(Σ w u² / Σ w)^{1/2}`, by which an error
/// is divided: below it (in the units of `u`, or of `∇u` for the H¹ norm) the exact field is
/// taken to be zero and only the absolute error is reported.
pub const RELATIVE_NORM_FLOOR: f64 = 1e-12;

/// The three weighted sums behind a relative norm: `Σ w (u − u_h)²`, `Σ w u²` and `Σ w`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SquaredSums {
    /// `Σ w (u − u_h)²`.
    pub error: f64,
    /// `Σ w u²`.
    pub norm: f64,
    /// `Σ w`.
    pub weight: f64,
}

impl From<(f64, f64, f64)> for SquaredSums {
    fn from((error, norm, weight): (f64, f64, f64)) -> Self {
        SquaredSums {
            error,
            norm,
            weight,
        }
    }
}

impl SquaredSums {
    /// `(error / norm)^{1/2}`, or `None` if the exact field's root mean square
    /// `(norm / weight)^{1/2}` is below [`RELATIVE_NORM_FLOOR`].
    fn relative(self) -> Option<f64> {
        let floor = RELATIVE_NORM_FLOOR * RELATIVE_NORM_FLOOR * self.weight;
        (self.norm > floor && self.norm > 0.0).then(|| (self.error / self.norm).sqrt())
    }

    /// `error^{1/2}`.
    fn absolute(self) -> f64 {
        self.error.sqrt()
    }
}

impl ErrorNorms {
    /// The norms from their sums (every problem, scalar or vector, reports through this one
    /// rule); `l2_mesh` is `None` without an integration mesh.
    pub fn from_sums(
        l2_cloud: SquaredSums,
        l2_mesh: Option<SquaredSums>,
        h1_cloud: SquaredSums,
    ) -> Self {
        ErrorNorms {
            l2_cloud: l2_cloud.relative(),
            l2_mesh: l2_mesh.and_then(SquaredSums::relative),
            h1_cloud: h1_cloud.relative(),
            absolute: AbsoluteErrors {
                l2_cloud: l2_cloud.absolute(),
                l2_mesh: l2_mesh.map(SquaredSums::absolute),
                h1_cloud: h1_cloud.absolute(),
            },
        }
    }
}

impl std::ops::Add for SquaredSums {
    type Output = SquaredSums;
    fn add(self, other: SquaredSums) -> SquaredSums {
        SquaredSums {
            error: self.error + other.error,
            norm: self.norm + other.norm,
            weight: self.weight + other.weight,
        }
    }
}

/// The error norms of the nodal values `u` on `points` against `exact`: those of
/// [`cloud_sums`] and the mesh-integrated L² error of the reconstruction on `sampling`.
///
/// # Panics
/// If the lengths of `points`, `u`, `volumes` and the gradient rows disagree.
#[track_caller]
pub fn error_norms<const D: usize>(
    sampling: &MeshSampling<D>,
    volumes: &[f64],
    nodal_gradient: &NodalGradient<D>,
    points: &[Point<D>],
    u: &[f64],
    exact: &dyn ExactSolution<D>,
) -> ErrorNorms {
    let (l2_cloud, h1_cloud) = cloud_sums(volumes, nodal_gradient, points, u, exact);
    let l2_mesh = mesh_sums(sampling, u, &|x| exact.value(x));
    ErrorNorms::from_sums(l2_cloud, Some(l2_mesh), h1_cloud)
}

/// The error norms of a displacement `u` (`D` components per node, interleaved) against
/// `exact`: each sum of [`ErrorNorms`] summed over the components, i.e. with the Euclidean
/// norm of the displacement and the Frobenius norm of its gradient (the weights are those of
/// one component); the mesh-integrated L² error with the reconstruction on `sampling`, if
/// given (a mesh-free formulation has none).
///
/// # Panics
/// If `u.len() != D points.len()` or the other lengths disagree.
#[track_caller]
pub fn displacement_error_norms<const D: usize>(
    sampling: Option<&MeshSampling<D>>,
    volumes: &[f64],
    nodal_gradient: &NodalGradient<D>,
    points: &[Point<D>],
    u: &[f64],
    exact: &dyn ExactDisplacement<D>,
) -> ErrorNorms {
    assert_eq!(u.len(), D * points.len(), "{D} values per node");
    let per_component: Vec<[Option<SquaredSums>; 3]> = (0..D)
        .map(|l| {
            let component: Vec<f64> = u.iter().skip(l).step_by(D).copied().collect();
            let value = |x: &Point<D>| exact.displacement(x)[l];
            let gradient = |x: &Point<D>| exact.gradient(x).column(l).into_owned();
            let (l2_cloud, h1_cloud) = field_sums(
                volumes,
                nodal_gradient,
                points,
                &component,
                &value,
                &gradient,
            );
            let l2_mesh = sampling.map(|sampling| mesh_sums(sampling, &component, &value));
            [Some(l2_cloud), l2_mesh, Some(h1_cloud)]
        })
        .collect();
    let total = |k: usize| {
        let first = per_component[0][k]?;
        let mut sum = first;
        for sums in &per_component[1..] {
            sum = sum + sums[k]?;
        }
        Some(SquaredSums {
            weight: first.weight,
            ..sum
        })
    };
    let (l2_cloud, h1_cloud) = (total(0).expect("cloud sums"), total(2).expect("H¹ sums"));
    ErrorNorms::from_sums(l2_cloud, total(1), h1_cloud)
}

/// `Σ_{i<n} term(i)` of the three sums of [`SquaredSums`], in a fixed order.
fn sums(n: usize, term: &(dyn Fn(usize) -> (f64, f64, f64) + Sync)) -> SquaredSums {
    let add = |a: (f64, f64, f64), b: (f64, f64, f64)| (a.0 + b.0, a.1 + b.1, a.2 + b.2);
    SquaredSums::from(deterministic_reduce(n, (0.0, 0.0, 0.0), term, add))
}

/// The sums of the mesh-integrated L² error of the reconstruction `⟨u⟩(x_c)` (4.16) against
/// the exact `value`.
fn mesh_sums<const D: usize>(
    sampling: &MeshSampling<D>,
    u: &[f64],
    value: &(dyn Fn(&Point<D>) -> f64 + Sync),
) -> SquaredSums {
    let reconstruction = sampling.cell_values.mul_vec(u);
    sums(sampling.n_cells(), &|c| {
        let e = value(&sampling.cell_centroids[c]);
        let v = sampling.cell_volumes[c];
        (v * (e - reconstruction[c]).powi(2), v * e * e, v)
    })
}

/// The sums of the cloud-integrated L² error (4.11) and of the discrete H¹ semi-norm error
/// with `∇_i u = V_i⁻¹ Σ_j A_ij u_j` (see [`ErrorNorms`]).
///
/// # Panics
/// If the lengths of `points`, `u`, `volumes` and the gradient rows disagree.
#[track_caller]
pub fn cloud_sums<const D: usize>(
    volumes: &[f64],
    nodal_gradient: &NodalGradient<D>,
    points: &[Point<D>],
    u: &[f64],
    exact: &dyn ExactSolution<D>,
) -> (SquaredSums, SquaredSums) {
    field_sums(
        volumes,
        nodal_gradient,
        points,
        u,
        &|x| exact.value(x),
        &|x| exact.gradient(x),
    )
}

/// [`cloud_sums`] of one scalar field against its exact `value` and `gradient`.
#[track_caller]
fn field_sums<const D: usize>(
    volumes: &[f64],
    nodal_gradient: &NodalGradient<D>,
    points: &[Point<D>],
    u: &[f64],
    value: &(dyn Fn(&Point<D>) -> f64 + Sync),
    gradient: &(dyn Fn(&Point<D>) -> Point<D> + Sync),
) -> (SquaredSums, SquaredSums) {
    assert_eq!(points.len(), u.len(), "one value per node");
    assert_eq!(volumes.len(), u.len(), "one volume per node");
    let l2_cloud = sums(u.len(), &|i| {
        let e = value(&points[i]);
        (
            volumes[i] * (e - u[i]).powi(2),
            volumes[i] * e * e,
            volumes[i],
        )
    });
    let components: Vec<Vec<f64>> = (0..D).map(|a| nodal_gradient.mul_vec(a, u)).collect();
    let h1_cloud = sums(u.len(), &|i| {
        let g = gradient(&points[i]);
        let discrete = Point::<D>::from_fn(|a, _| components[a][i] / volumes[i]);
        (
            volumes[i] * (g - discrete).norm_squared(),
            volumes[i] * g.norm_squared(),
            volumes[i],
        )
    });
    (l2_cloud, h1_cloud)
}
