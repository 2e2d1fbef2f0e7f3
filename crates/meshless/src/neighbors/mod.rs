//! Fixed-radius neighbour graphs: for every node `i`, the nodes `j` with `‖x_j − x_i‖ < h`
//! (strict, and `i` itself included), stored as CSR with sorted rows.
//!
//! Two back ends give identical graphs: a uniform cell list ([`CellList`], the default) and a
//! k-d tree (kiddo). The cell list won the benchmark (`BENCHMARKS.md`, "Neighbour search") on the
//! quasi-uniform clouds this library targets; the k-d tree stays as a back end for strongly
//! graded clouds. Both are checked against [`brute_force`].

mod cell_list;
mod periodic;

pub use cell_list::CellList;
pub use periodic::{periodic_neighbor_graph, PeriodicBox, PeriodicCellList};

use crate::sparse::Graph;
use crate::{Error, Point, Result};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

/// Rows per parallel work item: large enough to amortise scheduling, small enough to balance.
const BLOCK: usize = 2048;

/// Which search structure builds a neighbour graph.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum NeighborSearch {
    /// Uniform grid of cells of size `h`.
    #[default]
    CellList,
    /// kiddo's immutable k-d tree.
    KdTree,
}

/// Builds the neighbour graph of `points` with radius `h` using `search`.
///
/// # Errors
/// [`Error::EmptyCloud`], [`Error::NonFiniteCoordinate`], [`Error::InvalidLength`] for an `h`
/// that is zero, negative, NaN or infinite, [`Error::DuplicateNode`] for two nodes at the same
/// position, and [`Error::TooManyNodes`] for more than `u32::MAX` nodes.
pub fn neighbor_graph<const D: usize>(
    points: &[Point<D>],
    h: f64,
    search: NeighborSearch,
) -> Result<Graph> {
    check_inputs(points, h)?;
    let graph = match search {
        NeighborSearch::CellList => {
            let cells = CellList::new(points, h)?;
            rows_in_parallel(points.len(), |i, row| {
                cells.for_each_within(&points[i], |j, _| row.push(j as u32));
            })
        }
        NeighborSearch::KdTree => {
            let entries: Vec<[f64; D]> = points.iter().map(|p| (*p).into()).collect();
            let tree: ImmutableKdTree<f64, D> =
                ImmutableKdTree::new_from_slice(&entries).expect("finite points build a k-d tree");
            rows_in_parallel(points.len(), |i, row| {
                let found = tree
                    .query(&entries[i])
                    .within::<SquaredEuclidean<f64>>(h * h)
                    .unsorted()
                    .exclusive_boundaries()
                    .execute();
                row.extend(found.iter().map(|r| r.item));
            })
        }
    };
    check_duplicates(&graph, points)?;
    Ok(graph)
}

fn check_duplicates<const D: usize>(graph: &Graph, points: &[Point<D>]) -> Result<()> {
    // `find_map_first` reports the lowest node with a duplicate, whatever the thread schedule.
    let duplicate = (0..graph.n_rows()).into_par_iter().find_map_first(|i| {
        let row = graph.row(i).iter().map(|&j| j as usize);
        row.filter(|&j| j != i && points[j] == points[i])
            .min()
            .map(|j| (i, j))
    });
    match duplicate {
        Some((i, j)) => Err(Error::DuplicateNode {
            first: i.min(j),
            second: i.max(j),
        }),
        None => Ok(()),
    }
}

/// Refuses a smoothing length (support radius) `h` that is zero, negative, NaN or infinite.
///
/// Every public function of the library that takes `h` calls this first.
///
/// # Errors
/// [`Error::InvalidLength`] naming the smoothing length and its value.
pub fn check_smoothing_length(h: f64) -> Result<()> {
    if h.is_finite() && h > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidLength {
            name: "smoothing length h",
            value: h,
        })
    }
}

/// The checks of every neighbour search: a non-empty cloud of finite points that `u32` indices
/// can address, and a valid smoothing length.
fn check_inputs<const D: usize>(points: &[Point<D>], h: f64) -> Result<()> {
    if points.is_empty() {
        return Err(Error::EmptyCloud);
    }
    if points.len() > u32::MAX as usize {
        return Err(Error::TooManyNodes {
            nodes: points.len(),
            limit: u32::MAX as usize,
        });
    }
    check_smoothing_length(h)?;
    for (node, p) in points.iter().enumerate() {
        if let Some(&value) = p.iter().find(|c| !c.is_finite()) {
            return Err(Error::NonFiniteCoordinate { node, value });
        }
    }
    Ok(())
}

/// Fills the rows `0..n` in parallel blocks; `fill(i, row)` pushes the neighbours of `i` in any
/// order, and the rows are sorted here.
fn rows_in_parallel(n: usize, fill: impl Fn(usize, &mut Vec<u32>) + Sync) -> Graph {
    let blocks: Vec<(Vec<usize>, Vec<u32>)> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let rows = b * BLOCK..((b + 1) * BLOCK).min(n);
            let mut lengths = Vec::with_capacity(rows.len());
            let mut indices = Vec::with_capacity(rows.len() * 24);
            for i in rows {
                let start = indices.len();
                fill(i, &mut indices);
                indices[start..].sort_unstable();
                lengths.push(indices.len() - start);
            }
            (lengths, indices)
        })
        .collect();
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0);
    let mut indices = Vec::with_capacity(blocks.iter().map(|b| b.1.len()).sum());
    for (lengths, block) in blocks {
        for length in lengths {
            offsets.push(offsets.last().expect("offsets start with 0") + length);
        }
        indices.extend_from_slice(&block);
    }
    Graph::from_parts(offsets, indices)
}

/// The `O(n m)` reference: for each query point, the sorted indices of the sources at distance
/// strictly less than `h`.
pub fn brute_force<const D: usize>(
    queries: &[Point<D>],
    sources: &[Point<D>],
    h: f64,
) -> Vec<Vec<u32>> {
    queries
        .iter()
        .map(|x| {
            (0..sources.len() as u32)
                .filter(|&j| (sources[j as usize] - x).norm_squared() < h * h)
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::SplitMix64;
    use proptest::prelude::*;

    fn random_points<const D: usize>(n: usize, seed: u64) -> Vec<Point<D>> {
        let mut rng = SplitMix64::new(seed);
        (0..n).map(|_| Point::from_fn(|_, _| rng.next_f64())).collect()
    }

    fn both_back_ends_match_brute_force<const D: usize>(n: usize, h: f64, seed: u64) {
        let points = random_points::<D>(n, seed);
        let expected = Graph::from_rows(brute_force(&points, &points, h));
        for search in [NeighborSearch::CellList, NeighborSearch::KdTree] {
            let graph = neighbor_graph(&points, h, search).unwrap();
            assert_eq!(graph, expected, "{search:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn search_matches_brute_force_2d(n in 1usize..400, h in 0.01f64..0.6, seed in 0u64..1000) {
            both_back_ends_match_brute_force::<2>(n, h, seed);
        }

        #[test]
        fn search_matches_brute_force_3d(n in 1usize..400, h in 0.02f64..0.8, seed in 0u64..1000) {
            both_back_ends_match_brute_force::<3>(n, h, seed);
        }
    }

    #[test]
    fn radius_is_strict() {
        // Nodes exactly h apart are not neighbours (the inclusion rule is `< h`).
        let points = vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(0.5, 0.0),
            Point::<2>::new(1.0, 0.0),
        ];
        for search in [NeighborSearch::CellList, NeighborSearch::KdTree] {
            let graph = neighbor_graph(&points, 0.5, search).unwrap();
            assert_eq!(graph.row(1), &[1]);
        }
    }

    #[test]
    fn errors_name_the_culprit() {
        let dup = vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(0.3, 0.1),
            Point::<2>::new(0.0, 0.0),
        ];
        assert_eq!(
            neighbor_graph(&dup, 0.5, NeighborSearch::CellList),
            Err(Error::DuplicateNode {
                first: 0,
                second: 2
            })
        );
        let nan = vec![Point::<2>::new(0.0, f64::INFINITY)];
        assert!(matches!(
            neighbor_graph(&nan, 0.5, NeighborSearch::CellList),
            Err(Error::NonFiniteCoordinate { node: 0, .. })
        ));
        assert_eq!(
            neighbor_graph::<2>(&[], 0.5, NeighborSearch::CellList),
            Err(Error::EmptyCloud)
        );
        for h in [0.0, -0.1, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for search in [NeighborSearch::CellList, NeighborSearch::KdTree] {
                let error = neighbor_graph(&[Point::<2>::zeros()], h, search).unwrap_err();
                assert!(
                    matches!(error, Error::InvalidLength { value, .. } if value.to_bits() == h.to_bits()),
                    "{h}: {error:?}"
                );
            }
            assert!(matches!(
                CellList::new(&[Point::<3>::zeros()], h),
                Err(Error::InvalidLength { .. })
            ));
        }
        assert!(matches!(
            CellList::<2>::new(&[], 0.1),
            Err(Error::EmptyCloud)
        ));
        assert!(matches!(
            CellList::new(&[Point::<2>::new(f64::NAN, 0.0)], 0.1),
            Err(Error::NonFiniteCoordinate { node: 0, .. })
        ));
    }
}
