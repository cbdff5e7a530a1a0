//! Statistical toolbox for the validation suite and the engines' statistical
//! tests: pure functions on slices, one file per test.
//!
//! - `summary.rs`: [`Summary`] (mean, variance, standard error);
//! - `welch.rs`: [`welch`], Welch's two-sample test of equal means;
//! - `holm.rs`: [`holm_adjusted`], Holm-Bonferroni for a family of tests;
//! - `ks.rs`: [`ks_two_sample`], two-sample Kolmogorov-Smirnov (the
//!   statistic exact in integers, the p-value from `statrs`);
//! - `anderson_darling.rs`: [`anderson_darling`], the k-sample test with its
//!   saddlepoint p-value;
//! - `chi2.rs`: [`chi2_homogeneity`] of pooled counts, and
//!   [`integer_counts`] to build its table;
//! - `rao_scott.rs`: [`rao_scott_homogeneity`], the same test when the
//!   observations come in clusters (the clusters of one replica).
//!
//! Only what no crate does is written here; the distributions (Student t,
//! normal, chi-square, the Kolmogorov law and the exact two-sample KS law)
//! come from `statrs`. The one-sample KS test is `statrs`'s own
//! (`statrs::stats_tests::ks_test::ks_onesample`), used directly by the tests
//! of the engines.
//!
//! Conventions:
//! - Every p-value is the probability, under H0, of a statistic at least as
//!   extreme as the one observed; Welch and KS are two-sided. A test
//!   *rejects* at level `alpha` when `p_value <= alpha`.
//! - Inputs are validated: NaN is an error everywhere except in
//!   [`Summary::of`], which skips NaN values and reports how many it skipped
//!   (observables such as a mean over an empty set of aggregates are NaN by
//!   construction). Infinite values are an error where they would enter
//!   arithmetic (means) and allowed where only their rank matters
//!   (two-sample KS, Anderson-Darling).
//!
//! Costs are stated in each file: O(n) for summaries and chi-square,
//! O(N log N) for the rank tests, plus a fixed saddlepoint solve (about 10^5
//! floating-point operations) per Anderson-Darling p-value.

mod anderson_darling;
mod chi2;
mod holm;
mod ks;
mod rao_scott;
mod summary;
mod welch;

pub use anderson_darling::{AndersonDarling, anderson_darling};
pub use chi2::{ChiSquare, MIN_EXPECTED, chi2_homogeneity, integer_counts};
pub use holm::holm_adjusted;
pub use ks::{KS_EXACT_MAX_PRODUCT, Ks, KsMethod, ks_two_sample};
pub use rao_scott::{RaoScott, rao_scott_homogeneity};
pub use summary::Summary;
pub use welch::{Welch, welch};

use thiserror::Error;

/// Why a statistical function refused its input. Each variant names the test
/// (`test`) and carries the offending value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StatsError {
    /// Too few observations (or samples, or categories) for the test.
    #[error("{test}: needs at least {needed} {what}, got {got}")]
    TooFew {
        /// The function that refused.
        test: &'static str,
        /// What was counted ("values", "samples", ...).
        what: &'static str,
        /// The minimum required.
        needed: usize,
        /// What was supplied.
        got: usize,
    },
    /// An input value that the test cannot use (NaN, infinity, a probability
    /// outside [0, 1], ...).
    #[error("{test}: {what}[{index}] = {value} is invalid: {reason}")]
    InvalidValue {
        /// The function that refused.
        test: &'static str,
        /// Which input ("sample a", "p_values", ...).
        what: &'static str,
        /// Position of the value in that input.
        index: usize,
        /// The value itself.
        value: f64,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A scalar parameter out of its range.
    #[error("{test}: parameter {name} = {value} must be {expected}")]
    InvalidParameter {
        /// The function that refused.
        test: &'static str,
        /// Parameter name.
        name: &'static str,
        /// Supplied value.
        value: f64,
        /// The allowed range, in words.
        expected: &'static str,
    },
    /// Rows of a contingency table with different lengths.
    #[error("{test}: row {row} has {got} columns, row 0 has {expected}")]
    RaggedTable {
        /// The function that refused.
        test: &'static str,
        /// The first offending row.
        row: usize,
        /// Its length.
        got: usize,
        /// The length of row 0.
        expected: usize,
    },
    /// A contingency-table row (one sample) with no observations.
    #[error("{test}: row {row} has no observations")]
    EmptyRow {
        /// The function that refused.
        test: &'static str,
        /// The empty row.
        row: usize,
    },
    /// All pooled observations are equal, so the rank statistic is undefined.
    #[error("{test}: all {n} observations are equal; the statistic is undefined")]
    NoSpread {
        /// The function that refused.
        test: &'static str,
        /// Number of observations.
        n: usize,
    },
    /// After pooling sparse categories, too few bins (degrees of freedom) remain.
    #[error(
        "{test}: {bins} bin(s) left after pooling to expected count >= {min_expected}, \
         need {needed}"
    )]
    TooFewBins {
        /// The function that refused.
        test: &'static str,
        /// Bins left after pooling.
        bins: usize,
        /// The pooling threshold used.
        min_expected: f64,
        /// Bins needed for at least one degree of freedom.
        needed: usize,
    },
}

fn invalid(
    test: &'static str,
    what: &'static str,
    index: usize,
    value: f64,
    reason: &'static str,
) -> StatsError {
    StatsError::InvalidValue {
        test,
        what,
        index,
        value,
        reason,
    }
}

fn too_few(test: &'static str, what: &'static str, needed: usize, got: usize) -> StatsError {
    StatsError::TooFew {
        test,
        what,
        needed,
        got,
    }
}

/// Error on the first NaN of `xs` (infinities are allowed: rank tests only).
fn reject_nan(test: &'static str, what: &'static str, xs: &[f64]) -> Result<(), StatsError> {
    match xs.iter().position(|x| x.is_nan()) {
        Some(i) => Err(invalid(test, what, i, xs[i], "NaN")),
        None => Ok(()),
    }
}

/// Sorted copy of a NaN-free slice.
fn sorted(xs: &[f64]) -> Vec<f64> {
    let mut v = xs.to_vec();
    v.sort_unstable_by(f64::total_cmp);
    v
}

/// Shared helpers of the tests of this folder.
#[cfg(test)]
mod testing {
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, Exp};
    use rand_xoshiro::Xoshiro256PlusPlus;
    use statrs::distribution::{Binomial, DiscreteCDF};

    pub fn rng(seed: u64) -> Xoshiro256PlusPlus {
        Xoshiro256PlusPlus::seed_from_u64(seed)
    }

    pub fn exp_sample(r: &mut Xoshiro256PlusPlus, rate: f64, n: usize) -> Vec<f64> {
        let e = Exp::new(rate).unwrap();
        (0..n).map(|_| e.sample(r)).collect()
    }

    pub fn normal_sample(r: &mut Xoshiro256PlusPlus, mean: f64, n: usize) -> Vec<f64> {
        let e = rand_distr::Normal::new(mean, 1.0).unwrap();
        (0..n).map(|_| e.sample(r)).collect()
    }

    /// Draw `n` categories from `probs` (by inversion) and count them.
    pub fn multinomial(r: &mut Xoshiro256PlusPlus, probs: &[f64], n: usize) -> Vec<u64> {
        let mut counts = vec![0u64; probs.len()];
        for _ in 0..n {
            let u: f64 = r.random();
            let mut acc = 0.0;
            let mut cat = probs.len() - 1;
            for (j, &p) in probs.iter().enumerate() {
                acc += p;
                if u < acc {
                    cat = j;
                    break;
                }
            }
            counts[cat] += 1;
        }
        counts
    }

    const REPS: u64 = 200;

    /// Calibration check: over REPS independent H0 replicates, the number of
    /// rejections at alpha = 0.05 must lie in the central 99.9% band of
    /// Binomial(REPS, 0.05) (significance level 0.001 for an exactly
    /// calibrated test; a discrete or conservative test sits in the lower
    /// part of the band).
    pub fn assert_calibrated(name: &str, mut p_of_rep: impl FnMut(u64) -> f64) {
        let rejected = (0..REPS).filter(|&rep| p_of_rep(rep) <= 0.05).count() as u64;
        let band = Binomial::new(0.05, REPS).unwrap();
        let (lo, hi) = (band.inverse_cdf(0.0005), band.inverse_cdf(0.9995));
        assert!(
            (lo..=hi).contains(&rejected),
            "{name}: {rejected}/{REPS} rejected at 0.05, band [{lo}, {hi}]"
        );
    }
}
