//! `meshless study CASE.toml`: run the case over `study.sizes` (for each δ of
//! `study.stabilisations`), print the table and the
//! least-squares rates in log–log scale against `h`, write the JSON report and (with `--out`)
//! `convergence.png`.

use super::case::{run, Case, RunReport};
use super::plot::{convergence_plot, Curve};
use anyhow::{bail, Context, Result};
use clap::Args;
use meshless::pde::ErrorNorms;
use meshless::study::log_log_slope;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `meshless study`.
#[derive(Args, Debug)]
pub struct StudyArgs {
    /// The TOML case file, with a `[study]` table.
    case: PathBuf,
    /// Print a JSON document instead of a table.
    #[arg(long)]
    json: bool,
    /// Directory for convergence.png and study.json (created if missing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the study's cloud sizes (comma-separated).
    #[arg(long, value_delimiter = ',')]
    sizes: Option<Vec<usize>>,
    /// Replace the stabilisation coefficients δ (comma-separated).
    #[arg(long, value_delimiter = ',')]
    stabilisations: Option<Vec<f64>>,
}

/// Convergence rates: slopes of log error against log h.
#[derive(Debug, Clone, Serialize)]
pub struct Rates {
    pub l2_cloud: Option<f64>,
    pub l2_mesh: Option<f64>,
    pub h1_cloud: Option<f64>,
}

/// The runs of one stabilisation coefficient and their rates.
#[derive(Debug, Clone, Serialize)]
struct Series {
    stabilisation: f64,
    rates: Rates,
}

/// The JSON report: every run, the rates of the first `δ` (the only one unless
/// `study.stabilisations` lists several) and the rates of each `δ`.
#[derive(Serialize)]
struct StudyReport {
    runs: Vec<RunReport>,
    rates: Rates,
    series: Vec<Series>,
}

/// The error norms of a study run (a study requires an exact solution).
fn errors(run: &RunReport) -> ErrorNorms {
    run.errors
        .expect("run_study checks that the case has an exact solution")
}

fn fit(runs: &[&RunReport]) -> Rates {
    let h: Vec<f64> = runs.iter().map(|r| r.h).collect();
    let rate = |f: fn(&ErrorNorms) -> f64| {
        log_log_slope(&h, &runs.iter().map(|r| f(&errors(r))).collect::<Vec<_>>())
    };
    Rates {
        l2_cloud: rate(|e| e.l2_cloud),
        l2_mesh: rate(|e| e.l2_mesh),
        h1_cloud: rate(|e| e.h1_cloud),
    }
}

/// A norm's name, its value in a run and its rate.
type Norm = (
    &'static str,
    fn(&ErrorNorms) -> f64,
    fn(&Rates) -> Option<f64>,
);

/// The plotted curves: the three norms for a single `δ`, the two L² norms of each `δ` otherwise.
fn curves(runs: &[RunReport], series: &[Series]) -> Vec<Curve> {
    let norms: [Norm; 3] = [
        ("L² cloud", |e| e.l2_cloud, |r| r.l2_cloud),
        ("L² mesh", |e| e.l2_mesh, |r| r.l2_mesh),
        ("H¹ cloud", |e| e.h1_cloud, |r| r.h1_cloud),
    ];
    let several = series.len() > 1;
    let shown = if several { &norms[..2] } else { &norms[..] };
    series
        .iter()
        .enumerate()
        .flat_map(|(index, s)| {
            let of_delta: Vec<&RunReport> =
                runs.iter().filter(|r| r.stabilisation == s.stabilisation).collect();
            shown
                .iter()
                .enumerate()
                .map(move |(norm, (name, error, rate))| Curve {
                    label: if several {
                        format!("{name}, δ = {}", s.stabilisation)
                    } else {
                        name.to_string()
                    },
                    h: of_delta.iter().map(|r| r.h).collect(),
                    errors: of_delta.iter().map(|r| error(&errors(r))).collect(),
                    rate: rate(&s.rates),
                    // One colour per δ (cloud solid, mesh dashed), or one per norm for a single δ.
                    colour: if several { index } else { norm },
                    dashed: several && norm == 1,
                })
        })
        .collect()
}

/// Runs `meshless study`.
pub fn run_study(args: &StudyArgs) -> Result<()> {
    let case = Case::read(&args.case)?;
    let study = case.study.as_ref();
    let Some(sizes) = args.sizes.clone().or_else(|| study.map(|s| s.sizes.clone())) else {
        bail!("{}: no [study] table with `sizes`", args.case.display());
    };
    if sizes.len() < 2 {
        bail!("a study needs at least two cloud sizes");
    }
    if case.problem.exact.is_none() {
        bail!("a convergence study needs `problem.exact` to measure errors");
    }
    let deltas = args
        .stabilisations
        .clone()
        .or_else(|| study.and_then(|s| s.stabilisations.clone()))
        .unwrap_or_else(|| vec![case.discretisation.stabilisation]);
    if deltas.is_empty() || deltas.iter().any(|d| !(*d >= 0.0 && d.is_finite())) {
        bail!("stabilisation coefficients δ must be non-negative numbers, got {deltas:?}");
    }
    let mut runs = Vec::with_capacity(sizes.len() * deltas.len());
    let mut series = Vec::with_capacity(deltas.len());
    for &delta in &deltas {
        let first = runs.len();
        for &n in &sizes {
            let solution =
                run(&case, n, delta).with_context(|| format!("cloud size {n}, δ = {delta}"))?;
            runs.push(solution.report);
        }
        let of_delta: Vec<&RunReport> = runs[first..].iter().collect();
        series.push(Series {
            stabilisation: delta,
            rates: fit(&of_delta),
        });
    }
    let report = StudyReport {
        rates: series[0].rates.clone(),
        runs,
        series,
    };
    let json = serde_json::to_string_pretty(&report)?;
    if let (Some(dir), true) = (&args.out, case.output.files) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        std::fs::write(dir.join("study.json"), &json)?;
        let title = match deltas.as_slice() {
            [delta] => format!("{:?}, δ = {delta}", case.discretisation.formulation),
            _ => format!("{:?}", case.discretisation.formulation),
        };
        convergence_plot(
            &dir.join("convergence.png"),
            &title,
            &curves(&report.runs, &report.series),
        )?;
    }
    if args.json {
        println!("{json}");
        return Ok(());
    }
    println!(
        "{:>6} {:>9} {:>9} {:>9} {:>11} {:>11} {:>11} {:>10} {:>9}",
        "δ", "n_nodes", "h", "n_cells", "l2_cloud", "l2_mesh", "h1_cloud", "solver", "total_s"
    );
    for r in &report.runs {
        let e = errors(r);
        println!(
            "{:>6} {:>9} {:>9.5} {:>9} {:>11.4e} {:>11.4e} {:>11.4e} {:>10} {:>9.3}",
            r.stabilisation,
            r.n_nodes,
            r.h,
            r.n_cells,
            e.l2_cloud,
            e.l2_mesh,
            e.h1_cloud,
            r.solver.kind,
            r.timings.total_s
        );
    }
    let show = |r: Option<f64>| r.map_or("-".to_string(), |v| format!("{v:.2}"));
    for s in &report.series {
        println!(
            "rates at δ = {} (log error vs log h): l2_cloud {}  l2_mesh {}  h1_cloud {}",
            s.stabilisation,
            show(s.rates.l2_cloud),
            show(s.rates.l2_mesh),
            show(s.rates.h1_cloud)
        );
    }
    Ok(())
}
