//! Chiu's segregated optimal gradient in its weighted, non-symmetric form (thesis Def. 2.20):
//! the gradient minimising `Σ_ij ‖A_ij‖² / W_h(x_j − x_i)` among all linearly consistent,
//! compatible gradients on a graph,
//! `Σ_j A_ij = 0`, `Σ_j A_ij ⊗ (x_j − x_i) = V_i I` for every `i`, `Σ_i A_ij = Σ_i Γ_ij` for
//! every `j`.
//!
//! It is built independently of [`crate::ops::correction`] (to test Prop. 2.5): each component
//! `α` is one equality-constrained least-norm problem over all `(D + 2) n` constraints, solved
//! through its KKT system `[[H, Bᵀ], [B, 0]]` with `H = diag(1/W_h)` by sparse LU
//! ([`crate::solve::Factorization::lu`]), one factorisation shared by the `D` components. With a singular weight `H_ii = 0`: the diagonal
//! coefficients are free. The constraints are dependent exactly along Prop. 2.3 (`D + 1`
//! combinations), so the column-sum constraints of `D + 1` affinely independent nodes are
//! dropped; they hold automatically once Prop. 2.3 does.

use super::correction::{check_solvable, CorrectionError};
use crate::kernel::Weight;
use crate::solve::Factorization;
use crate::sparse::{CsrMatrix, Graph, VecCsr};
use crate::Point;
use std::sync::Arc;

/// Chiu's gradient on `graph` for the volumes `V` and boundary operator `Γ`, with the weight
/// `W_h(x_j − x_i) = weight(‖x_j − x_i‖/h)`.
///
/// # Errors
/// [`CorrectionError::Data`] with [`crate::Error::IncompatibleIntegration`] if `(V, Γ)` violates
/// Prop. 2.3; [`CorrectionError::Solve`] if the KKT system is singular (a node too poorly
/// connected to carry the constraints).
///
/// # Panics
/// If the lengths of `points`, `graph`, `volumes` and `boundary` disagree.
pub fn chiu_gradient<const D: usize>(
    points: &[Point<D>],
    graph: &Arc<Graph>,
    volumes: &[f64],
    boundary: &VecCsr<D>,
    h: f64,
    weight: Weight,
) -> Result<VecCsr<D>, CorrectionError> {
    let n = points.len();
    assert_eq!(graph.n_rows(), n, "one graph row per node");
    assert_eq!(volumes.len(), n, "one volume per node");
    assert_eq!(boundary.n_rows(), n, "one boundary row per node");
    let targets = boundary.column_sums();
    check_solvable(&targets, points, volumes, "Σ_ij Γ_ij")?;
    let pinned = super::correction::affinely_independent_nodes(points);
    let mut column_row = vec![usize::MAX; n];
    let nnz = graph.nnz();
    let consistency_rows = n * (D + 1);
    let mut next = nnz + consistency_rows;
    for (j, row) in column_row.iter_mut().enumerate() {
        if !pinned.contains(&j) {
            *row = next;
            next += 1;
        }
    }
    let size = next;
    let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); size];
    let mut symmetric = |r: usize, c: usize, v: f64| {
        rows[r].push((c as u32, v));
        rows[c].push((r as u32, v));
    };
    let offsets = graph.offsets();
    let mut diagonal = Vec::with_capacity(nnz);
    for i in 0..n {
        for (k, &j) in graph.row(i).iter().enumerate() {
            let e = offsets[i] + k;
            let j = j as usize;
            let d = (points[j] - points[i]) / h;
            // Cost 1/W_h; zero where the weight is infinite (a singular weight's centre).
            diagonal.push((e, 1.0 / weight.value(d.norm())));
            symmetric(nnz + i, e, 1.0);
            for b in 0..D {
                symmetric(nnz + n + i * D + b, e, d[b]);
            }
            if column_row[j] != usize::MAX {
                symmetric(column_row[j], e, 1.0);
            }
        }
    }
    for (e, cost) in diagonal {
        if cost != 0.0 {
            rows[e].push((e as u32, cost));
        }
    }
    let kkt = CsrMatrix::from_rows(size, rows);
    let lu = Factorization::lu(&kkt, &[])?;
    drop(kkt);
    let mut rhs = vec![Point::<D>::zeros(); size];
    for i in 0..n {
        for a in 0..D {
            rhs[nnz + n + i * D + a][a] = volumes[i] / h;
        }
    }
    for (j, &row) in column_row.iter().enumerate() {
        if row != usize::MAX {
            rhs[row] = targets[j];
        }
    }
    let solution = lu.solve(&rhs)?;
    let values = solution[..nnz].to_vec();
    Ok(VecCsr::new(graph.clone(), values))
}
