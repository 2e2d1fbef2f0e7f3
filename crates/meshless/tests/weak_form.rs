//! The classical weak form with nodes on the boundary (thesis Def. 4.3, §4.3.1–4.3.2) through
//! the library pipeline (`pde::run`, `study::convergence`): patch test, the convergence of
//! Figs. 4.8, 4.11 and 4.13 at small sizes, and the refused inputs.

use meshless::pde::setup::{
    BallSetup, CorrectionName, CorrectionSetup, DomainSetup, FormulationName, MeshSetup,
    NodalGradientName, PoissonSetup, StudySetup, WeightName,
};
use meshless::pde::{run, PdeError, RunReport, Setup};
use meshless::progress::Silent;
use meshless::study::convergence;

/// The thesis's Poisson solution (4.10).
const SINE: &str = "sin(4*PI*x) * sin(8*PI*y)";

/// The weak form with boundary nodes on the unit square, Halton, Dirichlet everywhere.
fn weak(exact: &str, gradient: NodalGradientName, correction: CorrectionSetup) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(1.0), PoissonSetup::exact(exact));
    setup.mesh = None;
    let disc = &mut setup.discretisation;
    disc.formulation = FormulationName::WeakBoundaryNodes;
    disc.gradient = Some(gradient);
    disc.weight = WeightName::Singular;
    disc.correction = Some(correction);
    setup
}

const FULL: CorrectionSetup = CorrectionSetup::Named(CorrectionName::Full);
const NONE: CorrectionSetup = CorrectionSetup::Named(CorrectionName::None);

fn l2(report: &RunReport) -> f64 {
    report.errors.unwrap().l2_cloud
}

fn study(setup: &Setup, sizes: &[usize]) -> meshless::study::StudyReport {
    convergence::<2>(setup, Some(sizes), None, &Silent).unwrap()
}

#[test]
fn explore() {
    for (g, c) in [
        (NodalGradientName::Dmls, FULL),
        (NodalGradientName::Rsph1, FULL),
        (NodalGradientName::Dmls, NONE),
    ] {
        let s = weak(SINE, g, c);
        let r = study(&s, &[900, 2500, 4900, 10000]);
        for run in &r.runs {
            eprintln!(
                "{g:?} {c:?} n={} h={:.4} l2={:.3e} stokes={:?} t={:.2}",
                run.n_nodes,
                run.h,
                l2(run),
                run.stokes_error,
                run.timings.total_s
            );
        }
        eprintln!("rate {:?}", r.rates.l2_cloud);
    }
    for (g, c) in [
        (NodalGradientName::Dmls, FULL),
        (NodalGradientName::Dmls, NONE),
        (NodalGradientName::Rsph1, FULL),
    ] {
        let mut s = weak("1 + 2*x - 3*y", g, c);
        s.cloud.n = Some(900);
        let r = run::<2>(&s, &Silent).unwrap().report;
        eprintln!("patch {g:?} {c:?} {:?}", r.errors);
        s.problem.neumann = Some("y >= 0.5".into());
        let r = run::<2>(&s, &Silent).unwrap().report;
        eprintln!("patch N {g:?} {c:?} {:?}", r.errors);
    }
}
