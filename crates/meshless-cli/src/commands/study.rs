//! `meshless study CASE.toml`: run the case over `study.sizes`, print the table and the
//! least-squares rates in log–log scale against `h`, write the JSON report and (with `--out`)
//! `convergence.png`.

use super::case::{run, Case, RunReport};
use super::plot::convergence_plot;
use anyhow::{bail, Context, Result};
use clap::Args;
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
}

/// Convergence rates: slopes of log error against log h.
#[derive(Debug, Clone, Serialize)]
pub struct Rates {
    pub l2_cloud: Option<f64>,
    pub l2_mesh: Option<f64>,
    pub h1_cloud: Option<f64>,
}

#[derive(Serialize)]
struct StudyReport {
    runs: Vec<RunReport>,
    rates: Rates,
}

/// Runs `meshless study`.
pub fn run_study(args: &StudyArgs) -> Result<()> {
    let case = Case::read(&args.case)?;
    let sizes = match (&args.sizes, &case.study) {
        (Some(sizes), _) => sizes.clone(),
        (None, Some(study)) => study.sizes.clone(),
        (None, None) => bail!("{}: no [study] table with `sizes`", args.case.display()),
    };
    if sizes.len() < 2 {
        bail!("a study needs at least two cloud sizes");
    }
    let mut runs = Vec::with_capacity(sizes.len());
    for &n in &sizes {
        runs.push(run(&case, n).with_context(|| format!("cloud size {n}"))?.report);
    }
    let h: Vec<f64> = runs.iter().map(|r| r.h).collect();
    let rate =
        |f: fn(&RunReport) -> f64| log_log_slope(&h, &runs.iter().map(f).collect::<Vec<_>>());
    let rates = Rates {
        l2_cloud: rate(|r| r.errors.l2_cloud),
        l2_mesh: rate(|r| r.errors.l2_mesh),
        h1_cloud: rate(|r| r.errors.h1_cloud),
    };
    let report = StudyReport { runs, rates };
    let json = serde_json::to_string_pretty(&report)?;
    if let (Some(dir), true) = (&args.out, case.output.files) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        std::fs::write(dir.join("study.json"), &json)?;
        let title = format!(
            "{:?}, δ = {}",
            case.discretisation.formulation, case.discretisation.stabilisation
        );
        convergence_plot(
            &dir.join("convergence.png"),
            &title,
            &report.runs,
            &report.rates,
        )?;
    }
    if args.json {
        println!("{json}");
    } else {
        println!(
            "{:>9} {:>9} {:>9} {:>11} {:>11} {:>11} {:>10} {:>9}",
            "n_nodes", "h", "n_cells", "l2_cloud", "l2_mesh", "h1_cloud", "solver", "total_s"
        );
        for r in &report.runs {
            println!(
                "{:>9} {:>9.5} {:>9} {:>11.4e} {:>11.4e} {:>11.4e} {:>10} {:>9.3}",
                r.n_nodes,
                r.h,
                r.n_cells,
                r.errors.l2_cloud,
                r.errors.l2_mesh,
                r.errors.h1_cloud,
                r.solver.kind,
                r.timings.total_s
            );
        }
        let show = |r: Option<f64>| r.map_or("-".to_string(), |v| format!("{v:.2}"));
        println!(
            "rates (log error vs log h): l2_cloud {}  l2_mesh {}  h1_cloud {}",
            show(report.rates.l2_cloud),
            show(report.rates.l2_mesh),
            show(report.rates.h1_cloud)
        );
    }
    Ok(())
}
