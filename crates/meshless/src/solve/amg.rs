//! Smoothed-aggregation algebraic multigrid (Vaněk, Mandel & Brezina 1996), the preconditioner
//! of [`super::SolverKind::Amg`], with a near-null-space input: constants for Poisson, the
//! affine functions `{1, x, y[, z]}` for the least-norm correction `S = C D Cᵀ`.
//!
//! Set-up, level by level until at most [`AmgParams::max_coarse`] unknowns remain:
//! 1. strength of connection `|a_ij| ≥ θ (|a_ii a_jj|)^{1/2}`;
//! 2. greedy aggregation (a root with all its strong neighbours free, then the rest joins its
//!    strongest aggregated neighbour, then leftovers form aggregates of their own);
//! 3. tentative prolongator `T`: per aggregate, the near-null vectors orthonormalised (thin QR
//!    by Gram–Schmidt), `B = T B_c`, dependent columns dropped;
//! 4. prolongator smoothing `P = (I − ω D⁻¹ A)^k T` with `ω = 4 / (3 ρ(D⁻¹A))`, `ρ` by power
//!    iteration, `k` = [`AmgParams::prolongator_degree`] (1 by default);
//! 5. Galerkin coarse operator `A_c = Pᵀ A P`.
//!
//! The cycle is a V-cycle (or a W-cycle, [`AmgParams::cycle`]) with forward ℓ1 hybrid
//! Gauss–Seidel before and backward after the coarse correction ([`super::gauss_seidel`]: blocks
//! of rows swept in parallel; the fine level is renumbered breadth-first first, so the blocks
//! are slabs), or the same Chebyshev polynomial in
//! `D⁻¹A` on both sides ([`AmgParams::chebyshev`]), so the preconditioner is symmetric, as CG
//! needs; the coarsest level is a dense pseudo-inverse (which keeps an exact null space, as the
//! correction's has, harmless). It runs on blocks of right-hand sides ([`Block`]).
//!
//! The fourth-order correction system `S = C D Cᵀ` (condition `~h⁻⁴`) needs all three knobs
//! ([`AmgParams::fourth_order`]): with one smoothing step of the prolongator, Gauss–Seidel and
//! a V-cycle the iterations grow like `n^0.4` (77 at 10⁴ nodes, 186 at 3·10⁴); with `k` = 2,
//! Chebyshev of degree 3 and a W-cycle they are 27, 39, 40, 43 at 10⁴, 3·10⁴, 10⁵, 3·10⁵
//! (`BENCHMARKS.md`, "Fourth-order multigrid").
//!
//! Why our own: the pure-Rust candidates were read, not adopted. `kryst` (4.x) is a PETSc-like
//! framework whose AMG is built around its own `LinOp`/`CsrMatrix` types, MPI-style
//! distribution and a faer back end of its own version; `nalgebra-sparse-linalg` and
//! `scirs2-sparse` bring their own matrix types and dependency trees too. Smoothed aggregation
//! on our [`CsrMatrix`] is a few hundred lines, shares the block right-hand sides of the
//! correction, and is measured in `BENCHMARKS.md` ("Algebraic multigrid"). The candidates were
//! not timed on our matrices (session time); that comparison is still open.

use super::block::{Block, CHUNK};
use super::gauss_seidel::{HybridGaussSeidel, PARALLEL_ROWS};
use super::operator::LinearOperator;
use super::preconditioner::Preconditioner;
use super::SolveError;
use crate::sparse::{breadth_first_order, permuted, CsrMatrix};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Rows per parallel work item of the sparse products.
const ROWS: usize = 1024;

/// Parameters of the smoothed-aggregation set-up.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct AmgParams {
    /// Strength threshold `θ` (0: every stored off-diagonal entry is strong). The default 0.02
    /// was measured best on the 2-D EFG matrix (17 iterations at `θ` = 0.02 against 37 at 0,
    /// 11 at 0.08 but with operator complexity 6.7; `BENCHMARKS.md`).
    pub strength: f64,
    /// Coarsening stops at this many unknowns (solved densely).
    pub max_coarse: usize,
    /// At most this many levels.
    pub max_levels: usize,
    /// Gauss–Seidel sweeps before (forward) and after (backward) the coarse correction (or
    /// Chebyshev smoothing steps, with [`AmgParams::chebyshev`]).
    pub sweeps: usize,
    /// Prolongator smoothing steps `k` in `P = (I − ω D⁻¹ A)^k T` (1: classical smoothed
    /// aggregation; 0: the tentative prolongator).
    pub prolongator_degree: usize,
    /// Degree of a Chebyshev polynomial smoother in `D⁻¹ A` on `[ρ/30, 1.1 ρ]` (`ρ` the
    /// largest Ritz value of 30 Lanczos steps, the upper end capped by Gershgorin's bound)
    /// instead of Gauss–Seidel (0: Gauss–Seidel).
    pub chebyshev: usize,
    /// Coarse-level visits per level: 1 is the V-cycle, 2 the W-cycle (at least 1).
    pub cycle: usize,
}

impl AmgParams {
    /// The set-up for the fourth-order correction system `S = C D Cᵀ` (a discrete Hessian
    /// energy, condition `~h⁻⁴`): prolongator smoothed twice, three Chebyshev steps before and
    /// after, W-cycle. Measured on the 2-D correction (`BENCHMARKS.md`, "Fourth-order
    /// multigrid"): 27, 39, 40, 43 iterations at 10⁴, 3·10⁴, 10⁵, 3·10⁵ nodes against 77, 186,
    /// 206 (10⁴ to 10⁵) for [`AmgParams::default`]; 20–22 in 3-D from 4·10³ to 3.6·10⁴.
    pub fn fourth_order() -> Self {
        AmgParams {
            prolongator_degree: 2,
            chebyshev: 3,
            cycle: 2,
            ..AmgParams::default()
        }
    }
}

impl Default for AmgParams {
    fn default() -> Self {
        AmgParams {
            strength: 0.02,
            max_coarse: 400,
            max_levels: 12,
            sweeps: 1,
            prolongator_degree: 1,
            chebyshev: 0,
            cycle: 1,
        }
    }
}

struct Level {
    a: CsrMatrix,
    inverse_diagonal: Vec<f64>,
    gauss_seidel: HybridGaussSeidel,
    /// `ρ(D⁻¹A)` estimated by power iteration (a lower bound, in practice): the lower end of
    /// the Chebyshev interval is `rho / CHEBYSHEV_RATIO`.
    rho: f64,
    /// The upper end of the Chebyshev interval: `1.1` times the largest Ritz value of 30
    /// Lanczos steps on `D^{-1/2} A D^{-1/2}`, at most the Gershgorin bound
    /// `max_i Σ_j |a_ij| / a_ii` (an underestimate makes the smoother amplify the top modes,
    /// the cycle indefinite and CG break down: 1.1 times the 20-step power estimate did at
    /// 3·10⁵ nodes); 0 without Chebyshev smoothing.
    bound: f64,
    /// `P` (fine × coarse) and `R = Pᵀ`.
    p: CsrMatrix,
    r: CsrMatrix,
}

/// A smoothed-aggregation hierarchy, used as a [`Preconditioner`] (one V-cycle per
/// application).
pub struct Amg {
    /// The breadth-first order of the fine level (`order[new] = old`), when it is swept by
    /// Gauss–Seidel in parallel blocks; every level is built on the renumbered matrix.
    order: Option<Vec<usize>>,
    levels: Vec<Level>,
    /// The pseudo-inverse of the coarsest matrix.
    coarse: DMatrix<f64>,
    coarse_nnz: usize,
}

impl std::fmt::Debug for Amg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Amg")
            .field("levels", &self.n_levels())
            .field("operator_complexity", &self.operator_complexity())
            .finish()
    }
}

impl Amg {
    /// The hierarchy of the symmetric matrix `a` with near-null vectors `near_null` (each of
    /// length `n`; at least one).
    ///
    /// # Errors
    /// [`SolveError::Factorisation`] (kind `amg`) if a diagonal entry is not positive: smoothed
    /// aggregation is for symmetric positive (semi-)definite matrices; or if `params.cycle` is
    /// 0.
    ///
    /// # Panics
    /// If `a` is not square, `near_null` is empty or a vector has the wrong length.
    #[track_caller]
    pub fn new(
        a: &CsrMatrix,
        near_null: &[Vec<f64>],
        params: &AmgParams,
    ) -> Result<Self, SolveError> {
        assert_eq!(a.n_rows(), a.n_cols(), "a square matrix");
        assert!(!near_null.is_empty(), "at least one near-null vector");
        for v in near_null {
            assert_eq!(
                v.len(),
                a.n_rows(),
                "near-null vectors of the matrix's size"
            );
        }
        if params.cycle == 0 {
            return Err(SolveError::Factorisation {
                kind: "amg",
                message: "cycle must be at least 1 (1: V-cycle, 2: W-cycle), got 0".into(),
            });
        }
        let mut levels = Vec::new();
        // Parallel Gauss–Seidel blocks need a compact numbering; Chebyshev does not care.
        let split = params.chebyshev == 0 && a.n_rows() > PARALLEL_ROWS;
        let order = split.then(|| breadth_first_order(a));
        let mut current = match &order {
            Some(order) => permuted(a, order),
            None => a.clone(),
        };
        let old = |new: usize| order.as_ref().map_or(new, |order| order[new]);
        // Near-null vectors as n × k row-major, in the new order.
        let k = near_null.len();
        let mut b: Vec<f64> = (0..a.n_rows())
            .flat_map(|i| near_null.iter().map(move |v| v[old(i)]))
            .collect();
        let mut width = k;
        loop {
            let n = current.n_rows();
            let diagonal = LinearOperator::<f64>::diagonal(&current).unwrap_or_default();
            if let Some(row) = diagonal.iter().position(|d| d.is_nan() || *d <= 0.0) {
                // The fine level's rows in the caller's numbering.
                let reported = if levels.is_empty() { old(row) } else { row };
                return Err(SolveError::Factorisation {
                    kind: "amg",
                    message: format!(
                        "level {} row {reported}: diagonal {} is not positive",
                        levels.len(),
                        diagonal[row]
                    ),
                });
            }
            let inverse_diagonal: Vec<f64> = diagonal.iter().map(|d| 1.0 / d).collect();
            // The coarsest level: solved densely.
            if n <= params.max_coarse || levels.len() + 1 >= params.max_levels {
                break;
            }
            let (aggregate, n_aggregates) = aggregate(&current, params.strength);
            let (t, b_coarse, coarse_width) = tentative(&aggregate, n_aggregates, &b, width);
            if t.n_cols() >= n {
                // No coarsening (every node isolated): stop here.
                break;
            }
            let rho = spectral_radius(&current, &inverse_diagonal);
            let bound = if params.chebyshev > 0 {
                (1.1 * lanczos_max(&current, &inverse_diagonal))
                    .min(gershgorin(&current, &inverse_diagonal))
            } else {
                0.0
            };
            let omega = 4.0 / (3.0 * rho);
            let mut p = t;
            for _ in 0..params.prolongator_degree {
                let ap = multiply(&current, &p);
                p = smooth(&p, &ap, &inverse_diagonal, omega);
            }
            let r = p.transpose();
            let ap = multiply(&current, &p);
            let coarse_matrix = multiply(&r, &ap);
            drop(ap);
            levels.push(Level {
                gauss_seidel: HybridGaussSeidel::new(&current),
                a: std::mem::replace(&mut current, coarse_matrix),
                inverse_diagonal,
                rho,
                bound,
                p,
                r,
            });
            b = b_coarse;
            width = coarse_width;
        }
        Ok(Amg {
            order,
            levels,
            coarse: pseudo_inverse(&current),
            coarse_nnz: current.nnz(),
        })
    }

    /// The number of levels, the coarsest included.
    pub fn n_levels(&self) -> usize {
        self.levels.len() + 1
    }

    /// `Σ_l nnz(A_l) / nnz(A_0)`.
    pub fn operator_complexity(&self) -> f64 {
        let total: usize = self.levels.iter().map(|l| l.a.nnz()).sum::<usize>() + self.coarse_nnz;
        let fine = self.levels.first().map_or(self.coarse_nnz, |l| l.a.nnz());
        total as f64 / fine.max(1) as f64
    }

    fn cycle<T: Block>(&self, level: usize, b: &[T], x: &mut [T], smoother: &Smoother) {
        let Some(l) = self.levels.get(level) else {
            dense_apply(&self.coarse, b, x);
            return;
        };
        x.fill(T::zero());
        smoother.smooth(l, b, x, false);
        let mut residual = vec![T::zero(); b.len()];
        let mut coarse_b = vec![T::zero(); l.r.n_rows()];
        let mut coarse_x = vec![T::zero(); l.r.n_rows()];
        let visits = if level + 1 < self.levels.len() {
            smoother.cycle
        } else {
            1
        };
        for _ in 0..visits {
            l.a.apply(x, &mut residual);
            residual
                .par_iter_mut()
                .with_min_len(CHUNK)
                .zip(b)
                .for_each(|(r, b)| *r = *b - *r);
            l.r.apply(&residual, &mut coarse_b);
            self.cycle(level + 1, &coarse_b, &mut coarse_x, smoother);
            l.p.apply(&coarse_x, &mut residual);
            x.par_iter_mut()
                .with_min_len(CHUNK)
                .zip(&residual)
                .for_each(|(x, c)| *x += *c);
        }
        smoother.smooth(l, b, x, true);
    }
}

/// The smoother and cycle of one application.
struct Smoother {
    sweeps: usize,
    chebyshev: usize,
    cycle: usize,
}

/// Lower end of the Chebyshev interval as a fraction of `ρ(D⁻¹A)`.
const CHEBYSHEV_RATIO: f64 = 30.0;

impl Smoother {
    fn smooth<T: Block>(&self, l: &Level, b: &[T], x: &mut [T], reverse: bool) {
        if self.chebyshev == 0 {
            for _ in 0..self.sweeps {
                l.gauss_seidel.sweep(&l.a, b, x, reverse);
            }
        } else {
            for _ in 0..self.sweeps {
                chebyshev(l, b, x, self.chebyshev);
            }
        }
    }
}

/// `degree` steps of the Chebyshev semi-iteration on `D⁻¹ A x = D⁻¹ b` for the interval
/// `[ρ/CHEBYSHEV_RATIO, bound]` (see [`Level::bound`]) (Saad, Alg. 12.1); its error propagation `p(D⁻¹A)` is
/// `A`-self-adjoint, so the same smoother before and after keeps the cycle symmetric.
fn chebyshev<T: Block>(l: &Level, b: &[T], x: &mut [T], degree: usize) {
    let upper = l.bound;
    let lower = l.rho / CHEBYSHEV_RATIO;
    let theta = 0.5 * (upper + lower);
    let delta = 0.5 * (upper - lower);
    let sigma = theta / delta;
    let mut rho = 1.0 / sigma;
    let n = b.len();
    let mut r = vec![T::zero(); n];
    let residual = |x: &[T], r: &mut [T]| {
        l.a.apply(x, r);
        r.par_iter_mut()
            .with_min_len(CHUNK)
            .zip(b)
            .for_each(|(r, b)| *r = *b - *r);
    };
    residual(x, &mut r);
    let mut d: Vec<T> = r
        .iter()
        .zip(&l.inverse_diagonal)
        .map(|(r, m)| *r * (m / theta))
        .collect();
    for step in 0..degree {
        x.par_iter_mut()
            .with_min_len(CHUNK)
            .zip(&d)
            .for_each(|(x, d)| *x += *d);
        if step + 1 == degree {
            break;
        }
        residual(x, &mut r);
        let next = 1.0 / (2.0 * sigma - rho);
        d.par_iter_mut()
            .with_min_len(CHUNK)
            .zip(&r)
            .zip(&l.inverse_diagonal)
            .for_each(|((d, r), m)| *d = *d * (next * rho) + *r * (2.0 * next / delta * m));
        rho = next;
    }
}

/// An [`Amg`] hierarchy with its cycle parameters.
#[derive(Debug)]
pub struct AmgPreconditioner {
    /// The hierarchy.
    pub amg: Amg,
    /// Gauss–Seidel sweeps per side.
    pub sweeps: usize,
    /// Chebyshev degree (0: Gauss–Seidel).
    pub chebyshev: usize,
    /// Coarse visits per level.
    pub cycle: usize,
}

impl AmgPreconditioner {
    /// The hierarchy of `a` (see [`Amg::new`]).
    ///
    /// # Errors
    /// As [`Amg::new`].
    pub fn new(
        a: &CsrMatrix,
        near_null: &[Vec<f64>],
        params: &AmgParams,
    ) -> Result<Self, SolveError> {
        Ok(AmgPreconditioner {
            amg: Amg::new(a, near_null, params)?,
            sweeps: params.sweeps,
            chebyshev: params.chebyshev,
            cycle: params.cycle,
        })
    }
}

impl<T: Block> Preconditioner<T> for AmgPreconditioner {
    fn apply(&self, r: &[T], z: &mut [T]) {
        let smoother = Smoother {
            sweeps: self.sweeps,
            chebyshev: self.chebyshev,
            cycle: self.cycle,
        };
        let Some(order) = &self.amg.order else {
            self.amg.cycle(0, r, z, &smoother);
            return;
        };
        let r_new: Vec<T> = order.par_iter().map(|&old| r[old]).collect();
        let mut z_new = vec![T::zero(); r.len()];
        self.amg.cycle(0, &r_new, &mut z_new, &smoother);
        for (&old, z_new) in order.iter().zip(z_new) {
            z[old] = z_new;
        }
    }
}

/// Greedy aggregation on the strong graph; returns the aggregate of each node and their count.
fn aggregate(a: &CsrMatrix, theta: f64) -> (Vec<usize>, usize) {
    const FREE: usize = usize::MAX;
    let n = a.n_rows();
    let diagonal: Vec<f64> = (0..n).map(|i| a.get(i, i).abs()).collect();
    let diagonal = &diagonal;
    let strong = |i: usize| {
        let (columns, values) = a.row(i);
        columns.iter().zip(values).filter_map(move |(&j, &v)| {
            let j = j as usize;
            (j != i && v != 0.0 && v.abs() >= theta * (diagonal[i] * diagonal[j]).sqrt())
                .then_some((j, v.abs()))
        })
    };
    let mut aggregate = vec![FREE; n];
    let mut count = 0;
    for i in 0..n {
        if aggregate[i] == FREE && strong(i).all(|(j, _)| aggregate[j] == FREE) {
            aggregate[i] = count;
            for (j, _) in strong(i) {
                aggregate[j] = count;
            }
            count += 1;
        }
    }
    let first_pass = aggregate.clone();
    for (i, g) in aggregate.iter_mut().enumerate() {
        if *g == FREE {
            let best = strong(i).filter(|&(j, _)| first_pass[j] != FREE).fold(
                None,
                |best: Option<(usize, f64)>, (j, v)| match best {
                    Some((_, w)) if w >= v => best,
                    _ => Some((j, v)),
                },
            );
            if let Some((j, _)) = best {
                *g = first_pass[j];
            }
        }
    }
    for i in 0..n {
        if aggregate[i] == FREE {
            aggregate[i] = count;
            for (j, _) in strong(i) {
                if aggregate[j] == FREE {
                    aggregate[j] = count;
                }
            }
            count += 1;
        }
    }
    (aggregate, count)
}

/// The tentative prolongator of the aggregates and the coarse near-null vectors (row-major,
/// `coarse width` columns): per aggregate, Gram–Schmidt on the rows of `b` it holds.
fn tentative(
    aggregate: &[usize],
    n_aggregates: usize,
    b: &[f64],
    width: usize,
) -> (CsrMatrix, Vec<f64>, usize) {
    let n = aggregate.len();
    let mut start = vec![0usize; n_aggregates + 1];
    for &g in aggregate {
        start[g + 1] += 1;
    }
    for g in 0..n_aggregates {
        start[g + 1] += start[g];
    }
    let mut members = vec![0usize; n];
    let mut next = start.clone();
    for (i, &g) in aggregate.iter().enumerate() {
        members[next[g]] = i;
        next[g] += 1;
    }
    // Per aggregate: orthonormal columns (over its members) and R (kept × width).
    type Columns = Vec<Vec<f64>>;
    let per_aggregate: Vec<(Columns, Columns)> = (0..n_aggregates)
        .into_par_iter()
        .map(|g| {
            let nodes = &members[start[g]..start[g + 1]];
            let mut q: Vec<Vec<f64>> = Vec::with_capacity(width);
            let mut r: Vec<Vec<f64>> = Vec::with_capacity(width);
            for c in 0..width {
                let column: Vec<f64> = nodes.iter().map(|&i| b[i * width + c]).collect();
                let original = column.iter().map(|v| v * v).sum::<f64>().sqrt();
                let mut v = column.clone();
                for _ in 0..2 {
                    for qi in &q {
                        let d: f64 = qi.iter().zip(&v).map(|(a, b)| a * b).sum();
                        v.iter_mut().zip(qi).for_each(|(v, q)| *v -= d * q);
                    }
                }
                let norm = v.iter().map(|v| v * v).sum::<f64>().sqrt();
                if norm > 1e-10 * original && norm > 0.0 {
                    v.iter_mut().for_each(|v| *v /= norm);
                    q.push(v);
                    r.push(vec![0.0; width]);
                }
                // Row l of R: q_l · b_c (exact: b_c lies in the span of the kept q).
                for (ql, rl) in q.iter().zip(r.iter_mut()) {
                    rl[c] = ql.iter().zip(&column).map(|(a, b)| a * b).sum();
                }
            }
            (q, r)
        })
        .collect();
    let mut first_column = Vec::with_capacity(n_aggregates + 1);
    first_column.push(0usize);
    for (q, _) in &per_aggregate {
        first_column.push(first_column.last().copied().unwrap_or(0) + q.len());
    }
    let n_coarse = first_column[n_aggregates];
    let mut position = vec![0usize; n];
    for g in 0..n_aggregates {
        for (local, &i) in members[start[g]..start[g + 1]].iter().enumerate() {
            position[i] = local;
        }
    }
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0);
    let mut indices = Vec::new();
    let mut values = Vec::new();
    for i in 0..n {
        let g = aggregate[i];
        for (l, ql) in per_aggregate[g].0.iter().enumerate() {
            indices.push((first_column[g] + l) as u32);
            values.push(ql[position[i]]);
        }
        offsets.push(indices.len());
    }
    let mut coarse_b = vec![0.0; n_coarse * width];
    for (g, (_, r)) in per_aggregate.iter().enumerate() {
        for (l, rl) in r.iter().enumerate() {
            coarse_b[(first_column[g] + l) * width..][..width].copy_from_slice(rl);
        }
    }
    (
        CsrMatrix::from_parts(n_coarse, offsets, indices, values),
        coarse_b,
        width,
    )
}

/// `max_i Σ_j |a_ij| / a_ii`, an upper bound of `ρ(D⁻¹A)`.
fn gershgorin(a: &CsrMatrix, inverse_diagonal: &[f64]) -> f64 {
    (0..a.n_rows())
        .into_par_iter()
        .map(|i| a.row(i).1.iter().map(|v| v.abs()).sum::<f64>() * inverse_diagonal[i])
        .reduce(|| 0.0, f64::max)
}

/// The largest Ritz value of [`LANCZOS_STEPS`] Lanczos steps on `D^{-1/2} A D^{-1/2}`
/// (similar to `D⁻¹A`), a lower bound of `ρ(D⁻¹A)` that converges much faster than power
/// iteration.
fn lanczos_max(a: &CsrMatrix, inverse_diagonal: &[f64]) -> f64 {
    let n = a.n_rows();
    let scale: Vec<f64> = inverse_diagonal.iter().map(|m| m.sqrt()).collect();
    let norm = |v: &[f64]| v.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut v: Vec<f64> = (0..n)
        .map(|i| ((i * 7919 + 13) % 1009) as f64 / 1009.0 - 0.5)
        .collect();
    let first = norm(&v);
    v.iter_mut().for_each(|v| *v /= first);
    let mut previous = vec![0.0; n];
    let mut scaled = vec![0.0; n];
    let mut w = vec![0.0; n];
    let (mut alphas, mut betas) = (Vec::new(), Vec::new());
    let mut beta = 0.0;
    for _ in 0..LANCZOS_STEPS.min(n) {
        scaled
            .iter_mut()
            .zip(&v)
            .zip(&scale)
            .for_each(|((s, v), c)| *s = v * c);
        a.apply(&scaled, &mut w);
        w.iter_mut().zip(&scale).for_each(|(w, c)| *w *= c);
        let alpha: f64 = w.iter().zip(&v).map(|(w, v)| w * v).sum();
        w.iter_mut()
            .zip(&v)
            .zip(&previous)
            .for_each(|((w, v), p)| *w -= alpha * v + beta * p);
        alphas.push(alpha);
        beta = norm(&w);
        if beta <= 1e-12 * alpha.abs() {
            break;
        }
        betas.push(beta);
        previous.copy_from_slice(&v);
        v.iter_mut().zip(&w).for_each(|(v, w)| *v = w / beta);
    }
    let k = alphas.len();
    let t = DMatrix::from_fn(k, k, |i, j| {
        if i == j {
            alphas[i]
        } else if i + 1 == j {
            betas[i]
        } else if j + 1 == i {
            betas[j]
        } else {
            0.0
        }
    });
    t.symmetric_eigen()
        .eigenvalues
        .iter()
        .fold(0.0, |m: f64, &l| m.max(l))
}

/// Lanczos steps of [`lanczos_max`].
const LANCZOS_STEPS: usize = 30;

/// `ρ(D⁻¹A)` by 20 power iterations (similar to the symmetric `D^{-1/2} A D^{-1/2}`).
fn spectral_radius(a: &CsrMatrix, inverse_diagonal: &[f64]) -> f64 {
    let n = a.n_rows();
    let mut x: Vec<f64> = (0..n).map(|i| 1.0 + ((i * 7919) % 101) as f64 / 101.0).collect();
    let mut y = vec![0.0; n];
    let mut rho = 1.0;
    for _ in 0..20 {
        a.apply(&x, &mut y);
        y.iter_mut().zip(inverse_diagonal).for_each(|(y, m)| *y *= m);
        let norm_y = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        let norm_x = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm_y == 0.0 || norm_x == 0.0 {
            break;
        }
        rho = norm_y / norm_x;
        std::mem::swap(&mut x, &mut y);
    }
    rho
}

/// `P = T − ω D⁻¹ (A T)`; the pattern of `T` lies in that of `A T` (the diagonal of `A` is
/// stored).
fn smooth(t: &CsrMatrix, at: &CsrMatrix, inverse_diagonal: &[f64], omega: f64) -> CsrMatrix {
    let mut values = at.values().to_vec();
    for (i, m) in inverse_diagonal.iter().enumerate() {
        let range = at.offsets()[i]..at.offsets()[i + 1];
        let columns = &at.indices()[range.clone()];
        for (v, &j) in values[range].iter_mut().zip(columns) {
            *v = t.get(i, j as usize) - omega * m * *v;
        }
    }
    CsrMatrix::from_parts(
        at.n_cols(),
        at.offsets().to_vec(),
        at.indices().to_vec(),
        values,
    )
}

/// The sparse product `A B`, row by row with a dense accumulator (serial within a row, so the
/// result does not depend on the thread count).
pub(crate) fn multiply(a: &CsrMatrix, b: &CsrMatrix) -> CsrMatrix {
    assert_eq!(a.n_cols(), b.n_rows(), "inner dimensions");
    let n = a.n_rows();
    let m = b.n_cols();
    let blocks: Vec<(Vec<usize>, Vec<u32>, Vec<f64>)> = (0..n.div_ceil(ROWS))
        .into_par_iter()
        .map_init(
            || (vec![0.0f64; m], vec![false; m]),
            |(accumulator, seen), block| {
                let mut lengths = Vec::with_capacity(ROWS);
                let mut columns: Vec<u32> = Vec::new();
                let mut values = Vec::new();
                for i in block * ROWS..((block + 1) * ROWS).min(n) {
                    let start = columns.len();
                    let (a_columns, a_values) = a.row(i);
                    for (&k, &a_ik) in a_columns.iter().zip(a_values) {
                        let (b_columns, b_values) = b.row(k as usize);
                        for (&j, &b_kj) in b_columns.iter().zip(b_values) {
                            if !seen[j as usize] {
                                seen[j as usize] = true;
                                columns.push(j);
                            }
                            accumulator[j as usize] += a_ik * b_kj;
                        }
                    }
                    let row = &mut columns[start..];
                    row.sort_unstable();
                    for &j in row.iter() {
                        values.push(accumulator[j as usize]);
                        accumulator[j as usize] = 0.0;
                        seen[j as usize] = false;
                    }
                    lengths.push(columns.len() - start);
                }
                (lengths, columns, values)
            },
        )
        .collect();
    let nnz = blocks.iter().map(|b| b.1.len()).sum();
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0);
    let mut indices = Vec::with_capacity(nnz);
    let mut values = Vec::with_capacity(nnz);
    for (lengths, block_columns, block_values) in blocks {
        for length in lengths {
            offsets.push(offsets.last().copied().unwrap_or(0) + length);
        }
        indices.extend(block_columns);
        values.extend(block_values);
    }
    CsrMatrix::from_parts(m, offsets, indices, values)
}

/// The pseudo-inverse of a small symmetric matrix (eigenvalues below `1e-12 λ_max` dropped).
fn pseudo_inverse(a: &CsrMatrix) -> DMatrix<f64> {
    let n = a.n_rows();
    let mut dense = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        let (columns, values) = a.row(i);
        for (&j, &v) in columns.iter().zip(values) {
            // Symmetrised: the Galerkin product is symmetric up to round-off.
            dense[(i, j as usize)] += 0.5 * v;
            dense[(j as usize, i)] += 0.5 * v;
        }
    }
    let eigen = dense.symmetric_eigen();
    let largest = eigen.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let inverse = eigen.eigenvalues.map(|l| {
        if l.abs() > 1e-12 * largest {
            1.0 / l
        } else {
            0.0
        }
    });
    let v = &eigen.eigenvectors;
    v * DMatrix::from_diagonal(&inverse) * v.transpose()
}

fn dense_apply<T: Block>(m: &DMatrix<f64>, b: &[T], x: &mut [T]) {
    for (i, x) in x.iter_mut().enumerate() {
        let mut s = T::zero();
        for (j, b) in b.iter().enumerate() {
            s += *b * m[(i, j)];
        }
        *x = s;
    }
}
