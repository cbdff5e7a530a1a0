//! Welch's unequal-variance two-sample test (Welch 1947).
//!
//! H0: the two samples' populations have equal means (variances may
//! differ). The statistic is the difference of means over its standard
//! error, referred to Student's t with the Welch-Satterthwaite degrees of
//! freedom (two-sided). `statrs` has the t distribution but no two-sample
//! test, hence this file. Cost: O(1) from two [`Summary`] values.

use super::Summary;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// Result of Welch's unequal-variance two-sample test of equal means.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Welch {
    /// (mean_a - mean_b) / sqrt(se_a^2 + se_b^2); ±infinity when both standard
    /// errors are 0 and the means differ.
    pub z: f64,
    /// Welch–Satterthwaite degrees of freedom; when both variances are 0 it is
    /// undefined and the pooled value n_a + n_b - 2 is reported.
    pub df: f64,
    /// Two-sided p-value from Student's t with `df` degrees of freedom (normal
    /// when `df` > 10^7).
    pub p_value: f64,
    /// Effect size (mean_a - mean_b) / ((|mean_a| + |mean_b|) / 2); 0 when both
    /// means are 0.
    pub rel_diff: f64,
}

/// Welch's t-test of H0: equal means, from two summaries.
///
/// df = (va + vb)^2 / (va^2/(n_a-1) + vb^2/(n_b-1)) with va = se_a^2,
/// vb = se_b^2 (Welch–Satterthwaite). Degenerate case, both variances 0: p = 1
/// if the means are equal, else 0. O(1).
pub fn welch(a: &Summary, b: &Summary) -> Welch {
    let diff = a.mean - b.mean;
    let scale = 0.5 * (a.mean.abs() + b.mean.abs());
    let rel_diff = if scale > 0.0 { diff / scale } else { 0.0 };
    let va = a.se * a.se;
    let vb = b.se * b.se;
    if va + vb == 0.0 {
        let equal = diff == 0.0;
        return Welch {
            z: if equal {
                0.0
            } else {
                diff.signum() * f64::INFINITY
            },
            df: (a.n + b.n - 2) as f64,
            p_value: if equal { 1.0 } else { 0.0 },
            rel_diff,
        };
    }
    let z = diff / (va + vb).sqrt();
    let df = (va + vb).powi(2) / (va * va / (a.n - 1) as f64 + vb * vb / (b.n - 1) as f64);
    let p_value = if df.is_finite() && df <= 1e7 {
        let t = StudentsT::new(0.0, 1.0, df).expect("df is finite and positive");
        2.0 * t.sf(z.abs())
    } else {
        2.0 * Normal::standard().sf(z.abs())
    };
    Welch {
        z,
        df,
        p_value: p_value.min(1.0),
        rel_diff,
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{assert_calibrated, normal_sample, rng};
    use super::*;
    use approx::assert_relative_eq;

    /// A summary with the given moments.
    fn moments(n: usize, mean: f64, var: f64) -> Summary {
        Summary {
            n,
            n_nan: 0,
            mean,
            var,
            se: (var / n as f64).sqrt(),
        }
    }

    fn welch_samples(a: &[f64], b: &[f64]) -> Welch {
        welch(&Summary::of(a).unwrap(), &Summary::of(b).unwrap())
    }

    #[test]
    fn welch_matches_closed_form_for_two_df() {
        // a = {0, 2}, b = {3, 5}: se² = 1 each, z = -3/sqrt(2), df = 2, and
        // for t with 2 df the two-sided p is 1 - |t|/sqrt(2 + t²) = 0.16795.
        let w = welch_samples(&[0.0, 2.0], &[3.0, 5.0]);
        assert_relative_eq!(w.z, -3.0 / 2.0_f64.sqrt(), max_relative = 1e-14);
        assert_relative_eq!(w.df, 2.0, max_relative = 1e-14);
        let t2 = 4.5_f64;
        assert_relative_eq!(
            w.p_value,
            1.0 - (t2 / (2.0 + t2)).sqrt(),
            max_relative = 1e-9
        );
        assert_relative_eq!(w.rel_diff, -3.0 / 2.5, max_relative = 1e-14);
    }

    #[test]
    fn welch_degenerate_zero_variance() {
        let a = moments(5, 2.0, 0.0);
        let b = moments(7, 2.0, 0.0);
        let c = moments(7, 3.0, 0.0);
        let same = welch(&a, &b);
        assert_eq!((same.p_value, same.z, same.df), (1.0, 0.0, 10.0));
        let diff = welch(&a, &c);
        assert_eq!(diff.p_value, 0.0);
        assert_eq!(diff.z, f64::NEG_INFINITY);
        // One variance 0: df = n_b - 1.
        let d = moments(7, 3.0, 2.0);
        assert_relative_eq!(welch(&a, &d).df, 6.0, max_relative = 1e-12);
    }

    #[test]
    fn welch_detects_three_sigma_shift() {
        // Exactly 3 standard errors apart with df = 198: the two-sided t
        // p-value lies just above the normal value 0.0026998.
        let se_diff = (2.0_f64 / 100.0).sqrt();
        let a = moments(100, 0.0, 1.0);
        let b = moments(100, 3.0 * se_diff, 1.0);
        let w = welch(&a, &b);
        assert_relative_eq!(w.z, -3.0, max_relative = 1e-12);
        assert!(
            w.p_value > 0.0027 && w.p_value < 0.0033,
            "p = {}",
            w.p_value
        );
        // Random positive control: a 5-sigma shift in the mean (n = 1000 each)
        // must be rejected at 0.05 (observed z ~ N(-5, 1), so a correct test
        // fails this with probability P(|z| < 1.96) ~ 1e-3).
        let mut r = rng(11);
        let shift = 5.0 * (2.0_f64 / 1000.0).sqrt();
        let x = normal_sample(&mut r, 0.0, 1000);
        let y = normal_sample(&mut r, shift, 1000);
        let w = welch_samples(&x, &y);
        assert!(w.p_value < 0.05, "p = {}", w.p_value);
    }

    #[test]
    fn welch_calibrated_under_h0() {
        let mut r = rng(12);
        assert_calibrated("welch", |_| {
            // Unequal sizes and variances: the case Welch is for.
            let a: Vec<f64> = normal_sample(&mut r, 1.0, 15);
            let b: Vec<f64> = normal_sample(&mut r, 0.0, 40)
                .iter()
                .map(|x| 1.0 + 3.0 * x)
                .collect();
            welch_samples(&a, &b).p_value
        });
    }
}
