//! The library pipeline without the CLI: a typed set-up run in 2-D and 3-D, the refinement
//! study, and the set-up errors that name their key.

use meshless::hydro::HydroSetup;
use meshless::pde::setup::{DomainSetup, MeshSetup, PoissonSetup};
use meshless::pde::{run, PdeError, Setup};
use meshless::progress::{Progress, Silent};
use meshless::study::convergence;
use meshless::volume::ale::AleSetup;
use std::sync::Mutex;

/// The patch test (Prop. 4.1) through the whole pipeline: an affine field is reproduced to
/// round-off in 2-D (triangles) and 3-D (hexahedra), with a Neumann part.
#[test]
fn a_setup_runs_in_two_and_three_dimensions() {
    let mut square = Setup::new(
        MeshSetup::cells_per_node(2.0),
        PoissonSetup::exact("1 + 2*x - 3*y").with_neumann("y >= 0.5"),
    );
    square.cloud.n = Some(400);
    let solution = run::<2>(&square, &Silent).unwrap();
    let errors = solution.report.errors.unwrap();
    assert!(
        errors.l2_cloud.unwrap() < 1e-10 && errors.l2_mesh.unwrap() < 1e-10,
        "{errors:?}"
    );
    assert_eq!(solution.values.len(), solution.report.n_nodes);
    assert_eq!(solution.reconstruction.len(), solution.report.n_cells);

    let mut cube = Setup::new(
        MeshSetup::cells_per_node(1.0),
        PoissonSetup::exact("1 + x - 2*y + 3*z").with_neumann("z >= 0.5"),
    );
    cube.domain = DomainSetup::new_box(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    cube.cloud.n = Some(600);
    let report = run::<3>(&cube, &Silent).unwrap().report;
    assert_eq!((report.dimension, report.solver.kind), (3, "cg"));
    let errors = report.errors.unwrap();
    assert!(
        errors.l2_cloud.unwrap() < 1e-8 && errors.h1_cloud.unwrap() < 1e-8,
        "{errors:?}"
    );
}

/// A study fits rates from the runs it reports and tells its progress, one step per run.
#[test]
fn a_study_reports_every_run_and_its_progress() {
    let mut setup = Setup::new(
        MeshSetup::cells_per_node(2.0),
        PoissonSetup::exact("sin(2*PI*x) * sin(2*PI*y)"),
    );
    setup.discretisation.stabilisation = 2.0;
    let steps = Mutex::new(Vec::new());
    let progress = |event: Progress<'_>| {
        if let Progress::Step { done, total, .. } = event {
            steps.lock().unwrap().push((done, total));
        }
    };
    let report = convergence::<2>(&setup, Some(&[300, 700, 1500]), None, &progress).unwrap();
    assert_eq!(report.runs.len(), 3);
    assert_eq!(*steps.lock().unwrap(), [(0, 3), (1, 3), (2, 3), (3, 3)]);
    let rate = report.rates.l2_cloud.unwrap();
    assert!(rate > 1.5, "second-order EFG (Fig. 4.5), got h^{rate:.2}");
    let h: Vec<f64> = report.runs.iter().map(|r| r.h).collect();
    let e: Vec<f64> = report
        .runs
        .iter()
        .map(|r| r.errors.unwrap().absolute.l2_cloud)
        .collect();
    assert_eq!(meshless::study::log_log_slope(&h, &e), Some(rate));
}

#[test]
fn runs_refuse_bad_setups_by_key() {
    let mut setup = Setup::new(MeshSetup::cells_per_node(2.0), PoissonSetup::exact("x"));
    setup.smoothing.factor = Some(0.0);
    match run::<2>(&setup, &Silent) {
        Err(PdeError::InvalidSetup { key, .. }) => assert_eq!(key, "smoothing.factor"),
        other => panic!("{other:?}"),
    }
    let setup = Setup::new(MeshSetup::cells_per_node(2.0), PoissonSetup::exact("x"));
    match convergence::<2>(&setup, Some(&[400, 400]), None, &Silent) {
        Err(PdeError::InvalidSetup { key, message }) => {
            assert_eq!(key, "study.sizes");
            assert!(message.contains("400 appears twice"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

/// A set-up on the unit square whose nodes are the CSV `text`, written to a scratch file.
fn with_cloud_file(name: &str, text: &str) -> Setup {
    let dir = std::env::temp_dir().join(format!("meshless-pipeline-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let mut setup = Setup::new(MeshSetup::cells_per_node(2.0), PoissonSetup::exact("x"));
    setup.cloud.file = Some(path);
    setup
}

/// Issue 16, class 7: a solve from a CSV cloud refuses duplicate nodes, as `operators` does.
#[test]
fn a_cloud_file_with_duplicate_nodes_is_refused() {
    let setup = with_cloud_file("duplicate.csv", "x,y\n0.1,0.2\n0.5,0.5\n0.7,0.1\n0.5,0.5\n");
    match run::<2>(&setup, &Silent) {
        Err(PdeError::Data(meshless::Error::DuplicateNode { first, second })) => {
            assert_eq!((first, second), (1, 3))
        }
        other => panic!("{other:?}"),
    }
}

/// Issue 16, class 5: a datum that is NaN somewhere in the domain is named with the point,
/// not reported as a singular matrix or a `null` error.
#[test]
fn non_finite_data_are_named_with_the_point() {
    let mut problem = PoissonSetup::exact("x");
    problem.exact = None;
    problem.source = Some("sqrt(x - 0.5)".into());
    problem.dirichlet_data = Some("0".into());
    let mut setup = Setup::new(MeshSetup::cells_per_node(2.0), problem);
    setup.cloud.n = Some(400);
    match run::<2>(&setup, &Silent) {
        Err(PdeError::NonFiniteDatum {
            datum, position, ..
        }) => {
            assert_eq!(datum, "source");
            assert!(position[0] < 0.5, "{position:?}");
        }
        other => panic!("{other:?}"),
    }
    let mut setup = Setup::new(MeshSetup::cells_per_node(2.0), PoissonSetup::exact("1/y"));
    setup.cloud.n = Some(400);
    let error = run::<2>(&setup, &Silent).unwrap_err();
    assert!(
        matches!(error, PdeError::NonFiniteDatum { .. }),
        "1/y is infinite on y = 0: {error}"
    );
}

/// Issue 16, class 1: a case whose cloud file has a node outside the box names the node.
#[test]
fn a_cloud_file_node_outside_the_domain_is_refused() {
    let setup = with_cloud_file("outside.csv", "x,y\n0.1,0.2\n0.5,1.25\n0.7,0.1\n");
    match run::<2>(&setup, &Silent) {
        Err(PdeError::Data(meshless::Error::NodeOutsideDomain { node, distance, .. })) => {
            assert_eq!(node, 1);
            assert!((distance - 0.25).abs() < 1e-12, "{distance}");
        }
        other => panic!("{other:?}"),
    }
}

/// Issue 16, class 4: a pure Neumann problem (the constant is free) is solved with the zero
/// mean `Σ V_i u_i = 0` and its error measured against the exact solution with the constant
/// fixed the same way: it converges at second order, as the Dirichlet problem does.
#[test]
fn a_pure_neumann_problem_is_solved_with_zero_mean() {
    let exact = "cos(PI*x)*cos(2*PI*y) + x*y + 3";
    let solved = |neumann: &str, n: usize| {
        let mut setup = Setup::new(
            MeshSetup::cells_per_node(2.0),
            PoissonSetup::exact(exact).with_neumann(neumann),
        );
        setup.cloud.n = Some(n);
        setup.discretisation.stabilisation = 2.0;
        run::<2>(&setup, &Silent).unwrap()
    };
    let (coarse, fine) = (solved("x > -1", 900), solved("x > -1", 3600));
    assert!(solved("x < -1", 900).report.mean_constraint.is_none());
    let constraint = coarse.report.mean_constraint.expect("a pure Neumann run says so");
    assert_eq!(constraint.constraint, "zero-mean");
    assert!(constraint.data_defect < 1e-6, "{constraint:?}");
    let mean = |u: &[f64]| u.iter().sum::<f64>() / u.len() as f64;
    assert!(mean(&coarse.values).abs() < 0.05, "a zero-mean solution");
    let exact = coarse.exact.as_ref().unwrap();
    assert!(
        mean(exact).abs() < 0.05,
        "the exact values have their mean removed too"
    );
    let error = |s: &meshless::pde::Solution<2>| s.report.errors.unwrap().l2_cloud.unwrap();
    let rate = (error(&coarse) / error(&fine)).log2();
    assert!(
        error(&fine) < 3e-3 && rate > 1.8,
        "{} → {}",
        error(&coarse),
        error(&fine)
    );
}

/// Issue 16, class 6: no error is divided by a norm of round-off size. A constant exact
/// solution has a zero gradient, so its relative H¹ error is `null` while its relative L² error
/// and every absolute error are reported; an exact solution below the floor everywhere has no
/// relative error at all.
#[test]
fn near_zero_exact_solutions_report_absolute_errors_only() {
    let solved = |exact: &str| {
        let mut setup = Setup::new(MeshSetup::cells_per_node(2.0), PoissonSetup::exact(exact));
        setup.cloud.n = Some(400);
        setup.discretisation.stabilisation = 2.0;
        run::<2>(&setup, &Silent).unwrap().report.errors.unwrap()
    };
    let constant = solved("2");
    assert!(constant.l2_cloud.unwrap() < 1e-10, "{constant:?}");
    assert_eq!(constant.h1_cloud, None, "{constant:?}");
    assert!(constant.absolute.h1_cloud < 1e-9, "{constant:?}");
    let tiny = solved("(x + y)/10^20");
    assert_eq!(
        (tiny.l2_cloud, tiny.l2_mesh, tiny.h1_cloud),
        (None, None, None)
    );
    assert!(tiny.absolute.l2_cloud < 1e-25, "{tiny:?}");
    let json = serde_json::to_value(tiny).unwrap();
    assert!(json["l2_cloud"].is_null() && json["absolute"]["l2_cloud"].is_number());
}

/// Every case file in `examples/` (scripts and the README run them) reads into a valid set-up
/// (an ALE set-up for `[ale]` files).
#[test]
fn every_example_case_file_is_a_valid_setup() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut count = 0;
    for entry in std::fs::read_dir(&examples).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let table: toml::Table = toml::from_str(&text).unwrap();
            // `meshless ale` reads an `[ale]` table, `meshless hydro` a `[hydro]` table; every other
            // command a PDE set-up.
            if let Some(hydro) = table.get("hydro") {
                let setup: HydroSetup = hydro.clone().try_into().unwrap();
                setup.validate().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                count += 1;
                continue;
            }
            if let Some(ale) = table.get("ale") {
                let setup: AleSetup = ale.clone().try_into().unwrap();
                setup.validate().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                count += 1;
                continue;
            }
            let mut setup: Setup =
                toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            setup.resolve_paths(&examples);
            setup.validate().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            count += 1;
        }
    }
    assert!(count >= 8, "{count} examples");
}
