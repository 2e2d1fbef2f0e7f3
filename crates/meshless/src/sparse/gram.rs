//! Sums of weighted Gram products, `K = Σ_t X_tᵀ diag(w_t) Y_t + Σ_s M_s`, assembled in one
//! pass into one CSR matrix.
//!
//! Every Galerkin stiffness of `pde` has this shape: the bulk is a sum over the integration
//! points `c` (`X = Y = G_a`, the gradient components, `w_c = κ/V(c)`), the Nitsche consistency
//! and penalty terms are sums over the boundary faces (`Φ_F` against the flux `F`, `Φ_F` against
//! itself), the stabilisation (4.15) is a sum over the nodes (`X = Y = I − Φ_C`). Building each
//! product as its own matrix and adding them with `linear_combination` materialises the full
//! pattern of `K` once per term (with a `Vec<Vec<(u32, f64)>>` staging of 16 bytes an entry and a
//! sort per row); here the work is done once:
//!
//! 1. **symbolic phase** ([`GramSum::pattern`]): the pattern of `K`, the union over the terms of
//!    `{k : X_rj ≠ 0, Y_rk ≠ 0 for some r}` (and of the patterns of the `M_s`), from the index
//!    arrays alone, row by row in parallel; terms whose `X` and `Y` have the same patterns as an
//!    earlier term's (the `D` gradient components) are visited once;
//! 2. **numeric phase** ([`GramSum::fill`]): each row's values accumulated in place into the
//!    final value array (a thread-local map from column to position in the row), parallel over
//!    blocks of rows. Each row sums its terms in the order they were added, so the result does
//!    not depend on the thread count.
//!
//! The weights are folded into the stored transposes `X_tᵀ diag(w_t)` when a term is added.

use super::CsrMatrix;
use rayon::prelude::*;

/// Rows per parallel work item.
const BLOCK: usize = 256;

/// The pattern of a sum: row `j` holds the sorted, distinct columns
/// `indices[offsets[j]..offsets[j + 1]]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pattern {
    /// Row offsets (length `n_rows + 1`).
    pub offsets: Vec<usize>,
    /// Column indices, concatenated over rows.
    pub indices: Vec<u32>,
}

/// One term `Xᵀ diag(w) Y`, stored as `Xᵀ diag(w)` (rows the result's rows) and `Y`.
#[derive(Debug)]
struct Gram<'a> {
    weighted_xt: CsrMatrix,
    y: &'a CsrMatrix,
}

/// A sum `Σ_t X_tᵀ diag(w_t) Y_t + Σ_s M_s` to be assembled (module doc).
#[derive(Debug, Default)]
pub struct GramSum<'a> {
    shape: Option<(usize, usize)>,
    grams: Vec<Gram<'a>>,
    matrices: Vec<&'a CsrMatrix>,
}

impl<'a> GramSum<'a> {
    /// The empty sum.
    pub fn new() -> Self {
        GramSum::default()
    }

    /// Adds `Xᵀ diag(w) Y`, `(Xᵀ W Y)_jk = Σ_r X_rj w_r Y_rk`.
    ///
    /// # Panics
    /// If `x`, `w` and `y` disagree in their number of rows, or the product's shape differs
    /// from the earlier terms'.
    #[track_caller]
    pub fn gram(mut self, x: &CsrMatrix, w: &[f64], y: &'a CsrMatrix) -> Self {
        assert_eq!(x.n_rows(), y.n_rows(), "row counts of X and Y");
        assert_eq!(w.len(), x.n_rows(), "one weight per row");
        self.check_shape((x.n_cols(), y.n_cols()));
        self.grams.push(Gram {
            weighted_xt: x.scale_rows(w).transpose(),
            y,
        });
        self
    }

    /// Adds the product `L Y` (the term `Xᵀ diag(1) Y` with `X = Lᵀ`).
    ///
    /// # Panics
    /// If `left.n_cols() != y.n_rows()`, or the product's shape differs from the earlier
    /// terms'.
    #[track_caller]
    pub fn product(mut self, left: CsrMatrix, y: &'a CsrMatrix) -> Self {
        assert_eq!(left.n_cols(), y.n_rows(), "columns of L and rows of Y");
        self.check_shape((left.n_rows(), y.n_cols()));
        self.grams.push(Gram {
            weighted_xt: left,
            y,
        });
        self
    }

    /// Adds the matrix `m`.
    ///
    /// # Panics
    /// If its shape differs from the earlier terms'.
    #[track_caller]
    pub fn matrix(mut self, m: &'a CsrMatrix) -> Self {
        self.check_shape((m.n_rows(), m.n_cols()));
        self.matrices.push(m);
        self
    }

    #[track_caller]
    fn check_shape(&mut self, shape: (usize, usize)) {
        match self.shape {
            None => self.shape = Some(shape),
            Some(s) => assert_eq!(s, shape, "shape of a term of the sum"),
        }
    }

    /// `(n_rows, n_cols)` of the sum.
    ///
    /// # Panics
    /// If no term was added.
    #[track_caller]
    pub fn shape(&self) -> (usize, usize) {
        self.shape.expect("at least one term")
    }

    /// The symbolic phase: the pattern of the sum (module doc).
    ///
    /// # Panics
    /// If no term was added.
    #[track_caller]
    pub fn pattern(&self) -> Pattern {
        let (n_rows, n_cols) = self.shape();
        // Terms with the patterns of an earlier one add no column.
        let distinct: Vec<&Gram<'a>> = self
            .grams
            .iter()
            .enumerate()
            .filter(|(t, g)| {
                !self.grams[..*t]
                    .iter()
                    .any(|e| same_pattern(&e.weighted_xt, &g.weighted_xt) && same_pattern(e.y, g.y))
            })
            .map(|(_, g)| g)
            .collect();
        let blocks: Vec<(Vec<usize>, Vec<u32>)> = (0..n_rows.div_ceil(BLOCK))
            .into_par_iter()
            .map_init(
                || vec![false; n_cols],
                |seen, b| {
                    let rows = b * BLOCK..((b + 1) * BLOCK).min(n_rows);
                    let mut lengths = Vec::with_capacity(rows.len());
                    let mut indices = Vec::new();
                    for j in rows {
                        let start = indices.len();
                        let mut visit = |k: u32| {
                            if !seen[k as usize] {
                                seen[k as usize] = true;
                                indices.push(k);
                            }
                        };
                        for g in &distinct {
                            for &r in g.weighted_xt.row(j).0 {
                                g.y.row(r as usize).0.iter().for_each(|&k| visit(k));
                            }
                        }
                        for m in &self.matrices {
                            m.row(j).0.iter().for_each(|&k| visit(k));
                        }
                        let row = &mut indices[start..];
                        row.sort_unstable();
                        row.iter().for_each(|&k| seen[k as usize] = false);
                        lengths.push(row.len());
                    }
                    (lengths, indices)
                },
            )
            .collect();
        let mut offsets = Vec::with_capacity(n_rows + 1);
        offsets.push(0);
        let nnz = blocks.iter().map(|(_, ix)| ix.len()).sum();
        let mut indices = Vec::with_capacity(nnz);
        for (lengths, block) in blocks {
            for l in lengths {
                offsets.push(offsets.last().copied().unwrap_or(0) + l);
            }
            indices.extend_from_slice(&block);
        }
        Pattern { offsets, indices }
    }

    /// The numeric phase: the values of the sum on `pattern` (the result of
    /// [`GramSum::pattern`] for these terms), accumulated into `values` in place (module doc).
    ///
    /// # Panics
    /// If `values.len()` is not the pattern's number of entries, or the pattern does not have
    /// the sum's rows or misses one of its entries.
    #[track_caller]
    pub fn fill(&self, pattern: &Pattern, values: &mut [f64]) {
        let (n_rows, n_cols) = self.shape();
        let offsets = &pattern.offsets;
        assert_eq!(
            offsets.len(),
            n_rows + 1,
            "one pattern row per row of the sum"
        );
        assert_eq!(values.len(), pattern.indices.len(), "one value per entry");
        values.fill(0.0);
        let mut blocks = Vec::with_capacity(n_rows.div_ceil(BLOCK));
        let mut rest = values;
        for b in 0..n_rows.div_ceil(BLOCK) {
            let rows = b * BLOCK..((b + 1) * BLOCK).min(n_rows);
            let (block, tail) = rest.split_at_mut(offsets[rows.end] - offsets[rows.start]);
            blocks.push((rows, block));
            rest = tail;
        }
        const ABSENT: u32 = u32::MAX;
        blocks.into_par_iter().for_each_init(
            || vec![ABSENT; n_cols],
            |position, (rows, block)| {
                let base = offsets[rows.start];
                for j in rows {
                    let columns = &pattern.indices[offsets[j]..offsets[j + 1]];
                    for (p, &k) in columns.iter().enumerate() {
                        position[k as usize] = p as u32;
                    }
                    let row = &mut block[offsets[j] - base..offsets[j + 1] - base];
                    let mut add = |k: u32, v: f64| {
                        let p = position[k as usize];
                        assert!(p != ABSENT, "column {k} of row {j} is not in the pattern");
                        row[p as usize] += v;
                    };
                    for g in &self.grams {
                        let (samples, xw) = g.weighted_xt.row(j);
                        for (&r, &x_rj) in samples.iter().zip(xw) {
                            let (columns, y_values) = g.y.row(r as usize);
                            for (&k, &y_rk) in columns.iter().zip(y_values) {
                                add(k, x_rj * y_rk);
                            }
                        }
                    }
                    for m in &self.matrices {
                        let (columns, m_values) = m.row(j);
                        for (&k, &v) in columns.iter().zip(m_values) {
                            add(k, v);
                        }
                    }
                    columns.iter().for_each(|&k| position[k as usize] = ABSENT);
                }
            },
        );
    }

    /// The sum as a matrix: [`GramSum::pattern`], then [`GramSum::fill`].
    ///
    /// # Panics
    /// If no term was added.
    #[track_caller]
    pub fn assemble(&self) -> CsrMatrix {
        let pattern = self.pattern();
        let mut values = vec![0.0; pattern.indices.len()];
        self.fill(&pattern, &mut values);
        CsrMatrix::from_parts(self.shape().1, pattern.offsets, pattern.indices, values)
    }
}

/// Whether `a` and `b` have the same shape and pattern.
fn same_pattern(a: &CsrMatrix, b: &CsrMatrix) -> bool {
    std::ptr::eq(a, b)
        || (a.n_cols() == b.n_cols() && a.offsets() == b.offsets() && a.indices() == b.indices())
}

#[cfg(test)]
// Dense reference loops read best with indices.
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// `M` as a dense row-major array.
    fn dense(m: &CsrMatrix) -> Vec<Vec<f64>> {
        (0..m.n_rows())
            .map(|r| (0..m.n_cols()).map(|k| m.get(r, k)).collect())
            .collect()
    }

    /// A seeded pseudo-random sparse `rows × cols` matrix with about `fill` of its entries.
    fn random(rows: usize, cols: usize, fill: f64, seed: u64) -> CsrMatrix {
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let rows = (0..rows)
            .map(|_| {
                (0..cols as u32)
                    .filter_map(|k| {
                        if next() < fill {
                            Some((k, 2.0 * next() - 1.0))
                        } else {
                            None
                        }
                    })
                    .collect()
            })
            .collect();
        CsrMatrix::from_rows(cols, rows)
    }

    #[test]
    fn a_sum_of_grams_and_matrices_equals_dense_algebra() {
        // Two terms on 7 samples, one on 5 (another sample set), one plain matrix; 600 result
        // rows so that several blocks run in parallel.
        let (n, m) = (600, 40);
        let x1 = random(7, n, 0.05, 1);
        let y1 = random(7, m, 0.3, 2);
        let x2 = random(5, n, 0.05, 3);
        let y2 = random(5, m, 0.3, 4);
        let plain = random(n, m, 0.02, 5);
        let (w1, w2) = (
            [0.5, -1.0, 2.0, 0.0, 3.0, 1.5, -0.25],
            [1.0, 2.0, -3.0, 0.5, 4.0],
        );
        let sum = GramSum::new()
            .gram(&x1, &w1, &y1)
            .gram(&x2, &w2, &y2)
            .matrix(&plain)
            .assemble();
        let (dx1, dy1, dx2, dy2, dp) = (
            dense(&x1),
            dense(&y1),
            dense(&x2),
            dense(&y2),
            dense(&plain),
        );
        let mut entries = 0;
        for j in 0..n {
            for k in 0..m {
                let expected: f64 = (0..7).map(|r| dx1[r][j] * w1[r] * dy1[r][k]).sum::<f64>()
                    + (0..5).map(|r| dx2[r][j] * w2[r] * dy2[r][k]).sum::<f64>()
                    + dp[j][k];
                assert!(
                    (sum.get(j, k) - expected).abs() <= 1e-14,
                    "entry ({j}, {k})"
                );
                let structural = (0..7).any(|r| dx1[r][j] != 0.0 && dy1[r][k] != 0.0)
                    || (0..5).any(|r| dx2[r][j] != 0.0 && dy2[r][k] != 0.0)
                    || dp[j][k] != 0.0;
                let stored = sum.row(j).0.binary_search(&(k as u32)).is_ok();
                assert_eq!(stored, structural, "pattern at ({j}, {k})");
                entries += usize::from(stored);
            }
        }
        assert_eq!(sum.nnz(), entries);
        assert!(entries > 1000, "the test matrix is not trivially sparse");
    }

    #[test]
    fn a_product_is_the_gram_of_the_transpose() {
        let left = random(30, 12, 0.2, 21);
        let y = random(12, 25, 0.3, 22);
        let product = GramSum::new().product(left.clone(), &y).assemble();
        let (dl, dy) = (dense(&left), dense(&y));
        for j in 0..30 {
            for k in 0..25 {
                let expected: f64 = (0..12).map(|r| dl[j][r] * dy[r][k]).sum();
                assert!(
                    (product.get(j, k) - expected).abs() <= 1e-14,
                    "entry ({j}, {k})"
                );
            }
        }
        let gram = GramSum::new().gram(&left.transpose(), &[1.0; 12], &y).assemble();
        assert_eq!(product, gram);
    }

    #[test]
    fn terms_sharing_a_pattern_are_visited_once_and_still_summed() {
        let x = random(30, 50, 0.1, 7);
        // Same pattern as x, other values.
        let mut doubled = x.clone();
        doubled = doubled.scale_rows(&[2.0; 30]);
        let w = vec![1.0; 30];
        let sum = GramSum::new().gram(&x, &w, &x).gram(&doubled, &w, &doubled);
        let single = GramSum::new().gram(&x, &w, &x).assemble();
        let total = sum.assemble();
        assert_eq!(total.offsets(), single.offsets());
        for (t, s) in total.values().iter().zip(single.values()) {
            assert!((t - 5.0 * s).abs() <= 1e-13 * s.abs().max(1.0));
        }
        assert!(total.is_symmetric(1e-14));
    }

    #[test]
    fn the_result_does_not_depend_on_the_thread_count() {
        let x = random(200, 900, 0.02, 11);
        let w: Vec<f64> = (0..200).map(|r| 1.0 + r as f64).collect();
        let sum = GramSum::new().gram(&x, &w, &x);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("a pool")
            .install(|| sum.assemble());
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("a pool")
            .install(|| sum.assemble());
        assert_eq!(one, two);
    }

    #[test]
    #[should_panic(expected = "shape of a term of the sum")]
    fn terms_of_different_shapes_are_refused() {
        let a = random(3, 4, 0.5, 1);
        let b = random(3, 5, 0.5, 2);
        let _ = GramSum::new().gram(&a, &[1.0; 3], &a).gram(&b, &[1.0; 3], &b);
    }

    #[test]
    #[should_panic(expected = "is not in the pattern")]
    fn a_pattern_missing_an_entry_is_refused() {
        let a = random(6, 8, 0.4, 3);
        let sum = GramSum::new().gram(&a, &[1.0; 6], &a);
        let mut pattern = sum.pattern();
        // Drop the first entry of the first non-empty row.
        let j = (0..8)
            .find(|&j| pattern.offsets[j + 1] > pattern.offsets[j])
            .expect("an entry");
        pattern.indices.remove(pattern.offsets[j]);
        for o in &mut pattern.offsets[j + 1..] {
            *o -= 1;
        }
        let mut values = vec![0.0; pattern.indices.len()];
        sum.fill(&pattern, &mut values);
    }
}
