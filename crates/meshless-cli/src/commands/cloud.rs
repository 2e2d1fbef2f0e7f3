//! `meshless cloud`: generate a point cloud, report its quality, write it as CSV.

use super::common::{count, default_boundary_nodes, positive, CloudArgs};
use super::progress::Bar;
use anyhow::{bail, Result};
use clap::Args;
use meshless::geometry::Domain;
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `meshless cloud`.
#[derive(Debug, Args)]
pub struct CloudCommand {
    #[command(flatten)]
    pub cloud: CloudArgs,
    /// Append a row of N evenly spaced boundary nodes (0: automatic size).
    #[arg(long, value_name = "N", value_parser = count)]
    pub boundary_row: Option<usize>,
    /// Blue noise: stop the placement once the Stokes error is at most this.
    #[arg(long, default_value_t = 1.0, value_parser = positive, allow_negative_numbers = true)]
    pub stokes_target: f64,
    /// Write the nodes to this CSV file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a picture of the cloud (2-D only) to this PNG file.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Print a JSON report instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(command: &CloudCommand) -> Result<()> {
    // An output that cannot be written is refused before the cloud is built.
    for path in command.out.iter().chain(&command.png) {
        meshless::io::atomic::check_writable_file(path)?;
    }
    let (spec, dimension) = command.cloud.resolve()?;
    match dimension {
        2 => run_in(command, &spec.domain::<2>()?),
        _ => run_in(command, &spec.domain::<3>()?),
    }
}

fn run_in<const D: usize>(command: &CloudCommand, domain: &Domain<D>) -> Result<()> {
    let (mut cloud, placement) = command.cloud.interior(
        domain,
        command.cloud.n,
        command.stokes_target,
        &Bar::new(command.cloud.quiet),
    )?;
    let n_interior = cloud.n_nodes();
    if let Some(requested) = command.boundary_row {
        let count = if requested == 0 {
            default_boundary_nodes(domain, n_interior)
        } else {
            requested
        };
        cloud = cloud.with_boundary_row(domain, count)?;
    }
    let separation = cloud.separation_distance()?;
    let fill = cloud.fill_distance(domain)?;
    if let Some(path) = &command.out {
        meshless::io::csv::write(&cloud, path)?;
    }
    if let Some(path) = &command.png {
        if D != 2 {
            bail!("--png draws 2-D clouds only");
        }
        let is_boundary: std::collections::HashSet<usize> =
            cloud.boundary.indices.iter().copied().collect();
        let (mut inner, mut outer) = (vec![], vec![]);
        for (k, p) in cloud.points.iter().enumerate() {
            if is_boundary.contains(&k) {
                outer.push((p[0], p[1]))
            } else {
                inner.push((p[0], p[1]))
            }
        }
        let (lower, upper) = domain.bounding_box();
        super::plot::cloud_plot(
            path,
            &inner,
            &outer,
            (lower[0], lower[1]),
            (upper[0], upper[1]),
        )?;
    }
    let mut report = json!({
        "n": cloud.n_nodes(),
        "n_nodes": cloud.n_nodes(),
        "n_boundary": cloud.boundary.indices.len(),
        "dim": D,
        "separation": separation,
        "fill": fill,
        "quasi_uniformity": fill / separation,
        "out": command.out.as_ref().map(|p| p.display().to_string()),
    });
    if let Some(info) = &placement {
        report["iterations"] = json!(info.iterations);
        report["stokes_initial"] = json!(info.stokes_initial);
        report["stokes_final"] = json!(info.stokes_final);
    }
    if command.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("nodes              {}", cloud.n_nodes());
        if let Some(info) = &placement {
            println!(
                "blue noise         Stokes error {:.4e} -> {:.4e} in {} steps",
                info.stokes_initial, info.stokes_final, info.iterations
            );
        }
        println!("  boundary row     {}", cloud.boundary.indices.len());
        println!("separation d_s     {separation:.6e}");
        println!("fill distance d_f  {fill:.6e}");
        println!("d_f / d_s          {:.3}", fill / separation);
        if let Some(path) = &command.out {
            println!("written to         {}", path.display());
        }
    }
    Ok(())
}
