//! Directed graphs in CSR form: the sparsity pattern shared by gradient and boundary
//! coefficients (the thesis's "graph of the gradient", Def. 2.9 and Fig. 2.2).

/// A directed graph in CSR form: row `i` lists the columns `j` of its edges `(i, j)`, sorted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Graph {
    offsets: Vec<usize>,
    indices: Vec<u32>,
}

impl Graph {
    /// Builds the graph from per-row neighbour lists.
    ///
    /// # Panics
    /// If an index does not fit in `u32`.
    pub fn from_rows(rows: Vec<Vec<u32>>) -> Self {
        let mut offsets = Vec::with_capacity(rows.len() + 1);
        offsets.push(0);
        let mut indices = Vec::with_capacity(rows.iter().map(Vec::len).sum());
        for row in rows {
            indices.extend_from_slice(&row);
            offsets.push(indices.len());
        }
        Graph { offsets, indices }
    }

    /// Number of rows (nodes).
    pub fn n_rows(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Total number of stored entries.
    pub fn nnz(&self) -> usize {
        self.indices.len()
    }

    /// The neighbours of `i`, sorted, `i` included.
    pub fn row(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Row offsets (length `n_rows + 1`).
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// Column indices of all rows, concatenated.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// Assembles a graph from CSR arrays.
    ///
    /// # Panics
    /// If `offsets` is not a non-decreasing sequence starting at 0 and ending at `indices.len()`.
    #[track_caller]
    pub fn from_parts(offsets: Vec<usize>, indices: Vec<u32>) -> Self {
        assert!(
            offsets.first() == Some(&0)
                && offsets.last() == Some(&indices.len())
                && offsets.windows(2).all(|w| w[0] <= w[1]),
            "invalid CSR offsets"
        );
        Graph { offsets, indices }
    }

    /// Position of the entry `(i, j)` in [`Graph::indices`], if present.
    pub fn position(&self, i: usize, j: usize) -> Option<usize> {
        let row = self.row(i);
        row.binary_search(&(j as u32)).ok().map(|k| self.offsets[i] + k)
    }

    /// The diagonal graph `{(i, i) : i ∈ rows}` on `n` nodes (`rows` sorted, distinct).
    pub fn diagonal(n: usize, rows: &[usize]) -> Self {
        let mut offsets = vec![0; n + 1];
        for &i in rows {
            offsets[i + 1] = 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        Graph {
            offsets,
            indices: rows.iter().map(|&i| i as u32).collect(),
        }
    }

    /// The transposed graph: edge `(j, i)` for every edge `(i, j)`, with, for each new entry,
    /// the position of its source entry in `self`.
    pub fn transpose(&self) -> (Graph, Vec<usize>) {
        let n = self.n_rows();
        let mut offsets = vec![0usize; n + 1];
        for &j in &self.indices {
            offsets[j as usize + 1] += 1;
        }
        for j in 0..n {
            offsets[j + 1] += offsets[j];
        }
        let mut next = offsets.clone();
        let mut indices = vec![0u32; self.indices.len()];
        let mut source = vec![0usize; self.indices.len()];
        for i in 0..n {
            for k in self.offsets[i]..self.offsets[i + 1] {
                let j = self.indices[k] as usize;
                indices[next[j]] = i as u32;
                source[next[j]] = k;
                next[j] += 1;
            }
        }
        (Graph { offsets, indices }, source)
    }

    /// The union of two graphs on the same nodes.
    ///
    /// # Panics
    /// If the row counts differ.
    #[track_caller]
    pub fn union(&self, other: &Graph) -> Graph {
        assert_eq!(
            self.n_rows(),
            other.n_rows(),
            "graph union needs equal node counts"
        );
        let mut offsets = Vec::with_capacity(self.n_rows() + 1);
        offsets.push(0);
        let mut indices = Vec::with_capacity(self.nnz().max(other.nnz()));
        for i in 0..self.n_rows() {
            let (a, b) = (self.row(i), other.row(i));
            let (mut p, mut q) = (0, 0);
            while p < a.len() || q < b.len() {
                let next = match (a.get(p), b.get(q)) {
                    (Some(&x), Some(&y)) if x == y => {
                        p += 1;
                        q += 1;
                        x
                    }
                    (Some(&x), Some(&y)) if x < y => {
                        p += 1;
                        x
                    }
                    (Some(&x), None) => {
                        p += 1;
                        x
                    }
                    (_, Some(&y)) => {
                        q += 1;
                        y
                    }
                    (None, None) => unreachable!("loop condition"),
                };
                indices.push(next);
            }
            offsets.push(indices.len());
        }
        Graph { offsets, indices }
    }

    /// Splits into offsets and indices.
    pub fn into_parts(self) -> (Vec<usize>, Vec<u32>) {
        (self.offsets, self.indices)
    }
}
