//! The M10 fits of one series ([`FitReport::fit`]): K of Eq. 3 on the early
//! decay, the plateau model on the whole decay, and Eq. 4 for each area
//! estimate twice, with the simulated N(t) (the model that fits) and with
//! Eq. 3's N(t) and K (the paper's procedure, for comparison); the report
//! they make (the contents of `fit.json`, written by [`crate::io::fits`])
//! with its text summary; and the fitted curves on a fine time grid
//! ([`theory_curves`], the columns of `theory.csv`).
//!
//! A failed plateau or area fit (e.g. no aggregate ever formed) is recorded
//! with its reason ([`Outcome::Failed`]) instead of discarding the K fit.
//!
//! Cost: the fits' (see [`super::k_fit`], [`super::area_fit`]);
//! [`theory_curves`] is one Eq. 4 curve per area fit on its grid.

use serde::{Deserialize, Serialize};

use super::area_fit::{A0, AreaFit, AreaSpec, CurveError, Forcing, NSource, Rate, fit_area};
use super::k_fit::{KFit, KFitError, PlateauFit, fit_k, fit_plateau};
use super::lsq::Convergence;
use super::series::WindowSource;

/// Points per decade of the [`theory_curves`] grid.
pub const THEORY_POINTS_PER_DECADE: u32 = 40;

/// A fit that ran, or why it could not.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Outcome<T> {
    /// The fit ran.
    Fitted(T),
    /// The fit could not run; `error` says why.
    Failed {
        /// Why.
        error: String,
    },
}

impl<T> Outcome<T> {
    /// The fit, if it ran.
    pub fn fitted(&self) -> Option<&T> {
        match self {
            Outcome::Fitted(f) => Some(f),
            Outcome::Failed { .. } => None,
        }
    }
}

/// Whether the rate constant of Eq. 4 with the simulated N(t) is fitted or
/// taken from the Eq. 3 fit.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    Serialize,
    Deserialize,
    strum::EnumString,
    strum::Display,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum RateChoice {
    /// Fitted (its own rate constant; the default).
    #[default]
    Free,
    /// K of the Eq. 3 fit.
    Shared,
}

/// What [`FitReport::fit`] fits.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FitOptions {
    /// Window of the K fit (`None`: until N <= N0 / 4).
    pub k_window: Option<(f64, f64)>,
    /// Window of the area fits (`None`: every sample).
    pub area_window: Option<(f64, f64)>,
    /// A0 from the window's first area or fitted.
    pub a0: A0,
    /// The rate constant of Eq. 4 with the simulated N(t).
    pub rate: RateChoice,
}

/// One area fit of a report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AreaEntry {
    /// Its curve's name in `theory.csv`: the column it models
    /// (`area_perimeter`), with `_eq3` for the fit with Eq. 3's N(t).
    pub name: String,
    /// The input column fitted.
    pub column: String,
    /// The fit.
    pub fit: Outcome<AreaFit>,
}

/// The M10 fits of one series, as written to `fit.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The data fitted (a file, or a scan's grid point).
    pub source: String,
    /// Column holding N(t).
    pub clusters_column: String,
    /// The K fit (Eq. 3), on the early decay.
    pub k: KFit,
    /// The plateau model, on every sample.
    pub plateau: Outcome<PlateauFit>,
    /// Eq. 4 for each area column: with the simulated N(t), then with Eq.
    /// 3's.
    pub areas: Vec<AreaEntry>,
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
    /// Fits K to `clusters` ([`fit_k`]) and the plateau model
    /// ([`fit_plateau`]), then Eq. 4 to each of `areas` (`(curve name,
    /// column)`, e.g. `("area_perimeter", ...)`) with the simulated N(t)
    /// (rate per `opts.rate`) and with Eq. 3's N(t) and K, all sampled at
    /// `t`; `source` names the data. A failed K fit is an error; the other
    /// failures are recorded.
    pub fn fit(
        source: &str,
        t: &[f64],
        clusters: Named<'_>,
        areas: &[(&str, Named<'_>)],
        opts: &FitOptions,
    ) -> Result<FitReport, KFitError> {
        let k = fit_k(t, clusters.values, opts.k_window)?;
        let plateau = match fit_plateau(t, clusters.values) {
            Ok(p) => Outcome::Fitted(p),
            Err(e) => Outcome::Failed {
                error: format!("plateau model: {e}"),
            },
        };
        let simulated = Forcing::sampled(t, clusters.values);
        let eq3 = Forcing::eq3(&k);
        let a0 = opts.a0;
        let mut entries = Vec::new();
        for (name, a) in areas {
            let runs: [(String, Result<&Forcing, String>, Rate); 2] = [
                (
                    (*name).to_owned(),
                    simulated
                        .as_ref()
                        .map_err(|e| format!("simulated N(t): {e}")),
                    match opts.rate {
                        RateChoice::Free => Rate::Free(k.k),
                        RateChoice::Shared => Rate::Fixed(k.k),
                    },
                ),
                (format!("{name}_eq3"), Ok(&eq3), Rate::Fixed(k.k)),
            ];
            for (entry_name, forcing, rate) in runs {
                let spec = AreaSpec {
                    rate,
                    a0,
                    window: opts.area_window,
                };
                let fit = forcing
                    .and_then(|f| fit_area(t, a.values, f, &spec).map_err(|e| e.to_string()));
                entries.push(AreaEntry {
                    name: entry_name,
                    column: a.name.to_owned(),
                    fit: match fit {
                        Ok(f) => Outcome::Fitted(f),
                        Err(error) => Outcome::Failed {
                            error: format!("column `{}`: {error}", a.name),
                        },
                    },
                });
            }
        }
        Ok(FitReport {
            source: source.to_string(),
            clusters_column: clusters.name.to_string(),
            k,
            plateau,
            areas: entries,
        })
    }

    /// The area fit named `name` (see [`AreaEntry::name`]), if it ran.
    pub fn area(&self, name: &str) -> Option<&AreaFit> {
        self.areas
            .iter()
            .find(|e| e.name == name)
            .and_then(|e| e.fit.fitted())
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
            "Eq. 3: K = {:.4e} ± {:.2e} per sweep per cluster (N0 = {}, `{}`)\n",
            k.k, k.k_se, k.n0, self.clusters_column
        ));
        s.push_str(&format!(
            "  window t in [{}, {}] ({rule}), {} points, rms residual {:.3} in ln N{}; not valid past the window\n",
            k.data.window.0,
            k.data.window.1,
            k.data.points,
            k.data.rms_log_residual,
            not_converged(&k.convergence)
        ));
        match &self.plateau {
            Outcome::Fitted(p) => s.push_str(&format!(
                "plateau model: K = {:.4e} ± {:.2e}, N_inf = {:.2} ± {:.2}, {} points, rms residual {:.3} in ln N{}\n",
                p.k,
                p.k_se,
                p.n_inf,
                p.n_inf_se,
                p.data.points,
                p.data.rms_log_residual,
                not_converged(&p.convergence)
            )),
            Outcome::Failed { error } => s.push_str(&format!("plateau model not fitted: {error}\n")),
        }
        for entry in &self.areas {
            match &entry.fit {
                Outcome::Fitted(a) => {
                    let n = match a.model.n_source {
                        NSource::Simulated => "simulated N(t)",
                        NSource::Eq3 => "Eq. 3's N(t), K fixed (the paper's)",
                    };
                    let rate = if a.model.rate_fitted {
                        format!("rate {:.3e} ± {:.2e} fitted", a.rate, a.rate_se)
                    } else {
                        format!("rate {:.3e} fixed", a.rate)
                    };
                    s.push_str(&format!(
                        "Eq. 4 on `{}` with {n}: tau_c = {:.4} ± {:.3} sweeps, A_final = {:.4} ± {:.3} sites, {rate}\n",
                        entry.column, a.tau_c, a.tau_c_se, a.a_final, a.a_final_se
                    ));
                    s.push_str(&format!(
                        "  A0 = {:.4} at t0 = {}, tau_c in [{}, {}], {} points, rms residual {:.3} in ln A{}{}\n",
                        a.a0,
                        a.t0,
                        a.tau_bounds.0,
                        a.tau_bounds.1,
                        a.data.points,
                        a.data.rms_log_residual,
                        if a.at_bound.is_empty() {
                            String::new()
                        } else {
                            format!(", AT SEARCH BOUND: {}", a.at_bound.join(", "))
                        },
                        not_converged(&a.convergence)
                    ));
                }
                Outcome::Failed { error } => {
                    s.push_str(&format!("{}: not fitted: {error}\n", entry.name));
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

/// The fitted curves on a grid ([`theory_curves`]): column names as in
/// `theory.csv` and their values (NaN where a curve is undefined).
#[derive(Debug, Clone, PartialEq)]
pub struct TheoryGrid {
    /// Times, sweeps.
    pub t: Vec<f64>,
    /// `(name, values)`: `clusters` (Eq. 3, only inside its window),
    /// `clusters_plateau`, then one per area fit ([`AreaEntry::name`]).
    pub columns: Vec<(String, Vec<f64>)>,
}

/// The fitted curves of `report` on a fine logarithmic grid over the
/// positive sample times `times` of the data fitted (from the smallest to
/// the largest, both included, [`THEORY_POINTS_PER_DECADE`] points per
/// decade), `n` the N(t) fitted (for the fits with the simulated N(t));
/// empty when no time is positive and finite.
pub fn theory_curves(
    report: &FitReport,
    times: &[f64],
    n: &[f64],
) -> Result<TheoryGrid, CurveError> {
    let positive = times.iter().copied().filter(|&t| t > 0.0 && t.is_finite());
    let t_lo = positive.clone().fold(f64::INFINITY, f64::min);
    let t_hi = positive.fold(0.0, f64::max);
    let names = std::iter::once("clusters".to_owned())
        .chain(std::iter::once("clusters_plateau".to_owned()))
        .chain(report.areas.iter().map(|e| e.name.clone()));
    if !t_lo.is_finite() {
        return Ok(TheoryGrid {
            t: Vec::new(),
            columns: names.map(|n| (n, Vec::new())).collect(),
        });
    }
    let decades = (t_hi / t_lo).log10();
    let steps = (decades * THEORY_POINTS_PER_DECADE as f64).ceil().max(1.0) as usize;
    let mut grid: Vec<f64> = (0..=steps)
        .map(|i| t_lo * 10f64.powf(decades * i as f64 / steps as f64))
        .collect();
    grid[0] = t_lo;
    grid[steps] = t_hi;
    grid.dedup();
    let k_hi = report.k.data.window.1;
    let mut columns = vec![
        (
            "clusters".to_owned(),
            grid.iter()
                .map(|&t| {
                    if t <= k_hi {
                        report.k.n_at(t)
                    } else {
                        f64::NAN
                    }
                })
                .collect(),
        ),
        (
            "clusters_plateau".to_owned(),
            match &report.plateau {
                Outcome::Fitted(p) => grid.iter().map(|&t| p.n_at(t)).collect(),
                Outcome::Failed { .. } => vec![f64::NAN; grid.len()],
            },
        ),
    ];
    let simulated = Forcing::sampled(times, n).ok();
    let eq3 = Forcing::eq3(&report.k);
    for entry in &report.areas {
        let mut values = vec![f64::NAN; grid.len()];
        if let Outcome::Fitted(a) = &entry.fit {
            let forcing = match a.model.n_source {
                NSource::Simulated => simulated.as_ref(),
                NSource::Eq3 => Some(&eq3),
            };
            if let Some(forcing) = forcing {
                let from = grid.partition_point(|&t| t < a.t0);
                let to = grid.partition_point(|&t| t <= a.data.window.1.max(a.t0));
                if from < to {
                    let curve = a.curve(&grid[from..to], forcing)?;
                    values[from..to].copy_from_slice(&curve);
                }
            }
        }
        columns.push((entry.name.clone(), values));
    }
    Ok(TheoryGrid { t: grid, columns })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::synthetic::{K_TRUE, TAU_G, TAU_P, synthetic};
    use approx::assert_relative_eq;

    fn fit(s: &crate::analysis::synthetic::Synthetic, opts: &FitOptions) -> FitReport {
        let named = |name, values| Named { name, values };
        FitReport::fit(
            "synthetic",
            &s.t,
            named("clusters", &s.n),
            &[
                ("area_perimeter", named("area_perimeter", &s.ap)),
                ("area_gyration", named("area_gyration", &s.ag)),
            ],
            opts,
        )
        .unwrap()
    }

    #[test]
    fn report_holds_every_fit_and_a_summary() {
        let s = synthetic(4);
        let report = fit(&s, &FitOptions::default());
        assert_eq!(report.clusters_column, "clusters");
        assert_relative_eq!(report.k.k, K_TRUE, max_relative = 0.05);
        let names: Vec<&str> = report.areas.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "area_perimeter",
                "area_perimeter_eq3",
                "area_gyration",
                "area_gyration_eq3"
            ]
        );
        // The synthetic areas follow Eq. 4 with Eq. 3's N: the paper's fit
        // recovers tau_c.
        for (name, tau) in [("area_perimeter_eq3", TAU_P), ("area_gyration_eq3", TAU_G)] {
            let a = report.area(name).unwrap();
            assert_eq!(a.model.n_source, NSource::Eq3);
            assert_relative_eq!(a.tau_c, tau, max_relative = 0.2);
        }
        let a = report.area("area_perimeter").unwrap();
        assert_eq!(a.model.n_source, NSource::Simulated);
        assert!(a.model.rate_fitted);
        assert!(report.plateau.fitted().is_some());
        let summary = report.summary();
        assert!(
            summary.contains("K = ") && summary.contains("tau_c = "),
            "{summary}"
        );
        assert!(summary.contains("not valid past the window"), "{summary}");

        // No aggregate ever formed: K fitted, the areas recorded as failed.
        let nan = vec![f64::NAN; s.t.len()];
        let report = FitReport::fit(
            "none",
            &s.t,
            Named {
                name: "clusters_mean",
                values: &s.n,
            },
            &[(
                "area_perimeter",
                Named {
                    name: "area_perimeter_mean",
                    values: &nan,
                },
            )],
            &FitOptions::default(),
        )
        .unwrap();
        match &report.areas[0].fit {
            Outcome::Failed { error } => assert!(
                error.starts_with("column `area_perimeter_mean`: area fit: 0 usable points"),
                "{error}"
            ),
            other => panic!("{other:?}"),
        }
        assert!(report.summary().contains("not fitted"));
        // A given K window is used and reported; a shared rate is K.
        let opts = FitOptions {
            k_window: Some((0.0, 100.0)),
            rate: RateChoice::Shared,
            ..FitOptions::default()
        };
        let given = fit(&s, &opts);
        assert_eq!(given.k.data.window, (0.0, 100.0));
        assert_eq!(given.k.data.window_source, WindowSource::Given);
        let a = given.area("area_perimeter").unwrap();
        assert!(!a.model.rate_fitted && a.rate == given.k.k);
    }

    #[test]
    fn theory_curves_follow_the_fits_on_a_log_grid() {
        let s = synthetic(5);
        let report = fit(&s, &FitOptions::default());
        let grid = theory_curves(&report, &s.t, &s.n).unwrap();
        let t = &grid.t;
        // From the first positive sample (t = 1) to the last (4000), 40 per decade.
        assert_eq!(t[0], 1.0);
        assert_eq!(*t.last().unwrap(), 4000.0);
        assert!(t.windows(2).all(|w| w[0] < w[1]));
        let decades = 4000f64.log10();
        assert_eq!(
            t.len(),
            (decades * THEORY_POINTS_PER_DECADE as f64).ceil() as usize + 1
        );
        let column = |name: &str| &grid.columns.iter().find(|(n, _)| n == name).unwrap().1;
        // Eq. 3 only inside its window.
        let hi = report.k.data.window.1;
        for (&ti, &v) in t.iter().zip(column("clusters")) {
            assert_eq!(v.is_nan(), ti > hi, "t = {ti}");
        }
        let fit = report.area("area_perimeter_eq3").unwrap();
        let from = t.partition_point(|&t| t < fit.t0);
        let values = column("area_perimeter_eq3");
        assert!(from > 0 && values[..from].iter().all(|v| v.is_nan()));
        let curve = fit.curve(&t[from..], &Forcing::eq3(&report.k)).unwrap();
        assert_eq!(&values[from..], &curve[..]);
        assert!(theory_curves(&report, &[0.0], &[1.0]).unwrap().t.is_empty());
    }
}
