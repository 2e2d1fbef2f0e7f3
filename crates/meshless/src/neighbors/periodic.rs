//! Fixed-radius queries in a periodic box `Π_a [lower_a, lower_a + L_a)`: the neighbours of a
//! point are the sources whose nearest periodic image lies strictly within the radius, and each
//! comes with its minimum-image separation.

use crate::sparse::Graph;
use crate::{Error, Point, Result};

/// A periodic box `Π_a [lower_a, lower_a + L_a)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox<const D: usize> {
    lower: Point<D>,
    lengths: Point<D>,
    /// `1/L_a`: the minimum image multiplies instead of dividing.
    inverse: Point<D>,
}

impl<const D: usize> PeriodicBox<D> {
    /// The box with corner `lower` and side lengths `lengths`.
    ///
    /// # Errors
    /// [`Error::InvalidBox`] unless every corner coordinate is finite and every length positive
    /// and finite.
    pub fn new(lower: Point<D>, lengths: Point<D>) -> Result<Self> {
        for axis in 0..D {
            let upper = lower[axis] + lengths[axis];
            if !(lower[axis].is_finite() && upper.is_finite() && lengths[axis] > 0.0) {
                return Err(Error::InvalidBox {
                    axis,
                    lower: lower[axis],
                    upper,
                });
            }
        }
        Ok(PeriodicBox {
            lower,
            lengths,
            inverse: lengths.map(|l| 1.0 / l),
        })
    }

    /// The unit box `[0, 1)^D`.
    pub fn unit() -> Self {
        PeriodicBox {
            lower: Point::zeros(),
            lengths: Point::repeat(1.0),
            inverse: Point::repeat(1.0),
        }
    }

    /// The side lengths `L_a`.
    pub fn lengths(&self) -> Point<D> {
        self.lengths
    }

    /// The volume `Π_a L_a`.
    pub fn measure(&self) -> f64 {
        self.lengths.product()
    }

    /// The image of `x` in the box.
    pub fn wrap(&self, x: &Point<D>) -> Point<D> {
        Point::from_fn(|a, _| {
            let t = (x[a] - self.lower[a]).rem_euclid(self.lengths[a]);
            // `rem_euclid` may round up to `L` for a tiny negative offset.
            self.lower[a] + if t >= self.lengths[a] { 0.0 } else { t }
        })
    }

    /// The minimum-image separation of `d = x_j − x_i`: each component in `[−L_a/2, L_a/2]`,
    /// exactly odd in `d` (`minimum_image(−d) = −minimum_image(d)`, which the pair forces of
    /// `crate::hydro` rely on for momentum conservation).
    #[inline]
    pub fn minimum_image(&self, d: &Point<D>) -> Point<D> {
        Point::from_fn(|a, _| d[a] - self.lengths[a] * round_half_away(d[a] * self.inverse[a]))
    }

    /// [`PeriodicBox::minimum_image`] of `d = x_j − x_i` for two points of the box
    /// (`|d_a| < L_a`, as for [`PeriodicBox::wrap`]ped points), by one comparison per axis
    /// instead of a rounding; exactly odd in `d` too. Each component is in `[−L_a/2, L_a/2]`.
    #[inline]
    pub fn minimum_image_within(&self, d: &Point<D>) -> Point<D> {
        Point::from_fn(|a, _| {
            let (l, t) = (self.lengths[a], d[a]);
            if t > 0.5 * l {
                t - l
            } else if t < -0.5 * l {
                t + l
            } else {
                t
            }
        })
    }
}

/// `t` rounded to the nearest integer, halves away from zero, as [`f64::round`] but inlined:
/// without SSE4.1 `round` is a library call, and it was a seventh of a hydrodynamics step.
/// For `|t| < 2^52` a truncating conversion of `|t| + ½` (exactly odd, as it depends on `|t|`
/// and the sign only); `f64::round` beyond, and for NaN.
#[inline]
fn round_half_away(t: f64) -> f64 {
    let a = t.abs();
    if a < 4_503_599_627_370_496.0 {
        // `a + ½` may round up to an integer only for `a` within an ulp below a half-integer
        // (0.49999999999999994 gives 1, not 0): a separation within an ulp of `L/2` then
        // comes out as its image, an ulp past `−L/2`, far beyond any support radius.
        ((a + 0.5) as i64 as f64).copysign(t)
    } else {
        t.round()
    }
}

/// Sources of a periodic box sorted into at least three cells of size at least `radius` per
/// axis, so that the `3^D` cells around a query, taken periodically, are distinct and hold every
/// source whose nearest image lies within `radius`.
#[derive(Debug, Clone)]
pub struct PeriodicCellList<const D: usize> {
    periodic_box: PeriodicBox<D>,
    radius: f64,
    dims: [usize; D],
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
    sorted_points: Vec<Point<D>>,
}

impl<const D: usize> PeriodicCellList<D> {
    /// Sorts `sources` (wrapped into the box) into cells for queries of radius `radius`.
    ///
    /// # Errors
    /// [`Error::EmptyCloud`], [`Error::NonFiniteCoordinate`], [`Error::InvalidLength`] for a
    /// radius that is not positive and finite, [`Error::OutOfRange`] for a radius above a third
    /// of the shortest side (a node would then meet two images of the same neighbour), and
    /// [`Error::TooManyNodes`] beyond `u32::MAX` sources.
    pub fn new(sources: &[Point<D>], radius: f64, periodic_box: PeriodicBox<D>) -> Result<Self> {
        super::check_inputs(sources, radius)?;
        let shortest = periodic_box.lengths.min();
        if radius > shortest / 3.0 {
            return Err(Error::OutOfRange {
                name: "smoothing length over the shortest periodic side",
                value: radius / shortest,
                range: "(0, 1/3]",
            });
        }
        let dims: [usize; D] =
            std::array::from_fn(|a| (periodic_box.lengths[a] / radius).floor() as usize);
        let n_cells: usize = dims.iter().product();
        let mut list = PeriodicCellList {
            periodic_box,
            radius,
            dims,
            cell_start: vec![0; n_cells + 1],
            sorted: vec![0; sources.len()],
            sorted_points: Vec::new(),
        };
        let wrapped: Vec<Point<D>> = sources.iter().map(|x| periodic_box.wrap(x)).collect();
        let cell_of: Vec<usize> =
            wrapped.iter().map(|p| list.flat_cell(&list.cell_coords(p))).collect();
        for &c in &cell_of {
            list.cell_start[c + 1] += 1;
        }
        for c in 0..n_cells {
            list.cell_start[c + 1] += list.cell_start[c];
        }
        let mut next = list.cell_start.clone();
        for (i, &c) in cell_of.iter().enumerate() {
            list.sorted[next[c] as usize] = i as u32;
            next[c] += 1;
        }
        list.sorted_points = list.sorted.iter().map(|&i| wrapped[i as usize]).collect();
        Ok(list)
    }

    /// The box.
    pub fn periodic_box(&self) -> &PeriodicBox<D> {
        &self.periodic_box
    }

    fn cell_coords(&self, p: &Point<D>) -> [usize; D] {
        std::array::from_fn(|a| {
            let t = (p[a] - self.periodic_box.lower[a]) / self.periodic_box.lengths[a];
            ((t * self.dims[a] as f64) as usize).min(self.dims[a] - 1)
        })
    }

    fn flat_cell(&self, coords: &[usize; D]) -> usize {
        let mut flat = 0;
        for a in (0..D).rev() {
            flat = flat * self.dims[a] + coords[a];
        }
        flat
    }

    /// Calls `visit(j, d)` for every source `j` whose minimum-image separation
    /// `d = x_j − x` has `‖d‖ < radius` (`j` itself included, with `d = 0`, when `x` is a
    /// source).
    pub fn for_each_within(&self, x: &Point<D>, mut visit: impl FnMut(usize, Point<D>)) {
        let x = self.periodic_box.wrap(x);
        let centre = self.cell_coords(&x);
        let radius_squared = self.radius * self.radius;
        // An odometer over the 3^D offsets −1, 0, 1 of every axis, taken periodically.
        let mut offset = [0usize; D];
        loop {
            let coords: [usize; D] =
                std::array::from_fn(|a| (centre[a] + self.dims[a] + offset[a] - 1) % self.dims[a]);
            let c = self.flat_cell(&coords);
            let range = self.cell_start[c] as usize..self.cell_start[c + 1] as usize;
            for (p, &j) in self.sorted_points[range.clone()].iter().zip(&self.sorted[range]) {
                let d = self.periodic_box.minimum_image(&(p - x));
                if d.norm_squared() < radius_squared {
                    visit(j as usize, d);
                }
            }
            let mut a = 0;
            while a < D {
                offset[a] += 1;
                if offset[a] <= 2 {
                    break;
                }
                offset[a] = 0;
                a += 1;
            }
            if a == D {
                break;
            }
        }
    }
}

/// The neighbour graph of `points` in `periodic_box`: row `i` holds, sorted, every `j` whose
/// nearest image lies strictly within `h` of `x_i` (`i` itself included).
///
/// # Errors
/// As [`PeriodicCellList::new`], and [`Error::DuplicateNode`] for two nodes at the same
/// position modulo the box.
pub fn periodic_neighbor_graph<const D: usize>(
    points: &[Point<D>],
    h: f64,
    periodic_box: PeriodicBox<D>,
) -> Result<Graph> {
    let cells = PeriodicCellList::new(points, h, periodic_box)?;
    let duplicate = std::sync::Mutex::new(None::<(usize, usize)>);
    let graph = super::rows_in_parallel(points.len(), |i, row| {
        cells.for_each_within(&points[i], |j, d| {
            if j != i && d == Point::<D>::zeros() {
                let mut found = duplicate.lock().expect("no panic while locked");
                let pair = (i.min(j), i.max(j));
                *found = Some(found.map_or(pair, |p| p.min(pair)));
            }
            row.push(j as u32);
        });
    });
    match duplicate.into_inner().expect("no panic while locked") {
        Some((first, second)) => Err(Error::DuplicateNode { first, second }),
        None => Ok(graph),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inlined_rounding_is_rounding_and_odd() {
        let mut rng = crate::cloud::SplitMix64::new(7);
        let mut values = vec![0.0, 0.5, 1.5, 2.5, 0.49, 0.51, 1e15 + 0.5, 1e17, 3e300];
        values.extend((0..1000).map(|_| 40.0 * (rng.next_f64() - 0.5)));
        for t in values {
            for t in [t, -t] {
                assert_eq!(round_half_away(t), t.round(), "{t}");
            }
        }
        assert!(round_half_away(f64::NAN).is_nan());
        let b = PeriodicBox::new(Point::<2>::zeros(), Point::<2>::new(1.0, 0.7)).unwrap();
        for _ in 0..1000 {
            let d = Point::<2>::new(3.0 * rng.next_f64() - 1.5, 3.0 * rng.next_f64() - 1.5);
            let m = b.minimum_image(&d);
            assert_eq!(b.minimum_image(&-d), -m);
            assert!(m[0].abs() <= 0.5 && m[1].abs() <= 0.35, "{m:?}");
            // Two points of the box: the comparison form gives the same image.
            let (x, y) = (b.wrap(&d), b.wrap(&(d * 0.7 + Point::<2>::new(0.3, 0.1))));
            let w = b.minimum_image_within(&(y - x));
            assert!((w - b.minimum_image(&(y - x))).norm() < 1e-15, "{w:?}");
            assert_eq!(b.minimum_image_within(&(x - y)), -w);
        }
    }
    use crate::cloud::SplitMix64;

    /// The `O(n²)` reference: minimum images within `radius`.
    fn brute_force<const D: usize>(
        points: &[Point<D>],
        radius: f64,
        periodic_box: &PeriodicBox<D>,
    ) -> Vec<Vec<(usize, Point<D>)>> {
        points
            .iter()
            .map(|x| {
                (0..points.len())
                    .filter_map(|j| {
                        let d = periodic_box.minimum_image(&(points[j] - x));
                        (d.norm() < radius).then_some((j, d))
                    })
                    .collect()
            })
            .collect()
    }

    fn matches_brute_force<const D: usize>(n: usize, radius: f64, seed: u64) {
        let mut rng = SplitMix64::new(seed);
        let lengths = Point::<D>::from_fn(|a, _| 1.0 + 0.5 * a as f64);
        let periodic_box = PeriodicBox::new(Point::repeat(-0.3), lengths).unwrap();
        // Sources spill out of the box on both sides: they are wrapped.
        let points: Vec<Point<D>> = (0..n)
            .map(|_| Point::from_fn(|a, _| -0.5 + (lengths[a] + 0.4) * rng.next_f64()))
            .collect();
        let list = PeriodicCellList::new(&points, radius, periodic_box).unwrap();
        let graph = periodic_neighbor_graph(&points, radius, periodic_box).unwrap();
        for (i, (x, want)) in points
            .iter()
            .zip(brute_force(&points, radius, &periodic_box))
            .enumerate()
        {
            let columns: Vec<usize> = graph.row(i).iter().map(|&j| j as usize).collect();
            assert_eq!(columns, want.iter().map(|w| w.0).collect::<Vec<_>>());
            let mut got = vec![];
            list.for_each_within(x, |j, d| got.push((j, d)));
            got.sort_by_key(|&(j, _)| j);
            assert_eq!(got.len(), want.len());
            for ((j, d), (k, e)) in got.iter().zip(&want) {
                assert_eq!(j, k);
                assert!((d - e).norm() < 1e-12, "{d:?} {e:?}");
            }
        }
    }

    #[test]
    fn periodic_search_matches_brute_force() {
        matches_brute_force::<2>(300, 0.11, 1);
        matches_brute_force::<2>(40, 0.33, 2);
        matches_brute_force::<3>(300, 0.2, 3);
    }

    #[test]
    fn images_across_the_box_are_found() {
        let points = [Point::<2>::new(0.01, 0.5), Point::<2>::new(0.99, 0.5)];
        let list = PeriodicCellList::new(&points, 0.1, PeriodicBox::unit()).unwrap();
        let mut found = vec![];
        list.for_each_within(&points[0], |j, d| found.push((j, d)));
        found.sort_by_key(|&(j, _)| j);
        assert_eq!(found.len(), 2);
        assert!((found[1].1 - Point::<2>::new(-0.02, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn bad_boxes_and_radii_are_refused() {
        assert!(matches!(
            PeriodicBox::new(Point::<2>::zeros(), Point::<2>::new(1.0, 0.0)),
            Err(Error::InvalidBox { axis: 1, .. })
        ));
        let points = [Point::<2>::new(0.5, 0.5)];
        assert!(matches!(
            PeriodicCellList::new(&points, 0.4, PeriodicBox::unit()),
            Err(Error::OutOfRange { .. })
        ));
        assert!(matches!(
            PeriodicCellList::new(&points, -1.0, PeriodicBox::unit()),
            Err(Error::InvalidLength { .. })
        ));
        let twins = [
            Point::<2>::new(0.25, 0.5),
            Point::<2>::new(0.5, 0.5),
            Point::<2>::new(1.25, 0.5),
        ];
        assert_eq!(
            periodic_neighbor_graph(&twins, 0.1, PeriodicBox::unit()),
            Err(Error::DuplicateNode {
                first: 0,
                second: 2
            })
        );
        let wrapped = PeriodicBox::<2>::unit().wrap(&Point::<2>::new(-1e-18, 2.25));
        assert!(wrapped[0] < 1.0 && wrapped[0] >= 0.0 && (wrapped[1] - 0.25).abs() < 1e-15);
    }
}
