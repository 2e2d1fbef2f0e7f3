//! The stress intensity factor of a crack tip on a symmetry plane of the model (thesis §4.4,
//! the centre-cracked plate of Figs 4.27–4.29): the case file's `[problem.sif]` table, its
//! checks against the domain, and the estimators of [`crate::fracture`] applied to a solved
//! trace or Nitsche elasticity run.
//!
//! The crack lies on the boundary: its face `{x_tip − t e, 0 < t ≤ a}` is a traction-free part
//! of `∂Ω` and the ligament ahead of the tip a normal-constrained one (`constrain = "normal"`),
//! so the model holds the half of the tip's neighbourhood on the side of the inward normal
//! `ν` of `∂Ω` at the tip, and `G_tip = 2 G_model`. The theta annulus of a pair `(r₁, r₂)` is
//! admissible when the closed half-disk `H = {x : |x − x_tip| ≤ r₂, (x − x_tip)·ν ≥ 0}` lies
//! in `Ω̄` — the other half is the mirror image across the symmetry plane; this is checked on
//! a polar grid of `H` (33 radii × 65 angles) to [`Domain::containment_tolerance`].

use super::{PdeError, PdeResult};
use crate::fracture::{
    crack_face_intercepts, effective_modulus, energy_release_rate, CrackFaceSample, SifReport,
    Statistics, ThetaField, THESIS_EXTRAPOLATION_INNER, THESIS_EXTRAPOLATION_OUTER,
    THESIS_THETA_INNER, THESIS_THETA_OUTER,
};
use crate::geometry::Domain;
use crate::Point;
use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

/// `[problem.sif]`: the crack tip, its advance, the half crack length and nominal stress of
/// the normalisation `K/(σ√(πa))`, and the estimators' parameter lists (default: the
/// thesis's, Fig. 4.29).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SifSetup {
    /// The crack tip `x_tip`, on `∂Ω`.
    pub tip: Vec<f64>,
    /// The direction `e` of crack advance, tangent to `∂Ω` at the tip (the crack face lies
    /// behind the tip, along `−e`).
    pub direction: Vec<f64>,
    /// The half crack length `a` (the crack face runs from the tip over `a`).
    pub half_length: f64,
    /// The nominal stress `σ` (the applied traction).
    pub nominal: f64,
    /// The inner radii `r₁` of the theta field (default 0.05, 0.06, …, 0.10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r1: Option<Vec<f64>>,
    /// The outer radii `r₂` (default 0.12, 0.13, …, 0.17).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r2: Option<Vec<f64>>,
    /// The lower bounds `ε₁` of the extrapolation intervals `[ε₁h, ε₂h]` (default 1, 1.2, …,
    /// 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsilon1: Option<Vec<f64>>,
    /// The upper bounds `ε₂` (default 2.4, 2.6, …, 3.4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsilon2: Option<Vec<f64>>,
}

/// A checked `[problem.sif]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CrackTip<const D: usize> {
    /// `x_tip`.
    pub tip: Point<D>,
    /// The unit advance `e`.
    pub direction: Point<D>,
    /// The inward unit normal `ν` of `∂Ω` at the tip: the model's side of the crack.
    pub side: Point<D>,
    /// `a`.
    pub half_length: f64,
    /// `σ`.
    pub nominal: f64,
    /// The theta radii `r₁`.
    pub r1: Vec<f64>,
    /// The theta radii `r₂`.
    pub r2: Vec<f64>,
    /// The extrapolation bounds `ε₁`.
    pub epsilon1: Vec<f64>,
    /// The extrapolation bounds `ε₂`.
    pub epsilon2: Vec<f64>,
}

fn invalid(key: &str, message: impl ToString) -> PdeError {
    PdeError::InvalidSetup {
        key: format!("problem.sif.{key}"),
        message: message.to_string(),
    }
}

/// Checks a parameter list: every value positive and finite, at least one.
fn positive_list(key: &str, values: Option<&Vec<f64>>, default: &[f64]) -> PdeResult<Vec<f64>> {
    let values = values.cloned().unwrap_or_else(|| default.to_vec());
    if values.is_empty() {
        return Err(invalid(key, "give at least one value"));
    }
    if let Some(bad) = values.iter().find(|v| !(**v > 0.0 && v.is_finite())) {
        return Err(invalid(key, format!("must be positive numbers, got {bad}")));
    }
    Ok(values)
}

/// Checks that every `inner` value is below every `outer` one.
fn ordered(inner_key: &str, inner: &[f64], outer_key: &str, outer: &[f64]) -> PdeResult<()> {
    let largest = inner.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let smallest = outer.iter().copied().fold(f64::INFINITY, f64::min);
    if largest >= smallest {
        return Err(invalid(
            inner_key,
            format!(
                "every `{inner_key}` must be below every `{outer_key}`, got {largest} ≥ {smallest}"
            ),
        ));
    }
    Ok(())
}

impl SifSetup {
    /// The table checked against `domain` (module doc): the tip on `∂Ω`, the advance tangent
    /// to it, the crack face on `∂Ω`, positive lengths, `r₁ < r₂` and `ε₁ < ε₂` for every
    /// pair, and the largest theta half-disk in `Ω̄`.
    ///
    /// # Errors
    /// [`PdeError::InvalidSetup`] naming `problem.sif.<key>`: `tip` outside the domain or not
    /// on its boundary, `direction` zero, not tangent or with a crack face that leaves
    /// `∂Ω`, a non-positive `half_length`, a zero `nominal`, a non-positive or unordered
    /// radius (`r1`, `r2`, `epsilon1`, `epsilon2`), and `r2` for a half-disk that leaves
    /// the domain.
    pub fn check<const D: usize>(&self, domain: &Domain<D>) -> PdeResult<CrackTip<D>> {
        let vector = |key: &str, v: &[f64]| {
            if v.len() != D || v.iter().any(|c| !c.is_finite()) {
                return Err(invalid(
                    key,
                    format!("give {D} finite coordinates, got {v:?}"),
                ));
            }
            Ok(Point::<D>::from_column_slice(v))
        };
        let tip = vector("tip", &self.tip)?;
        let direction = vector("direction", &self.direction)?;
        if !(self.half_length > 0.0 && self.half_length.is_finite()) {
            return Err(invalid(
                "half_length",
                format!("must be a positive length, got {}", self.half_length),
            ));
        }
        if !(self.nominal.is_finite() && self.nominal != 0.0) {
            return Err(invalid(
                "nominal",
                format!("must be a finite, non-zero stress, got {}", self.nominal),
            ));
        }
        let r1 = positive_list("r1", self.r1.as_ref(), &THESIS_THETA_INNER)?;
        let r2 = positive_list("r2", self.r2.as_ref(), &THESIS_THETA_OUTER)?;
        ordered("r1", &r1, "r2", &r2)?;
        let epsilon1 = positive_list(
            "epsilon1",
            self.epsilon1.as_ref(),
            &THESIS_EXTRAPOLATION_INNER,
        )?;
        let epsilon2 = positive_list(
            "epsilon2",
            self.epsilon2.as_ref(),
            &THESIS_EXTRAPOLATION_OUTER,
        )?;
        ordered("epsilon1", &epsilon1, "epsilon2", &epsilon2)?;

        let tolerance = domain.containment_tolerance();
        let outside = domain.distance_outside(&tip);
        if outside > tolerance {
            return Err(invalid(
                "tip",
                format!(
                    "{:?} lies outside the domain (distance {outside:.3e})",
                    self.tip
                ),
            ));
        }
        if domain.signed_distance(&tip) < -tolerance {
            return Err(invalid(
                "tip",
                format!(
                    "{:?} lies inside the domain: the crack must lie on a symmetry plane of the \
                     model, its face a traction-free part of the boundary and the tip on it",
                    self.tip
                ),
            ));
        }
        if direction.norm() == 0.0 {
            return Err(invalid("direction", "the crack advance must be non-zero"));
        }
        let direction = direction.normalize();
        let side = -domain.outward_normal(&tip);
        if direction.dot(&side).abs() > 1e-9 {
            return Err(invalid(
                "direction",
                format!(
                    "{:?} is not tangent to the boundary at the tip (inward normal {:?})",
                    self.direction,
                    side.as_slice()
                ),
            ));
        }
        let off_face = (1..=64)
            .map(|k| tip - direction * (self.half_length * k as f64 / 64.0))
            .find(|x| domain.signed_distance(x).abs() > tolerance);
        if let Some(x) = off_face {
            return Err(invalid(
                "direction",
                format!(
                    "the crack face x_tip − t·direction, 0 < t ≤ half_length, must lie on the \
                     boundary (a symmetry plane of the model); {:?} does not",
                    x.as_slice()
                ),
            ));
        }
        let outer = r2.iter().copied().fold(0.0, f64::max);
        let polar = (0..=32).flat_map(|i| (0..=64).map(move |j| (i, j)));
        let leaving = polar
            .map(|(i, j)| {
                let (s, c) = (std::f64::consts::PI * j as f64 / 64.0).sin_cos();
                tip + (direction * c + side * s) * (outer * i as f64 / 32.0)
            })
            .find(|x| domain.distance_outside(x) > tolerance);
        if let Some(x) = leaving {
            return Err(invalid(
                "r2",
                format!(
                    "the theta half-disk of radius {outer} about the tip leaves the domain at \
                     {:?}: take r2 below the distance from the tip to the rest of the boundary",
                    x.as_slice()
                ),
            ));
        }
        Ok(CrackTip {
            tip,
            direction,
            side,
            half_length: self.half_length,
            nominal: self.nominal,
            r1,
            r2,
            epsilon1,
            epsilon2,
        })
    }
}

/// What the estimators need of a solved elasticity run: the quadrature of the theta integral
/// (the interior nodes of the trace formulation, the cells of EFG, the nodes of the nodal
/// form) and the displacement at points of `∂Ω` (the crack-face samples are those on it).
pub struct SolvedField<'a, const D: usize> {
    /// The integration points `x_p` of the theta integral.
    pub points: &'a [Point<D>],
    /// Their weights `V_p`.
    pub volumes: &'a [f64],
    /// `∇u(x_p)`.
    pub gradients: &'a [SMatrix<f64, D, D>],
    /// `σ(x_p)`.
    pub stress: &'a [SMatrix<f64, D, D>],
    /// Points where the displacement is known, among them the boundary points.
    pub samples: &'a [Point<D>],
    /// The displacement at `samples`, `D` values per point.
    pub displacement: &'a [f64],
    /// The support radius `h`.
    pub h: f64,
}

impl<const D: usize> CrackTip<D> {
    /// The four estimators of Fig. 4.29 on `field` for a material of Young's modulus `young`,
    /// Poisson's ratio `poisson` and plane law `plane_strain`, each `K/(σ√(πa))` over its
    /// pairs: theta, `K = sgn(G) (2 Y' |G_model|)^{1/2}` (module doc); extrapolation, the
    /// samples on the crack face (`|(x_b − x_tip)·ν| ≤ 10⁻⁹`, behind the tip) at
    /// `r_b = −(x_b − x_tip)·e` with the opening `|u_b·ν|`.
    ///
    /// # Errors
    /// [`PdeError::Fracture`] if no extrapolation interval holds enough crack-face nodes.
    pub fn estimate(
        &self,
        field: &SolvedField<'_, D>,
        young: f64,
        poisson: f64,
        plane_strain: bool,
    ) -> PdeResult<SifReport> {
        let modulus = effective_modulus(young, poisson, plane_strain);
        let scale = self.nominal * (std::f64::consts::PI * self.half_length).sqrt();
        let mut theta = Vec::with_capacity(self.r1.len() * self.r2.len());
        for &r1 in &self.r1 {
            for &r2 in &self.r2 {
                let shape = ThetaField::new(self.tip, self.direction, r1, r2);
                let g = 2.0
                    * energy_release_rate(
                        field.points,
                        field.volumes,
                        field.gradients,
                        field.stress,
                        &shape,
                    );
                theta.push(g.signum() * (modulus * g.abs()).sqrt() / scale);
            }
        }
        let samples: Vec<CrackFaceSample> = field
            .samples
            .iter()
            .enumerate()
            .filter_map(|(b, x)| {
                let d = x - self.tip;
                let behind = -d.dot(&self.direction);
                (d.dot(&self.side).abs() <= 1e-9 && behind > 0.0).then(|| {
                    let u = Point::<D>::from_column_slice(&field.displacement[D * b..D * b + D]);
                    CrackFaceSample {
                        distance: behind,
                        opening: u.dot(&self.side).abs(),
                    }
                })
            })
            .collect();
        let lls = |order| -> PdeResult<Statistics> {
            let values = crack_face_intercepts(
                &samples,
                modulus,
                field.h,
                &self.epsilon1,
                &self.epsilon2,
                order,
            )?;
            let normalised: Vec<f64> = values.iter().map(|k| k / scale).collect();
            Ok(Statistics::of(&normalised))
        };
        Ok(SifReport {
            theta: Statistics::of(&theta),
            lls0: lls(0)?,
            lls1: lls(1)?,
            lls2: lls(2)?,
        })
    }
}
