//! `meshless study CASE.toml`: run the case over `study.sizes` (for each δ of
//! `study.stabilisations`), print the table and the
//! least-squares rates in log–log scale against `h`, write the JSON report and (with `--out`)
//! `convergence.png`.

use super::case;
use super::common::{json_report, prepare_out_dir};
use super::plot::{convergence_plot, Curve};
use super::progress::Bar;
use anyhow::{Context, Result};
use clap::Args;
use meshless::pde::ErrorNorms;
use meshless::study::{convergence, Rates, StudyReport};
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
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// A norm's name, its absolute value in a run (the value its rate is fitted to) and its rate.
type Norm = (
    &'static str,
    fn(&ErrorNorms) -> Option<f64>,
    fn(&Rates) -> Option<f64>,
);

/// The plotted curves: the three norms for a single `δ`, the two L² norms of each `δ` otherwise.
fn curves(report: &StudyReport) -> Vec<Curve> {
    let norms: [Norm; 3] = [
        ("L² cloud", |e| Some(e.absolute.l2_cloud), |r| r.l2_cloud),
        ("L² mesh", |e| e.absolute.l2_mesh, |r| r.l2_mesh),
        ("H¹ cloud", |e| Some(e.absolute.h1_cloud), |r| r.h1_cloud),
    ];
    let several = report.series.len() > 1;
    let shown = if several { &norms[..2] } else { &norms[..] };
    report
        .series
        .iter()
        .enumerate()
        .flat_map(|(index, s)| {
            // A study without an exact solution (a stress concentration) has no error curves.
            let of_delta: Vec<ErrorNorms> =
                report.runs_of(s.stabilisation).filter_map(|r| r.errors).collect();
            let h: Vec<f64> = report.runs_of(s.stabilisation).map(|r| r.h).collect();
            shown
                .iter()
                .enumerate()
                // A norm the formulation does not measure (L² mesh without a mesh) is not drawn.
                .filter_map(move |(norm, (name, error, rate))| {
                    if of_delta.is_empty() {
                        return None;
                    }
                    Some(Curve {
                        label: if several {
                            format!("{name}, δ = {}", s.stabilisation)
                        } else {
                            name.to_string()
                        },
                        h: h.clone(),
                        errors: of_delta.iter().map(error).collect::<Option<_>>()?,
                        rate: rate(&s.rates),
                        // One colour per δ (cloud solid, mesh dashed), or one per norm for a
                        // single δ.
                        colour: if several { index } else { norm },
                        dashed: several && norm == 1,
                    })
                })
        })
        .collect()
}

/// Runs `meshless study`.
pub fn run_study(args: &StudyArgs) -> Result<()> {
    let setup = case::read(&args.case)?;
    let out = args.out.as_ref().filter(|_| setup.output.files);
    if let Some(dir) = out {
        prepare_out_dir(dir)?;
    }
    let (sizes, deltas) = (args.sizes.as_deref(), args.stabilisations.as_deref());
    let bar = Bar::new(args.quiet);
    let report = match setup.dimension() {
        2 => convergence::<2>(&setup, sizes, deltas, &bar),
        _ => convergence::<3>(&setup, sizes, deltas, &bar),
    }
    .with_context(|| format!("{}", args.case.display()))?;
    drop(bar);
    let json = json_report(&report, out.map(PathBuf::as_path), "study.json")?;
    if let Some(dir) = out {
        let formulation = setup.discretisation.formulation;
        let title = match report.series.as_slice() {
            [one] => format!("{formulation:?}, δ = {}", one.stabilisation),
            _ => format!("{formulation:?}"),
        };
        // Without an exact solution (a stress concentration study) there is nothing to plot.
        let curves = curves(&report);
        if !curves.is_empty() {
            convergence_plot(&dir.join("convergence.png"), &title, &curves)?;
        }
    }
    if args.json {
        println!("{json}");
        return Ok(());
    }
    println!(
        "{:>6} {:>9} {:>9} {:>9} {:>11} {:>11} {:>11} {:>10} {:>9} {:>9}",
        "δ",
        "n_nodes",
        "h",
        "n_cells",
        "l2_cloud",
        "l2_mesh",
        "h1_cloud",
        "solver",
        "total_s",
        "σ_max/σ"
    );
    let relative = |e: Option<f64>| e.map_or("-".to_string(), |e| format!("{e:.4e}"));
    for r in &report.runs {
        let e = |f: fn(&ErrorNorms) -> Option<f64>| r.errors.as_ref().and_then(f);
        let concentration = r.mechanics.as_ref().and_then(|m| m.stress_concentration);
        println!(
            "{:>6} {:>9} {:>9.5} {:>9} {:>11} {:>11} {:>11} {:>10} {:>9.3} {:>9}",
            r.stabilisation,
            r.n_nodes,
            r.h,
            r.n_cells,
            relative(e(|e| e.l2_cloud)),
            relative(e(|e| e.l2_mesh)),
            relative(e(|e| e.h1_cloud)),
            r.solver.kind,
            r.timings.total_s,
            concentration.map_or("-".to_string(), |c| format!("{c:.4}"))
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
