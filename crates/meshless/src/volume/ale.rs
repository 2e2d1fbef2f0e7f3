//! ALE shifting under a flow (thesis §3.6.2, eq. 3.72, Figs 3.5–3.8): a Cartesian cloud in the
//! unit box is advected by a confined divergence-free cellular flow, reversed half-way, while the
//! shifting term `α ∂V_tot/∂x_i = −α V_i ∇*_i 1` of eq. 3.72 keeps it compatible:
//!
//! `dx_i/dt = ± v(x_i) + (α/Δt) ∂V_tot/∂x_i`, `+` for `t < T/2`, `−` after.
//!
//! `α` is applied as a per-step displacement, the way particle shifting is (Lind et al., whose
//! Fickian shifting eq. 3.72 reinterprets): every step of length `Δt` moves node `i` by
//! `α ∂V_tot/∂x_i` besides the advection, so the shifting rate is `α/Δt · ∂V_tot/∂x_i`
//! **\[INF\]**. Read as a rate, the thesis's `α ∈ [10⁻³, 0.3]` would move a node of a 400-node
//! cloud by less than 1 % of a spacing over the whole run; read per step, they span the range in
//! which the time-averaged error falls as a power of `α` (Fig. 3.7), which is what the thesis
//! shows.
//!
//! With `α = 0` the run is reversible (the cloud comes back, Fig. 3.5 left) and the Stokes error
//! `‖∇*1‖` of the disordered cloud grows like `h⁻¹`; with `α > 0` it sits on a plateau that falls
//! with `α` (Fig. 3.7, `∝ α^-0.65`) and with `h` (Fig. 3.8, `∝ h^0.35`).
//!
//! The thesis does not give the flow, period, step, `h` or integrator; the choices here are the
//! digest's (ch4-boundaries-elasticity-volume.md §(g)): the cellular Taylor–Green field
//! [`taylor_green_cell`] (one turn at the centre takes 2), two motionless confinement layers
//! ([`confinement_layers`]), classical RK4 with `Δt ≤ courant · h / max|v|`, `h = 4 (π n)^{-1/2}`
//! in 2-D, and the Stokes error of the movable nodes sampled at every step and averaged over time.
//! A node that the shifting pushes through a wall is put back on it (counted in
//! [`AleRun::wall_returns`]; the flow itself has no normal component there).

use super::placement::{confinement_layers, stokes_error_of};
use super::sph::SphVolumes;
use crate::cloud::{CloudKind, PointCloud};
use crate::geometry::Domain;
use crate::kernel::Kernel;
use crate::progress::{Progress, ProgressSink};
use crate::study::log_log_slope;
use crate::{Error, Point, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// The cellular Taylor–Green field of the unit box, `v = (sin πx cos πy, −cos πx sin πy)` in
/// 2-D, times `Π_{k≥2} cos πx_k` in higher dimensions (the other components zero).
///
/// It is divergence-free, has no normal component on the walls of `[0, 1]^D`, `max |v| = 1`,
/// and turns the centre once in time 2.
pub fn taylor_green_cell<const D: usize>(x: &Point<D>) -> Point<D> {
    let mut v = Point::<D>::zeros();
    if D < 2 {
        return v;
    }
    let damping: f64 = (2..D).map(|k| (PI * x[k]).cos()).product();
    v[0] = (PI * x[0]).sin() * (PI * x[1]).cos() * damping;
    v[1] = -(PI * x[0]).cos() * (PI * x[1]).sin() * damping;
    v
}

/// The settings of one ALE run or sweep (the `[ale]` table of a case file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AleSetup {
    /// 2 or 3.
    pub dimension: usize,
    /// Node counts of the Cartesian start (`n = m^D`; other counts take the nearest lattice).
    pub sizes: Vec<usize>,
    /// Shifting coefficients `α ≥ 0`.
    pub alphas: Vec<f64>,
    /// Turns of the flow before it is reversed (the run lasts `2 · turns · period`).
    #[serde(default = "default_turns")]
    pub turns: f64,
    /// Time of one turn at the centre (2 for [`taylor_green_cell`]).
    #[serde(default = "default_period")]
    pub period: f64,
    /// `Δt max|v| / h` at most.
    #[serde(default = "default_courant")]
    pub courant: f64,
    /// `h` over the lattice spacing; default `4/√π ≈ 2.26` (`h = 4 (π n)^{-1/2}` in 2-D,
    /// about 16 neighbours).
    #[serde(default = "default_smoothing_ratio")]
    pub smoothing_ratio: f64,
    /// Motionless lattice layers around the box.
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// The SPH kernel of the volumes.
    #[serde(default)]
    pub kernel: Kernel,
}

fn default_turns() -> f64 {
    2.0
}
fn default_period() -> f64 {
    2.0
}
fn default_courant() -> f64 {
    0.1
}
fn default_smoothing_ratio() -> f64 {
    4.0 / PI.sqrt()
}
fn default_layers() -> usize {
    2
}

impl AleSetup {
    /// The settings of the thesis's test (Figs 3.7, 3.8) at the given sizes and coefficients.
    pub fn new(dimension: usize, sizes: Vec<usize>, alphas: Vec<f64>) -> Self {
        AleSetup {
            dimension,
            sizes,
            alphas,
            turns: default_turns(),
            period: default_period(),
            courant: default_courant(),
            smoothing_ratio: default_smoothing_ratio(),
            layers: default_layers(),
            kernel: Kernel::default(),
        }
    }

    /// Checks every value, naming the key.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a bad dimension, an empty or too small size list, a negative
    /// or non-finite `α`, duplicates, or a non-positive time, Courant number or ratio.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &'static str, message: String| Err(Error::InvalidSetting { key, message });
        if !(2..=3).contains(&self.dimension) {
            return bad("dimension", format!("{} is not 2 or 3", self.dimension));
        }
        if self.sizes.is_empty() {
            return bad("sizes", "no node count given".into());
        }
        if let Some(&n) = self.sizes.iter().find(|&&n| n < 4usize.pow(self.dimension as u32)) {
            return bad(
                "sizes",
                format!("{n} nodes is too few (at least 4 per side)"),
            );
        }
        if self.alphas.is_empty() {
            return bad("alphas", "no shifting coefficient given".into());
        }
        if let Some(a) = self.alphas.iter().find(|a| !(a.is_finite() && **a >= 0.0)) {
            return bad("alphas", format!("{a} is not a finite α ≥ 0"));
        }
        if has_duplicates(&self.sizes.iter().map(|&n| n as f64).collect::<Vec<_>>()) {
            return bad("sizes", "a node count appears twice".into());
        }
        if has_duplicates(&self.alphas) {
            return bad("alphas", "a coefficient appears twice".into());
        }
        for (key, value) in [
            ("turns", self.turns),
            ("period", self.period),
            ("courant", self.courant),
            ("smoothing_ratio", self.smoothing_ratio),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return bad(key, format!("{value} is not a positive number"));
            }
        }
        if self.layers == 0 {
            return bad("layers", "at least one confinement layer is needed".into());
        }
        Ok(())
    }
}

fn has_duplicates(values: &[f64]) -> bool {
    values.iter().enumerate().any(|(i, a)| values[..i].contains(a))
}

/// One advected cloud: the history of its Stokes error and its snapshots.
#[derive(Debug, Clone, PartialEq)]
pub struct AleRun<const D: usize> {
    /// Movable nodes.
    pub n: usize,
    /// The shifting coefficient.
    pub alpha: f64,
    /// The smoothing length.
    pub h: f64,
    /// The time step.
    pub dt: f64,
    /// `(t, ‖∇*1‖)` at every step, the start and the end included.
    pub history: Vec<(f64, f64)>,
    /// The time average of the Stokes error (trapezoidal rule over `history`).
    pub time_averaged_stokes: f64,
    /// Largest distance of a node from its start at the end, in lattice spacings (zero for a
    /// perfectly reversible run).
    pub return_distance: f64,
    /// Times a node pushed through a wall was put back on it.
    pub wall_returns: usize,
    /// The movable nodes at the start, at the reversal and at the end (Fig. 3.5).
    pub snapshots: [Vec<Point<D>>; 3],
}

/// What a JSON report says of one run (stable snake_case keys).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AleRunReport {
    /// Movable nodes.
    pub n: usize,
    /// The shifting coefficient.
    pub alpha: f64,
    /// The smoothing length.
    pub h: f64,
    /// Time steps taken.
    pub steps: usize,
    /// Stokes error at the start.
    pub initial_stokes: f64,
    /// Stokes error at the reversal.
    pub mid_stokes: f64,
    /// Stokes error at the end.
    pub final_stokes: f64,
    /// Time average of the Stokes error.
    pub time_averaged_stokes: f64,
    /// Largest distance from the start at the end, in lattice spacings.
    pub return_distance: f64,
    /// Nodes put back on a wall.
    pub wall_returns: usize,
}

impl<const D: usize> AleRun<D> {
    /// The report of this run.
    pub fn report(&self) -> AleRunReport {
        let steps = self.history.len() - 1;
        AleRunReport {
            n: self.n,
            alpha: self.alpha,
            h: self.h,
            steps,
            initial_stokes: self.history[0].1,
            mid_stokes: self.history[steps / 2].1,
            final_stokes: self.history[steps].1,
            time_averaged_stokes: self.time_averaged_stokes,
            return_distance: self.return_distance,
            wall_returns: self.wall_returns,
        }
    }
}

/// Advects a Cartesian cloud of about `n` nodes in `[0, 1]^D` by `velocity` with shifting
/// coefficient `alpha` (eq. 3.72), reversing the flow after `setup.turns` turns; `progress`
/// hears of every step.
///
/// # Errors
/// As [`SphVolumes::total_volume_gradient`]; [`Error::InvalidSetting`] as
/// [`AleSetup::validate`] (the sizes and coefficients of `setup` are not used).
pub fn advect_with_shifting<const D: usize>(
    setup: &AleSetup,
    n: usize,
    alpha: f64,
    velocity: &(dyn Fn(&Point<D>) -> Point<D> + Sync),
    progress: &dyn ProgressSink,
) -> Result<AleRun<D>> {
    AleSetup {
        dimension: D,
        sizes: vec![n],
        alphas: vec![alpha],
        ..setup.clone()
    }
    .validate()?;
    let domain = Domain::<D>::unit_box();
    let start = PointCloud::generate(&domain, CloudKind::Cartesian, n)?.points;
    let n = start.len();
    let spacing = (1.0 / n as f64).powf(1.0 / D as f64);
    let h = setup.smoothing_ratio * spacing;
    let sph = SphVolumes::new(h, setup.kernel)?;
    let layers = confinement_layers(&domain, spacing, setup.layers);

    // max|v| = 1 for the Taylor–Green cell; sample the field for any other.
    let fastest = start
        .iter()
        .map(|x| velocity(x).norm())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let half = setup.turns * setup.period;
    let steps_per_half = (half * fastest / (setup.courant * h)).ceil().max(1.0) as usize;
    let dt = half / steps_per_half as f64;
    let total_steps = 2 * steps_per_half;

    let mut all = start.clone();
    all.extend_from_slice(&layers);
    // The rate of the movable nodes at `points` (movable then layers) and their Stokes error.
    let rate = |points: &[Point<D>], sign: f64| -> Result<(Vec<Point<D>>, f64)> {
        let state = sph.total_volume_gradient(points)?;
        let stokes = stokes_error_of(&state.volumes, &state.gradient, n);
        let rates = points[..n]
            .par_iter()
            .zip(&state.gradient[..n])
            .map(|(x, g)| velocity(x) * sign + g * (alpha / dt))
            .collect();
        Ok((rates, stokes))
    };
    let mut history = Vec::with_capacity(total_steps + 1);
    let mut snapshots: [Vec<Point<D>>; 3] = [start.clone(), Vec::new(), Vec::new()];
    let mut wall_returns = 0;
    let mut stage = all.clone();
    for step in 0..total_steps {
        let sign = if step < steps_per_half { 1.0 } else { -1.0 };
        let (k1, stokes) = rate(&all, sign)?;
        history.push((step as f64 * dt, stokes));
        if step == steps_per_half {
            snapshots[1] = all[..n].to_vec();
        }
        let shifted = |stage: &mut Vec<Point<D>>, k: &[Point<D>], factor: f64| {
            for i in 0..n {
                stage[i] = all[i] + k[i] * factor;
            }
        };
        shifted(&mut stage, &k1, 0.5 * dt);
        let (k2, _) = rate(&stage, sign)?;
        shifted(&mut stage, &k2, 0.5 * dt);
        let (k3, _) = rate(&stage, sign)?;
        shifted(&mut stage, &k3, dt);
        let (k4, _) = rate(&stage, sign)?;
        for i in 0..n {
            all[i] += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (dt / 6.0);
            for c in all[i].iter_mut() {
                if !(0.0..=1.0).contains(c) {
                    *c = c.clamp(0.0, 1.0);
                    wall_returns += 1;
                }
            }
        }
        progress.report(Progress::Step {
            what: "step",
            done: step + 1,
            total: total_steps,
        });
    }
    let (_, stokes) = rate(&all, -1.0)?;
    history.push((total_steps as f64 * dt, stokes));
    snapshots[2] = all[..n].to_vec();
    let time_averaged_stokes = history
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum::<f64>()
        / (total_steps as f64 * dt);
    let return_distance = snapshots[2]
        .iter()
        .zip(&start)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max)
        / spacing;
    Ok(AleRun {
        n,
        alpha,
        h,
        dt,
        history,
        time_averaged_stokes,
        return_distance,
        wall_returns,
        snapshots,
    })
}

/// The sweep of Figs 3.7 and 3.8: every size and coefficient of the setup, with the fitted
/// exponents.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AleStudy {
    /// One report per run, by size then coefficient.
    pub runs: Vec<AleRunReport>,
    /// Slope of the time-averaged Stokes error against `α` (`α > 0`) at the largest size
    /// (Fig. 3.7, thesis −0.65); `None` with fewer than two positive coefficients.
    pub alpha_exponent: Option<f64>,
    /// Slope of the time-averaged Stokes error against `h` for each `α`, keyed by `α` as
    /// written (Fig. 3.8: thesis −1 for `α = 0`, +0.35 for `α > 0`); empty with one size.
    pub h_exponents: BTreeMap<String, f64>,
}

impl AleStudy {
    /// Fits the exponents of these runs.
    pub fn from_runs(runs: Vec<AleRunReport>) -> Self {
        let largest = runs.iter().map(|r| r.n).max().unwrap_or(0);
        let (alphas, errors): (Vec<f64>, Vec<f64>) = runs
            .iter()
            .filter(|r| r.n == largest && r.alpha > 0.0)
            .map(|r| (r.alpha, r.time_averaged_stokes))
            .unzip();
        let alpha_exponent = log_log_slope(&alphas, &errors);
        let mut distinct: Vec<f64> = Vec::new();
        for r in &runs {
            if !distinct.contains(&r.alpha) {
                distinct.push(r.alpha);
            }
        }
        let h_exponents = distinct
            .into_iter()
            .filter_map(|alpha| {
                let (h, e): (Vec<f64>, Vec<f64>) = runs
                    .iter()
                    .filter(|r| r.alpha == alpha)
                    .map(|r| (r.h, r.time_averaged_stokes))
                    .unzip();
                log_log_slope(&h, &e).map(|slope| (format!("{alpha}"), slope))
            })
            .collect();
        AleStudy {
            runs,
            alpha_exponent,
            h_exponents,
        }
    }
}

/// Runs every size and coefficient of `setup` under [`taylor_green_cell`]; `each` receives
/// every finished run (to write its pictures) and `progress` every step.
///
/// # Errors
/// As [`AleSetup::validate`] and [`advect_with_shifting`], and whatever `each` returns.
pub fn ale_study<const D: usize>(
    setup: &AleSetup,
    progress: &dyn ProgressSink,
    mut each: impl FnMut(&AleRun<D>) -> Result<()>,
) -> Result<AleStudy> {
    setup.validate()?;
    if setup.dimension != D {
        return Err(Error::InvalidSetting {
            key: "dimension",
            message: format!("{} given, {D} expected", setup.dimension),
        });
    }
    let mut runs = Vec::new();
    for &n in &setup.sizes {
        for &alpha in &setup.alphas {
            progress.report(Progress::Phase(&format!("n = {n}, α = {alpha}")));
            let run = advect_with_shifting(setup, n, alpha, &taylor_green_cell::<D>, progress)?;
            each(&run)?;
            runs.push(run.report());
        }
    }
    Ok(AleStudy::from_runs(runs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::Silent;

    #[test]
    fn the_cell_flow_is_divergence_free_and_confined() {
        let e = 1e-6;
        for x in [[0.3, 0.7, 0.2], [0.9, 0.1, 0.5], [0.5, 0.5, 0.5]] {
            let p = Point::<3>::from(x);
            let div: f64 = (0..3)
                .map(|a| {
                    let mut plus = p;
                    let mut minus = p;
                    plus[a] += e;
                    minus[a] -= e;
                    (taylor_green_cell(&plus)[a] - taylor_green_cell(&minus)[a]) / (2.0 * e)
                })
                .sum();
            assert!(div.abs() < 1e-8, "div v = {div} at {x:?}");
        }
        for t in [0.1, 0.45, 0.8] {
            for wall in [0.0, 1.0] {
                assert!(taylor_green_cell(&Point::<2>::new(wall, t))[0].abs() < 1e-15);
                assert!(taylor_green_cell(&Point::<2>::new(t, wall))[1].abs() < 1e-15);
            }
        }
    }

    #[test]
    fn bad_settings_name_their_key() {
        let key = |setup: AleSetup| match setup.validate() {
            Err(Error::InvalidSetting { key, .. }) => key,
            other => panic!("{other:?}"),
        };
        assert_eq!(key(AleSetup::new(4, vec![400], vec![0.1])), "dimension");
        assert_eq!(key(AleSetup::new(2, vec![], vec![0.1])), "sizes");
        assert_eq!(key(AleSetup::new(2, vec![9], vec![0.1])), "sizes");
        assert_eq!(key(AleSetup::new(2, vec![400, 400], vec![0.1])), "sizes");
        assert_eq!(key(AleSetup::new(2, vec![400], vec![-0.1])), "alphas");
        assert_eq!(key(AleSetup::new(2, vec![400], vec![f64::NAN])), "alphas");
        let mut setup = AleSetup::new(2, vec![400], vec![0.1]);
        setup.courant = 0.0;
        assert_eq!(key(setup), "courant");
    }

    #[test]
    fn without_shifting_the_reversed_run_comes_back() {
        let mut setup = AleSetup::new(2, vec![100], vec![0.0]);
        setup.turns = 0.5;
        let run = advect_with_shifting(&setup, 100, 0.0, &taylor_green_cell::<2>, &Silent).unwrap();
        assert!(run.return_distance < 1e-6, "{}", run.return_distance);
        assert_eq!(run.wall_returns, 0);
        // The flow disorders the cloud in between.
        let report = run.report();
        assert!(
            report.mid_stokes > 2.0 * report.initial_stokes,
            "{report:?}"
        );
    }
}
