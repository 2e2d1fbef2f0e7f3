//! Issue 16 end to end: bad input exits 2 with the cause and where (node, size, path), and a
//! failed write leaves the previous output intact.

mod common;

use common::meshless;
use std::path::PathBuf;

/// Runs and expects exit code 2 with every needle in the message.
fn fails_with(args: &[&str], needles: &[&str]) -> String {
    let out = meshless(args);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{args:?}: expected {needle:?} in {stderr}"
        );
    }
    stderr
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("meshless-robust-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn operators_refuses_a_cloud_node_outside_the_domain() {
    let dir = temp_dir("outside");
    let mut text = String::from("x,y\n");
    for k in 0..400 {
        let (i, j) = (k % 20, k / 20);
        text.push_str(&format!(
            "{},{}\n",
            (i as f64 + 0.5) / 20.0,
            (j as f64 + 0.5) / 20.0
        ));
    }
    let inside = dir.join("inside.csv");
    std::fs::write(&inside, &text).unwrap();
    let ok = meshless(&["operators", "--cloud", inside.to_str().unwrap(), "--json"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    for (y, distance) in [("1.000001", "1.000e-6"), ("3", "2.000e0")] {
        let path = dir.join(format!("outside-{y}.csv"));
        std::fs::write(&path, format!("{text}0.5,{y}\n")).unwrap();
        fails_with(
            &["operators", "--cloud", path.to_str().unwrap()],
            &["node 400", distance, "outside the domain"],
        );
    }
}

#[test]
fn requests_that_cannot_fit_exit_2_with_the_estimate() {
    fails_with(
        &["cloud", "--n", "100000000000"],
        &[
            "100000000000 nodes",
            "needs about 4.4 TiB",
            "above the limit",
        ],
    );
    fails_with(
        &["mesh", "--domain", "unit-square", "--size", "1e-7"],
        &["triangulation of cell size 1e-7", "needs about", "PiB"],
    );
    fails_with(
        &["mesh", "--domain", "disk", "--size", "1e-7"],
        &["needs about", "above the limit"],
    );
    // The limit is overridable; a bad value is named.
    let run = |limit: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_meshless"))
            .args(["cloud", "--n", "100000"])
            .env("MESHLESS_MEMORY_LIMIT", limit)
            .output()
            .unwrap()
    };
    let small = run("1MiB");
    assert_eq!(small.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&small.stderr).contains("above the limit of 1.0 MiB"));
    let bad = run("lots");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("MESHLESS_MEMORY_LIMIT"));
    assert!(run("1GiB").status.success());
}

#[test]
fn operators_reports_the_worst_local_condition() {
    let run = |gradient: &str| {
        common::json(&[
            "operators",
            "--n",
            "900",
            "--gradient",
            gradient,
            "--order",
            "2",
            "--json",
        ])
    };
    let r = run("fmls");
    let condition = r["max_local_condition"].as_f64().unwrap();
    assert!(condition > 1.0 && condition < 1e8, "{condition}");
    assert!(r["max_local_condition_node"].as_u64().is_some());
    assert!(run("dmls")["max_local_condition"].as_f64().is_some());
    let sph = common::json(&["operators", "--n", "900", "--gradient", "rsph1", "--json"]);
    assert!(sph["max_local_condition"].is_null());
}

#[test]
fn unwritable_outputs_exit_2_before_the_work_and_keep_previous_files() {
    let dir = temp_dir("unwritable");
    let regular = dir.join("regular-file");
    std::fs::write(&regular, "not a directory").unwrap();
    // The parent of the output is a regular file: no one, not even root, can create it. The
    // 10¹¹-node request shows the check comes first (it would fail on memory otherwise).
    let below_file = regular.join("cloud.csv");
    fails_with(
        &[
            "cloud",
            "--n",
            "100000000000",
            "--out",
            below_file.to_str().unwrap(),
        ],
        &["cannot write to", "regular-file"],
    );
    fails_with(
        &["cloud", "--png", "/proc/cloud.png"],
        &["cannot write to /proc"],
    );
    fails_with(
        &[
            "mesh",
            "--domain",
            "unit-square",
            "--size",
            "1e-7",
            "--out",
            below_file.with_extension("vtu").to_str().unwrap(),
        ],
        &["cannot write to"],
    );
    // A valid output, then a failing run: the previous file is intact and no temporary is left.
    let out = dir.join("cloud.csv");
    let ok = meshless(&["cloud", "--n", "100", "--out", out.to_str().unwrap()]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let before = std::fs::read(&out).unwrap();
    fails_with(
        &[
            "cloud",
            "--n",
            "100000000000",
            "--out",
            out.to_str().unwrap(),
        ],
        &["needs about"],
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);
    let png = dir.join("cloud.png");
    let ok = meshless(&["cloud", "--n", "100", "--png", png.to_str().unwrap()]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 100);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// Issue 16, class 10: every numeric option is checked for range and finiteness, and the
/// message names the option and the accepted range; conflicting options are refused.
#[test]
fn numeric_options_out_of_range_name_the_option_and_the_range() {
    for (args, needles) in [
        (
            &["cloud", "--kind", "jittered", "--jitter", "10"][..],
            &["--jitter", "[0, 1]"][..],
        ),
        (&["cloud", "--jitter", "NaN"], &["--jitter", "[0, 1]"]),
        (&["cloud", "--n", "0"], &["--n", "at least 1"]),
        (
            &["cloud", "--kind", "blue-noise", "--stokes-target", "-1"],
            &["--stokes-target", "(0, ∞)"],
        ),
        (
            &["operators", "--correct", "--stokes-target", "-0.5"],
            &["--stokes-target", "(0, ∞)"],
        ),
        (&["operators", "--stokes-target", "0.5"], &["--correct"]),
        (
            &["operators", "--support-factor", "inf"],
            &["--support-factor", "(0, ∞)"],
        ),
        (&["operators", "--h-factor", "0"], &["--h-factor", "(0, ∞)"]),
        (
            &["operators", "--sweep", "100,0"],
            &["--sweep", "at least 1"],
        ),
        (
            &["operators", "--sweep", "400,400"],
            &["--sweep", "400 twice"],
        ),
        (
            &["operators", "--order", "3", "--gradient", "fmls"],
            &["--order", "1 or 2"],
        ),
        (
            &["mesh", "--domain", "unit-square", "--size", "-0.1"],
            &["--size", "(0, ∞)"],
        ),
        (
            &["mesh", "--domain", "unit-square", "--min-angle", "45"],
            &["--min-angle", "[0, 30]"],
        ),
        (
            &["operators", "--cloud", "nodes.csv", "--kind", "random"],
            &["--cloud", "--kind"],
        ),
        (
            &["operators", "--cloud", "nodes.csv", "--n", "100"],
            &["--cloud", "--n"],
        ),
    ] {
        fails_with(args, needles);
    }
}

/// An error whose message holds its cause (a bad expression in a case file, a failed run of
/// a study) names the cause once, not once per link of the error chain.
#[test]
fn an_error_names_its_cause_once() {
    let dir = temp_dir("cause-once");
    let case = dir.join("bad-expression.toml");
    std::fs::write(
        &case,
        "[problem]\nkind = \"poisson\"\nexact = \"sin(x\"\n\n[mesh]\nbuilder = \"structured\"\ncells_per_node = 1.0\n",
    )
    .unwrap();
    let stderr = fails_with(
        &["solve", case.to_str().unwrap()],
        &["problem.exact", "sin(x"],
    );
    assert_eq!(stderr.matches("cannot parse").count(), 1, "{stderr}");
}
