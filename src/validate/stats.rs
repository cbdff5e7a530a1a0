//! Statistical toolbox for the validation suite and the engines' statistical tests.
//!
//! Role: pure functions on slices that summarise samples and compare them:
//! [`Summary`] and the Welch test for means, Holm–Bonferroni for families of
//! tests, Kolmogorov–Smirnov (one- and two-sample) and the k-sample
//! Anderson–Darling test for continuous observables, chi-square homogeneity and
//! goodness of fit for counts, and small helpers ([`integer_counts`],
//! [`binomial_band`]) that the suite uses to build tables and to check the
//! calibration of a test.
//!
//! Conventions:
//! - Every p-value is the probability, under H0, of a statistic at least as
//!   extreme as the one observed; Welch and KS are two-sided. A test *rejects*
//!   at level `alpha` when `p_value <= alpha`.
//! - Inputs are validated: NaN is an error everywhere except in [`Summary::of`],
//!   which skips NaN values and reports how many it skipped (observables such as
//!   a mean over an empty set of aggregates are NaN by construction). Infinite
//!   values are an error where they would enter arithmetic (means, CDF values)
//!   and allowed where only their rank matters (two-sample KS, Anderson–Darling).
//! - Distributions come from `statrs` (Student t, normal, chi-square, binomial,
//!   the exact two-sample KS law); the Kolmogorov limit law, the Stephens
//!   small-sample correction and the Anderson–Darling null law are implemented
//!   here, each with its reference at the function.
//!
//! Costs: summaries and chi-square tests are O(n); KS and Anderson–Darling sort
//! their inputs, O(N log N). The exact two-sample KS p-value counts lattice paths
//! in O(n_a n_b) time and memory and is used only when n_a n_b <= 10^4. The
//! Anderson–Darling p-value solves a saddlepoint equation over a 1000-term
//! cumulant series: about 10^5 floating-point operations per call.

use std::f64::consts::PI;

use serde::Serialize;
use statrs::distribution::{
    Binomial, ChiSquared, Continuous, ContinuousCDF, DiscreteCDF, Normal, StudentsT,
};
use statrs::stats_tests::NaNPolicy;
use statrs::stats_tests::ks_test::{KSTwoSampleAlternativeMethod, ks_twosample};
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
    /// Goodness-of-fit probabilities that do not sum to 1.
    #[error("{test}: probabilities sum to {sum}, not 1")]
    ProbabilitySum {
        /// The function that refused.
        test: &'static str,
        /// Their sum.
        sum: f64,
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

fn std_normal() -> Normal {
    Normal::new(0.0, 1.0).expect("N(0, 1) is a valid distribution")
}

// ---------------------------------------------------------------------------
// Summary and Welch
// ---------------------------------------------------------------------------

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
            return Err(StatsError::TooFew {
                test: TEST,
                what: "non-NaN values",
                needed: 2,
                got: n,
            });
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

    /// Build a summary from already-accumulated moments (e.g. an online
    /// accumulator). Errors: `n < 2`, a non-finite mean, or a negative or
    /// non-finite variance.
    pub fn from_moments(n: usize, mean: f64, var: f64) -> Result<Summary, StatsError> {
        const TEST: &str = "Summary::from_moments";
        if n < 2 {
            return Err(StatsError::TooFew {
                test: TEST,
                what: "values",
                needed: 2,
                got: n,
            });
        }
        if !mean.is_finite() {
            return Err(StatsError::InvalidParameter {
                test: TEST,
                name: "mean",
                value: mean,
                expected: "finite",
            });
        }
        if !(var.is_finite() && var >= 0.0) {
            return Err(StatsError::InvalidParameter {
                test: TEST,
                name: "var",
                value: var,
                expected: "finite and >= 0",
            });
        }
        Ok(Summary {
            n,
            n_nan: 0,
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

/// Welch's t-test (Welch 1947) of H0: equal means, from two summaries.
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
        2.0 * std_normal().sf(z.abs())
    };
    Welch {
        z,
        df,
        p_value: p_value.min(1.0),
        rel_diff,
    }
}

/// Welch's test on raw samples: [`Summary::of`] on each, then [`welch`].
pub fn welch_samples(a: &[f64], b: &[f64]) -> Result<Welch, StatsError> {
    Ok(welch(&Summary::of(a)?, &Summary::of(b)?))
}

// ---------------------------------------------------------------------------
// Multiple testing
// ---------------------------------------------------------------------------

fn check_p_values(test: &'static str, p_values: &[f64]) -> Result<(), StatsError> {
    match p_values.iter().position(|p| !(0.0..=1.0).contains(p)) {
        Some(i) => Err(invalid(test, "p_values", i, p_values[i], "not in [0, 1]")),
        None => Ok(()),
    }
}

/// Holm (1979) step-down adjusted p-values, in input order.
///
/// With p_(1) <= ... <= p_(m) sorted, the adjusted value of p_(i) is
/// max_{j<=i} min(1, (m - j + 1) p_(j)). H_i is rejected at family-wise level
/// alpha exactly when its adjusted p-value is <= alpha. O(m log m).
pub fn holm_adjusted(p_values: &[f64]) -> Result<Vec<f64>, StatsError> {
    check_p_values("holm_adjusted", p_values)?;
    let m = p_values.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| p_values[i].total_cmp(&p_values[j]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0_f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p_values[i]).min(1.0));
        adjusted[i] = running;
    }
    Ok(adjusted)
}

/// Holm–Bonferroni step-down procedure: `true` where the hypothesis is
/// rejected at family-wise error rate `alpha` (0 < alpha < 1).
pub fn holm(p_values: &[f64], alpha: f64) -> Result<Vec<bool>, StatsError> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(StatsError::InvalidParameter {
            test: "holm",
            name: "alpha",
            value: alpha,
            expected: "in (0, 1)",
        });
    }
    Ok(holm_adjusted(p_values)?
        .into_iter()
        .map(|p| p <= alpha)
        .collect())
}

// ---------------------------------------------------------------------------
// Kolmogorov–Smirnov
// ---------------------------------------------------------------------------

/// How a KS p-value was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum KsMethod {
    /// Exact null distribution of the two-sample statistic (lattice-path count,
    /// `statrs`), for continuous data; conservative with ties.
    Exact,
    /// Kolmogorov limit law with Stephens' small-sample correction.
    Asymptotic,
}

/// Result of a Kolmogorov–Smirnov test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ks {
    /// The statistic D = sup |F_1 - F_2| (or sup |F_n - F|).
    pub d: f64,
    /// Two-sided p-value P(D >= d | H0).
    pub p_value: f64,
    /// How `p_value` was computed.
    pub method: KsMethod,
}

/// Largest n_a * n_b for which the two-sample KS p-value is exact.
pub const KS_EXACT_MAX_PRODUCT: usize = 10_000;

/// Survival function of the Kolmogorov distribution,
/// Q(λ) = P(K > λ) = 2 Σ_{k>=1} (-1)^{k-1} exp(-2 k^2 λ^2).
///
/// For λ < 1.18 the equivalent theta-function form
/// P(K <= λ) = sqrt(2π)/λ Σ_{k>=1} exp(-(2k-1)^2 π^2 / (8 λ^2)) is used, which
/// converges fast where the alternating series does not (Kolmogorov 1933;
/// Feller 1948; Numerical Recipes 3rd ed., §6.14). Both are summed to
/// double precision. Returns 1 for λ <= 0.
pub fn kolmogorov_sf(lambda: f64) -> f64 {
    if lambda <= 0.0 {
        1.0
    } else if lambda < 1.18 {
        (1.0 - kolmogorov_cdf_theta(lambda)).clamp(0.0, 1.0)
    } else {
        kolmogorov_sf_alternating(lambda).clamp(0.0, 1.0)
    }
}

fn kolmogorov_cdf_theta(lambda: f64) -> f64 {
    let c = -PI * PI / (8.0 * lambda * lambda);
    let s: f64 = (1..=8)
        .map(|k| {
            let odd = (2 * k - 1) as f64;
            (c * odd * odd).exp()
        })
        .sum();
    (2.0 * PI).sqrt() / lambda * s
}

fn kolmogorov_sf_alternating(lambda: f64) -> f64 {
    let c = -2.0 * lambda * lambda;
    (1..=12)
        .map(|k| {
            let kf = k as f64;
            let term = (c * kf * kf).exp();
            if k % 2 == 1 { term } else { -term }
        })
        .sum::<f64>()
        * 2.0
}

/// Asymptotic KS p-value with Stephens' (1970) correction:
/// p = Q((sqrt(n) + 0.12 + 0.11/sqrt(n)) d); `n` is the (effective) size.
/// Numerical Recipes 3rd ed., §14.3.
fn ks_p_asymptotic(d: f64, n: f64) -> f64 {
    let sn = n.sqrt();
    kolmogorov_sf((sn + 0.12 + 0.11 / sn) * d)
}

/// Two-sample Kolmogorov–Smirnov test of H0: `a` and `b` come from the same
/// continuous distribution.
///
/// D = max |F_a - F_b| is evaluated at every distinct value (correct with
/// ties). p-value: exact (`statrs` lattice-path count, Schröer & Trenkler 1995)
/// when n_a n_b <= [`KS_EXACT_MAX_PRODUCT`], otherwise the Kolmogorov law at
/// effective size n_a n_b / (n_a + n_b) with Stephens' correction. Both assume
/// continuity: with ties (integer data) the p-value is conservative.
/// Infinite values are allowed; NaN is an error. O(N log N), plus
/// O(n_a n_b) for the exact p-value.
pub fn ks_two_sample(a: &[f64], b: &[f64]) -> Result<Ks, StatsError> {
    const TEST: &str = "ks_two_sample";
    for (what, xs) in [("sample a", a), ("sample b", b)] {
        reject_nan(TEST, what, xs)?;
        if xs.is_empty() {
            return Err(StatsError::TooFew {
                test: TEST,
                what,
                needed: 1,
                got: 0,
            });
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
    // statrs refuses only NaN, empty input or n_a n_b > 10^4, all excluded
    // here; should it refuse anyway, `method` reports the asymptotic fallback.
    if na * nb <= KS_EXACT_MAX_PRODUCT
        && let Ok((_, p)) = ks_twosample(
            sa,
            sb,
            KSTwoSampleAlternativeMethod::TwoSidedExact,
            NaNPolicy::Error,
        )
    {
        return Ok(Ks {
            d,
            p_value: p.clamp(0.0, 1.0),
            method: KsMethod::Exact,
        });
    }
    let ne = na as f64 * nb as f64 / (na + nb) as f64;
    Ok(Ks {
        d,
        p_value: ks_p_asymptotic(d, ne),
        method: KsMethod::Asymptotic,
    })
}

/// One-sample Kolmogorov–Smirnov test of H0: `xs` are draws from the
/// continuous distribution with CDF `cdf`.
///
/// D = max_i max(i/n - F(x_(i)), F(x_(i)) - (i-1)/n). p-value: Kolmogorov law
/// with Stephens' (1970) correction, Q((sqrt(n) + 0.12 + 0.11/sqrt(n)) D), which
/// reproduces the exact two-sided 5% and 1% critical values to within 5% in p
/// for n >= 5 (checked in the tests against Miller's 1956 table). For a
/// discrete distribution the test is conservative. Errors: empty or NaN input,
/// or a CDF value outside [0, 1]. O(n log n) plus n CDF calls.
pub fn ks_one_sample(xs: &[f64], cdf: impl Fn(f64) -> f64) -> Result<Ks, StatsError> {
    const TEST: &str = "ks_one_sample";
    reject_nan(TEST, "xs", xs)?;
    if xs.is_empty() {
        return Err(StatsError::TooFew {
            test: TEST,
            what: "values",
            needed: 1,
            got: 0,
        });
    }
    let s = sorted(xs);
    let n = s.len() as f64;
    let mut d = 0.0_f64;
    for (i, &x) in s.iter().enumerate() {
        let f = cdf(x);
        if !(0.0..=1.0).contains(&f) {
            return Err(invalid(TEST, "cdf(xs)", i, f, "CDF value not in [0, 1]"));
        }
        d = d.max((i + 1) as f64 / n - f).max(f - i as f64 / n);
    }
    Ok(Ks {
        d,
        p_value: ks_p_asymptotic(d, n),
        method: KsMethod::Asymptotic,
    })
}

// ---------------------------------------------------------------------------
// Anderson–Darling k-sample
// ---------------------------------------------------------------------------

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
        return Err(StatsError::TooFew {
            test: TEST,
            what: "samples",
            needed: 2,
            got: k,
        });
    }
    for xs in samples {
        reject_nan(TEST, "sample", xs)?;
        if xs.is_empty() {
            return Err(StatsError::TooFew {
                test: TEST,
                what: "values in every sample",
                needed: 1,
                got: 0,
            });
        }
    }
    let sorted_samples: Vec<Vec<f64>> = samples.iter().map(|xs| sorted(xs)).collect();
    let pooled = sorted(&samples.concat());
    let n_total = pooled.len();
    if n_total < 4 {
        return Err(StatsError::TooFew {
            test: TEST,
            what: "observations in all",
            needed: 4,
            got: n_total,
        });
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
    let nrm = std_normal();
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

// ---------------------------------------------------------------------------
// Chi-square tests
// ---------------------------------------------------------------------------

/// Conventional pooling threshold: every pooled cell has expected count >= 5.
pub const MIN_EXPECTED: f64 = 5.0;

/// Result of a chi-square test on (pooled) counts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChiSquare {
    /// Pearson statistic Σ (O - E)² / E over the pooled cells.
    pub statistic: f64,
    /// Degrees of freedom after pooling.
    pub df: usize,
    /// P(χ²_df >= statistic), `statrs` chi-square survival function.
    pub p_value: f64,
    /// The pooled bins as inclusive ranges of original column indices.
    pub bins: Vec<(usize, usize)>,
}

/// Pool adjacent columns: scan left to right, closing a bin as soon as its
/// accumulated weight (the smallest expected count in it) reaches
/// `min_expected`; a leftover tail that never reaches it joins the last bin.
fn pool_columns(weights: &[f64], min_expected: f64) -> Vec<(usize, usize)> {
    let mut bins = Vec::new();
    let (mut start, mut acc) = (0, 0.0);
    for (j, &w) in weights.iter().enumerate() {
        acc += w;
        if acc >= min_expected {
            bins.push((start, j));
            start = j + 1;
            acc = 0.0;
        }
    }
    if start < weights.len() {
        match bins.last_mut() {
            Some(last) => last.1 = weights.len() - 1,
            None => bins.push((start, weights.len() - 1)),
        }
    }
    bins
}

fn check_min_expected(test: &'static str, min_expected: f64) -> Result<(), StatsError> {
    if min_expected.is_finite() && min_expected > 0.0 {
        Ok(())
    } else {
        Err(StatsError::InvalidParameter {
            test,
            name: "min_expected",
            value: min_expected,
            expected: "finite and > 0",
        })
    }
}

fn chi2_sf(statistic: f64, df: usize) -> f64 {
    ChiSquared::new(df as f64)
        .expect("df >= 1")
        .sf(statistic)
        .clamp(0.0, 1.0)
}

/// Chi-square test of homogeneity: do the rows (samples) of `table` share one
/// distribution over the columns (ordered categories, e.g. cluster sizes)?
///
/// Pooling rule: the expected count of cell (i, j) is R_i C_j / N, smallest in
/// the row with the smallest total; adjacent columns are merged left to right
/// until that smallest expected count reaches `min_expected`
/// ([`MIN_EXPECTED`] = 5 is the usual choice), and a sparse right tail joins
/// the last bin. Empty columns thus disappear. df = (r - 1)(bins - 1).
/// Errors: fewer than 2 rows, ragged rows, an empty row, a bad
/// `min_expected`, or fewer than 2 bins after pooling. O(r c).
pub fn chi2_homogeneity(table: &[Vec<u64>], min_expected: f64) -> Result<ChiSquare, StatsError> {
    const TEST: &str = "chi2_homogeneity";
    check_min_expected(TEST, min_expected)?;
    if table.len() < 2 {
        return Err(StatsError::TooFew {
            test: TEST,
            what: "rows (samples)",
            needed: 2,
            got: table.len(),
        });
    }
    let cols = table[0].len();
    if let Some(row) = table.iter().position(|r| r.len() != cols) {
        return Err(StatsError::RaggedTable {
            test: TEST,
            row,
            got: table[row].len(),
            expected: cols,
        });
    }
    let row_totals: Vec<f64> = table
        .iter()
        .map(|r| r.iter().map(|&x| x as f64).sum())
        .collect();
    if let Some(row) = row_totals.iter().position(|&t| t == 0.0) {
        return Err(StatsError::EmptyRow { test: TEST, row });
    }
    let col_totals: Vec<f64> = (0..cols)
        .map(|j| table.iter().map(|r| r[j] as f64).sum())
        .collect();
    let total: f64 = row_totals.iter().sum();
    let r_min = row_totals.iter().copied().fold(f64::INFINITY, f64::min);
    let weights: Vec<f64> = col_totals.iter().map(|&c| r_min * c / total).collect();
    let bins = pool_columns(&weights, min_expected);
    if bins.len() < 2 {
        return Err(StatsError::TooFewBins {
            test: TEST,
            bins: bins.len(),
            min_expected,
            needed: 2,
        });
    }
    let mut statistic = 0.0;
    for &(lo, hi) in &bins {
        let c_bin: f64 = col_totals[lo..=hi].iter().sum();
        for (row, &r_tot) in table.iter().zip(&row_totals) {
            let observed: f64 = row[lo..=hi].iter().map(|&x| x as f64).sum();
            let expected = r_tot * c_bin / total;
            statistic += (observed - expected).powi(2) / expected;
        }
    }
    let df = (table.len() - 1) * (bins.len() - 1);
    Ok(ChiSquare {
        statistic,
        df,
        p_value: chi2_sf(statistic, df),
        bins,
    })
}

/// Chi-square goodness of fit of `observed` counts to category probabilities
/// `probs` (same length, non-negative, summing to 1 within 1e-6).
///
/// Expected counts N p_j are pooled with the same left-to-right rule as
/// [`chi2_homogeneity`]; df = bins - 1 - `ddof`, where `ddof` is the number of
/// parameters fitted to these same data. Errors: length mismatch, fewer than 2
/// categories, bad probabilities, no observations, a bad `min_expected`, or
/// df < 1 after pooling. O(c).
pub fn chi2_gof(
    observed: &[u64],
    probs: &[f64],
    min_expected: f64,
    ddof: usize,
) -> Result<ChiSquare, StatsError> {
    const TEST: &str = "chi2_gof";
    check_min_expected(TEST, min_expected)?;
    if observed.len() != probs.len() {
        return Err(StatsError::InvalidParameter {
            test: TEST,
            name: "probs.len()",
            value: probs.len() as f64,
            expected: "equal to observed.len()",
        });
    }
    if observed.len() < 2 {
        return Err(StatsError::TooFew {
            test: TEST,
            what: "categories",
            needed: 2,
            got: observed.len(),
        });
    }
    if let Some(i) = probs.iter().position(|p| !(0.0..=1.0).contains(p)) {
        return Err(invalid(TEST, "probs", i, probs[i], "not in [0, 1]"));
    }
    let sum: f64 = probs.iter().sum();
    if (sum - 1.0).abs() > 1e-6 {
        return Err(StatsError::ProbabilitySum { test: TEST, sum });
    }
    let total: f64 = observed.iter().map(|&x| x as f64).sum();
    if total == 0.0 {
        return Err(StatsError::TooFew {
            test: TEST,
            what: "observations",
            needed: 1,
            got: 0,
        });
    }
    let expected: Vec<f64> = probs.iter().map(|&p| total * p / sum).collect();
    let bins = pool_columns(&expected, min_expected);
    let needed = 2 + ddof;
    if bins.len() < needed {
        return Err(StatsError::TooFewBins {
            test: TEST,
            bins: bins.len(),
            min_expected,
            needed,
        });
    }
    let statistic = bins
        .iter()
        .map(|&(lo, hi)| {
            let o: f64 = observed[lo..=hi].iter().map(|&x| x as f64).sum();
            let e: f64 = expected[lo..=hi].iter().sum();
            (o - e).powi(2) / e
        })
        .sum();
    let df = bins.len() - 1 - ddof;
    Ok(ChiSquare {
        statistic,
        df,
        p_value: chi2_sf(statistic, df),
        bins,
    })
}

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

/// Contingency table of integer-valued samples: row i counts how often each
/// value 0..=max (max over all samples) occurs in `samples[i]`. Feed it to
/// [`chi2_homogeneity`]. O(total + rows * max).
pub fn integer_counts(samples: &[&[usize]]) -> Vec<Vec<u64>> {
    let width = samples
        .iter()
        .flat_map(|s| s.iter())
        .max()
        .map_or(0, |&m| m + 1);
    samples
        .iter()
        .map(|s| {
            let mut row = vec![0u64; width];
            for &v in s.iter() {
                row[v] += 1;
            }
            row
        })
        .collect()
}

/// Central `level` acceptance band [lo, hi] for a Binomial(n, p) count: the
/// largest lo and smallest hi with P(X < lo) <= (1-level)/2 and
/// P(X > hi) <= (1-level)/2. Used to check the calibration of a test: over n
/// independent runs under H0, the number rejected at level p must fall in the
/// band. O(log n) `statrs` binomial CDF evaluations.
pub fn binomial_band(n: u64, p: f64, level: f64) -> Result<(u64, u64), StatsError> {
    const TEST: &str = "binomial_band";
    if !(0.0..=1.0).contains(&p) {
        return Err(StatsError::InvalidParameter {
            test: TEST,
            name: "p",
            value: p,
            expected: "in [0, 1]",
        });
    }
    if !(level > 0.0 && level < 1.0) {
        return Err(StatsError::InvalidParameter {
            test: TEST,
            name: "level",
            value: level,
            expected: "in (0, 1)",
        });
    }
    let bin = Binomial::new(p, n).expect("p in [0, 1]");
    let tail = 0.5 * (1.0 - level);
    // Smallest k in [0, n] with pred(k), pred monotone false -> true.
    let first = |pred: &dyn Fn(u64) -> bool| {
        let (mut lo, mut hi) = (0u64, n);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if pred(mid) {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        lo
    };
    // lo: smallest k with P(X <= k) > tail, so that P(X < lo) <= tail.
    let lo = first(&|k| bin.cdf(k) > tail);
    // hi: smallest k with P(X > k) <= tail.
    let hi = first(&|k| bin.sf(k) <= tail);
    Ok((lo, hi))
}

#[cfg(test)]
mod tests {
    //! Every test states its significance level: for checks under H0 it is the
    //! probability that a correct implementation fails with a fresh seed; the
    //! seeds are fixed, so runs are reproducible.

    use super::*;
    use approx::assert_relative_eq;
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, Exp};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn rng(seed: u64) -> Xoshiro256PlusPlus {
        Xoshiro256PlusPlus::seed_from_u64(seed)
    }

    fn exp_sample(r: &mut Xoshiro256PlusPlus, rate: f64, n: usize) -> Vec<f64> {
        let e = Exp::new(rate).unwrap();
        (0..n).map(|_| e.sample(r)).collect()
    }

    fn normal_sample(r: &mut Xoshiro256PlusPlus, mean: f64, n: usize) -> Vec<f64> {
        let e = rand_distr::Normal::new(mean, 1.0).unwrap();
        (0..n).map(|_| e.sample(r)).collect()
    }

    /// Draw `n` categories from `probs` (by inversion) and count them.
    fn multinomial(r: &mut Xoshiro256PlusPlus, probs: &[f64], n: usize) -> Vec<u64> {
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
    /// rejections at alpha = 0.05 must lie in the central 99.9% binomial band
    /// (significance level 0.001 for an exactly calibrated test; a discrete,
    /// conservative test sits in the lower part of the band).
    fn assert_calibrated(name: &str, mut p_of_rep: impl FnMut(u64) -> f64) {
        let rejected = (0..REPS).filter(|&rep| p_of_rep(rep) <= 0.05).count() as u64;
        let (lo, hi) = binomial_band(REPS, 0.05, 0.999).unwrap();
        assert!(
            (lo..=hi).contains(&rejected),
            "{name}: {rejected}/{REPS} rejected at 0.05, band [{lo}, {hi}]"
        );
    }

    // --- Summary, Welch ---------------------------------------------------

    #[test]
    fn summary_known_values_and_nan_skipping() {
        let s = Summary::of(&[1.0, 2.0, f64::NAN, 3.0, 4.0]).unwrap();
        assert_eq!((s.n, s.n_nan), (4, 1));
        assert_relative_eq!(s.mean, 2.5);
        assert_relative_eq!(s.var, 5.0 / 3.0, max_relative = 1e-14);
        assert_relative_eq!(s.se, (5.0 / 12.0_f64).sqrt(), max_relative = 1e-14);
        assert!(matches!(
            Summary::of(&[1.0, f64::NAN]),
            Err(StatsError::TooFew { got: 1, .. })
        ));
        assert!(matches!(
            Summary::of(&[1.0, f64::INFINITY, 2.0]),
            Err(StatsError::InvalidValue { index: 1, .. })
        ));
        assert!(Summary::from_moments(10, 1.0, -1.0).is_err());
        let m = Summary::from_moments(4, 2.5, 5.0 / 3.0).unwrap();
        assert_relative_eq!(m.se, s.se, max_relative = 1e-14);
    }

    #[test]
    fn welch_matches_closed_form_for_two_df() {
        // a = {0, 2}, b = {3, 5}: se² = 1 each, z = -3/sqrt(2), df = 2, and
        // for t with 2 df the two-sided p is 1 - |t|/sqrt(2 + t²) = 0.16795.
        let w = welch_samples(&[0.0, 2.0], &[3.0, 5.0]).unwrap();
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
        let a = Summary::from_moments(5, 2.0, 0.0).unwrap();
        let b = Summary::from_moments(7, 2.0, 0.0).unwrap();
        let c = Summary::from_moments(7, 3.0, 0.0).unwrap();
        let same = welch(&a, &b);
        assert_eq!((same.p_value, same.z, same.df), (1.0, 0.0, 10.0));
        let diff = welch(&a, &c);
        assert_eq!(diff.p_value, 0.0);
        assert_eq!(diff.z, f64::NEG_INFINITY);
        // One variance 0: df = n_b - 1.
        let d = Summary::from_moments(7, 3.0, 2.0).unwrap();
        assert_relative_eq!(welch(&a, &d).df, 6.0, max_relative = 1e-12);
    }

    #[test]
    fn welch_detects_three_sigma_shift() {
        // Exactly 3 standard errors apart with df = 198: the two-sided t
        // p-value lies just above the normal value 0.0026998.
        let se_diff = (2.0_f64 / 100.0).sqrt();
        let a = Summary::from_moments(100, 0.0, 1.0).unwrap();
        let b = Summary::from_moments(100, 3.0 * se_diff, 1.0).unwrap();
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
        let w = welch_samples(&x, &y).unwrap();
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
            welch_samples(&a, &b).unwrap().p_value
        });
    }

    // --- Holm ---------------------------------------------------------------

    #[test]
    fn holm_hand_example() {
        // Sorted: 0.005 (x4 = 0.02), 0.01 (x3 = 0.03), 0.03 (x2 = 0.06),
        // 0.04 (x1 = 0.04 -> 0.06 by monotonicity). At 0.05 the step-down stops
        // at 0.03 > 0.05/2, so 0.04 is not rejected although 0.04 < 0.05.
        let p = [0.01, 0.04, 0.03, 0.005];
        let adj = holm_adjusted(&p).unwrap();
        for (a, e) in adj.iter().zip([0.03, 0.06, 0.06, 0.02]) {
            assert_relative_eq!(*a, e, max_relative = 1e-12);
        }
        assert_eq!(holm(&p, 0.05).unwrap(), vec![true, false, false, true]);
        assert_eq!(holm(&p, 0.01).unwrap(), vec![false; 4]);
        assert_eq!(holm_adjusted(&[0.5, 0.9]).unwrap(), vec![1.0, 1.0]);
        assert!(holm(&[0.1, f64::NAN], 0.05).is_err());
        assert!(holm(&[0.1], 0.0).is_err());
        assert!(holm(&[], 0.05).unwrap().is_empty());
    }

    // --- Kolmogorov–Smirnov ---------------------------------------------------

    #[test]
    fn kolmogorov_sf_known_quantiles() {
        // Quantiles of the Kolmogorov distribution (e.g. Smirnov 1948 table).
        for (lambda, p) in [
            (1.22385, 0.10),
            (1.35810, 0.05),
            (1.62762, 0.01),
            (1.94947, 0.001),
        ] {
            assert_relative_eq!(kolmogorov_sf(lambda), p, max_relative = 2e-4);
        }
        // Both series agree where they overlap.
        for lambda in [0.8, 1.0, 1.18, 1.4, 2.0] {
            assert_relative_eq!(
                1.0 - kolmogorov_cdf_theta(lambda),
                kolmogorov_sf_alternating(lambda),
                max_relative = 1e-12
            );
        }
        assert_eq!(kolmogorov_sf(0.0), 1.0);
        assert_eq!(kolmogorov_sf(0.05), 1.0);
        assert!(kolmogorov_sf(10.0) < 1e-80);
    }

    #[test]
    fn ks_one_sample_p_matches_exact_critical_values() {
        // Exact two-sided critical values of D_n (Miller 1956, JASA 51:111):
        // (n, alpha, d). Stephens' correction reproduces alpha to within 5%.
        for (n, alpha, d) in [
            (5.0, 0.05, 0.56328),
            (10.0, 0.05, 0.40925),
            (10.0, 0.01, 0.48893),
            (20.0, 0.05, 0.29408),
            (20.0, 0.01, 0.35241),
        ] {
            let p = ks_p_asymptotic(d, n);
            assert_relative_eq!(p, alpha, max_relative = 0.05);
        }
    }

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
        // Identical samples: D = 0, p = 1 (no hang, unlike a naive series).
        let x: Vec<f64> = (0..200).map(|i| i as f64).collect();
        let k = ks_two_sample(&x, &x).unwrap();
        assert_eq!((k.d, k.p_value, k.method), (0.0, 1.0, KsMethod::Asymptotic));
        assert!(ks_two_sample(&[], &[1.0]).is_err());
        assert!(ks_two_sample(&[f64::NAN], &[1.0]).is_err());
    }

    #[test]
    fn ks_two_sample_exact_and_asymptotic_agree_near_threshold() {
        // At n_a = n_b = 100 (the exact limit) the corrected asymptotic law is
        // within 20% of the exact p-value at the 5% level (the exact law lives
        // on the lattice D = k/100, hence the residual difference).
        let a: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..100).map(|i| i as f64 + 19.5).collect();
        let k = ks_two_sample(&a, &b).unwrap();
        assert_eq!(k.method, KsMethod::Exact);
        let asym = ks_p_asymptotic(k.d, 50.0);
        assert_relative_eq!(k.d, 0.2);
        assert!(k.p_value > 0.02 && k.p_value < 0.06, "p = {}", k.p_value);
        assert_relative_eq!(asym, k.p_value, max_relative = 0.2);
    }

    #[test]
    fn ks_and_ad_reject_exp_1_vs_exp_1_2() {
        // Positive control: Exp(1) vs Exp(1.2), n = 5000 each. Expected
        // D ~ 0.067, far in the tail; both tests must reject at 1e-6.
        let mut r = rng(21);
        let a = exp_sample(&mut r, 1.0, 5000);
        let b = exp_sample(&mut r, 1.2, 5000);
        let ks = ks_two_sample(&a, &b).unwrap();
        assert_eq!(ks.method, KsMethod::Asymptotic);
        assert!(ks.p_value < 1e-6, "KS p = {}", ks.p_value);
        let ad = anderson_darling(&[&a, &b]).unwrap();
        assert!(ad.p_value < 1e-6, "AD p = {}", ad.p_value);
        // Negative control with the same sizes: same law, not rejected at 1e-3.
        let c = exp_sample(&mut r, 1.0, 5000);
        assert!(ks_two_sample(&a, &c).unwrap().p_value > 1e-3);
        assert!(anderson_darling(&[&a, &c]).unwrap().p_value > 1e-3);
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

    #[test]
    fn ks_one_sample_exponential_waiting_times() {
        // The engine-test pattern: waiting times against Exp(R).
        let rate = 2.5;
        let cdf = |t: f64| {
            if t <= 0.0 {
                0.0
            } else {
                1.0 - (-rate * t).exp()
            }
        };
        let mut r = rng(31);
        // H0 true: not rejected at 1e-3.
        let good = exp_sample(&mut r, rate, 2000);
        let k = ks_one_sample(&good, cdf).unwrap();
        assert!(k.p_value > 1e-3, "p = {}", k.p_value);
        // Deliberately wrong clocks, each rejected at 1e-6:
        // constant waiting time 1/R (D = 1 - e^-1 ...),
        let constant = vec![1.0 / rate; 2000];
        let k = ks_one_sample(&constant, cdf).unwrap();
        assert_relative_eq!(k.d, 1.0 - (-1.0_f64).exp(), max_relative = 1e-12);
        assert!(k.p_value < 1e-6);
        // uniform on [0, 2/R] (right mean, wrong law),
        let uniform: Vec<f64> = (0..2000).map(|_| r.random_range(0.0..2.0 / rate)).collect();
        assert!(ks_one_sample(&uniform, cdf).unwrap().p_value < 1e-6);
        // and a 20% rate error with n = 5000.
        let fast = exp_sample(&mut r, 1.2 * rate, 5000);
        assert!(ks_one_sample(&fast, cdf).unwrap().p_value < 1e-6);
        assert!(ks_one_sample(&[0.1], |_| 1.5).is_err());
        assert!(ks_one_sample(&[], cdf).is_err());
    }

    #[test]
    fn ks_one_sample_calibrated_under_h0() {
        let mut r = rng(32);
        assert_calibrated("ks one-sample", |_| {
            let xs = exp_sample(&mut r, 1.0, 30);
            ks_one_sample(&xs, |t| 1.0 - (-t).exp()).unwrap().p_value
        });
    }

    // --- Anderson–Darling ----------------------------------------------------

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

    // --- Chi-square ------------------------------------------------------------

    #[test]
    fn chi2_hand_examples() {
        // 2x2 with all expected 15: X² = 4 * 25/15 = 20/3, df = 1,
        // p = erfc(sqrt(10/3)) = 0.0098232.
        let c = chi2_homogeneity(&[vec![10, 20], vec![20, 10]], MIN_EXPECTED).unwrap();
        assert_relative_eq!(c.statistic, 20.0 / 3.0, max_relative = 1e-12);
        assert_eq!(c.df, 1);
        assert_relative_eq!(
            c.p_value,
            statrs::function::erf::erfc((10.0_f64 / 3.0).sqrt()),
            max_relative = 1e-9
        );
        assert_relative_eq!(c.p_value, 0.0098232, max_relative = 1e-4);
        // GOF: X² = 10 with 2 df, p = exp(-5).
        let g = chi2_gof(&[10, 20, 30], &[1.0 / 3.0; 3], MIN_EXPECTED, 0).unwrap();
        assert_relative_eq!(g.statistic, 10.0, max_relative = 1e-12);
        assert_eq!(g.df, 2);
        assert_relative_eq!(g.p_value, (-5.0_f64).exp(), max_relative = 1e-9);
    }

    #[test]
    fn chi2_pooling_rule() {
        // Row totals 50 and 50, N = 100: smallest expected count in column j is
        // C_j / 2. C = [40, 20, 6, 4, 0, 2, 28] -> weights [20, 10, 3, 2, 0, 1, 14]:
        // bins {0}, {1}, {2, 3}, {4, 5, 6}.
        let t = vec![vec![20, 10, 3, 2, 0, 1, 14], vec![20, 10, 3, 2, 0, 1, 14]];
        let c = chi2_homogeneity(&t, MIN_EXPECTED).unwrap();
        assert_eq!(c.bins, vec![(0, 0), (1, 1), (2, 3), (4, 6)]);
        assert_eq!(c.df, 3);
        assert_eq!(c.statistic, 0.0);
        assert_eq!(c.p_value, 1.0);
        // A sparse right tail joins the last bin.
        let t = vec![vec![30, 20, 1, 1], vec![30, 20, 0, 1]];
        let c = chi2_homogeneity(&t, MIN_EXPECTED).unwrap();
        assert_eq!(c.bins, vec![(0, 0), (1, 3)]);
        // Everything in one category: no degrees of freedom.
        assert!(matches!(
            chi2_homogeneity(&[vec![5, 0], vec![7, 0]], MIN_EXPECTED),
            Err(StatsError::TooFewBins { bins: 1, .. })
        ));
        assert!(matches!(
            chi2_homogeneity(&[vec![5, 1], vec![7]], MIN_EXPECTED),
            Err(StatsError::RaggedTable { row: 1, .. })
        ));
        assert!(matches!(
            chi2_homogeneity(&[vec![5, 1], vec![0, 0]], MIN_EXPECTED),
            Err(StatsError::EmptyRow { row: 1, .. })
        ));
        assert!(chi2_gof(&[1, 2], &[0.5, 0.6], MIN_EXPECTED, 0).is_err());
        assert!(chi2_gof(&[10, 20, 30], &[0.2, 0.3, 0.5], MIN_EXPECTED, 2).is_err());
    }

    #[test]
    fn chi2_homogeneity_rejects_different_multinomials() {
        // Positive control: [0.2, 0.3, 0.5] vs [0.25, 0.3, 0.45], n = 3000
        // each (expected X² ~ 20 on 2 df), rejected at 1e-3; the negative
        // control (same probabilities) is not rejected at 1e-3.
        let mut r = rng(51);
        let p1 = [0.2, 0.3, 0.5];
        let a = multinomial(&mut r, &p1, 3000);
        let b = multinomial(&mut r, &[0.25, 0.3, 0.45], 3000);
        let c = multinomial(&mut r, &p1, 3000);
        let alt = chi2_homogeneity(&[a.clone(), b], MIN_EXPECTED).unwrap();
        assert!(alt.p_value < 1e-3, "p = {}", alt.p_value);
        let null = chi2_homogeneity(&[a, c], MIN_EXPECTED).unwrap();
        assert!(null.p_value > 1e-3, "p = {}", null.p_value);
    }

    #[test]
    fn chi2_calibrated_under_h0() {
        // Sparse tail categories exercise the pooling rule.
        let probs = [0.3, 0.25, 0.2, 0.12, 0.08, 0.03, 0.015, 0.005];
        let mut r = rng(52);
        assert_calibrated("chi2 homogeneity", |_| {
            let a = multinomial(&mut r, &probs, 150);
            let b = multinomial(&mut r, &probs, 100);
            chi2_homogeneity(&[a, b], MIN_EXPECTED).unwrap().p_value
        });
        assert_calibrated("chi2 gof", |_| {
            let a = multinomial(&mut r, &probs, 150);
            chi2_gof(&a, &probs, MIN_EXPECTED, 0).unwrap().p_value
        });
        // And the same gof test rejects a wrong law (positive control, 1e-6).
        let wrong = [0.2, 0.25, 0.2, 0.15, 0.1, 0.05, 0.03, 0.02];
        let a = multinomial(&mut r, &wrong, 2000);
        assert!(chi2_gof(&a, &probs, MIN_EXPECTED, 0).unwrap().p_value < 1e-6);
    }

    // --- Helpers -----------------------------------------------------------------

    #[test]
    fn integer_counts_builds_a_common_width_table() {
        let t = integer_counts(&[&[0, 2, 2, 3], &[1, 1, 5]]);
        assert_eq!(t, vec![vec![1, 0, 2, 1, 0, 0], vec![0, 2, 0, 0, 0, 1]]);
        assert_eq!(integer_counts(&[&[], &[]]), vec![Vec::<u64>::new(); 2]);
    }

    #[test]
    fn binomial_band_definition() {
        let (n, p, level) = (200, 0.05, 0.999);
        let (lo, hi) = binomial_band(n, p, level).unwrap();
        let bin = Binomial::new(p, n).unwrap();
        let tail = 0.5 * (1.0 - level);
        // P(X < lo) <= tail < P(X <= lo); P(X > hi) <= tail < P(X > hi - 1).
        assert!(lo > 0 && bin.cdf(lo - 1) <= tail && bin.cdf(lo) > tail);
        assert!(bin.sf(hi) <= tail && bin.sf(hi - 1) > tail);
        assert!(lo < 10 && hi > 10);
        assert!(binomial_band(10, 1.5, 0.9).is_err());
        assert!(binomial_band(10, 0.5, 1.0).is_err());
    }
}
