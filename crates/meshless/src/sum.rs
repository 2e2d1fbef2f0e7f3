//! Reductions whose result does not depend on the number of threads.
//!
//! A floating-point sum depends on the order of its terms. `par_iter().sum()` splits its range
//! adaptively, by the number of threads and by work stealing, so its last bits change with the
//! thread count. Here the range is cut into chunks of the fixed size [`CHUNK`]; each chunk is
//! summed in index order (in parallel across chunks), and the chunk sums are added in chunk
//! order. The association is thus a function of `n` alone: results are bit-identical for any
//! number of threads, and cost the same as a parallel sum.

use rayon::prelude::*;

/// Terms per chunk of a deterministic reduction.
pub const CHUNK: usize = 4096;

/// `combine`-reduction of `term(0), …, term(n − 1)` from `identity`, associated as fixed chunks
/// of [`CHUNK`] terms in index order, whatever the number of threads.
pub fn deterministic_reduce<T, F, C>(n: usize, identity: T, term: F, combine: C) -> T
where
    T: Copy + Send + Sync,
    F: Fn(usize) -> T + Sync,
    C: Fn(T, T) -> T + Sync,
{
    let chunks: Vec<T> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            (c * CHUNK..((c + 1) * CHUNK).min(n)).fold(identity, |acc, i| combine(acc, term(i)))
        })
        .collect();
    chunks.into_iter().fold(identity, &combine)
}

/// `Σ_{i<n} term(i)`, bit-identical for any number of threads (see the module documentation).
pub fn deterministic_sum<F>(n: usize, term: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    deterministic_reduce(n, 0.0, term, |a, b| a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_are_bit_identical_across_thread_counts() {
        let term =
            |i: usize| ((i as f64) * 0.618_033_988_75).sin() * 10f64.powi((i % 17) as i32 - 8);
        let n = 100_003;
        let results: Vec<u64> = [1, 2, 3, 4]
            .iter()
            .map(|&threads| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| deterministic_sum(n, term)).to_bits()
            })
            .collect();
        assert!(results.windows(2).all(|w| w[0] == w[1]), "{results:?}");
        // Agrees with a plain sum to round-off, and is exact on small integers.
        let sequential: f64 = (0..n).map(term).sum();
        let parallel = f64::from_bits(results[0]);
        assert!(
            (parallel - sequential).abs() <= 1e-12 * (0..n).map(|i| term(i).abs()).sum::<f64>()
        );
        assert_eq!(deterministic_sum(10_000, |i| i as f64), 49_995_000.0);
        assert_eq!(deterministic_sum(0, |i| i as f64), 0.0);
        let pair = deterministic_reduce(
            10,
            (0.0, 0.0),
            |i| (i as f64, 1.0),
            |a, b| (a.0 + b.0, a.1 + b.1),
        );
        assert_eq!(pair, (45.0, 10.0));
    }
}
