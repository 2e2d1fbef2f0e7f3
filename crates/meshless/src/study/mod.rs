//! Refinement studies: sweeps of a set-up over cloud sizes and stabilisation coefficients, and
//! least-squares rates in log–log scale.

use crate::pde::run::{run, Builders, MeshBuilders};
use crate::pde::setup::{check_deltas, check_sizes};
use crate::pde::{ErrorNorms, PdeError, PdeResult, RunReport, Setup};
use crate::progress::{Progress, ProgressSink};
use serde::Serialize;

/// Convergence rates: slopes of log error against log h (`None` where no slope can be fitted).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rates {
    pub l2_cloud: Option<f64>,
    pub l2_mesh: Option<f64>,
    pub h1_cloud: Option<f64>,
}

/// The runs of one stabilisation coefficient and their rates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Series {
    pub stabilisation: f64,
    pub rates: Rates,
}

/// A convergence table: every run, the rates of the first `δ` (the only one unless several are
/// swept) and the rates of each `δ` (JSON keys are stable).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyReport {
    pub runs: Vec<RunReport>,
    pub rates: Rates,
    pub series: Vec<Series>,
}

impl StudyReport {
    /// The runs of stabilisation coefficient `delta`.
    pub fn runs_of(&self, delta: f64) -> impl Iterator<Item = &RunReport> {
        self.runs.iter().filter(move |r| r.stabilisation == delta)
    }
}

/// The least-squares rates of `runs` against their support radii, fitted to the absolute errors
/// (defined for every exact solution, and equal to the relative errors' up to the variation of
/// the exact norm's quadrature between runs). Without errors (a study of the plate's stress
/// concentration, which has no exact solution) every rate is `None`.
pub fn fit_rates<'a>(runs: impl IntoIterator<Item = &'a RunReport>) -> Rates {
    let runs: Vec<&RunReport> = runs.into_iter().collect();
    let Some(e) = runs.iter().map(|r| r.errors).collect::<Option<Vec<ErrorNorms>>>() else {
        return Rates {
            l2_cloud: None,
            l2_mesh: None,
            h1_cloud: None,
        };
    };
    let h: Vec<f64> = runs.iter().map(|r| r.h).collect();
    let rate = |f: fn(&ErrorNorms) -> f64| log_log_slope(&h, &e.iter().map(f).collect::<Vec<_>>());
    Rates {
        l2_cloud: rate(|e| e.absolute.l2_cloud),
        l2_mesh: e
            .iter()
            .map(|e| e.absolute.l2_mesh)
            .collect::<Option<Vec<f64>>>()
            .and_then(|v| log_log_slope(&h, &v)),
        h1_cloud: rate(|e| e.absolute.h1_cloud),
    }
}

/// Runs `setup` for every stabilisation coefficient in `deltas` and cloud size in `sizes`
/// (the set-up's `[study]` values when `None`), and fits the rates of each `δ`; each run's
/// report carries its `stress_concentration` and `sif` when the set-up asks for them.
///
/// # Errors
/// [`PdeError::InvalidSetup`] without sizes, an exact solution, with repeated sizes or a bad
/// `δ`; the first failing run's error otherwise.
///
/// # Panics
/// If `setup.dimension() != D`.
pub fn convergence<const D: usize>(
    setup: &Setup,
    sizes: Option<&[usize]>,
    deltas: Option<&[f64]>,
    progress: &dyn ProgressSink,
) -> PdeResult<StudyReport>
where
    Builders: MeshBuilders<D>,
{
    let study = setup.study.as_ref();
    let sizes = sizes.or_else(|| study.map(|s| s.sizes.as_slice())).ok_or_else(|| {
        PdeError::InvalidSetup {
            key: "study".into(),
            message: "no [study] table with `sizes`".into(),
        }
    })?;
    check_sizes(sizes)?;
    let problem = &setup.problem;
    if !problem.has_exact() && !problem.has_stress_concentration() && !problem.has_sif() {
        return Err(PdeError::InvalidSetup {
            key: "problem.exact".into(),
            message: "a convergence study needs an exact solution to measure errors (or, for \
                      elasticity, a `stress_concentration` or `sif` to follow)"
                .into(),
        });
    }
    let default_deltas = [setup.discretisation.stabilisation()];
    let deltas = deltas
        .or_else(|| study.and_then(|s| s.stabilisations.as_deref()))
        .unwrap_or(&default_deltas);
    check_deltas(deltas)?;
    let total = sizes.len() * deltas.len();
    let mut runs = Vec::with_capacity(total);
    let mut series = Vec::with_capacity(deltas.len());
    for &delta in deltas {
        let first = runs.len();
        for &n in sizes {
            progress.report(Progress::Step {
                what: "run",
                done: runs.len(),
                total,
            });
            let mut one = setup.clone();
            one.cloud.n = Some(n);
            one.discretisation.set_stabilisation(delta);
            let solved = run::<D>(&one, progress).map_err(|e| PdeError::StudyRun {
                n,
                stabilisation: delta,
                error: Box::new(e),
            })?;
            runs.push(solved.report);
        }
        series.push(Series {
            stabilisation: delta,
            rates: fit_rates(&runs[first..]),
        });
    }
    progress.report(Progress::Step {
        what: "run",
        done: total,
        total,
    });
    Ok(StudyReport {
        rates: series[0].rates,
        runs,
        series,
    })
}

/// The least-squares slope of `log y` against `log x` (the convergence or growth rate).
///
/// Returns `None` for fewer than two points, non-positive values or identical `x`.
pub fn log_log_slope(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 2 || x.iter().chain(y).any(|&v| !(v > 0.0 && v.is_finite()))
    {
        return None;
    }
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_power_law() {
        let x = [0.1, 0.05, 0.025, 0.0125];
        let y: Vec<f64> = x.iter().map(|h: &f64| 3.0 * h.powf(-0.9)).collect();
        assert!((log_log_slope(&x, &y).unwrap() + 0.9).abs() < 1e-12);
        assert_eq!(log_log_slope(&[1.0], &[1.0]), None);
        assert_eq!(log_log_slope(&[1.0, 2.0], &[0.0, 1.0]), None);
    }
}
