//! The global correction system `S = C D Cᵀ` of Def. 2.22 (digest §7.2), shared by the `D`
//! components.
//!
//! With `d_k = x_k − x_i`, `a_j = A_ij / V_i` and edge weights `w_ik = W_h(x_k − x_i)`
//! (`w_ii = 0`: `λ_ii` has no effect), the constraint column of edge `(i, k)` is
//! `C_{j,(i,k)} = δ_kj − δ_ij − d_k · a_j`, so
//! - `(Cᵀμ)_ik = μ_k − μ_i − d_k · ∇_i μ` is the Taylor residual of `μ` on the edge;
//! - the minimum-norm correction is `λ = D Cᵀ μ`, and the corrected gradient is
//!   `Ã_ij = A_ij + λ_ij − δ_ij Σ_k λ_ik − (Σ_k λ_ik ⊗ d_k) a_j` (Def. 2.21);
//! - `S μ = C λ` is the column sum of that correction.
//!
//! `S` is applied matrix-free in `O(nnz(A) D²)` or assembled on its 2-ring pattern, with the
//! local block `S^i_jl = Σ_k w_k C_jk C_lk` in closed form (`W = Σ w_k`, `u = Σ w_k d_k`,
//! `Q = Σ w_k d_k d_kᵀ`):
//! `S^i_jl = w_j δ_jl − w_j δ_il − w_l δ_ij − w_j d_j·a_l − w_l d_l·a_j + δ_ij δ_il W
//!  + δ_ij u·a_l + δ_il u·a_j + a_jᵀ Q a_l`.

use crate::solve::LinearOperator;
use crate::sparse::{CsrMatrix, Graph, VecCsr};
use crate::{Error, Point, Result};
use nalgebra::SMatrix;
use rayon::prelude::*;
use std::sync::Mutex;

/// Rows per parallel work item.
const BLOCK: usize = 1024;

/// Relative linear-consistency tolerance: the constructions reach `1e-12`; a gradient this far
/// from consistent would make the null space of `S` differ from `{1, x}`.
const CONSISTENCY_TOLERANCE: f64 = 1e-8;

/// The operator `S = C D Cᵀ` of one gradient.
pub(super) struct CorrectionSystem<'a, const D: usize> {
    gradient: &'a VecCsr<D>,
    points: &'a [Point<D>],
    volumes: &'a [f64],
    /// `w_ik` per stored entry of the gradient, zero on the diagonal.
    weights: Vec<f64>,
    /// The transposed graph and, for each of its entries, the source entry in the gradient.
    transpose: (Graph, Vec<usize>),
}

impl<'a, const D: usize> CorrectionSystem<'a, D> {
    /// The system of `gradient` with edge weights `edge_weight(i, k)` for `k ≠ i`.
    ///
    /// # Errors
    /// [`Error::NotLinearlyConsistent`] naming the first node where the gradient fails the
    /// order-1 conditions.
    ///
    /// # Panics
    /// If a weight is negative or not finite.
    pub(super) fn new(
        gradient: &'a VecCsr<D>,
        points: &'a [Point<D>],
        volumes: &'a [f64],
        edge_weight: impl Fn(usize, usize) -> f64 + Sync,
    ) -> Result<Self> {
        check_linear_consistency(gradient, points, volumes)?;
        let graph = gradient.graph();
        let mut weights = vec![0.0; graph.nnz()];
        let offsets = graph.offsets();
        for_each_row_block(offsets, &mut weights, |i, out| {
            for (&k, w) in graph.row(i).iter().zip(out.iter_mut()) {
                let k = k as usize;
                if k != i {
                    *w = edge_weight(i, k);
                    assert!(
                        w.is_finite() && *w >= 0.0,
                        "edge weight ({i}, {k}) must be finite and non-negative, got {w}"
                    );
                }
            }
        });
        Ok(CorrectionSystem {
            gradient,
            points,
            volumes,
            weights,
            transpose: graph.transpose(),
        })
    }

    /// Number of nodes (rows of `S`).
    pub(super) fn n_nodes(&self) -> usize {
        self.volumes.len()
    }

    /// Number of stored gradient entries (the size of the per-entry scratch).
    pub(super) fn n_entries(&self) -> usize {
        self.weights.len()
    }

    /// The gradient's row `i`: columns, coefficients `A_ij`, weights `w_ij`.
    fn row(&self, i: usize) -> (&[u32], &[Point<D>], &[f64]) {
        let (columns, values) = self.gradient.row(i);
        let offsets = self.gradient.graph().offsets();
        (columns, values, &self.weights[offsets[i]..offsets[i + 1]])
    }

    /// The correction `P(λ)_ij` of the gradient, entry by entry, for `λ = D Cᵀ μ`, written
    /// into `out` (one value per stored entry; component `α` of `μ_j` is the multiplier of
    /// component `α`).
    pub(super) fn correction_into(&self, mu: &[Point<D>], out: &mut [Point<D>]) {
        assert_eq!(mu.len(), self.n_nodes(), "one multiplier per node");
        let offsets = self.gradient.graph().offsets();
        for_each_row_block(offsets, out, |i, out| {
            let (columns, values, weights) = self.row(i);
            let v = self.volumes[i];
            // g = Σ_j a_j μ_jᵀ: column α is V_i ∇_i μ^(α).
            let mut g = SMatrix::<f64, D, D>::zeros();
            for (&j, a) in columns.iter().zip(values) {
                g += a * mu[j as usize].transpose();
            }
            g /= v;
            let mut row_sum = Point::<D>::zeros();
            let mut moment = SMatrix::<f64, D, D>::zeros();
            for ((&k, &w), lambda) in columns.iter().zip(weights).zip(out.iter_mut()) {
                let k = k as usize;
                let d = self.points[k] - self.points[i];
                *lambda = (mu[k] - mu[i] - g.tr_mul(&d)) * w;
                row_sum += *lambda;
                moment += d * lambda.transpose();
            }
            moment /= v;
            for ((&j, a), p) in columns.iter().zip(values).zip(out.iter_mut()) {
                *p -= moment.tr_mul(a);
                if j as usize == i {
                    *p -= row_sum;
                }
            }
        });
    }

    /// Column sums `Σ_i e_ij` of per-entry values `e`, in parallel over columns.
    pub(super) fn column_sums_into(&self, entries: &[Point<D>], out: &mut [Point<D>]) {
        let (transposed, source) = &self.transpose;
        out.par_iter_mut().enumerate().for_each(|(j, sum)| {
            let range = transposed.offsets()[j]..transposed.offsets()[j + 1];
            *sum = source[range].iter().map(|&p| entries[p]).sum();
        });
    }

    /// `out = S μ`, using `entries` (one value per stored gradient entry) as scratch.
    pub(super) fn apply(&self, mu: &[Point<D>], entries: &mut [Point<D>], out: &mut [Point<D>]) {
        self.correction_into(mu, entries);
        self.column_sums_into(entries, out);
    }

    /// Per-row moments `(W, u, Q)` of the edge weights.
    fn row_moments(&self, i: usize) -> (f64, Point<D>, SMatrix<f64, D, D>) {
        let (columns, _, weights) = self.row(i);
        let mut total = 0.0;
        let mut first = Point::<D>::zeros();
        let mut second = SMatrix::<f64, D, D>::zeros();
        for (&k, &w) in columns.iter().zip(weights) {
            let d = self.points[k as usize] - self.points[i];
            total += w;
            first += d * w;
            second += d * d.transpose() * w;
        }
        (total, first, second)
    }

    /// The diagonal `S_jj = Σ_i S^i_jj`.
    pub(super) fn diagonal(&self) -> Vec<f64> {
        let offsets = self.gradient.graph().offsets();
        let mut entries = vec![0.0; self.gradient.nnz()];
        for_each_row_block(offsets, &mut entries, |i, out| {
            let (columns, values, weights) = self.row(i);
            let (total, first, second) = self.row_moments(i);
            let v = self.volumes[i];
            for (((&j, a), &w), s) in columns.iter().zip(values).zip(weights).zip(out.iter_mut()) {
                let a = a / v;
                let quadratic = a.dot(&(second * a));
                *s = if j as usize == i {
                    total + 2.0 * first.dot(&a) + quadratic
                } else {
                    let d = self.points[j as usize] - self.points[i];
                    w - 2.0 * w * d.dot(&a) + quadratic
                };
            }
        });
        let (transposed, source) = &self.transpose;
        (0..self.n_nodes())
            .into_par_iter()
            .map(|j| {
                source[transposed.offsets()[j]..transposed.offsets()[j + 1]]
                    .iter()
                    .map(|&p| entries[p])
                    .sum()
            })
            .collect()
    }

    /// `S` assembled in CSR on its 2-ring pattern (rows sorted), in parallel over rows.
    pub(super) fn assemble(&self) -> CsrMatrix {
        let n = self.n_nodes();
        let graph = self.gradient.graph();
        let offsets = graph.offsets();
        let moments: Vec<_> = (0..n).into_par_iter().map(|i| self.row_moments(i)).collect();
        let (transposed, source) = &self.transpose;
        // The row index of each gradient entry, for the transposed traversal.
        let mut entry_row = vec![0u32; graph.nnz()];
        for i in 0..n {
            entry_row[offsets[i]..offsets[i + 1]].fill(i as u32);
        }
        let blocks: Vec<(Vec<usize>, Vec<u32>, Vec<f64>)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map_init(
                || (vec![0.0f64; n], vec![false; n]),
                |(accumulator, seen), block| {
                    let mut lengths = Vec::with_capacity(BLOCK);
                    let mut columns = Vec::new();
                    let mut values = Vec::new();
                    for j in block * BLOCK..((block + 1) * BLOCK).min(n) {
                        let start = columns.len();
                        for &p in &source[transposed.offsets()[j]..transposed.offsets()[j + 1]] {
                            let i = entry_row[p] as usize;
                            let v = self.volumes[i];
                            let (total, first, second) = &moments[i];
                            let (row_columns, row_values, row_weights) = self.row(i);
                            let w_j = self.weights[p];
                            let a_j = self.gradient.values()[p] / v;
                            let d_j = self.points[j] - self.points[i];
                            let qa_j = second * a_j;
                            for ((&l, a_l), &w_l) in
                                row_columns.iter().zip(row_values).zip(row_weights)
                            {
                                let l = l as usize;
                                let a_l = a_l / v;
                                let d_l = self.points[l] - self.points[i];
                                let mut s =
                                    a_l.dot(&qa_j) - w_j * d_j.dot(&a_l) - w_l * d_l.dot(&a_j);
                                if l == j {
                                    s += w_j;
                                }
                                if l == i {
                                    s += first.dot(&a_j) - w_j;
                                }
                                if j == i {
                                    s += first.dot(&a_l) - w_l;
                                    if l == i {
                                        s += total;
                                    }
                                }
                                if !seen[l] {
                                    seen[l] = true;
                                    columns.push(l as u32);
                                }
                                accumulator[l] += s;
                            }
                        }
                        let row = &mut columns[start..];
                        row.sort_unstable();
                        for &l in row.iter() {
                            values.push(accumulator[l as usize]);
                            accumulator[l as usize] = 0.0;
                            seen[l as usize] = false;
                        }
                        lengths.push(columns.len() - start);
                    }
                    (lengths, columns, values)
                },
            )
            .collect();
        let mut row_offsets = Vec::with_capacity(n + 1);
        row_offsets.push(0);
        let nnz = blocks.iter().map(|b| b.1.len()).sum();
        let mut columns = Vec::with_capacity(nnz);
        let mut values = Vec::with_capacity(nnz);
        for (lengths, block_columns, block_values) in blocks {
            for length in lengths {
                row_offsets.push(row_offsets.last().copied().unwrap_or(0) + length);
            }
            columns.extend(block_columns);
            values.extend(block_values);
        }
        CsrMatrix::from_parts(n, row_offsets, columns, values)
    }
}

/// `S` as a matrix-free [`LinearOperator`] on the `D` components at once, with its per-entry
/// scratch.
pub(super) struct SystemOperator<'s, 'a, const D: usize> {
    system: &'s CorrectionSystem<'a, D>,
    scratch: Mutex<Vec<Point<D>>>,
}

impl<'s, 'a, const D: usize> SystemOperator<'s, 'a, D> {
    pub(super) fn new(system: &'s CorrectionSystem<'a, D>) -> Self {
        SystemOperator {
            system,
            scratch: Mutex::new(vec![Point::<D>::zeros(); system.n_entries()]),
        }
    }
}

impl<const D: usize> LinearOperator<Point<D>> for SystemOperator<'_, '_, D> {
    fn dimension(&self) -> usize {
        self.system.n_nodes()
    }

    fn apply(&self, x: &[Point<D>], y: &mut [Point<D>]) {
        let mut entries = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        self.system.apply(x, &mut entries, y);
    }

    fn diagonal(&self) -> Option<Vec<f64>> {
        Some(self.system.diagonal())
    }
}

/// Runs `fill(i, out_i)` for every row `i` of a CSR array with `offsets`, in parallel over
/// blocks of rows, where `out_i` is row `i`'s slice of `values`.
pub(super) fn for_each_row_block<T: Send>(
    offsets: &[usize],
    values: &mut [T],
    fill: impl Fn(usize, &mut [T]) + Sync,
) {
    let n = offsets.len() - 1;
    let mut blocks = Vec::with_capacity(n.div_ceil(BLOCK));
    let mut rest = values;
    for start in (0..n).step_by(BLOCK) {
        let end = (start + BLOCK).min(n);
        let (head, tail) = rest.split_at_mut(offsets[end] - offsets[start]);
        blocks.push((start, end, head));
        rest = tail;
    }
    blocks.into_par_iter().for_each(|(start, end, block)| {
        let base = offsets[start];
        for i in start..end {
            fill(i, &mut block[offsets[i] - base..offsets[i + 1] - base]);
        }
    });
}

/// Order-0 and order-1 conditions in shifted coordinates, relative as in
/// [`crate::ops::diagnostics::consistency`], with the row's largest edge as length scale.
fn check_linear_consistency<const D: usize>(
    gradient: &VecCsr<D>,
    points: &[Point<D>],
    volumes: &[f64],
) -> Result<()> {
    assert_eq!(points.len(), gradient.n_rows(), "one gradient row per node");
    assert_eq!(volumes.len(), gradient.n_rows(), "one volume per node");
    let worst = (0..points.len())
        .into_par_iter()
        .filter_map(|i| {
            let (columns, values) = gradient.row(i);
            if columns.is_empty() {
                return None;
            }
            let mut sum = Point::<D>::zeros();
            let mut first = SMatrix::<f64, D, D>::zeros();
            let mut length = 0.0f64;
            for (&j, a) in columns.iter().zip(values) {
                let d = points[j as usize] - points[i];
                sum += a;
                first += a * d.transpose();
                length = length.max(d.norm());
            }
            let v = volumes[i];
            let residual = (sum.norm() * length / v)
                .max((first - SMatrix::<f64, D, D>::identity() * v).norm() / v);
            (residual.is_nan() || residual > CONSISTENCY_TOLERANCE).then_some((i, residual))
        })
        .min_by_key(|&(i, _)| i);
    match worst {
        Some((node, residual)) => Err(Error::NotLinearlyConsistent { node, residual }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::{CloudKind, PointCloud};
    use crate::geometry::Domain;
    use crate::kernel::Weight;
    use crate::neighbors::{neighbor_graph, NeighborSearch};
    use crate::ops::mls::dmls;
    use std::sync::Arc;

    struct Problem {
        points: Vec<Point<2>>,
        volumes: Vec<f64>,
        gradient: VecCsr<2>,
        h: f64,
    }

    fn problem() -> Problem {
        let domain = Domain::<2>::unit_box();
        let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 5 }, 300)
            .unwrap()
            .with_boundary_row(&domain, 70)
            .unwrap();
        let h = 2.6 / (cloud.n_nodes() as f64).sqrt();
        let graph = Arc::new(neighbor_graph(&cloud.points, h, NeighborSearch::CellList).unwrap());
        let volumes = vec![1.0 / cloud.n_nodes() as f64; cloud.n_nodes()];
        let gradient = dmls(&cloud.points, &graph, &volumes, h, 1, Weight::default()).unwrap();
        Problem {
            points: cloud.points,
            volumes,
            gradient,
            h,
        }
    }

    fn system(p: &Problem) -> CorrectionSystem<'_, 2> {
        let weight = Weight::default();
        CorrectionSystem::new(&p.gradient, &p.points, &p.volumes, |i, k| {
            weight.value((p.points[k] - p.points[i]).norm() / p.h)
        })
        .unwrap()
    }

    fn apply(s: &CorrectionSystem<'_, 2>, mu: &[Point<2>]) -> Vec<Point<2>> {
        let mut entries = vec![Point::zeros(); s.n_entries()];
        let mut out = vec![Point::zeros(); s.n_nodes()];
        s.apply(mu, &mut entries, &mut out);
        out
    }

    #[test]
    fn affine_multipliers_span_the_null_space() {
        // 1ᵀC = 0 and x^(β)ᵀC = 0 (Cᵀμ is the Taylor residual, zero on affine μ).
        let p = problem();
        let s = system(&p);
        let mu: Vec<Point<2>> = p
            .points
            .iter()
            .map(|x| Point::<2>::new(1.0, 0.3 + 2.0 * x.x - x.y))
            .collect();
        let scale = s.diagonal().iter().fold(0.0f64, |m, d| m.max(*d));
        for r in apply(&s, &mu) {
            assert!(r.norm() < 1e-12 * scale, "{r}");
        }
    }

    #[test]
    fn matrix_free_and_assembled_systems_agree() {
        let p = problem();
        let s = system(&p);
        let assembled = s.assemble();
        let mu: Vec<Point<2>> = p
            .points
            .iter()
            .map(|x| Point::<2>::new((7.0 * x.x).sin() * x.y, (x.x * x.y * 13.0).cos()))
            .collect();
        let matrix_free = apply(&s, &mu);
        let diagonal = s.diagonal();
        let scale = diagonal.iter().fold(0.0f64, |m, d| m.max(*d));
        for (j, expected) in matrix_free.iter().enumerate() {
            let (columns, values) = assembled.row(j);
            let product: Point<2> =
                columns.iter().zip(values).map(|(&l, v)| mu[l as usize] * *v).sum();
            assert!((product - expected).norm() < 1e-12 * scale, "row {j}");
            let k = columns.binary_search(&(j as u32)).unwrap();
            assert!(
                (values[k] - diagonal[j]).abs() < 1e-12 * scale,
                "diagonal {j}"
            );
            // S is symmetric.
            for (&l, v) in columns.iter().zip(values) {
                assert!((assembled.get(l as usize, j) - v).abs() < 1e-13 * scale);
            }
        }
    }
}
