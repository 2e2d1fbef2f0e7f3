//! Crack segments of a planar domain (thesis §4.3.4, Fig. 4.16): straight cuts `[a, b]`
//! inside `Ω` across which the solution may jump.

use super::Domain;
use crate::{Error, Point, Result};

/// A straight crack `[start, end]` of a 2-D domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crack {
    /// One tip (or the mouth, for an edge crack).
    pub start: Point<2>,
    /// The other tip.
    pub end: Point<2>,
}

/// Relative tolerance on segment parameters: a crack may touch `∂Ω` at an end (an edge crack)
/// but not cross it in between.
const END_TOLERANCE: f64 = 1e-9;

impl Crack {
    /// The crack number `index` of `domain`: finite distinct ends in the closed domain, and no
    /// crossing of `∂Ω` between them.
    ///
    /// # Errors
    /// [`Error::CrackOutsideDomain`] naming the crack and the offending point (a non-finite or
    /// repeated end is reported at the start).
    pub fn new(index: usize, start: Point<2>, end: Point<2>, domain: &Domain<2>) -> Result<Self> {
        let outside = |position: Point<2>, reason: &str| Error::CrackOutsideDomain {
            crack: index,
            position: position.as_slice().to_vec(),
            reason: reason.into(),
        };
        if !(start.iter().chain(end.iter()).all(|c| c.is_finite())) || start == end {
            return Err(outside(start, "its ends must be finite and distinct"));
        }
        let tolerance = domain.containment_tolerance();
        for tip in [start, end] {
            if domain.distance_outside(&tip) > tolerance {
                return Err(outside(tip, "this end lies outside the domain"));
            }
        }
        if let Some((t, _)) = domain.boundary_crossing(&start, &end, END_TOLERANCE) {
            if t < 1.0 - END_TOLERANCE {
                return Err(outside(start + (end - start) * t, "it crosses ∂Ω here"));
            }
        }
        Ok(Crack { start, end })
    }

    /// The parameter `t ∈ [0, 1]` at which the segment `p → q` crosses the crack, in closed
    /// form: `p + t (q − p) = a + s (b − a)` with `s ∈ [0, 1]`; `None` if they do not meet
    /// (or are parallel).
    pub fn crossing(&self, p: &Point<2>, q: &Point<2>) -> Option<f64> {
        let cross = |u: Point<2>, v: Point<2>| u[0] * v[1] - u[1] * v[0];
        let (d, e, w) = (q - p, self.end - self.start, self.start - p);
        let denominator = cross(d, e);
        if denominator == 0.0 {
            return None;
        }
        let t = cross(w, e) / denominator;
        let s = cross(w, d) / denominator;
        ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&s)).then_some(t)
    }

    /// The unit normal of the crack, `(b − a)` turned clockwise: the outward normal of the face
    /// on its left, the inward normal of the face on its right.
    pub fn normal(&self) -> Point<2> {
        let e = (self.end - self.start).normalize();
        Point::<2>::new(e[1], -e[0])
    }
}
