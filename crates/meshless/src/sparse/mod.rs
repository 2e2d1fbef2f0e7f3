//! Sparse operators with `D`-vector coefficients on one graph: the gradient `A_ij ∈ R^D` and the
//! boundary operator `Γ_ij ∈ R^D` (thesis Defs. 2.7, 2.9; matrix form: `D` CSR matrices sharing
//! a pattern).

mod csr;
mod gram;
mod graph;
mod ordering;

pub use csr::CsrMatrix;
pub use gram::{GramSum, Pattern};
pub use graph::Graph;
#[cfg(test)]
pub(crate) use ordering::five_point_laplacian;
pub use ordering::{breadth_first_order, permuted};

use crate::{Point, Result};
use rayon::prelude::*;
use std::sync::Arc;

/// Rows per parallel work item.
const BLOCK: usize = 1024;

/// A sparse `n × n` array of `D`-vectors on a shared [`Graph`].
#[derive(Debug, Clone, PartialEq)]
pub struct VecCsr<const D: usize> {
    graph: Arc<Graph>,
    values: Vec<Point<D>>,
}

impl<const D: usize> VecCsr<D> {
    /// Coefficients on `graph`, one per edge in CSR order.
    ///
    /// # Panics
    /// If `values.len() != graph.nnz()`.
    #[track_caller]
    pub fn new(graph: Arc<Graph>, values: Vec<Point<D>>) -> Self {
        assert_eq!(values.len(), graph.nnz(), "one coefficient per edge");
        VecCsr { graph, values }
    }

    /// The zero operator on `n` nodes (no stored entries).
    pub fn zeros(n: usize) -> Self {
        VecCsr {
            graph: Arc::new(Graph::from_parts(vec![0; n + 1], vec![])),
            values: vec![],
        }
    }

    /// The diagonal operator `Γ_ij = δ_ij g_i` on `n` nodes with `g` given on sorted `rows`.
    ///
    /// # Panics
    /// If `rows` and `values` differ in length.
    #[track_caller]
    pub fn diagonal(n: usize, rows: &[usize], values: Vec<Point<D>>) -> Self {
        assert_eq!(rows.len(), values.len(), "one value per diagonal row");
        VecCsr::new(Arc::new(Graph::diagonal(n, rows)), values)
    }

    /// Fills the coefficients of every row in parallel: `fill(i, columns, out)` writes the
    /// coefficients of row `i`, whose columns are `columns`, into `out`.
    ///
    /// # Errors
    /// The error `fill` returns for the lowest failing row (deterministic whatever the thread
    /// schedule: each block stops at its first failure, and the first failing block is kept).
    pub fn try_from_rows<E: Send>(
        graph: Arc<Graph>,
        fill: impl Fn(usize, &[u32], &mut [Point<D>]) -> Result<(), E> + Sync,
    ) -> Result<Self, E> {
        let mut values = vec![Point::zeros(); graph.nnz()];
        let offsets = graph.offsets();
        let n = graph.n_rows();
        // Split the value array at block boundaries so that blocks own disjoint slices.
        let mut blocks = Vec::with_capacity(n.div_ceil(BLOCK));
        let mut rest: &mut [Point<D>] = &mut values;
        for start in (0..n).step_by(BLOCK) {
            let end = (start + BLOCK).min(n);
            let (head, tail) = rest.split_at_mut(offsets[end] - offsets[start]);
            blocks.push((start, end, head));
            rest = tail;
        }
        let outcomes: Vec<Result<(), E>> = blocks
            .into_par_iter()
            .map(|(start, end, block)| {
                let base = offsets[start];
                for i in start..end {
                    let out = &mut block[offsets[i] - base..offsets[i + 1] - base];
                    fill(i, graph.row(i), out)?;
                }
                Ok(())
            })
            .collect();
        outcomes.into_iter().collect::<Result<(), E>>()?;
        Ok(VecCsr { graph, values })
    }

    /// The sparsity graph.
    pub fn graph(&self) -> &Arc<Graph> {
        &self.graph
    }

    /// The coefficients, in CSR order.
    pub fn values(&self) -> &[Point<D>] {
        &self.values
    }

    /// Mutable coefficients, in CSR order.
    pub fn values_mut(&mut self) -> &mut [Point<D>] {
        &mut self.values
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.graph.n_rows()
    }

    /// Number of stored coefficients.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Row `i`: its columns and coefficients.
    pub fn row(&self, i: usize) -> (&[u32], &[Point<D>]) {
        let offsets = self.graph.offsets();
        (self.graph.row(i), &self.values[offsets[i]..offsets[i + 1]])
    }

    /// The coefficient `(i, j)` (zero if not stored).
    pub fn get(&self, i: usize, j: usize) -> Point<D> {
        self.graph.position(i, j).map_or(Point::zeros(), |k| self.values[k])
    }

    /// `Σ_j A_ij f_j` for a scalar field `f`.
    ///
    /// # Panics
    /// If `f` has the wrong length.
    #[track_caller]
    pub fn apply_scalar(&self, f: &[f64]) -> Vec<Point<D>> {
        assert_eq!(f.len(), self.n_rows(), "field length");
        (0..self.n_rows())
            .into_par_iter()
            .map(|i| {
                let (columns, values) = self.row(i);
                columns.iter().zip(values).map(|(&j, a)| a * f[j as usize]).sum()
            })
            .collect()
    }

    /// `Σ_j A_ij · u_j` for a vector field `u`.
    ///
    /// # Panics
    /// If `u` has the wrong length.
    #[track_caller]
    pub fn apply_vector(&self, u: &[Point<D>]) -> Vec<f64> {
        assert_eq!(u.len(), self.n_rows(), "field length");
        (0..self.n_rows())
            .into_par_iter()
            .map(|i| {
                let (columns, values) = self.row(i);
                columns.iter().zip(values).map(|(&j, a)| a.dot(&u[j as usize])).sum()
            })
            .collect()
    }

    /// Column sums `Σ_i A_ij`.
    pub fn column_sums(&self) -> Vec<Point<D>> {
        let mut sums = vec![Point::zeros(); self.n_rows()];
        for (&j, a) in self.graph.indices().iter().zip(&self.values) {
            sums[j as usize] += a;
        }
        sums
    }

    /// Row sums `Σ_j A_ij`.
    pub fn row_sums(&self) -> Vec<Point<D>> {
        (0..self.n_rows())
            .into_par_iter()
            .map(|i| self.row(i).1.iter().sum())
            .collect()
    }

    /// The transpose `(Aᵀ)_ij = A_ji`.
    pub fn transpose(&self) -> Self {
        let (graph, source) = self.graph.transpose();
        let values = source.iter().map(|&k| self.values[k]).collect();
        VecCsr {
            graph: Arc::new(graph),
            values,
        }
    }

    /// `a · self + b · other` on the union of the two graphs.
    ///
    /// # Panics
    /// If the row counts differ.
    #[track_caller]
    pub fn linear_combination(&self, a: f64, other: &Self, b: f64) -> Self {
        let graph = if Arc::ptr_eq(&self.graph, &other.graph) || *self.graph == *other.graph {
            self.graph.clone()
        } else {
            Arc::new(self.graph.union(&other.graph))
        };
        let offsets = graph.offsets().to_vec();
        let mut values = vec![Point::zeros(); graph.nnz()];
        for (source, scale) in [(self, a), (other, b)] {
            for i in 0..source.n_rows() {
                let (columns, coefficients) = source.row(i);
                let row = graph.row(i);
                let mut k = 0;
                for (&j, c) in columns.iter().zip(coefficients) {
                    while row[k] != j {
                        k += 1;
                    }
                    values[offsets[i] + k] += c * scale;
                }
            }
        }
        VecCsr { graph, values }
    }

    /// Keeps the rows `i` with `keep[i]` and drops the others (used to restrict a boundary
    /// operator to a part of the boundary: the left slot is the flux/test side).
    ///
    /// # Panics
    /// If `keep` has the wrong length.
    #[track_caller]
    pub fn restrict_rows(&self, keep: &[bool]) -> Self {
        assert_eq!(keep.len(), self.n_rows(), "mask length");
        let mut rows = Vec::with_capacity(self.n_rows());
        let mut values = Vec::new();
        for (i, &kept) in keep.iter().enumerate() {
            let (columns, coefficients) = self.row(i);
            rows.push(if kept { columns.to_vec() } else { vec![] });
            if kept {
                values.extend_from_slice(coefficients);
            }
        }
        VecCsr {
            graph: Arc::new(Graph::from_rows(rows)),
            values,
        }
    }

    /// Frobenius norm `(Σ_ij ‖A_ij‖²)^{1/2}`.
    pub fn frobenius_norm(&self) -> f64 {
        self.values.iter().map(|a| a.norm_squared()).sum::<f64>().sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> VecCsr<2> {
        let graph = Arc::new(Graph::from_rows(vec![vec![0, 2], vec![1], vec![0, 1, 2]]));
        let values = (1..=6).map(|k| Point::<2>::new(k as f64, -(k as f64))).collect();
        VecCsr::new(graph, values)
    }

    #[test]
    fn row_fill_reports_the_lowest_failing_row() {
        // Rows from 1500 on fail, across several parallel blocks: the error must always name
        // row 1500, not whichever block a thread reached first.
        let graph = Arc::new(Graph::from_rows((0..10_000u32).map(|i| vec![i]).collect()));
        for _ in 0..20 {
            let result =
                VecCsr::<2>::try_from_rows(
                    graph.clone(),
                    |i, _, _| {
                        if i >= 1500 {
                            Err(i)
                        } else {
                            Ok(())
                        }
                    },
                );
            assert_eq!(result.unwrap_err(), 1500);
        }
    }

    #[test]
    fn transpose_is_an_involution_and_swaps_entries() {
        let a = example();
        let t = a.transpose();
        assert_eq!(t.get(2, 0), a.get(0, 2));
        assert_eq!(t.get(1, 2), a.get(2, 1));
        assert_eq!(t.transpose(), a);
    }

    #[test]
    fn products_sums_and_combinations_agree() {
        let a = example();
        let f = [1.0, 2.0, 3.0];
        // (Aᵀ f) summed = column sums weighted; check Σ_i (A f)_i = Σ_j f_j colsum_j.
        let af: Point<2> = a.apply_scalar(&f).iter().sum();
        let weighted: Point<2> = a.column_sums().iter().zip(f).map(|(c, x)| c * x).sum();
        assert_eq!(af, weighted);
        let diagonal = VecCsr::diagonal(
            3,
            &[1, 2],
            vec![Point::<2>::new(10.0, 0.0), Point::<2>::new(0.0, 10.0)],
        );
        let c = a.linear_combination(1.0, &diagonal, -1.0);
        assert_eq!(c.get(1, 1), a.get(1, 1) - Point::<2>::new(10.0, 0.0));
        assert_eq!(c.get(2, 0), a.get(2, 0));
        assert_eq!(c.get(0, 1), Point::<2>::zeros());
        let r = a.restrict_rows(&[false, true, true]);
        assert_eq!(r.get(0, 0), Point::<2>::zeros());
        assert_eq!(r.get(2, 2), a.get(2, 2));
    }
}
