//! Two-sample Kolmogorov-Smirnov test.
//!
//! H0: both samples come from one continuous distribution. The statistic
//! D = sup |F_a - F_b| is computed here exactly, in integers, at every
//! distinct value (so it is right with ties, and D = 0 is recognised
//! exactly); the p-value is `statrs`'s: the exact null law for small samples,
//! the Kolmogorov limit law otherwise. With ties (integer data) both are
//! conservative. Cost: O(N log N) for the sorts, plus O(n_a n_b) time and
//! memory for the exact p-value (n_a n_b <= [`KS_EXACT_MAX_PRODUCT`]).

use super::{StatsError, reject_nan, sorted, too_few};
use serde::Serialize;
use statrs::stats_tests::NaNPolicy;
use statrs::stats_tests::ks_test::{KSTwoSampleAlternativeMethod, ks_twosample};

/// How a KS p-value was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum KsMethod {
    /// Exact null distribution of the two-sample statistic (lattice-path
    /// count of Schröer & Trenkler 1995, `statrs`), for continuous data;
    /// conservative with ties.
    Exact,
    /// Kolmogorov limit law at the effective size n_a n_b / (n_a + n_b)
    /// (`statrs`); conservative at small sizes.
    Asymptotic,
}

/// Result of a Kolmogorov–Smirnov test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ks {
    /// The statistic D = sup |F_a - F_b|.
    pub d: f64,
    /// Two-sided p-value P(D >= d | H0).
    pub p_value: f64,
    /// How `p_value` was computed.
    pub method: KsMethod,
}

/// Largest n_a * n_b for which the two-sample KS p-value is exact (the
/// limit of `statrs`'s exact law).
pub const KS_EXACT_MAX_PRODUCT: usize = 10_000;

/// Two-sample Kolmogorov–Smirnov test of H0: `a` and `b` come from the same
/// continuous distribution (module docs).
///
/// p-value: exact when n_a n_b <= [`KS_EXACT_MAX_PRODUCT`], otherwise the
/// Kolmogorov law Q(sqrt(n_e) D) at n_e = n_a n_b / (n_a + n_b); 1 when
/// D = 0. Infinite values are allowed; NaN or an empty sample is an error.
pub fn ks_two_sample(a: &[f64], b: &[f64]) -> Result<Ks, StatsError> {
    const TEST: &str = "ks_two_sample";
    for (what, xs) in [("sample a", a), ("sample b", b)] {
        reject_nan(TEST, what, xs)?;
        if xs.is_empty() {
            return Err(too_few(TEST, what, 1, 0));
        }
    }
    let (sa, sb) = (sorted(a), sorted(b));
    let (na, nb) = (sa.len(), sb.len());
    // D * na * nb = max |i nb - j na| over the distinct values, in integers.
    let (mut i, mut j, mut dmax) = (0usize, 0usize, 0u64);
    while i < na || j < nb {
        let x = match (sa.get(i), sb.get(j)) {
            (Some(&u), Some(&v)) => u.min(v),
            (Some(&u), None) => u,
            (None, Some(&v)) => v,
            (None, None) => unreachable!("loop condition"),
        };
        while i < na && sa[i] == x {
            i += 1;
        }
        while j < nb && sb[j] == x {
            j += 1;
        }
        dmax = dmax.max((i as u64 * nb as u64).abs_diff(j as u64 * na as u64));
    }
    let d = dmax as f64 / (na as f64 * nb as f64);
    let method = if na * nb <= KS_EXACT_MAX_PRODUCT {
        KsMethod::Exact
    } else {
        KsMethod::Asymptotic
    };
    if dmax == 0 {
        // statrs's Kolmogorov series does not converge at D = 0.
        return Ok(Ks {
            d,
            p_value: 1.0,
            method,
        });
    }
    let alternative = match method {
        KsMethod::Exact => KSTwoSampleAlternativeMethod::TwoSidedExact,
        KsMethod::Asymptotic => KSTwoSampleAlternativeMethod::TwoSidedAsymptotic,
    };
    let (_, p) = ks_twosample(sa, sb, alternative, NaNPolicy::Error)
        .expect("both samples are non-empty, NaN-free and within the exact limit");
    Ok(Ks {
        d,
        p_value: p.clamp(0.0, 1.0),
        method,
    })
}

#[cfg(test)]
mod tests {
    use super::super::testing::{assert_calibrated, exp_sample, rng};
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn ks_two_sample_exact_hand_examples() {
        // Separated samples: D = 1, p = 2 / C(n_a + n_b, n_a).
        let k = ks_two_sample(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]).unwrap();
        assert_eq!((k.d, k.method), (1.0, KsMethod::Exact));
        assert_relative_eq!(k.p_value, 0.1, max_relative = 1e-12);
        let k = ks_two_sample(&[1.0, 2.0, 3.0, 4.0, 5.0], &[6.0, 7.0, 8.0, 9.0, 10.0]).unwrap();
        assert_relative_eq!(k.p_value, 2.0 / 252.0, max_relative = 1e-12);
        // Ties: ECDFs (a, b) at 1, 2, 3, 4 are (1/4, 0), (3/4, 1/4), (1, 3/4),
        // (1, 1), so D = 1/2.
        let k = ks_two_sample(&[1.0, 2.0, 2.0, 3.0], &[2.0, 3.0, 3.0, 4.0]).unwrap();
        assert_relative_eq!(k.d, 0.5);
        // Identical samples: D = 0, p = 1 (no hang, unlike the series).
        let x: Vec<f64> = (0..200).map(|i| i as f64).collect();
        let k = ks_two_sample(&x, &x).unwrap();
        assert_eq!((k.d, k.p_value, k.method), (0.0, 1.0, KsMethod::Asymptotic));
        // Equal ECDFs with different sizes (D = 0 in exact arithmetic, not
        // in floating point).
        let x = &x[..199];
        let y: Vec<f64> = x.iter().chain(x).chain(x).copied().collect();
        let k = ks_two_sample(x, &y).unwrap();
        assert_eq!((k.d, k.p_value), (0.0, 1.0));
        assert!(ks_two_sample(&[], &[1.0]).is_err());
        assert!(ks_two_sample(&[f64::NAN], &[1.0]).is_err());
    }

    #[test]
    fn ks_two_sample_asymptotic_is_the_kolmogorov_law() {
        // a = 0..400 and b = a + k - 0.5: D = k/400 and n_e = 200, so the
        // p-value is Q(sqrt(200) k / 400) with Q(x) = 2 sum_{j>=1} (-1)^(j-1)
        // exp(-2 j^2 x^2) (values summed to double precision). k = 38 and 46
        // are the grid points next to Smirnov's (1948) 5% and 1% quantiles
        // (Q(1.35810) = 0.05, Q(1.62762) = 0.01).
        let a: Vec<f64> = (0..400).map(|i| i as f64).collect();
        for (k, q) in [(38u32, 0.05410262266315579), (46, 0.010083519227095595)] {
            let b: Vec<f64> = a.iter().map(|x| x + f64::from(k) - 0.5).collect();
            let t = ks_two_sample(&a, &b).unwrap();
            assert_eq!(t.method, KsMethod::Asymptotic);
            assert_relative_eq!(t.d, f64::from(k) / 400.0);
            assert_relative_eq!(t.p_value, q, max_relative = 1e-6);
        }
    }

    #[test]
    fn ks_two_sample_exact_and_asymptotic_agree_near_threshold() {
        // At n_a = n_b = 100 (the exact limit), D = 0.2: exact p = 0.03638
        // (lattice-path count). One point more on the right of each sample
        // (101 x 101, past the limit) gives D = 20/101 and the Kolmogorov
        // law's p = Q(sqrt(50.5) 20/101) = 0.03811: conservative, 5% above.
        let a: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..100).map(|i| i as f64 + 19.5).collect();
        let exact = ks_two_sample(&a, &b).unwrap();
        assert_eq!(exact.method, KsMethod::Exact);
        assert_relative_eq!(exact.d, 0.2);
        assert_relative_eq!(exact.p_value, 0.03638428787491732, max_relative = 1e-9);
        let (mut a1, mut b1) = (a.clone(), b.clone());
        a1.push(200.0);
        b1.push(201.0);
        let asymptotic = ks_two_sample(&a1, &b1).unwrap();
        assert_eq!(asymptotic.method, KsMethod::Asymptotic);
        assert_relative_eq!(asymptotic.d, 20.0 / 101.0);
        assert_relative_eq!(asymptotic.p_value, 0.03811086837193882, max_relative = 1e-6);
        assert!(asymptotic.p_value >= exact.p_value);
        assert_relative_eq!(asymptotic.p_value, exact.p_value, max_relative = 0.06);
    }

    #[test]
    fn ks_rejects_exp_1_vs_exp_1_2() {
        // Positive control: Exp(1) vs Exp(1.2), n = 5000 each. Expected
        // D ~ 0.067, far in the tail: rejected at 1e-6.
        let mut r = rng(21);
        let a = exp_sample(&mut r, 1.0, 5000);
        let b = exp_sample(&mut r, 1.2, 5000);
        let ks = ks_two_sample(&a, &b).unwrap();
        assert_eq!(ks.method, KsMethod::Asymptotic);
        assert!(ks.p_value < 1e-6, "KS p = {}", ks.p_value);
        // Negative control with the same sizes: same law, not rejected at 1e-3.
        let c = exp_sample(&mut r, 1.0, 5000);
        assert!(ks_two_sample(&a, &c).unwrap().p_value > 1e-3);
    }

    #[test]
    fn ks_two_sample_calibrated_under_h0() {
        let mut r = rng(22);
        // 40 x 60: exact branch.
        assert_calibrated("ks exact", |_| {
            let a = exp_sample(&mut r, 1.0, 40);
            let b = exp_sample(&mut r, 1.0, 60);
            let k = ks_two_sample(&a, &b).unwrap();
            assert_eq!(k.method, KsMethod::Exact);
            k.p_value
        });
        // 120 x 150: asymptotic branch.
        assert_calibrated("ks asymptotic", |_| {
            let a = exp_sample(&mut r, 1.0, 120);
            let b = exp_sample(&mut r, 1.0, 150);
            let k = ks_two_sample(&a, &b).unwrap();
            assert_eq!(k.method, KsMethod::Asymptotic);
            k.p_value
        });
    }
}
