//! Domains `Ω ⊂ R^D`: axis-aligned boxes, balls, boxes and balls with spherical holes
//! ([`BallHoles`]), (in 2-D) polygons with holes and boxes perforated by disks, and crack
//! segments inside 2-D domains ([`Crack`]).
//!
//! A [`Domain`] answers the questions the point-cloud constructions ask: membership, signed
//! distance, measure `|Ω|`, boundary measure `|∂Ω|`, the outward normal at a boundary point, the
//! crossing of a segment with `∂Ω` (thesis eq. 4.39), and an evenly spaced sampling of `∂Ω` (a
//! "boundary row", thesis §4.3.1) with outward normals and surface weights.

mod crack;
mod holed;
mod perforated;
mod polygon;

pub use crack::Crack;
pub use holed::BallHoles;
pub use perforated::PerforatedBox;
pub use polygon::Polygon;

use crate::{Error, Point, Result};
use std::f64::consts::PI;

/// A domain of `R^D`.
#[derive(Debug, Clone, PartialEq)]
pub enum Domain<const D: usize> {
    /// The axis-aligned box `[lower, upper]`.
    Box { lower: Point<D>, upper: Point<D> },
    /// The open ball of centre `centre` and radius `radius`.
    Ball { centre: Point<D>, radius: f64 },
    /// A polygon with holes; only constructed for `D = 2` (see [`Domain::polygon`]).
    Polygon(Polygon),
    /// A box with disks cut out; only constructed for `D = 2` (see
    /// [`Domain::perforated_box`]).
    PerforatedBox(PerforatedBox),
    /// A box or a ball with balls cut out strictly inside it, in any dimension (see
    /// [`BallHoles::new`]).
    BallHoles(BallHoles<D>),
}

/// Evenly spaced points on `∂Ω` with outward unit normals and surface weights.
///
/// The weights sum to `|∂Ω|` (exactly for boxes and polygons, to the quadrature error for curved
/// boundaries), so `Γ_i = weight_i n_i` is the diagonal boundary-row operator of thesis eq. 4.32.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundarySample<const D: usize> {
    pub points: Vec<Point<D>>,
    pub normals: Vec<Point<D>>,
    pub weights: Vec<f64>,
}

/// Relative tolerance of the containment check: a node counts as inside if it lies within
/// `1e-9` times the diameter of the domain's bounding box of `Ω` (far above the round-off of
/// coordinates of order one, far below any spacing a cloud uses).
pub const CONTAINMENT_TOLERANCE: f64 = 1e-9;

impl<const D: usize> Domain<D> {
    /// The unit box `[0,1]^D`.
    pub fn unit_box() -> Self {
        Domain::Box {
            lower: Point::zeros(),
            upper: Point::repeat(1.0),
        }
    }

    /// The box `[lower, upper]`.
    ///
    /// # Errors
    /// [`Error::InvalidBox`] naming the first coordinate where `lower < upper` fails or a
    /// number is not finite.
    pub fn new_box(lower: Point<D>, upper: Point<D>) -> Result<Self> {
        let bad = (0..D)
            .find(|&a| !(lower[a].is_finite() && upper[a].is_finite() && lower[a] < upper[a]));
        if let Some(axis) = bad {
            return Err(Error::InvalidBox {
                axis,
                lower: lower[axis],
                upper: upper[axis],
            });
        }
        Ok(Domain::Box { lower, upper })
    }

    /// The ball of centre `centre` and radius `radius`.
    ///
    /// # Errors
    /// [`Error::InvalidLength`] if `radius` is not positive and finite.
    pub fn new_ball(centre: Point<D>, radius: f64) -> Result<Self> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::InvalidLength {
                name: "radius",
                value: radius,
            });
        }
        Ok(Domain::Ball { centre, radius })
    }

    /// Whether `x` lies in the closed domain.
    pub fn contains(&self, x: &Point<D>) -> bool {
        match self {
            Domain::Box { lower, upper } => (0..D).all(|a| lower[a] <= x[a] && x[a] <= upper[a]),
            Domain::Ball { centre, radius } => (x - centre).norm() <= *radius,
            Domain::Polygon(polygon) => polygon.contains([x[0], x[1]]),
            Domain::PerforatedBox(plate) => plate.contains([x[0], x[1]]),
            Domain::BallHoles(holed) => holed.contains(x),
        }
    }

    /// The distance from `x` to the closed domain: zero inside or on `∂Ω`.
    pub fn distance_outside(&self, x: &Point<D>) -> f64 {
        match self {
            Domain::Box { lower, upper } => (0..D)
                .map(|a| (lower[a] - x[a]).max(x[a] - upper[a]).max(0.0).powi(2))
                .sum::<f64>()
                .sqrt(),
            Domain::Ball { centre, radius } => ((x - centre).norm() - radius).max(0.0),
            Domain::Polygon(polygon) => {
                let p = [x[0], x[1]];
                if polygon.contains(p) {
                    0.0
                } else {
                    polygon.distance_to_boundary(p)
                }
            }
            Domain::PerforatedBox(plate) => {
                let p = [x[0], x[1]];
                if plate.contains(p) {
                    0.0
                } else {
                    plate.distance_to_boundary(p)
                }
            }
            Domain::BallHoles(holed) => holed.distance_outside(x),
        }
    }

    /// The signed distance to `∂Ω`: negative inside, zero on `∂Ω`, positive outside (for a
    /// box, `max_a max(lower_a − x_a, x_a − upper_a)` inside; the Euclidean distance outside).
    pub fn signed_distance(&self, x: &Point<D>) -> f64 {
        match self {
            Domain::Box { lower, upper } => {
                let outside = self.distance_outside(x);
                if outside > 0.0 {
                    outside
                } else {
                    (0..D)
                        .map(|a| (lower[a] - x[a]).max(x[a] - upper[a]))
                        .fold(f64::NEG_INFINITY, f64::max)
                }
            }
            Domain::Ball { centre, radius } => (x - centre).norm() - radius,
            Domain::Polygon(polygon) => {
                let p = [x[0], x[1]];
                let distance = polygon.distance_to_boundary(p);
                if polygon.contains(p) {
                    -distance
                } else {
                    distance
                }
            }
            Domain::PerforatedBox(plate) => {
                let p = [x[0], x[1]];
                let distance = plate.distance_to_boundary(p);
                if plate.contains(p) {
                    -distance
                } else {
                    distance
                }
            }
            Domain::BallHoles(holed) => holed.signed_distance(x),
        }
    }

    /// The first crossing of the segment `p → q` with `∂Ω` at a parameter `t > after`:
    /// `(t, n_b)` with `x_b = (1 − t) p + t q ∈ ∂Ω`, `t ≤ 1`, and the outward unit normal `n_b`
    /// at `x_b` (thesis eq. 4.39), in closed form: for a box the first face plane
    /// `x_a = lower_a` or `upper_a` met, for a ball the root of `|p + t d − c|² = r²`, for a
    /// polygon the first edge met. `None` if the segment does not reach `∂Ω` after `after`.
    pub fn boundary_crossing(
        &self,
        p: &Point<D>,
        q: &Point<D>,
        after: f64,
    ) -> Option<(f64, Point<D>)> {
        let d = q - p;
        match self {
            Domain::Box { lower, upper } => {
                let mut best: Option<(f64, Point<D>)> = None;
                for a in 0..D {
                    for (plane, sign) in [(lower[a], -1.0), (upper[a], 1.0)] {
                        if d[a] == 0.0 {
                            continue;
                        }
                        let t = (plane - p[a]) / d[a];
                        let x = p + d * t;
                        let on_face =
                            (0..D).all(|b| b == a || (lower[b] <= x[b] && x[b] <= upper[b]));
                        if t > after && t <= 1.0 && on_face && best.is_none_or(|b| t < b.0) {
                            let mut normal = Point::zeros();
                            normal[a] = sign;
                            best = Some((t, normal));
                        }
                    }
                }
                best
            }
            Domain::Ball { centre, radius } => sphere_crossing(centre, *radius, p, q, after)
                .map(|t| (t, (p + d * t - centre) / *radius)),
            Domain::Polygon(polygon) => polygon
                .first_crossing([p[0], p[1]], [q[0], q[1]], after)
                .map(|(t, n)| (t, Point::from_fn(|a, _| n[a]))),
            Domain::PerforatedBox(plate) => plate
                .first_crossing([p[0], p[1]], [q[0], q[1]], after)
                .map(|(t, n)| (t, Point::from_fn(|a, _| n[a]))),
            Domain::BallHoles(holed) => holed.boundary_crossing(p, q, after),
        }
    }

    /// The tolerance of [`Domain::check_contains`]: [`CONTAINMENT_TOLERANCE`] times the
    /// diameter of the bounding box, so that boundary nodes computed in floating point (a
    /// boundary row, a node read back from a file) count as inside.
    pub fn containment_tolerance(&self) -> f64 {
        let (lower, upper) = self.bounding_box();
        CONTAINMENT_TOLERANCE * (upper - lower).norm()
    }

    /// Checks that every point lies in the closed domain up to [`Domain::containment_tolerance`].
    ///
    /// # Errors
    /// [`Error::NonFiniteCoordinate`] for a NaN or infinite coordinate, and
    /// [`Error::NodeOutsideDomain`] naming the first node farther outside than the tolerance,
    /// with its position and distance.
    pub fn check_contains(&self, points: &[Point<D>]) -> Result<()> {
        let tolerance = self.containment_tolerance();
        for (node, x) in points.iter().enumerate() {
            if let Some(&value) = x.iter().find(|c| !c.is_finite()) {
                return Err(Error::NonFiniteCoordinate { node, value });
            }
            let distance = self.distance_outside(x);
            if distance > tolerance {
                return Err(Error::NodeOutsideDomain {
                    node,
                    position: x.iter().copied().collect(),
                    distance,
                    tolerance,
                });
            }
        }
        Ok(())
    }

    /// Whether `x` lies strictly inside, at distance more than `margin` from `∂Ω`.
    pub fn contains_with_margin(&self, x: &Point<D>, margin: f64) -> bool {
        match self {
            Domain::Box { lower, upper } => {
                (0..D).all(|a| lower[a] + margin < x[a] && x[a] < upper[a] - margin)
            }
            Domain::Ball { centre, radius } => (x - centre).norm() < radius - margin,
            Domain::Polygon(polygon) => {
                let p = [x[0], x[1]];
                polygon.contains(p) && polygon.distance_to_boundary(p) > margin
            }
            Domain::PerforatedBox(plate) => plate.contains_with_margin([x[0], x[1]], margin),
            Domain::BallHoles(holed) => holed.contains_with_margin(x, margin),
        }
    }

    /// The measure `|Ω|`.
    pub fn measure(&self) -> f64 {
        match self {
            Domain::Box { lower, upper } => (upper - lower).product(),
            Domain::Ball { radius, .. } => unit_ball_volume(D) * radius.powi(D as i32),
            Domain::Polygon(polygon) => polygon.area(),
            Domain::PerforatedBox(plate) => plate.area(),
            Domain::BallHoles(holed) => holed.measure(),
        }
    }

    /// The boundary measure `|∂Ω|` (perimeter in 2-D, surface area in 3-D).
    pub fn boundary_measure(&self) -> f64 {
        match self {
            Domain::Box { lower, upper } => {
                let sides = upper - lower;
                (0..D).map(|a| 2.0 * sides.product() / sides[a]).sum()
            }
            Domain::Ball { radius, .. } => unit_sphere_area(D) * radius.powi(D as i32 - 1),
            Domain::Polygon(polygon) => polygon.perimeter(),
            Domain::PerforatedBox(plate) => plate.perimeter(),
            Domain::BallHoles(holed) => holed.boundary_measure(),
        }
    }

    /// The axis-aligned bounding box `(lower, upper)`.
    pub fn bounding_box(&self) -> (Point<D>, Point<D>) {
        match self {
            Domain::Box { lower, upper } => (*lower, *upper),
            Domain::Ball { centre, radius } => (
                centre - Point::repeat(*radius),
                centre + Point::repeat(*radius),
            ),
            Domain::Polygon(polygon) => {
                let (lo, hi) = polygon.bounding_box();
                (Point::from_fn(|a, _| lo[a]), Point::from_fn(|a, _| hi[a]))
            }
            Domain::PerforatedBox(plate) => {
                let (lo, hi) = plate.bounding_box();
                (Point::from_fn(|a, _| lo[a]), Point::from_fn(|a, _| hi[a]))
            }
            Domain::BallHoles(holed) => holed.outer().bounding_box(),
        }
    }

    /// The outward unit normal at the boundary point nearest to `x`.
    ///
    /// For a box the normal of the nearest face is returned (at an edge or corner, the face
    /// found first); for a polygon, the normal of the nearest edge.
    pub fn outward_normal(&self, x: &Point<D>) -> Point<D> {
        match self {
            Domain::Box { lower, upper } => {
                let mut best = (f64::INFINITY, 0, 1.0);
                for a in 0..D {
                    for (distance, sign) in [
                        ((x[a] - lower[a]).abs(), -1.0),
                        ((upper[a] - x[a]).abs(), 1.0),
                    ] {
                        if distance < best.0 {
                            best = (distance, a, sign);
                        }
                    }
                }
                let mut normal = Point::zeros();
                normal[best.1] = best.2;
                normal
            }
            Domain::Ball { centre, .. } => {
                let offset = x - centre;
                let norm = offset.norm();
                if norm > 0.0 {
                    offset / norm
                } else {
                    let mut normal = Point::zeros();
                    normal[0] = 1.0;
                    normal
                }
            }
            Domain::Polygon(polygon) => {
                let n = polygon.outward_normal([x[0], x[1]]);
                Point::from_fn(|a, _| n[a])
            }
            Domain::PerforatedBox(plate) => {
                let n = plate.outward_normal([x[0], x[1]]);
                Point::from_fn(|a, _| n[a])
            }
            Domain::BallHoles(holed) => holed.outward_normal(x),
        }
    }

    /// About `n` evenly spaced boundary points with outward normals and surface weights.
    ///
    /// Boxes and polygons are sampled at the midpoints of equal sub-segments (sub-squares in
    /// 3-D) of each face, so the weights integrate affine functions exactly; a circle is
    /// sampled at equal angles; a sphere by a Fibonacci lattice with equal weights.
    ///
    /// # Errors
    /// [`Error::InvalidCount`] if `n` is zero; [`Error::Unsupported`] for balls in more than
    /// three dimensions.
    pub fn sample_boundary(&self, n: usize) -> Result<BoundarySample<D>> {
        if n == 0 {
            return Err(Error::InvalidCount {
                name: "the number of boundary nodes",
                value: 0,
                minimum: 1,
            });
        }
        match self {
            Domain::Box { lower, upper } => Ok(sample_box_boundary(lower, upper, n)),
            Domain::Ball { centre, radius } => sample_sphere(centre, *radius, n),
            Domain::BallHoles(holed) => holed.sample_boundary(n),
            Domain::PerforatedBox(plate) => {
                let (points, normals, weights) = plate.sample_boundary(n);
                let lift = |p: [f64; 2]| Point::from_fn(|a, _| p[a]);
                Ok(BoundarySample {
                    points: points.into_iter().map(lift).collect(),
                    normals: normals.into_iter().map(lift).collect(),
                    weights,
                })
            }
            Domain::Polygon(polygon) => {
                let (points, normals, weights) = polygon.sample_boundary(n);
                let lift = |p: [f64; 2]| Point::from_fn(|a, _| p[a]);
                Ok(BoundarySample {
                    points: points.into_iter().map(lift).collect(),
                    normals: normals.into_iter().map(lift).collect(),
                    weights,
                })
            }
        }
    }
}

impl Domain<2> {
    /// A polygon with holes: the outer loop and the holes as vertex lists (any orientation).
    ///
    /// # Errors
    /// As [`Polygon::new`].
    pub fn polygon(outer: Vec<[f64; 2]>, holes: Vec<Vec<[f64; 2]>>) -> Result<Self> {
        Ok(Domain::Polygon(Polygon::new(outer, holes)?))
    }

    /// The box `[lower, upper]` with the disjoint disks `holes` (`(centre, radius)`) cut out.
    ///
    /// # Errors
    /// As [`PerforatedBox::new`].
    pub fn perforated_box(
        lower: [f64; 2],
        upper: [f64; 2],
        holes: Vec<([f64; 2], f64)>,
    ) -> Result<Self> {
        Ok(Domain::PerforatedBox(PerforatedBox::new(
            lower, upper, holes,
        )?))
    }
}

impl Domain<2> {
    /// The boundary loops of a polygonal domain (a box gives its four corners counter-clockwise;
    /// a polygon its outer loop counter-clockwise and its holes clockwise); `None` for a ball.
    pub fn polygon_loops(&self) -> Option<Vec<Vec<Point<2>>>> {
        match self {
            Domain::Box { lower, upper } => Some(vec![vec![
                *lower,
                Point::<2>::new(upper[0], lower[1]),
                *upper,
                Point::<2>::new(lower[0], upper[1]),
            ]]),
            Domain::Polygon(polygon) => Some(
                polygon
                    .loops()
                    .iter()
                    .map(|ring| ring.iter().map(|p| Point::<2>::new(p[0], p[1])).collect())
                    .collect(),
            ),
            Domain::Ball { .. } | Domain::PerforatedBox(_) | Domain::BallHoles(_) => None,
        }
    }
}

/// The first parameter `t ∈ (after, 1]` where the segment `p → q` meets the sphere
/// `|x − centre| = radius`: a root of `|p + t (q − p) − centre|² = radius²`.
pub(crate) fn sphere_crossing<const D: usize>(
    centre: &Point<D>,
    radius: f64,
    p: &Point<D>,
    q: &Point<D>,
    after: f64,
) -> Option<f64> {
    let (d, offset) = (q - p, p - centre);
    let a = d.norm_squared();
    let b = d.dot(&offset);
    let discriminant = b * b - a * (offset.norm_squared() - radius * radius);
    if a == 0.0 || discriminant < 0.0 {
        return None;
    }
    let root = discriminant.sqrt();
    [(-b - root) / a, (-b + root) / a]
        .into_iter()
        .find(|&t| t > after && t <= 1.0)
}

/// Volume of the unit ball of `R^d`: `π^{d/2} / Γ(d/2 + 1)`.
pub fn unit_ball_volume(d: usize) -> f64 {
    unit_sphere_area(d) / d as f64
}

/// Area of the unit sphere `S^{d−1} ⊂ R^d`: `2 π^{d/2} / Γ(d/2)` (thesis eq. 2.46).
pub fn unit_sphere_area(d: usize) -> f64 {
    // Γ(d/2) by the recurrences Γ(1) = 1, Γ(1/2) = √π, Γ(x+1) = x Γ(x).
    let mut gamma = if d % 2 == 0 { 1.0 } else { PI.sqrt() };
    let mut x = if d % 2 == 0 { 1.0 } else { 0.5 };
    while x < d as f64 / 2.0 {
        gamma *= x;
        x += 1.0;
    }
    2.0 * PI.powf(d as f64 / 2.0) / gamma
}

fn sample_box_boundary<const D: usize>(
    lower: &Point<D>,
    upper: &Point<D>,
    n: usize,
) -> BoundarySample<D> {
    let sides = upper - lower;
    let total: f64 = (0..D).map(|a| 2.0 * sides.product() / sides[a]).sum();
    // Spacing s such that the faces hold about n cells of size s^{D-1}.
    let spacing = if D == 1 {
        1.0
    } else {
        (total / n as f64).powf(1.0 / (D as f64 - 1.0))
    };
    let mut sample = BoundarySample {
        points: vec![],
        normals: vec![],
        weights: vec![],
    };
    for axis in 0..D {
        let tangential: Vec<usize> = (0..D).filter(|&b| b != axis).collect();
        let counts: Vec<usize> = tangential
            .iter()
            .map(|&b| ((sides[b] / spacing).round() as usize).max(1))
            .collect();
        let cell: f64 = tangential
            .iter()
            .zip(&counts)
            .map(|(&b, &m)| sides[b] / m as f64)
            .product();
        for (side, sign) in [(lower[axis], -1.0), (upper[axis], 1.0)] {
            let mut normal = Point::zeros();
            normal[axis] = sign;
            let mut index = vec![0usize; tangential.len()];
            loop {
                let mut p = Point::zeros();
                p[axis] = side;
                for (k, &b) in tangential.iter().enumerate() {
                    p[b] = lower[b] + (index[k] as f64 + 0.5) * sides[b] / counts[k] as f64;
                }
                sample.points.push(p);
                sample.normals.push(normal);
                sample.weights.push(cell);
                // Odometer over the tangential indices.
                let mut k = 0;
                while k < index.len() {
                    index[k] += 1;
                    if index[k] < counts[k] {
                        break;
                    }
                    index[k] = 0;
                    k += 1;
                }
                if k == index.len() {
                    break;
                }
            }
        }
    }
    sample
}

pub(crate) fn sample_sphere<const D: usize>(
    centre: &Point<D>,
    radius: f64,
    n: usize,
) -> Result<BoundarySample<D>> {
    let directions: Vec<Point<D>> = match D {
        2 => (0..n)
            .map(|k| {
                let t = 2.0 * PI * (k as f64 + 0.5) / n as f64;
                Point::from_fn(|a, _| if a == 0 { t.cos() } else { t.sin() })
            })
            .collect(),
        3 => {
            let golden = PI * (3.0 - 5f64.sqrt());
            (0..n)
                .map(|k| {
                    let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                    let r = (1.0 - z * z).sqrt();
                    let t = golden * k as f64;
                    let v = [r * t.cos(), r * t.sin(), z];
                    Point::from_fn(|a, _| v[a])
                })
                .collect()
        }
        _ => {
            return Err(Error::Unsupported(format!(
                "boundary sampling of a ball is implemented in 2-D and 3-D, not {D}-D"
            )))
        }
    };
    let weight = unit_sphere_area(D) * radius.powi(D as i32 - 1) / n as f64;
    Ok(BoundarySample {
        points: directions.iter().map(|d| centre + d * radius).collect(),
        weights: vec![weight; n],
        normals: directions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_constants_match_closed_forms() {
        assert!((unit_sphere_area(2) - 2.0 * PI).abs() < 1e-14);
        assert!((unit_sphere_area(3) - 4.0 * PI).abs() < 1e-14);
        assert!((unit_ball_volume(3) - 4.0 / 3.0 * PI).abs() < 1e-14);
        assert!((unit_ball_volume(4) - PI * PI / 2.0).abs() < 1e-13);
    }

    #[test]
    fn box_boundary_sample_integrates_affine_fluxes_exactly() {
        // ∮ n = 0 and ∮ n ⊗ x = |Ω| I (Prop. 2.3) hold to round-off for midpoint sampling.
        let domain = Domain::<3>::new_box(
            Point::<3>::new(0.0, 0.0, 0.0),
            Point::<3>::new(2.0, 1.0, 0.5),
        )
        .unwrap();
        let sample = domain.sample_boundary(600).unwrap();
        let total: f64 = sample.weights.iter().sum();
        assert!((total - domain.boundary_measure()).abs() < 1e-12);
        let mut flux = Point::<3>::zeros();
        let mut moment = nalgebra::Matrix3::zeros();
        for ((p, n), w) in sample.points.iter().zip(&sample.normals).zip(&sample.weights) {
            flux += n * *w;
            moment += n * p.transpose() * *w;
        }
        assert!(flux.norm() < 1e-12);
        assert!((moment - nalgebra::Matrix3::identity() * domain.measure()).norm() < 1e-12);
    }

    #[test]
    fn circle_sample_has_exact_moments() {
        let domain = Domain::<2>::new_ball(Point::<2>::new(0.5, 0.5), 0.4).unwrap();
        let sample = domain.sample_boundary(97).unwrap();
        let mut moment = nalgebra::Matrix2::zeros();
        for ((p, n), w) in sample.points.iter().zip(&sample.normals).zip(&sample.weights) {
            moment += n * p.transpose() * *w;
        }
        assert!((moment - nalgebra::Matrix2::identity() * domain.measure()).norm() < 1e-13);
    }

    #[test]
    fn margins_exclude_a_layer_along_the_boundary() {
        let square = Domain::<2>::unit_box();
        assert!(square.contains_with_margin(&Point::<2>::new(0.5, 0.15), 0.1));
        assert!(!square.contains_with_margin(&Point::<2>::new(0.5, 0.05), 0.1));
        let disk = Domain::<2>::new_ball(Point::<2>::new(0.0, 0.0), 1.0).unwrap();
        assert!(!disk.contains_with_margin(&Point::<2>::new(0.95, 0.0), 0.1));
        let polygon = Domain::polygon(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], vec![]).unwrap();
        assert!(polygon.contains_with_margin(&Point::<2>::new(0.2, 0.2), 0.1));
        assert!(!polygon.contains_with_margin(&Point::<2>::new(0.45, 0.45), 0.1));
    }

    #[test]
    fn box_normals_point_outward() {
        let domain = Domain::<2>::unit_box();
        assert_eq!(
            domain.outward_normal(&Point::<2>::new(0.5, 0.01)),
            Point::<2>::new(0.0, -1.0)
        );
        assert_eq!(
            domain.outward_normal(&Point::<2>::new(0.999, 0.5)),
            Point::<2>::new(1.0, 0.0)
        );
    }

    #[test]
    fn invalid_domains_are_rejected() {
        assert!(
            Domain::<2>::new_box(Point::<2>::new(1.0, 0.0), Point::<2>::new(0.0, 1.0)).is_err()
        );
        assert!(Domain::<2>::new_ball(Point::zeros(), -1.0).is_err());
        assert!(Domain::<2>::unit_box().sample_boundary(0).is_err());
    }
}
