//! `meshless mesh`: build a mesh of a named domain or import a gmsh file, report its size and
//! quality, optionally write it to `.vtu`.

use super::common::{angle_bound, positive};
use anyhow::{bail, Context, Result};
use clap::{ArgGroup, Args};
use meshless::io::vtk::{write_mesh, Field, FieldValues};
use meshless::mesh::delaunay::{triangulate, PlanarDomain, TriangulationParams};
use meshless::mesh::gmsh::GmshMesh;
use meshless::mesh::structured;
use meshless::mesh::Mesh;
use meshless::Point;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `meshless mesh`.
#[derive(Args, Debug)]
#[command(group(ArgGroup::new("source").required(true).args(["domain", "input"])))]
pub struct MeshArgs {
    /// Domain to mesh: unit-square, unit-cube (hexahedra), disk (centre (0.5, 0.5), radius 0.4)
    /// or box:x0,y0,x1,y1.
    #[arg(long)]
    domain: Option<String>,
    /// gmsh .msh 4.1 file to import instead of a named domain.
    #[arg(long)]
    input: Option<PathBuf>,
    /// Target cell size h.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true, value_parser = positive)]
    size: f64,
    /// Smallest triangle angle in degrees for 2-D triangulations (at most 30).
    #[arg(long, default_value_t = 25.0, allow_negative_numbers = true, value_parser = angle_bound)]
    min_angle: f64,
    /// Write the mesh (with cell volume and quality fields) to this .vtu file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print a JSON document instead of a table.
    #[arg(long)]
    json: bool,
}

/// What the command reports (JSON keys are stable).
#[derive(Serialize)]
struct MeshReport {
    source: String,
    dimension: usize,
    cells: usize,
    vertices: usize,
    faces: usize,
    volume: f64,
    boundary_measure: f64,
    min_quality: f64,
}

fn report<const N: usize>(
    source: String,
    mesh: &Mesh<N>,
    out: Option<&PathBuf>,
) -> Result<MeshReport> {
    if let Some(path) = out {
        let volumes: Vec<f64> = (0..mesh.n_cells()).map(|c| mesh.cell_volume(c)).collect();
        let quality: Vec<f64> = (0..mesh.n_cells()).map(|c| mesh.cell_quality(c)).collect();
        let fields = [
            Field {
                name: "volume",
                values: FieldValues::Scalar(&volumes),
            },
            Field {
                name: "quality",
                values: FieldValues::Scalar(&quality),
            },
        ];
        write_mesh(path, mesh, &[], &fields)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(MeshReport {
        source,
        dimension: mesh.dimension(),
        cells: mesh.n_cells(),
        vertices: mesh.vertices().len(),
        faces: mesh.topology().n_faces(),
        volume: mesh.volume(),
        boundary_measure: mesh.boundary_measure(),
        min_quality: mesh.min_quality(),
    })
}

fn parse_box(spec: &str) -> Result<PlanarDomain> {
    let values: Vec<f64> = spec
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .with_context(|| format!("box coordinate `{v}` is not a number"))
        })
        .collect::<Result<_>>()?;
    let [x0, y0, x1, y1] = values[..] else {
        bail!("box:x0,y0,x1,y1 needs four numbers, got {}", values.len());
    };
    if !(x1 > x0 && y1 > y0) {
        bail!("box:{spec}: need x0 < x1 and y0 < y1");
    }
    Ok(PlanarDomain::Box {
        lower: Point::<2>::new(x0, y0),
        upper: Point::<2>::new(x1, y1),
    })
}

fn build(args: &MeshArgs) -> Result<MeshReport> {
    let out = args.out.as_ref();
    // An output that cannot be written is refused before the mesh is built.
    if let Some(path) = out {
        meshless::io::atomic::check_writable_file(path)?;
    }
    if let Some(path) = &args.input {
        let parsed =
            GmshMesh::read(path).with_context(|| format!("importing {}", path.display()))?;
        let source = path.display().to_string();
        return match parsed.dimension() {
            2 => report(source, &parsed.into_mesh::<2>()?, out),
            _ => report(source, &parsed.into_mesh::<3>()?, out),
        };
    }
    let name = args.domain.as_deref().expect("clap requires --domain or --input");
    let params = TriangulationParams::with_size(args.size).with_min_angle(args.min_angle);
    let planar = match name {
        "unit-square" => PlanarDomain::Box { lower: Point::<2>::zeros(), upper: Point::<2>::new(1.0, 1.0) },
        "disk" => PlanarDomain::Disk { centre: Point::<2>::new(0.5, 0.5), radius: 0.4 },
        "unit-cube" => {
            let n = (1.0 / args.size).ceil() as usize;
            if n > 400 {
                bail!("--size {} would give {n}³ hexahedra; use a size of at least 0.0025", args.size);
            }
            let mesh = structured::hexahedra(Point::<3>::zeros(), Point::<3>::new(1.0, 1.0, 1.0), [n, n, n], None)?;
            return report(name.to_string(), &mesh, out);
        }
        other => match other.strip_prefix("box:") {
            Some(spec) => parse_box(spec)?,
            None => bail!("unknown domain `{other}` (expected unit-square, unit-cube, disk or box:x0,y0,x1,y1)"),
        },
    };
    report(name.to_string(), &triangulate(&planar, params)?, out)
}

/// Runs `meshless mesh`.
pub fn run(args: MeshArgs) -> Result<()> {
    let report = build(&args)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("mesh of {} ({}-D)", report.source, report.dimension);
        println!("  {:<18}{:>14}", "cells", report.cells);
        println!("  {:<18}{:>14}", "vertices", report.vertices);
        println!("  {:<18}{:>14}", "faces", report.faces);
        println!("  {:<18}{:>14.9}", "volume", report.volume);
        println!(
            "  {:<18}{:>14.9}",
            "boundary_measure", report.boundary_measure
        );
        println!("  {:<18}{:>14.6}", "min_quality", report.min_quality);
        if let Some(path) = &args.out {
            println!("  written to {}", path.display());
        }
    }
    Ok(())
}
