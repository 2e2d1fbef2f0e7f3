//! Point clouds (thesis Def. 2.1): generators, clipping to a domain, boundary rows and quality
//! metrics (separation and fill distance, Def. 2.2).

mod placement;
mod sequences;

pub use placement::{default_boundary_nodes, Placement};
pub use sequences::{halton, hammersley, radical_inverse, SplitMix64};

use crate::geometry::Domain;
use crate::{Error, Point, Result};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::num::NonZero;

/// How the nodes of a cloud are placed.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum CloudKind {
    /// Cell centres of a lattice of spacing `(|Ω|/n)^{1/D}`.
    Cartesian,
    /// The Halton sequence (radical inverses in bases 2, 3, 5, …), starting after `skip` points.
    Halton { skip: u64 },
    /// The Hammersley set `((k+½)/N, Halton_{D−1}(k))`.
    Hammersley,
    /// Independent uniform points from a seeded generator.
    Random { seed: u64 },
    /// The Cartesian lattice with each coordinate moved by a uniform offset of at most
    /// `amplitude` half-spacings.
    Jittered { amplitude: f64, seed: u64 },
}

/// Nodes on `∂Ω` with outward unit normals and surface weights (a "boundary row").
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BoundaryNodes<const D: usize> {
    /// Node indices in the cloud.
    pub indices: Vec<usize>,
    /// Outward unit normals `n(x_i)`.
    pub normals: Vec<Point<D>>,
    /// Surface weights; they sum to about `|∂Ω|`.
    pub weights: Vec<f64>,
}

/// A point cloud `(C, X)` with, optionally, a row of boundary nodes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud<const D: usize> {
    /// Node positions `x_i`.
    pub points: Vec<Point<D>>,
    /// The boundary row, if any (empty otherwise).
    pub boundary: BoundaryNodes<D>,
}

impl<const D: usize> PointCloud<D> {
    /// A cloud with the given nodes and no boundary row.
    pub fn new(points: Vec<Point<D>>) -> Self {
        PointCloud {
            points,
            boundary: BoundaryNodes::default(),
        }
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.points.len()
    }

    /// About `n` nodes of the given kind inside `domain` (exactly `n` for Halton and random
    /// clouds, the nearest lattice count otherwise), in Morton (Z-curve) order so that nodes
    /// close in space are close in memory (see [`morton_order`]).
    ///
    /// # Errors
    /// [`Error::EmptyCloud`] if `n == 0`; [`Error::OutOfRange`] for a jitter amplitude
    /// outside `[0, 1]`; [`Error::MemoryLimit`] if the cloud cannot fit in memory
    /// ([`crate::memory`]).
    pub fn generate(domain: &Domain<D>, kind: CloudKind, n: usize) -> Result<Self> {
        if n == 0 {
            return Err(Error::EmptyCloud);
        }
        let (lower, upper) = domain.bounding_box();
        let sides = upper - lower;
        // Hammersley and lattices cover the bounding box and keep the nodes inside.
        let generated = n as f64 * (sides.product() / domain.measure()).max(1.0);
        crate::memory::check(
            || format!("a cloud of {n} nodes"),
            crate::memory::bytes_for(generated, crate::memory::cloud_bytes_per_node(D)),
        )?;
        let map = |u: [f64; D]| Point::from_fn(|a, _| lower[a] + u[a] * sides[a]);
        let points = match kind {
            CloudKind::Halton { skip } => {
                let mut points = Vec::with_capacity(n);
                let mut index = skip + 1; // index 0 is the corner of the box
                while points.len() < n {
                    let p = map(halton::<D>(index));
                    if domain.contains(&p) {
                        points.push(p);
                    }
                    index += 1;
                }
                points
            }
            CloudKind::Random { seed } => {
                let mut rng = SplitMix64::new(seed);
                let mut points = Vec::with_capacity(n);
                while points.len() < n {
                    let p = map(std::array::from_fn(|_| rng.next_f64()));
                    if domain.contains(&p) {
                        points.push(p);
                    }
                }
                points
            }
            CloudKind::Hammersley => {
                let fraction = domain.measure() / sides.product();
                let count = ((n as f64 / fraction).round() as u64).max(1);
                (0..count)
                    .map(|k| map(hammersley::<D>(k, count)))
                    .filter(|p| domain.contains(p))
                    .collect()
            }
            CloudKind::Cartesian => lattice(domain, n, |_| 0.0),
            CloudKind::Jittered { amplitude, seed } => {
                if !(0.0..=1.0).contains(&amplitude) {
                    return Err(Error::OutOfRange {
                        name: "jitter amplitude",
                        value: amplitude,
                        range: "[0, 1]",
                    });
                }
                let mut rng = SplitMix64::new(seed);
                lattice(domain, n, |_| amplitude * (2.0 * rng.next_f64() - 1.0))
            }
        };
        let order = morton_order(&points);
        Ok(PointCloud::new(
            order.into_iter().map(|k| points[k]).collect(),
        ))
    }

    /// Keeps only the nodes inside `domain` (a boundary row is dropped, since indices change).
    pub fn clip(mut self, domain: &Domain<D>) -> Self {
        self.points.retain(|p| domain.contains(p));
        self.boundary = BoundaryNodes::default();
        self
    }

    /// Appends a row of about `n_boundary` evenly spaced nodes on `∂Ω` (thesis §4.3.1), with
    /// their normals and weights.
    ///
    /// # Errors
    /// As [`Domain::sample_boundary`].
    pub fn with_boundary_row(mut self, domain: &Domain<D>, n_boundary: usize) -> Result<Self> {
        let sample = domain.sample_boundary(n_boundary)?;
        let first = self.points.len();
        self.boundary.indices.extend(first..first + sample.points.len());
        self.points.extend(sample.points);
        self.boundary.normals.extend(sample.normals);
        self.boundary.weights.extend(sample.weights);
        Ok(self)
    }

    /// Checks that the cloud is non-empty, every coordinate is finite and no two nodes
    /// coincide — the one validation of every path from data to operators or a solve.
    ///
    /// # Errors
    /// [`Error::EmptyCloud`], [`Error::NonFiniteCoordinate`] naming the node, or
    /// [`Error::DuplicateNode`] naming the pair with the lowest first index.
    pub fn validate(&self) -> Result<()> {
        if self.points.is_empty() {
            return Err(Error::EmptyCloud);
        }
        for (node, p) in self.points.iter().enumerate() {
            if let Some(&value) = p.iter().find(|c| !c.is_finite()) {
                return Err(Error::NonFiniteCoordinate { node, value });
            }
        }
        // Equal points have equal keys — the coordinates' bit patterns, with −0 read as +0 —
        // and are adjacent once the keys are sorted (ties by index); the error names the pair
        // with the lowest first index. Keys sorted by value, not an index permutation compared
        // through the coordinates: contiguous integer keys sort faster.
        let key = |p: &Point<D>| -> [u64; D] {
            std::array::from_fn(|a| if p[a] == 0.0 { 0 } else { p[a].to_bits() })
        };
        let mut order: Vec<([u64; D], usize)> = self.points.iter().map(key).zip(0..).collect();
        order.par_sort_unstable();
        let duplicate = order
            .windows(2)
            .filter(|w| w[0].0 == w[1].0)
            .map(|w| (w[0].1, w[1].1))
            .min();
        match duplicate {
            Some((first, second)) => Err(Error::DuplicateNode { first, second }),
            None => Ok(()),
        }
    }

    /// Checks that every node lies in the closed `domain`, up to its
    /// [`Domain::containment_tolerance`] (`1e-9` times its diameter).
    ///
    /// # Errors
    /// [`Error::NonFiniteCoordinate`], or [`Error::NodeOutsideDomain`] naming the first node
    /// outside, its position and its distance to the domain.
    pub fn check_inside(&self, domain: &Domain<D>) -> Result<()> {
        domain.check_contains(&self.points)
    }

    fn kd_tree(&self) -> ImmutableKdTree<f64, D> {
        let entries: Vec<[f64; D]> = self.points.iter().map(|p| (*p).into()).collect();
        ImmutableKdTree::new_from_slice(&entries).expect("a validated cloud builds a k-d tree")
    }

    /// Separation distance `d_s = ½ min_{i≠j} ‖x_i − x_j‖` (Def. 2.2); zero for a single node.
    ///
    /// # Errors
    /// As [`PointCloud::validate`].
    pub fn separation_distance(&self) -> Result<f64> {
        self.validate()?;
        if self.points.len() < 2 {
            return Ok(0.0);
        }
        let tree = self.kd_tree();
        let queries: Vec<[f64; D]> = self.points.iter().map(|p| (*p).into()).collect();
        let two = NonZero::new(2).expect("2 is non-zero");
        let nearest = tree
            .query_batch(&queries)
            .nearest_n::<SquaredEuclidean<f64>>(two)
            .execute();
        let min_squared = nearest
            .iter()
            .map(|pair| pair[1].distance)
            .fold(f64::INFINITY, f64::min);
        Ok(0.5 * min_squared.sqrt())
    }

    /// Estimate of the fill distance `d_f = sup_{x∈Ω} min_i ‖x − x_i‖` (Def. 2.2), taken over
    /// the cell centres of a lattice of spacing half the mean node spacing, clipped to `domain`
    /// (so it may miss the supremum by up to a quarter spacing).
    ///
    /// # Errors
    /// As [`PointCloud::validate`].
    pub fn fill_distance(&self, domain: &Domain<D>) -> Result<f64> {
        self.validate()?;
        let tree = self.kd_tree();
        let samples: Vec<[f64; D]> =
            lattice(domain, 2usize.pow(D as u32) * self.points.len(), |_| 0.0)
                .iter()
                .map(|p| (*p).into())
                .collect();
        let nearest = tree
            .query_batch(&samples)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        Ok(nearest.iter().map(|r| r.distance).fold(0.0, f64::max).sqrt())
    }
}

/// The permutation that sorts `points` along the Morton (Z-order) curve of their bounding box:
/// `result[k]` is the index of the `k`-th point in curve order. Ties keep their input order.
///
/// Sweeping nodes in this order keeps neighbourhoods in cache; on a 10⁶-node Halton cloud it
/// makes neighbour search and gradient construction several times faster (BENCHMARKS.md).
pub fn morton_order<const D: usize>(points: &[Point<D>]) -> Vec<usize> {
    if points.is_empty() {
        return vec![];
    }
    let bits = (64 / D).min(21) as u32;
    let mut lower = points[0];
    let mut upper = points[0];
    for p in points {
        lower = lower.inf(p);
        upper = upper.sup(p);
    }
    let scale: [f64; D] = std::array::from_fn(|a| {
        let extent = upper[a] - lower[a];
        if extent > 0.0 {
            ((1u64 << bits) - 1) as f64 / extent
        } else {
            0.0
        }
    });
    let key = |p: &Point<D>| -> u64 {
        let cells: [u64; D] = std::array::from_fn(|a| ((p[a] - lower[a]) * scale[a]) as u64);
        let mut key = 0u64;
        for bit in (0..bits).rev() {
            for cell in cells.iter().rev() {
                key = (key << 1) | ((cell >> bit) & 1);
            }
        }
        key
    };
    let mut keyed: Vec<(u64, usize)> = points.par_iter().map(key).zip(0..points.len()).collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, k)| k).collect()
}

/// Cell centres of a lattice over the bounding box of `domain` with about `n` cells inside the
/// domain, each offset by `jitter(k)` half-spacings per coordinate, clipped to the domain.
fn lattice<const D: usize>(
    domain: &Domain<D>,
    n: usize,
    mut jitter: impl FnMut(usize) -> f64,
) -> Vec<Point<D>> {
    let (lower, upper) = domain.bounding_box();
    let sides = upper - lower;
    let spacing = (domain.measure() / n as f64).powf(1.0 / D as f64);
    let counts: [usize; D] =
        std::array::from_fn(|a| ((sides[a] / spacing).round() as usize).max(1));
    let total: usize = counts.iter().product();
    let mut points = Vec::with_capacity(total);
    for flat in 0..total {
        let mut rest = flat;
        let p = Point::from_fn(|a, _| {
            let k = rest % counts[a];
            rest /= counts[a];
            let h = sides[a] / counts[a] as f64;
            lower[a] + (k as f64 + 0.5 + 0.5 * jitter(a)) * h
        });
        if domain.contains(&p) {
            points.push(p);
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Coincident nodes are found whatever their order, `−0` and `+0` coincide, and the error
    /// names the pair with the lowest first index; distinct nodes, however close, pass.
    #[test]
    fn validate_names_the_first_coincident_pair() {
        let domain = Domain::<2>::unit_box();
        let mut points = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, 200)
            .unwrap()
            .points;
        assert_eq!(PointCloud::new(points.clone()).validate(), Ok(()));
        points[150] = points[40];
        points[90] = points[40];
        points[120] = points[12];
        assert_eq!(
            PointCloud::new(points.clone()).validate(),
            Err(Error::DuplicateNode {
                first: 12,
                second: 120
            })
        );
        let signed = vec![Point::<2>::new(0.0, 0.5), Point::<2>::new(-0.0, 0.5)];
        assert_eq!(
            PointCloud::new(signed).validate(),
            Err(Error::DuplicateNode {
                first: 0,
                second: 1
            })
        );
        let close = vec![Point::<2>::new(0.5, 0.5), Point::<2>::new(0.5, 0.5 + 1e-15)];
        assert_eq!(PointCloud::new(close).validate(), Ok(()));
    }

    #[test]
    fn generators_fill_the_unit_square() {
        let domain = Domain::<2>::unit_box();
        for kind in [
            CloudKind::Cartesian,
            CloudKind::Halton { skip: 0 },
            CloudKind::Hammersley,
            CloudKind::Random { seed: 3 },
            CloudKind::Jittered {
                amplitude: 0.5,
                seed: 3,
            },
        ] {
            let cloud = PointCloud::generate(&domain, kind, 400).unwrap();
            assert_eq!(cloud.n_nodes(), 400, "{kind:?}");
            assert!(cloud.points.iter().all(|p| domain.contains(p)));
        }
    }

    #[test]
    fn cartesian_metrics_are_exact() {
        let domain = Domain::<2>::unit_box();
        let cloud = PointCloud::generate(&domain, CloudKind::Cartesian, 100).unwrap();
        assert!((cloud.separation_distance().unwrap() - 0.05).abs() < 1e-12);
        // The farthest points from the lattice are the square's corners, at distance √2/20;
        // the sampling lattice sees the points a quarter-spacing in from each corner.
        let fill = cloud.fill_distance(&domain).unwrap();
        assert!(
            fill > 0.0705 / 2.0 && fill <= 2f64.sqrt() / 20.0 + 1e-12,
            "{fill}"
        );
    }

    #[test]
    fn disk_clouds_stay_inside() {
        let disk = Domain::<2>::new_ball(Point::<2>::new(0.5, 0.5), 0.4).unwrap();
        let cloud = PointCloud::generate(&disk, CloudKind::Hammersley, 1000).unwrap();
        assert!((cloud.n_nodes() as f64 - 1000.0).abs() < 50.0);
        assert!(cloud.points.iter().all(|p| disk.contains(p)));
    }

    #[test]
    fn boundary_row_is_appended_with_normals() {
        let domain = Domain::<2>::unit_box();
        let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, 100)
            .unwrap()
            .with_boundary_row(&domain, 40)
            .unwrap();
        assert_eq!(cloud.n_nodes(), 140);
        assert_eq!(cloud.boundary.indices, (100..140).collect::<Vec<_>>());
        assert!((cloud.boundary.weights.iter().sum::<f64>() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn morton_order_is_a_locality_preserving_permutation() {
        let domain = Domain::<2>::unit_box();
        let cloud = PointCloud::generate(&domain, CloudKind::Random { seed: 1 }, 4096).unwrap();
        let mut order = morton_order(&cloud.points);
        // Generated clouds are already in curve order.
        assert_eq!(order, (0..4096).collect::<Vec<_>>());
        order.sort_unstable();
        assert_eq!(order, (0..4096).collect::<Vec<_>>());
        // Consecutive nodes are close: the mean step is a few node spacings, not O(1).
        let mean_step: f64 =
            cloud.points.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>() / 4095.0;
        assert!(mean_step < 4.0 / 64.0, "{mean_step}");
    }

    #[test]
    fn bad_clouds_are_rejected() {
        assert_eq!(
            PointCloud::<2>::generate(&Domain::unit_box(), CloudKind::Cartesian, 0),
            Err(Error::EmptyCloud)
        );
        let cloud = PointCloud::new(vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(f64::NAN, 1.0),
        ]);
        assert!(matches!(
            cloud.validate(),
            Err(Error::NonFiniteCoordinate { node: 1, .. })
        ));
        assert_eq!(
            PointCloud::<3>::new(vec![]).validate(),
            Err(Error::EmptyCloud)
        );
    }
}
