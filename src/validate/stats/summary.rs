//! Sample summaries: size, mean, unbiased variance and standard error of the
//! mean, the inputs of the Welch test and of every reported effect size.
//!
//! No hypothesis is tested here. NaN values are skipped and counted
//! (observables undefined for a replica); an infinite value is an error.
//! Cost: two passes, O(n).

use super::{StatsError, invalid, too_few};
use serde::Serialize;

/// Sample size, mean, sample variance and standard error of the mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Number of values used (NaN values excluded).
    pub n: usize,
    /// Number of NaN values skipped.
    pub n_nan: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Unbiased sample variance (divisor n - 1).
    pub var: f64,
    /// Standard error of the mean, sqrt(var / n).
    pub se: f64,
}

impl Summary {
    /// Summarise `xs`, skipping NaN values (counted in `n_nan`).
    ///
    /// Errors: an infinite value, or fewer than 2 non-NaN values. Two-pass
    /// algorithm (mean, then centred squares), O(n).
    pub fn of(xs: &[f64]) -> Result<Summary, StatsError> {
        const TEST: &str = "Summary::of";
        if let Some(i) = xs.iter().position(|x| x.is_infinite()) {
            return Err(invalid(TEST, "xs", i, xs[i], "infinite"));
        }
        let n_nan = xs.iter().filter(|x| x.is_nan()).count();
        let n = xs.len() - n_nan;
        if n < 2 {
            return Err(too_few(TEST, "non-NaN values", 2, n));
        }
        let finite = || xs.iter().copied().filter(|x| !x.is_nan());
        let mean = finite().sum::<f64>() / n as f64;
        let var = finite().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
        Ok(Summary {
            n,
            n_nan,
            mean,
            var,
            se: (var / n as f64).sqrt(),
        })
    }

    /// Sample standard deviation, sqrt(var).
    pub fn sd(&self) -> f64 {
        self.var.sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn summary_known_values_and_nan_skipping() {
        let s = Summary::of(&[1.0, 2.0, f64::NAN, 3.0, 4.0]).unwrap();
        assert_eq!((s.n, s.n_nan), (4, 1));
        assert_relative_eq!(s.mean, 2.5);
        assert_relative_eq!(s.var, 5.0 / 3.0, max_relative = 1e-14);
        assert_relative_eq!(s.se, (5.0 / 12.0_f64).sqrt(), max_relative = 1e-14);
        assert_relative_eq!(s.sd(), (5.0 / 3.0_f64).sqrt(), max_relative = 1e-14);
        assert!(matches!(
            Summary::of(&[1.0, f64::NAN]),
            Err(StatsError::TooFew { got: 1, .. })
        ));
        assert!(matches!(
            Summary::of(&[1.0, f64::INFINITY, 2.0]),
            Err(StatsError::InvalidValue { index: 1, .. })
        ));
    }
}
