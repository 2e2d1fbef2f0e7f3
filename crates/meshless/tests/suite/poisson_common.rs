//! The Poisson solve shared by the 2-D and 3-D tests: Neumann on the top half of the unit box
//! (the last coordinate ≥ 1/2, as in Figs 4.2–4.5), Dirichlet below, through the library's
//! assemble-and-solve step ([`solve_sampled`]) with a symmetry check.

use meshless::ops::sfem::MeshSampling;
use meshless::pde::{solve_sampled, ErrorNorms, ExactSolution, NitscheParams, PoissonProblem};
use meshless::progress::Silent;
use meshless::solve::SolverParams;
use meshless::Point;

/// Neumann on the top half, Dirichlet on the bottom half.
pub fn top_half<const D: usize>(x: &Point<D>) -> bool {
    x[D - 1] >= 0.5
}

/// Assembles, checks the symmetry of, and solves the problem whose solution is `exact`.
pub fn solve_case<const D: usize>(
    points: &[Point<D>],
    h: f64,
    sampling: &MeshSampling<D>,
    exact: &dyn ExactSolution<D>,
    params: &NitscheParams,
) -> ErrorNorms {
    let problem = PoissonProblem::manufactured(exact, 1.0, top_half::<D>);
    let solver = SolverParams::default();
    let solved =
        solve_sampled(&problem, sampling, points, h, params, &solver, &Silent).expect("solve");
    assert!(
        solved.system.matrix.is_symmetric(1e-12),
        "the Nitsche matrix is symmetric"
    );
    solved.errors(sampling, points, exact)
}
