//! Preconditioned Krylov methods: conjugate gradients for symmetric positive (semi-)definite
//! operators, on blocks of right-hand sides, and BiCGStab for general ones.
//!
//! Both stop when the residual `r = b − K x` reaches an absolute target in a [`ResidualNorm`]
//! (the recurrence residual: a direct evaluation would cost one more application per
//! iteration), fail with [`SolveError::NoConvergence`] at their iteration limit and with
//! [`SolveError::Breakdown`] when a recurrence cannot continue; they never return an answer
//! that missed its target.

use super::block::{axpy, dots, Block, CHUNK};
use super::null_space::NullSpace;
use super::operator::{LinearOperator, ResidualNorm};
use super::preconditioner::Preconditioner;
use super::SolveError;
use rayon::prelude::*;

/// When a Krylov method stops.
#[derive(Debug, Clone, Copy)]
pub struct KrylovParams<'a> {
    /// Stop once the residual norm is at most this value (absolute).
    pub target: f64,
    /// Fail after this many iterations.
    pub max_iterations: usize,
    /// The norm of the residual.
    pub norm: ResidualNorm<'a>,
    /// A null space of a singular, consistent `K`: the right-hand side and every preconditioned
    /// residual are projected onto its complement, so the iterates stay in the range of `K`.
    pub null_space: Option<&'a NullSpace>,
}

/// What a Krylov method did.
#[derive(Debug, Clone, PartialEq)]
pub struct KrylovSolution<T> {
    /// The iterate (starting from zero).
    pub x: Vec<T>,
    /// Iterations, each one application of `K` (CG) or two (BiCGStab).
    pub iterations: usize,
    /// The final residual norm.
    pub residual_norm: f64,
}

/// Preconditioned conjugate gradients on `K x = b` from `x = 0`, one recurrence per right-hand
/// side of the block, one application of `K` and of `M` per iteration for all of them.
///
/// A right-hand side whose residual vanished exactly, or whose curvature `pᵀKp` is not positive
/// (round-off on a semi-definite `K`), stops moving while the others go on.
///
/// # Errors
/// [`SolveError::NoConvergence`] after `params.max_iterations` iterations;
/// [`SolveError::Breakdown`] when no right-hand side can move and the target is not reached
/// (`K` or `M` is not positive definite on the residual).
///
/// # Panics
/// If `b` does not match `K`'s dimension.
#[track_caller]
pub fn conjugate_gradient<T: Block>(
    k: &impl LinearOperator<T>,
    m: &impl Preconditioner<T>,
    b: &[T],
    params: &KrylovParams<'_>,
) -> Result<KrylovSolution<T>, SolveError> {
    let n = k.dimension();
    assert_eq!(b.len(), n, "one right-hand side row per operator row");
    let mut r = b.to_vec();
    if let Some(null_space) = params.null_space {
        null_space.project(&mut r);
    }
    let mut x = vec![T::zero(); n];
    let mut z = vec![T::zero(); n];
    let precondition = |r: &[T], z: &mut [T]| {
        m.apply(r, z);
        if let Some(null_space) = params.null_space {
            null_space.project(z);
        }
    };
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut kp = vec![T::zero(); n];
    let mut gamma = dots(&r, &z);
    let mut norm = params.norm.of(&r);
    let mut iterations = 0;
    while norm > params.target {
        if iterations == params.max_iterations {
            return Err(SolveError::NoConvergence {
                kind: "cg",
                iterations,
                residual: norm,
            });
        }
        k.apply(&p, &mut kp);
        let curvature = dots(&p, &kp);
        let mut moving = false;
        let step = T::from_fn(|a| {
            let (g, c) = (gamma.component(a), curvature.component(a));
            if c > 0.0 && g > 0.0 {
                moving = true;
                g / c
            } else {
                0.0
            }
        });
        if !moving {
            return Err(SolveError::Breakdown {
                kind: "cg",
                iteration: iterations + 1,
                residual: norm,
            });
        }
        axpy(step, &p, &mut x);
        r.par_iter_mut()
            .with_min_len(CHUNK)
            .zip(&kp)
            .for_each(|(r, q)| *r -= q.component_mul(&step));
        precondition(&r, &mut z);
        let next_gamma = dots(&r, &z);
        let beta = T::from_fn(|a| {
            let g = gamma.component(a);
            if g > 0.0 {
                next_gamma.component(a) / g
            } else {
                0.0
            }
        });
        p.par_iter_mut()
            .with_min_len(CHUNK)
            .zip(&z)
            .for_each(|(p, z)| *p = *z + p.component_mul(&beta));
        gamma = next_gamma;
        norm = params.norm.of(&r);
        iterations += 1;
    }
    Ok(KrylovSolution {
        x,
        iterations,
        residual_norm: norm,
    })
}

/// Right-preconditioned BiCGStab on `K x = b` from `x = 0` (one right-hand side).
///
/// # Errors
/// [`SolveError::NoConvergence`] after `params.max_iterations` iterations;
/// [`SolveError::Breakdown`] on a vanishing inner product.
///
/// # Panics
/// If `b` does not match `K`'s dimension.
#[track_caller]
pub fn bicgstab(
    k: &impl LinearOperator<f64>,
    m: &impl Preconditioner<f64>,
    b: &[f64],
    params: &KrylovParams<'_>,
) -> Result<KrylovSolution<f64>, SolveError> {
    let n = k.dimension();
    assert_eq!(b.len(), n, "one right-hand side row per operator row");
    let norm = |r: &[f64]| params.norm.of(r);
    let mut x = vec![0.0; n];
    let mut r = b.to_vec();
    let mut residual_norm = norm(&r);
    if residual_norm <= params.target {
        return Ok(KrylovSolution {
            x,
            iterations: 0,
            residual_norm,
        });
    }
    let shadow = r.clone();
    let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
    let mut v = vec![0.0; n];
    let mut p = vec![0.0; n];
    let mut y = vec![0.0; n];
    let mut s = vec![0.0; n];
    let mut z = vec![0.0; n];
    let mut t = vec![0.0; n];
    let breakdown = |iteration, residual| SolveError::Breakdown {
        kind: "bicgstab",
        iteration,
        residual,
    };
    for iteration in 1..=params.max_iterations {
        let rho_next = dots(&shadow, &r);
        if rho_next == 0.0 || omega == 0.0 {
            return Err(breakdown(iteration, residual_norm));
        }
        let beta = (rho_next / rho) * (alpha / omega);
        rho = rho_next;
        p.par_iter_mut()
            .zip(&r)
            .zip(&v)
            .for_each(|((p, r), v)| *p = r + beta * (*p - omega * v));
        m.apply(&p, &mut y);
        k.apply(&y, &mut v);
        let sv = dots(&shadow, &v);
        if sv == 0.0 {
            return Err(breakdown(iteration, residual_norm));
        }
        alpha = rho / sv;
        s.par_iter_mut()
            .zip(&r)
            .zip(&v)
            .for_each(|((s, r), v)| *s = r - alpha * v);
        let s_norm = norm(&s);
        if s_norm <= params.target {
            axpy(alpha, &y, &mut x);
            return Ok(KrylovSolution {
                x,
                iterations: iteration,
                residual_norm: s_norm,
            });
        }
        m.apply(&s, &mut z);
        k.apply(&z, &mut t);
        let tt = dots(&t, &t);
        omega = if tt > 0.0 { dots(&t, &s) / tt } else { 0.0 };
        x.par_iter_mut()
            .zip(&y)
            .zip(&z)
            .for_each(|((x, y), z)| *x += alpha * y + omega * z);
        r.par_iter_mut()
            .zip(&s)
            .zip(&t)
            .for_each(|((r, s), t)| *r = s - omega * t);
        residual_norm = norm(&r);
        if residual_norm <= params.target {
            return Ok(KrylovSolution {
                x,
                iterations: iteration,
                residual_norm,
            });
        }
    }
    Err(SolveError::NoConvergence {
        kind: "bicgstab",
        iterations: params.max_iterations,
        residual: residual_norm,
    })
}
