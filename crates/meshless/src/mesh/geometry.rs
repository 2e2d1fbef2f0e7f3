//! Oriented volumes, centroids and first moments of every p-cell, planar or not (thesis §1.2.4,
//! Prop. 1.13, Cor. 1.14), computed bottom-up without enumerating tuples.
//!
//! For a p-cell with facets `F` (orientations `o = o(F, C)`), relative to a reference point `c`:
//!
//! - `V = (1/p) Σ_F o (x_F − c) ∧ V_F` (eq. 1.32);
//! - the centroid solves `(p‖V‖² I + L) (x − c) = ⟨V, Σ_F o (x_F − c) ∧ m₁'(F)⟩` with
//!   `L v = ⟨V, v ∧ Σ_F o m₁'(F)⟩` (eq. 1.33, `m₁'` the first moment about `c`);
//! - `m₁ = (V ⊗ x + Σ_F o (x_F − x) ∧ m₁(F)) / (p + 1)` (from the proof of Prop. 1.13).
//!
//! The reference point is the mean facet centroid, which limits cancellation. The recursion
//! runs on any [`Real`] so that [`super::derivatives`] can push dual numbers through it.

use super::error::MeshError;
use super::exterior::{self, Form, MAX_DIMENSION};
use super::scalar::Real;
use super::topology::Topology;
use crate::Point;
use nalgebra::SMatrix;
use rayon::prelude::*;

/// The zeroth and first moments of one p-cell: `V(C) ∈ Λ^p`, `x(C) ∈ R^n` and
/// `m₁(C) = Σ_j m₁[j] ⊗ e_j ∈ Λ^p ⊗ R^n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellMoments<T, const N: usize> {
    /// The oriented volume `V(C)` (coefficients on the basis `e_I`).
    pub volume: Form<T>,
    /// The centroid `x(C)` (eq. 1.28).
    pub centroid: [T; N],
    /// The first moment, one p-form per coordinate of the position factor.
    pub first_moment: [Form<T>; N],
}

impl<T: Real, const N: usize> CellMoments<T, N> {
    /// A vertex: `V = 1`, `x` its position, `m₁ = 1 ⊗ x`.
    pub fn vertex(position: [T; N]) -> Self {
        let first_moment = position.map(|xj| {
            let mut form = exterior::zero();
            form[0] = xj;
            form
        });
        Self {
            volume: exterior::one(),
            centroid: position,
            first_moment,
        }
    }

    /// The p-cell bounded by `facets` (signed by `o(F, C)`), or `None` when `V(C) = 0`.
    pub fn from_facets(p: usize, facets: &[(i8, CellMoments<T, N>)]) -> Option<Self> {
        let zero = T::constant(0.0);
        let inverse_count = T::constant(1.0 / facets.len() as f64);
        let mut c = [zero; N];
        for (_, f) in facets {
            for (cj, &xj) in c.iter_mut().zip(&f.centroid) {
                *cj += xj * inverse_count;
            }
        }
        let sign = |o: i8| T::constant(f64::from(o));
        let shifted = |f: &CellMoments<T, N>| -> ([T; N], [Form<T>; N]) {
            let y = std::array::from_fn(|j| f.centroid[j] - c[j]);
            let m = std::array::from_fn(|j| {
                exterior::combine(T::constant(1.0), &f.first_moment[j], -c[j], &f.volume)
            });
            (y, m)
        };
        let mut volume = exterior::zero();
        let mut moment_sum = [exterior::zero(); N];
        for (o, f) in facets {
            let (y, m) = shifted(f);
            exterior::add_scaled(
                &mut volume,
                sign(*o),
                &exterior::wedge(p - 1, &y, &f.volume),
            );
            for i in 0..N {
                exterior::add_scaled(&mut moment_sum[i], sign(*o), &m[i]);
            }
        }
        let volume = volume.map(|v| v / T::constant(p as f64));
        let norm2 = exterior::inner(&volume, &volume);
        if !(norm2.value() > 0.0 && norm2.value().is_finite()) {
            return None;
        }
        let mut matrix = [[zero; N]; N];
        for (i, row) in matrix.iter_mut().enumerate() {
            for (j, entry) in row.iter_mut().enumerate() {
                let mut unit = [zero; N];
                unit[j] = T::constant(1.0);
                *entry = exterior::inner(&volume, &exterior::wedge(p - 1, &unit, &moment_sum[i]));
                if i == j {
                    *entry += T::constant(p as f64) * norm2;
                }
            }
        }
        let mut rhs = [zero; N];
        for (o, f) in facets {
            let (y, m) = shifted(f);
            for i in 0..N {
                rhs[i] += sign(*o) * exterior::inner(&volume, &exterior::wedge(p - 1, &y, &m[i]));
            }
        }
        let y = solve(matrix, rhs)?;
        let mut first_moment: [Form<T>; N] = std::array::from_fn(|j| volume.map(|v| v * y[j]));
        for (o, f) in facets {
            let (yf, m) = shifted(f);
            let arm: [T; N] = std::array::from_fn(|j| yf[j] - y[j]);
            for j in 0..N {
                exterior::add_scaled(
                    &mut first_moment[j],
                    sign(*o),
                    &exterior::wedge(p - 1, &arm, &m[j]),
                );
            }
        }
        let scale = T::constant(1.0 / (p + 1) as f64);
        let centroid = std::array::from_fn(|j| c[j] + y[j]);
        let first_moment =
            std::array::from_fn(|j| exterior::combine(scale, &first_moment[j], c[j], &volume));
        Some(Self {
            volume,
            centroid,
            first_moment,
        })
    }
}

/// Gaussian elimination with partial pivoting (on the real parts) for `N ≤ 3`.
fn solve<T: Real, const N: usize>(mut a: [[T; N]; N], mut b: [T; N]) -> Option<[T; N]> {
    for k in 0..N {
        let pivot =
            (k..N).max_by(|&i, &j| a[i][k].value().abs().total_cmp(&a[j][k].value().abs()))?;
        if a[pivot][k].value() == 0.0 {
            return None;
        }
        a.swap(k, pivot);
        b.swap(k, pivot);
        for i in k + 1..N {
            let factor = a[i][k] / a[k][k];
            let pivot_row = a[k];
            for (entry, &akj) in a[i][k..].iter_mut().zip(&pivot_row[k..]) {
                *entry = *entry - factor * akj;
            }
            let bk = b[k];
            b[i] = b[i] - factor * bk;
        }
    }
    let mut x = b;
    for k in (0..N).rev() {
        let mut s = x[k];
        for j in k + 1..N {
            s = s - a[k][j] * x[j];
        }
        x[k] = s / a[k][k];
    }
    Some(x)
}

/// The moments of every p-cell of a mesh, `p = 0..=d`.
#[derive(Clone, Debug)]
pub struct Geometry<const N: usize> {
    levels: Vec<Vec<CellMoments<f64, N>>>,
}

impl<const N: usize> Geometry<N> {
    /// Runs the recursion of Prop. 1.13 bottom-up over `p`, in parallel over the cells.
    ///
    /// # Errors
    /// [`MeshError::DegenerateCell`] for a p-cell with `V = 0`.
    ///
    /// # Panics
    /// If `vertices.len()` differs from the topology's vertex count, or `N > 3`, or `d > N`.
    pub fn compute(topology: &Topology, vertices: &[Point<N>]) -> Result<Self, MeshError> {
        assert!(
            N <= MAX_DIMENSION,
            "embedding dimension {N} > {MAX_DIMENSION}"
        );
        assert!(
            topology.dimension() <= N,
            "a {}-mesh cannot live in R^{N}",
            topology.dimension()
        );
        assert_eq!(
            vertices.len(),
            topology.n_vertices(),
            "one position per vertex"
        );
        let mut levels = vec![vertices
            .par_iter()
            .map(|x| CellMoments::vertex((*x).into()))
            .collect()];
        for p in 1..=topology.dimension() {
            let lower: &Vec<CellMoments<f64, N>> = &levels[p - 1];
            let level = (0..topology.n_cells_of_dimension(p))
                .into_par_iter()
                .map_init(Vec::new, |facets, cell| {
                    facets.clear();
                    facets.extend(topology.facets(p, cell).map(|(f, o)| (o, lower[f])));
                    CellMoments::from_facets(p, facets).ok_or(MeshError::DegenerateCell {
                        dimension: p,
                        cell,
                        measure: 0.0,
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            levels.push(level);
        }
        Ok(Self { levels })
    }

    /// The moments of p-cell `cell`.
    pub fn moments(&self, p: usize, cell: usize) -> &CellMoments<f64, N> {
        &self.levels[p][cell]
    }

    /// The number of p-cells.
    pub fn n_cells_of_dimension(&self, p: usize) -> usize {
        self.levels[p].len()
    }

    /// `‖V(C^p)‖`, the unsigned p-measure.
    pub fn measure(&self, p: usize, cell: usize) -> f64 {
        let v = &self.levels[p][cell].volume;
        exterior::inner(v, v).sqrt()
    }

    /// `⟨V(C), vol_n⟩`, the signed volume of a full-dimensional cell (`p = n`).
    pub fn signed_volume(&self, cell: usize) -> f64 {
        self.levels[N][cell].volume[0]
    }

    /// `x(C^p)`.
    pub fn centroid(&self, p: usize, cell: usize) -> Point<N> {
        Point::from(self.levels[p][cell].centroid)
    }

    /// The vector area `Γ(F) = ⋆⁻¹V(F)` of an `(n−1)`-cell (digest §0).
    pub fn vector_area(&self, face: usize) -> Point<N> {
        Point::from(exterior::vector_area::<f64, N>(
            &self.levels[N - 1][face].volume,
        ))
    }

    /// The face first moment as a matrix, `M_ij = Γ_i(m₁[j])` (row: normal index, column:
    /// position index), so that `M = Γ xᵀ` for planar faces and `Σ_F o(F, C) M_F = V(C) I` in
    /// general (digest §2.6, §3.4).
    pub fn face_first_moment(&self, face: usize) -> SMatrix<f64, N, N> {
        let moment = &self.levels[N - 1][face].first_moment;
        let mut matrix = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            let gamma = exterior::vector_area::<f64, N>(&moment[j]);
            for i in 0..N {
                matrix[(i, j)] = gamma[i];
            }
        }
        matrix
    }

    /// Negates `V` and `m₁` of a p-cell whose orientation was reversed (the centroid stays).
    pub(crate) fn negate_cell(&mut self, p: usize, cell: usize) {
        let moments = &mut self.levels[p][cell];
        moments.volume = moments.volume.map(|v| -v);
        for form in &mut moments.first_moment {
            *form = form.map(|v| -v);
        }
    }
}
