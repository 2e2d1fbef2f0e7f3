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
//! cargo run --release -p meshless --features hand-run --example efg_rates -- --formulation fmls --delta 10
//!     [--kernel wendland-c2|wendland-c4|cubic-spline] [--mesh 500 | --cells-per-node 6]
//!     [--sizes 900,2500,4900] [--penalty 10] [--flux owner-cell|nodal]
//! ```

use meshless::kernel::Kernel;
use meshless::ops::sfem::CellGradientKind;
use meshless::pde::run::Discretisation;
use meshless::pde::setup::{FormulationName, MeshSetup, PoissonSetup};
use meshless::pde::{solve_sampled, GalerkinFlux, Setup};
use meshless::progress::Silent;
use meshless::study::log_log_slope;

enum MeshRule {
    Fixed(usize),
    CellsPerNode(f64),
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut formulation = FormulationName::EfgFmls;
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
                formulation = match value()?.as_str() {
                    "gauss" => FormulationName::EfgGauss,
                    "fmls" => FormulationName::EfgFmls,
                    "dmls" => FormulationName::EfgDmls,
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
    // The thesis's test (4.10) on a Halton cloud with a boundary row of 4 √n nodes (the
    // default row) and h = 4 sqrt(|Ω|/(π n_all)) (the default smoothing rule).
    let mesh = match rule {
        MeshRule::Fixed(m) => MeshSetup::grid(&[m, m]),
        MeshRule::CellsPerNode(r) => MeshSetup::cells_per_node(r),
    };
    let problem = PoissonSetup::exact("sin(4*PI*x) * sin(8*PI*y)").with_neumann("y >= 0.5");
    let mut setup = Setup::new(mesh, problem.clone());
    setup.discretisation.formulation = formulation;
    setup.discretisation.kernel = kernel;
    setup.discretisation.stabilisation = delta;
    setup.discretisation.penalty = Some(penalty);
    setup.discretisation.flux = flux;
    let kind = match formulation {
        FormulationName::EfgGauss => CellGradientKind::GaussMls,
        FormulationName::EfgDmls => CellGradientKind::OnePointDmls,
        _ => CellGradientKind::OnePointFmls,
    };
    println!("{kind:?}, {kernel:?}, δ = {delta}, γ = {penalty}/h, flux {flux:?}");
    println!(
        "{:>8} {:>9} {:>8} {:>10} {:>10} {:>12}",
        "n_nodes", "h", "n_cells", "l2_cloud", "l2_mesh", "stokes_4.25"
    );
    let (mut hs, mut cloud, mut mesh_errors) = (vec![], vec![], vec![]);
    for &n in &sizes {
        setup.cloud.n = Some(n);
        setup.validate()?;
        let disc = Discretisation::<2>::build(&setup, &Silent)?;
        let (exact, problem) = problem.parse::<2>()?;
        let exact = exact.expect("the set-up has an exact solution");
        let solved = solve_sampled(
            &problem,
            &disc.sampling,
            &disc.points,
            disc.h,
            &setup.discretisation.nitsche(),
            &setup.solver.params(2),
            &Silent,
        )?;
        let errors = solved.errors(&disc.sampling, &disc.points, exact.as_ref());
        let defect = disc.sampling.mixed_stokes_defect(kind)?;
        println!(
            "{:>8} {:>9.5} {:>8} {:>10.4e} {:>10.4e} {:>12.4e}",
            disc.points.len(),
            disc.h,
            disc.sampling.n_cells(),
            errors.l2_cloud.expect("a non-zero exact solution"),
            errors.l2_mesh.expect("a non-zero exact solution"),
            defect
        );
        hs.push(disc.h);
        cloud.push(errors.l2_cloud.expect("a non-zero exact solution"));
        mesh_errors.push(errors.l2_mesh.expect("a non-zero exact solution"));
    }
    let show = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.2}"));
    println!(
        "rates: l2_cloud {}  l2_mesh {}",
        show(log_log_slope(&hs, &cloud)),
        show(log_log_slope(&hs, &mesh_errors))
    );
    Ok(())
}
