//! `meshless solve` and `meshless study` end to end: every example case file runs at a reduced
//! size, reports are valid JSON with the documented keys, outputs are written, and malformed
//! case files exit with code 2 naming the key.

mod common;

use common::{json, meshless};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("meshless-solve-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

/// A copy of an example with its fixed fine integration mesh coarsened, so that the reduced
/// runs stay fast.
fn coarsened(name: &str, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(examples().join(name)).unwrap();
    assert!(
        text.contains("size = 0.004"),
        "{name} has the fine mesh of the figure"
    );
    let path = dir.join(name);
    std::fs::write(&path, text.replace("size = 0.004", "size = 0.02")).unwrap();
    path
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn the_main_example_solves_at_reduced_size_and_writes_the_solution() {
    let out = scratch("main");
    let case = examples().join("poisson-square.toml");
    let report = json(&["solve", s(&case), "--n", "900", "--json", "--out", s(&out)]);
    for key in ["n_nodes", "h", "n_cells", "nnz"] {
        assert!(report[key].as_f64().unwrap() > 0.0, "{key}: {report}");
    }
    let l2 = report["errors"]["l2_cloud"].as_f64().unwrap();
    assert!(l2 > 0.0 && l2 < 0.3, "{report}");
    assert!(
        report["errors"]["l2_mesh"].as_f64().is_some()
            && report["errors"]["h1_cloud"].as_f64().is_some()
    );
    assert_eq!(report["solver"]["kind"], "cholesky");
    assert!(report["solver"]["residual"].as_f64().unwrap() < 1e-10);
    assert!(report["timings"]["total_s"].as_f64().is_some());
    let summary = meshless::io::vtk::read_summary(out.join("solution.vtu")).unwrap();
    assert_eq!(
        summary.n_points,
        report["n_nodes"].as_u64().unwrap() as usize
    );
    for field in ["solution", "exact", "error"] {
        assert!(
            summary.point_fields.iter().any(|f| f == field),
            "{field} in {:?}",
            summary.point_fields
        );
    }
    let table = meshless(&["solve", s(&case), "--n", "400"]);
    assert!(table.status.success());
    assert!(String::from_utf8_lossy(&table.stdout).contains("l2_cloud"));
}

#[test]
fn every_study_example_runs_at_reduced_size() {
    let out = scratch("study");
    for name in [
        "study-sfem.toml",
        "study-efg-gauss.toml",
        "study-efg-fmls.toml",
        "study-efg-dmls.toml",
    ] {
        let case = coarsened(name, &out);
        let dir = out.join(name.trim_end_matches(".toml"));
        let report = json(&[
            "study",
            s(&case),
            "--sizes",
            "400,900",
            "--json",
            "--out",
            s(&dir),
        ]);
        assert_eq!(report["runs"].as_array().unwrap().len(), 2, "{name}");
        let rate = report["rates"]["l2_cloud"].as_f64().unwrap();
        // One-point DMLS fails the patch test and need not converge (Fig. 4.5).
        if name != "study-efg-dmls.toml" {
            assert!(rate > 0.0, "{name}: errors decrease with h ({report})");
        }
        assert!(dir.join("convergence.png").metadata().unwrap().len() > 0);
        assert!(dir.join("study.json").exists());
    }
}

#[test]
fn malformed_case_files_name_the_key() {
    let dir = scratch("bad");
    let good = std::fs::read_to_string(examples().join("poisson-square.toml")).unwrap();
    for (edit, needle) in [
        (
            good.replace("[solver]", "[solver]\ncolour = \"red\""),
            "colour",
        ),
        (good.replace("sin(4*PI*x)", "sin(4*PI*x"), "problem.exact"),
        (good.replace("y >= 0.5", "y = 0.5"), "problem.neumann"),
        (good.replace("\"efg-gauss\"", "\"efg-magic\""), "efg-magic"),
        (good.replace("cells_per_node = 2.5", ""), "mesh"),
    ] {
        let path = dir.join("case.toml");
        std::fs::write(&path, edit).unwrap();
        let out = meshless(&["solve", s(&path)]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(needle), "expected {needle:?} in {stderr}");
    }
    std::fs::write(
        dir.join("case.toml"),
        good.replace("[solver]", "[solver]\ncolour = 1"),
    )
    .unwrap();
    let stderr = String::from_utf8_lossy(&meshless(&["solve", s(&dir.join("case.toml"))]).stderr)
        .to_string();
    assert!(
        stderr.contains("line"),
        "an unknown key is reported with its line: {stderr}"
    );
}
