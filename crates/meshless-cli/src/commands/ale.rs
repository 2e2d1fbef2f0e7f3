//! `meshless ale CASE.toml`: ALE shifting under a flow (thesis §3.6.2, Figs 3.5–3.8). Every
//! size and shifting coefficient of the `[ale]` table is advected and reversed; the table (or
//! `--json`) gives the time-averaged Stokes errors and their fitted exponents against `α` and
//! `h`. With `--out`, `ale.json`, and per run the Stokes-error history (Fig. 3.6) as CSV and, in
//! 2-D, the cloud at the start, the reversal and the end coloured by starting position
//! (Fig. 3.5).

use super::common::{json_report, prepare_out_dir};
use super::plot::painted_cloud_plot;
use super::progress::Bar;
use anyhow::{Context, Result};
use clap::Args;
use meshless::io::atomic::write_atomically;
use meshless::volume::ale::{ale_study, AleRun, AleSetup, AleStudy};
use plotters::style::RGBColor;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Arguments of `meshless ale`.
#[derive(Args, Debug)]
pub struct AleArgs {
    /// The TOML case file, with an `[ale]` table.
    case: PathBuf,
    /// Print a JSON document instead of a table.
    #[arg(long)]
    json: bool,
    /// Directory for ale.json, the histories and the pictures (created if missing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the node counts (comma-separated).
    #[arg(long, value_delimiter = ',')]
    sizes: Option<Vec<usize>>,
    /// Replace the shifting coefficients α (comma-separated).
    #[arg(long, value_delimiter = ',')]
    alphas: Option<Vec<f64>>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// The case file: one `[ale]` table.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AleCase {
    ale: AleSetup,
}

fn read(path: &Path) -> Result<AleSetup> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let case: AleCase =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    case.ale
        .validate()
        .with_context(|| format!("in {}", path.display()))?;
    Ok(case.ale)
}

/// Writes the history and (in 2-D) the three pictures of one run into `dir`.
fn write_run<const D: usize>(dir: &Path, run: &AleRun<D>) -> Result<()> {
    let stem = format!("ale-n{}-alpha{}", run.n, run.alpha);
    write_atomically(&dir.join(format!("{stem}-history.csv")), |w| {
        writeln!(w, "t,stokes_error")?;
        for (t, e) in &run.history {
            writeln!(w, "{t},{e}")?;
        }
        Ok(())
    })?;
    if D != 2 {
        return Ok(());
    }
    // Colour by starting position, so that a reversible run gives the picture back.
    let colours: Vec<RGBColor> = run.snapshots[0]
        .iter()
        .map(|x| RGBColor((255.0 * x[0]) as u8, (255.0 * x[1]) as u8, 160))
        .collect();
    for (snapshot, name) in run.snapshots.iter().zip(["start", "mid", "end"]) {
        let dots: Vec<_> = snapshot
            .iter()
            .zip(&colours)
            .map(|(x, &c)| ((x[0], x[1]), c))
            .collect();
        painted_cloud_plot(
            &dir.join(format!("{stem}-{name}.png")),
            &dots,
            (0.0, 0.0),
            (1.0, 1.0),
        )?;
    }
    Ok(())
}

fn study<const D: usize>(setup: &AleSetup, out: Option<&Path>, bar: &Bar) -> Result<AleStudy> {
    Ok(ale_study::<D>(setup, bar, |run| {
        if let Some(dir) = out {
            write_run(dir, run).map_err(|e| meshless::Error::Io {
                path: dir.display().to_string(),
                message: format!("{e:#}"),
            })?;
        }
        Ok(())
    })?)
}

/// Runs `meshless ale`.
pub fn run_ale(args: &AleArgs) -> Result<()> {
    let mut setup = read(&args.case)?;
    if let Some(sizes) = &args.sizes {
        setup.sizes.clone_from(sizes);
    }
    if let Some(alphas) = &args.alphas {
        setup.alphas.clone_from(alphas);
    }
    setup.validate().context("on the command line")?;
    if let Some(dir) = &args.out {
        prepare_out_dir(dir)?;
    }
    let bar = Bar::new(args.quiet);
    let report = match setup.dimension {
        2 => study::<2>(&setup, args.out.as_deref(), &bar),
        _ => study::<3>(&setup, args.out.as_deref(), &bar),
    }
    .with_context(|| format!("{}", args.case.display()))?;
    drop(bar);
    let json = json_report(&report, args.out.as_deref(), "ale.json")?;
    if args.json {
        println!("{json}");
        return Ok(());
    }
    println!(
        "{:>7} {:>7} {:>9} {:>6} {:>11} {:>11} {:>11} {:>11} {:>9}",
        "n", "alpha", "h", "steps", "initial", "mid", "final", "averaged", "return"
    );
    for r in &report.runs {
        println!(
            "{:>7} {:>7} {:>9.5} {:>6} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.4e} {:>9.2e}",
            r.n,
            r.alpha,
            r.h,
            r.steps,
            r.initial_stokes,
            r.mid_stokes,
            r.final_stokes,
            r.time_averaged_stokes,
            r.return_distance
        );
    }
    match report.alpha_exponent {
        Some(slope) => println!("time-averaged Stokes error ∝ α^{slope:.2} (thesis −0.65)"),
        None => println!("α exponent: needs two positive α"),
    }
    for (alpha, slope) in &report.h_exponents {
        println!("α = {alpha}: ∝ h^{slope:.2}");
    }
    Ok(())
}
