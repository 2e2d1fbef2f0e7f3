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
        "study-vsfem.toml",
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
        assert!(
            report["rates"]["l2_mesh"].as_f64().is_some(),
            "{name}: {report}"
        );
        // One-point DMLS fails the patch test and need not converge (Fig. 4.5).
        if name != "study-efg-dmls.toml" {
            assert!(rate > 0.0, "{name}: errors decrease with h ({report})");
        }
        assert!(dir.join("convergence.png").metadata().unwrap().len() > 0);
        assert!(dir.join("study.json").exists());
    }
}

/// Fig. 4.4 at reduced size: the δ sweep of volume-based SFEM is stable as δ → 0 (δ = 0 and
/// δ = 1e-3 give the same errors to 1 %) and a moderate δ lowers the cloud error.
#[test]
fn the_vsfem_delta_sweep_is_stable_as_delta_vanishes() {
    let out = scratch("vsfem-delta");
    let case = coarsened("study-vsfem-delta.toml", &out);
    let report = json(&["study", s(&case), "--sizes", "400,900", "--json"]);
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2 * 7, "two sizes × seven δ");
    let error = |n: u64, delta: f64, key: &str| -> f64 {
        let run = runs
            .iter()
            .find(|r| {
                r["n_nodes"].as_u64() == Some(n) && r["stabilisation"].as_f64() == Some(delta)
            })
            .unwrap_or_else(|| panic!("a run with {n} nodes and δ = {delta}"));
        run["errors"][key].as_f64().unwrap()
    };
    let sizes: Vec<u64> = runs.iter().map(|r| r["n_nodes"].as_u64().unwrap()).collect();
    for n in [sizes[0], *sizes.last().unwrap()] {
        for key in ["l2_cloud", "l2_mesh"] {
            let (zero, small) = (error(n, 0.0, key), error(n, 1e-3, key));
            assert!(
                (zero - small).abs() <= 0.01 * zero,
                "{n} nodes, {key}: {zero} vs {small}"
            );
        }
        assert!(
            error(n, 10.0, "l2_cloud") < error(n, 0.0, "l2_cloud"),
            "{n} nodes"
        );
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

/// A small 2-D case around `problem`: u = x² + y on the unit square, Neumann on the top half.
fn small_case(problem: &str) -> String {
    format!(
        "[cloud]\nn = 400\n[mesh]\ncells_per_node = 2.0\n[discretisation]\nformulation = \"efg-gauss\"\n[problem]\n{problem}\n"
    )
}

#[test]
fn explicit_problem_data_give_the_derived_solution() {
    let dir = scratch("explicit");
    let derived = small_case("exact = \"x^2 + y\"\nneumann = \"y >= 0.5\"");
    // s = −Δu = −2, u_D = u, g = ∇u·n = 2x nx + ny.
    let explicit = small_case(
        "exact = \"x^2 + y\"\nneumann = \"y >= 0.5\"\nsource = \"-2\"\ndirichlet_data = \"x^2 + y\"\nneumann_data = \"2*x*nx + ny\"",
    );
    let without_exact = small_case(
        "neumann = \"y >= 0.5\"\nsource = \"-2\"\ndirichlet_data = \"x^2 + y\"\nneumann_data = \"2*x*nx + ny\"",
    );
    let report = |text: &str, name: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        json(&[
            "solve",
            s(&path),
            "--json",
            "--out",
            s(&dir.join(name.trim_end_matches(".toml"))),
        ])
    };
    let (a, b) = (
        report(&derived, "derived.toml"),
        report(&explicit, "explicit.toml"),
    );
    for norm in ["l2_cloud", "l2_mesh", "h1_cloud"] {
        let (x, y) = (
            a["errors"][norm].as_f64().unwrap(),
            b["errors"][norm].as_f64().unwrap(),
        );
        assert!(
            x < 5e-2 && (x - y).abs() <= 1e-12 * x.max(1e-300),
            "{norm}: {x} vs {y}"
        );
    }
    let c = report(&without_exact, "no-exact.toml");
    assert!(c["errors"].is_null(), "no exact solution, no errors: {c}");
    let summary =
        meshless::io::vtk::read_summary(dir.join("no-exact").join("solution.vtu")).unwrap();
    assert_eq!(summary.point_fields, vec!["solution".to_string()]);
}

#[test]
fn incomplete_problem_data_are_errors_naming_the_key() {
    let dir = scratch("incomplete");
    for (problem, needle) in [
        ("dirichlet_data = \"0\"", "problem.source"),
        ("source = \"1\"", "problem.dirichlet_data"),
        (
            "source = \"1\"\ndirichlet_data = \"0\"\nneumann = \"y >= 0.5\"",
            "problem.neumann_data",
        ),
        ("exact = \"x\"\nneumann_data = \"nx\"", "no Neumann part"),
        (
            "exact = \"x\"\nneumann = \"y > 0.5\"\nneumann_data = \"nz\"",
            "`nz`",
        ),
        ("exact = \"x\"\ndiffusivity = -1.0", "problem.diffusivity"),
    ] {
        let path = dir.join("case.toml");
        std::fs::write(&path, small_case(problem)).unwrap();
        let out = meshless(&["solve", s(&path)]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{problem}: {stderr}");
        assert!(stderr.contains(needle), "expected {needle:?} in {stderr}");
    }
    // A study measures errors, so it needs an exact solution.
    std::fs::write(
        dir.join("study.toml"),
        small_case("source = \"1\"\ndirichlet_data = \"0\"\n[study]\nsizes = [100, 200]"),
    )
    .unwrap();
    let out = meshless(&["study", s(&dir.join("study.toml"))]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("problem.exact"));
    // The same file still solves: only the study needs errors.
    let report = json(&["solve", s(&dir.join("study.toml")), "--json"]);
    assert!(report["errors"].is_null(), "{report}");
}

const CUBE: &str = "[domain]\nbox = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]\n[cloud]\nn = 600\n[mesh]\ncells_per_node = 1.0\n[discretisation]\nformulation = \"efg-gauss\"\n";

#[test]
fn a_3d_case_solves_and_reproduces_an_affine_field() {
    let dir = scratch("cube");
    let path = dir.join("cube.toml");
    // The patch test (Prop. 4.1) through the whole pipeline, on hexahedra and on tetrahedra.
    for (builder, cells) in [("structured", 1.0), ("tetrahedra", 6.0)] {
        let case = CUBE.replace(
            "cells_per_node = 1.0",
            &format!("cells_per_node = {cells}\nbuilder = \"{builder}\""),
        );
        std::fs::write(
            &path,
            format!("{case}[problem]\nexact = \"1 + x - 2*y + 3*z\"\nneumann = \"z >= 0.5\"\n"),
        )
        .unwrap();
        let report = json(&["solve", s(&path), "--json", "--out", s(&dir)]);
        assert_eq!(report["dimension"], 3);
        assert_eq!(report["solver"]["kind"], "cg", "CG is the 3-D default");
        let n_cells = report["n_cells"].as_f64().unwrap();
        let n_nodes = report["n_nodes"].as_f64().unwrap();
        assert!(n_cells > 0.5 * cells * n_nodes, "{builder}: {report}");
        for norm in ["l2_cloud", "l2_mesh", "h1_cloud"] {
            let e = report["errors"][norm].as_f64().unwrap();
            assert!(e < 1e-8, "{builder} {norm} = {e}: {report}");
        }
        let summary = meshless::io::vtk::read_summary(dir.join("solution.vtu")).unwrap();
        assert_eq!(summary.n_points, n_nodes as usize);
    }
}

#[test]
fn bad_3d_cases_are_errors() {
    let dir = scratch("bad-cube");
    let path = dir.join("case.toml");
    for (text, needle) in [
        (
            CUBE.replace(
                "cells_per_node = 1.0",
                "cells_per_node = 1.0\nbuilder = \"delaunay\"",
            ),
            "2-D meshes only",
        ),
        (CUBE.replace("1.0, 1.0, 1.0]", "1.0, 1.0]"), "domain.box"),
        (
            CUBE.replace("[0.0, 0.0, 0.0, 1.0", "[0.0, 2.0, 0.0, 1.0"),
            "domain.box",
        ),
    ] {
        std::fs::write(&path, format!("{text}[problem]\nexact = \"x*y*z\"\n")).unwrap();
        let out = meshless(&["solve", s(&path)]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(needle), "expected {needle:?} in {stderr}");
    }
    // Tetrahedra in a 2-D case.
    std::fs::write(
        &path,
        small_case("exact = \"x\"").replace(
            "cells_per_node = 2.0",
            "cells_per_node = 2.0\nbuilder = \"tetrahedra\"",
        ),
    )
    .unwrap();
    let out = meshless(&["solve", s(&path)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("3-D meshes only"));
    // A 2-D cloud file in a 3-D domain.
    let cloud = dir.join("square.csv");
    std::fs::write(&cloud, "x,y\n0.1,0.2\n0.3,0.4\n").unwrap();
    std::fs::write(
        &path,
        CUBE.replace("n = 600", &format!("file = {:?}", s(&cloud))) + "[problem]\nexact = \"x\"\n",
    )
    .unwrap();
    let out = meshless(&["solve", s(&path)]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("2-D nodes"), "{stderr}");
}

#[test]
fn a_study_sweeps_a_list_of_stabilisation_coefficients() {
    let dir = scratch("deltas");
    let path = dir.join("deltas.toml");
    std::fs::write(
        &path,
        small_case("exact = \"sin(2*PI*x) * sin(2*PI*y)\"\n[study]\nsizes = [400, 900]\nstabilisations = [0.0, 10.0]"),
    )
    .unwrap();
    let out = dir.join("out");
    let report = json(&["study", s(&path), "--json", "--out", s(&out)]);
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    let deltas: Vec<f64> = runs.iter().map(|r| r["stabilisation"].as_f64().unwrap()).collect();
    assert_eq!(deltas, [0.0, 0.0, 10.0, 10.0]);
    let series = report["series"].as_array().unwrap();
    assert_eq!(series.len(), 2);
    assert_eq!(series[1]["stabilisation"], 10.0);
    for s in series {
        assert!(s["rates"]["l2_cloud"].as_f64().unwrap() > 0.5, "{s}");
    }
    assert_eq!(report["rates"], series[0]["rates"]);
    assert!(out.join("convergence.png").metadata().unwrap().len() > 0);
    // The command line overrides the list.
    let one = json(&["study", s(&path), "--json", "--stabilisations", "2"]);
    assert_eq!(one["series"].as_array().unwrap().len(), 1);
    assert_eq!(one["runs"][0]["stabilisation"], 2.0);
}

#[test]
fn the_3d_example_solves_and_converges_at_reduced_size() {
    let out = scratch("cube-example");
    let case = examples().join("poisson-cube.toml");
    let report = json(&["solve", s(&case), "--n", "500", "--json", "--out", s(&out)]);
    assert_eq!(report["dimension"], 3);
    assert!(
        report["errors"]["l2_cloud"].as_f64().unwrap() < 0.2,
        "{report}"
    );
    assert!(out.join("solution.vtu").exists());
    let study = json(&["study", s(&case), "--sizes", "500,1500", "--json"]);
    let rate = study["rates"]["l2_cloud"].as_f64().unwrap();
    assert!(
        rate > 1.0,
        "second order in 3-D (measured 2.05 over 1000–8000 nodes): {rate}"
    );
}

#[test]
fn an_unstabilised_case_on_too_coarse_a_mesh_is_refused() {
    // 480 nodes, about 100 cells: K without δ would be singular, not a wrong answer.
    let dir = scratch("coarse");
    let path = dir.join("coarse.toml");
    std::fs::write(
        &path,
        small_case("exact = \"x*y\"").replace("cells_per_node = 2.0", "cells_per_node = 0.2"),
    )
    .unwrap();
    let out = meshless(&["solve", s(&path)]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("singular") && stderr.contains("δ > 0"),
        "{stderr}"
    );
}

/// Issue 16, class 9: an output directory that cannot be written is refused before the run,
/// for `solve` and `study` alike (a path below a regular file fails even for root).
#[test]
fn an_unwritable_output_directory_is_refused_before_the_run() {
    let dir = scratch("unwritable");
    let blocker = dir.join("a-file");
    std::fs::write(&blocker, "not a directory").unwrap();
    let out = blocker.join("out");
    let case = examples().join("study-efg-gauss.toml");
    for command in ["solve", "study"] {
        let run = meshless(&[command, s(&case), "--out", s(&out), "--quiet"]);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{command}: {stderr}");
        assert!(stderr.contains("a-file"), "{command}: {stderr}");
    }
}

/// The Fig. 4.11 contract example (weak form with boundary nodes, corrected DMLS) at reduced
/// size: `rates.l2_cloud` as for every study, no mesh error, the Stokes error per run.
#[test]
fn the_weak_form_example_runs_at_reduced_size() {
    let out = scratch("weak");
    let case = examples().join("study-weak-corrected.toml");
    let report = json(&[
        "study",
        s(&case),
        "--sizes",
        "900,2500",
        "--stabilisations",
        "0",
        "--json",
        "--out",
        s(&out),
    ]);
    let rate = report["rates"]["l2_cloud"].as_f64().unwrap();
    assert!(rate > 1.5, "{report}");
    assert!(report["rates"]["l2_mesh"].is_null(), "{report}");
    for run in report["runs"].as_array().unwrap() {
        assert_eq!(run["formulation"], "weak-boundary-nodes");
        assert!(run["errors"]["l2_mesh"].is_null() && run["n_cells"] == 0);
        assert!(run["stokes_error"].as_f64().unwrap() < 1e-8, "{run}");
    }
    assert!(out.join("convergence.png").metadata().unwrap().len() > 0);
}

/// `[domain]` in a case file: a disk `ball = { center, radius }` and a polygon with a hole
/// solve an affine solution exactly with the corrected weak form; two shapes, a crack leaving
/// the domain and a mesh formulation on a disk are errors naming the key.
#[test]
fn case_file_domains_solve_and_bad_ones_name_the_key() {
    let dir = scratch("domains");
    let case = |domain: &str, discretisation: &str| {
        format!(
            "[domain]\n{domain}\n[cloud]\nn = 600\n[discretisation]\n{discretisation}\n\
             [problem]\nexact = \"1 + x - 2*y\"\n"
        )
    };
    let weak = "formulation = \"weak-boundary-nodes\"\ngradient = \"rsph1\"\ncorrection = \"full\"";
    for (name, domain) in [
        ("disk", "ball = { center = [0.5, 0.5], radius = 0.4 }"),
        (
            "holed",
            "polygon = [[0, 0], [1, 0], [1, 1], [0, 1]]\n\
             holes = [[[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]]]",
        ),
    ] {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, case(domain, weak)).unwrap();
        let report = json(&["solve", s(&path), "--json", "--out", s(&dir.join(name))]);
        assert!(
            report["errors"]["l2_cloud"].as_f64().unwrap() < 1e-10,
            "{name}: {report}"
        );
        assert!(dir.join(name).join("solution.vtu").exists());
    }
    for (name, domain, discretisation, key) in [
        (
            "two-shapes",
            "box = [0, 0, 1, 1]\nball = { center = [0.5, 0.5], radius = 0.4 }",
            weak,
            "domain:",
        ),
        (
            "crack-out",
            "box = [0, 0, 1, 1]\ncracks = [[0.5, 0.5, 1.5, 0.5]]",
            weak,
            "domain.cracks",
        ),
        (
            "mesh-disk",
            "ball = { center = [0.5, 0.5], radius = 0.4 }\n[mesh]\nsize = 0.05",
            "formulation = \"efg-gauss\"",
            "domain:",
        ),
    ] {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, case(domain, discretisation)).unwrap();
        let out = meshless(&["solve", s(&path)]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(key), "{name}: {stderr}");
    }
}

/// Issue 13 contract: both elasticity examples run at a reduced size; `solve` writes the
/// displacement, stress tensor, von Mises and principal stresses; `study --json` reports
/// `rates.l2_cloud` and `rates.h1_cloud`.
#[test]
fn the_elasticity_examples_solve_and_converge_at_reduced_size() {
    let out = scratch("elasticity");
    let square = examples().join("elasticity-square.toml");
    let report = json(&[
        "solve",
        s(&square),
        "--n",
        "400",
        "--json",
        "--out",
        s(&out),
    ]);
    assert_eq!(report["problem"], "elasticity");
    assert!(
        report["errors"]["l2_cloud"].as_f64().unwrap() < 0.05,
        "{report}"
    );
    let summary = meshless::io::vtk::read_summary(out.join("solution.vtu")).unwrap();
    for field in [
        "displacement",
        "exact",
        "error",
        "stress",
        "von_mises",
        "principal_stress",
    ] {
        assert!(
            summary.point_fields.iter().any(|f| f == field),
            "{field} in {:?}",
            summary.point_fields
        );
    }
    let study = json(&["study", s(&square), "--sizes", "300,700,1500", "--json"]);
    let (l2, h1) = (
        study["rates"]["l2_cloud"].as_f64().unwrap(),
        study["rates"]["h1_cloud"].as_f64().unwrap(),
    );
    assert!(
        l2 > 1.7 && h1 > 0.9,
        "measured 2.03 and 1.37 over 500–4000 nodes: {l2}, {h1}"
    );

    let cube = examples().join("elasticity-cube.toml");
    let study = json(&["study", s(&cube), "--sizes", "300,800", "--json"]);
    assert_eq!(study["runs"][0]["dimension"], 3);
    let l2 = study["rates"]["l2_cloud"].as_f64().unwrap();
    assert!(l2 > 1.0, "measured 2.26 over 500–4000 nodes: {l2}");
    assert!(
        study["rates"]["h1_cloud"].as_f64().unwrap() > 0.5,
        "{study}"
    );
}

/// Bad elasticity data in a case file exit with code 2 naming the key.
#[test]
fn malformed_elasticity_cases_name_the_key() {
    let dir = scratch("bad-elasticity");
    let good = std::fs::read_to_string(examples().join("elasticity-square.toml")).unwrap();
    for (text, key) in [
        (
            good.replace("poisson = 0.3", "poisson = 0.5"),
            "problem.poisson",
        ),
        (good.replace("young = 1.0", "young = -1.0"), "problem.young"),
        (
            good.replace("exact = [\"sin(PI*x) * cos(PI*y)\", ", "exact = ["),
            "problem.exact",
        ),
        (
            good.replace("plane = \"stress\"", "plane = \"shell\""),
            "shell",
        ),
        (
            good.replace("young = 1.0", "diffusivity = 1.0"),
            "diffusivity",
        ),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, &text).unwrap();
        let out = meshless(&["solve", s(&path)]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{key}: {stderr}");
        assert!(stderr.contains(key), "{key}: {stderr}");
    }
}

/// The plate with a hole (thesis §4.3.5, Figs 4.25–4.26): `meshless solve --json` reports
/// `stress_concentration` beside the usual keys, the reaction of the symmetry planes balances
/// the applied traction, and `meshless study` lists `stress_concentration` per run (a study
/// without an exact solution: no rates, no plot).
#[test]
fn the_plate_with_a_hole_reports_its_stress_concentration() {
    let out = scratch("plate");
    let case = examples().join("plate-hole.toml");
    let report = json(&["solve", s(&case), "--json", "--out", s(&out)]);
    let concentration = report["stress_concentration"].as_f64().unwrap();
    // σ₁ at (0, 0.2) by the cubic displacement fit: measured 3.07 at 1232 interior nodes
    // (thesis 3.22; this geometry's reference 3.36).
    assert!((3.05..=3.35).contains(&concentration), "{report}");
    // The reaction balances the discrete load `Σ_b Γ_b t_b` exactly; that load misses the
    // unit force by the share of x = 1 held by the symmetry plane's nodes at the corner
    // (1, 0) (measured 0.988 at this size, 0.998 at 20 000 nodes).
    assert!(
        (report["reactions"][0][0].as_f64().unwrap() + 1.0).abs() < 0.02,
        "{report}"
    );
    // The plane y = 0 (the example's second `reaction_parts`) carries no net force.
    assert_eq!(report["reaction_parts"][1], "y <= 0.000001", "{report}");
    let y_plane = &report["reactions"][1];
    assert!(
        y_plane[0].as_f64().unwrap().abs() < 0.02 && y_plane[1].as_f64().unwrap().abs() < 0.02,
        "{report}"
    );
    // The largest nodal σ₁ (a boundary node's recovered stress) falls short of the peak.
    assert!(
        report["max_principal_stress"].as_f64().unwrap() > 2.5,
        "{report}"
    );
    assert!(report["n_boundary_nodes"].as_u64().unwrap() > 600);
    let summary = meshless::io::vtk::read_summary(out.join("solution.vtu")).unwrap();
    assert!(summary.point_fields.iter().any(|f| f == "principal_stress"));
    let table = meshless(&["solve", s(&case)]);
    assert!(String::from_utf8_lossy(&table.stdout).contains("σ_max/σ"));

    let study = examples().join("study-plate-hole.toml");
    let dir = out.join("study");
    let report = json(&[
        "study",
        s(&study),
        "--sizes",
        "600,1235",
        "--json",
        "--out",
        s(&dir),
    ]);
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for run in runs {
        assert!(run["stress_concentration"].as_f64().unwrap() > 2.5, "{run}");
    }
    assert!(dir.join("study.json").exists());
}

/// The plate with a hole with EFG Nitsche on a polygon meshed by constrained Delaunay
/// triangles (`plate-hole-nitsche.toml`): `stress_concentration` at reduced size, the reaction
/// of `x = 0` balancing the unit load (the Nitsche traction of the faces integrates it
/// exactly) and none on `y = 0`; its study lists `stress_concentration` per run.
#[test]
fn the_nitsche_plate_with_a_hole_reports_its_stress_concentration() {
    let case = examples().join("plate-hole-nitsche.toml");
    let report = json(&["solve", s(&case), "--n", "2500", "--json"]);
    // Measured 3.65 at 2 500 interior nodes, 3.37 at 40 000 (reference 3.3601).
    let concentration = report["stress_concentration"].as_f64().unwrap();
    assert!((3.3..=3.8).contains(&concentration), "{report}");
    let reactions = &report["reactions"];
    assert!(
        (reactions[0][0].as_f64().unwrap() + 1.0).abs() < 1e-9,
        "{report}"
    );
    assert!(reactions[1][1].as_f64().unwrap().abs() < 1e-9, "{report}");
    let study = examples().join("study-plate-hole-nitsche.toml");
    let report = json(&["study", s(&study), "--sizes", "1000,2000", "--json"]);
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for run in runs {
        assert!(run["stress_concentration"].as_f64().unwrap() > 3.0, "{run}");
    }
}

/// The centre-cracked plate (thesis §4.4, Fig. 4.29), the contract of `crack-centre.toml`:
/// `meshless solve --json` reports `sif` with `theta`, `lls0`, `lls1` and `lls2`, each
/// `{mean, rel_std}` of `K/(σ√(πa))` over its pairs (theta measured 1.0295 at this size, the
/// reference 1.0208), the table shows a row per estimator, and `meshless study` lists `sif` per
/// run.
#[test]
fn the_centre_crack_reports_its_stress_intensity_factors() {
    let case = examples().join("crack-centre.toml");
    let report = json(&["solve", s(&case), "--json"]);
    let sif = &report["sif"];
    for estimator in ["theta", "lls0", "lls1", "lls2"] {
        assert!(sif[estimator]["mean"].as_f64().unwrap() > 0.5, "{sif}");
        assert!(sif[estimator]["rel_std"].as_f64().unwrap() >= 0.0, "{sif}");
    }
    let theta = sif["theta"]["mean"].as_f64().unwrap();
    assert!((theta / 1.0208 - 1.0).abs() < 0.02, "{sif}");
    let table = meshless(&["solve", s(&case)]);
    assert!(String::from_utf8_lossy(&table.stdout).contains("sif theta"));

    let study = examples().join("study-crack-centre.toml");
    let report = json(&["study", s(&study), "--sizes", "3000,5000", "--json"]);
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for run in runs {
        assert!(run["sif"]["theta"]["mean"].as_f64().unwrap() > 0.9, "{run}");
    }
}

/// The 2-D peer problem of `bench/peers/` (issue 11) in its contract configuration, at reduced
/// sizes: AMG-CG reports its levels, and `l2_mesh` falls like `1/n` (measured 2.98e-2 at 2 180
/// nodes and 7.78e-3 at 8 360 with `factor = 3.5`, 2.83e-2 and 7.41e-3 with 4).
#[test]
fn the_peer_problem_runs_at_reduced_size_and_converges() {
    let case = examples().join("poisson-peer.toml");
    let coarse = json(&["solve", s(&case), "--n", "2000", "--json"]);
    let fine = json(&["solve", s(&case), "--n", "8000", "--json"]);
    for report in [&coarse, &fine] {
        assert_eq!(report["solver"]["kind"], "amg", "{report}");
        assert!(
            report["solver"]["levels"].as_u64().unwrap() >= 2,
            "{report}"
        );
        assert!(
            report["solver"]["residual"].as_f64().unwrap() <= 1e-7,
            "{report}"
        );
    }
    let (e_coarse, e_fine) = (
        coarse["errors"]["l2_mesh"].as_f64().unwrap(),
        fine["errors"]["l2_mesh"].as_f64().unwrap(),
    );
    assert!(e_coarse < 0.04, "{coarse}");
    // Four times the nodes: second order in h is a factor 4; ask for 3.
    assert!(e_fine < e_coarse / 3.0, "{e_coarse} -> {e_fine}");
}

/// Issue 11 item 4: the peer problem with the direct solver gives the same solution with
/// either fill-reducing ordering (`solver.ordering`), reports it under `solver.factor`, and a
/// bad ordering exits with code 2 naming the key.
#[test]
fn the_direct_solver_takes_either_fill_ordering() {
    let dir = scratch("ordering");
    let text = std::fs::read_to_string(examples().join("poisson-peer.toml")).unwrap();
    assert!(
        text.contains("kind = \"amg\""),
        "the peer example solves with AMG"
    );
    let mut reports = Vec::new();
    for ordering in ["amd", "metis"] {
        let path = dir.join(format!("{ordering}.toml"));
        let case = text.replace(
            "kind = \"amg\"",
            &format!("kind = \"direct\"\nordering = \"{ordering}\""),
        );
        std::fs::write(&path, case).unwrap();
        let report = json(&["solve", s(&path), "--n", "2000", "--json"]);
        assert_eq!(report["solver"]["kind"], "cholesky", "{report}");
        let factor = &report["solver"]["factor"];
        assert_eq!(factor["ordering"], ordering, "{report}");
        for key in ["factor_nnz", "symbolic_seconds", "numeric_seconds"] {
            assert!(
                factor[key].as_f64().is_some(),
                "solver.factor.{key}: {report}"
            );
        }
        reports.push(report);
    }
    let errors: Vec<f64> = reports
        .iter()
        .map(|r| r["errors"]["l2_mesh"].as_f64().unwrap())
        .collect();
    assert!(
        (errors[0] - errors[1]).abs() <= 1e-9 * errors[0],
        "the same solution: {errors:?}"
    );
    let path = dir.join("bad.toml");
    std::fs::write(
        &path,
        text.replace("kind = \"amg\"", "kind = \"direct\"\nordering = \"nested\""),
    )
    .unwrap();
    let out = meshless(&["solve", s(&path)]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("ordering") && stderr.contains("nested"),
        "{stderr}"
    );
}

/// The third-order examples of issue 18 (Poisson and elasticity) run at reduced size and
/// report their contract keys:
/// the study's `rates.l2_mesh`, `rates.l2_cloud` and `rates.h1_cloud`, and `solve`'s
/// `errors.l2_mesh` and `stokes_error_linear` (round-off: the correction's identity holds).
#[test]
fn the_third_order_examples_run_at_reduced_size() {
    let out = scratch("efg-vc");
    let case = examples().join("study-efg-quadratic.toml");
    let report = json(&[
        "study",
        s(&case),
        "--sizes",
        "500,1000",
        "--json",
        "--out",
        s(&out),
    ]);
    for key in ["l2_mesh", "l2_cloud", "h1_cloud"] {
        let rate = report["rates"][key].as_f64().unwrap();
        assert!(rate > 1.0, "{key}: {report}");
    }
    for (name, n) in [
        ("poisson-peer-p2.toml", "1000"),
        ("study-efg-quadratic-3d.toml", "1000"),
        ("study-efg-vc-elasticity.toml", "500"),
    ] {
        let case = examples().join(name);
        let report = json(&["solve", s(&case), "--n", n, "--json"]);
        assert!(
            report["errors"]["l2_mesh"].as_f64().unwrap() < 0.5,
            "{name}: {report}"
        );
        let defect = report["stokes_error_linear"].as_f64().unwrap();
        assert!(defect < 1e-12, "{name}: {report}");
    }
    // The table of an efg-vc elasticity run: mechanics without a reaction row (efg-vc
    // reports none yet).
    let case = examples().join("study-efg-vc-elasticity.toml");
    let table = meshless(&["solve", s(&case), "--n", "300", "--quiet", "--out", s(&out)]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(table.status.success(), "{text}");
    assert!(
        text.contains("max_principal") && !text.contains("reaction"),
        "{text}"
    );
}

#[test]
fn petsc_options_without_petsc_are_refused() {
    let case = examples().join("poisson-square.toml");
    let out = common::meshless(&["solve", s(&case), "--n", "400", "--", "-ksp_type", "cg"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--petsc is not"), "{stderr}");
}

/// Without the `petsc` feature, `--petsc` says how to get it (issue 17: "running --petsc
/// without MPI").
#[cfg(not(feature = "petsc"))]
#[test]
fn petsc_without_the_feature_says_how_to_build_it() {
    let case = examples().join("poisson-square.toml");
    let out = common::meshless(&["solve", s(&case), "--n", "400", "--petsc"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--features petsc"), "{stderr}");
    let out = common::meshless(&["operators", "--n", "400", "--correct", "--petsc"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--features petsc"), "{stderr}");
}

/// `operators --petsc` distributes the correction's solves: without `--correct` there is none,
/// and PETSc options need `--petsc`.
#[test]
fn operators_petsc_needs_the_correction_and_options_need_petsc() {
    let out = common::meshless(&["operators", "--n", "400", "--petsc"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--correct"), "{stderr}");
    let out = common::meshless(&["operators", "--n", "400", "--", "-ksp_type", "cg"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--petsc is not"), "{stderr}");
}
