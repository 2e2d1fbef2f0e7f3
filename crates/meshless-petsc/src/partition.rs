//! The partition of a distributed system: a bandwidth-reducing order of the matrix graph
//! (reverse Cuthill–McKee, RCM) cut into contiguous ranges of equal work (stored entries).
//!
//! The issue asks for a space-filling-curve order of the nodes; the solver engine sees the
//! assembled matrix only (scalar and vector unknowns alike), so the order is taken from its
//! graph instead. RCM's breadth-first levels are fronts across the domain, so each range is a
//! connected slab whose boundary with the next range is one front: the off-process entries a
//! rank holds grow like `n^{(D−1)/D}`, as for a curve order. It is deterministic (ties by
//! degree, then by index), so every rank computes the same partition without communicating.

use meshless::sparse::CsrMatrix;
use std::collections::VecDeque;
use std::ops::Range;

/// A permutation of the rows and its cut into one contiguous range per rank.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Partition {
    /// `order[new] = old`: the row of the library's numbering at each distributed position.
    pub order: Vec<usize>,
    /// `position[old] = new`.
    pub position: Vec<usize>,
    /// The distributed rows owned by each rank.
    pub ranges: Vec<Range<usize>>,
}

impl Partition {
    /// The RCM order of the symmetrised pattern of `k`, cut into `ranks` ranges of about equal
    /// `Σ (row length + 1)`. A range is empty only when there are fewer rows than ranks.
    ///
    /// # Panics
    /// If `k` is not square or `ranks == 0`.
    pub fn new(k: &CsrMatrix, ranks: usize) -> Self {
        assert_eq!(k.n_rows(), k.n_cols(), "a square matrix");
        assert!(ranks > 0, "at least one rank");
        let order = reverse_cuthill_mckee(k);
        let mut position = vec![0; order.len()];
        for (new, &old) in order.iter().enumerate() {
            position[old] = new;
        }
        let work: Vec<usize> = order.iter().map(|&old| k.row(old).0.len() + 1).collect();
        Partition {
            ranges: split(&work, ranks),
            order,
            position,
        }
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }
}

/// Contiguous ranges of `work.len()` items, one per rank, each ending at the first item whose
/// running total reaches `(r + 1)/ranks` of the whole.
fn split(work: &[usize], ranks: usize) -> Vec<Range<usize>> {
    let total: usize = work.iter().sum();
    let mut ranges = Vec::with_capacity(ranks);
    let (mut start, mut item, mut running) = (0, 0, 0usize);
    for r in 0..ranks {
        let target = (total as u128 * (r as u128 + 1)).div_ceil(ranks as u128) as usize;
        while item < work.len() && running < target {
            running += work[item];
            item += 1;
        }
        ranges.push(start..item);
        start = item;
    }
    ranges
}

/// Reverse Cuthill–McKee on the symmetrised pattern of `k`: breadth-first from a
/// pseudo-peripheral row of each connected component (the last row reached from a
/// minimum-degree row), neighbours by increasing degree, the whole order reversed.
fn reverse_cuthill_mckee(k: &CsrMatrix) -> Vec<usize> {
    let n = k.n_rows();
    let mut neighbours: Vec<Vec<usize>> = (0..n)
        .map(|i| k.row(i).0.iter().map(|&j| j as usize).filter(|&j| j != i).collect())
        .collect();
    for i in 0..n {
        for &j in k.row(i).0 {
            if j as usize != i {
                neighbours[j as usize].push(i);
            }
        }
    }
    for list in &mut neighbours {
        list.sort_unstable();
        list.dedup();
    }
    let degree: Vec<usize> = neighbours.iter().map(Vec::len).collect();
    for list in &mut neighbours {
        list.sort_unstable_by_key(|&j| (degree[j], j));
    }
    let mut order = Vec::with_capacity(n);
    let mut visited = vec![false; n];
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&i| (degree[i], i));
    for &seed in &by_degree {
        if visited[seed] {
            continue;
        }
        let start = last_reached(seed, &neighbours);
        let mut queue = VecDeque::from([start]);
        visited[start] = true;
        while let Some(i) = queue.pop_front() {
            order.push(i);
            for &j in &neighbours[i] {
                if !visited[j] {
                    visited[j] = true;
                    queue.push_back(j);
                }
            }
        }
    }
    order.reverse();
    order
}

/// The last row a breadth-first search from `seed` reaches (a pseudo-peripheral row).
fn last_reached(seed: usize, neighbours: &[Vec<usize>]) -> usize {
    let mut seen = vec![false; neighbours.len()];
    seen[seed] = true;
    let mut queue = VecDeque::from([seed]);
    let mut last = seed;
    while let Some(i) = queue.pop_front() {
        last = i;
        for &j in &neighbours[i] {
            if !std::mem::replace(&mut seen[j], true) {
                queue.push_back(j);
            }
        }
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 5-point Laplacian of an `m × m` grid, rows numbered in a scrambled order.
    fn grid(m: usize) -> CsrMatrix {
        let scramble = |i: usize| (i * 7919) % (m * m);
        let rows = (0..m * m)
            .map(|s| {
                let i = (0..m * m).find(|&i| scramble(i) == s).unwrap();
                let (x, y) = (i % m, i / m);
                let mut row = vec![(s as u32, 4.0)];
                for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    if (0..m as i64).contains(&xx) && (0..m as i64).contains(&yy) {
                        let j = scramble(yy as usize * m + xx as usize);
                        row.push((j as u32, -1.0));
                    }
                }
                row.sort_by_key(|e| e.0);
                row
            })
            .collect();
        CsrMatrix::from_rows(m * m, rows)
    }

    #[test]
    fn the_order_is_a_permutation_and_the_ranges_cover_it_with_balanced_work() {
        let k = grid(30);
        for ranks in 1..=5 {
            let p = Partition::new(&k, ranks);
            let mut sorted = p.order.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..900).collect::<Vec<_>>());
            assert!(p.order.iter().enumerate().all(|(new, &old)| p.position[old] == new));
            assert_eq!(p.ranges.len(), ranks);
            assert_eq!(p.ranges[0].start, 0);
            assert_eq!(p.ranges[ranks - 1].end, 900);
            assert!(p.ranges.windows(2).all(|w| w[0].end == w[1].start));
            let sizes: Vec<usize> = p.ranges.iter().map(|r| r.len()).collect();
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 2 * 30, "{sizes:?}");
        }
    }

    #[test]
    fn rcm_makes_a_scrambled_grid_banded_so_each_range_is_a_slab() {
        let k = grid(30);
        let p = Partition::new(&k, 3);
        let position = &p.position;
        let bandwidth = (0..900)
            .flat_map(|old| {
                let i = position[old];
                k.row(old).0.iter().map(move |&j| i.abs_diff(position[j as usize]))
            })
            .max()
            .unwrap();
        // A front of the 30 × 30 grid is at most a diagonal: about 2 × 30 rows wide.
        assert!(bandwidth <= 62, "bandwidth {bandwidth}");
    }

    #[test]
    fn fewer_rows_than_ranks_leaves_ranks_empty_and_disconnected_graphs_are_ordered() {
        let k = CsrMatrix::diagonal(&[1.0, 2.0]);
        let p = Partition::new(&k, 3);
        assert_eq!(p.len(), 2);
        assert!(p.ranges.iter().any(|r| r.is_empty()));
        assert_eq!(p.ranges.iter().map(|r| r.len()).sum::<usize>(), 2);
    }
}
