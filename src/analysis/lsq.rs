//! Least-squares pieces shared by the K fit and the area fit: the standard
//! errors of the parameters at the optimum, the RMS of residuals, and the
//! parts of a fit's result that both fits report: the data used and the
//! residuals ([`FitData`]), and what Levenberg-Marquardt said
//! ([`Convergence`]).
//!
//! Cost: the standard errors are O(m p^2 + p^3) for m residuals and p
//! parameters (p <= 2 here); the RMS is O(m).

use levenberg_marquardt::MinimizationReport;
use nalgebra::{DMatrix, DVector};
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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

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
