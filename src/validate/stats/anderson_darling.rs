//! The k-sample Anderson-Darling test (Scholz & Stephens 1987).
//!
//! H0: all k samples come from one distribution (continuous or not: the
//! midrank statistic is valid with ties). It weighs the whole range of the
//! distributions, tails included, so it sees a change of spread or shape at
//! equal means. `statrs` has only the one-sample test against a known law;
//! this file has the statistic, its exact finite-N null variance and an
//! asymptotic p-value at every level (Lugannani-Rice saddlepoint on the
//! exact cumulant generating function of the limit law). Cost: O(N log N +
//! k N) for the statistic, about 10^5 floating-point operations for the
//! p-value.

use super::{StatsError, reject_nan, sorted, too_few};
use serde::Serialize;
use statrs::distribution::{Continuous, ContinuousCDF, Normal};
use std::f64::consts::PI;

/// Result of the k-sample Anderson–Darling test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AndersonDarling {
    /// Number of samples k.
    pub k: usize,
    /// The statistic A²_akN of Scholz & Stephens (1987), midrank version for
    /// ties (their eq. 7).
    pub a2: f64,
    /// Standardised statistic T = (A²_akN - (k-1)) / σ_N with the exact
    /// finite-N null variance σ_N² (their eq. 4), as reported by scipy's
    /// `anderson_ksamp` and R's `kSamples::ad.test`.
    pub t: f64,
    /// Asymptotic p-value P(T_∞ >= t), see [`anderson_darling`].
    pub p_value: f64,
}

/// k-sample Anderson–Darling test (Scholz & Stephens 1987) of H0: all samples
/// come from one distribution.
///
/// Statistic: A²_akN = (N-1)/N² Σ_i 1/n_i Σ_j l_j (N M_aij - n_i B_aj)² /
/// (B_aj (N - B_aj) - N l_j / 4), over the distinct pooled values z_j with
/// multiplicity l_j, B_aj = #{pooled < z_j} + l_j/2 and M_aij the same midrank
/// count in sample i; it is valid with ties (same as scipy `midrank=True`).
///
/// p-value: T is referred to its asymptotic null law, the law of
/// (A_∞ - m)/sqrt(m·2(π²-9)/3) with A_∞ = Σ_{j>=1} χ²_{m,j} / (j(j+1)) and
/// m = k - 1 (Scholz & Stephens 1987, who tabulate its quantiles). Its upper
/// tail is computed with the Lugannani–Rice (1980) saddlepoint formula on the
/// exact cumulant generating function, so p is available at every level
/// (scipy caps it to [0.001, 0.25]). Accuracy, checked in the tests against
/// the Scholz–Stephens quantile interpolation (as used by scipy) for
/// 0.001 <= p <= 0.25: relative error within 4.5% for k = 2, 3.5% for k = 3,
/// 2.5% for k >= 4; in the far tail (k = 2) it grows slowly, to about 8% at
/// p ~ 1e-15 (a bias towards larger p). Errors: fewer than 2 samples, an empty
/// sample, NaN, fewer than 4 observations in all, or a single distinct value.
/// O(N log N + k N) plus the saddlepoint solve.
pub fn anderson_darling(samples: &[&[f64]]) -> Result<AndersonDarling, StatsError> {
    const TEST: &str = "anderson_darling";
    let k = samples.len();
    if k < 2 {
        return Err(too_few(TEST, "samples", 2, k));
    }
    for xs in samples {
        reject_nan(TEST, "sample", xs)?;
        if xs.is_empty() {
            return Err(too_few(TEST, "values in every sample", 1, 0));
        }
    }
    let sorted_samples: Vec<Vec<f64>> = samples.iter().map(|xs| sorted(xs)).collect();
    let pooled = sorted(&samples.concat());
    let n_total = pooled.len();
    if n_total < 4 {
        return Err(too_few(TEST, "observations in all", 4, n_total));
    }
    // Distinct pooled values with multiplicity l_j and count below, c_j.
    let mut distinct: Vec<(f64, f64, f64)> = Vec::new(); // (z_j, l_j, c_j)
    let mut start = 0;
    while start < n_total {
        let z = pooled[start];
        let mut end = start;
        while end < n_total && pooled[end] == z {
            end += 1;
        }
        distinct.push((z, (end - start) as f64, start as f64));
        start = end;
    }
    if distinct.len() < 2 {
        return Err(StatsError::NoSpread {
            test: TEST,
            n: n_total,
        });
    }
    let nf = n_total as f64;
    let mut a2 = 0.0;
    for s in &sorted_samples {
        let ni = s.len() as f64;
        let mut below = 0usize; // #{s < z_j}
        let mut inner = 0.0;
        for &(z, l, c) in &distinct {
            while below < s.len() && s[below] < z {
                below += 1;
            }
            let mut at_or_below = below;
            while at_or_below < s.len() && s[at_or_below] == z {
                at_or_below += 1;
            }
            let f = (at_or_below - below) as f64;
            let m = at_or_below as f64 - f / 2.0;
            let b = c + l / 2.0;
            let num = nf * m - b * ni;
            inner += l * num * num / (b * (nf - b) - nf * l / 4.0);
        }
        a2 += inner / ni;
    }
    a2 *= (nf - 1.0) / (nf * nf);

    // Exact null variance of A²_kN (Scholz & Stephens 1987, eq. 4).
    let kf = k as f64;
    let big_h: f64 = samples.iter().map(|s| 1.0 / s.len() as f64).sum();
    // harmonic[i] = Σ_{j=1}^{i} 1/j for i = 0..=N-1.
    let mut harmonic = vec![0.0; n_total];
    for i in 1..n_total {
        harmonic[i] = harmonic[i - 1] + 1.0 / i as f64;
    }
    let h = harmonic[n_total - 1];
    // g = Σ_{i=1}^{N-2} Σ_{j=i+1}^{N-1} 1/((N-i) j)
    let g: f64 = (1..=n_total - 2)
        .map(|i| (h - harmonic[i]) / (nf - i as f64))
        .sum();
    let a = (4.0 * g - 6.0) * (kf - 1.0) + (10.0 - 6.0 * g) * big_h;
    let b = (2.0 * g - 4.0) * kf * kf + 8.0 * h * kf + (2.0 * g - 14.0 * h - 4.0) * big_h - 8.0 * h
        + 4.0 * g
        - 6.0;
    let c = (6.0 * h + 2.0 * g - 2.0) * kf * kf
        + (4.0 * h - 4.0 * g + 6.0) * kf
        + (2.0 * h - 6.0) * big_h
        + 4.0 * h;
    let d = (2.0 * h + 6.0) * kf * kf - 4.0 * h * kf;
    let sigma2 =
        (a * nf.powi(3) + b * nf * nf + c * nf + d) / ((nf - 1.0) * (nf - 2.0) * (nf - 3.0));
    let m = k - 1;
    let t = (a2 - m as f64) / sigma2.sqrt();
    Ok(AndersonDarling {
        k,
        a2,
        t,
        p_value: anderson_darling_sf(t, m),
    })
}

/// Terms summed explicitly in the A_∞ cumulant series; the rest is added in
/// closed form (first two orders in s).
const AD_TERMS: usize = 1000;

/// Cumulant generating function of A_∞ with m = k-1 degrees of freedom per
/// term, and its first two derivatives: K(s) = -(m/2) Σ_j ln(1 - 2 λ_j s),
/// λ_j = 1/(j(j+1)), defined for s < 1.
fn ad_cgf(s: f64, m: f64) -> (f64, f64, f64) {
    let (mut k0, mut k1, mut k2) = (0.0, 0.0, 0.0);
    for j in 1..=AD_TERMS {
        let jf = j as f64;
        let lam = 1.0 / (jf * (jf + 1.0));
        let dn = 1.0 - 2.0 * lam * s;
        k0 -= dn.ln();
        k1 += lam / dn;
        k2 += (lam / dn) * (lam / dn);
    }
    // Tail j > J: Σ λ_j = 1/(J+1), Σ λ_j² ≈ 1/(3 J³).
    let jf = AD_TERMS as f64;
    let tau1 = 1.0 / (jf + 1.0);
    let tau2 = 1.0 / (3.0 * jf * jf * jf);
    k0 += 2.0 * s * tau1 + 2.0 * s * s * tau2;
    k1 += tau1 + 2.0 * s * tau2;
    k2 += tau2;
    (0.5 * m * k0, m * k1, 2.0 * m * k2)
}

/// Lugannani–Rice upper-tail probability P(A_∞ > x) for m degrees of freedom.
fn ad_infinity_sf(x: f64, m: f64) -> f64 {
    const S_MIN: f64 = -1e4;
    if ad_cgf(S_MIN, m).1 >= x {
        return 1.0; // x is far below the bulk of the law
    }
    // Solve K'(s) = x on (S_MIN, 1); K' is increasing. Safeguarded Newton.
    let (mut lo, mut hi, mut s) = (S_MIN, 1.0, 0.0);
    for _ in 0..200 {
        let (_, k1, k2) = ad_cgf(s, m);
        let f = k1 - x;
        if f > 0.0 {
            hi = s;
        } else {
            lo = s;
        }
        let mut next = s - f / k2;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        let done = (next - s).abs() <= 1e-15 * (1.0 + s.abs());
        s = next;
        if done || hi - lo < 1e-15 {
            break;
        }
    }
    let (k0, _, k2) = ad_cgf(s, m);
    let w = s.signum() * (2.0 * (s * x - k0)).max(0.0).sqrt();
    let u = s * k2.sqrt();
    let nrm = Normal::standard();
    (nrm.sf(w) + nrm.pdf(w) * (1.0 / u - 1.0 / w)).clamp(0.0, 1.0)
}

/// Asymptotic p-value of the standardised k-sample Anderson–Darling statistic
/// `t` with m = k - 1: P((A_∞ - m)/sqrt(m·2(π²-9)/3) >= t), by the
/// Lugannani–Rice saddlepoint formula (exact near the mean by interpolation
/// across the removable singularity). m >= 1.
fn anderson_darling_sf(t: f64, m: usize) -> f64 {
    assert!(m >= 1, "anderson_darling_sf needs m = k - 1 >= 1");
    let mf = m as f64;
    let sd = (mf * 2.0 * (PI * PI - 9.0) / 3.0).sqrt();
    let x = mf + t * sd;
    let h = 1e-3 * sd;
    if (x - mf).abs() < h {
        // Lugannani–Rice is 0/0 at the mean: interpolate linearly across it.
        let (p_lo, p_hi) = (ad_infinity_sf(mf - h, mf), ad_infinity_sf(mf + h, mf));
        let frac = (x - (mf - h)) / (2.0 * h);
        p_lo + frac * (p_hi - p_lo)
    } else {
        ad_infinity_sf(x, mf)
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{assert_calibrated, exp_sample, rng};
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn ad_rejects_exp_1_vs_exp_1_2() {
        // Positive control: Exp(1) vs Exp(1.2), n = 5000 each, far in the
        // tail: rejected at 1e-6; the negative control (same law, same
        // sizes) is not rejected at 1e-3.
        let mut r = rng(21);
        let a = exp_sample(&mut r, 1.0, 5000);
        let b = exp_sample(&mut r, 1.2, 5000);
        let ad = anderson_darling(&[&a, &b]).unwrap();
        assert!(ad.p_value < 1e-6, "AD p = {}", ad.p_value);
        let c = exp_sample(&mut r, 1.0, 5000);
        assert!(anderson_darling(&[&a, &c]).unwrap().p_value > 1e-3);
    }

    fn lehmann_paper_smoothness() -> [Vec<f64>; 4] {
        // Scholz & Stephens (1987), example from Lehmann (1975, p. 309).
        [
            vec![38.7, 41.5, 43.8, 44.5, 45.5, 46.0, 47.7, 58.0],
            vec![39.2, 39.3, 39.7, 41.4, 41.8, 42.9, 43.3, 45.8],
            vec![34.0, 35.0, 39.0, 40.0, 43.0, 43.0, 44.0, 45.0],
            vec![34.0, 34.8, 34.8, 35.4, 37.2, 37.8, 41.2, 42.8],
        ]
    }

    #[test]
    fn ad_matches_scholz_stephens_example() {
        // Published: T_akN = 4.480 (midrank version), p ~ 0.0020 (scipy's
        // interpolation; scipy test suite, atol 0.00025).
        let s = lehmann_paper_smoothness();
        let refs: Vec<&[f64]> = s.iter().map(|v| v.as_slice()).collect();
        let ad = anderson_darling(&refs).unwrap();
        assert_eq!(ad.k, 4);
        assert!((ad.t - 4.480).abs() < 5e-4, "T = {}", ad.t);
        assert!((ad.p_value - 0.0020).abs() < 0.0003, "p = {}", ad.p_value);
    }

    #[test]
    fn ad_matches_r_ksamples_two_sample_values() {
        // R kSamples::ad.test values quoted in scipy's test suite (midrank /
        // "version 2" statistic) for r1 = 1..100 against shifted copies.
        let x: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        let shifted = |c: f64| x.iter().map(|v| v + c).collect::<Vec<f64>>();
        for (shift, t_ref) in [(40.5, 41.235), (0.5, -1.2944), (6.0, 0.63892)] {
            let ad = anderson_darling(&[&x, &shifted(shift)]).unwrap();
            assert!((ad.t - t_ref).abs() < 1e-3, "shift {shift}: T = {}", ad.t);
        }
        // Asymptotic p-values reported by kSamples (version 1 statistics,
        // k = 2), against our p-value of the same T.
        // kSamples interpolates its own quantile table, so agreement is to a
        // few percent (our value is 5.6% above it at p ~ 0.001).
        for (t, p_ref, tol) in [
            (0.63892, 0.17981, 0.05),
            (1.4923, 0.077501, 0.05),
            (4.5042, 0.00545, 0.05),
            (6.2982, 0.00118, 0.07),
        ] {
            let p = anderson_darling_sf(t, 1);
            assert_relative_eq!(p, p_ref, max_relative = tol);
        }
    }

    #[test]
    fn ad_sf_far_tail_matches_its_asymptote() {
        // For m = 1, A_inf = G + R with G = chi2_1 / 2 ~ Gamma(1/2, 1) and R
        // the rest; as x -> inf, P(A_inf > x) ~ E[e^R] P(G > x), and
        // E[e^R] = prod_{j>=2} (1 - 2/(j(j+1)))^{-1/2} = sqrt(3) (telescoping).
        // kSamples extrapolates T = 41.105 to 5.8e-18; the asymptote says
        // ~1.6e-15. Saddlepoint error here: within 10%.
        let sd = (2.0 * (PI * PI - 9.0) / 3.0_f64).sqrt();
        let gamma = statrs::distribution::Gamma::new(0.5, 1.0).unwrap();
        for t in [20.0, 41.105] {
            let asymptote = 3.0_f64.sqrt() * gamma.sf(1.0 + t * sd);
            let p = anderson_darling_sf(t, 1);
            assert_relative_eq!(p, asymptote, max_relative = 0.1);
        }
    }

    #[test]
    fn ad_sf_matches_scholz_stephens_quantile_table() {
        // Scholz & Stephens (1987) Table 2 interpolation of the asymptotic
        // quantiles: t_m(alpha) = b0 + b1/sqrt(m) + b2/m (coefficients as in
        // scipy.stats.anderson_ksamp). Our tail at those points must return
        // alpha within 5% for m = 1, 4% for m = 2 and 3% for m >= 3 (the
        // measured Lugannani-Rice error: -3.9% .. +4.1% at m = 1).
        let sig = [0.25, 0.1, 0.05, 0.025, 0.01, 0.005, 0.001];
        let b0 = [0.675, 1.281, 1.645, 1.96, 2.326, 2.573, 3.085];
        let b1 = [-0.245, 0.25, 0.678, 1.149, 1.822, 2.364, 3.615];
        let b2 = [-0.105, -0.305, -0.362, -0.391, -0.396, -0.345, -0.154];
        for m in [1usize, 2, 3, 5, 10] {
            let mf = m as f64;
            for i in 0..sig.len() {
                let t = b0[i] + b1[i] / mf.sqrt() + b2[i] / mf;
                let p = anderson_darling_sf(t, m);
                let tol = match m {
                    1 => 0.05,
                    2 => 0.04,
                    _ => 0.03,
                };
                assert_relative_eq!(p, sig[i], max_relative = tol);
            }
        }
        // Exact upper quantiles of A_inf itself (Anderson & Darling 1954),
        // t = (z - 1) / sd: P(A_inf > 1.933) = 0.10, 2.492 -> 0.05,
        // 3.857 -> 0.01.
        let sd = (2.0 * (PI * PI - 9.0) / 3.0_f64).sqrt();
        for (z, p) in [(1.933, 0.10), (2.492, 0.05), (3.857, 0.01)] {
            assert_relative_eq!(
                anderson_darling_sf((z - 1.0) / sd, 1),
                p,
                max_relative = 0.05
            );
        }
        // Continuity across the mean (the interpolated region).
        let (pl, p0, pr) = (
            anderson_darling_sf(-2e-3, 1),
            anderson_darling_sf(0.0, 1),
            anderson_darling_sf(2e-3, 1),
        );
        assert!(pl > p0 && p0 > pr && pl - pr < 2e-3);
    }

    #[test]
    fn ad_calibrated_under_h0() {
        let mut r = rng(41);
        assert_calibrated("anderson-darling", |_| {
            let a = exp_sample(&mut r, 1.0, 30);
            let b = exp_sample(&mut r, 1.0, 45);
            anderson_darling(&[&a, &b]).unwrap().p_value
        });
    }

    #[test]
    fn ad_input_errors() {
        assert!(matches!(
            anderson_darling(&[&[1.0, 2.0]]),
            Err(StatsError::TooFew { .. })
        ));
        assert!(matches!(
            anderson_darling(&[&[1.0, 1.0], &[1.0, 1.0]]),
            Err(StatsError::NoSpread { n: 4, .. })
        ));
        assert!(anderson_darling(&[&[1.0, 2.0], &[]]).is_err());
        assert!(anderson_darling(&[&[1.0, f64::NAN], &[2.0, 3.0]]).is_err());
    }
}
