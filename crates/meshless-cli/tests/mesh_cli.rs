//! `meshless mesh` end to end: JSON keys and values, `.vtu` output, gmsh input, exit code 2 on
//! bad input.

use std::process::{Command, Output};

fn meshless(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_meshless"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn json(output: &Output) -> serde_json::Value {
    assert!(
        output.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("valid JSON on stdout")
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("meshless-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn disk_report_has_the_documented_keys_and_values() {
    let dir = temp_dir("disk");
    let out = dir.join("disk.vtu");
    let output = meshless(&[
        "mesh",
        "--domain",
        "disk",
        "--size",
        "0.05",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let report = json(&output);
    for key in [
        "cells",
        "vertices",
        "faces",
        "volume",
        "boundary_measure",
        "min_quality",
    ] {
        assert!(report.get(key).is_some(), "missing key {key} in {report}");
    }
    let area = std::f64::consts::PI * 0.16;
    let volume = report["volume"].as_f64().unwrap();
    assert!(
        volume < area && area - volume < 0.05 * 0.05,
        "volume {volume}"
    );
    let perimeter = report["boundary_measure"].as_f64().unwrap();
    assert!(
        (perimeter - std::f64::consts::TAU * 0.4).abs() < 0.01,
        "perimeter {perimeter}"
    );
    // Euler: V − E + F = 1 for a disk.
    let (v, e, f) = (
        report["vertices"].as_i64().unwrap(),
        report["faces"].as_i64().unwrap(),
        report["cells"].as_i64().unwrap(),
    );
    assert_eq!(v - e + f, 1);
    let quality = report["min_quality"].as_f64().unwrap();
    // A 25° angle bound keeps 2dV/(DS) above that of the 25°–25°–130° triangle, 0.22; the
    // equilateral triangle has 1/√3.
    assert!(
        quality > 0.22 && quality <= 1.0 / 3f64.sqrt() + 1e-12,
        "quality {quality}"
    );
    let summary = meshless::io::vtk::read_summary(&out).unwrap();
    assert_eq!(summary.n_cells as i64, f);
    assert_eq!(summary.n_points as i64, v);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn table_output_and_other_domains() {
    let output = meshless(&["mesh", "--domain", "unit-cube", "--size", "0.25"]);
    assert!(output.status.success());
    let table = String::from_utf8(output.stdout).unwrap();
    assert!(table.contains("cells") && table.contains("64"), "{table}");
    let report = json(&meshless(&[
        "mesh",
        "--domain",
        "box:0,0,2,1",
        "--size",
        "0.1",
        "--json",
    ]));
    assert!((report["volume"].as_f64().unwrap() - 2.0).abs() < 1e-12);
    assert!((report["boundary_measure"].as_f64().unwrap() - 6.0).abs() < 1e-12);
    let report = json(&meshless(&[
        "mesh",
        "--domain",
        "unit-square",
        "--size",
        "0.1",
        "--json",
    ]));
    assert!((report["volume"].as_f64().unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn gmsh_files_are_imported() {
    let dir = temp_dir("gmsh");
    let path = dir.join("square.msh");
    std::fs::write(
        &path,
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4 1 4\n2 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n\
         $EndNodes\n$Elements\n1 2 1 2\n2 1 2 2\n1 1 2 3\n2 1 3 4\n$EndElements\n",
    )
    .unwrap();
    let report = json(&meshless(&[
        "mesh",
        "--input",
        path.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(report["cells"], 2);
    assert_eq!(report["vertices"], 4);
    assert!((report["volume"].as_f64().unwrap() - 1.0).abs() < 1e-15);
    std::fs::write(
        &path,
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4 1 4\ngarbage\n",
    )
    .unwrap();
    let output = meshless(&["mesh", "--input", path.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let message = String::from_utf8_lossy(&output.stderr);
    assert!(
        message.starts_with("error:") && message.contains("line"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_exits_with_code_2_and_says_why() {
    for (args, expected) in [
        (&["mesh", "--domain", "moon"][..], "unknown domain `moon`"),
        (
            &["mesh", "--domain", "disk", "--size", "-1"][..],
            "invalid value '-1' for '--size <SIZE>': must be a finite number in (0, ∞)",
        ),
        (&["mesh", "--domain", "box:0,0,1"][..], "needs four numbers"),
        (&["mesh", "--domain", "box:1,0,0,1"][..], "x0 < x1"),
        (
            &["mesh", "--input", "/nonexistent/file.msh"][..],
            "/nonexistent/file.msh",
        ),
        (&["mesh"][..], "--domain"),
    ] {
        let output = meshless(args);
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        let message = String::from_utf8_lossy(&output.stderr);
        assert!(message.contains(expected), "{args:?}: {message}");
    }
}
