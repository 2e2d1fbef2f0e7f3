//! A uniform grid of cells for fixed-radius queries in any dimension.

use crate::{Point, Result};

/// Upper bound on cells per source point; beyond it the cells grow (queries stay exact because
/// a cell is never smaller than the radius).
const MAX_CELLS_PER_POINT: usize = 4;

/// Sources sorted into a uniform grid of cells of size at least `radius`, so that the points
/// within `radius` of any query lie in the `3^D` cells around it.
#[derive(Debug, Clone)]
pub struct CellList<const D: usize> {
    /// The sources in cell order, so that a query reads each cell's points contiguously.
    sorted_points: Vec<Point<D>>,
    radius: f64,
    origin: Point<D>,
    cell_size: f64,
    dims: [usize; D],
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell `c`.
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
}

impl<const D: usize> CellList<D> {
    /// Sorts `sources` into cells for queries of radius `radius`.
    ///
    /// # Errors
    /// As the graph constructors: [`crate::Error::EmptyCloud`],
    /// [`crate::Error::TooManyNodes`] beyond `u32::MAX` sources,
    /// [`crate::Error::InvalidLength`] for a radius that is zero, negative, NaN or infinite, and
    /// [`crate::Error::NonFiniteCoordinate`].
    pub fn new(sources: &[Point<D>], radius: f64) -> Result<Self> {
        super::check_inputs(sources, radius)?;
        let mut lower = sources[0];
        let mut upper = sources[0];
        for p in sources {
            lower = lower.inf(p);
            upper = upper.sup(p);
        }
        let extent = upper - lower;
        let mut cell_size = radius;
        let budget = (MAX_CELLS_PER_POINT * sources.len()).max(1) as f64;
        let cells_for =
            |size: f64| (0..D).map(|a| (extent[a] / size).floor() + 1.0).product::<f64>();
        while cells_for(cell_size) > budget {
            cell_size *= 1.5;
        }
        let dims: [usize; D] = std::array::from_fn(|a| (extent[a] / cell_size) as usize + 1);
        let n_cells: usize = dims.iter().product();
        let mut list = CellList {
            radius,
            origin: lower,
            cell_size,
            dims,
            cell_start: vec![0; n_cells + 1],
            sorted: vec![0; sources.len()],
            sorted_points: Vec::new(),
        };
        // Counting sort of the sources by cell.
        let cell_of: Vec<u32> = sources
            .iter()
            .map(|p| list.flat_cell(&list.cell_coords(p)) as u32)
            .collect();
        for &c in &cell_of {
            list.cell_start[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            list.cell_start[c + 1] += list.cell_start[c];
        }
        let mut next = list.cell_start.clone();
        for (i, &c) in cell_of.iter().enumerate() {
            list.sorted[next[c as usize] as usize] = i as u32;
            next[c as usize] += 1;
        }
        list.sorted_points = list.sorted.iter().map(|&i| sources[i as usize]).collect();
        Ok(list)
    }

    fn cell_coords(&self, p: &Point<D>) -> [isize; D] {
        std::array::from_fn(|a| ((p[a] - self.origin[a]) / self.cell_size).floor() as isize)
    }

    fn flat_cell(&self, coords: &[isize; D]) -> usize {
        let mut flat = 0;
        for a in (0..D).rev() {
            flat = flat * self.dims[a] + coords[a] as usize;
        }
        flat
    }

    /// Calls `visit(j, ‖x_j − x‖²)` for every source `j` with `‖x_j − x‖ < radius`.
    pub fn for_each_within(&self, x: &Point<D>, mut visit: impl FnMut(usize, f64)) {
        let centre = self.cell_coords(x);
        let radius_squared = self.radius * self.radius;
        let lo: [isize; D] = std::array::from_fn(|a| (centre[a] - 1).max(0));
        let hi: [isize; D] =
            std::array::from_fn(|a| (centre[a] + 1).min(self.dims[a] as isize - 1));
        if (0..D).any(|a| lo[a] > hi[a]) {
            return;
        }
        // Cells along axis 0 are adjacent in the sorted order: scan each run lo[0]..=hi[0] as one
        // contiguous range, and step an odometer over the other axes.
        let mut coords = lo;
        loop {
            let first = self.flat_cell(&coords);
            let last = first + (hi[0] - lo[0]) as usize;
            let range = self.cell_start[first] as usize..self.cell_start[last + 1] as usize;
            for (p, &j) in self.sorted_points[range.clone()].iter().zip(&self.sorted[range]) {
                let d2 = (p - x).norm_squared();
                if d2 < radius_squared {
                    visit(j as usize, d2);
                }
            }
            let mut a = 1;
            while a < D {
                coords[a] += 1;
                if coords[a] <= hi[a] {
                    break;
                }
                coords[a] = lo[a];
                a += 1;
            }
            if a == D {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbors::brute_force;

    #[test]
    fn queries_away_from_the_sources_match_brute_force() {
        // Query set ≠ source set, including queries outside the sources' bounding box.
        let sources: Vec<Point<2>> = (0..300)
            .map(|k| Point::<2>::new((k as f64 * 0.618).fract(), (k as f64 * 0.414).fract()))
            .collect();
        let queries: Vec<Point<2>> = (0..50)
            .map(|k| Point::<2>::new(-0.2 + 0.03 * k as f64, 1.1 - 0.025 * k as f64))
            .collect();
        let list = CellList::new(&sources, 0.15).unwrap();
        let expected = brute_force(&queries, &sources, 0.15);
        for (x, want) in queries.iter().zip(expected) {
            let mut got = vec![];
            list.for_each_within(x, |j, _| got.push(j as u32));
            got.sort_unstable();
            assert_eq!(got, want);
        }
    }
}
