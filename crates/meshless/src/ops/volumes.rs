//! Nodal volumes `V_i` of the integration `∫_C f = Σ_i V_i f_i` (thesis Def. 2.6).

use crate::kernel::Kernel;
use crate::sparse::Graph;
use crate::Point;
use rayon::prelude::*;

/// Uniform volumes `V_i = |Ω| / n` (eq. 2.7).
pub fn uniform(n: usize, measure: f64) -> Vec<f64> {
    vec![measure / n as f64; n]
}

/// SPH volumes `V_i = m_i / ρ_i`, `ρ_i = Σ_j m_j W_h(x_i − x_j)` with `j = i` included
/// (eqs. 2.40, 2.43). Equal masses cancel: pass `None` for them.
///
/// # Panics
/// If the lengths of `points`, `graph` and `masses` disagree.
pub fn sph<const D: usize>(
    points: &[Point<D>],
    graph: &Graph,
    h: f64,
    kernel: Kernel,
    masses: Option<&[f64]>,
) -> Vec<f64> {
    assert_eq!(points.len(), graph.n_rows(), "one graph row per node");
    if let Some(m) = masses {
        assert_eq!(m.len(), points.len(), "one mass per node");
    }
    let c = kernel.normalisation::<D>(h);
    let mass = |j: usize| masses.map_or(1.0, |m| m[j]);
    (0..points.len())
        .into_par_iter()
        .map(|i| {
            let density: f64 = graph
                .row(i)
                .iter()
                .map(|&j| {
                    mass(j as usize) * kernel.profile((points[j as usize] - points[i]).norm() / h)
                        / c
                })
                .sum();
            mass(i) / density
        })
        .collect()
}
