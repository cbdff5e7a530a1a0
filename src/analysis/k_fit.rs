//! Eq. 3 of docs/model.md M10: `dN/dt = -K N (N - 1)`, its solution N(t)
//! ([`n_theory`]) and the least-squares fit of the rate constant K to the
//! early decay of a sampled N(t) ([`fit_k`]); and, an addition to the
//! paper, a model with a plateau, `N(t) = N_inf + (N0 - N_inf) / (1 + K N0 t)`
//! ([`plateau_theory`], [`fit_plateau`]), fitted to the whole series: Eq. 3
//! falls to one cluster, while the simulated N(t) levels off once every
//! cluster has reached n_c and stopped moving.
//!
//! Conventions are those of [`crate::analysis`]: time in sweeps, K per sweep
//! per cluster, log residuals `ln N_model - ln N_data`, K fitted as ln K.
//! Eq. 3 is meant only inside its fit window: a curve drawn past it would
//! fall far below a simulated N(t) that has levelled off.
//!
//! Cost: [`n_theory`] is O(1); [`fit_k`] is a one-parameter
//! Levenberg-Marquardt with an analytic Jacobian, O(samples) per iteration
//! (microseconds in all); [`fit_plateau`] a two-parameter one with a
//! finite-difference Jacobian.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn, OMatrix, U1, Vector1};
use serde::{Deserialize, Serialize};

use super::lsq::{Convergence, FitData, fit_in_box, rms, standard_errors};
use super::series::{SeriesError, WindowSource, check_series, choose_window};

/// Default early window of the K fit: from t = 0 up to and including the
/// first sample at which N has fallen to `DEFAULT_K_FRACTION * N0` (the whole
/// series if it never does). Early, because Eq. 3 ignores that aggregates of
/// size >= n_c stop moving, which makes the simulated N(t) level off.
pub const DEFAULT_K_FRACTION: f64 = 0.25;

/// Bounds of ln K seen by the optimiser; they only keep the model finite.
const LN_K_RANGE: (f64, f64) = (-80.0, 30.0);

/// Fewest fitted points (t > 0) for the one-parameter K fit.
const MIN_K_POINTS: usize = 2;

/// Why the K fit could not be made; every message starts with `K fit:`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KFitError {
    /// A malformed series or window.
    #[error("K fit: {0}")]
    Series(#[from] SeriesError),
    /// The K fit takes N0 at t = 0, so the first sample must be at t = 0.
    #[error("K fit: the first sample time must be 0 (N0 is N at t = 0), got t[0] = {t0}")]
    FirstTimeNotZero {
        /// The first sample time found.
        t0: f64,
    },
    /// A value that cannot be a number of clusters (N0 <= 1, N < 1, inf).
    #[error("K fit: value {value} at t = {t} is invalid ({valid})")]
    BadValue {
        /// Sample time of the value.
        t: f64,
        /// The offending value.
        value: f64,
        /// The valid range.
        valid: &'static str,
    },
    /// `J^T J` is singular at the optimum: the data do not determine K.
    #[error("K fit: parameters not identifiable (J^T J singular at the optimum)")]
    Singular,
}

/// Result of the K fit (Eq. 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KFit {
    /// Rate constant K, per sweep per cluster.
    pub k: f64,
    /// Standard error of K.
    #[serde(with = "super::lsq::nan_as_null")]
    pub k_se: f64,
    /// N0 = N at t = 0 (data, not fitted).
    pub n0: f64,
    /// The data fitted (t > 0 in the window, finite N) and the residuals.
    #[serde(flatten)]
    pub data: FitData,
    /// What the optimiser reported.
    #[serde(flatten)]
    pub convergence: Convergence,
}

impl KFit {
    /// The fitted N(t) ([`n_theory`] with this K and N0).
    pub fn n_at(&self, t: f64) -> f64 {
        n_theory(t, self.k, self.n0)
    }
}

/// Eq. 3 solution: `N(t) = 1 / (1 - (1 - 1/N0) exp(-K t))`, which solves
/// `dN/dt = -K N (N - 1)` with `N(0) = N0` (N falls to 1 as t grows).
/// Evaluated as `1 / (-expm1(-K t) + exp(-K t)/N0)`, accurate for small K t.
pub fn n_theory(t: f64, k: f64, n0: f64) -> f64 {
    1.0 / denominator(t, k, n0)
}

/// The integral of Eq. 3's N from 0 to `t`:
/// `[K t + ln(1 + (N0 - 1)(1 - e^{-K t}))] / K` (`N0 t` for K = 0), computed
/// without cancellation. Used by Eq. 4, whose growth term is K N(t).
pub fn n_integral(t: f64, k: f64, n0: f64) -> f64 {
    if k == 0.0 {
        return n0 * t;
    }
    let x = k * t;
    (x + ((n0 - 1.0) * -(-x).exp_m1()).ln_1p()) / k
}

/// The plateau model: `N(t) = N_inf + (N0 - N_inf) / (1 + K N0 t)`.
pub fn plateau_theory(t: f64, k: f64, n0: f64, n_inf: f64) -> f64 {
    n_inf + (n0 - n_inf) / (1.0 + k * n0 * t)
}

/// Result of the plateau fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateauFit {
    /// Rate constant K, per sweep per cluster.
    pub k: f64,
    /// Standard error of K.
    #[serde(with = "super::lsq::nan_as_null")]
    pub k_se: f64,
    /// The plateau N_inf, clusters.
    pub n_inf: f64,
    /// Standard error of N_inf.
    #[serde(with = "super::lsq::nan_as_null")]
    pub n_inf_se: f64,
    /// N0 = N at t = 0 (data, not fitted).
    pub n0: f64,
    /// The data fitted (every t > 0 with a finite N) and the residuals.
    #[serde(flatten)]
    pub data: FitData,
    /// What the optimiser reported.
    #[serde(flatten)]
    pub convergence: Convergence,
}

impl PlateauFit {
    /// The fitted N(t).
    pub fn n_at(&self, t: f64) -> f64 {
        plateau_theory(t, self.k, self.n0, self.n_inf)
    }
}

/// Least-squares fit of the plateau model to every sample with t > 0 and a
/// finite N (same input rules as [`fit_k`]); K is searched within a factor
/// 10^4 of the start, N_inf between min N / 100 and N0.
pub fn fit_plateau(t: &[f64], n: &[f64]) -> Result<PlateauFit, KFitError> {
    let (n0, ts, ns, skipped) = decay_points(t, n, (0.0, f64::INFINITY))?;
    let window = (0.0, t[t.len() - 1]);
    let n_min = ns.iter().copied().fold(f64::INFINITY, f64::min);
    // K from the first half of the decay, as if N_inf were 0.
    let half = ts
        .iter()
        .zip(&ns)
        .find(|&(_, &v)| v <= 0.5 * (n0 + n_min))
        .map_or(ts[ts.len() - 1], |(&t, _)| t);
    let k0 = (1.0 / (n0 * half)).max(1e-300);
    let residuals = |p: &[f64]| -> Vec<f64> {
        ts.iter()
            .zip(&ns)
            .map(|(&t, &v)| plateau_theory(t, p[0], n0, p[1]).ln() - v.ln())
            .collect()
    };
    let lo = [k0 * 1e-4, (n_min / 100.0).max(1e-6)];
    let hi = [k0 * 1e4, n0];
    let starts: Vec<Vec<f64>> = [0.3, 1.0, 3.0]
        .iter()
        .flat_map(|&f| [0.3, 0.9].map(|g| vec![k0 * f, (g * n_min).max(lo[1])]))
        .collect();
    let fit = fit_in_box(&residuals, &lo, &hi, &starts);
    if fit.se.iter().any(|s| s.is_nan()) && !fit.at_bound.iter().any(|&b| b) {
        return Err(KFitError::Singular);
    }
    let (k, n_inf) = (fit.params[0], fit.params[1]);
    Ok(PlateauFit {
        k,
        k_se: fit.se[0],
        n_inf,
        n_inf_se: fit.se[1],
        n0,
        data: FitData {
            window,
            window_source: WindowSource::DefaultAll,
            points: ts.len(),
            skipped,
            rms_log_residual: rms(fit.residuals.iter().copied()),
            rms_residual: rms(ts
                .iter()
                .zip(&ns)
                .map(|(&t, &v)| plateau_theory(t, k, n0, n_inf) - v)),
        },
        convergence: fit.convergence,
    })
}

/// The checked input of a decay fit: N0, then the times and values with
/// `t > 0` inside `window` whose N is finite (each >= 1), and how many were
/// skipped as NaN; at least [`MIN_K_POINTS`].
fn decay_points(
    t: &[f64],
    n: &[f64],
    window: (f64, f64),
) -> Result<(f64, Vec<f64>, Vec<f64>, usize), KFitError> {
    check_series(t, n)?;
    if t[0] != 0.0 {
        return Err(KFitError::FirstTimeNotZero { t0: t[0] });
    }
    let n0 = n[0];
    if !(n0.is_finite() && n0 > 1.0) {
        return Err(KFitError::BadValue {
            t: 0.0,
            value: n0,
            valid: "N0 = N(0) must be finite and > 1",
        });
    }
    let mut ts = Vec::new();
    let mut ns = Vec::new();
    let mut skipped = 0;
    for (&ti, &ni) in t.iter().zip(n) {
        if ti <= 0.0 || ti < window.0 || ti > window.1 {
            continue;
        }
        if ni.is_nan() {
            skipped += 1;
            continue;
        }
        if !(ni.is_finite() && ni >= 1.0) {
            return Err(KFitError::BadValue {
                t: ti,
                value: ni,
                valid: "a cluster count must be finite and >= 1",
            });
        }
        ts.push(ti);
        ns.push(ni);
    }
    if ts.len() < MIN_K_POINTS {
        return Err(SeriesError::TooFewPoints {
            have: ts.len(),
            need: MIN_K_POINTS,
            lo: window.0,
            hi: window.1,
        }
        .into());
    }
    Ok((n0, ts, ns, skipped))
}

/// `1/N(t)`, computed without cancellation.
fn denominator(t: f64, k: f64, n0: f64) -> f64 {
    let x = -k * t;
    -x.exp_m1() + x.exp() / n0
}

/// The K fit as a Levenberg-Marquardt problem in `theta = ln K`.
struct KProblem {
    t: Vec<f64>,
    ln_n: Vec<f64>,
    n0: f64,
    theta: Vector1<f64>,
}

impl KProblem {
    fn k(&self) -> f64 {
        self.theta[0].clamp(LN_K_RANGE.0, LN_K_RANGE.1).exp()
    }
}

impl LeastSquaresProblem<f64, Dyn, U1> for KProblem {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U1>;
    type ParameterStorage = Owned<f64, U1>;

    fn set_params(&mut self, x: &Vector1<f64>) {
        self.theta.copy_from(x);
    }

    fn params(&self) -> Vector1<f64> {
        self.theta
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let k = self.k();
        Some(DVector::from_iterator(
            self.t.len(),
            self.t
                .iter()
                .zip(&self.ln_n)
                .map(|(&t, &ln_n)| -denominator(t, k, self.n0).ln() - ln_n),
        ))
    }

    /// d ln N / dK = -t (N - 1), so d/d(ln K) = -K t (N - 1).
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U1>> {
        let k = self.k();
        Some(OMatrix::<f64, Dyn, U1>::from_iterator(
            self.t.len(),
            self.t
                .iter()
                .map(|&t| -k * t * (n_theory(t, k, self.n0) - 1.0)),
        ))
    }
}

/// Least-squares fit of K (Eq. 3) to the early decay of N(t).
///
/// `t` must start at 0 and be strictly increasing; N0 is `n[0]` (it must be
/// finite and > 1). The fit uses the samples with `t_lo <= t <= t_hi` and
/// `t > 0` whose N is finite (NaN entries are skipped and counted); each must
/// be >= 1. With `window = None` the window is `[0, t_hi]` with `t_hi` the
/// first sample time at which `N <= DEFAULT_K_FRACTION * N0` (0.25 N0), or the
/// last sample if N never falls that far ([`WindowSource::DefaultKFraction`]).
/// Residuals are `ln N(t_i) - ln n_i`; at least 2 points are needed.
pub fn fit_k(t: &[f64], n: &[f64], window: Option<(f64, f64)>) -> Result<KFit, KFitError> {
    check_series(t, n)?;
    let n0 = n[0];
    let (window, window_source) = choose_window(window, || {
        let threshold = DEFAULT_K_FRACTION * n0;
        let hi = t
            .iter()
            .zip(n)
            .find(|&(_, &v)| v <= threshold)
            .map_or(t[t.len() - 1], |(&ti, _)| ti);
        (
            (0.0, hi),
            WindowSource::DefaultKFraction {
                fraction: DEFAULT_K_FRACTION,
            },
        )
    })?;
    let (n0, ts, ns, skipped) = decay_points(t, n, window)?;
    // Start: median of the pointwise inversions of N(t),
    // K_i = [ln(1 - 1/N0) - ln(1 - 1/n_i)] / t_i, valid for 1 < n_i < N0.
    let mut guesses: Vec<f64> = ts
        .iter()
        .zip(&ns)
        .filter(|&(_, &ni)| ni > 1.0 && ni < n0)
        .map(|(&ti, &ni)| ((-1.0 / n0).ln_1p() - (-1.0 / ni).ln_1p()) / ti)
        .filter(|k| k.is_finite() && *k > 0.0)
        .collect();
    guesses.sort_by(f64::total_cmp);
    let k_start = guesses
        .get(guesses.len() / 2)
        .copied()
        .unwrap_or(1.0 / (n0 * ts[ts.len() - 1]));
    let problem = KProblem {
        ln_n: ns.iter().map(|v| v.ln()).collect(),
        t: ts,
        n0,
        theta: Vector1::new(k_start.ln()),
    };
    let (problem, report) = LevenbergMarquardt::new().minimize(problem);
    let k = problem.k();
    let residuals = problem.residuals().ok_or(KFitError::Singular)?;
    // Jacobian with respect to K itself: d ln N / dK = -t (N - 1).
    let jac = DMatrix::from_iterator(
        problem.t.len(),
        1,
        problem.t.iter().map(|&t| -t * (n_theory(t, k, n0) - 1.0)),
    );
    let se = standard_errors(&jac, &residuals).ok_or(KFitError::Singular)?;
    let rms_residual = rms(problem
        .t
        .iter()
        .zip(&problem.ln_n)
        .map(|(&t, &ln_n)| n_theory(t, k, n0) - ln_n.exp()));
    Ok(KFit {
        k,
        k_se: se[0],
        n0,
        data: FitData {
            window,
            window_source,
            points: problem.t.len(),
            skipped,
            rms_log_residual: rms(residuals.iter().copied()),
            rms_residual,
        },
        convergence: Convergence::of(&report),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::synthetic::{K_TRUE, N0_TRUE, log_times, noisy_n};
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn n_theory_solves_the_ode() {
        for &(k, n0) in &[(1e-5, 1500.0), (1e-3, 1000.0), (0.05, 7.0)] {
            assert_eq!(n_theory(0.0, k, n0), n0);
            for &t in &[0.5, 10.0, 300.0, 3000.0] {
                let h = 1e-4 * t;
                let dn = (n_theory(t + h, k, n0) - n_theory(t - h, k, n0)) / (2.0 * h);
                let n = n_theory(t, k, n0);
                let rhs = -k * n * (n - 1.0);
                assert_relative_eq!(dn, rhs, max_relative = 1e-6, epsilon = 1e-12);
            }
        }
    }

    /// Tolerance: K within 5 % (about 5 standard errors here) and within
    /// 4 reported standard errors.
    #[test]
    fn fit_k_recovers_k() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let t = log_times();
        let n = noisy_n(&t, K_TRUE, N0_TRUE, &mut rng);
        let fit = fit_k(&t, &n, None).unwrap();
        assert!(fit.convergence.converged, "{fit:?}");
        assert_eq!(fit.n0, N0_TRUE);
        assert_eq!(
            fit.data.window_source,
            WindowSource::DefaultKFraction {
                fraction: DEFAULT_K_FRACTION
            }
        );
        // The window ends at the first sample with N <= N0/4.
        let hi = fit.data.window.1;
        let i_hi = t.iter().position(|&t| t == hi).unwrap();
        assert!(n[i_hi] <= 0.25 * N0_TRUE);
        assert!(n[..i_hi].iter().all(|&n| n > 0.25 * N0_TRUE));
        assert_eq!(fit.data.points, i_hi); // samples 1..=i_hi
        assert_relative_eq!(fit.k, K_TRUE, max_relative = 0.05);
        assert!((fit.k - K_TRUE).abs() < 4.0 * fit.k_se, "{fit:?}");
        assert!(fit.data.rms_log_residual > 0.015 && fit.data.rms_log_residual < 0.05);

        // A faster decay with a given window.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let n = noisy_n(&t, 1e-3, 1000.0, &mut rng);
        let fit = fit_k(&t, &n, Some((0.0, 30.0))).unwrap();
        assert_eq!(fit.data.window, (0.0, 30.0));
        assert_relative_eq!(fit.k, 1e-3, max_relative = 0.05);
        assert!((fit.k - 1e-3).abs() < 4.0 * fit.k_se, "{fit:?}");
    }

    #[test]
    fn n_integral_is_the_primitive_of_n() {
        for &(k, n0) in &[(1e-5, 1500.0), (1e-3, 1000.0), (0.0, 50.0)] {
            assert_eq!(n_integral(0.0, k, n0), 0.0);
            for &t in &[0.5, 10.0, 300.0, 3e6] {
                let h = 1e-5 * t;
                let d = (n_integral(t + h, k, n0) - n_integral(t - h, k, n0)) / (2.0 * h);
                assert_relative_eq!(d, n_theory(t, k, n0), max_relative = 1e-6);
            }
        }
    }

    #[test]
    fn plateau_fit_recovers_k_and_the_plateau() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let t = log_times();
        let exact: Vec<f64> = t
            .iter()
            .map(|&t| plateau_theory(t, 2e-5, 2000.0, 100.0))
            .collect();
        let mut n = crate::analysis::synthetic::noisy(&exact, 0.02, &mut rng);
        n[0] = 2000.0;
        let fit = fit_plateau(&t, &n).unwrap();
        assert_relative_eq!(fit.k, 2e-5, max_relative = 0.05);
        assert_relative_eq!(fit.n_inf, 100.0, max_relative = 0.05);
        assert!((fit.n_inf - 100.0).abs() < 4.0 * fit.n_inf_se, "{fit:?}");
        assert_eq!(fit.data.points, t.len() - 1);
        assert_eq!(fit.n_at(0.0), 2000.0);
    }

    #[test]
    fn error_cases() {
        let t = [0.0, 1.0, 2.0];
        let n = [100.0, 90.0, 80.0];
        assert!(matches!(
            fit_k(&t[..2], &n[..2], None),
            Err(KFitError::Series(SeriesError::TooFewPoints {
                have: 1,
                need: 2,
                ..
            }))
        ));
        assert!(matches!(
            fit_k(&[1.0, 2.0, 3.0], &n, None),
            Err(KFitError::FirstTimeNotZero { .. })
        ));
        assert!(matches!(
            fit_k(&[0.0, 2.0, 1.0], &n, None),
            Err(KFitError::Series(SeriesError::BadTimes { index: 2, .. }))
        ));
        assert!(matches!(
            fit_k(&t, &[1.0, 1.0, 1.0], None),
            Err(KFitError::BadValue { .. })
        ));
        assert!(matches!(
            fit_k(&t, &n[..2], None),
            Err(KFitError::Series(SeriesError::LengthMismatch { .. }))
        ));
        assert!(matches!(
            fit_k(&t, &n, Some((5.0, 1.0))),
            Err(KFitError::Series(SeriesError::BadWindow { .. }))
        ));
        let msg = fit_k(&t[..2], &n[..2], None).unwrap_err().to_string();
        assert!(msg.starts_with("K fit: 1 usable points"), "{msg}");
    }
}
