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
//! The reference point is the first facet's centroid, which limits cancellation. The recursion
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

    /// An edge from its two signed end points: `V = Σ o x_v`, `x` the midpoint and
    /// `m₁ = V ⊗ x` (1-cells are always planar, so this is the recursion's fixed point), or `None`
    /// for a zero-length edge.
    pub fn edge(ends: [(i8, [T; N]); 2]) -> Option<Self> {
        let [(o_a, a), (o_b, b)] = ends;
        let (o_a, o_b) = (T::constant(f64::from(o_a)), T::constant(f64::from(o_b)));
        let half = T::constant(0.5);
        let mut volume = exterior::zero();
        for j in 0..N {
            volume[j] = o_a * a[j] + o_b * b[j];
        }
        let norm2 = exterior::inner(&volume, &volume);
        if !(norm2.value() > 0.0 && norm2.value().is_finite()) {
            return None;
        }
        let centroid: [T; N] = std::array::from_fn(|j| (a[j] + b[j]) * half);
        let first_moment = std::array::from_fn(|j| volume.map(|v| v * centroid[j]));
        Some(Self {
            volume,
            centroid,
            first_moment,
        })
    }

    /// The p-cell bounded by `facets` (signed by `o(F, C)`), or `None` when `V(C) = 0`.
    pub fn from_facets(
        p: usize,
        facets: impl IntoIterator<Item = (i8, CellMoments<T, N>)>,
    ) -> Option<Self> {
        let mut sum = FacetSum::new(p);
        for (o, facet) in facets {
            sum.add(o, &facet);
        }
        sum.finish()
    }
}

/// The sums over the facets of a p-cell that eqs 1.32–1.33 need, taken about the first
/// facet's centroid `c`: `Σ o y_F ∧ V_F`, `M_i = Σ o m₁'(F)_i` and `R_i = Σ o y_F ∧ m₁'(F)_i`
/// with `y_F = x_F − c` and `m₁' = m₁ − V ⊗ c`. One pass over the facets suffices, because
/// `Σ_F o (y_F − y) ∧ m₁'(F) = R − y ∧ M`.
pub(crate) struct FacetSum<T, const N: usize> {
    p: usize,
    reference: Option<[T; N]>,
    volume: Form<T>,
    moment_sum: [Form<T>; N],
    wedge_sum: [Form<T>; N],
}

impl<T: Real, const N: usize> FacetSum<T, N> {
    pub(crate) fn new(p: usize) -> Self {
        Self {
            p,
            reference: None,
            volume: exterior::zero(),
            moment_sum: [exterior::zero(); N],
            wedge_sum: [exterior::zero(); N],
        }
    }

    pub(crate) fn add(&mut self, orientation: i8, facet: &CellMoments<T, N>) {
        let c = *self.reference.get_or_insert(facet.centroid);
        let o = T::constant(f64::from(orientation));
        let y: [T; N] = std::array::from_fn(|j| facet.centroid[j] - c[j]);
        exterior::add_scaled(
            &mut self.volume,
            o,
            &exterior::wedge(self.p - 1, &y, &facet.volume),
        );
        for (i, &ci) in c.iter().enumerate() {
            let shifted =
                exterior::combine(T::constant(1.0), &facet.first_moment[i], -ci, &facet.volume);
            exterior::add_scaled(&mut self.moment_sum[i], o, &shifted);
            exterior::add_scaled(
                &mut self.wedge_sum[i],
                o,
                &exterior::wedge(self.p - 1, &y, &shifted),
            );
        }
    }

    pub(crate) fn finish(self) -> Option<CellMoments<T, N>> {
        let p = self.p;
        let c = self.reference?;
        let zero = T::constant(0.0);
        let volume = self.volume.map(|v| v / T::constant(p as f64));
        let norm2 = exterior::inner(&volume, &volume);
        if !(norm2.value() > 0.0 && norm2.value().is_finite()) {
            return None;
        }
        // (p‖V‖² I + L) y = ⟨V, R⟩ with (L)_ij = ⟨V, e_j ∧ M_i⟩ (Cor. 1.14).
        let mut matrix = [[zero; N]; N];
        let mut rhs = [zero; N];
        for i in 0..N {
            for j in 0..N {
                let mut unit = [zero; N];
                unit[j] = T::constant(1.0);
                matrix[i][j] =
                    exterior::inner(&volume, &exterior::wedge(p - 1, &unit, &self.moment_sum[i]));
            }
            matrix[i][i] += T::constant(p as f64) * norm2;
            rhs[i] = exterior::inner(&volume, &self.wedge_sum[i]);
        }
        let y = solve(matrix, rhs)?;
        let scale = T::constant(1.0 / (p + 1) as f64);
        let first_moment = std::array::from_fn(|j| {
            // m₁' = (V y_j + R_j − y ∧ M_j)/(p + 1), then back to the origin: m₁ = m₁' + c_j V.
            let mut form = exterior::combine(y[j], &volume, T::constant(1.0), &self.wedge_sum[j]);
            exterior::add_scaled(
                &mut form,
                T::constant(-1.0),
                &exterior::wedge(p - 1, &y, &self.moment_sum[j]),
            );
            exterior::combine(scale, &form, c[j], &volume)
        });
        let centroid = std::array::from_fn(|j| c[j] + y[j]);
        Some(CellMoments {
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
                .map(|cell| {
                    let moments = if p == 1 {
                        let mut ends =
                            topology.facets(1, cell).map(|(v, o)| (o, lower[v].centroid));
                        CellMoments::edge([
                            ends.next().expect("two ends"),
                            ends.next().expect("two ends"),
                        ])
                    } else {
                        CellMoments::from_facets(
                            p,
                            topology.facets(p, cell).map(|(f, o)| (o, lower[f])),
                        )
                    };
                    moments.ok_or(MeshError::DegenerateCell {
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
