//! `mpirun -n N meshless solve CASE --petsc` end to end (a build with the `petsc` feature:
//! `cargo test --release -p meshless-cli --features petsc --test petsc`): the distributed
//! report equals the serial one, the pieces and their `.pvtu` index are written, and PETSc's
//! refusals reach the user once, from rank 0.
#![cfg(feature = "petsc")]

mod common;

use common::json;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("meshless-petsc-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn case() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/poisson-square.toml");
    path.to_str().unwrap().to_string()
}

/// Open MPI 4.1 races on its session directory when two `mpirun`s start at once (`mkdir`
/// of `/tmp/ompi.<host>.<uid>` fails with "File exists" and the run aborts), and the test
/// harness runs tests on several threads: launch one at a time.
static ONE_MPIRUN_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// `mpirun -n ranks meshless args`.
fn mpirun(ranks: usize, args: &[&str]) -> Output {
    let _launch = ONE_MPIRUN_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    Command::new("mpirun")
        .args(["--oversubscribe", "-n", &ranks.to_string()])
        .arg(env!("CARGO_BIN_EXE_meshless"))
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .expect("mpirun (openmpi-bin) on the PATH")
}

fn error_of(key: &str, report: &Value) -> f64 {
    report["errors"][key].as_f64().unwrap()
}

#[test]
fn two_ranks_report_the_serial_errors_and_write_pieces_with_an_index() {
    let out = scratch("pieces");
    let case = case();
    let serial = json(&["solve", &case, "--n", "1500", "--json", "--quiet"]);
    let mut args: Vec<&str> = vec!["solve", &case, "--n", "1500", "--json", "--quiet"];
    args.extend(["--petsc", "--out", out.to_str().unwrap()]);
    let run = mpirun(2, &args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: Value = serde_json::from_slice(&run.stdout).expect("one JSON report, from rank 0");
    assert_eq!(report["solver"]["kind"], "petsc");
    assert_eq!(report["petsc"]["ranks"], 2);
    assert_eq!(report["petsc"]["assembly"], "distributed");
    assert_eq!(report["nnz"], serial["nnz"]);
    let solve = &report["petsc"]["solves"][0];
    assert_eq!(solve["ksp_type"], "preonly");
    assert_eq!(solve["pc_type"], "cholesky");
    let rows: Vec<u64> = solve["rows_per_rank"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_u64().unwrap())
        .collect();
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|&r| r > 0));
    let n_nodes = report["n_nodes"].as_u64().unwrap();
    assert_eq!(rows.iter().sum::<u64>(), n_nodes);
    assert_eq!(report["n_nodes"], serial["n_nodes"]);
    for key in ["l2_cloud", "l2_mesh", "h1_cloud"] {
        let (a, b) = (error_of(key, &report), error_of(key, &serial));
        assert!((a - b).abs() <= 1e-10 * b, "{key}: {a} against {b}");
    }
    assert_eq!(
        report["petsc"]["seconds_per_rank"].as_array().unwrap().len(),
        2
    );
    assert!(report["petsc"]["peak_memory_per_rank"][1].as_u64().unwrap() > 0);
    let index = std::fs::read_to_string(out.join("solution.pvtu")).unwrap();
    assert!(
        index.contains("<Piece Source=\"solution-0.vtu\"/>"),
        "{index}"
    );
    assert!(
        index.contains("<Piece Source=\"solution-1.vtu\"/>"),
        "{index}"
    );
    for name in ["solution", "exact", "error"] {
        assert!(index.contains(&format!("Name=\"{name}\"")), "{index}");
    }
    let points: usize = (0..2)
        .map(|r| {
            let piece = out.join(format!("solution-{r}.vtu"));
            let summary = meshless::io::vtk::read_summary(piece).unwrap();
            assert_eq!(summary.point_fields, ["solution", "exact", "error"]);
            summary.n_points
        })
        .sum();
    assert_eq!(points as u64, n_nodes);
}

/// The run fails with one `error:` line (rank 0's) naming `needle`.
fn refused_once(args: &[&str], needle: &str) {
    let run = mpirun(2, args);
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(errors[0].contains(needle), "{stderr}");
}

#[test]
fn an_option_petsc_rejects_or_never_reads_is_one_error_from_rank_0() {
    let case = case();
    let base = ["solve", &case, "--n", "800", "--quiet", "--petsc", "--"];
    let with = |extra: &[&'static str]| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(extra);
        args
    };
    refused_once(&with(&["-ksp_type", "nonsense"]), "KSP type nonsense");
    refused_once(&with(&["-ksp_rtoll", "1e-3"]), "-ksp_rtoll");
}

#[test]
fn petsc_options_choose_the_solver_and_a_failing_case_fails_on_every_rank() {
    let case = case();
    let run = mpirun(
        3,
        &[
            "solve",
            &case,
            "--n",
            "800",
            "--quiet",
            "--json",
            "--petsc",
            "--",
            "-ksp_type",
            "gmres",
            "-pc_type",
            "bjacobi",
            "-ksp_rtol",
            "1e-12",
        ],
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["petsc"]["solves"][0]["ksp_type"], "gmres");
    assert_eq!(report["petsc"]["solves"][0]["pc_type"], "bjacobi");
    assert!(report["solver"]["iterations"].as_u64().unwrap() > 1);
    // A case the pipeline refuses (an empty cloud) fails alike on every rank: one message.
    refused_once(
        &["solve", &case, "--n", "0", "--quiet", "--petsc"],
        "at least one node",
    );
}

/// `meshless operators --correct --petsc`: the correction system on PETSc gives the serial
/// corrected operators (the same Stokes error before, compatible and consistent after), with
/// one PETSc solve per component, and PETSc options choose the method.
#[test]
fn two_ranks_correct_the_operators_as_the_serial_run_does() {
    let base = [
        "operators",
        "--n",
        "1500",
        "--gradient",
        "dmls",
        "--weight",
        "singular",
        "--correct",
        "--json",
        "--quiet",
    ];
    let serial = json(&base);
    let mut args = base.to_vec();
    args.push("--petsc");
    let run = mpirun(2, &args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: Value = serde_json::from_slice(&run.stdout).expect("one JSON report, from rank 0");
    assert_eq!(report["petsc"]["ranks"], 2);
    let solves = report["petsc"]["solves"].as_array().unwrap();
    assert_eq!(solves.len(), 2, "one solve per component: {solves:?}");
    assert_eq!(solves[0]["pc_type"], "cholesky");
    let before = |r: &Value| r["correction"]["stokes_before"].as_f64().unwrap();
    assert!((before(&report) - before(&serial)).abs() <= 1e-12 * before(&serial));
    assert_eq!(report["n_nodes"], serial["n_nodes"]);
    assert!(report["stokes_error"].as_f64().unwrap() <= 1e-9, "{report}");
    for order in ["order0", "order1"] {
        assert!(report["consistency"][order].as_f64().unwrap() <= 1e-10);
    }
    args.extend([
        "--",
        "-ksp_type",
        "cg",
        "-pc_type",
        "gamg",
        "-ksp_rtol",
        "1e-12",
    ]);
    let run = mpirun(2, &args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["petsc"]["solves"][0]["pc_type"], "gamg");
    assert!(report["stokes_error"].as_f64().unwrap() <= 1e-9, "{report}");
    refused_once(
        &[
            "operators",
            "--n",
            "400",
            "--correct",
            "--quiet",
            "--petsc",
            "--",
            "-pc_type",
            "nonsense",
        ],
        "nonsense",
    );
}

fn example(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name);
    path.to_str().unwrap().to_string()
}

/// Issue 17, items 2–3: the 3-D peer problem on 2 and 3 ranks is assembled by cell owner and
/// reports the serial run's keys and errors; elasticity keeps the replicated assembly and
/// says so.
#[test]
fn the_peer_problem_is_assembled_by_cell_owner_and_elasticity_is_replicated() {
    let case = example("poisson-peer-3d.toml");
    let base = ["solve", &case, "--n", "1500", "--json", "--quiet"];
    let serial = json(&base);
    for ranks in [2, 3] {
        let mut args = base.to_vec();
        args.push("--petsc");
        let run = mpirun(ranks, &args);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let report: Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(report["petsc"]["assembly"], "distributed");
        for key in ["n_nodes", "n_cells", "nnz", "formulation", "dimension"] {
            assert_eq!(report[key], serial[key], "{key}");
        }
        let keys = |v: &Value| {
            let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
            k.retain(|k| k != "petsc");
            k.sort();
            k
        };
        assert_eq!(keys(&report), keys(&serial));
        // CG + Jacobi to 1e-7 on both sides: the errors agree to the solver's tolerance.
        for key in ["l2_cloud", "l2_mesh", "h1_cloud"] {
            let (a, b) = (error_of(key, &report), error_of(key, &serial));
            assert!((a - b).abs() <= 1e-5 * b, "{key}: {a} against {b}");
        }
    }
    let elasticity = example("elasticity-square.toml");
    let run = mpirun(
        2,
        &[
            "solve",
            &elasticity,
            "--n",
            "400",
            "--json",
            "--quiet",
            "--petsc",
        ],
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["petsc"]["assembly"], "replicated");
}

/// A datum that fails on one rank's cells only (a source that is NaN for x > 0.75, where
/// rank 1's cells lie) is one error from rank 0 naming the rank and the datum, and no rank
/// hangs.
#[test]
fn a_failure_on_one_rank_is_reported_by_rank_0() {
    let dir = scratch("one-rank-fails");
    let case = dir.join("case.toml");
    std::fs::write(
        &case,
        r#"
[domain]
box = [0.0, 0.0, 1.0, 1.0]
[cloud]
kind = "halton"
n = 800
[mesh]
builder = "structured"
cells_per_node = 1.0
[discretisation]
formulation = "efg-gauss"
stabilisation = 10.0
[problem]
source = "sqrt(0.75 - x)"
dirichlet_data = "0"
"#,
    )
    .unwrap();
    refused_once(
        &["solve", case.to_str().unwrap(), "--quiet", "--petsc"],
        "on rank 1",
    );
    let run = mpirun(2, &["solve", case.to_str().unwrap(), "--quiet", "--petsc"]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("source"), "{stderr}");
}
