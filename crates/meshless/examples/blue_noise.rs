//! Fig. 3.4 of the thesis: blue-noise node placement by maximising the total SPH volume.
//!
//! `n` Halton nodes in `Ω = [0,1]²` inside two motionless lattice layers move up the gradient
//! of `V_tot` (eq. 3.71) until the Stokes error `‖∇*1‖_{L²(C)}` of the movable nodes falls below
//! each target in turn; the cloud at each target is written as CSV (movable nodes) and `.vtu`
//! (all nodes, with the fields `fixed`, `volume` and `dual_gradient_of_one` = `∇*1`, so that
//! ParaView shows the Fig. 3.4 panels). Wendland C2 kernel,
//! `h = 2.5 (|Ω|/n)^{1/2}`. Runtime: a few seconds for 2500 nodes (`--quick`: 400 nodes).
//!
//! ```text
//! cargo run --release -p meshless --features hand-run --example blue_noise -- [--n 2500] [--targets 1,5e-3]
//!     [--ratio H_OVER_SPACING] [--out-dir DIR] [--quick]
//! ```

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::io::csv;
use meshless::io::vtk::{write_point_cloud, Field, FieldValues};
use meshless::progress::Silent;
use meshless::volume::placement::{
    confinement_layers, optimise_placement, BlueNoiseParams, PlacementParams,
};
use meshless::volume::SphVolumes;
use meshless::Point;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut n = 2500usize;
    let mut targets = vec![1.0, 5e-3];
    let mut out_dir = PathBuf::from(".");
    let mut ratio = BlueNoiseParams::default().smoothing_ratio;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--n" => n = args.next().ok_or("--n needs a value")?.parse()?,
            "--targets" => {
                targets = args
                    .next()
                    .ok_or("--targets needs a list")?
                    .split(',')
                    .map(str::parse)
                    .collect::<Result<_, _>>()?
            }
            "--out-dir" => out_dir = args.next().ok_or("--out-dir needs a path")?.into(),
            "--ratio" => ratio = args.next().ok_or("--ratio needs a value")?.parse()?,
            "--quick" => n = 400,
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let domain = Domain::<2>::unit_box();
    let defaults = BlueNoiseParams::default();
    // The setting of `placement::blue_noise`, kept open here to continue from target to target.
    let spacing = (domain.measure() / n as f64).sqrt();
    let layers = confinement_layers(&domain, spacing, defaults.layers);
    let sph = SphVolumes::new(ratio * spacing, defaults.kernel)?;
    let mut points = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)?.points;
    points.extend_from_slice(&layers);
    std::fs::create_dir_all(&out_dir)?;
    let halton = PointCloud::new(points[..n].to_vec());
    csv::write(&halton, &out_dir.join("blue_noise_initial.csv"))?;
    write_vtu(&sph, &points, n, &out_dir.join("blue_noise_initial.vtu"))?;
    println!(
        "n = {n}, layers = {} nodes, h = {:.5}",
        layers.len(),
        sph.smoothing_length()
    );
    println!("target      iterations  rejected  stokes_initial  stokes_final  V_tot        time_s");
    let mut total_iterations = 0;
    for target in targets {
        let mut params = PlacementParams::default();
        params.stokes_target = target;
        let start = Instant::now();
        let info = optimise_placement(&sph, &mut points, n, &domain, &params, &Silent)?;
        total_iterations += info.iterations;
        println!(
            "{target:<10.1e}  {:>10}  {:>8}  {:>14.4e}  {:>12.4e}  {:.9}  {:.2}",
            total_iterations,
            info.rejected_steps,
            info.stokes_initial,
            info.stokes_final,
            info.total_volume_final,
            start.elapsed().as_secs_f64()
        );
        let cloud = PointCloud::new(points[..n].to_vec());
        println!(
            "            separation {:.5} (Halton {:.5}), fill {:.5} (Halton {:.5})",
            cloud.separation_distance()?,
            halton.separation_distance()?,
            cloud.fill_distance(&domain)?,
            halton.fill_distance(&domain)?
        );
        csv::write(&cloud, &out_dir.join(format!("blue_noise_{target:e}.csv")))?;
        write_vtu(
            &sph,
            &points,
            n,
            &out_dir.join(format!("blue_noise_{target:e}.vtu")),
        )?;
        if !info.converged {
            return Err(format!("target {target} not reached: {info:?}").into());
        }
    }
    Ok(())
}

/// All nodes with `fixed` (1 on the layers), the SPH volume and `∇*_i 1 = −g_i / V_i`.
fn write_vtu(
    sph: &SphVolumes,
    points: &[Point<2>],
    n_movable: usize,
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let state = sph.total_volume_gradient(points)?;
    let fixed: Vec<f64> = (0..points.len())
        .map(|i| f64::from(u8::from(i >= n_movable)))
        .collect();
    let dual: Vec<Point<2>> = state
        .gradient
        .iter()
        .zip(&state.volumes)
        .map(|(g, v)| -g / *v)
        .collect();
    let fields = [
        Field {
            name: "fixed",
            values: FieldValues::Scalar(&fixed),
        },
        Field {
            name: "volume",
            values: FieldValues::Scalar(&state.volumes),
        },
        Field {
            name: "dual_gradient_of_one",
            values: FieldValues::Vector(&dual),
        },
    ];
    write_point_cloud(path, points, &fields)?;
    Ok(())
}
