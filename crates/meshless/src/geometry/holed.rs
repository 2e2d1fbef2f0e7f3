//! A box or a ball with disjoint balls cut out, in any dimension: `Ω = Ω₀ ∖ ∪_k B(c_k, r_k)`
//! with every hole strictly inside `Ω₀`. In 3-D these are the boxes with spherical holes and the
//! thick-walled sphere (`B(0, b) ∖ B(0, a)`, the Lamé problem) of thesis §4.3 and §4.1.3; in
//! 2-D the annulus. The holes do not meet `∂Ω₀` or each other, so every operation is the outer
//! shape's combined with closed-form sphere formulas: the crossing of a segment with a sphere
//! is the root of `|p + t d − c|² = r²`, the outward normal of `Ω` on a hole points into the
//! hole, `|Ω| = |Ω₀| − Σ_k ω_D r_k^D`. (A 2-D box whose disks cut its edges — the quarter plate
//! with a hole — is [`super::PerforatedBox`].)

use super::{
    sample_sphere, sphere_crossing, unit_ball_volume, unit_sphere_area, BoundarySample, Domain,
};
use crate::{Error, Point, Result};

/// `Ω₀ ∖ ∪_k B(c_k, r_k)` with `Ω₀` a box or a ball and the closed holes inside the open `Ω₀`.
#[derive(Debug, Clone, PartialEq)]
pub struct BallHoles<const D: usize> {
    outer: Box<Domain<D>>,
    holes: Vec<(Point<D>, f64)>,
}

impl<const D: usize> BallHoles<D> {
    /// `outer` (a box or a ball) with the balls `holes` (`(centre, radius)`) cut out.
    ///
    /// # Errors
    /// [`Error::InvalidLength`] for a radius that is not positive and finite;
    /// [`Error::Unsupported`] for an outer shape that is not a box or a ball, no holes, a
    /// non-finite centre, a hole that is not strictly inside `outer`, or two holes that meet.
    pub fn new(outer: Domain<D>, holes: Vec<(Point<D>, f64)>) -> Result<Self> {
        if !matches!(outer, Domain::Box { .. } | Domain::Ball { .. }) {
            return Err(Error::Unsupported(
                "balls are cut out of a box or a ball".into(),
            ));
        }
        if holes.is_empty() {
            return Err(Error::Unsupported("give at least one hole".into()));
        }
        for (k, (centre, radius)) in holes.iter().enumerate() {
            if !(radius.is_finite() && *radius > 0.0) {
                return Err(Error::InvalidLength {
                    name: "radius",
                    value: *radius,
                });
            }
            if centre.iter().any(|c| !c.is_finite()) {
                return Err(Error::Unsupported(format!(
                    "hole {k} has a non-finite centre {:?}",
                    centre.as_slice()
                )));
            }
            if !outer.contains_with_margin(centre, *radius) {
                return Err(Error::Unsupported(format!(
                    "hole {k} (centre {:?}, radius {radius}) is not strictly inside the outer \
                     shape; holes may not touch or cut its boundary",
                    centre.as_slice()
                )));
            }
            for (l, (other, r)) in holes.iter().enumerate().take(k) {
                if (centre - other).norm() <= radius + r {
                    return Err(Error::Unsupported(format!("holes {l} and {k} meet")));
                }
            }
        }
        Ok(BallHoles {
            outer: Box::new(outer),
            holes,
        })
    }

    /// The outer shape `Ω₀`.
    pub fn outer(&self) -> &Domain<D> {
        &self.outer
    }

    /// The holes `(c_k, r_k)`.
    pub fn holes(&self) -> &[(Point<D>, f64)] {
        &self.holes
    }

    /// The same domain typed in dimension `E`, the first `E` coordinates of each point (the
    /// identity when `E = D`, which is how it is used: a `D`-generic caller that knows `D = 2`).
    pub fn in_dimension<const E: usize>(&self) -> BallHoles<E> {
        let lift = |p: &Point<D>| Point::<E>::from_fn(|a, _| p[a]);
        let outer = match self.outer.as_ref() {
            Domain::Box { lower, upper } => Domain::Box {
                lower: lift(lower),
                upper: lift(upper),
            },
            Domain::Ball { centre, radius } => Domain::Ball {
                centre: lift(centre),
                radius: *radius,
            },
            _ => unreachable!("BallHoles::new admits a box or a ball only"),
        };
        BallHoles {
            outer: Box::new(outer),
            holes: self.holes.iter().map(|(c, r)| (lift(c), *r)).collect(),
        }
    }

    /// `max_k (r_k − |x − c_k|)`: positive inside a hole.
    fn depth_in_holes(&self, x: &Point<D>) -> f64 {
        self.holes
            .iter()
            .map(|(c, r)| r - (x - c).norm())
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Whether `x` lies in the closed domain.
    pub fn contains(&self, x: &Point<D>) -> bool {
        self.outer.contains(x) && self.depth_in_holes(x) <= 0.0
    }

    /// The distance from `x` to the closed domain (exact: a hole lies inside `Ω₀`, so a point
    /// is outside `Ω₀` or in one hole, never both).
    pub fn distance_outside(&self, x: &Point<D>) -> f64 {
        self.outer.distance_outside(x).max(self.depth_in_holes(x)).max(0.0)
    }

    /// The signed distance, `max(d_{Ω₀}(x), max_k (r_k − |x − c_k|))` (exact inside `Ω`).
    pub fn signed_distance(&self, x: &Point<D>) -> f64 {
        self.outer.signed_distance(x).max(self.depth_in_holes(x))
    }

    /// Whether `x` lies in `Ω` at distance more than `margin` from `∂Ω`.
    pub fn contains_with_margin(&self, x: &Point<D>, margin: f64) -> bool {
        self.outer.contains_with_margin(x, margin)
            && self.holes.iter().all(|(c, r)| (x - c).norm() > r + margin)
    }

    /// The first crossing of `p → q` with `∂Ω` after `after`: the earliest of the outer
    /// shape's crossing and each hole sphere's (normal `−(x − c)/r`, out of `Ω`).
    pub fn boundary_crossing(
        &self,
        p: &Point<D>,
        q: &Point<D>,
        after: f64,
    ) -> Option<(f64, Point<D>)> {
        let d = q - p;
        let mut best = self.outer.boundary_crossing(p, q, after);
        for (centre, radius) in &self.holes {
            if let Some(t) = sphere_crossing(centre, *radius, p, q, after) {
                if best.as_ref().is_none_or(|b| t < b.0) {
                    best = Some((t, (centre - (p + d * t)) / *radius));
                }
            }
        }
        best
    }

    /// `|Ω| = |Ω₀| − Σ_k ω_D r_k^D`.
    pub fn measure(&self) -> f64 {
        self.outer.measure()
            - self
                .holes
                .iter()
                .map(|(_, r)| unit_ball_volume(D) * r.powi(D as i32))
                .sum::<f64>()
    }

    /// `|∂Ω| = |∂Ω₀| + Σ_k |S^{D−1}| r_k^{D−1}`.
    pub fn boundary_measure(&self) -> f64 {
        self.outer.boundary_measure()
            + self.holes.iter().map(|(_, r)| hole_area::<D>(*r)).sum::<f64>()
    }

    /// The outward unit normal at the boundary point nearest to `x`: the outer shape's, or
    /// `−(x − c)/|x − c|` on the nearest hole.
    pub fn outward_normal(&self, x: &Point<D>) -> Point<D> {
        let outer = self.outer.signed_distance(x).abs();
        let nearest = self
            .holes
            .iter()
            .map(|(c, r)| (((x - c).norm() - r).abs(), c))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        match nearest {
            Some((distance, centre)) if distance < outer && x != centre => {
                (centre - x) / (x - centre).norm()
            }
            _ => self.outer.outward_normal(x),
        }
    }

    /// About `n` boundary points: the outer shape's sample and each hole's (a Fibonacci
    /// lattice or equal angles, normals into the hole), `n` shared in proportion to area.
    ///
    /// # Errors
    /// As [`Domain::sample_boundary`].
    pub fn sample_boundary(&self, n: usize) -> Result<BoundarySample<D>> {
        let total = self.boundary_measure();
        let share = |area: f64| ((n as f64 * area / total).round() as usize).max(1);
        let mut sample = self.outer.sample_boundary(share(self.outer.boundary_measure()))?;
        for (centre, radius) in &self.holes {
            let hole = sample_sphere(centre, *radius, share(hole_area::<D>(*radius)))?;
            sample.points.extend(hole.points);
            sample.normals.extend(hole.normals.into_iter().map(|n| -n));
            sample.weights.extend(hole.weights);
        }
        Ok(sample)
    }
}

fn hole_area<const D: usize>(radius: f64) -> f64 {
    unit_sphere_area(D) * radius.powi(D as i32 - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    fn shell() -> Domain<3> {
        let outer = Domain::new_ball(Point::<3>::zeros(), 1.0).unwrap();
        Domain::BallHoles(BallHoles::new(outer, vec![(Point::<3>::zeros(), 0.5)]).unwrap())
    }

    #[test]
    fn the_thick_sphere_has_closed_form_measures() {
        let d = shell();
        let pi = std::f64::consts::PI;
        assert!((d.measure() - 4.0 / 3.0 * pi * (1.0 - 0.125)).abs() < 1e-14);
        assert!((d.boundary_measure() - 4.0 * pi * 1.25).abs() < 1e-13);
        assert!(d.contains(&Point::<3>::new(0.7, 0.0, 0.0)));
        assert!(!d.contains(&Point::<3>::new(0.3, 0.0, 0.0)));
        assert!((d.distance_outside(&Point::<3>::new(0.0, 0.2, 0.0)) - 0.3).abs() < 1e-15);
        assert!((d.signed_distance(&Point::<3>::new(0.0, 0.0, 0.6)) + 0.1).abs() < 1e-15);
    }

    #[test]
    fn a_segment_through_the_hole_meets_the_inner_sphere_with_an_inward_normal() {
        let d = shell();
        let (p, q) = (
            Point::<3>::new(0.8, 0.0, 0.0),
            Point::<3>::new(-0.8, 0.0, 0.0),
        );
        let (t, n) = d.boundary_crossing(&p, &q, 0.0).unwrap();
        assert!((t - 0.1875).abs() < 1e-15, "x_b = 0.5 at t = 0.3/1.6");
        assert!(
            (n - Point::<3>::new(-1.0, 0.0, 0.0)).norm() < 1e-15,
            "into the hole"
        );
        // After crossing the hole the segment leaves it at x = −0.5, normal −(x − c)/r = +e_x.
        let (t, n) = d.boundary_crossing(&p, &q, 0.2).unwrap();
        assert!((t - 0.8125).abs() < 1e-15);
        assert!((n - Point::<3>::new(1.0, 0.0, 0.0)).norm() < 1e-15);
        assert_eq!(
            d.outward_normal(&Point::<3>::new(0.0, 0.55, 0.0)),
            Point::<3>::new(0.0, -1.0, 0.0)
        );
        assert_eq!(
            d.outward_normal(&Point::<3>::new(0.0, 0.95, 0.0)),
            Point::<3>::new(0.0, 1.0, 0.0)
        );
    }

    #[test]
    fn the_boundary_sample_integrates_affine_fluxes_to_quadrature_accuracy() {
        // ∮ n ⊗ x dS = |Ω| I (Prop. 2.3): the hole's sample carries inward normals.
        let outer = Domain::new_box(Point::<3>::zeros(), Point::<3>::new(2.0, 1.0, 1.0)).unwrap();
        let d = Domain::BallHoles(
            BallHoles::new(
                outer,
                vec![
                    (Point::<3>::new(0.5, 0.5, 0.5), 0.25),
                    (Point::<3>::new(1.5, 0.5, 0.5), 0.3),
                ],
            )
            .unwrap(),
        );
        let sample = d.sample_boundary(20_000).unwrap();
        let total: f64 = sample.weights.iter().sum();
        assert!((total - d.boundary_measure()).abs() < 1e-10);
        let mut moment = Matrix3::zeros();
        for ((p, n), w) in sample.points.iter().zip(&sample.normals).zip(&sample.weights) {
            moment += n * p.transpose() * *w;
        }
        assert!((moment - Matrix3::identity() * d.measure()).norm() < 2e-3 * d.measure());
    }

    #[test]
    fn holes_must_lie_inside_and_apart() {
        let unit = || Domain::<3>::unit_box();
        let centre = Point::<3>::repeat(0.5);
        assert!(
            BallHoles::new(unit(), vec![(centre, 0.5)]).is_err(),
            "touches the faces"
        );
        assert!(BallHoles::new(unit(), vec![(centre, -0.1)]).is_err());
        assert!(BallHoles::new(unit(), vec![]).is_err());
        let apart = vec![
            (Point::<3>::new(0.3, 0.5, 0.5), 0.15),
            (Point::<3>::new(0.7, 0.5, 0.5), 0.15),
        ];
        assert!(BallHoles::new(unit(), apart).is_ok());
        let meet = vec![
            (Point::<3>::new(0.4, 0.5, 0.5), 0.15),
            (Point::<3>::new(0.6, 0.5, 0.5), 0.15),
        ];
        assert!(BallHoles::new(unit(), meet).is_err());
        let polygon =
            Domain::<2>::polygon(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], vec![]).unwrap();
        assert!(BallHoles::new(polygon, vec![(Point::<2>::new(0.2, 0.2), 0.05)]).is_err());
    }
}
