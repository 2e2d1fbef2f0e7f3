//! Benchmarks live in `benches/`, one-shot scaling runs in `examples/`; this library holds the
//! problem set-ups they share.

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Weight;
use meshless::neighbors::{neighbor_graph, NeighborSearch};
use meshless::ops::mls::dmls;
use meshless::ops::{boundary, volumes, Operators};
use meshless::Point;
use std::sync::Arc;

/// The thesis's Ch. 4 set-up in the unit square: `n` Halton nodes plus a boundary row of about
/// `4 √n` nodes, uniform volumes, the diagonal boundary operator of eq. 4.32, and the
/// smoothing length `h = 4 / √(π n_total)` (about 16 neighbours).
pub struct HaltonSquare {
    pub points: Vec<Point<2>>,
    pub h: f64,
    pub operators: Operators<2>,
}

impl HaltonSquare {
    /// Builds the cloud and its order-1 DMLS gradient with `weight`.
    ///
    /// # Panics
    /// If a construction fails (it does not on this set-up for `n ≥ 100`).
    pub fn new(n: usize, weight: Weight) -> Self {
        let domain = Domain::<2>::unit_box();
        let n_boundary = (domain.boundary_measure() * (n as f64).sqrt()).round() as usize;
        let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)
            .and_then(|c| c.with_boundary_row(&domain, n_boundary))
            .expect("a Halton cloud in the unit square");
        let n_total = cloud.n_nodes();
        let h = 4.0 / (std::f64::consts::PI * n_total as f64).sqrt();
        let graph = Arc::new(
            neighbor_graph(&cloud.points, h, NeighborSearch::CellList).expect("a neighbour graph"),
        );
        let v = volumes::uniform(n_total, domain.measure());
        let gradient = dmls(&cloud.points, &graph, &v, h, 1, weight).expect("a DMLS gradient");
        let operators = Operators::new(v, gradient, boundary::boundary_row(&cloud));
        HaltonSquare {
            points: cloud.points,
            h,
            operators,
        }
    }
}

/// The Ch. 4 set-up in the unit box `[0, 1]^D`: `n` Halton nodes plus a boundary row at the
/// interior spacing, uniform volumes, the diagonal boundary operator of eq. 4.32, and
/// `h = F_s n_total^{-1/D}` with the library's default `F_s` (`4/√π` in 2-D, about 16
/// neighbours, as [`HaltonSquare`] up to the boundary row's size; 2 in 3-D, about 33).
pub struct HaltonBox<const D: usize> {
    pub points: Vec<Point<D>>,
    pub h: f64,
    pub operators: Operators<D>,
}

impl<const D: usize> HaltonBox<D> {
    /// Builds the cloud and its order-1 DMLS gradient with `weight`.
    ///
    /// # Panics
    /// If a construction fails (it does not on this set-up for `n ≥ 100`), or `D` is not 2 or
    /// 3.
    pub fn new(n: usize, weight: Weight) -> Self {
        assert!(D == 2 || D == 3, "2-D or 3-D");
        let domain = Domain::<D>::unit_box();
        let spacing = (1.0 / n as f64).powf(1.0 / D as f64);
        let n_boundary = (domain.boundary_measure() / spacing.powi(D as i32 - 1)).round() as usize;
        let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)
            .and_then(|c| c.with_boundary_row(&domain, n_boundary))
            .expect("a Halton cloud in the unit box");
        let n_total = cloud.n_nodes();
        let factor = if D == 2 {
            4.0 / std::f64::consts::PI.sqrt()
        } else {
            2.0
        };
        let h = factor * (1.0 / n_total as f64).powf(1.0 / D as f64);
        let graph = Arc::new(
            neighbor_graph(&cloud.points, h, NeighborSearch::CellList).expect("a neighbour graph"),
        );
        let v = volumes::uniform(n_total, domain.measure());
        let gradient = dmls(&cloud.points, &graph, &v, h, 1, weight).expect("a DMLS gradient");
        let operators = Operators::new(v, gradient, boundary::boundary_row(&cloud));
        HaltonBox {
            points: cloud.points,
            h,
            operators,
        }
    }
}
