//! Orderings of the rows of a sparse matrix: [`breadth_first_order`], a bandwidth-reducing
//! renumbering by the fronts of a breadth-first search, and [`permuted`], the matrix
//! renumbered.
//!
//! One order serves two ends: the AMG's hybrid Gauss–Seidel ([`crate::solve`]) cuts the
//! renumbered fine level into blocks, and the replicated PETSc solve (`meshless-petsc`) cuts it
//! into one range per rank. In both a contiguous range of rows must be a slab of the domain,
//! coupled only to the slabs beside it: the breadth-first fronts give that, and the rows a slab
//! shares with the next grow like `n^{(D−1)/D}`. (Reverse Cuthill–McKee adds a sort of each
//! front by degree and a reversal, which matter for a band solver's fill, not for slabs.)

use super::CsrMatrix;
use rayon::prelude::*;
use std::collections::VecDeque;

/// A breadth-first order of the rows of the symmetric pattern of `a`: each connected component
/// from the last row a first search from its lowest row reaches (a pseudo-peripheral row),
/// neighbours in index order. `order[new] = old`. Consecutive rows are then on the same or
/// adjacent fronts, so a range of rows is a slab of the domain. Deterministic (it depends on
/// the pattern alone). On a non-symmetric pattern the searches follow each row's stored
/// columns; the result is still a permutation of all rows.
pub fn breadth_first_order(a: &CsrMatrix) -> Vec<usize> {
    let n = a.n_rows();
    let mut order = Vec::with_capacity(n);
    let mut visited = vec![false; n];
    let mut queue = VecDeque::new();
    for seed in 0..n {
        if visited[seed] {
            continue;
        }
        // The first search marks the component; unmark it for the second.
        let component_start = order.len();
        search(a, seed, &mut visited, &mut queue, &mut order);
        let start = order[order.len() - 1];
        for &i in &order[component_start..] {
            visited[i] = false;
        }
        order.truncate(component_start);
        search(a, start, &mut visited, &mut queue, &mut order);
    }
    order
}

/// Appends to `order` the rows a breadth-first search from `seed` reaches, marking them.
fn search(
    a: &CsrMatrix,
    seed: usize,
    visited: &mut [bool],
    queue: &mut VecDeque<usize>,
    order: &mut Vec<usize>,
) {
    visited[seed] = true;
    queue.push_back(seed);
    while let Some(i) = queue.pop_front() {
        order.push(i);
        for &j in a.row(i).0 {
            let j = j as usize;
            if !visited[j] {
                visited[j] = true;
                queue.push_back(j);
            }
        }
    }
}

/// `P A Pᵀ` of a square `a` for the order `order[new] = old` (a permutation): row `new` is row
/// `order[new]` of `a` with its columns renumbered (and re-sorted).
pub fn permuted(a: &CsrMatrix, order: &[usize]) -> CsrMatrix {
    let n = a.n_rows();
    let mut position = vec![0u32; n];
    for (new, &old) in order.iter().enumerate() {
        position[old] = new as u32;
    }
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0);
    for &old in order {
        let length = a.row(old).0.len();
        offsets.push(offsets.last().copied().unwrap_or(0) + length);
    }
    let mut indices = vec![0u32; a.nnz()];
    let mut values = vec![0.0; a.nnz()];
    let mut rows: Vec<(&mut [u32], &mut [f64])> = Vec::with_capacity(n);
    let (mut rest_i, mut rest_v) = (&mut indices[..], &mut values[..]);
    for new in 0..n {
        let length = offsets[new + 1] - offsets[new];
        let (row_i, tail_i) = rest_i.split_at_mut(length);
        let (row_v, tail_v) = rest_v.split_at_mut(length);
        rows.push((row_i, row_v));
        (rest_i, rest_v) = (tail_i, tail_v);
    }
    rows.into_par_iter().zip(order.par_iter()).for_each_init(
        Vec::new,
        |pairs, ((row_i, row_v), &old)| {
            let (columns, entries) = a.row(old);
            pairs.clear();
            pairs.extend(
                columns
                    .iter()
                    .map(|&j| position[j as usize])
                    .zip(entries.iter().copied()),
            );
            pairs.sort_unstable_by_key(|&(j, _)| j);
            for ((i, v), (j, w)) in row_i.iter_mut().zip(row_v.iter_mut()).zip(pairs.iter()) {
                *i = *j;
                *v = *w;
            }
        },
    );
    CsrMatrix::from_parts(a.n_cols(), offsets, indices, values)
}

/// The 5-point Laplacian of an `m × m` grid with its rows numbered by `number` (a test
/// matrix of the solvers' unit tests too).
#[cfg(test)]
pub(crate) fn five_point_laplacian(m: usize, number: impl Fn(usize) -> usize) -> CsrMatrix {
    let mut rows = vec![Vec::new(); m * m];
    for i in 0..m * m {
        let (x, y) = (i % m, i / m);
        let mut row = vec![(number(i) as u32, 4.0)];
        for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
            let (xx, yy) = (x as i64 + dx, y as i64 + dy);
            if (0..m as i64).contains(&xx) && (0..m as i64).contains(&yy) {
                row.push((number(yy as usize * m + xx as usize) as u32, -1.0));
            }
        }
        row.sort_by_key(|e| e.0);
        rows[number(i)] = row;
    }
    CsrMatrix::from_rows(m * m, rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use five_point_laplacian as grid;

    #[test]
    fn the_breadth_first_order_is_a_permutation_that_makes_a_scrambled_grid_banded() {
        let m = 120;
        let scramble = |i: usize| (i * 7919) % (m * m);
        let a = grid(m, scramble);
        let order = breadth_first_order(&a);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..m * m).collect::<Vec<_>>());
        let p = permuted(&a, &order);
        let bandwidth = (0..m * m)
            .flat_map(|i| p.row(i).0.iter().map(move |&j| i.abs_diff(j as usize)))
            .max()
            .unwrap();
        // The fronts from a corner are diagonals of at most m rows.
        assert!(bandwidth <= 2 * m, "bandwidth {bandwidth}");
        // P A Pᵀ holds the same entries: a_{order[i], order[j]}.
        for i in (0..m * m).step_by(97) {
            let (columns, values) = p.row(i);
            assert!(columns.windows(2).all(|w| w[0] < w[1]));
            for (&j, &v) in columns.iter().zip(values) {
                assert_eq!(v, a.get(order[i], order[j as usize]));
            }
        }
    }

    #[test]
    fn the_order_covers_every_component() {
        // Two disconnected grids side by side and an isolated row.
        let m = 10;
        let a = grid(m, |i| i);
        let b = grid(m, |i| i);
        let mut rows: Vec<Vec<(u32, f64)>> = (0..m * m)
            .map(|i| a.row(i).0.iter().zip(a.row(i).1).map(|(&j, &v)| (j, v)).collect())
            .collect();
        rows.push(vec![(rows.len() as u32, 1.0)]);
        let shift = rows.len() as u32;
        rows.extend((0..m * m).map(|i| {
            b.row(i)
                .0
                .iter()
                .zip(b.row(i).1)
                .map(|(&j, &v)| (j + shift, v))
                .collect()
        }));
        let n = rows.len();
        let order = breadth_first_order(&CsrMatrix::from_rows(n, rows));
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..n).collect::<Vec<_>>());
    }
}
