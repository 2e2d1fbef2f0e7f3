//! A planar box with disks cut out, `[x₀, x₁] × [y₀, y₁] ∖ ∪_k B(c_k, r_k)`: the quarter plate
//! with a hole of thesis §4.3.5 (`[0,1]² ∖ B(0, 0.2)`, Figs 4.25–4.26), and any perforated
//! plate. The boundary is held as pieces — the parts of the box edges outside every disk and
//! the arcs of each circle inside the box — so that the crossing of a segment with `∂Ω` (4.39)
//! is in closed form (a line or a circle), and `|Ω|` is exact: the area of a disk clipped by a
//! box is the inclusion–exclusion of the closed-form area `F(a, b)` of a disk clipped by the
//! quadrant `{x ≤ a, y ≤ b}`.

use crate::{Error, Result};
use std::f64::consts::PI;

/// One piece of the boundary.
#[derive(Debug, Clone, PartialEq)]
enum Piece {
    /// The segment `a → b` with its outward unit normal.
    Segment {
        a: [f64; 2],
        b: [f64; 2],
        normal: [f64; 2],
    },
    /// The arc of the circle `(centre, radius)` between the angles `from < to` (radians, `to −
    /// from ≤ 2π`); its outward normal (out of `Ω`, into the disk) is `−(x − centre)/radius`.
    Arc {
        centre: [f64; 2],
        radius: f64,
        from: f64,
        to: f64,
    },
}

impl Piece {
    fn length(&self) -> f64 {
        match self {
            Piece::Segment { a, b, .. } => (b[0] - a[0]).hypot(b[1] - a[1]),
            Piece::Arc {
                radius, from, to, ..
            } => radius * (to - from),
        }
    }

    /// The distance from `p` to the piece and the outward normal at the nearest point.
    fn nearest(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        match self {
            Piece::Segment { a, b, normal } => {
                let d = [b[0] - a[0], b[1] - a[1]];
                let t = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1])
                    / (d[0] * d[0] + d[1] * d[1]))
                    .clamp(0.0, 1.0);
                (
                    (a[0] + t * d[0] - p[0]).hypot(a[1] + t * d[1] - p[1]),
                    *normal,
                )
            }
            Piece::Arc {
                centre,
                radius,
                from,
                to,
            } => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let angle = in_arc(dy.atan2(dx), *from, *to)
                    .unwrap_or_else(|| nearest_end(dy.atan2(dx), *from, *to));
                let x = [
                    centre[0] + radius * angle.cos(),
                    centre[1] + radius * angle.sin(),
                ];
                (
                    (x[0] - p[0]).hypot(x[1] - p[1]),
                    [-angle.cos(), -angle.sin()],
                )
            }
        }
    }

    /// The crossings `(t, n)` of `p + t (q − p)`, `t ∈ (after, 1]`, with the piece.
    fn crossings(&self, p: [f64; 2], q: [f64; 2], after: f64, out: &mut Vec<(f64, [f64; 2])>) {
        let d = [q[0] - p[0], q[1] - p[1]];
        match self {
            Piece::Segment { a, b, normal } => {
                let cross = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
                let e = [b[0] - a[0], b[1] - a[1]];
                let denominator = cross(d, e);
                if denominator == 0.0 {
                    return; // parallel: a grazing segment does not cross
                }
                let w = [a[0] - p[0], a[1] - p[1]];
                let (t, s) = (cross(w, e) / denominator, cross(w, d) / denominator);
                if t > after && t <= 1.0 && (0.0..=1.0).contains(&s) {
                    out.push((t, *normal));
                }
            }
            Piece::Arc {
                centre,
                radius,
                from,
                to,
            } => {
                // |p + t d − c|² = r²: a t² + 2 b t + c = 0.
                let offset = [p[0] - centre[0], p[1] - centre[1]];
                let a = d[0] * d[0] + d[1] * d[1];
                let b = d[0] * offset[0] + d[1] * offset[1];
                let c = offset[0] * offset[0] + offset[1] * offset[1] - radius * radius;
                let discriminant = b * b - a * c;
                if a == 0.0 || discriminant < 0.0 {
                    return;
                }
                let root = discriminant.sqrt();
                for t in [(-b - root) / a, (-b + root) / a] {
                    let x = [offset[0] + t * d[0], offset[1] + t * d[1]];
                    if t > after && t <= 1.0 && in_arc(x[1].atan2(x[0]), *from, *to).is_some() {
                        out.push((t, [-x[0] / radius, -x[1] / radius]));
                    }
                }
            }
        }
    }
}

/// `angle` shifted by a multiple of `2π` into `[from, to]`, if it lies on the arc.
fn in_arc(angle: f64, from: f64, to: f64) -> Option<f64> {
    let shifted = from + (angle - from).rem_euclid(2.0 * PI);
    (shifted <= to).then_some(shifted)
}

/// The end of the arc `[from, to]` nearest to `angle` (which is off the arc).
fn nearest_end(angle: f64, from: f64, to: f64) -> f64 {
    let gap = |end: f64| {
        let d = (angle - end).rem_euclid(2.0 * PI);
        d.min(2.0 * PI - d)
    };
    if gap(from) <= gap(to) {
        from
    } else {
        to
    }
}

/// A box with disjoint disks cut out of it (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct PerforatedBox {
    lower: [f64; 2],
    upper: [f64; 2],
    holes: Vec<([f64; 2], f64)>,
    pieces: Vec<Piece>,
}

impl PerforatedBox {
    /// The box `[lower, upper]` without the disks `holes` (`(centre, radius)`), which must be
    /// pairwise disjoint and meet the open box; a disk may cut the box's edges.
    ///
    /// # Errors
    /// [`Error::InvalidBox`] for a bad box; [`Error::InvalidLength`] for a radius that is not
    /// positive and finite; [`Error::Unsupported`] for a non-finite centre, overlapping disks or
    /// a disk outside the box.
    pub fn new(lower: [f64; 2], upper: [f64; 2], holes: Vec<([f64; 2], f64)>) -> Result<Self> {
        if let Some(axis) =
            (0..2).find(|&a| !(lower[a].is_finite() && upper[a].is_finite() && lower[a] < upper[a]))
        {
            return Err(Error::InvalidBox {
                axis,
                lower: lower[axis],
                upper: upper[axis],
            });
        }
        for (k, &(c, r)) in holes.iter().enumerate() {
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::InvalidLength {
                    name: "radius",
                    value: r,
                });
            }
            if !(c[0].is_finite() && c[1].is_finite()) {
                return Err(Error::Unsupported(format!(
                    "hole {k}: the centre must be finite, got {c:?}"
                )));
            }
            let gap = |a: usize| (lower[a] - c[a]).max(c[a] - upper[a]);
            if gap(0).max(0.0).hypot(gap(1).max(0.0)) >= r {
                return Err(Error::Unsupported(format!(
                    "hole {k} (centre {c:?}, radius {r}) does not meet the box"
                )));
            }
            for (j, &(cj, rj)) in holes[..k].iter().enumerate() {
                if (c[0] - cj[0]).hypot(c[1] - cj[1]) < r + rj {
                    return Err(Error::Unsupported(format!(
                        "holes {j} and {k} overlap: the disks of a perforated box must be disjoint"
                    )));
                }
            }
        }
        let mut domain = PerforatedBox {
            lower,
            upper,
            holes,
            pieces: Vec::new(),
        };
        domain.pieces = domain.boundary_pieces();
        let box_area = (upper[0] - lower[0]) * (upper[1] - lower[1]);
        if domain.pieces.is_empty() || domain.area() <= 1e-12 * box_area {
            return Err(Error::Unsupported(
                "the holes cover the whole box: the domain is empty".into(),
            ));
        }
        Ok(domain)
    }

    /// The box edges outside the disks and the circles' arcs inside the box.
    fn boundary_pieces(&self) -> Vec<Piece> {
        let (lo, hi) = (self.lower, self.upper);
        let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
        let normals = [[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]];
        let mut pieces = Vec::new();
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            let e = [b[0] - a[0], b[1] - a[1]];
            // The chords (s₁, s₂) of each disk on a + s e, sorted; disjoint disks give disjoint
            // chords.
            let mut cuts: Vec<(f64, f64)> = self
                .holes
                .iter()
                .filter_map(|&(c, r)| {
                    let w = [a[0] - c[0], a[1] - c[1]];
                    let (qa, qb) = (e[0] * e[0] + e[1] * e[1], e[0] * w[0] + e[1] * w[1]);
                    let discriminant = qb * qb - qa * (w[0] * w[0] + w[1] * w[1] - r * r);
                    (discriminant > 0.0).then(|| {
                        let root = discriminant.sqrt();
                        ((-qb - root) / qa, (-qb + root) / qa)
                    })
                })
                .collect();
            cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
            let mut start = 0.0;
            for (s1, s2) in cuts.into_iter().chain(std::iter::once((1.0, 1.0))) {
                let end = s1.min(1.0);
                if end > start {
                    let at = |s: f64| [a[0] + s * e[0], a[1] + s * e[1]];
                    pieces.push(Piece::Segment {
                        a: at(start),
                        b: at(end),
                        normal: normals[k],
                    });
                }
                start = start.max(s2);
            }
        }
        for &(c, r) in &self.holes {
            let mut angles = vec![0.0, 2.0 * PI];
            for (axis, value) in [(0, lo[0]), (0, hi[0]), (1, lo[1]), (1, hi[1])] {
                let offset = (value - c[axis]) / r;
                if offset.abs() < 1.0 {
                    let base = if axis == 0 {
                        offset.acos()
                    } else {
                        offset.asin()
                    };
                    let mirror = if axis == 0 { -base } else { PI - base };
                    angles.extend([base.rem_euclid(2.0 * PI), mirror.rem_euclid(2.0 * PI)]);
                }
            }
            angles.sort_by(f64::total_cmp);
            for w in angles.windows(2) {
                let middle = 0.5 * (w[0] + w[1]);
                let x = [c[0] + r * middle.cos(), c[1] + r * middle.sin()];
                if w[1] > w[0] && self.in_box(x) {
                    pieces.push(Piece::Arc {
                        centre: c,
                        radius: r,
                        from: w[0],
                        to: w[1],
                    });
                }
            }
        }
        pieces
    }

    fn in_box(&self, p: [f64; 2]) -> bool {
        (0..2).all(|a| self.lower[a] <= p[a] && p[a] <= self.upper[a])
    }

    /// Whether `p` lies in the closed domain.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.in_box(p) && self.holes.iter().all(|&(c, r)| (p[0] - c[0]).hypot(p[1] - c[1]) >= r)
    }

    /// Whether `p` lies inside at a distance more than `margin` from the boundary.
    pub fn contains_with_margin(&self, p: [f64; 2], margin: f64) -> bool {
        (0..2).all(|a| self.lower[a] + margin < p[a] && p[a] < self.upper[a] - margin)
            && self
                .holes
                .iter()
                .all(|&(c, r)| (p[0] - c[0]).hypot(p[1] - c[1]) > r + margin)
    }

    fn nearest(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.pieces
            .iter()
            .map(|piece| piece.nearest(p))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .expect("a non-empty domain has a boundary")
    }

    /// The distance from `p` to the boundary.
    pub fn distance_to_boundary(&self, p: [f64; 2]) -> f64 {
        self.nearest(p).0
    }

    /// The outward unit normal at the boundary point nearest to `p`.
    pub fn outward_normal(&self, p: [f64; 2]) -> [f64; 2] {
        self.nearest(p).1
    }

    /// The first crossing `(t, n)` of `p → q` with the boundary after `after` (`t ≤ 1`), in
    /// closed form on each piece (module doc).
    pub fn first_crossing(&self, p: [f64; 2], q: [f64; 2], after: f64) -> Option<(f64, [f64; 2])> {
        let mut found = Vec::new();
        for piece in &self.pieces {
            piece.crossings(p, q, after, &mut found);
        }
        found.into_iter().min_by(|x, y| x.0.total_cmp(&y.0))
    }

    /// `|Ω|`: the box's area minus that of each disk clipped by the box.
    pub fn area(&self) -> f64 {
        let (lo, hi) = (self.lower, self.upper);
        let box_area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        let removed: f64 = self
            .holes
            .iter()
            .map(|&(c, r)| {
                let (x0, x1, y0, y1) = (lo[0] - c[0], hi[0] - c[0], lo[1] - c[1], hi[1] - c[1]);
                quadrant_area(r, x1, y1) - quadrant_area(r, x0, y1) - quadrant_area(r, x1, y0)
                    + quadrant_area(r, x0, y0)
            })
            .sum();
        box_area - removed
    }

    /// `|∂Ω|`.
    pub fn perimeter(&self) -> f64 {
        self.pieces.iter().map(Piece::length).sum()
    }

    /// The box.
    pub fn bounding_box(&self) -> ([f64; 2], [f64; 2]) {
        (self.lower, self.upper)
    }

    /// About `n` boundary points: midpoints of equal sub-segments of each edge piece and
    /// of equal sub-arcs of each arc, with outward normals and lengths as weights.
    pub fn sample_boundary(&self, n: usize) -> (Vec<[f64; 2]>, Vec<[f64; 2]>, Vec<f64>) {
        let spacing = self.perimeter() / n as f64;
        let (mut points, mut normals, mut weights) = (vec![], vec![], vec![]);
        for piece in &self.pieces {
            let count = ((piece.length() / spacing).round() as usize).max(1);
            for k in 0..count {
                let t = (k as f64 + 0.5) / count as f64;
                match piece {
                    Piece::Segment { a, b, normal } => {
                        points.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                        normals.push(*normal);
                    }
                    Piece::Arc {
                        centre,
                        radius,
                        from,
                        to,
                    } => {
                        let angle = from + t * (to - from);
                        let (cos, sin) = (angle.cos(), angle.sin());
                        points.push([centre[0] + radius * cos, centre[1] + radius * sin]);
                        normals.push([-cos, -sin]);
                    }
                }
                weights.push(piece.length() / count as f64);
            }
        }
        (points, normals, weights)
    }
}

/// The area `F(a, b)` of the disk `B(0, r)` clipped by the quadrant `{x ≤ a, y ≤ b}`:
/// `∫_{−r}^{min(a, r)} (min(b, s) + s)⁺ dx` with `s = (r² − x²)^{1/2}`, in closed form with
/// `∫ s = (x s + r² asin(x/r))/2`. The integrand is `b + s` where `|x| < c = (r² − b²)^{1/2}`
/// and, outside, `2 s` if `b ≥ 0` and `0` if not.
fn quadrant_area(r: f64, a: f64, b: f64) -> f64 {
    let top = a.clamp(-r, r);
    let primitive = |x: f64| 0.5 * (x * (r * r - x * x).max(0.0).sqrt() + r * r * (x / r).asin());
    let half = |u: f64, v: f64| {
        if v > u {
            primitive(v) - primitive(u)
        } else {
            0.0
        }
    };
    if b >= r {
        return 2.0 * half(-r, top);
    }
    if b <= -r {
        return 0.0;
    }
    let c = (r * r - b * b).sqrt();
    let outside = if b >= 0.0 { 2.0 } else { 0.0 };
    let middle = if top > -c {
        b * (top.min(c) + c) + half(-c, top.min(c))
    } else {
        0.0
    };
    outside * (half(-r, top.min(-c)) + half(c, top)) + middle
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quarter_plate() -> PerforatedBox {
        PerforatedBox::new([0.0, 0.0], [1.0, 1.0], vec![([0.0, 0.0], 0.2)]).unwrap()
    }

    #[test]
    fn the_quarter_plate_has_its_exact_measures() {
        let p = quarter_plate();
        assert!((p.area() - (1.0 - PI * 0.04 / 4.0)).abs() < 1e-15);
        assert!((p.perimeter() - (3.6 + PI * 0.1)).abs() < 1e-14);
        assert!(p.contains([0.5, 0.5]) && !p.contains([0.1, 0.1]) && !p.contains([1.1, 0.5]));
        let n = p.outward_normal([0.15, 0.15]);
        let s = 0.5f64.sqrt();
        assert!((n[0] + s).abs() < 1e-14 && (n[1] + s).abs() < 1e-14);
    }

    #[test]
    fn clipped_disk_areas_match_a_fine_grid() {
        // A disk cutting one edge, one cutting a corner, one inside.
        let holes = vec![([0.5, -0.1], 0.3), ([1.05, 1.0], 0.2), ([0.3, 0.6], 0.15)];
        let p = PerforatedBox::new([0.0, 0.0], [1.0, 1.0], holes).unwrap();
        let m = 2000;
        let inside = (0..m * m)
            .filter(|k| {
                let x = [(k % m) as f64 + 0.5, (k / m) as f64 + 0.5];
                p.contains([x[0] / m as f64, x[1] / m as f64])
            })
            .count();
        let grid = inside as f64 / (m * m) as f64;
        assert!((p.area() - grid).abs() < 2e-5, "{} vs {grid}", p.area());
    }

    #[test]
    fn crossings_are_on_the_circle_with_its_normal() {
        let p = quarter_plate();
        let (t, n) = p.first_crossing([0.3, 0.3], [0.0, 0.0], 0.0).unwrap();
        let x = [0.3 * (1.0 - t), 0.3 * (1.0 - t)];
        assert!((x[0].hypot(x[1]) - 0.2).abs() < 1e-15);
        assert!((n[0] + 0.5f64.sqrt()).abs() < 1e-15);
        // Leaving through x = 0 beyond the hole.
        let (t, n) = p.first_crossing([0.1, 0.5], [-0.1, 0.5], 0.0).unwrap();
        assert!((t - 0.5).abs() < 1e-15 && n == [-1.0, 0.0]);
        // A segment inside the hole region below the arc meets nothing after the arc.
        assert!(p.first_crossing([0.05, 0.05], [0.1, 0.05], 0.0).is_none());
    }

    #[test]
    fn the_boundary_sample_satisfies_the_stokes_moments() {
        // Σ w n ≈ 0 and Σ w n ⊗ x ≈ |Ω| I (midpoint rule on the arc: O(spacing²)).
        let p = quarter_plate();
        let (points, normals, weights) = p.sample_boundary(4000);
        let mut flux = [0.0; 2];
        let mut moment = [[0.0; 2]; 2];
        for ((x, n), w) in points.iter().zip(&normals).zip(&weights) {
            for a in 0..2 {
                flux[a] += w * n[a];
                for b in 0..2 {
                    moment[a][b] += w * n[a] * x[b];
                }
            }
        }
        assert!(flux[0].abs() < 1e-6 && flux[1].abs() < 1e-6, "{flux:?}");
        assert!((moment[0][0] - p.area()).abs() < 1e-6 && (moment[1][1] - p.area()).abs() < 1e-6);
        assert!(moment[0][1].abs() < 1e-6);
    }

    #[test]
    fn bad_holes_are_refused() {
        let unit = ([0.0, 0.0], [1.0, 1.0]);
        let make = |holes| PerforatedBox::new(unit.0, unit.1, holes);
        assert!(matches!(
            make(vec![([0.5, 0.5], 0.0)]),
            Err(Error::InvalidLength { .. })
        ));
        assert!(make(vec![([0.3, 0.5], 0.2), ([0.6, 0.5], 0.2)]).is_err());
        assert!(make(vec![([3.0, 0.5], 0.2)]).is_err());
        assert!(make(vec![([0.5, 0.5], 2.0)]).is_err());
    }
}
