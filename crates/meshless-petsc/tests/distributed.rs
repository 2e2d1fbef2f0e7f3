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

/// Open MPI 4.1 races on its session directory when two `mpirun`s start at once (`mkdir`
/// of `/tmp/ompi.<host>.<uid>` fails with "File exists" and the run aborts), and the test
/// harness runs tests on several threads: launch one at a time.
static ONE_MPIRUN_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs the test `name` of this binary on `ranks` MPI ranks; panics with the ranks' output
/// unless every rank succeeded.
fn on_ranks(name: &str, ranks: usize) {
    let _launch = ONE_MPIRUN_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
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

/// The peer example `name` (`examples/`) with `n` interior nodes and the solver `kind`
/// (AMG-CG to a residual of 1e-13, so that it meets the direct solution to 1e-10).
fn peer_case(name: &str, n: usize, kind: meshless::solve::SolverKind) -> Setup {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name);
    let mut setup: Setup = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    setup.cloud.n = Some(n);
    setup.solver.kind = Some(kind);
    setup.solver.tolerance = 1e-13;
    setup
}

/// Issue 17, items 2–3: the assembly distributed by cell owner
/// (`meshless_petsc::assembly`) gives the serial library's solution to 1e-10 relative and
/// its error norms, on 1, 2 and 3 ranks, for the 2-D and 3-D peer problems (Dirichlet) and a
/// mixed Dirichlet–Neumann case, with the direct and the AMG-CG solvers.
#[test]
fn the_distributed_assembly_gives_the_serial_solution_on_every_rank_count() {
    use meshless::solve::SolverKind;
    use meshless_petsc::assembly::distributes;
    if child() {
        let session = session();
        let mixed: Setup = toml::from_str(&with_solver(POISSON_2D, "kind = \"direct\"")).unwrap();
        let cases = [
            (
                "peer-2d direct",
                2,
                peer_case("poisson-peer.toml", 1500, SolverKind::Direct),
            ),
            (
                "peer-2d amg",
                2,
                peer_case("poisson-peer.toml", 1500, SolverKind::Amg),
            ),
            (
                "peer-3d direct",
                3,
                peer_case("poisson-peer-3d.toml", 1200, SolverKind::Direct),
            ),
            (
                "peer-3d amg",
                3,
                peer_case("poisson-peer-3d.toml", 1200, SolverKind::Amg),
            ),
            ("mixed-2d direct", 2, mixed),
        ];
        for (label, dimension, setup) in cases {
            assert!(distributes(&setup), "{label}");
            let (serial, distributed, record) = match dimension {
                2 => serial_and_by_pieces::<2>(&session, &setup),
                _ => serial_and_by_pieces::<3>(&session, &setup),
            };
            let difference = relative_difference(&distributed.0, &serial.0);
            assert!(
                difference <= 1e-10,
                "{label} on {} ranks: relative difference {difference:.3e}",
                session.size()
            );
            let (d, s) = (&distributed.1, &serial.1);
            assert_eq!(d.nnz, s.nnz, "{label}: the same pattern");
            assert_eq!((d.n_nodes, d.n_cells), (s.n_nodes, s.n_cells));
            let (de, se) = (d.errors.unwrap(), s.errors.unwrap());
            for (a, b) in [
                (de.l2_cloud, se.l2_cloud),
                (de.l2_mesh, se.l2_mesh),
                (de.h1_cloud, se.h1_cloud),
            ] {
                let (a, b) = (a.unwrap(), b.unwrap());
                assert!((a - b).abs() <= 1e-9 * b, "{label}: error {a} against {b}");
            }
            assert_eq!(record.rows_per_rank.len(), session.size());
            assert_eq!(record.rows_per_rank.iter().sum::<usize>(), d.n_nodes);
            assert_eq!(record.entries_per_rank.iter().sum::<usize>(), d.nnz);
            if session.size() == 1 {
                assert_eq!(record.off_rank_entries_per_rank, [0]);
            } else {
                assert!(record.off_rank_entries_per_rank.iter().all(|&e| e > 0));
            }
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
        return;
    }
    for ranks in [1, 2, 3] {
        on_ranks(
            "the_distributed_assembly_gives_the_serial_solution_on_every_rank_count",
            ranks,
        );
    }
}

type Run = (Vec<f64>, meshless::pde::RunReport);

/// The serial run of `setup` and its run by pieces on the ranks of `session`.
fn serial_and_by_pieces<const D: usize>(
    session: &Session,
    setup: &Setup,
) -> (Run, Run, meshless_petsc::SolveRecord)
where
    meshless::pde::run::Builders: meshless::pde::run::MeshBuilders<D>,
{
    let serial = run::<D>(setup, &Silent).unwrap();
    let (distributed, record) =
        meshless_petsc::assembly::solve_by_pieces::<D>(session, setup, &Silent)
            .unwrap()
            .expect("not pure Neumann");
    (
        (serial.values, serial.report),
        (distributed.values, distributed.report),
        record,
    )
}
