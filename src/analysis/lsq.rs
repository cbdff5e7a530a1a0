//! Least-squares pieces shared by the fits: a Levenberg-Marquardt fit of
//! positive parameters in log space inside a box (`fit_in_box`, used by
//! every fit but the one-parameter K fit), the standard errors of the
//! parameters at the optimum, the RMS of residuals, and the parts of a fit's
//! result that every fit reports: the data used and the residuals
//! ([`FitData`]), and what Levenberg-Marquardt said ([`Convergence`]).
//!
//! Cost: the standard errors are O(m p^2 + p^3) for m residuals and p
//! parameters; the RMS is O(m); `fit_in_box` costs 2p + 1 evaluations of
//! the residuals per iteration (a central finite-difference Jacobian).

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, MinimizationReport};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn};
use serde::{Deserialize, Serialize};

use super::series::WindowSource;

/// `sqrt(diag(s^2 (J^T J)^-1))` with `s^2 = SSR / (m - p)`, for the Jacobian
/// `jac` (m x p) of the residuals with respect to the parameters; `None` when
/// `m <= p`, `J^T J` is singular or an error is not finite.
pub(super) fn standard_errors(jac: &DMatrix<f64>, residuals: &DVector<f64>) -> Option<Vec<f64>> {
    let (m, p) = jac.shape();
    if m <= p {
        return None;
    }
    let s2 = residuals.norm_squared() / (m - p) as f64;
    let jtj = jac.transpose() * jac;
    let inv = jtj.try_inverse()?;
    let se: Vec<f64> = (0..p).map(|i| (s2 * inv[(i, i)]).sqrt()).collect();
    se.iter().all(|x| x.is_finite()).then_some(se)
}

/// Root mean square of `values` (0 for none).
pub(super) fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
}

/// The data a fit used and how close its curve came to them (flattened into
/// the JSON of [`super::k_fit::KFit`] and [`super::area_fit::AreaFit`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitData {
    /// Fit window `(t_lo, t_hi)`, inclusive.
    pub window: (f64, f64),
    /// How the window was chosen.
    pub window_source: WindowSource,
    /// Points fitted (after the anchor: t > 0 for K, t > t0 for an area).
    pub points: usize,
    /// Points in the window after the anchor skipped as missing (NaN, and
    /// for an area also <= 0).
    pub skipped: usize,
    /// RMS of `ln model - ln data` over the fitted points (a relative
    /// residual: 0.03 is about 3 %).
    pub rms_log_residual: f64,
    /// RMS of `model - data`, in the data's unit (clusters, sites).
    pub rms_residual: f64,
}

/// What a fit records of its Levenberg-Marquardt run (flattened into the
/// JSON of the fits' results).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Convergence {
    /// Whether Levenberg-Marquardt reported success.
    pub converged: bool,
    /// Its termination reason.
    pub termination: String,
    /// Residual evaluations used (for the area fit, its grid start
    /// included).
    pub evaluations: usize,
}

impl Convergence {
    /// Reads a Levenberg-Marquardt report.
    pub(super) fn of(report: &MinimizationReport<f64>) -> Convergence {
        Convergence {
            converged: report.termination.was_successful(),
            termination: format!("{:?}", report.termination),
            evaluations: report.number_of_evaluations,
        }
    }
}

/// Serde of an `f64` that may be NaN (an error that could not be
/// computed): NaN is written as `null` and read back from it (JSON has no
/// NaN).
pub mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes NaN as `null`, other values as numbers.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_nan() {
            s.serialize_none()
        } else {
            s.serialize_f64(*v)
        }
    }

    /// Reads `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// Residual given to a point where the model is not a finite positive
/// number (an area that overflowed): large, so that the optimiser backs off.
pub(super) const PENALTY: f64 = 30.0;

/// Relative step in the log parameters of the finite-difference Jacobian.
const FD_STEP: f64 = 1e-5;

/// A least-squares problem in `theta = ln p`, each component clamped to its
/// box; `residuals` maps the parameters p themselves to the residuals.
struct BoxProblem<'a> {
    residuals: &'a dyn Fn(&[f64]) -> Vec<f64>,
    lo: DVector<f64>,
    hi: DVector<f64>,
    theta: DVector<f64>,
    cached: Option<DVector<f64>>,
}

impl BoxProblem<'_> {
    fn params(&self, theta: &DVector<f64>) -> Vec<f64> {
        theta
            .iter()
            .zip(self.lo.iter().zip(self.hi.iter()))
            .map(|(&t, (&lo, &hi))| t.clamp(lo, hi).exp())
            .collect()
    }

    fn residuals_at(&self, theta: &DVector<f64>) -> DVector<f64> {
        let r = (self.residuals)(&self.params(theta));
        DVector::from_iterator(
            r.len(),
            r.into_iter()
                .map(|v| if v.is_finite() { v } else { PENALTY }),
        )
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for BoxProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.theta.copy_from(x);
        self.cached = Some(self.residuals_at(x));
    }

    fn params(&self) -> DVector<f64> {
        self.theta.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.cached.clone()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        Some(log_jacobian(self, &self.theta))
    }
}

/// Central differences of the residuals in the log parameters.
fn log_jacobian(problem: &BoxProblem<'_>, theta: &DVector<f64>) -> DMatrix<f64> {
    let base = problem.residuals_at(theta);
    let mut jac = DMatrix::zeros(base.len(), theta.len());
    for j in 0..theta.len() {
        let mut plus = theta.clone();
        let mut minus = theta.clone();
        plus[j] += FD_STEP;
        minus[j] -= FD_STEP;
        let d = (problem.residuals_at(&plus) - problem.residuals_at(&minus)) / (2.0 * FD_STEP);
        jac.set_column(j, &d);
    }
    jac
}

/// The result of [`fit_in_box`].
#[derive(Debug, Clone)]
pub(super) struct BoxFit {
    /// The parameters at the optimum (inside the box).
    pub params: Vec<f64>,
    /// Their standard errors; NaN for a parameter at a bound (it is held
    /// there when the others' errors are computed) or when `J^T J` is
    /// singular.
    pub se: Vec<f64>,
    /// Which parameters ended at a bound of the box.
    pub at_bound: Vec<bool>,
    /// The residuals at the optimum.
    pub residuals: Vec<f64>,
    /// What Levenberg-Marquardt said (evaluations include the start grid).
    pub convergence: Convergence,
}

/// Least squares of `residuals(p)` over positive parameters p, fitted as
/// `ln p` inside the box `lo <= p <= hi` (componentwise, all > 0), started
/// from the best of the points `starts` (each inside the box).
///
/// Non-finite residuals count as [`PENALTY`]. Standard errors are those of
/// p itself: `sqrt(diag(s^2 (J^T J)^-1))` with J the Jacobian with respect
/// to p of the parameters not at a bound and `s^2 = SSR / (m - p_free)`.
pub(super) fn fit_in_box(
    residuals: &dyn Fn(&[f64]) -> Vec<f64>,
    lo: &[f64],
    hi: &[f64],
    starts: &[Vec<f64>],
) -> BoxFit {
    let ln = |v: &[f64]| DVector::from_iterator(v.len(), v.iter().map(|x| x.ln()));
    let mut problem = BoxProblem {
        residuals,
        lo: ln(lo),
        hi: ln(hi),
        theta: ln(&starts[0]),
        cached: None,
    };
    let mut best = (f64::INFINITY, ln(&starts[0]));
    for start in starts {
        let theta = ln(start);
        let cost = problem.residuals_at(&theta).norm_squared();
        if cost < best.0 {
            best = (cost, theta);
        }
    }
    problem.set_params(&best.1);
    let (mut problem, report) = LevenbergMarquardt::new().minimize(problem);
    let theta = DVector::from_iterator(
        problem.theta.len(),
        problem
            .theta
            .iter()
            .zip(problem.lo.iter().zip(problem.hi.iter()))
            .map(|(&t, (&lo, &hi))| t.clamp(lo, hi)),
    );
    problem.theta = theta.clone();
    let params = problem.params(&theta);
    let residuals = problem.residuals_at(&theta);
    let at_bound: Vec<bool> = (0..theta.len())
        .map(|i| {
            let tol = 1e-6 * (1.0 + theta[i].abs());
            theta[i] <= problem.lo[i] + tol || theta[i] >= problem.hi[i] - tol
        })
        .collect();
    // Jacobian with respect to p of the free parameters: d/dp = (d/d ln p) / p.
    let jac_log = log_jacobian(&problem, &theta);
    let free: Vec<usize> = (0..theta.len()).filter(|&i| !at_bound[i]).collect();
    let mut jac = DMatrix::zeros(residuals.len(), free.len());
    for (c, &i) in free.iter().enumerate() {
        jac.set_column(c, &(jac_log.column(i) / params[i]));
    }
    let mut se = vec![f64::NAN; theta.len()];
    if let Some(free_se) = standard_errors(&jac, &residuals) {
        for (c, &i) in free.iter().enumerate() {
            se[i] = free_se[c];
        }
    }
    let mut convergence = Convergence::of(&report);
    convergence.evaluations += starts.len();
    BoxFit {
        params,
        se,
        at_bound,
        residuals: residuals.iter().copied().collect(),
        convergence,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn box_fit_recovers_an_exponential_and_flags_bounds() {
        // y = 3 exp(-t / 7) exactly, fitted in log residuals.
        let t: Vec<f64> = (0..20).map(f64::from).collect();
        let y: Vec<f64> = t.iter().map(|t| 3.0 * (-t / 7.0).exp()).collect();
        let f = |p: &[f64]| -> Vec<f64> {
            t.iter()
                .zip(&y)
                .map(|(t, y)| (p[0] * (-t / p[1]).exp()).ln() - y.ln())
                .collect()
        };
        let fit = fit_in_box(
            &f,
            &[0.1, 0.1],
            &[100.0, 100.0],
            &[vec![1.0, 1.0], vec![2.0, 10.0]],
        );
        assert_relative_eq!(fit.params[0], 3.0, max_relative = 1e-6);
        assert_relative_eq!(fit.params[1], 7.0, max_relative = 1e-6);
        assert_eq!(fit.at_bound, [false, false]);
        // A box that excludes the truth: the time scale ends at its bound.
        let fit = fit_in_box(&f, &[0.1, 0.1], &[100.0, 5.0], &[vec![1.0, 1.0]]);
        assert_eq!(fit.at_bound, [false, true]);
        assert_relative_eq!(fit.params[1], 5.0, max_relative = 1e-9);
        assert!(fit.se[1].is_nan() && fit.se[0].is_finite());
    }

    #[test]
    fn standard_error_of_a_mean() {
        // Residuals x_i - mu with d/dmu = -1: se = s / sqrt(m).
        let r = DVector::from_vec(vec![1.0, -1.0, 2.0, -2.0]);
        let jac = DMatrix::from_element(4, 1, -1.0);
        let se = standard_errors(&jac, &r).unwrap();
        assert_relative_eq!(se[0], (10.0f64 / 3.0 / 4.0).sqrt(), max_relative = 1e-15);
        assert_eq!(standard_errors(&DMatrix::zeros(4, 1), &r), None);
        assert_eq!(
            standard_errors(&DMatrix::zeros(1, 1), &r.rows(0, 1).into()),
            None
        );
        assert_eq!(rms([3.0, 4.0].into_iter()), (12.5f64).sqrt());
        assert_eq!(rms(std::iter::empty()), 0.0);
    }
}
