//! The exterior algebra `Λ^p(R^n)` for `n ≤ 3` (digest §2.2): a p-form is stored by its
//! coefficients on the basis `e_I`, `I` an increasing multi-index of length `p`, ordered
//! lexicographically (for `n = 3`, `p = 2`: `e_12, e_13, e_23`). `C(n, p) ≤ 3` for `n ≤ 3`, so
//! a form fits in `[T; 3]`; unused slots are zero.

use super::scalar::Real;

/// The coefficients of a p-form on the lexicographic basis `e_I` (at most three).
pub type Form<T> = [T; 3];

/// Largest embedding dimension the fixed-size exterior algebra supports.
pub const MAX_DIMENSION: usize = 3;

/// Basis multi-indices of `Λ^p(R^n)` as bit masks (bit `i` set when `e_{i+1}` is a factor).
const BASES: [[&[u8]; 4]; 4] = [
    [&[0], &[], &[], &[]],
    [&[0], &[1], &[], &[]],
    [&[0], &[1, 2], &[3], &[]],
    [&[0], &[1, 2, 4], &[3, 5, 6], &[7]],
];

/// The zero form.
pub fn zero<T: Real>() -> Form<T> {
    [T::constant(0.0); 3]
}

/// The 0-form `1`.
pub fn one<T: Real>() -> Form<T> {
    let mut form = zero();
    form[0] = T::constant(1.0);
    form
}

/// One term `ω_src (v_j) e_j ∧ e_src = sign · v_j ω_src e_dst` of a wedge product.
#[derive(Clone, Copy)]
struct WedgeTerm {
    source: usize,
    axis: usize,
    target: usize,
    positive: bool,
}

const NO_TERM: WedgeTerm = WedgeTerm {
    source: 0,
    axis: 0,
    target: 0,
    positive: true,
};

/// The terms of `v ∧ ω` for `ω ∈ Λ^p(R^n)`: `e_j ∧ e_I = (−1)^{#{i ∈ I : i < j}} e_{I ∪ j}`.
const fn wedge_terms(n: usize, p: usize) -> ([WedgeTerm; 6], usize) {
    let mut terms = [NO_TERM; 6];
    let mut count = 0;
    if p >= n {
        return (terms, 0);
    }
    let source = BASES[n][p];
    let target = BASES[n][p + 1];
    let mut s = 0;
    while s < source.len() {
        let mask = source[s];
        let mut j = 0;
        while j < n {
            let bit = 1u8 << j;
            if mask & bit == 0 {
                let swaps = (mask & (bit - 1)).count_ones();
                let mut t = 0;
                while target[t] != mask | bit {
                    t += 1;
                }
                terms[count] = WedgeTerm {
                    source: s,
                    axis: j,
                    target: t,
                    positive: swaps % 2 == 0,
                };
                count += 1;
            }
            j += 1;
        }
        s += 1;
    }
    (terms, count)
}

const fn wedge_tables() -> [[([WedgeTerm; 6], usize); 4]; 4] {
    let mut tables = [[([NO_TERM; 6], 0); 4]; 4];
    let mut n = 0;
    while n < 4 {
        let mut p = 0;
        while p < 4 {
            tables[n][p] = wedge_terms(n, p);
            p += 1;
        }
        n += 1;
    }
    tables
}

const WEDGE_TABLES: [[([WedgeTerm; 6], usize); 4]; 4] = wedge_tables();

/// `v ∧ ω` for a vector `v ∈ R^n` (on the left) and a p-form `ω`; the result has grade `p + 1`.
#[inline]
pub fn wedge<T: Real, const N: usize>(p: usize, v: &[T; N], omega: &Form<T>) -> Form<T> {
    let (terms, count) = &WEDGE_TABLES[N][p];
    let mut out = zero();
    for term in &terms[..*count] {
        let product = v[term.axis] * omega[term.source];
        if term.positive {
            out[term.target] += product;
        } else {
            out[term.target] += -product;
        }
    }
    out
}

/// `⟨ω, η⟩`, the inner product induced by the orthonormal basis `e_I`.
pub fn inner<T: Real>(omega: &Form<T>, eta: &Form<T>) -> T {
    omega[0] * eta[0] + omega[1] * eta[1] + omega[2] * eta[2]
}

/// `a ω + b η`.
pub fn combine<T: Real>(a: T, omega: &Form<T>, b: T, eta: &Form<T>) -> Form<T> {
    [
        a * omega[0] + b * eta[0],
        a * omega[1] + b * eta[1],
        a * omega[2] + b * eta[2],
    ]
}

/// `ω + s η`.
pub fn add_scaled<T: Real>(omega: &mut Form<T>, s: T, eta: &Form<T>) {
    for (o, &e) in omega.iter_mut().zip(eta) {
        *o += s * e;
    }
}

/// The vector area of an `(n−1)`-form, `Γ_i = ⟨e_i ∧ V, vol_n⟩` (digest §0).
pub fn vector_area<T: Real, const N: usize>(volume: &Form<T>) -> [T; N] {
    std::array::from_fn(|i| {
        let mut unit = [T::constant(0.0); N];
        unit[i] = T::constant(1.0);
        wedge(N - 1, &unit, volume)[0]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hodge_map_matches_the_digest_conventions() {
        // 2-D: V = (Vx, Vy) gives Γ = (Vy, −Vx).
        let g: [f64; 2] = vector_area(&[2.0, 3.0, 0.0]);
        assert_eq!(g, [3.0, -2.0]);
        // 3-D: V = a e23 + b e31 + c e12 = c e12 − b e13 + a e23 gives Γ = (a, b, c).
        let (a, b, c) = (1.0, 2.0, 3.0);
        let g: [f64; 3] = vector_area(&[c, -b, a]);
        assert_eq!(g, [a, b, c]);
    }

    #[test]
    fn wedge_is_antisymmetric_and_gives_the_cross_product() {
        let u = [1.0, 2.0, 3.0];
        let v = [-1.0, 0.5, 4.0];
        let uv = wedge(1, &u, &wedge(0, &v, &one()));
        let vu = wedge(1, &v, &wedge(0, &u, &one()));
        for k in 0..3 {
            assert_eq!(uv[k], -vu[k]);
        }
        // u ∧ v as a 2-form: its vector area is u × v.
        let g: [f64; 3] = vector_area(&uv);
        let cross = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        assert_eq!(g, cross);
        let volume = wedge(
            2,
            &[0.0, 0.0, 1.0],
            &wedge(1, &[0.0, 1.0, 0.0], &wedge(0, &[1.0, 0.0, 0.0], &one())),
        );
        assert_eq!(volume[0], -1.0, "e3 ∧ e2 ∧ e1 = −e123");
    }
}
