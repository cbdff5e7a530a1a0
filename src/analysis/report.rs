//! Both M10 fits of one series ([`FitReport::fit`]: K, then Eq. 4 for the
//! perimeter and the gyration area estimates), the report they make (the
//! contents of `fit.json`, written by [`crate::io::fits`]) with its text
//! summary, and the fitted curves on a fine time grid ([`theory_curves`],
//! the rows of `theory.csv`).
//!
//! A failed area fit (e.g. no aggregate ever formed) is recorded with its
//! reason ([`AreaOutcome::Failed`]) instead of discarding the K fit.
//!
//! Cost: the fits' (see [`super::k_fit`], [`super::area_fit`]);
//! [`theory_curves`] is two Eq. 4 curves on its grid.

use serde::{Deserialize, Serialize};

use super::area_fit::{AreaFit, CurveError, fit_area};
use super::k_fit::{KFit, KFitError, fit_k};
use super::lsq::Convergence;
use super::series::WindowSource;

/// Points per decade of the [`theory_curves`] grid.
pub const THEORY_POINTS_PER_DECADE: u32 = 40;

/// Outcome of one area fit inside a [`FitReport`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum AreaOutcome {
    /// The fit ran.
    Fitted(AreaFit),
    /// The fit could not run; `error` names the column and says why.
    Failed {
        /// Why.
        error: String,
    },
}

/// The M10 fits of one series, as written to `fit.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The file fitted (`ensemble.csv` or `timeseries.csv`, with its folder).
    pub source: String,
    /// Column holding N(t).
    pub clusters_column: String,
    /// The K fit (Eq. 3).
    pub k: KFit,
    /// Eq. 4 fitted to the perimeter area estimate `A_P` (column named in
    /// `area_perimeter_column`).
    pub area_perimeter: AreaOutcome,
    /// Column of the perimeter area estimate.
    pub area_perimeter_column: String,
    /// Eq. 4 fitted to the gyration area estimate `A_g`.
    pub area_gyration: AreaOutcome,
    /// Column of the gyration area estimate.
    pub area_gyration_column: String,
}

/// One column of a series to fit, with the name the report records.
#[derive(Debug, Clone, Copy)]
pub struct Named<'a> {
    /// Column name (e.g. `clusters_mean`).
    pub name: &'a str,
    /// Its values, one per sample time (NaN where missing).
    pub values: &'a [f64],
}

impl FitReport {
    /// Fits K to `clusters` ([`fit_k`], window `k_window`, `None` for the
    /// default), then Eq. 4 to each area estimate ([`fit_area`], default
    /// window), all sampled at `t`; `source` names the data in the report.
    /// A failed K fit is an error; a failed area fit is recorded.
    pub fn fit(
        source: &str,
        t: &[f64],
        clusters: Named<'_>,
        area_perimeter: Named<'_>,
        area_gyration: Named<'_>,
        k_window: Option<(f64, f64)>,
    ) -> Result<FitReport, KFitError> {
        let k = fit_k(t, clusters.values, k_window)?;
        let outcome = |a: Named<'_>| match fit_area(t, a.values, &k, None) {
            Ok(fit) => AreaOutcome::Fitted(fit),
            Err(e) => AreaOutcome::Failed {
                error: format!("column `{}`: {e}", a.name),
            },
        };
        Ok(FitReport {
            source: source.to_string(),
            clusters_column: clusters.name.to_string(),
            area_perimeter: outcome(area_perimeter),
            area_perimeter_column: area_perimeter.name.to_string(),
            area_gyration: outcome(area_gyration),
            area_gyration_column: area_gyration.name.to_string(),
            k,
        })
    }

    /// A short human-readable multi-line summary.
    pub fn summary(&self) -> String {
        let k = &self.k;
        let rule = match k.data.window_source {
            WindowSource::DefaultKFraction { fraction } => {
                format!("default: until N <= {fraction} N0")
            }
            WindowSource::Given => "given".to_string(),
            WindowSource::DefaultAll => "default: all samples".to_string(),
        };
        let mut s = format!("fit of {}\n", self.source);
        s.push_str(&format!(
            "K = {:.4e} ± {:.2e} per sweep per cluster (N0 = {}, `{}`)\n",
            k.k, k.k_se, k.n0, self.clusters_column
        ));
        s.push_str(&format!(
            "  window t in [{:.1}, {:.1}] ({rule}), {} points, rms residual {:.3} in ln N ({:.3} clusters){}\n",
            k.data.window.0,
            k.data.window.1,
            k.data.points,
            k.data.rms_log_residual,
            k.data.rms_residual,
            not_converged(&k.convergence)
        ));
        for (name, col, outcome) in [
            (
                "area_perimeter",
                &self.area_perimeter_column,
                &self.area_perimeter,
            ),
            (
                "area_gyration",
                &self.area_gyration_column,
                &self.area_gyration,
            ),
        ] {
            match outcome {
                AreaOutcome::Fitted(a) => {
                    s.push_str(&format!(
                        "{name} (`{col}`): tau_c = {:.4} ± {:.3} sweeps, A_final = {:.4} ± {:.3} sites\n",
                        a.tau_c, a.tau_c_se, a.a_final, a.a_final_se
                    ));
                    s.push_str(&format!(
                        "  A0 = {:.4} at t0 = {:.1}, window t in [{:.1}, {:.1}], {} points, rms residual {:.3} in ln A ({:.3} sites){}{}\n",
                        a.a0,
                        a.t0,
                        a.data.window.0,
                        a.data.window.1,
                        a.data.points,
                        a.data.rms_log_residual,
                        a.data.rms_residual,
                        if a.at_bound { ", AT SEARCH BOUND" } else { "" },
                        not_converged(&a.convergence)
                    ));
                }
                AreaOutcome::Failed { error } => {
                    s.push_str(&format!("{name} (`{col}`): not fitted: {error}\n"));
                }
            }
        }
        s
    }
}

/// The summary's note on a fit that did not converge (empty if it did).
fn not_converged(c: &Convergence) -> String {
    if c.converged {
        String::new()
    } else {
        format!(", NOT CONVERGED ({})", c.termination)
    }
}

/// The fitted curves at one time of the [`theory_curves`] grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TheoryPoint {
    /// Time, sweeps.
    pub t: f64,
    /// N(t), Eq. 3 with the fitted K.
    pub clusters: f64,
    /// A(t), Eq. 4 fitted to the perimeter area estimate (NaN before its
    /// anchor t0, and everywhere when that fit failed).
    pub area_perimeter: f64,
    /// A(t), Eq. 4 fitted to the gyration area estimate (NaN likewise).
    pub area_gyration: f64,
}

/// The fitted curves on a fine logarithmic grid over the positive sample
/// times `times` of the data fitted: from the smallest to the largest (both
/// included), [`THEORY_POINTS_PER_DECADE`] points per decade; empty when no
/// time is positive and finite.
pub fn theory_curves(report: &FitReport, times: &[f64]) -> Result<Vec<TheoryPoint>, CurveError> {
    let positive = times.iter().copied().filter(|&t| t > 0.0 && t.is_finite());
    let t_lo = positive.clone().fold(f64::INFINITY, f64::min);
    let t_hi = positive.fold(0.0, f64::max);
    if !t_lo.is_finite() {
        return Ok(Vec::new());
    }
    let decades = (t_hi / t_lo).log10();
    let steps = (decades * THEORY_POINTS_PER_DECADE as f64).ceil().max(1.0) as usize;
    let mut grid: Vec<f64> = (0..=steps)
        .map(|i| t_lo * 10f64.powf(decades * i as f64 / steps as f64))
        .collect();
    grid[0] = t_lo;
    grid[steps] = t_hi;
    grid.dedup();
    let area = |outcome: &AreaOutcome| -> Result<Vec<f64>, CurveError> {
        let mut values = vec![f64::NAN; grid.len()];
        if let AreaOutcome::Fitted(a) = outcome {
            let from = grid.partition_point(|&t| t < a.t0);
            let curve = a.curve(&grid[from..], &report.k)?;
            values[from..].copy_from_slice(&curve);
        }
        Ok(values)
    };
    let ap = area(&report.area_perimeter)?;
    let ag = area(&report.area_gyration)?;
    Ok(grid
        .iter()
        .enumerate()
        .map(|(i, &t)| TheoryPoint {
            t,
            clusters: report.k.n_at(t),
            area_perimeter: ap[i],
            area_gyration: ag[i],
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::synthetic::{K_TRUE, TAU_G, TAU_P, synthetic};
    use approx::assert_relative_eq;

    fn fit(s: &crate::analysis::synthetic::Synthetic, k_window: Option<(f64, f64)>) -> FitReport {
        let named = |name, values| Named { name, values };
        FitReport::fit(
            "synthetic",
            &s.t,
            named("clusters", &s.n),
            named("area_perimeter", &s.ap),
            named("area_gyration", &s.ag),
            k_window,
        )
        .unwrap()
    }

    #[test]
    fn report_holds_both_fits_and_a_summary() {
        let s = synthetic(4);
        let report = fit(&s, None);
        assert_eq!(report.clusters_column, "clusters");
        assert_relative_eq!(report.k.k, K_TRUE, max_relative = 0.05);
        for (outcome, tau) in [
            (&report.area_perimeter, TAU_P),
            (&report.area_gyration, TAU_G),
        ] {
            match outcome {
                AreaOutcome::Fitted(f) => assert_relative_eq!(f.tau_c, tau, max_relative = 0.1),
                AreaOutcome::Failed { error } => panic!("area fit failed: {error}"),
            }
        }
        let summary = report.summary();
        assert!(
            summary.contains("K = ") && summary.contains("tau_c = "),
            "{summary}"
        );
        assert_eq!(summary.lines().count(), 7, "{summary}");

        // No aggregate ever formed: K fitted, the areas recorded as failed.
        let nan = vec![f64::NAN; s.t.len()];
        let report = FitReport::fit(
            "none",
            &s.t,
            Named {
                name: "clusters_mean",
                values: &s.n,
            },
            Named {
                name: "area_perimeter_mean",
                values: &nan,
            },
            Named {
                name: "area_gyration_mean",
                values: &nan,
            },
            None,
        )
        .unwrap();
        match &report.area_perimeter {
            AreaOutcome::Failed { error } => assert!(
                error.starts_with("column `area_perimeter_mean`: area fit: 0 usable points"),
                "{error}"
            ),
            other => panic!("{other:?}"),
        }
        assert!(report.summary().contains("not fitted"));
        // A given K window is used and reported.
        let given = fit(&s, Some((0.0, 100.0)));
        assert_eq!(given.k.data.window, (0.0, 100.0));
        assert_eq!(given.k.data.window_source, WindowSource::Given);
    }

    #[test]
    fn theory_curves_follow_the_fits_on_a_log_grid() {
        let s = synthetic(5);
        let report = fit(&s, None);
        let points = theory_curves(&report, &s.t).unwrap();
        let t: Vec<f64> = points.iter().map(|p| p.t).collect();
        // From the first positive sample (t = 1) to the last (4000), 40 per decade.
        assert_eq!(t[0], 1.0);
        assert_eq!(*t.last().unwrap(), 4000.0);
        assert!(t.windows(2).all(|w| w[0] < w[1]));
        let decades = 4000f64.log10();
        assert_eq!(
            t.len(),
            (decades * THEORY_POINTS_PER_DECADE as f64).ceil() as usize + 1
        );
        for p in &points {
            assert_eq!(p.clusters, report.k.n_at(p.t));
        }
        let AreaOutcome::Fitted(fit) = &report.area_perimeter else {
            panic!("area fit failed");
        };
        let from = t.partition_point(|&t| t < fit.t0);
        assert!(from > 0 && points[..from].iter().all(|p| p.area_perimeter.is_nan()));
        let curve = fit.curve(&t[from..], &report.k).unwrap();
        for (p, a) in points[from..].iter().zip(&curve) {
            assert_eq!(p.area_perimeter, *a);
        }
        assert_eq!(theory_curves(&report, &[0.0]).unwrap(), Vec::new());
    }
}
