//! `meshless hydro CASE.toml`: Lagrangian hydrodynamics with volume operators (thesis App. G).
//! The `[hydro]` table is run by the library ([`meshless::hydro::run_hydro`]); the table (or
//! `--json`) gives the conservation errors and, for the Taylor–Green vortex, the error of the
//! maximum speed. With `--out`, `hydro.json`, the snapshots `hydro-NNNN.vtu` and their time
//! series `hydro.pvd` for ParaView, and for `flow = "sod"` the density profile of the last
//! snapshot against the exact Riemann solution, `sod-profile.csv` (`x, y, density,
//! exact_density`, sorted by `x`).

use super::common::{json_report, prepare_out_dir};
use super::progress::Bar;
use anyhow::{Context, Result};
use clap::Args;
use meshless::hydro::{run_hydro, Flow, Frame, HydroReport, HydroSetup};
use meshless::io::vtk::{write_point_cloud, write_pvd, Field, FieldValues};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Arguments of `meshless hydro`.
#[derive(Args, Debug)]
pub struct HydroArgs {
    /// The TOML case file, with a `[hydro]` table.
    case: PathBuf,
    /// Print a JSON document instead of a table.
    #[arg(long)]
    json: bool,
    /// Directory for hydro.json, the .vtu snapshots and hydro.pvd (created if missing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the particle count.
    #[arg(long)]
    particles: Option<usize>,
    /// Replace the end time (and drop `steps`).
    #[arg(long)]
    end_time: Option<f64>,
    /// Replace the step count (and drop `end_time`).
    #[arg(long)]
    steps: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// The case file: one `[hydro]` table.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HydroCase {
    hydro: HydroSetup,
}

fn read(path: &Path) -> Result<HydroSetup> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let case: HydroCase =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    case.hydro
        .validate()
        .with_context(|| format!("in {}", path.display()))?;
    Ok(case.hydro)
}

fn write_frame<const D: usize>(dir: &Path, frame: &Frame<'_, D>) -> meshless::Result<String> {
    let name = format!("hydro-{:04}.vtu", frame.index);
    let mut fields = vec![
        Field {
            name: "velocity",
            values: FieldValues::Vector(frame.velocities),
        },
        Field {
            name: "density",
            values: FieldValues::Scalar(frame.densities),
        },
        Field {
            name: "pressure",
            values: FieldValues::Scalar(frame.pressures),
        },
    ];
    if !frame.energies.is_empty() {
        fields.push(Field {
            name: "internal_energy",
            values: FieldValues::Scalar(frame.energies),
        });
    }
    write_point_cloud(dir.join(&name), frame.positions, &fields)?;
    Ok(name)
}

/// `sod-profile.csv`: `x, y, density, exact_density` of every particle of `frame`, by `x`.
fn write_sod_profile<const D: usize>(
    dir: &Path,
    setup: &HydroSetup,
    frame: &Frame<'_, D>,
) -> meshless::Result<()> {
    let mut rows: Vec<(f64, f64, f64, f64)> = frame
        .positions
        .iter()
        .zip(frame.densities)
        .map(|(x, &rho)| {
            let exact = setup.sod_exact(x[0], frame.time).map_or(f64::NAN, |s| s.density);
            (x[0], x[1], rho, exact)
        })
        .collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut text = String::from("x,y,density,exact_density\n");
    for (x, y, rho, exact) in rows {
        text.push_str(&format!("{x},{y},{rho},{exact}\n"));
    }
    let path = dir.join("sod-profile.csv");
    std::fs::write(&path, text).map_err(|e| meshless::Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

fn run<const D: usize>(setup: &HydroSetup, out: Option<&Path>, bar: &Bar) -> Result<HydroReport> {
    let mut series = Vec::new();
    let report = run_hydro::<D>(setup, bar, |frame| {
        if let Some(dir) = out {
            let name = write_frame(dir, frame)?;
            series.push((frame.time, name));
            write_pvd(dir.join("hydro.pvd"), &series)?;
            // The last snapshot is at the end time.
            if setup.flow == Flow::Sod && frame.index + 1 == setup.frames {
                write_sod_profile(dir, setup, frame)?;
            }
        }
        Ok(())
    })?;
    Ok(report)
}

/// Runs `meshless hydro`.
pub fn run_hydro_command(args: &HydroArgs) -> Result<()> {
    let mut setup = read(&args.case)?;
    if let Some(n) = args.particles {
        setup.particles = n;
    }
    if let Some(t) = args.end_time {
        setup.end_time = Some(t);
        setup.steps = None;
    }
    if let Some(s) = args.steps {
        setup.steps = Some(s);
        setup.end_time = None;
    }
    setup.validate().context("on the command line")?;
    if let Some(dir) = &args.out {
        prepare_out_dir(dir)?;
    }
    let bar = Bar::new(args.quiet);
    let report = match setup.dimension {
        2 => run::<2>(&setup, args.out.as_deref(), &bar),
        _ => run::<3>(&setup, args.out.as_deref(), &bar),
    }
    .with_context(|| format!("{}", args.case.display()))?;
    drop(bar);
    let json = json_report(&report, args.out.as_deref(), "hydro.json")?;
    if args.json {
        println!("{json}");
        return Ok(());
    }
    let optional = |x: Option<f64>| x.map_or("—".to_string(), |x| format!("{x:.3e}"));
    println!("particles                {}", report.particles);
    println!("steps                    {}", report.steps);
    println!("end time                 {}", report.end_time);
    println!(
        "seconds                  {:.2} ({:.3} µs per particle-step)",
        report.seconds,
        1e6 * report.seconds_per_particle_step
    );
    println!("momentum error           {:.3e}", report.momentum_error);
    println!(
        "angular momentum error   {}",
        optional(report.angular_momentum_error)
    );
    println!("energy error             {:.3e}", report.energy_error);
    println!("max speed ratio          {:.5}", report.max_speed_ratio);
    if let Some(exact) = report.exact_max_speed_ratio {
        println!("exact max speed ratio    {exact:.5}");
    }
    println!(
        "max speed error          {}",
        optional(report.max_speed_error)
    );
    println!("density variation        {:.3e}", report.density_variation);
    if let Some(e) = report.density_l1_error {
        println!("density L¹ error         {e:.4e}");
    }
    if let Some(e) = report.velocity_l1_error {
        println!("velocity L¹ error        {e:.4e}");
    }
    for c in &report.checkpoints {
        println!(
            "at t = {:<8}         max speed ratio {:.5}, error {} ({} steps)",
            c.time,
            c.max_speed_ratio,
            optional(c.max_speed_error),
            c.steps
        );
    }
    Ok(())
}
