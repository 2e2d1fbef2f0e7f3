//! `.vtu` export read back with the same counts.

use super::common::*;
use meshless::io::vtk::{read_summary, write_mesh, write_point_cloud, Field, FieldValues};

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("meshless-vtk-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn meshes_round_trip_through_vtu() {
    let dir = temp_dir("mesh");
    let mesh = disk(0.1);
    let volumes: Vec<f64> = (0..mesh.n_cells()).map(|c| mesh.cell_volume(c)).collect();
    let heights: Vec<f64> = mesh.vertices().iter().map(|x| x.x * x.y).collect();
    let path = dir.join("disk.vtu");
    write_mesh(
        &path,
        &mesh,
        &[
            Field {
                name: "height",
                values: FieldValues::Scalar(&heights),
            },
            Field {
                name: "position",
                values: FieldValues::Vector(mesh.vertices()),
            },
        ],
        &[Field {
            name: "volume",
            values: FieldValues::Scalar(&volumes),
        }],
    )
    .unwrap();
    let summary = read_summary(&path).unwrap();
    assert_eq!(summary.n_points, mesh.vertices().len());
    assert_eq!(summary.n_cells, mesh.n_cells());
    assert_eq!(
        summary.point_fields,
        vec!["height".to_string(), "position".to_string()]
    );
    assert_eq!(summary.cell_fields, vec!["volume".to_string()]);

    let hexes = jittered_hexes(3, 1);
    let path = dir.join("hexes.vtu");
    write_mesh(&path, &hexes, &[], &[]).unwrap();
    let summary = read_summary(&path).unwrap();
    assert_eq!((summary.n_points, summary.n_cells), (64, 27));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn point_clouds_round_trip_through_vtu() {
    let dir = temp_dir("cloud");
    let points: Vec<_> = (0..50).map(|i| p3(i as f64, (i * i) as f64, 1.0)).collect();
    let values: Vec<f64> = (0..50).map(|i| i as f64).collect();
    let path = dir.join("cloud.vtu");
    write_point_cloud(
        &path,
        &points,
        &[Field {
            name: "index",
            values: FieldValues::Scalar(&values),
        }],
    )
    .unwrap();
    let summary = read_summary(&path).unwrap();
    assert_eq!((summary.n_points, summary.n_cells), (50, 50));
    assert_eq!(summary.point_fields, vec!["index".to_string()]);
    assert!(read_summary(dir.join("missing.vtu")).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
