//! Thesis Fig. 2.4 / Fig. 4.12 at small size: the Stokes error `‖∇*1‖_{L²(C)}` of an
//! uncorrected first-order gradient grows under refinement, like `h^{-1}` on Halton clouds and
//! markedly more slowly on Cartesian ones.
//!
//! Set-up of thesis §4.3.1: unit square, interior nodes plus a boundary row of `4√n` nodes,
//! uniform volumes, diagonal boundary operator `Γ_i = (|∂Ω|/n_bou) n(x_i)`,
//! `h = 4 (|Ω|/(π n))^{1/2}`, linear DMLS with the Wendland C2 weight.

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::{Kernel, Weight};
use meshless::neighbors::{neighbor_graph, NeighborSearch};
use meshless::ops::diagnostics::stokes_error;
use meshless::ops::mls::dmls;
use meshless::ops::{boundary, volumes, Operators};
use meshless::study::log_log_slope;
use std::sync::Arc;

fn stokes_sweep(kind: CloudKind, sizes: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let domain = Domain::<2>::unit_box();
    sizes
        .iter()
        .map(|&n| {
            let n_boundary = (4.0 * (n as f64).sqrt()).round() as usize;
            let cloud = PointCloud::generate(&domain, kind, n)
                .unwrap()
                .with_boundary_row(&domain, n_boundary)
                .unwrap();
            let n_nodes = cloud.n_nodes();
            let h = 4.0 / (std::f64::consts::PI * n_nodes as f64).sqrt();
            let graph =
                Arc::new(neighbor_graph(&cloud.points, h, NeighborSearch::CellList).unwrap());
            let v = volumes::uniform(n_nodes, 1.0);
            let a = dmls(
                &cloud.points,
                &graph,
                &v,
                h,
                1,
                Weight::Regular(Kernel::WendlandC2),
            )
            .unwrap();
            let ops = Operators::new(v, a, boundary::boundary_row(&cloud));
            (h, stokes_error(&ops))
        })
        .unzip()
}

#[test]
fn fig_2_4_stokes_error_grows_like_inverse_h_on_halton_clouds() {
    let sizes = [900, 2500, 4900, 10000];
    let (h, halton) = stokes_sweep(CloudKind::Halton { skip: 0 }, &sizes);
    let halton_slope = log_log_slope(&h, &halton).unwrap();
    assert!(
        (-1.3..=-0.5).contains(&halton_slope),
        "Halton slope {halton_slope}"
    );
    assert!(
        halton.windows(2).all(|w| w[1] > w[0]),
        "the error grows at every refinement: {halton:?}"
    );

    // Cartesian lattice: symmetric interior stencils have zero column-sum defect, so only the
    // boundary layer (about h/s² nodes with O(1) defects) contributes, giving about h^{-1/2}.
    let (h, cartesian) = stokes_sweep(CloudKind::Cartesian, &sizes);
    let cartesian_slope = log_log_slope(&h, &cartesian).unwrap();
    assert!(cartesian_slope > -0.7, "Cartesian slope {cartesian_slope}");
    assert!(
        cartesian_slope > halton_slope + 0.3,
        "{cartesian_slope} vs {halton_slope}"
    );
}
