//! The partitions of a distributed run:
//! - [`NodePartition`], of the distributed assembly ([`crate::assembly`]): the nodes in
//!   Morton order of their coordinates, cut into ranges of equal node count, and the cells
//!   given to the rank whose range of keys holds their centroid's key — made before any matrix
//!   exists;
//! - [`Partition`], of the replicated assembly ([`crate::solver`]): the bandwidth-reducing
//!   order of the assembled matrix's graph that the AMG smoother uses too
//!   ([`meshless::sparse::breadth_first_order`]), cut into contiguous ranges of equal work
//!   (stored entries).
//!
//! For the replicated assembly the solver engine sees the assembled matrix only (scalar and
//! vector unknowns alike), so the order is taken from its graph. Its breadth-first levels are
//! fronts across the domain, so each range is a connected slab whose boundary with the next
//! range is one front: the off-process entries a rank holds grow like `n^{(D−1)/D}`, as for a
//! curve order. It depends on the pattern alone, so every rank computes the same partition
//! without communicating.

use meshless::sparse::{breadth_first_order, CsrMatrix};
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
    /// The breadth-first order of the pattern of `k`, cut into `ranks` ranges of about equal
    /// `Σ (row length + 1)`. A range is empty only when there are fewer rows than ranks.
    ///
    /// # Panics
    /// If `k` is not square or `ranks == 0`.
    pub fn new(k: &CsrMatrix, ranks: usize) -> Self {
        assert_eq!(k.n_rows(), k.n_cols(), "a square matrix");
        assert!(ranks > 0, "at least one rank");
        let order = breadth_first_order(k);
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

/// The partition of the nodes of a distributed assembly ([`crate::assembly`]), made before
/// any matrix exists: the nodes in the Morton (Z-curve) order of their coordinates,
/// quantised on a `2^⌊63/D⌋` grid over their bounding box (ties by index), cut into one
/// contiguous range of about equal node count per rank. Work per node is about uniform on
/// the quasi-uniform clouds of the examples (boundary nodes have shorter rows: on the 3-D
/// peer problem at 60 000 nodes, 3 ranks hold 8.39–8.50 M entries). Cells and boundary
/// faces go with the curve too: [`NodePartition::owner`] gives a point (a cell centroid) to
/// the rank whose range of keys holds the point's key, so a rank's cells lie among its
/// nodes. Deterministic: every rank computes the same partition without communicating.
#[derive(Debug, Clone, PartialEq)]
pub struct NodePartition {
    /// `order[new] = old`: the node of the library's numbering at each distributed position.
    pub order: Vec<usize>,
    /// `position[old] = new`.
    pub position: Vec<usize>,
    /// The distributed positions owned by each rank.
    pub ranges: Vec<Range<usize>>,
    /// The key of the first node of each range but the first.
    bounds: Vec<u64>,
    /// The bounding box's lower corner and extent, per coordinate.
    lower: Vec<f64>,
    extent: Vec<f64>,
}

impl NodePartition {
    /// The Morton partition of `points` for `ranks` ranks.
    ///
    /// # Panics
    /// If `ranks == 0`.
    pub fn morton<const D: usize>(points: &[meshless::Point<D>], ranks: usize) -> Self {
        assert!(ranks > 0, "at least one rank");
        let mut lower = vec![f64::INFINITY; D];
        let mut upper = vec![f64::NEG_INFINITY; D];
        for x in points {
            for a in 0..D {
                lower[a] = lower[a].min(x[a]);
                upper[a] = upper[a].max(x[a]);
            }
        }
        let extent: Vec<f64> =
            (0..D).map(|a| (upper[a] - lower[a]).max(f64::MIN_POSITIVE)).collect();
        let mut partition = NodePartition {
            order: Vec::new(),
            position: Vec::new(),
            ranges: Vec::new(),
            bounds: Vec::new(),
            lower,
            extent,
        };
        let keys: Vec<u64> = points.iter().map(|x| partition.key(x.as_slice())).collect();
        let mut order: Vec<usize> = (0..points.len()).collect();
        order.sort_unstable_by_key(|&i| (keys[i], i));
        let mut position = vec![0; order.len()];
        for (new, &old) in order.iter().enumerate() {
            position[old] = new;
        }
        let ranges = split(&vec![1; order.len()], ranks);
        partition.bounds = ranges[1..]
            .iter()
            .map(|r| order.get(r.start).map_or(u64::MAX, |&i| keys[i]))
            .collect();
        partition.order = order;
        partition.position = position;
        partition.ranges = ranges;
        partition
    }

    /// The Morton key of `x` (coordinates outside the nodes' bounding box are clamped to it).
    pub fn key(&self, x: &[f64]) -> u64 {
        let d = self.lower.len();
        let bits = 63 / d as u32;
        let cells = (1u64 << bits) as f64;
        let mut key = 0u64;
        let q: Vec<u64> = (0..d)
            .map(|a| {
                let t = ((x[a] - self.lower[a]) / self.extent[a] * cells).floor();
                t.clamp(0.0, cells - 1.0) as u64
            })
            .collect();
        for bit in (0..bits).rev() {
            for &c in &q {
                key = (key << 1) | ((c >> bit) & 1);
            }
        }
        key
    }

    /// The rank owning the point `x` (a cell centroid): the range of keys holding its key.
    pub fn owner(&self, x: &[f64]) -> usize {
        let key = self.key(x);
        self.bounds.partition_point(|&b| b <= key)
    }

    /// The rank owning node `old` (library numbering).
    pub fn node_owner(&self, old: usize) -> usize {
        let new = self.position[old];
        self.ranges.partition_point(|r| r.end <= new)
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
    fn the_order_makes_a_scrambled_grid_banded_so_each_range_is_a_slab() {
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
    fn the_morton_partition_is_a_balanced_permutation_of_compact_ranges_owning_their_cells() {
        // A scrambled 40 × 40 grid.
        let m = 40;
        let points: Vec<meshless::Point<2>> = (0..m * m)
            .map(|s| {
                let i = (s * 7919) % (m * m);
                meshless::Point::<2>::new((i % m) as f64, (i / m) as f64)
            })
            .collect();
        for ranks in 1..=4 {
            let p = NodePartition::morton(&points, ranks);
            let mut sorted = p.order.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..m * m).collect::<Vec<_>>());
            assert!(p.order.iter().enumerate().all(|(new, &old)| p.position[old] == new));
            let sizes: Vec<usize> = p.ranges.iter().map(|r| r.len()).collect();
            assert!(
                sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1,
                "{sizes:?}"
            );
            // Every node is owned, by key, by the rank of its range.
            for (old, x) in points.iter().enumerate() {
                assert_eq!(p.owner(x.as_slice()), p.node_owner(old));
            }
            // Z-order ranges are compact: on 4 ranks each is a quadrant of the grid.
            if ranks == 4 {
                for r in &p.ranges {
                    let xs: Vec<f64> = r.clone().map(|k| points[p.order[k]][0]).collect();
                    let ys: Vec<f64> = r.clone().map(|k| points[p.order[k]][1]).collect();
                    let span = |v: &[f64]| {
                        v.iter().cloned().fold(f64::MIN, f64::max)
                            - v.iter().cloned().fold(f64::MAX, f64::min)
                    };
                    assert!(span(&xs) < m as f64 / 2.0 && span(&ys) < m as f64 / 2.0);
                }
            }
        }
        // A point between nodes goes to a rank whose nodes are near it.
        let p = NodePartition::morton(&points, 4);
        assert_eq!(p.owner(&[0.5, 0.5]), p.node_owner(p.order[0]));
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
