//! Convergence of the EFG Nitsche formulations of Fig. 4.5 (Gauss MLS 4.20, one-point FMLS
//! 4.21, one-point DMLS 4.22) with the knobs that the case files do not expose: the MLS
//! weight, and the integration mesh either fixed (`--mesh M`, `M × M × 2` triangles, as in
//! Fig. 4.5) or following the cloud (`--cells-per-node R`).
//!
//! Halton cloud of `n` nodes plus a boundary row of `4 √n` nodes, `h = 4 sqrt(|Ω|/(π n_all))`,
//! test (4.10) with Neumann on `y ≥ 1/2`, penalty `γ = c/h`, stabilisation (4.15) `δ V_i/h²`.
//! Prints, per size, the cloud (4.11) and mesh (4.16) L² errors and the mixed Stokes defect
//! (4.25) `max_j |Σ_c A_cj − Σ_F Γ(F) φ_j(x_F)|` relative to `max_j Σ_c |A_cj|`, then the
//! least-squares rates.
//!
//! ```text
//! cargo run --release -p meshless --example efg_rates -- --formulation fmls --delta 10
//!     [--kernel wendland-c2|wendland-c4|cubic-spline] [--mesh 500 | --cells-per-node 6]
//!     [--sizes 900,2500,4900] [--penalty 10] [--flux owner-cell|nodal]
//! ```

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::{Kernel, Weight};
use meshless::mesh::structured;
use meshless::ops::sfem::{CellGradientKind, MeshSampling};
use meshless::pde::{
    assemble, error_norms, Formulation, GalerkinFlux, NitscheParams, PoissonProblem, SineProduct,
};
use meshless::solve::{solve, SolverParams};
use meshless::study::log_log_slope;
use meshless::Point;

enum MeshRule {
    Fixed(usize),
    CellsPerNode(f64),
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut kind = CellGradientKind::OnePointFmls;
    let mut kernel = Kernel::WendlandC2;
    let mut delta = 10.0;
    let mut penalty = 10.0;
    let mut flux = GalerkinFlux::OwnerCell;
    let mut rule = MeshRule::Fixed(250);
    let mut sizes = vec![900, 2500, 4900, 10000];
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = || args.next().ok_or(format!("{arg} needs a value"));
        match arg.as_str() {
            "--formulation" => {
                kind = match value()?.as_str() {
                    "gauss" => CellGradientKind::GaussMls,
                    "fmls" => CellGradientKind::OnePointFmls,
                    "dmls" => CellGradientKind::OnePointDmls,
                    other => return Err(format!("unknown formulation {other}").into()),
                }
            }
            "--kernel" => {
                kernel = match value()?.as_str() {
                    "wendland-c2" => Kernel::WendlandC2,
                    "wendland-c4" => Kernel::WendlandC4,
                    "cubic-spline" => Kernel::CubicSpline,
                    other => return Err(format!("unknown kernel {other}").into()),
                }
            }
            "--delta" => delta = value()?.parse()?,
            "--penalty" => penalty = value()?.parse()?,
            "--flux" => {
                flux = match value()?.as_str() {
                    "owner-cell" => GalerkinFlux::OwnerCell,
                    "nodal" => GalerkinFlux::NodalReconstruction,
                    other => return Err(format!("unknown flux {other}").into()),
                }
            }
            "--mesh" => rule = MeshRule::Fixed(value()?.parse()?),
            "--cells-per-node" => rule = MeshRule::CellsPerNode(value()?.parse()?),
            "--sizes" => {
                sizes = value()?.split(',').map(str::parse).collect::<Result<_, _>>()?;
            }
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let tau = std::f64::consts::TAU;
    let exact = SineProduct {
        wave_numbers: Point::<2>::new(2.0 * tau, 4.0 * tau),
    };
    let problem = PoissonProblem::manufactured(&exact, 1.0, |x: &Point<2>| x.y >= 0.5);
    let domain = Domain::<2>::unit_box();
    let mut params = NitscheParams::new(Formulation::Galerkin(kind)).with_stabilisation(delta);
    params.penalty = penalty;
    params.galerkin_flux = flux;
    println!("{kind:?}, {kernel:?}, δ = {delta}, γ = {penalty}/h, flux {flux:?}");
    println!(
        "{:>8} {:>9} {:>8} {:>10} {:>10} {:>12}",
        "n_nodes", "h", "n_cells", "l2_cloud", "l2_mesh", "stokes_4.25"
    );
    let (mut hs, mut cloud, mut mesh_errors) = (vec![], vec![], vec![]);
    for &n in &sizes {
        let points = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n)?
            .with_boundary_row(&domain, 4 * (n as f64).sqrt() as usize)?
            .points;
        let h = 4.0 * (1.0 / (std::f64::consts::PI * points.len() as f64)).sqrt();
        let m = match rule {
            MeshRule::Fixed(m) => m,
            // m × m × 2 cells, m even so that y = 1/2 lies on faces.
            MeshRule::CellsPerNode(r) => {
                2 * ((r * points.len() as f64 / 2.0).sqrt() / 2.0).ceil() as usize
            }
        };
        let mesh =
            structured::triangles(Point::<2>::zeros(), Point::<2>::new(1.0, 1.0), [m, m], None)?;
        let sampling = MeshSampling::new(&mesh, &points, h, 1, Weight::Regular(kernel))?;
        let system = assemble(&sampling, &points, h, &problem, &params)?;
        let (u, _) = solve(&system.matrix, &system.rhs, &SolverParams::default())?;
        let errors = error_norms(
            &sampling,
            &system.volumes,
            &system.nodal_gradient,
            &points,
            &u,
            &exact,
        );
        let defect = sampling.mixed_stokes_defect(kind);
        println!(
            "{:>8} {:>9.5} {:>8} {:>10.4e} {:>10.4e} {:>12.4e}",
            points.len(),
            h,
            sampling.n_cells(),
            errors.l2_cloud,
            errors.l2_mesh,
            defect
        );
        hs.push(h);
        cloud.push(errors.l2_cloud);
        mesh_errors.push(errors.l2_mesh);
    }
    let show = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.2}"));
    println!(
        "rates: l2_cloud {}  l2_mesh {}",
        show(log_log_slope(&hs, &cloud)),
        show(log_log_slope(&hs, &mesh_errors))
    );
    Ok(())
}
