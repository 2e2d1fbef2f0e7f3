//! The `meshless` binary end to end: reports, and exit code 2 with a clear message on bad input.

mod common;

use common::{json, meshless};
use std::path::PathBuf;

/// Runs and expects exit code 2 with `needle` in the message.
fn fails_with(args: &[&str], needle: &str) {
    let out = meshless(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        stderr.contains(needle),
        "{args:?}: expected {needle:?} in {stderr}"
    );
}

fn temp_file(name: &str, contents: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("meshless-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

#[test]
fn operators_report_has_the_documented_keys() {
    let r = json(&[
        "operators",
        "--domain",
        "unit-square",
        "--kind",
        "halton",
        "--n",
        "900",
        "--gradient",
        "dmls",
        "--json",
    ]);
    for key in [
        "n_nodes",
        "h",
        "nnz",
        "consistency",
        "stokes_error",
        "timings",
    ] {
        assert!(r.get(key).is_some(), "missing {key}");
    }
    assert_eq!(r["n_nodes"], 900 + 120);
    assert!(r["consistency"]["order1"].as_f64().unwrap() < 1e-12);
    assert!(r["stokes_error"].as_f64().unwrap() > 1.0);
    for key in ["neighbours", "gradient"] {
        assert!(r["timings"][key].as_f64().is_some(), "missing timing {key}");
    }
}

/// `--trace`: the trace formulation's operators on the disk (thesis §4.3.4): the uncorrected
/// Stokes error (4.50) is large (Fig. 4.18), the corrected one round-off.
#[test]
fn operators_report_the_trace_stokes_error_on_a_disk() {
    let run = |correct: bool| {
        let mut args = vec![
            "operators",
            "--domain",
            "disk",
            "--n",
            "600",
            "--gradient",
            "dmls",
            "--trace",
            "--json",
        ];
        if correct {
            args.push("--correct");
        }
        json(&args)
    };
    let plain = run(false);
    for key in [
        "n_cover",
        "n_interior",
        "n_boundary_nodes",
        "h",
        "stokes_error",
    ] {
        assert!(plain.get(key).is_some(), "missing {key}: {plain}");
    }
    assert!(plain["n_boundary_nodes"].as_u64().unwrap() > 100, "{plain}");
    assert!(plain["stokes_error"].as_f64().unwrap() > 1.0, "{plain}");
    let corrected = run(true);
    assert!(
        corrected["stokes_error"].as_f64().unwrap() < 1e-8,
        "{corrected}"
    );
    assert!(corrected["correction"].is_object(), "{corrected}");
}

/// `--domain FILE.toml` takes a case file's `[domain]` table, cracks included: the trace
/// operators of the cracked square (examples/study-trace-crack.toml) sever the edges across
/// the crack and put twin boundary nodes on its faces; corrected, (4.50) is round-off. The
/// nodal operators, which cannot see a crack, refuse the domain.
#[test]
fn operators_take_a_domain_file_with_cracks() {
    let examples = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples");
    let crack = format!("{examples}/study-trace-crack.toml");
    let trace = |domain: &str, correct: bool| {
        let mut args = vec![
            "operators",
            "--domain",
            domain,
            "--n",
            "1200",
            "--gradient",
            "dmls",
            "--trace",
            "--json",
        ];
        if correct {
            args.push("--correct");
        }
        json(&args)
    };
    let cracked = trace(&crack, true);
    assert!(cracked["n_crack_nodes"].as_u64().unwrap() > 20, "{cracked}");
    assert!(
        cracked["stokes_error"].as_f64().unwrap() < 1e-8,
        "{cracked}"
    );
    let plain = trace("unit-square", true);
    assert_eq!(plain["n_crack_nodes"], 0, "{plain}");
    assert!(
        cracked["n_boundary_nodes"].as_u64().unwrap()
            > plain["n_boundary_nodes"].as_u64().unwrap() + 20,
        "{cracked} {plain}"
    );
    fails_with(
        &[
            "operators",
            "--domain",
            &crack,
            "--n",
            "600",
            "--gradient",
            "dmls",
        ],
        "only the trace formulation's operators see",
    );
    // A gmsh file's boundary (the bracket with its bolt hole) and a domain-only TOML file.
    let bracket = format!("{examples}/meshes/bracket.msh");
    let from_mesh = trace(&bracket, false);
    assert!(
        from_mesh["n_boundary_nodes"].as_u64().unwrap() > 100,
        "{from_mesh}"
    );
    let file = temp_file("annulus.toml", "[domain]\nball = { center = [0, 0], radius = 1 }\nball_holes = [{ center = [0, 0], radius = 0.5 }]\n");
    let annulus = json(&[
        "cloud",
        "--domain",
        file.to_str().unwrap(),
        "--n",
        "500",
        "--json",
    ]);
    assert!(annulus.is_object(), "{annulus}");
    let none = temp_file("no-domain.toml", "[cloud]\nn = 10\n");
    fails_with(
        &["cloud", "--domain", none.to_str().unwrap(), "--n", "10"],
        "has no [domain] table",
    );
    let bad = temp_file("bad-domain.toml", "[domain]\nbox = [0, 0, 1]\n");
    fails_with(
        &["cloud", "--domain", bad.to_str().unwrap(), "--n", "10"],
        "domain.box",
    );
    fails_with(
        &["cloud", "--domain", "missing.msh", "--n", "10"],
        "missing.msh",
    );
}

#[test]
fn second_order_3d_report_includes_order2() {
    let r = json(&[
        "operators",
        "--dim",
        "3",
        "--n",
        "1500",
        "--gradient",
        "fmls",
        "--order",
        "2",
        "--h-factor",
        "2.6",
        "--json",
    ]);
    assert_eq!(r["dim"], 3);
    assert!(r["consistency"]["order2"].as_f64().unwrap() < 1e-10, "{r}");
}

#[test]
fn sweep_reports_a_growing_stokes_error() {
    let r = json(&[
        "operators",
        "--gradient",
        "rsph1",
        "--sweep",
        "400,900,1600",
        "--json",
    ]);
    assert_eq!(r["runs"].as_array().unwrap().len(), 3);
    let slope = r["stokes_slope"].as_f64().unwrap();
    assert!(slope < -0.5, "{slope}");
}

#[test]
fn cloud_command_writes_a_readable_csv() {
    let out = temp_file("written.csv", "");
    let r = json(&[
        "cloud",
        "--domain",
        "disk",
        "--kind",
        "hammersley",
        "--n",
        "500",
        "--boundary-row",
        "60",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r["n_boundary"], 60);
    assert!(
        r["separation"].as_f64().unwrap() > 0.0
            && r["fill"].as_f64().unwrap() > r["separation"].as_f64().unwrap()
    );
    let back = json(&[
        "operators",
        "--domain",
        "disk",
        "--cloud",
        out.to_str().unwrap(),
        "--boundary",
        "none",
        "--gradient",
        "sph",
        "--json",
    ]);
    assert_eq!(back["n_nodes"], r["n_nodes"]);
}

/// `--consistency` (issue 18, item 3): the order-1 compatibility of the `efg-vc` mesh sampling
/// with quadratic MLS, round-off with the linear correction, O(1) with the constant one (the
/// Gauss-MLS identity alone) and the raw gradient; a sampling needs a box domain.
#[test]
fn operators_report_the_linear_compatibility_of_the_consistent_sampling() {
    let run = |domain: &str, n: &str, factor: &str, consistency: &str| {
        json(&[
            "operators",
            "--domain",
            domain,
            "--n",
            n,
            "--order",
            "2",
            "--support-factor",
            factor,
            "--consistency",
            consistency,
            "--json",
        ])
    };
    let linear = run("unit-square", "400", "5.5", "linear");
    let c = &linear["linear_compatibility"];
    assert_eq!(c["consistency"], "linear");
    assert!(c["n_cells"].as_u64().unwrap() > 400);
    assert!(c["stokes_error_linear"].as_f64().unwrap() < 1e-12, "{c}");
    assert!(c["max_cell_defect"].as_f64().unwrap() < 1e-11, "{c}");
    for consistency in ["constant", "none"] {
        let c = &run("unit-square", "400", "5.5", consistency)["linear_compatibility"];
        assert!(
            c["stokes_error_linear"].as_f64().unwrap() > 1e-3,
            "{consistency}: {c}"
        );
        let worst = c["max_cell_defect"].as_f64().unwrap();
        assert!(worst >= c["stokes_error_linear"].as_f64().unwrap(), "{c}");
    }
    let solid = run("unit-cube", "500", "3.2", "linear");
    assert!(solid["linear_compatibility"]["stokes_error_linear"].as_f64().unwrap() < 1e-12);
    let plain = json(&["operators", "--n", "400", "--json"]);
    assert!(plain.get("linear_compatibility").is_none());
    fails_with(
        &[
            "operators",
            "--domain",
            "disk",
            "--order",
            "2",
            "--consistency",
            "linear",
        ],
        "mesh of a box domain",
    );
}

#[test]
fn bad_input_exits_with_code_2_and_says_why() {
    fails_with(
        &["operators", "--domain", "moon"],
        "unknown domain \"moon\"",
    );
    fails_with(
        &["operators", "--gradient", "magic"],
        "invalid value 'magic'",
    );
    fails_with(
        &["operators", "--n", "400", "--h-factor", "0.6"],
        "cannot support a basis",
    );
    fails_with(
        &["operators", "--n", "400", "--h-factor", "0.6"],
        "neighbour(s)",
    );
    fails_with(&["cloud", "--n", "0"], "at least 1");
    fails_with(
        &["operators", "--dim", "3", "--domain", "disk"],
        "domain is 2-dimensional",
    );

    let nan = temp_file("nan.csv", "x,y\n0.1,0.2\n0.3,nan\n");
    fails_with(
        &["operators", "--cloud", nan.to_str().unwrap()],
        "node 1 has a non-finite coordinate",
    );
    let inf = temp_file("inf.csv", "x,y\n0.1,inf\n");
    fails_with(
        &["cloud", "--cloud", inf.to_str().unwrap()],
        "node 0 has a non-finite coordinate",
    );
    let duplicate = temp_file("dup.csv", "x,y\n0.1,0.2\n0.5,0.5\n0.1,0.2\n");
    fails_with(
        &[
            "operators",
            "--cloud",
            duplicate.to_str().unwrap(),
            "--gradient",
            "sph",
        ],
        "nodes 0 and 2 are at the same position",
    );
    let columns = temp_file("columns.csv", "x,y\n0.1,0.2\n0.3,0.4,0.5\n");
    fails_with(
        &["operators", "--cloud", columns.to_str().unwrap()],
        "columns.csv:3: expected 2 columns, found 3",
    );
    let empty = temp_file("empty.csv", "x,y\n");
    fails_with(
        &["operators", "--cloud", empty.to_str().unwrap()],
        "the point cloud is empty",
    );
}

#[test]
fn correction_makes_the_triple_compatible() {
    let r = json(&[
        "operators",
        "--n",
        "900",
        "--gradient",
        "dmls",
        "--correct",
        "--json",
    ]);
    let c = &r["correction"];
    assert!(c["stokes_before"].as_f64().unwrap() > 10.0);
    assert!(r["stokes_error"].as_f64().unwrap() < 1e-9, "{r}");
    assert!(r["consistency"]["order1"].as_f64().unwrap() < 1e-10);
    for key in [
        "iterations",
        "residual",
        "stokes_before",
        "stokes_after",
        "seconds",
    ] {
        assert!(c.get(key).is_some(), "missing correction.{key}");
    }
}

/// `--solver amg`: CG with the fourth-order multigrid reaches the direct solver's compatibility
/// and reports its hierarchy and set-up time.
#[test]
fn multigrid_correction_reports_its_hierarchy() {
    let r = json(&[
        "operators",
        "--n",
        "2000",
        "--gradient",
        "dmls",
        "--weight",
        "singular",
        "--correct",
        "--solver",
        "amg",
        "--json",
    ]);
    let c = &r["correction"];
    let before = c["stokes_before"].as_f64().unwrap();
    assert!(before > 10.0, "{r}");
    // The default tolerance: the defect down by 1e-10 (CG stops there; Cholesky overshoots).
    assert!(r["stokes_error"].as_f64().unwrap() <= 1e-10 * before, "{r}");
    assert!(r["consistency"]["order1"].as_f64().unwrap() < 1e-10, "{r}");
    assert!(c["levels"].as_u64().unwrap() >= 2, "{r}");
    assert!(c["operator_complexity"].as_f64().unwrap() > 1.0, "{r}");
    let setup = c["setup_seconds"].as_f64().unwrap();
    assert!(
        setup > 0.0 && setup <= c["seconds"].as_f64().unwrap(),
        "{r}"
    );
    let iterations = c["iterations"].as_u64().unwrap();
    assert!((1..=60).contains(&iterations), "{r}");
}

#[test]
fn partial_correction_sweep_holds_the_target() {
    let r = json(&[
        "operators",
        "--gradient",
        "rsph1",
        "--correct",
        "--stokes-target",
        "0.5",
        "--solver",
        "cg",
        "--sweep",
        "400,900,1600",
        "--json",
    ]);
    for run in r["runs"].as_array().unwrap() {
        let stokes = run["stokes_error"].as_f64().unwrap();
        assert!(stokes <= 0.5 && stokes > 0.25, "{stokes}");
    }
}

#[test]
fn blue_noise_cloud_reaches_its_target() {
    let r = json(&[
        "cloud",
        "--kind",
        "blue-noise",
        "--n",
        "400",
        "--stokes-target",
        "1",
        "--json",
    ]);
    for key in [
        "n",
        "iterations",
        "stokes_initial",
        "stokes_final",
        "separation",
        "fill",
    ] {
        assert!(r.get(key).is_some(), "missing {key}");
    }
    assert!(r["stokes_final"].as_f64().unwrap() <= 1.0);
    assert!(r["stokes_initial"].as_f64().unwrap() > r["stokes_final"].as_f64().unwrap());
}

#[test]
fn voronoi_volume_gradient_is_compatible() {
    let r = json(&[
        "operators",
        "--n",
        "600",
        "--gradient",
        "volume",
        "--volumes",
        "voronoi",
        "--json",
    ]);
    assert!(r["stokes_error"].as_f64().unwrap() < 1e-10, "{r}");
    assert!(r["consistency"]["order0"].as_f64().unwrap() < 1e-10);
}

#[test]
fn inconsistent_options_exit_with_code_2() {
    fails_with(
        &["operators", "--stokes-target", "1"],
        "required arguments were not provided:\n  --correct",
    );
    fails_with(
        &["operators", "--gradient", "volume"],
        "--gradient volume needs a volume function",
    );
    fails_with(
        &["operators", "--volumes", "voronoi"],
        "use it with --gradient volume",
    );
    fails_with(
        &[
            "operators",
            "--dim",
            "3",
            "--n",
            "500",
            "--gradient",
            "volume",
            "--volumes",
            "voronoi",
        ],
        "2-D only",
    );
    // SPH volumes do not sum to |Ω|, so the boundary row violates Prop. 2.3 unless projected.
    fails_with(
        &["operators", "--n", "400", "--volumes", "sph", "--correct"],
        "Prop. 2.3",
    );
}

/// Issue 14 contract: `meshless ale` on `examples/ale-shifting.toml` (here at a reduced size)
/// reports `alpha_exponent` and `h_exponents` and writes the Fig. 3.5 pictures with `--out`.
#[test]
fn ale_reports_the_exponents_and_writes_the_pictures() {
    let case = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/ale-shifting.toml");
    let out = std::env::temp_dir().join(format!("meshless-ale-{}", std::process::id()));
    let r = json(&[
        "ale",
        case.to_str().unwrap(),
        "--sizes",
        "64,144",
        "--alphas",
        "0.1,0.01,0",
        "--json",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r["runs"].as_array().unwrap().len(), 6, "{r}");
    assert!(r["alpha_exponent"].as_f64().unwrap() < 0.0, "{r}");
    let h = &r["h_exponents"];
    assert!(
        h["0"].is_number() && h["0.1"].is_number() && h["0.01"].is_number(),
        "{r}"
    );
    for name in ["start", "mid", "end"] {
        assert!(out.join(format!("ale-n144-alpha0.1-{name}.png")).is_file());
    }
    assert!(out.join("ale-n64-alpha0-history.csv").is_file());
    assert!(out.join("ale.json").is_file());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn ale_refuses_a_bad_setting_by_its_key() {
    let case = temp_file(
        "ale-bad.toml",
        "[ale]\ndimension = 2\nsizes = [100]\nalphas = [0.1, -1]\n",
    );
    fails_with(&["ale", case.to_str().unwrap()], "alphas");
    let unknown = temp_file(
        "ale-unknown.toml",
        "[ale]\ndimension = 2\nsizes = [100]\nalphas = [0.1]\nspeed = 3\n",
    );
    fails_with(&["ale", unknown.to_str().unwrap()], "speed");
}

/// Issue 14 contract: `meshless hydro` on `examples/taylor-green.toml` (here at 20² to
/// t = 0.05) reports `particles`, `steps`, `seconds`, `momentum_error`,
/// `angular_momentum_error`, `energy_error` and `max_speed_error`, and writes the `.vtu` time
/// series and its `.pvd` with `--out`.
#[test]
fn hydro_reports_the_contract_keys_and_writes_a_time_series() {
    let case = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/taylor-green.toml");
    let out = std::env::temp_dir().join(format!("meshless-hydro-{}", std::process::id()));
    let r = json(&[
        "hydro",
        case.to_str().unwrap(),
        "--particles",
        "400",
        "--end-time",
        "0.05",
        "--json",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r["particles"], 400, "{r}");
    assert!(r["steps"].as_u64().unwrap() > 10, "{r}");
    assert!(r["seconds"].as_f64().unwrap() > 0.0, "{r}");
    assert!(r["momentum_error"].as_f64().unwrap() < 1e-12, "{r}");
    assert!(r["angular_momentum_error"].is_null(), "periodic: {r}");
    assert!(r["energy_error"].as_f64().unwrap() < 1e-2, "{r}");
    assert!(r["max_speed_error"].as_f64().unwrap() < 0.05, "{r}");
    let pvd = std::fs::read_to_string(out.join("hydro.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 21, "{pvd}");
    assert!(out.join("hydro-0000.vtu").is_file() && out.join("hydro-0020.vtu").is_file());
    assert!(out.join("hydro.json").is_file());
    std::fs::remove_dir_all(&out).unwrap();

    // The random periodic case: 20 steps; no exact solution, so no max_speed_error.
    let random =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/hydro-periodic-random.toml");
    let r = json(&[
        "hydro",
        random.to_str().unwrap(),
        "--particles",
        "400",
        "--steps",
        "20",
        "--json",
        "--quiet",
    ]);
    assert_eq!(r["steps"], 20, "{r}");
    assert!(r["max_speed_error"].is_null(), "{r}");
    assert!(r["momentum_error"].as_f64().unwrap() < 1e-12, "{r}");
}

/// `examples/sod-walls.toml` at 30² (to its t = 0.2): Sod between walls reports
/// `density_l1_error` against the single-interface solution, `wall_reflections`, and with
/// `--out` a `sod-profile.csv` whose exact density is the wall tube's (the star state left of
/// the contact, 0.42632, at x near 0.5 + 0.2 · 0.927 − a little).
#[test]
fn hydro_runs_sod_between_walls() {
    let case = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/sod-walls.toml");
    let out = std::env::temp_dir().join(format!("meshless-sod-walls-{}", std::process::id()));
    let r = json(&[
        "hydro",
        case.to_str().unwrap(),
        "--particles",
        "900",
        "--json",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r["particles"], 900, "{r}");
    assert!((r["end_time"].as_f64().unwrap() - 0.2).abs() < 1e-12, "{r}");
    let l1 = r["density_l1_error"].as_f64().unwrap();
    assert!(l1 > 0.0 && l1 < 0.08, "{r}");
    assert!(r["energy_error"].as_f64().unwrap() < 1e-2, "{r}");
    assert!(r["angular_momentum_error"].is_null(), "{r}");
    assert_eq!(r["wall_reflections"], 0, "{r}");
    let csv = std::fs::read_to_string(out.join("sod-profile.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 900);
    assert!(rows.iter().all(|r| (0.0..=1.0).contains(&r[0])));
    // One interface: the left state at x < 0.2 (the rarefaction head is at 0.5 − 0.237), the
    // right state at x > 0.9 (the shock is at 0.85), the star plateau in between.
    for r in &rows {
        if r[0] < 0.2 {
            assert_eq!(r[3], 1.0);
        }
        if r[0] > 0.9 {
            assert_eq!(r[3], 0.125);
        }
    }
    assert!(rows.iter().any(|r| (r[3] - 0.42632).abs() < 1e-4));
    std::fs::remove_dir_all(&out).unwrap();
}

/// `examples/sod.toml` at 30² (to its t = 0.1) reports `density_l1_error` and, with `--out`,
/// writes `sod-profile.csv` (x, y, density, exact density of every particle, sorted by x) and
/// an `internal_energy` field in the snapshots; `examples/gresho.toml` at 20² to t = 0.1
/// reports `velocity_l1_error`.
#[test]
fn hydro_runs_sod_and_gresho_with_their_exact_solutions() {
    let case = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/sod.toml");
    let out = std::env::temp_dir().join(format!("meshless-sod-{}", std::process::id()));
    let r = json(&[
        "hydro",
        case.to_str().unwrap(),
        "--particles",
        "900",
        "--json",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r["particles"], 900, "{r}");
    assert!((r["end_time"].as_f64().unwrap() - 0.1).abs() < 1e-12, "{r}");
    let l1 = r["density_l1_error"].as_f64().unwrap();
    assert!(l1 > 0.0 && l1 < 0.08, "{r}");
    assert!(r["momentum_error"].as_f64().unwrap() < 1e-12, "{r}");
    assert!(r["velocity_l1_error"].is_null() && r["max_speed_error"].is_null());
    let csv = std::fs::read_to_string(out.join("sod-profile.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("x,y,density,exact_density"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 900);
    assert!(rows.windows(2).all(|w| w[0][0] <= w[1][0]));
    // The exact density of the plateau left of the contact, ρ*_L = 0.42632, is in the file.
    assert!(rows.iter().any(|r| (r[3] - 0.42632).abs() < 1e-4));
    let mean: f64 = rows.iter().map(|r| (r[2] - r[3]).abs()).sum::<f64>() / 900.0;
    assert!((mean - l1).abs() < 0.2 * l1, "{mean} vs {l1}");
    let last = std::fs::read_to_string(out.join("hydro-0010.vtu")).unwrap();
    assert!(last.contains("internal_energy"));
    std::fs::remove_dir_all(&out).unwrap();

    let case = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/gresho.toml");
    let r = json(&[
        "hydro",
        case.to_str().unwrap(),
        "--particles",
        "400",
        "--end-time",
        "0.1",
        "--json",
        "--quiet",
    ]);
    let l1 = r["velocity_l1_error"].as_f64().unwrap();
    assert!(l1 > 0.0 && l1 < 0.1, "{r}");
    assert!(r["density_l1_error"].is_null(), "{r}");
}

#[test]
fn hydro_refuses_bad_and_unknown_keys_by_name() {
    let base = "[hydro]\ndimension = 2\nparticles = 400\nflow = \"random\"\nsteps = 10\n";
    let bad = temp_file("hydro-bad.toml", &format!("{base}sound_speed = -1.0\n"));
    fails_with(&["hydro", bad.to_str().unwrap()], "sound_speed");
    let unknown = temp_file("hydro-unknown.toml", &format!("{base}viscosity = 0.01\n"));
    fails_with(&["hydro", unknown.to_str().unwrap()], "viscosity");
    let flow = temp_file("hydro-flow.toml", &base.replace("random", "poiseuille"));
    fails_with(&["hydro", flow.to_str().unwrap()], "poiseuille");
    let both = temp_file("hydro-both.toml", &format!("{base}end_time = 1.0\n"));
    fails_with(&["hydro", both.to_str().unwrap()], "steps");
    let late = temp_file(
        "hydro-checkpoints.toml",
        &base.replace("steps = 10", "end_time = 0.1\ncheckpoints = [0.05, 0.2]"),
    );
    fails_with(&["hydro", late.to_str().unwrap()], "checkpoints");
    let ok = temp_file("hydro-ok.toml", base);
    fails_with(
        &["hydro", ok.to_str().unwrap(), "--particles", "3"],
        "particles",
    );
    let sod = "[hydro]\ndimension = 2\nparticles = 400\nflow = \"sod\"\nend_time = 0.1\n";
    let barotropic = temp_file(
        "hydro-sod-tait.toml",
        &format!("{sod}equation_of_state = \"tait\"\n"),
    );
    fails_with(
        &["hydro", barotropic.to_str().unwrap()],
        "equation_of_state",
    );
    let gas = format!("{sod}equation_of_state = \"ideal-gas\"\n");
    let gamma = temp_file("hydro-sod-gamma.toml", &format!("{gas}gamma = 0.9\n"));
    fails_with(&["hydro", gamma.to_str().unwrap()], "gamma");
    let late = temp_file("hydro-sod-late.toml", &gas.replace("0.1", "0.3"));
    fails_with(&["hydro", late.to_str().unwrap()], "end_time");
    let ok = temp_file("hydro-sod.toml", &gas);
    fails_with(&["hydro", ok.to_str().unwrap(), "--steps", "5"], "steps");
}
