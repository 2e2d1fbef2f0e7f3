//! Rectangular scalar CSR matrices: sampled shape functions `Φ_rj = φ_j(x_r)`, stacked
//! vector operators, and the assembled stiffness matrices of `pde`.

use rayon::prelude::*;

/// A sparse `n_rows × n_cols` real matrix in CSR form, columns sorted within each row.
#[derive(Debug, Clone, PartialEq)]
pub struct CsrMatrix {
    n_cols: usize,
    offsets: Vec<usize>,
    indices: Vec<u32>,
    values: Vec<f64>,
}

impl CsrMatrix {
    /// Builds the matrix from per-row `(column, value)` lists (any order; repeated columns are
    /// summed).
    ///
    /// # Panics
    /// If a column is `≥ n_cols`.
    #[track_caller]
    pub fn from_rows(n_cols: usize, mut rows: Vec<Vec<(u32, f64)>>) -> Self {
        // Rows are sorted and merged in parallel (a serial sort dominated 3-D assembly), each
        // in input order, so the sums of repeated columns do not depend on the thread count.
        rows.par_iter_mut().for_each(|row| {
            row.sort_unstable_by_key(|e| e.0);
            row.dedup_by(|later, kept| {
                let repeated = later.0 == kept.0;
                if repeated {
                    kept.1 += later.1;
                }
                repeated
            });
        });
        if let Some(j) = rows.iter().filter_map(|row| row.last()).map(|e| e.0).max() {
            assert!((j as usize) < n_cols, "column {j} out of {n_cols}");
        }
        let mut offsets = Vec::with_capacity(rows.len() + 1);
        offsets.push(0);
        let nnz = rows.iter().map(Vec::len).sum();
        let mut indices = Vec::with_capacity(nnz);
        let mut values = Vec::with_capacity(nnz);
        for row in rows {
            indices.extend(row.iter().map(|e| e.0));
            values.extend(row.iter().map(|e| e.1));
            offsets.push(indices.len());
        }
        CsrMatrix {
            n_cols,
            offsets,
            indices,
            values,
        }
    }

    /// The matrix of CSR arrays: row `r` holds columns `indices[offsets[r]..offsets[r + 1]]`
    /// (sorted, distinct) with `values` alongside.
    ///
    /// # Panics
    /// If the arrays are inconsistent or a row's columns are not sorted, distinct and
    /// `< n_cols`.
    #[track_caller]
    pub fn from_parts(
        n_cols: usize,
        offsets: Vec<usize>,
        indices: Vec<u32>,
        values: Vec<f64>,
    ) -> Self {
        assert!(!offsets.is_empty() && offsets[0] == 0, "offsets start at 0");
        assert_eq!(
            offsets.last().copied(),
            Some(indices.len()),
            "offsets end at nnz"
        );
        assert_eq!(indices.len(), values.len(), "one value per index");
        for r in 0..offsets.len() - 1 {
            let row = &indices[offsets[r]..offsets[r + 1]];
            assert!(
                row.windows(2).all(|w| w[0] < w[1]),
                "row {r}: columns sorted and distinct"
            );
            if let Some(&j) = row.last() {
                assert!((j as usize) < n_cols, "column {j} out of {n_cols}");
            }
        }
        CsrMatrix {
            n_cols,
            offsets,
            indices,
            values,
        }
    }

    /// The `n × n` diagonal matrix `diag(d)`.
    pub fn diagonal(d: &[f64]) -> Self {
        CsrMatrix {
            n_cols: d.len(),
            offsets: (0..=d.len()).collect(),
            indices: (0..d.len() as u32).collect(),
            values: d.to_vec(),
        }
    }

    /// The square matrix with each pinned row and column `p` replaced by the unit vector `e_p`
    /// scaled by `|M_pp|` (or 1 if that is zero): the system it gives fixes
    /// `x_p = b_p / |M_pp|` and keeps the other rows' coupling to the rest. Pinning one node of
    /// a symmetric semi-definite matrix whose null space is the constants leaves it definite;
    /// pinning `D + 1` affinely independent nodes does the same for the null space `{1, x}`.
    ///
    /// # Panics
    /// If the matrix is not square or a pinned row is out of range.
    #[track_caller]
    pub fn pinned(&self, pins: &[usize]) -> Self {
        assert_eq!(self.n_rows(), self.n_cols, "a square matrix");
        let mut is_pinned = vec![false; self.n_cols];
        for &p in pins {
            assert!(p < self.n_cols, "pinned row {p} out of {}", self.n_cols);
            is_pinned[p] = true;
        }
        let rows = (0..self.n_rows())
            .map(|r| {
                if is_pinned[r] {
                    let scale = match self.get(r, r).abs() {
                        d if d > 0.0 => d,
                        _ => 1.0,
                    };
                    return vec![(r as u32, scale)];
                }
                let (columns, values) = self.row(r);
                columns
                    .iter()
                    .zip(values)
                    .filter(|(&j, _)| !is_pinned[j as usize])
                    .map(|(&j, &v)| (j, v))
                    .collect()
            })
            .collect();
        CsrMatrix::from_rows(self.n_cols, rows)
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Number of columns.
    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Row offsets (length `n_rows + 1`).
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// Column indices, concatenated over rows.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// Stored values, concatenated over rows.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Row `r`: its columns and values.
    pub fn row(&self, r: usize) -> (&[u32], &[f64]) {
        let range = self.offsets[r]..self.offsets[r + 1];
        (&self.indices[range.clone()], &self.values[range])
    }

    /// The entry `(r, j)` (zero if not stored).
    pub fn get(&self, r: usize, j: usize) -> f64 {
        let (columns, values) = self.row(r);
        columns.binary_search(&(j as u32)).map_or(0.0, |k| values[k])
    }

    /// `y = M x`.
    ///
    /// # Panics
    /// If `x.len() != n_cols`.
    #[track_caller]
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        assert_eq!(x.len(), self.n_cols, "vector length");
        (0..self.n_rows())
            .into_par_iter()
            .map(|r| {
                let (columns, values) = self.row(r);
                columns.iter().zip(values).map(|(&j, v)| v * x[j as usize]).sum()
            })
            .collect()
    }

    /// `y = Mᵀ x`.
    ///
    /// # Panics
    /// If `x.len() != n_rows`.
    #[track_caller]
    pub fn transpose_mul_vec(&self, x: &[f64]) -> Vec<f64> {
        assert_eq!(x.len(), self.n_rows(), "vector length");
        let mut y = vec![0.0; self.n_cols];
        for (r, &x_r) in x.iter().enumerate() {
            let (columns, values) = self.row(r);
            for (&j, v) in columns.iter().zip(values) {
                y[j as usize] += v * x_r;
            }
        }
        y
    }

    /// The transpose.
    pub fn transpose(&self) -> Self {
        let mut counts = vec![0usize; self.n_cols + 1];
        for &j in &self.indices {
            counts[j as usize + 1] += 1;
        }
        for j in 0..self.n_cols {
            counts[j + 1] += counts[j];
        }
        let offsets = counts.clone();
        let mut next = counts;
        let mut indices = vec![0u32; self.nnz()];
        let mut values = vec![0.0; self.nnz()];
        for r in 0..self.n_rows() {
            let (columns, row_values) = self.row(r);
            for (&j, &v) in columns.iter().zip(row_values) {
                let k = next[j as usize];
                indices[k] = r as u32;
                values[k] = v;
                next[j as usize] += 1;
            }
        }
        CsrMatrix {
            n_cols: self.n_rows(),
            offsets,
            indices,
            values,
        }
    }

    /// `a · self + b · other`.
    ///
    /// # Panics
    /// If the shapes differ.
    #[track_caller]
    pub fn linear_combination(&self, a: f64, other: &Self, b: f64) -> Self {
        assert_eq!(
            (self.n_rows(), self.n_cols),
            (other.n_rows(), other.n_cols),
            "matrix shapes"
        );
        let rows = (0..self.n_rows())
            .into_par_iter()
            .map(|r| {
                // Both rows are sorted: merge them.
                let (c1, v1) = self.row(r);
                let (c2, v2) = other.row(r);
                let mut row: Vec<(u32, f64)> = Vec::with_capacity(c1.len() + c2.len());
                let (mut p, mut q) = (0, 0);
                while p < c1.len() && q < c2.len() {
                    match c1[p].cmp(&c2[q]) {
                        std::cmp::Ordering::Less => {
                            row.push((c1[p], a * v1[p]));
                            p += 1;
                        }
                        std::cmp::Ordering::Greater => {
                            row.push((c2[q], b * v2[q]));
                            q += 1;
                        }
                        std::cmp::Ordering::Equal => {
                            row.push((c1[p], a * v1[p] + b * v2[q]));
                            p += 1;
                            q += 1;
                        }
                    }
                }
                row.extend(c1[p..].iter().zip(&v1[p..]).map(|(&j, v)| (j, a * v)));
                row.extend(c2[q..].iter().zip(&v2[q..]).map(|(&j, v)| (j, b * v)));
                row
            })
            .collect();
        Self::from_rows(self.n_cols, rows)
    }

    /// `M ⊗ I_d`, the matrix acting on `d`-component fields stored node by node: entry
    /// `(d r + l, d j + l) = M_rj` for every component `l < d`.
    pub fn kron_identity(&self, d: usize) -> Self {
        let rows = (0..self.n_rows() * d)
            .map(|rl| {
                let (r, l) = (rl / d, rl % d);
                let (columns, values) = self.row(r);
                columns
                    .iter()
                    .zip(values)
                    .map(|(&j, &v)| ((d * j as usize + l) as u32, v))
                    .collect()
            })
            .collect();
        Self::from_rows(self.n_cols * d, rows)
    }

    /// `M` applied to component `l` of a `d`-component field stored node by node: entry
    /// `(r, d j + l) = M_rj`, so that `(M_l u)_r = Σ_j M_rj u_{j,l}`.
    ///
    /// # Panics
    /// If `l ≥ d`.
    #[track_caller]
    pub fn on_component(&self, d: usize, l: usize) -> Self {
        assert!(l < d, "component {l} of {d}");
        let mut spread = self.clone();
        spread.n_cols = self.n_cols * d;
        for j in &mut spread.indices {
            *j = (d * *j as usize + l) as u32;
        }
        spread
    }

    /// `diag(s) M`: row `r` scaled by `s[r]`.
    ///
    /// # Panics
    /// If `s.len() != n_rows`.
    #[track_caller]
    pub fn scale_rows(&self, s: &[f64]) -> Self {
        assert_eq!(s.len(), self.n_rows(), "one scale per row");
        let mut scaled = self.clone();
        for (r, &s_r) in s.iter().enumerate() {
            for v in &mut scaled.values[self.offsets[r]..self.offsets[r + 1]] {
                *v *= s_r;
            }
        }
        scaled
    }

    /// The weighted Gram product `Xᵀ diag(w) Y`, `(Xᵀ W Y)_jk = Σ_r X_rj w_r Y_rk`
    /// (row-by-row Gustavson product, parallel over the rows of the result).
    ///
    /// # Panics
    /// If `x`, `w` and `y` disagree in their number of rows.
    #[track_caller]
    pub fn weighted_gram(x: &Self, w: &[f64], y: &Self) -> Self {
        Self::weighted_gram_sum(&[(x, y)], w)
    }

    /// `Σ_t X_tᵀ diag(w) Y_t` in one pass ([`super::GramSum`]), e.g. the bulk stiffness
    /// `Σ_a A_aᵀ W A_a` of a `D`-component gradient: one product instead of `D` products and
    /// `D − 1` sums.
    ///
    /// # Panics
    /// If `terms` is empty, or the `X_t`, `Y_t` and `w` disagree in their number of rows, or
    /// the products in their shapes.
    #[track_caller]
    pub fn weighted_gram_sum(terms: &[(&Self, &Self)], w: &[f64]) -> Self {
        assert!(!terms.is_empty(), "at least one term");
        terms
            .iter()
            .fold(super::GramSum::new(), |sum, (x, y)| sum.gram(x, w, y))
            .assemble()
    }

    /// Whether `|M_jk − M_kj| ≤ tolerance · max|M|` for every entry.
    pub fn is_symmetric(&self, tolerance: f64) -> bool {
        if self.n_rows() != self.n_cols {
            return false;
        }
        let scale = self.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // Every stored M_jk against M_kj (0 if absent) covers every pair that has an entry.
        (0..self.n_rows()).into_par_iter().all(|j| {
            let (columns, values) = self.row(j);
            columns
                .iter()
                .zip(values)
                .all(|(&k, &v)| (v - self.get(k as usize, j)).abs() <= tolerance * scale)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gram_sum_equals_the_sum_of_grams() {
        let x1 = CsrMatrix::from_rows(3, vec![vec![(0, 1.0), (2, 2.0)], vec![(1, 3.0)]]);
        let x2 = CsrMatrix::from_rows(3, vec![vec![(1, -1.0)], vec![(0, 0.5), (2, 4.0)]]);
        let y1 = CsrMatrix::from_rows(2, vec![vec![(1, 4.0)], vec![(0, 5.0), (1, 6.0)]]);
        let y2 = CsrMatrix::from_rows(2, vec![vec![(0, 7.0)], vec![]]);
        let w = [2.0, 1.0];
        let fused = CsrMatrix::weighted_gram_sum(&[(&x1, &y1), (&x2, &y2)], &w);
        let separate = CsrMatrix::weighted_gram(&x1, &w, &y1).linear_combination(
            1.0,
            &CsrMatrix::weighted_gram(&x2, &w, &y2),
            1.0,
        );
        assert_eq!(fused, separate);
    }

    #[test]
    fn component_expansions_act_on_interleaved_fields() {
        let m = CsrMatrix::from_rows(3, vec![vec![(0, 1.0), (2, 2.0)], vec![(1, 3.0)]]);
        // u = (u_0, u_1, u_2) with two components each, stored node by node.
        let u = [1.0, 10.0, 2.0, 20.0, 3.0, 30.0];
        let expanded = m.kron_identity(2);
        assert_eq!((expanded.n_rows(), expanded.n_cols()), (4, 6));
        assert_eq!(expanded.mul_vec(&u), vec![7.0, 70.0, 6.0, 60.0]);
        let second = m.on_component(2, 1);
        assert_eq!((second.n_rows(), second.n_cols()), (2, 6));
        assert_eq!(second.mul_vec(&u), vec![70.0, 60.0]);
    }

    #[test]
    fn gram_transpose_and_combination_match_dense_algebra() {
        let x = CsrMatrix::from_rows(3, vec![vec![(0, 1.0), (2, 2.0)], vec![(1, 3.0)]]);
        let y = CsrMatrix::from_rows(2, vec![vec![(1, 4.0)], vec![(0, 5.0), (1, 6.0)]]);
        let g = CsrMatrix::weighted_gram(&x, &[2.0, 1.0], &y);
        assert_eq!((g.n_rows(), g.n_cols()), (3, 2));
        assert_eq!(g.get(0, 1), 8.0);
        assert_eq!(g.get(2, 1), 16.0);
        assert_eq!(g.get(1, 0), 15.0);
        assert_eq!(g.get(1, 1), 18.0);
        assert_eq!(x.transpose().transpose(), x);
        let s = CsrMatrix::weighted_gram(&x, &[1.0, 1.0], &x);
        assert!(s.is_symmetric(0.0));
        let d = s.linear_combination(1.0, &CsrMatrix::diagonal(&[1.0, 1.0, 1.0]), -1.0);
        assert_eq!(d.get(0, 0), 0.0);
        assert_eq!(x.mul_vec(&[1.0, 1.0, 1.0]), vec![3.0, 3.0]);
        assert_eq!(x.transpose_mul_vec(&[1.0, 2.0]), vec![1.0, 6.0, 2.0]);
    }

    #[test]
    fn combination_merges_rows_and_symmetry_sees_missing_entries() {
        // Overlapping, interleaved and one-sided columns; a repeated column in `from_rows`.
        let p = CsrMatrix::from_rows(4, vec![vec![(3, 1.0), (0, 2.0), (3, 1.0)], vec![(1, 1.0)]]);
        let q = CsrMatrix::from_rows(4, vec![vec![(1, 5.0), (3, 4.0)], vec![]]);
        let c = p.linear_combination(2.0, &q, -1.0);
        assert_eq!(c.row(0), (&[0u32, 1, 3][..], &[4.0, -5.0, 0.0][..]));
        assert_eq!(c.row(1), (&[1u32][..], &[2.0][..]));
        // An entry whose mirror is absent, and one whose mirror differs.
        let upper = CsrMatrix::from_rows(2, vec![vec![(0, 1.0), (1, 1.0)], vec![(1, 1.0)]]);
        assert!(!upper.is_symmetric(1e-12));
        let skew = CsrMatrix::from_rows(2, vec![vec![(1, 1.0)], vec![(0, 1.0 + 1e-6)]]);
        assert!(!skew.is_symmetric(1e-9) && skew.is_symmetric(1e-5));
    }
}
