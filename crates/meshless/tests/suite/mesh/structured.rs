//! The structured builders in 3-D: the Kuhn tetrahedra of a box tile it exactly, are all
//! positively oriented and conforming (every interior triangle is shared by two cells), and
//! their boundary faces point outward.

use super::common::*;
use meshless::mesh::structured::{self, Jitter};
use meshless::mesh::Mesh;
use nalgebra::Matrix3;

/// `Σ_{F⊂∂M} Γ(F)` (should vanish) and `Σ_{F⊂∂M} Γ(F) x_Fᵀ − |M| I` (should vanish for planar
/// boundary faces, Prop. 2.3) in absolute terms.
fn boundary_defects(mesh: &Mesh<3>) -> (f64, f64) {
    let mut flux = nalgebra::Vector3::zeros();
    let mut moment = Matrix3::zeros();
    for (f, gamma) in mesh.outward_boundary_faces() {
        flux += gamma;
        moment += gamma * mesh.geometry().centroid(2, f).transpose();
    }
    (
        flux.norm(),
        (moment - Matrix3::identity() * mesh.volume()).norm(),
    )
}

#[test]
fn kuhn_tetrahedra_tile_the_box_with_positive_cells() {
    let (lower, upper) = (p3(-1.0, 0.0, 0.5), p3(1.0, 3.0, 1.0));
    let counts = [3, 4, 2];
    let box_volume = 2.0 * 3.0 * 0.5;
    let mesh = structured::tetrahedra(lower, upper, counts, None).unwrap();
    assert_eq!(mesh.n_cells(), 6 * 3 * 4 * 2);
    assert!(mesh.topology().cell_vertices(0).len() == 4);
    let sub_box = box_volume / 24.0;
    for c in 0..mesh.n_cells() {
        let v = mesh.cell_volume(c);
        assert!(
            (v - sub_box / 6.0).abs() < 1e-14 * sub_box,
            "cell {c}: volume {v} ≠ V(box)/6"
        );
    }
    assert!((mesh.volume() - box_volume).abs() < 1e-13 * box_volume);
    // Conforming: only the 2 × (3·4 + 4·2 + 3·2) boundary triangles bound a single cell.
    let boundary = mesh.topology().boundary_faces().count();
    assert_eq!(boundary, 2 * 2 * (3 * 4 + 4 * 2 + 3 * 2));
    assert!((mesh.boundary_measure() - 2.0 * (6.0 + 1.5 + 1.0)).abs() < 1e-13);
    let (flux, moment) = boundary_defects(&mesh);
    assert!(flux < 1e-13 && moment < 1e-13, "{flux:e} {moment:e}");
}

#[test]
fn jittered_kuhn_tetrahedra_keep_the_box_and_outward_boundary() {
    let mesh = structured::tetrahedra(
        p3(0.0, 0.0, 0.0),
        p3(1.0, 1.0, 1.0),
        [5, 5, 5],
        Some(Jitter {
            amplitude: 0.2,
            seed: 11,
        }),
    )
    .unwrap();
    assert!((0..mesh.n_cells()).all(|c| mesh.cell_volume(c) > 0.0));
    assert!((mesh.volume() - 1.0).abs() < 1e-13);
    let (flux, moment) = boundary_defects(&mesh);
    assert!(flux < 1e-13 && moment < 1e-13, "{flux:e} {moment:e}");
    // Outward: on the face x = 0 every boundary normal points to −x.
    for (f, gamma) in mesh.outward_boundary_faces() {
        let x = mesh.geometry().centroid(2, f);
        if x.x < 1e-12 {
            assert!(gamma.x < 0.0 && gamma.y.abs() < 1e-14 && gamma.z.abs() < 1e-14);
        }
    }
}

#[test]
fn tetrahedra_builder_checks_its_parameters() {
    assert!(structured::tetrahedra(p3(0.0, 0.0, 0.0), p3(1.0, 1.0, 1.0), [2, 0, 2], None).is_err());
    assert!(structured::tetrahedra(p3(1.0, 0.0, 0.0), p3(0.0, 1.0, 1.0), [2, 2, 2], None).is_err());
}
