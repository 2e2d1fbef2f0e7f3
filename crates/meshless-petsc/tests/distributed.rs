//! The distributed solver against the serial library, on 1, 2 and 3 MPI ranks
//! (oversubscribed): each test re-runs its own binary under `mpirun -n N` with
//! `MESHLESS_PETSC_CHILD` set, and the child runs the check on every rank.
#![cfg(not(meshless_no_petsc))]

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Kernel;
use meshless::neighbors::NeighborSearch;
use meshless::ops::construction::GradientKind;
use meshless::ops::correction::{CorrectionParams, CorrectionSolver};
use meshless::ops::pipeline::{
    build_operators, build_operators_with, BoundaryRule, Construction, NodalVolumes, OperatorSetup,
};
use meshless::pde::run::{run, run_with};
use meshless::pde::Setup;
use meshless::progress::Silent;
use meshless::smoothing::SmoothingRule;
use meshless::solve::{SolverParams, SystemSolver};
use meshless::sparse::CsrMatrix;
use meshless_petsc::{Error, PetscSolver, Session};
use std::process::Command;

/// Runs the test `name` of this binary on `ranks` MPI ranks; panics with the ranks' output
/// unless every rank succeeded.
fn on_ranks(name: &str, ranks: usize) {
    let output = Command::new("mpirun")
        .args(["--oversubscribe", "-n", &ranks.to_string()])
        .arg(std::env::current_exe().unwrap())
        .args(["--exact", name, "--nocapture", "--test-threads=1"])
        .env("MESHLESS_PETSC_CHILD", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .expect("mpirun (openmpi-bin) on the PATH");
    assert!(
        output.status.success(),
        "{name} on {ranks} ranks failed:\n{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

/// Whether this process is a rank started by [`on_ranks`].
fn child() -> bool {
    std::env::var_os("MESHLESS_PETSC_CHILD").is_some()
}

/// One PETSc session per child process (PETSc starts once per process).
fn session() -> Session {
    Session::initialize(&[]).expect("PETSc starts")
}

fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
    let diff: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let norm: f64 = b.iter().map(|y| y * y).sum();
    (diff / norm).sqrt()
}

/// Each case solved serially by the library and by PETSc on every rank (the corrections of the
/// weak and trace forms too): the same nodal values to `1e-10` relative.
fn compare_cases(cases: &[(&str, usize, &str)]) {
    let session = session();
    for (label, dimension, text) in cases {
        let setup: Setup = toml::from_str(text).unwrap();
        let solver = PetscSolver::new(&session);
        let (serial, distributed) = match dimension {
            2 => (
                run::<2>(&setup, &Silent).unwrap().values,
                run_with::<2>(&setup, &Silent, &solver).unwrap().values,
            ),
            _ => (
                run::<3>(&setup, &Silent).unwrap().values,
                run_with::<3>(&setup, &Silent, &solver).unwrap().values,
            ),
        };
        let difference = relative_difference(&distributed, &serial);
        // The weak and trace forms' corrections are solved first, one solve per component.
        let records = solver.records();
        let corrected = label.starts_with("weak") || label.starts_with("trace");
        assert_eq!(
            records.len() > 1,
            corrected,
            "{label}: {} solves",
            records.len()
        );
        let record = records.last().cloned().unwrap();
        assert_eq!(record.rows_per_rank.len(), session.size());
        assert_eq!(record.rows_per_rank.iter().sum::<usize>(), record.rows);
        assert!(
            difference <= 1e-10,
            "{label} on {} ranks ({}+{}): relative difference {difference:.3e}",
            session.size(),
            record.ksp_type,
            record.pc_type
        );
        if session.rank() == 0 {
            println!(
                "{label}: {} ranks, {}+{}, rows {:?}, difference {difference:.2e}",
                session.size(),
                record.ksp_type,
                record.pc_type,
                record.rows_per_rank
            );
        }
    }
}

const POISSON_2D: &str = r#"
[domain]
box = [0.0, 0.0, 1.0, 1.0]
[cloud]
kind = "halton"
n = 600
[smoothing]
factor = 4.0
[mesh]
builder = "structured"
cells_per_node = 2.5
[discretisation]
formulation = "efg-gauss"
penalty = 10.0
stabilisation = 10.0
[problem]
exact = "sin(2*PI*x) * sin(PI*y)"
neumann = "y >= 0.5"
[solver]
"#;

const POISSON_3D: &str = r#"
[domain]
box = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
[cloud]
kind = "halton"
n = 400
[smoothing]
factor = 4.0
[mesh]
builder = "structured"
cells_per_node = 1.0
[discretisation]
formulation = "efg-gauss"
penalty = 10.0
stabilisation = 10.0
[problem]
exact = "sin(PI*x) * sin(PI*y) * sin(PI*z)"
[solver]
"#;

const ELASTICITY_2D: &str = r#"
[domain]
box = [0.0, 0.0, 1.0, 1.0]
[cloud]
kind = "halton"
n = 500
[smoothing]
factor = 4.0
[mesh]
builder = "structured"
cells_per_node = 2.5
[discretisation]
formulation = "efg-gauss"
penalty = 10.0
stabilisation = 10.0
[problem]
kind = "elasticity"
young = 1.0
poisson = 0.3
plane = "stress"
exact = ["sin(PI*x) * cos(PI*y)", "x*y + sin(2*PI*x) * sin(PI*y)"]
neumann = "y >= 0.5"
[solver]
"#;

const WEAK_2D: &str = r#"
[domain]
box = [0.0, 0.0, 1.0, 1.0]
[cloud]
kind = "halton"
n = 500
[discretisation]
formulation = "weak-boundary-nodes"
gradient = "dmls"
weight = "singular"
correction = "full"
taylor_alpha = 20.0
[problem]
exact = "sin(2*PI*x) * sin(PI*y)"
[solver]
"#;

const TRACE_2D: &str = r#"
[domain]
ball = { center = [0.5, 0.5], radius = 0.4 }
[cloud]
kind = "halton"
n = 600
[discretisation]
formulation = "trace"
gradient = "dmls"
correction = "full"
taylor_alpha = 20.0
[problem]
exact = "sin(2*PI*x) * sin(PI*y)"
[solver]
"#;

fn with_solver(case: &str, solver: &str) -> String {
    format!("{case}{solver}\n")
}

fn all_cases() -> Vec<(String, usize, String)> {
    let direct = "kind = \"direct\"";
    let amg = "kind = \"amg\"\ntolerance = 1e-13";
    vec![
        (
            "poisson-2d direct".into(),
            2,
            with_solver(POISSON_2D, direct),
        ),
        ("poisson-2d amg".into(), 2, with_solver(POISSON_2D, amg)),
        (
            "poisson-3d direct".into(),
            3,
            with_solver(POISSON_3D, direct),
        ),
        ("poisson-3d amg".into(), 3, with_solver(POISSON_3D, amg)),
        (
            "elasticity-2d direct".into(),
            2,
            with_solver(ELASTICITY_2D, direct),
        ),
        (
            "elasticity-2d amg".into(),
            2,
            with_solver(ELASTICITY_2D, amg),
        ),
        ("weak-2d direct".into(), 2, with_solver(WEAK_2D, direct)),
        ("trace-2d direct".into(), 2, with_solver(TRACE_2D, direct)),
    ]
}

#[test]
fn every_rank_count_gives_the_serial_solution() {
    if child() {
        let cases = all_cases();
        let borrowed: Vec<(&str, usize, &str)> =
            cases.iter().map(|(l, d, t)| (l.as_str(), *d, t.as_str())).collect();
        compare_cases(&borrowed);
        return;
    }
    for ranks in [1, 2, 3] {
        on_ranks("every_rank_count_gives_the_serial_solution", ranks);
    }
}

/// The operator set-up of the correction cases: singular-weight DMLS on Halton nodes with a
/// boundary row, fully corrected by `solver` (Chiu's gradient, Prop. 2.5).
fn correction_setup(solver: CorrectionSolver) -> OperatorSetup {
    let mut params = CorrectionParams::default().with_solver(solver);
    params.tolerance = 1e-12;
    OperatorSetup {
        construction: Construction::Gradient(GradientKind::Dmls {
            order: 1,
            singular: true,
        }),
        kernel: Kernel::WendlandC2,
        volumes: NodalVolumes::Uniform,
        boundary: BoundaryRule::Row {
            nodes: None,
            project: false,
        },
        smoothing: SmoothingRule::Spacing(2.6),
        search: NeighborSearch::CellList,
        correction: Some(params),
    }
}

/// The gradient corrected serially and with PETSc on every rank: the largest entry difference
/// relative to the largest entry, and the PETSc method.
fn compare_correction<const D: usize>(
    session: &Session,
    solver: CorrectionSolver,
    n: usize,
) -> (f64, String) {
    let setup = correction_setup(solver);
    let domain = Domain::<D>::unit_box();
    let cloud = || PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, n).unwrap();
    let (_, serial, _) = build_operators(&setup, cloud(), &domain).unwrap();
    let petsc = PetscSolver::new(session);
    let (_, distributed, report) = build_operators_with(&setup, cloud(), &domain, &petsc).unwrap();
    assert!(report.stokes_error <= 1e-9, "{D}-D {solver:?}: {report:?}");
    let scale = serial.gradient.values().iter().map(|v| v.norm()).fold(0.0, f64::max);
    let difference = serial
        .gradient
        .values()
        .iter()
        .zip(distributed.gradient.values())
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max)
        / scale;
    let records = petsc.records();
    assert_eq!(
        records.len() % D,
        0,
        "one PETSc solve per component and refinement"
    );
    let method = format!("{}+{}", records[0].ksp_type, records[0].pc_type);
    (difference, method)
}

#[test]
fn the_correction_on_every_rank_count_is_the_serial_correction() {
    if child() {
        let session = session();
        for solver in [CorrectionSolver::Direct, CorrectionSolver::Multigrid] {
            for (dimension, (difference, method)) in [
                (2, compare_correction::<2>(&session, solver, 700)),
                (3, compare_correction::<3>(&session, solver, 500)),
            ] {
                assert!(
                    difference <= 1e-9,
                    "{dimension}-D {solver:?} on {} ranks ({method}): differs by {difference:.3e}",
                    session.size()
                );
                if session.rank() == 0 {
                    println!(
                        "correction {dimension}-D {solver:?}: {} ranks, {method}, difference {difference:.2e}",
                        session.size()
                    );
                }
            }
        }
        return;
    }
    for ranks in [1, 2, 3] {
        on_ranks(
            "the_correction_on_every_rank_count_is_the_serial_correction",
            ranks,
        );
    }
}

#[test]
fn a_rank_without_rows_is_an_error_on_every_rank() {
    if child() {
        let session = session();
        let k = CsrMatrix::diagonal(&[1.0, 2.0]);
        let result = PetscSolver::new(&session).solve(
            &k,
            &[1.0, 1.0],
            &SolverParams::default(),
            &[vec![1.0; 2]],
        );
        let message = result.unwrap_err().to_string();
        assert!(message.contains("would own no unknowns"), "{message}");
        return;
    }
    on_ranks("a_rank_without_rows_is_an_error_on_every_rank", 3);
}

#[test]
fn a_divergent_krylov_solve_is_an_error_naming_petsc_reason() {
    if child() {
        // One CG iteration cannot solve a 1-D Laplacian of 50 unknowns.
        let session = session();
        let n = 50;
        let rows = (0..n)
            .map(|i| {
                let mut row = vec![(i as u32, 2.0)];
                if i > 0 {
                    row.insert(0, (i as u32 - 1, -1.0));
                }
                if i + 1 < n {
                    row.push((i as u32 + 1, -1.0));
                }
                row
            })
            .collect();
        let k = CsrMatrix::from_rows(n, rows);
        let mut params = SolverParams::with_kind(meshless::solve::SolverKind::Cg);
        params.max_iterations = 1;
        let result = PetscSolver::new(&session).solve(&k, &vec![1.0; n], &params, &[]);
        let message = result.unwrap_err().to_string();
        assert!(message.contains("DIVERGED_ITS"), "{message}");
        return;
    }
    on_ranks(
        "a_divergent_krylov_solve_is_an_error_naming_petsc_reason",
        2,
    );
}

#[test]
fn the_error_type_says_how_to_get_petsc() {
    let message = Error::NotInstalled.to_string();
    assert!(message.contains("libpetsc-real-dev"), "{message}");
}
