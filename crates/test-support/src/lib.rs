//! Helpers the gtd test suites share instead of copying them: a seeded [`SplitMix64`]
//! generator for reproducible random inputs, and [`data_dir`] / [`data_file`], which find the
//! real clouds of `shared/data` (used by the suites `cargo xtask realdata` runs), and a small
//! COPC writer ([`copc::write_copc`]) for the COPC reader's tests. A
//! dev-dependency only: no library of the project depends on it.
//!
//! The data folder is `$GTD_DATA_DIR` when set, else `shared/data` beside the repository
//! (`<workspace>/../shared/data`, which also resolves from a worktree under `/work/wt/NAME`
//! through the `shared` link there).
//!
//! ```rust
//! use gtd_test_support::SplitMix64;
//! let mut a = SplitMix64::new(7);
//! let mut b = SplitMix64::new(7);
//! assert_eq!(a.next_u64(), b.next_u64());
//! let u = a.uniform();
//! assert!((0.0..1.0).contains(&u));
//! assert!((2.0..3.0).contains(&a.range(2.0, 3.0)));
//! ```

use std::path::PathBuf;

pub mod copc;

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny, fast, seeded generator; enough for test
/// inputs, not for cryptography.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator whose stream is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// `true` with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }
    /// Standard normal by Box–Muller (one of the pair; two uniforms per call).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]: keeps ln finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The real-data folder: `$GTD_DATA_DIR`, else `shared/data` beside the repository.
pub fn data_dir() -> PathBuf {
    std::env::var_os("GTD_DATA_DIR").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")),
        PathBuf::from,
    )
}

/// The real-data file `name`.
///
/// # Panics
/// When the file is missing (these helpers are for tests: the message says which file).
pub fn data_file(name: &str) -> PathBuf {
    let path = data_dir().join(name);
    assert!(path.is_file(), "missing real-data file {}", path.display());
    path
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn first_outputs_of_the_reference_stream() {
        // SplitMix64 from seed 0: the published first value.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
    }

    proptest! {
        #[test]
        fn uniform_and_range_stay_in_bounds(seed in any::<u64>(), lo in -1e3f64..1e3, w in 1e-3f64..1e3) {
            let mut r = SplitMix64::new(seed);
            for _ in 0..64 {
                let u = r.uniform();
                prop_assert!((0.0..1.0).contains(&u));
                let x = r.range(lo, lo + w);
                prop_assert!(x >= lo && x <= lo + w);
                prop_assert!(r.gaussian().is_finite());
            }
        }
    }
}
