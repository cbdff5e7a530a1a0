//! Eq. 4 of docs/model.md M10: `dA/dt = K N(t) A - (A - A_final) / tau_c` for a
//! mean aggregate area A(t), with N(t) from the K fit; its solution
//! ([`area_theory`]) and the least-squares fit of tau_c and A_final to a
//! sampled area series ([`fit_area`]).
//!
//! Conventions are those of [`crate::analysis`]: time in sweeps, tau_c in
//! sweeps, areas in lattice sites, log residuals `ln A_model - ln A_data`,
//! the parameters fitted as `(ln tau_c, ln A_final)`.
//!
//! The ODE is integrated by the `ode_solvers` crate's Dormand-Prince 5(4)
//! ([`ode_solvers::Dopri5`]) with relative tolerance 1e-10 and absolute
//! tolerance 1e-10 sites, once from the anchor t0 to the last time, and read
//! at the sample times from its dense output.
//!
//! Cost: a curve is one adaptive integration, tens to hundreds of steps (six
//! evaluations of the right-hand side each) plus O(log steps) per sample.
//! The fit is a two-parameter Levenberg-Marquardt with a central
//! finite-difference Jacobian, started from the best point of a small
//! (tau_c, A_final) grid: a few hundred curves in all.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn, OMatrix, U2, Vector1, Vector2};
use ode_solvers::continuous_output_model::ContinuousOutputModel;
use ode_solvers::dop_shared::IntegrationError;
use ode_solvers::{Dopri5, System};
use serde::{Deserialize, Serialize};

use super::k_fit::{KFit, n_theory};
use super::lsq::{Convergence, FitData, rms, standard_errors};
use super::series::{SeriesError, WindowSource, check_series, check_times, choose_window};

/// Relative tolerance of the ODE solver.
const ODE_RTOL: f64 = 1e-10;

/// Absolute tolerance of the ODE solver, in sites.
const ODE_ATOL: f64 = 1e-10;

/// The area fit keeps tau_c in `[span / F, span * F]` and A_final in
/// `[max(A) / F, max(A) * F]`; a value at a bound is flagged in the report.
const AREA_BOUND_FACTOR: f64 = 1e3;

/// Relative step in the log parameters of the finite-difference Jacobian.
const FD_STEP: f64 = 1e-5;

/// Fewest fitted points (after the anchor A0) for the two-parameter area fit.
const MIN_AREA_POINTS: usize = 3;

/// Why an Eq. 4 curve could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum CurveError {
    /// The times to evaluate the curve at are not valid sample times.
    #[error("area curve: {0}")]
    Times(SeriesError),
    /// A model parameter outside its valid range.
    #[error("invalid parameter {name} = {value}: {valid}")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// The valid range.
        valid: &'static str,
    },
    /// The ODE solver gave up.
    #[error("area curve: {0}")]
    Solver(#[from] IntegrationError),
}

/// Why the area fit could not be made.
#[derive(Debug, thiserror::Error)]
pub enum AreaFitError {
    /// A malformed series or window.
    #[error("area fit: {0}")]
    Series(#[from] SeriesError),
    /// The model could not be evaluated (an invalid K fit, the solver).
    #[error(transparent)]
    Curve(#[from] CurveError),
    /// `J^T J` is singular at the optimum: the data do not determine the
    /// parameters.
    #[error("area fit: parameters not identifiable (J^T J singular at the optimum)")]
    Singular,
}

/// Result of the area fit (Eq. 4) for one area estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AreaFit {
    /// Relaxation (compaction) time tau_c, sweeps.
    pub tau_c: f64,
    /// Standard error of tau_c, conditional on K and A0 (their errors are not
    /// propagated; a noisy A0 can shift tau_c and A_final by more than this).
    pub tau_c_se: f64,
    /// Final area A_final, sites.
    pub a_final: f64,
    /// Standard error of A_final, conditional on K and A0.
    pub a_final_se: f64,
    /// Initial condition A(t0) = A0 (data, not fitted).
    pub a0: f64,
    /// Start of the integration: the first finite, positive area in the window.
    pub t0: f64,
    /// The data fitted (after the anchor t0, finite and > 0) and the
    /// residuals.
    #[serde(flatten)]
    pub data: FitData,
    /// True when tau_c or A_final ended at a bound of the search box
    /// (`[span/1000, span*1000]`, `[max A/1000, max A*1000]`): the data do not
    /// pin that parameter down and its value is only a bound.
    pub at_bound: bool,
    /// What the optimiser reported (its evaluations include the grid start).
    #[serde(flatten)]
    pub convergence: Convergence,
}

impl AreaFit {
    /// The fitted A(t) at the times `t` (which must start at or after
    /// [`AreaFit::t0`]; the curve starts at t0 with A0), using `kfit` for N(t).
    pub fn curve(&self, t: &[f64], kfit: &KFit) -> Result<Vec<f64>, CurveError> {
        let from_t0 = t.first() == Some(&self.t0);
        let mut times = Vec::with_capacity(t.len() + 1);
        if !from_t0 {
            times.push(self.t0);
        }
        times.extend_from_slice(t);
        let mut a = area_theory(&times, kfit, self.tau_c, self.a_final, self.a0)?;
        if !from_t0 {
            a.remove(0);
        }
        Ok(a)
    }
}

/// The right-hand side of Eq. 4 for one set of parameters.
struct Eq4 {
    k: f64,
    n0: f64,
    tau_c: f64,
    a_final: f64,
}

impl System<f64, Vector1<f64>> for Eq4 {
    fn system(&self, t: f64, a: &Vector1<f64>, da: &mut Vector1<f64>) {
        da[0] = self.k * n_theory(t, self.k, self.n0) * a[0] - (a[0] - self.a_final) / self.tau_c;
    }
}

impl Eq4 {
    /// A at every one of `times` (strictly increasing), from `A(times[0]) =
    /// a0`; parameters are assumed valid (checked by the callers).
    fn solve(self, times: &[f64], a0: f64) -> Result<Vec<f64>, IntegrationError> {
        let (Some(&start), Some(&end)) = (times.first(), times.last()) else {
            return Ok(Vec::new());
        };
        if end == start {
            return Ok(vec![a0]);
        }
        let mut dense = ContinuousOutputModel::default();
        Dopri5::new(self, start, end, 0.0, Vector1::new(a0), ODE_RTOL, ODE_ATOL)
            .integrate_with_continuous_output_model(&mut dense)?;
        // The last step ends at `end` up to rounding.
        let covered = dense.bounds().1;
        let mut a: Vec<f64> = times
            .iter()
            .map(|&t| {
                dense
                    .evaluate(t.min(covered))
                    .expect("the dense output covers every time from the start")[0]
            })
            .collect();
        a[0] = a0;
        Ok(a)
    }
}

/// Eq. 4, `dA/dt = K N(t) A - (A - A_final)/tau_c`, with N(t) from `kfit`,
/// integrated from `t[0]` with `A(t[0]) = a0` (Dormand-Prince, see the
/// module docs); returns A at every `t`.
///
/// `t` must be finite, >= 0 and strictly increasing (an empty `t` gives an
/// empty curve); `tau_c > 0`, `a_final >= 0`, `a0 >= 0`, all finite, and
/// `kfit.k >= 0`, `kfit.n0 >= 1`.
pub fn area_theory(
    t: &[f64],
    kfit: &KFit,
    tau_c: f64,
    a_final: f64,
    a0: f64,
) -> Result<Vec<f64>, CurveError> {
    check_times(t).map_err(CurveError::Times)?;
    let checks: [(&'static str, f64, bool, &'static str); 5] = [
        ("tau_c", tau_c, tau_c > 0.0, "finite and > 0"),
        ("a_final", a_final, a_final >= 0.0, "finite and >= 0"),
        ("a0", a0, a0 >= 0.0, "finite and >= 0"),
        ("K", kfit.k, kfit.k >= 0.0, "finite and >= 0"),
        ("N0", kfit.n0, kfit.n0 >= 1.0, "finite and >= 1"),
    ];
    for (name, value, ok, valid) in checks {
        if !(ok && value.is_finite()) {
            return Err(CurveError::BadParameter { name, value, valid });
        }
    }
    let eq = Eq4 {
        k: kfit.k,
        n0: kfit.n0,
        tau_c,
        a_final,
    };
    Ok(eq.solve(t, a0)?)
}

/// The area fit as a Levenberg-Marquardt problem in
/// `theta = (ln tau_c, ln A_final)`, clamped to the search box.
struct AreaProblem {
    /// t0 followed by the fitted times.
    times: Vec<f64>,
    /// ln of the fitted areas (one per time after t0).
    ln_a: Vec<f64>,
    a0: f64,
    k: f64,
    n0: f64,
    lo: Vector2<f64>,
    hi: Vector2<f64>,
    theta: Vector2<f64>,
    /// Residuals at `theta`, cached by `set_params` (`None` if the solver
    /// failed there).
    cached: Option<DVector<f64>>,
}

impl AreaProblem {
    fn clamped(&self, theta: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            theta[0].clamp(self.lo[0], self.hi[0]),
            theta[1].clamp(self.lo[1], self.hi[1]),
        )
    }

    /// Model areas at the fitted times (after t0).
    fn model(&self, theta: &Vector2<f64>) -> Result<Vec<f64>, IntegrationError> {
        let th = self.clamped(theta);
        let eq = Eq4 {
            k: self.k,
            n0: self.n0,
            tau_c: th[0].exp(),
            a_final: th[1].exp(),
        };
        let mut a = eq.solve(&self.times, self.a0)?;
        a.remove(0);
        Ok(a)
    }

    fn residuals_at(&self, theta: &Vector2<f64>) -> Result<DVector<f64>, IntegrationError> {
        let model = self.model(theta)?;
        Ok(DVector::from_iterator(
            self.ln_a.len(),
            model.iter().zip(&self.ln_a).map(|(m, d)| m.ln() - d),
        ))
    }
}

impl LeastSquaresProblem<f64, Dyn, U2> for AreaProblem {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U2>;
    type ParameterStorage = Owned<f64, U2>;

    fn set_params(&mut self, x: &Vector2<f64>) {
        self.theta.copy_from(x);
        self.cached = self.residuals_at(x).ok();
    }

    fn params(&self) -> Vector2<f64> {
        self.theta
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.cached.clone()
    }

    /// Central differences in the log parameters.
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U2>> {
        let mut jac = OMatrix::<f64, Dyn, U2>::zeros(self.ln_a.len());
        for j in 0..2 {
            let mut plus = self.theta;
            let mut minus = self.theta;
            plus[j] += FD_STEP;
            minus[j] -= FD_STEP;
            let rp = self.residuals_at(&plus).ok()?;
            let rm = self.residuals_at(&minus).ok()?;
            for i in 0..self.ln_a.len() {
                jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * FD_STEP);
            }
        }
        Some(jac)
    }
}

/// Least-squares fit of tau_c and A_final (Eq. 4) to a mean aggregate area
/// series `a` sampled at `t`, with N(t) from `kfit`.
///
/// `t` must be finite, >= 0 and strictly increasing. Entries of `a` that are
/// NaN or <= 0 are missing (the mean aggregate area is NaN before any
/// aggregate exists). Within the window (`None`: every sample,
/// [`WindowSource::DefaultAll`]), the first finite positive area is the anchor
/// `A0` at `t0`, where the integration starts; the later finite positive areas
/// are fitted (at least 3) with residuals `ln A(t_i) - ln a_i`. Both
/// parameters are fitted in log space, kept in
/// `tau_c in [span/1000, span*1000]` (span = last fitted time - t0) and
/// `A_final in [max a/1000, max a*1000]`; ending at a bound sets
/// [`AreaFit::at_bound`]. The optimiser starts from the best point of a grid
/// of tau_c over `span * {0.003 .. 10}` and A_final over
/// `{0.5, 0.75, 1, 1.5} * (last area)`.
pub fn fit_area(
    t: &[f64],
    a: &[f64],
    kfit: &KFit,
    window: Option<(f64, f64)>,
) -> Result<AreaFit, AreaFitError> {
    check_series(t, a)?;
    for (name, value, ok) in [
        ("K", kfit.k, kfit.k >= 0.0),
        ("N0", kfit.n0, kfit.n0 >= 1.0),
    ] {
        if !(ok && value.is_finite()) {
            return Err(CurveError::BadParameter {
                name,
                value,
                valid: "K finite and >= 0, N0 finite and >= 1",
            }
            .into());
        }
    }
    let (window, window_source) = choose_window(window, || {
        ((t[0], t[t.len() - 1]), WindowSource::DefaultAll)
    })?;
    let too_few = |have, need| SeriesError::TooFewPoints {
        have,
        need,
        lo: window.0,
        hi: window.1,
    };
    let in_window: Vec<(f64, f64)> = t
        .iter()
        .zip(a)
        .filter(|&(&ti, _)| ti >= window.0 && ti <= window.1)
        .map(|(&ti, &ai)| (ti, ai))
        .collect();
    let valid = |v: f64| v.is_finite() && v > 0.0;
    let Some(anchor) = in_window.iter().position(|&(_, ai)| valid(ai)) else {
        return Err(too_few(0, MIN_AREA_POINTS + 1).into());
    };
    let (t0, a0) = in_window[anchor];
    let mut times = vec![t0];
    let mut data = Vec::new();
    let mut skipped = 0;
    for &(ti, ai) in &in_window[anchor + 1..] {
        if valid(ai) {
            times.push(ti);
            data.push(ai);
        } else {
            skipped += 1;
        }
    }
    if data.len() < MIN_AREA_POINTS {
        return Err(too_few(data.len(), MIN_AREA_POINTS).into());
    }
    let span = times[times.len() - 1] - t0;
    let a_max = data.iter().copied().fold(a0, f64::max);
    let lo = Vector2::new(
        (span / AREA_BOUND_FACTOR).ln(),
        (a_max / AREA_BOUND_FACTOR).ln(),
    );
    let hi = Vector2::new(
        (span * AREA_BOUND_FACTOR).ln(),
        (a_max * AREA_BOUND_FACTOR).ln(),
    );
    let mut problem = AreaProblem {
        ln_a: data.iter().map(|v| v.ln()).collect(),
        times,
        a0,
        k: kfit.k,
        n0: kfit.n0,
        lo,
        hi,
        theta: Vector2::zeros(),
        cached: None,
    };
    // Grid start.
    let a_last = data[data.len() - 1];
    let mut best = (f64::INFINITY, Vector2::new(span.ln(), a_last.ln()));
    let mut grid_evaluations = 0;
    for tau_factor in [0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0] {
        for af_factor in [0.5, 0.75, 1.0, 1.5] {
            let theta = Vector2::new((span * tau_factor).ln(), (a_last * af_factor).ln());
            let cost = problem
                .residuals_at(&theta)
                .map_or(f64::INFINITY, |r| r.norm_squared());
            grid_evaluations += 1;
            if cost < best.0 {
                best = (cost, theta);
            }
        }
    }
    problem.set_params(&best.1);
    let (mut problem, report) = LevenbergMarquardt::new().minimize(problem);
    let theta = problem.clamped(&problem.theta);
    problem.theta = theta;
    let residuals = problem.residuals_at(&theta).map_err(CurveError::from)?;
    let (tau_c, a_final) = (theta[0].exp(), theta[1].exp());
    let at_bound = (0..2).any(|i| {
        let tol = 1e-6 * (1.0 + theta[i].abs());
        theta[i] <= lo[i] + tol || theta[i] >= hi[i] - tol
    });
    // Jacobian with respect to (tau_c, A_final): d/dp = (d/d ln p) / p.
    let jac_log = problem.jacobian().ok_or(AreaFitError::Singular)?;
    let m = residuals.len();
    let mut jac = DMatrix::zeros(m, 2);
    for i in 0..m {
        jac[(i, 0)] = jac_log[(i, 0)] / tau_c;
        jac[(i, 1)] = jac_log[(i, 1)] / a_final;
    }
    let se = standard_errors(&jac, &residuals).ok_or(AreaFitError::Singular)?;
    let model = problem.model(&theta).map_err(CurveError::from)?;
    let rms_residual = rms(model.iter().zip(&data).map(|(m, d)| m - d));
    let mut convergence = Convergence::of(&report);
    convergence.evaluations += grid_evaluations;
    Ok(AreaFit {
        tau_c,
        tau_c_se: se[0],
        a_final,
        a_final_se: se[1],
        a0,
        t0,
        data: FitData {
            window,
            window_source,
            points: m,
            skipped,
            rms_log_residual: rms(residuals.iter().copied()),
            rms_residual,
        },
        at_bound,
        convergence,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::k_fit::fit_k;
    use crate::analysis::synthetic::{
        AF_G, AF_P, K_TRUE, N0_TRUE, TAU_G, TAU_P, exact_kfit, first_area, synthetic,
    };
    use approx::assert_relative_eq;

    #[test]
    fn area_theory_matches_analytic_cases() {
        let t: Vec<f64> = (0..=40).map(|i| 10.0 + 100.0 * i as f64).collect();
        // K N negligible: exponential relaxation to A_final.
        let kf = exact_kfit(1e-14, 100.0);
        let (tau, af, a0) = (700.0, 50.0, 200.0);
        let a = area_theory(&t, &kf, tau, af, a0).unwrap();
        for (&ti, &ai) in t.iter().zip(&a) {
            let exact = af + (a0 - af) * (-(ti - t[0]) / tau).exp();
            assert_relative_eq!(ai, exact, max_relative = 1e-7);
        }
        // Relaxation negligible: A grows as exp(int K N) =
        // (e^{Kt} - c) / (e^{K t0} - c), c = 1 - 1/N0.
        let (k, n0) = (1e-5, 1500.0);
        let kf = exact_kfit(k, n0);
        let a = area_theory(&t, &kf, 1e15, 0.0, 3.0).unwrap();
        let c = 1.0 - 1.0 / n0;
        let g = |t: f64| (k * t).exp() - c;
        for (&ti, &ai) in t.iter().zip(&a) {
            assert_relative_eq!(ai, 3.0 * g(ti) / g(t[0]), max_relative = 1e-7);
        }
        assert!(matches!(
            area_theory(&t, &kf, 0.0, 1.0, 1.0),
            Err(CurveError::BadParameter { name: "tau_c", .. })
        ));
        assert!(matches!(
            area_theory(&[2.0, 1.0], &kf, 1.0, 1.0, 1.0),
            Err(CurveError::Times(SeriesError::BadTimes { index: 1, .. }))
        ));
        assert_eq!(
            area_theory(&[], &kf, 1.0, 1.0, 1.0).unwrap(),
            Vec::<f64>::new()
        );
        assert_eq!(area_theory(&[5.0], &kf, 1.0, 1.0, 7.0).unwrap(), vec![7.0]);
    }

    /// Tolerances, with K fitted from the noisy N (3 % noise on N and A):
    /// with an exact anchor A0, tau_c and A_final within 10 % (worst of 50
    /// seeds: 5.3 %); with A0 taken from the noisy first area, within 20 %
    /// (worst of 50 seeds: 14 %), since the anchor's error shifts the whole
    /// curve and is not part of the standard errors.
    #[test]
    fn fit_area_recovers_tau_and_final_area() {
        let s = synthetic(3);
        let kfit = fit_k(&s.t, &s.n, None).unwrap();
        let first = first_area(&s.t);
        for (a, tau, af, a0) in [(&s.ap, TAU_P, AF_P, 12.0), (&s.ag, TAU_G, AF_G, 8.0)] {
            for (exact_anchor, tol) in [(true, 0.10), (false, 0.20)] {
                let mut a = a.clone();
                if exact_anchor {
                    a[first] = a0;
                }
                let fit = fit_area(&s.t, &a, &kfit, None).unwrap();
                assert!(fit.convergence.converged && !fit.at_bound, "{fit:?}");
                assert_eq!(fit.t0, s.t[first]);
                assert_eq!(fit.a0, a[first]);
                assert_eq!(fit.data.points, s.t.len() - first - 1);
                assert_eq!(fit.data.skipped, 0);
                assert_relative_eq!(fit.tau_c, tau, max_relative = tol);
                assert_relative_eq!(fit.a_final, af, max_relative = tol);
                assert!(fit.tau_c_se > 0.0 && fit.tau_c_se < 0.05 * tau, "{fit:?}");
                assert!(
                    fit.a_final_se > 0.0 && fit.a_final_se < 0.05 * af,
                    "{fit:?}"
                );
                assert!(fit.data.rms_log_residual > 0.015 && fit.data.rms_log_residual < 0.05);
                // The fitted curve starts at A0 at t0.
                let curve = fit.curve(&[fit.t0, 4000.0], &kfit).unwrap();
                assert_eq!(curve[0], fit.a0);
            }
        }
    }

    /// The standard errors are conditional on K and A0: with both exact, the
    /// truth lies within 4 of them.
    #[test]
    fn area_standard_errors_are_calibrated_given_k_and_a0() {
        let s = synthetic(5);
        let kfit = exact_kfit(K_TRUE, N0_TRUE);
        let first = first_area(&s.t);
        for (a, tau, af, a0) in [(&s.ap, TAU_P, AF_P, 12.0), (&s.ag, TAU_G, AF_G, 8.0)] {
            let mut a = a.clone();
            a[first] = a0;
            let fit = fit_area(&s.t, &a, &kfit, None).unwrap();
            assert!((fit.tau_c - tau).abs() < 4.0 * fit.tau_c_se, "{fit:?}");
            assert!((fit.a_final - af).abs() < 4.0 * fit.a_final_se, "{fit:?}");
        }
    }

    #[test]
    fn error_cases() {
        let kfit = exact_kfit(1e-3, 100.0);
        let a = [f64::NAN, 10.0, 12.0, 11.0];
        let t = [0.0, 1.0, 2.0, 3.0];
        let err = fit_area(&t, &a, &kfit, None).unwrap_err();
        assert!(
            matches!(
                err,
                AreaFitError::Series(SeriesError::TooFewPoints {
                    have: 2,
                    need: 3,
                    ..
                })
            ),
            "{err:?}"
        );
        assert!(
            err.to_string().starts_with("area fit: 2 usable points"),
            "{err}"
        );
        assert!(matches!(
            fit_area(&t, &[f64::NAN; 4], &kfit, None),
            Err(AreaFitError::Series(SeriesError::TooFewPoints {
                have: 0,
                need: 4,
                ..
            }))
        ));
        assert!(matches!(
            fit_area(&t, &a[..3], &kfit, None),
            Err(AreaFitError::Series(SeriesError::LengthMismatch { .. }))
        ));
        assert!(matches!(
            fit_area(&t, &a, &exact_kfit(-1.0, 100.0), None),
            Err(AreaFitError::Curve(CurveError::BadParameter {
                name: "K",
                ..
            }))
        ));
        assert!(matches!(
            fit_area(&t, &a, &kfit, Some((f64::NAN, 1.0))),
            Err(AreaFitError::Series(SeriesError::BadWindow { .. }))
        ));
    }
}
