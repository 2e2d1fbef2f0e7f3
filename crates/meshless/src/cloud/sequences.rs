//! Point sequences in the unit cube `[0,1)^D`: Cartesian lattices, Halton, Hammersley, seeded
//! uniform random numbers.
//!
//! The random generator is SplitMix64, written here rather than taken from a crate so that a
//! seed gives the same cloud in every version of the library (a reproducibility promise that
//! general-purpose RNG crates do not make for their default generators).

/// The first primes, the Halton bases of the first coordinates.
const PRIMES: [u64; 8] = [2, 3, 5, 7, 11, 13, 17, 19];

/// Van der Corput radical inverse of `index` in `base`: the digits of `index` mirrored about
/// the radix point.
pub fn radical_inverse(mut index: u64, base: u64) -> f64 {
    let inverse_base = 1.0 / base as f64;
    let mut factor = inverse_base;
    let mut value = 0.0;
    while index > 0 {
        value += (index % base) as f64 * factor;
        index /= base;
        factor *= inverse_base;
    }
    value
}

/// Halton point number `index` in `[0,1)^D`: coordinate `a` is the radical inverse in the
/// `a`-th prime.
///
/// # Panics
/// If `D > 8`.
pub fn halton<const D: usize>(index: u64) -> [f64; D] {
    assert!(
        D <= PRIMES.len(),
        "Halton points are implemented up to {} dimensions",
        PRIMES.len()
    );
    std::array::from_fn(|a| radical_inverse(index, PRIMES[a]))
}

/// Point `index` of the `count`-point Hammersley set: `((index + ½)/count, Halton_{D−1}(index))`.
///
/// # Panics
/// If `D > 9`.
pub fn hammersley<const D: usize>(index: u64, count: u64) -> [f64; D] {
    assert!(
        D <= PRIMES.len() + 1,
        "Hammersley points are implemented up to 9 dimensions"
    );
    std::array::from_fn(|a| {
        if a == 0 {
            (index as f64 + 0.5) / count as f64
        } else {
            radical_inverse(index, PRIMES[a - 1])
        }
    })
}

/// SplitMix64 (Steele, Lea and Flood 2014): a small, fast generator with a fixed definition.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator started from `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in `[0, 1)` with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radical_inverse_mirrors_digits() {
        assert_eq!(radical_inverse(1, 2), 0.5);
        assert_eq!(radical_inverse(6, 2), 0.375); // 110 -> 0.011
        assert!((radical_inverse(5, 3) - 7.0 / 9.0).abs() < 1e-15); // 12 -> 0.21
    }

    #[test]
    fn halton_is_low_discrepancy_in_every_quadrant() {
        let counts = (1..=4096u64).fold([0usize; 4], |mut c, k| {
            let p = halton::<2>(k);
            c[(p[0] >= 0.5) as usize + 2 * (p[1] >= 0.5) as usize] += 1;
            c
        });
        for c in counts {
            assert!((c as i64 - 1024).abs() <= 4, "{counts:?}");
        }
    }

    #[test]
    fn splitmix_is_reproducible_and_uniform() {
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        let draws: Vec<f64> = (0..10000).map(|_| a.next_f64()).collect();
        assert!(draws.iter().all(|&x| x == b.next_f64() && (0.0..1.0).contains(&x)));
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        assert!((mean - 0.5).abs() < 0.01);
    }
}
