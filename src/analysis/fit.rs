//! Theory fits of docs/model.md M10 (paper Eqs. 3 and 4) to a run's or an
//! ensemble's time series.
//!
//! Role: given sampled N(t) (number of clusters) and the mean aggregate area
//! A(t), fit the rate constant K of Eq. 3,
//! `dN/dt = -K N (N - 1)`, whose solution with N(0) = N0 is
//! `N(t) = 1 / (1 - (1 - 1/N0) exp(-K t))` ([`n_theory`]), and then the
//! relaxation time tau_c and the final area A_final of Eq. 4,
//! `dA/dt = K N(t) A - (A - A_final) / tau_c`, with N(t) from the K fit
//! ([`area_theory`], [`fit_area`]). [`fit_dir`] does both for an output folder
//! and [`write_fit_json`] stores the result as `fit.json`.
//!
//! Conventions:
//! - Time is in sweeps (docs/model.md M5); K is per sweep per cluster, tau_c in
//!   sweeps, areas in lattice sites (docs/model.md M9 `A_P`, `A_g`).
//! - Both fits are least squares on *log residuals*
//!   `ln(model(t_i)) - ln(data_i)`: N falls by two decades and A varies by an
//!   order of magnitude, and the scatter of both is multiplicative, so this
//!   weights every sample by its relative precision. The `_se` columns of
//!   `ensemble.csv` are not used as weights (the spread is zero at t = 0 for
//!   `non-touching` deposition and the log residuals already equalise scales).
//! - Parameters are fitted in log space (ln K, ln tau_c, ln A_final), which
//!   keeps them positive; the reported standard errors are those of the
//!   parameters themselves, `sqrt(diag(s^2 (J^T J)^-1))` with J the Jacobian
//!   of the residuals with respect to the parameter at the optimum and
//!   `s^2 = SSR / (m - p)` (m residuals, p parameters).
//! - The anchor points (N0 at t = 0, A0 at the first finite area) are fixed to
//!   the data, so they are not counted among the fitted points.
//! - Missing data (NaN, or an empty CSV cell) are skipped and counted.
//!
//! Costs: [`n_theory`] is O(1). [`area_theory`] integrates Eq. 4 with RK4 on
//! steps `h = 0.05 / (K N(t) + 1/tau_c)` (the local rate of the linear ODE), so
//! a curve costs about `20 (ln(N-growth factor) + span/tau_c)` steps plus one
//! per sample. The K fit is a one-parameter Levenberg-Marquardt with an
//! analytic Jacobian (microseconds); the area fit is a two-parameter
//! Levenberg-Marquardt with a central finite-difference Jacobian, started
//! from the best point of a small (tau_c, A_final) grid, in total a few
//! hundred curve evaluations.

use std::fs;
use std::path::{Path, PathBuf};

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn, OMatrix, U1, U2, Vector1, Vector2};
use serde::{Deserialize, Serialize};

/// Default early window of the K fit: from t = 0 up to and including the
/// first sample at which N has fallen to `DEFAULT_K_FRACTION * N0` (the whole
/// series if it never does). Early, because Eq. 3 ignores that aggregates of
/// size >= n_c stop moving, which makes the simulated N(t) level off.
pub const DEFAULT_K_FRACTION: f64 = 0.25;

/// RK4 step as a fraction of the inverse local rate `K N(t) + 1/tau_c`
/// (local relative error about `0.05^5 / 120`, i.e. 3e-9, per step).
const RK4_STEP_FRACTION: f64 = 0.05;

/// The area fit keeps tau_c in `[span / F, span * F]` and A_final in
/// `[max(A) / F, max(A) * F]`; a value at a bound is flagged in the report.
const AREA_BOUND_FACTOR: f64 = 1e3;

/// Bounds of ln K seen by the optimiser; they only keep the model finite.
const LN_K_RANGE: (f64, f64) = (-80.0, 30.0);

/// Relative step in the log parameters of the finite-difference Jacobian.
const FD_STEP: f64 = 1e-5;

/// Fewest fitted points (t > 0) for the one-parameter K fit.
const MIN_K_POINTS: usize = 2;

/// Fewest fitted points (after the anchor A0) for the two-parameter area fit.
const MIN_AREA_POINTS: usize = 3;

/// Errors of the fits and of reading their input. Every variant names the
/// offending value, file or column.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The time and value slices differ in length.
    #[error("{what}: {t_len} sample times but {values_len} values")]
    LengthMismatch {
        /// Which fit or curve.
        what: &'static str,
        /// Length of the time slice.
        t_len: usize,
        /// Length of the value slice.
        values_len: usize,
    },
    /// No samples at all.
    #[error("{what}: no samples")]
    Empty {
        /// Which fit or curve.
        what: &'static str,
    },
    /// The K fit takes N0 at t = 0, so the first sample must be at t = 0.
    #[error("K fit: the first sample time must be 0 (N0 is N at t = 0), got t[0] = {t0}")]
    FirstTimeNotZero {
        /// The first sample time found.
        t0: f64,
    },
    /// Sample times must be finite, >= 0 and strictly increasing.
    #[error(
        "{what}: sample times must be finite, >= 0 and strictly increasing; t[{index}] = {value} (previous {previous})"
    )]
    BadTimes {
        /// Which fit or curve.
        what: &'static str,
        /// Index of the offending time.
        index: usize,
        /// The offending time.
        value: f64,
        /// The time before it (NaN for the first one).
        previous: f64,
    },
    /// A data value that cannot be what it claims (e.g. fewer than 1 cluster).
    #[error("{what}: value {value} at t = {t} is invalid ({valid})")]
    BadValue {
        /// Which fit.
        what: &'static str,
        /// Sample time of the value.
        t: f64,
        /// The offending value.
        value: f64,
        /// The valid range.
        valid: &'static str,
    },
    /// A fit window with non-finite bounds or `lo > hi`.
    #[error("{what}: invalid window ({lo}, {hi}): need finite lo <= hi")]
    BadWindow {
        /// Which fit.
        what: &'static str,
        /// Lower bound given.
        lo: f64,
        /// Upper bound given.
        hi: f64,
    },
    /// Not enough usable points in the window.
    #[error("{what}: {have} usable points in the window t in [{lo}, {hi}], need at least {need}")]
    TooFewPoints {
        /// Which fit.
        what: &'static str,
        /// Usable points found.
        have: usize,
        /// Points needed.
        need: usize,
        /// Window lower bound.
        lo: f64,
        /// Window upper bound.
        hi: f64,
    },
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
    /// `J^T J` is singular at the optimum: the data do not determine the
    /// parameters.
    #[error("{what}: parameters not identifiable (J^T J singular at the optimum)")]
    Singular {
        /// Which fit.
        what: &'static str,
    },
    /// Neither `ensemble.csv` nor `timeseries.csv` exists in the folder.
    #[error("{dir}: no input to fit (neither ensemble.csv nor timeseries.csv exists)")]
    NoInput {
        /// The folder searched.
        dir: PathBuf,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A malformed CSV file.
    #[error("{path}: CSV error: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The CSV error.
        source: csv::Error,
    },
    /// A required column is absent from the CSV header.
    #[error("{path}: missing column `{column}`")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column looked for.
        column: String,
    },
    /// A CSV cell that is neither a number, empty nor `NaN`.
    #[error("{path}, line {line}, column `{column}`: cannot parse {value:?} as a number")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Line number in the file (1-based, header is line 1).
        line: u64,
        /// Column name.
        column: String,
        /// The cell's text.
        value: String,
    },
    /// A column that the fits need holds a non-finite value where one is
    /// required (the `t` column, or N at t = 0).
    #[error("{path}: column `{column}` has no finite value at row {row} (required)")]
    MissingValue {
        /// The file.
        path: PathBuf,
        /// Column name.
        column: String,
        /// Data row, 0-based (the header excluded).
        row: usize,
    },
    /// The report could not be serialised.
    #[error("{path}: JSON error: {source}")]
    Json {
        /// The file being written.
        path: PathBuf,
        /// The serde_json error.
        source: serde_json::Error,
    },
}

/// How a fit window was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum WindowSource {
    /// Given by the caller.
    Given,
    /// K fit default: t = 0 up to the first sample with N <= fraction * N0.
    DefaultKFraction {
        /// The fraction used ([`DEFAULT_K_FRACTION`]).
        fraction: f64,
    },
    /// Area fit default: every sample from the first finite area on.
    DefaultAll,
}

/// Result of the K fit (Eq. 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KFit {
    /// Rate constant K, per sweep per cluster.
    pub k: f64,
    /// Standard error of K.
    pub k_se: f64,
    /// N0 = N at t = 0 (data, not fitted).
    pub n0: f64,
    /// Fit window `(t_lo, t_hi)`, inclusive.
    pub window: (f64, f64),
    /// How the window was chosen.
    pub window_source: WindowSource,
    /// Points fitted (t > 0 in the window, finite N).
    pub points: usize,
    /// Points in the window skipped because N was missing.
    pub skipped: usize,
    /// RMS of `ln N_model - ln N_data` over the fitted points (a relative
    /// residual: 0.03 is about 3 %).
    pub rms_log_residual: f64,
    /// RMS of `N_model - N_data`, in clusters.
    pub rms_residual: f64,
    /// Whether Levenberg-Marquardt reported success.
    pub converged: bool,
    /// Levenberg-Marquardt's termination reason.
    pub termination: String,
    /// Residual evaluations used by the optimiser.
    pub evaluations: usize,
}

impl KFit {
    /// The fitted N(t) ([`n_theory`] with this K and N0).
    pub fn n_at(&self, t: f64) -> f64 {
        n_theory(t, self.k, self.n0)
    }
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
    /// Fit window `(t_lo, t_hi)`, inclusive.
    pub window: (f64, f64),
    /// How the window was chosen.
    pub window_source: WindowSource,
    /// Points fitted (after the anchor t0).
    pub points: usize,
    /// Points in the window after t0 skipped as missing (NaN or <= 0).
    pub skipped: usize,
    /// RMS of `ln A_model - ln A_data` over the fitted points.
    pub rms_log_residual: f64,
    /// RMS of `A_model - A_data`, sites.
    pub rms_residual: f64,
    /// True when tau_c or A_final ended at a bound of the search box
    /// (`[span/1000, span*1000]`, `[max A/1000, max A*1000]`): the data do not
    /// pin that parameter down and its value is only a bound.
    pub at_bound: bool,
    /// Whether Levenberg-Marquardt reported success.
    pub converged: bool,
    /// Levenberg-Marquardt's termination reason.
    pub termination: String,
    /// Residual evaluations used by the optimiser (grid start included).
    pub evaluations: usize,
}

impl AreaFit {
    /// The fitted A(t) at the times `t` (which must start at or after
    /// [`AreaFit::t0`]; the curve starts at t0 with A0), using `kfit` for N(t).
    pub fn curve(&self, t: &[f64], kfit: &KFit) -> Result<Vec<f64>, FitError> {
        let mut times = Vec::with_capacity(t.len() + 1);
        times.push(self.t0);
        times.extend_from_slice(t);
        if let Some(&first) = t.first()
            && first == self.t0
        {
            times.remove(0);
        }
        let mut a = area_theory(&times, kfit, self.tau_c, self.a_final, self.a0)?;
        if times.len() > t.len() {
            a.remove(0);
        }
        Ok(a)
    }
}

/// Outcome of one area fit inside a [`FitReport`]: a failed area fit (e.g. no
/// aggregate ever formed) is recorded, with its reason, instead of discarding
/// the K fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum AreaOutcome {
    /// The fit ran.
    Fitted(AreaFit),
    /// The fit could not run; `error` is the [`FitError`] message.
    Failed {
        /// Why.
        error: String,
    },
}

/// The M10 fits of one output folder, as written to `fit.json`.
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

impl FitReport {
    /// A short human-readable multi-line summary.
    pub fn summary(&self) -> String {
        let k = &self.k;
        let rule = match k.window_source {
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
            k.window.0,
            k.window.1,
            k.points,
            k.rms_log_residual,
            k.rms_residual,
            if k.converged {
                String::new()
            } else {
                format!(", NOT CONVERGED ({})", k.termination)
            }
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
                        a.window.0,
                        a.window.1,
                        a.points,
                        a.rms_log_residual,
                        a.rms_residual,
                        if a.at_bound { ", AT SEARCH BOUND" } else { "" },
                        if a.converged {
                            String::new()
                        } else {
                            format!(", NOT CONVERGED ({})", a.termination)
                        }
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

/// Eq. 3 solution: `N(t) = 1 / (1 - (1 - 1/N0) exp(-K t))`, which solves
/// `dN/dt = -K N (N - 1)` with `N(0) = N0` (N falls to 1 as t grows).
/// Evaluated as `1 / (-expm1(-K t) + exp(-K t)/N0)`, accurate for small K t.
pub fn n_theory(t: f64, k: f64, n0: f64) -> f64 {
    1.0 / denominator(t, k, n0)
}

/// `1/N(t)`, computed without cancellation.
fn denominator(t: f64, k: f64, n0: f64) -> f64 {
    let x = -k * t;
    -x.exp_m1() + x.exp() / n0
}

/// Checks that `t` is finite, >= 0 and strictly increasing.
fn check_times(what: &'static str, t: &[f64]) -> Result<(), FitError> {
    let mut previous = f64::NAN;
    for (index, &value) in t.iter().enumerate() {
        let ok = value.is_finite() && value >= 0.0 && (index == 0 || value > previous);
        if !ok {
            return Err(FitError::BadTimes {
                what,
                index,
                value,
                previous,
            });
        }
        previous = value;
    }
    Ok(())
}

fn check_window(what: &'static str, w: (f64, f64)) -> Result<(), FitError> {
    if w.0.is_finite() && w.1.is_finite() && w.0 <= w.1 {
        Ok(())
    } else {
        Err(FitError::BadWindow {
            what,
            lo: w.0,
            hi: w.1,
        })
    }
}

/// `sqrt(diag(s^2 (J^T J)^-1))` with `s^2 = SSR/(m - p)`; `None` if singular.
fn standard_errors(jac: &DMatrix<f64>, residuals: &DVector<f64>) -> Option<Vec<f64>> {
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

fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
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
pub fn fit_k(t: &[f64], n: &[f64], window: Option<(f64, f64)>) -> Result<KFit, FitError> {
    const WHAT: &str = "K fit";
    if t.len() != n.len() {
        return Err(FitError::LengthMismatch {
            what: WHAT,
            t_len: t.len(),
            values_len: n.len(),
        });
    }
    if t.is_empty() {
        return Err(FitError::Empty { what: WHAT });
    }
    if t[0] != 0.0 {
        return Err(FitError::FirstTimeNotZero { t0: t[0] });
    }
    check_times(WHAT, t)?;
    let n0 = n[0];
    if !(n0.is_finite() && n0 > 1.0) {
        return Err(FitError::BadValue {
            what: WHAT,
            t: 0.0,
            value: n0,
            valid: "N0 = N(0) must be finite and > 1",
        });
    }
    let (window, window_source) = match window {
        Some(w) => {
            check_window(WHAT, w)?;
            (w, WindowSource::Given)
        }
        None => {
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
        }
    };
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
            return Err(FitError::BadValue {
                what: WHAT,
                t: ti,
                value: ni,
                valid: "a cluster count must be finite and >= 1",
            });
        }
        ts.push(ti);
        ns.push(ni);
    }
    if ts.len() < MIN_K_POINTS {
        return Err(FitError::TooFewPoints {
            what: WHAT,
            have: ts.len(),
            need: MIN_K_POINTS,
            lo: window.0,
            hi: window.1,
        });
    }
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
    let residuals = problem
        .residuals()
        .ok_or(FitError::Singular { what: WHAT })?;
    // Jacobian with respect to K itself: d ln N / dK = -t (N - 1).
    let jac = DMatrix::from_iterator(
        problem.t.len(),
        1,
        problem.t.iter().map(|&t| -t * (n_theory(t, k, n0) - 1.0)),
    );
    let se = standard_errors(&jac, &residuals).ok_or(FitError::Singular { what: WHAT })?;
    let rms_residual = rms(problem
        .t
        .iter()
        .zip(&problem.ln_n)
        .map(|(&t, &ln_n)| n_theory(t, k, n0) - ln_n.exp()));
    Ok(KFit {
        k,
        k_se: se[0],
        n0,
        window,
        window_source,
        points: problem.t.len(),
        skipped,
        rms_log_residual: rms(residuals.iter().copied()),
        rms_residual,
        converged: report.termination.was_successful(),
        termination: format!("{:?}", report.termination),
        evaluations: report.number_of_evaluations,
    })
}

/// RK4 integration of Eq. 4 from `times[0]` (value `a0`) through `times`;
/// parameters are assumed valid (checked by the callers).
fn integrate_area(times: &[f64], k: f64, n0: f64, tau: f64, af: f64, a0: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(times.len());
    let Some(&start) = times.first() else {
        return out;
    };
    let rhs = |t: f64, a: f64| k * n_theory(t, k, n0) * a - (a - af) / tau;
    let mut t = start;
    let mut a = a0;
    out.push(a);
    for &target in &times[1..] {
        while t < target {
            let rate = k * n_theory(t, k, n0) + 1.0 / tau;
            let mut h = RK4_STEP_FRACTION / rate;
            let last = t + h >= target || t + h <= t;
            if last {
                h = target - t;
            }
            let k1 = rhs(t, a);
            let k2 = rhs(t + 0.5 * h, a + 0.5 * h * k1);
            let k3 = rhs(t + 0.5 * h, a + 0.5 * h * k2);
            let k4 = rhs(t + h, a + h * k3);
            a += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            t = if last { target } else { t + h };
        }
        out.push(a);
    }
    out
}

/// Eq. 4, `dA/dt = K N(t) A - (A - A_final)/tau_c`, with N(t) from `kfit`,
/// integrated (RK4, steps `0.05 / (K N(t) + 1/tau_c)`, landing on every
/// sample) from `t[0]` with `A(t[0]) = a0`; returns A at every `t`.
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
) -> Result<Vec<f64>, FitError> {
    check_times("area curve", t)?;
    let checks: [(&'static str, f64, bool, &'static str); 5] = [
        ("tau_c", tau_c, tau_c > 0.0, "finite and > 0"),
        ("a_final", a_final, a_final >= 0.0, "finite and >= 0"),
        ("a0", a0, a0 >= 0.0, "finite and >= 0"),
        ("K", kfit.k, kfit.k >= 0.0, "finite and >= 0"),
        ("N0", kfit.n0, kfit.n0 >= 1.0, "finite and >= 1"),
    ];
    for (name, value, ok, valid) in checks {
        if !(ok && value.is_finite()) {
            return Err(FitError::BadParameter { name, value, valid });
        }
    }
    Ok(integrate_area(t, kfit.k, kfit.n0, tau_c, a_final, a0))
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
    /// Residuals at `theta`, cached by `set_params`.
    cached: DVector<f64>,
}

impl AreaProblem {
    fn clamped(&self, theta: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            theta[0].clamp(self.lo[0], self.hi[0]),
            theta[1].clamp(self.lo[1], self.hi[1]),
        )
    }

    /// Model areas at the fitted times.
    fn model(&self, theta: &Vector2<f64>) -> Vec<f64> {
        let th = self.clamped(theta);
        let mut a = integrate_area(
            &self.times,
            self.k,
            self.n0,
            th[0].exp(),
            th[1].exp(),
            self.a0,
        );
        a.remove(0);
        a
    }

    fn residuals_at(&self, theta: &Vector2<f64>) -> DVector<f64> {
        let model = self.model(theta);
        DVector::from_iterator(
            self.ln_a.len(),
            model.iter().zip(&self.ln_a).map(|(m, d)| m.ln() - d),
        )
    }
}

impl LeastSquaresProblem<f64, Dyn, U2> for AreaProblem {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U2>;
    type ParameterStorage = Owned<f64, U2>;

    fn set_params(&mut self, x: &Vector2<f64>) {
        self.theta.copy_from(x);
        self.cached = self.residuals_at(x);
    }

    fn params(&self) -> Vector2<f64> {
        self.theta
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(self.cached.clone())
    }

    /// Central differences in the log parameters.
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U2>> {
        let mut jac = OMatrix::<f64, Dyn, U2>::zeros(self.ln_a.len());
        for j in 0..2 {
            let mut plus = self.theta;
            let mut minus = self.theta;
            plus[j] += FD_STEP;
            minus[j] -= FD_STEP;
            let rp = self.residuals_at(&plus);
            let rm = self.residuals_at(&minus);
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
) -> Result<AreaFit, FitError> {
    const WHAT: &str = "area fit";
    if t.len() != a.len() {
        return Err(FitError::LengthMismatch {
            what: WHAT,
            t_len: t.len(),
            values_len: a.len(),
        });
    }
    if t.is_empty() {
        return Err(FitError::Empty { what: WHAT });
    }
    check_times(WHAT, t)?;
    for (name, value, ok) in [
        ("K", kfit.k, kfit.k >= 0.0),
        ("N0", kfit.n0, kfit.n0 >= 1.0),
    ] {
        if !(ok && value.is_finite()) {
            return Err(FitError::BadParameter {
                name,
                value,
                valid: "K finite and >= 0, N0 finite and >= 1",
            });
        }
    }
    let (window, window_source) = match window {
        Some(w) => {
            check_window(WHAT, w)?;
            (w, WindowSource::Given)
        }
        None => ((t[0], t[t.len() - 1]), WindowSource::DefaultAll),
    };
    let in_window: Vec<(f64, f64)> = t
        .iter()
        .zip(a)
        .filter(|&(&ti, _)| ti >= window.0 && ti <= window.1)
        .map(|(&ti, &ai)| (ti, ai))
        .collect();
    let valid = |v: f64| v.is_finite() && v > 0.0;
    let Some(anchor) = in_window.iter().position(|&(_, ai)| valid(ai)) else {
        return Err(FitError::TooFewPoints {
            what: WHAT,
            have: 0,
            need: MIN_AREA_POINTS + 1,
            lo: window.0,
            hi: window.1,
        });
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
        return Err(FitError::TooFewPoints {
            what: WHAT,
            have: data.len(),
            need: MIN_AREA_POINTS,
            lo: window.0,
            hi: window.1,
        });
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
        cached: DVector::zeros(0),
    };
    // Grid start.
    let a_last = data[data.len() - 1];
    let mut best = (f64::INFINITY, Vector2::new(span.ln(), a_last.ln()));
    let mut grid_evaluations = 0;
    for tau_factor in [0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0] {
        for af_factor in [0.5, 0.75, 1.0, 1.5] {
            let theta = Vector2::new((span * tau_factor).ln(), (a_last * af_factor).ln());
            let cost = problem.residuals_at(&theta).norm_squared();
            grid_evaluations += 1;
            if cost < best.0 {
                best = (cost, theta);
            }
        }
    }
    problem.set_params(&best.1);
    let (mut problem, report) = LevenbergMarquardt::new().minimize(problem);
    let theta = problem.clamped(&problem.theta);
    problem.set_params(&theta);
    let residuals = problem.cached.clone();
    let (tau_c, a_final) = (theta[0].exp(), theta[1].exp());
    let at_bound = (0..2).any(|i| {
        let tol = 1e-6 * (1.0 + theta[i].abs());
        theta[i] <= lo[i] + tol || theta[i] >= hi[i] - tol
    });
    // Jacobian with respect to (tau_c, A_final): d/dp = (d/d ln p) / p.
    let jac_log = problem
        .jacobian()
        .ok_or(FitError::Singular { what: WHAT })?;
    let m = residuals.len();
    let mut jac = DMatrix::zeros(m, 2);
    for i in 0..m {
        jac[(i, 0)] = jac_log[(i, 0)] / tau_c;
        jac[(i, 1)] = jac_log[(i, 1)] / a_final;
    }
    let se = standard_errors(&jac, &residuals).ok_or(FitError::Singular { what: WHAT })?;
    let model = problem.model(&theta);
    let rms_residual = rms(model.iter().zip(&data).map(|(m, d)| m - d));
    Ok(AreaFit {
        tau_c,
        tau_c_se: se[0],
        a_final,
        a_final_se: se[1],
        a0,
        t0,
        window,
        window_source,
        points: m,
        skipped,
        rms_log_residual: rms(residuals.iter().copied()),
        rms_residual,
        at_bound,
        converged: report.termination.was_successful(),
        termination: format!("{:?}", report.termination),
        evaluations: report.number_of_evaluations + grid_evaluations,
    })
}

/// A CSV file read as named numeric columns (empty or `NaN` cells are NaN).
struct Table {
    path: PathBuf,
    headers: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Table {
    fn read(path: &Path) -> Result<Table, FitError> {
        let csv_err = |source| FitError::Csv {
            path: path.to_path_buf(),
            source,
        };
        let file = fs::File::open(path).map_err(|source| FitError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(file);
        let headers: Vec<String> = reader
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_string)
            .collect();
        let mut columns = vec![Vec::new(); headers.len()];
        for record in reader.records() {
            let record = record.map_err(csv_err)?;
            let line = record.position().map_or(0, |p| p.line());
            for (j, cell) in record.iter().enumerate() {
                let value = if cell.is_empty() || cell.eq_ignore_ascii_case("nan") {
                    f64::NAN
                } else {
                    cell.parse::<f64>().map_err(|_| FitError::Parse {
                        path: path.to_path_buf(),
                        line,
                        column: headers[j].clone(),
                        value: cell.to_string(),
                    })?
                };
                columns[j].push(value);
            }
        }
        Ok(Table {
            path: path.to_path_buf(),
            headers,
            columns,
        })
    }

    fn column(&self, name: &str) -> Result<&[f64], FitError> {
        self.headers
            .iter()
            .position(|h| h == name)
            .map(|j| self.columns[j].as_slice())
            .ok_or_else(|| FitError::MissingColumn {
                path: self.path.clone(),
                column: name.to_string(),
            })
    }
}

/// Fits an output folder: reads `dir/ensemble.csv` when present (columns `t`,
/// `clusters_mean`, `area_perimeter_mean`, `area_gyration_mean`), else
/// `dir/timeseries.csv` (`t`, `clusters`, `area_perimeter`, `area_gyration`);
/// other columns are ignored. Fits K with the default window ([`fit_k`]),
/// then Eq. 4 to each area estimate with the default window ([`fit_area`]).
/// Errors in reading, in the `t` column or in the K fit are returned; an area
/// fit that cannot run is recorded as [`AreaOutcome::Failed`].
pub fn fit_dir(dir: &Path) -> Result<FitReport, FitError> {
    fit_dir_window(dir, None).map(|(report, _)| report)
}

/// [`fit_dir`] with the K fit's window given (`None`: the default window),
/// also returning the sample times of the file fitted.
pub fn fit_dir_window(
    dir: &Path,
    k_window: Option<(f64, f64)>,
) -> Result<(FitReport, Vec<f64>), FitError> {
    let ensemble = dir.join("ensemble.csv");
    let timeseries = dir.join("timeseries.csv");
    let (path, suffix) = if ensemble.is_file() {
        (ensemble, "_mean")
    } else if timeseries.is_file() {
        (timeseries, "")
    } else {
        return Err(FitError::NoInput {
            dir: dir.to_path_buf(),
        });
    };
    let table = Table::read(&path)?;
    let clusters_column = format!("clusters{suffix}");
    let area_perimeter_column = format!("area_perimeter{suffix}");
    let area_gyration_column = format!("area_gyration{suffix}");
    let t = table.column("t")?;
    let n = table.column(&clusters_column)?;
    let ap = table.column(&area_perimeter_column)?;
    let ag = table.column(&area_gyration_column)?;
    if t.is_empty() {
        return Err(FitError::MissingValue {
            path,
            column: "t".to_string(),
            row: 0,
        });
    }
    if let Some(row) = t.iter().position(|v| !v.is_finite()) {
        return Err(FitError::MissingValue {
            path,
            column: "t".to_string(),
            row,
        });
    }
    if n.first().is_some_and(|v| v.is_nan()) {
        return Err(FitError::MissingValue {
            path,
            column: clusters_column,
            row: 0,
        });
    }
    let k = fit_k(t, n, k_window)?;
    let outcome = |a: &[f64], column: &str| match fit_area(t, a, &k, None) {
        Ok(fit) => AreaOutcome::Fitted(fit),
        Err(e) => AreaOutcome::Failed {
            error: format!("column `{column}`: {e}"),
        },
    };
    let area_perimeter = outcome(ap, &area_perimeter_column);
    let area_gyration = outcome(ag, &area_gyration_column);
    let report = FitReport {
        source: path.display().to_string(),
        clusters_column,
        k,
        area_perimeter,
        area_perimeter_column,
        area_gyration,
        area_gyration_column,
    };
    Ok((report, t.to_vec()))
}

/// Points per decade of the `theory.csv` grid.
pub const THEORY_POINTS_PER_DECADE: u32 = 40;

/// The fitted curves on a fine logarithmic grid: rows `(t, N(t), A_P(t),
/// A_g(t))` for t from `t_lo` to `t_hi` (both > 0, both included),
/// [`THEORY_POINTS_PER_DECADE`] points per decade. N(t) is Eq. 3 with the
/// fitted K; each area is Eq. 4 with its fitted tau_c and A_final from its
/// anchor t0 on (NaN before t0, and everywhere when that fit failed).
pub fn theory_curves(report: &FitReport, t_lo: f64, t_hi: f64) -> Result<Vec<[f64; 4]>, FitError> {
    if !(t_lo > 0.0 && t_lo.is_finite() && t_hi.is_finite() && t_lo <= t_hi) {
        return Err(FitError::BadWindow {
            what: "theory curves",
            lo: t_lo,
            hi: t_hi,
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
    let area = |outcome: &AreaOutcome| -> Result<Vec<f64>, FitError> {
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
        .map(|(i, &t)| [t, report.k.n_at(t), ap[i], ag[i]])
        .collect())
}

/// Writes `dir/theory.csv` (columns `t,clusters,area_perimeter,area_gyration`,
/// empty cells where a curve is undefined; read by
/// [`crate::io::plot::load_theory`]) from [`theory_curves`] over the positive
/// sample times `times` of the data fitted, and returns its path.
pub fn write_theory_csv(
    dir: &Path,
    report: &FitReport,
    times: &[f64],
) -> Result<PathBuf, FitError> {
    let path = dir.join("theory.csv");
    let positive = times.iter().copied().filter(|&t| t > 0.0 && t.is_finite());
    let t_lo = positive.clone().fold(f64::INFINITY, f64::min);
    let t_hi = positive.fold(0.0, f64::max);
    let mut text = String::from("t,clusters,area_perimeter,area_gyration\n");
    if t_lo.is_finite() {
        for row in theory_curves(report, t_lo, t_hi)? {
            let cells: Vec<String> = row
                .iter()
                .map(|v| {
                    if v.is_finite() {
                        v.to_string()
                    } else {
                        String::new()
                    }
                })
                .collect();
            text.push_str(&cells.join(","));
            text.push('\n');
        }
    }
    fs::write(&path, text).map_err(|source| FitError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

/// Writes `report` to `dir/fit.json` (pretty JSON) and returns that path.
pub fn write_fit_json(dir: &Path, report: &FitReport) -> Result<PathBuf, FitError> {
    let path = dir.join("fit.json");
    let mut text = serde_json::to_string_pretty(report).map_err(|source| FitError::Json {
        path: path.clone(),
        source,
    })?;
    text.push('\n');
    fs::write(&path, text).map_err(|source| FitError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{RngExt, SeedableRng};
    use rand_distr::StandardNormal;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Sample times like `--samples log:20` up to 4000: 0, 10^(j/20), 4000.
    fn log_times() -> Vec<f64> {
        let mut t = vec![0.0];
        t.extend((0..=72).map(|j| 10f64.powf(j as f64 / 20.0)));
        t.push(4000.0);
        t
    }

    fn noisy(values: &[f64], sigma: f64, rng: &mut Xoshiro256PlusPlus) -> Vec<f64> {
        values
            .iter()
            .map(|&v| {
                let z: f64 = rng.sample(StandardNormal);
                v * (sigma * z).exp()
            })
            .collect()
    }

    fn exact_kfit(k: f64, n0: f64) -> KFit {
        KFit {
            k,
            k_se: 0.0,
            n0,
            window: (0.0, 0.0),
            window_source: WindowSource::Given,
            points: 0,
            skipped: 0,
            rms_log_residual: 0.0,
            rms_residual: 0.0,
            converged: true,
            termination: String::new(),
            evaluations: 0,
        }
    }

    /// Synthetic run: N with 3 % multiplicative noise (N0 exact), areas from
    /// Eq. 4 (NaN before t = 20) with 3 % noise.
    struct Synthetic {
        t: Vec<f64>,
        n: Vec<f64>,
        ap: Vec<f64>,
        ag: Vec<f64>,
    }

    const K_TRUE: f64 = 1e-5;
    const N0_TRUE: f64 = 1500.0;
    const TAU_P: f64 = 500.0;
    const AF_P: f64 = 60.0;
    const TAU_G: f64 = 1200.0;
    const AF_G: f64 = 35.0;

    fn synthetic(seed: u64) -> Synthetic {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let t = log_times();
        let n_exact: Vec<f64> = t.iter().map(|&t| n_theory(t, K_TRUE, N0_TRUE)).collect();
        let mut n = noisy(&n_exact, 0.03, &mut rng);
        n[0] = N0_TRUE;
        let first = t.iter().position(|&t| t >= 20.0).unwrap();
        let kf = exact_kfit(K_TRUE, N0_TRUE);
        let mut area = |tau: f64, af: f64, a0: f64| {
            let curve = area_theory(&t[first..], &kf, tau, af, a0).unwrap();
            let mut v = vec![f64::NAN; first];
            v.extend(noisy(&curve, 0.03, &mut rng));
            v
        };
        let ap = area(TAU_P, AF_P, 12.0);
        let ag = area(TAU_G, AF_G, 8.0);
        Synthetic { t, n, ap, ag }
    }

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
        assert!(area_theory(&t, &kf, 0.0, 1.0, 1.0).is_err());
        assert!(area_theory(&[2.0, 1.0], &kf, 1.0, 1.0, 1.0).is_err());
    }

    /// Tolerance: K within 5 % (about 5 standard errors here) and within
    /// 4 reported standard errors.
    #[test]
    fn fit_k_recovers_k() {
        let s = synthetic(1);
        let fit = fit_k(&s.t, &s.n, None).unwrap();
        assert!(fit.converged, "{fit:?}");
        assert_eq!(fit.n0, N0_TRUE);
        assert_eq!(
            fit.window_source,
            WindowSource::DefaultKFraction {
                fraction: DEFAULT_K_FRACTION
            }
        );
        // The window ends at the first sample with N <= N0/4.
        let hi = fit.window.1;
        let i_hi = s.t.iter().position(|&t| t == hi).unwrap();
        assert!(s.n[i_hi] <= 0.25 * N0_TRUE);
        assert!(s.n[..i_hi].iter().all(|&n| n > 0.25 * N0_TRUE));
        assert_eq!(fit.points, i_hi); // samples 1..=i_hi
        assert_relative_eq!(fit.k, K_TRUE, max_relative = 0.05);
        assert!((fit.k - K_TRUE).abs() < 4.0 * fit.k_se, "{fit:?}");
        assert!(fit.rms_log_residual > 0.015 && fit.rms_log_residual < 0.05);

        // A faster decay with a given window.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let t = log_times();
        let exact: Vec<f64> = t.iter().map(|&t| n_theory(t, 1e-3, 1000.0)).collect();
        let mut n = noisy(&exact, 0.03, &mut rng);
        n[0] = 1000.0;
        let fit = fit_k(&t, &n, Some((0.0, 30.0))).unwrap();
        assert_eq!(fit.window, (0.0, 30.0));
        assert_relative_eq!(fit.k, 1e-3, max_relative = 0.05);
        assert!((fit.k - 1e-3).abs() < 4.0 * fit.k_se, "{fit:?}");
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
        let first = s.t.iter().position(|&t| t >= 20.0).unwrap();
        for (a, tau, af, a0) in [(&s.ap, TAU_P, AF_P, 12.0), (&s.ag, TAU_G, AF_G, 8.0)] {
            for (exact_anchor, tol) in [(true, 0.10), (false, 0.20)] {
                let mut a = a.clone();
                if exact_anchor {
                    a[first] = a0;
                }
                let fit = fit_area(&s.t, &a, &kfit, None).unwrap();
                assert!(fit.converged && !fit.at_bound, "{fit:?}");
                assert_eq!(fit.t0, s.t[first]);
                assert_eq!(fit.a0, a[first]);
                assert_eq!(fit.points, s.t.len() - first - 1);
                assert_eq!(fit.skipped, 0);
                assert_relative_eq!(fit.tau_c, tau, max_relative = tol);
                assert_relative_eq!(fit.a_final, af, max_relative = tol);
                assert!(fit.tau_c_se > 0.0 && fit.tau_c_se < 0.05 * tau, "{fit:?}");
                assert!(
                    fit.a_final_se > 0.0 && fit.a_final_se < 0.05 * af,
                    "{fit:?}"
                );
                assert!(fit.rms_log_residual > 0.015 && fit.rms_log_residual < 0.05);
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
        let first = s.t.iter().position(|&t| t >= 20.0).unwrap();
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
        let t = [0.0, 1.0, 2.0];
        let n = [100.0, 90.0, 80.0];
        assert!(matches!(
            fit_k(&t[..2], &n[..2], None),
            Err(FitError::TooFewPoints {
                have: 1,
                need: 2,
                ..
            })
        ));
        assert!(matches!(
            fit_k(&[1.0, 2.0, 3.0], &n, None),
            Err(FitError::FirstTimeNotZero { .. })
        ));
        assert!(matches!(
            fit_k(&[0.0, 2.0, 1.0], &n, None),
            Err(FitError::BadTimes { index: 2, .. })
        ));
        assert!(matches!(
            fit_k(&t, &[1.0, 1.0, 1.0], None),
            Err(FitError::BadValue { .. })
        ));
        assert!(matches!(
            fit_k(&t, &n[..2], None),
            Err(FitError::LengthMismatch { .. })
        ));
        assert!(matches!(
            fit_k(&t, &n, Some((5.0, 1.0))),
            Err(FitError::BadWindow { .. })
        ));
        let kfit = exact_kfit(1e-3, 100.0);
        let a = [f64::NAN, 10.0, 12.0, 11.0];
        assert!(matches!(
            fit_area(&[0.0, 1.0, 2.0, 3.0], &a, &kfit, None),
            Err(FitError::TooFewPoints {
                have: 2,
                need: 3,
                ..
            })
        ));
        let msg = fit_k(&t[..2], &n[..2], None).unwrap_err().to_string();
        assert!(msg.contains("1 usable points"), "{msg}");
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "cellagg-fit-{name}-{}-{:?}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos()
        ));
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn cell(v: f64) -> String {
        if v.is_nan() {
            String::new()
        } else {
            v.to_string()
        }
    }

    #[test]
    fn fit_dir_round_trips() {
        let s = synthetic(4);
        let dir = temp_dir("roundtrip");
        let mut text = String::from("t,clusters,largest,area_perimeter,area_gyration,spanning\n");
        for i in 0..s.t.len() {
            // NaN written both as an empty cell and as `NaN`.
            let ag = if s.ag[i].is_nan() {
                "NaN".to_string()
            } else {
                cell(s.ag[i])
            };
            text.push_str(&format!(
                "{},{},7,{},{},0\n",
                s.t[i],
                s.n[i],
                cell(s.ap[i]),
                ag
            ));
        }
        fs::write(dir.join("timeseries.csv"), text).unwrap();
        let report = fit_dir(&dir).unwrap();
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

        let path = write_fit_json(&dir, &report).unwrap();
        let back: FitReport = serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(back.source, report.source);
        assert_relative_eq!(back.k.k, report.k.k, max_relative = 1e-14);
        assert_eq!(back.k.points, report.k.points);
        assert_eq!(back.k.window_source, report.k.window_source);
        match (&back.area_gyration, &report.area_gyration) {
            (AreaOutcome::Fitted(b), AreaOutcome::Fitted(r)) => {
                assert_relative_eq!(b.tau_c, r.tau_c, max_relative = 1e-14);
                assert_relative_eq!(b.a_final_se, r.a_final_se, max_relative = 1e-14);
                assert_eq!(b.window, r.window);
            }
            _ => panic!("area_gyration changed in the round trip"),
        }

        // ensemble.csv wins over timeseries.csv; a missing column is named.
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,clusters_se,area_perimeter_mean\n0,10,0,\n1,9,0.1,\n",
        )
        .unwrap();
        let err = fit_dir(&dir).unwrap_err();
        match &err {
            FitError::MissingColumn { path, column } => {
                assert!(path.ends_with("ensemble.csv"));
                assert_eq!(column, "area_gyration_mean");
            }
            other => panic!("unexpected error {other:?}"),
        }
        assert!(err.to_string().contains("area_gyration_mean"));

        // An ensemble where no aggregate formed: K fitted, areas recorded as failed.
        let mut text = String::from(
            "t,clusters_mean,clusters_se,area_perimeter_mean,area_perimeter_se,area_gyration_mean,area_gyration_se,replicas\n",
        );
        for i in 0..s.t.len() {
            text.push_str(&format!("{},{},1,NaN,NaN,,,4\n", s.t[i], s.n[i]));
        }
        fs::write(dir.join("ensemble.csv"), text).unwrap();
        let report = fit_dir(&dir).unwrap();
        assert_eq!(report.clusters_column, "clusters_mean");
        assert!(matches!(report.area_perimeter, AreaOutcome::Failed { .. }));
        assert!(report.summary().contains("not fitted"));

        // A cell that is not a number.
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,area_perimeter_mean,area_gyration_mean\n0,x,1,1\n",
        )
        .unwrap();
        assert!(matches!(
            fit_dir(&dir),
            Err(FitError::Parse { line: 2, .. })
        ));
        fs::remove_dir_all(&dir).unwrap();
        assert!(matches!(fit_dir(&dir), Err(FitError::NoInput { .. })));
    }

    #[test]
    fn theory_csv_follows_the_fits_on_a_log_grid() {
        let s = synthetic(5);
        let dir = temp_dir("theory");
        let mut text = String::from("t,clusters,area_perimeter,area_gyration\n");
        for i in 0..s.t.len() {
            text.push_str(&format!(
                "{},{},{},{}\n",
                s.t[i],
                s.n[i],
                cell(s.ap[i]),
                cell(s.ag[i])
            ));
        }
        fs::write(dir.join("timeseries.csv"), text).unwrap();
        let (report, times) = fit_dir_window(&dir, None).unwrap();
        assert_eq!(times, s.t);
        let path = write_theory_csv(&dir, &report, &times).unwrap();
        let table = Table::read(&path).unwrap();
        assert_eq!(
            table.headers,
            ["t", "clusters", "area_perimeter", "area_gyration"]
        );
        let t = table.column("t").unwrap();
        // From the first positive sample (t = 1) to the last (4000), 40 per decade.
        assert_eq!(t[0], 1.0);
        assert_eq!(*t.last().unwrap(), 4000.0);
        assert!(t.windows(2).all(|w| w[0] < w[1]));
        let decades = 4000f64.log10();
        assert_eq!(
            t.len(),
            (decades * THEORY_POINTS_PER_DECADE as f64).ceil() as usize + 1
        );
        let n = table.column("clusters").unwrap();
        for (&t, &n) in t.iter().zip(n) {
            assert_relative_eq!(n, report.k.n_at(t), max_relative = 1e-12);
        }
        let AreaOutcome::Fitted(fit) = &report.area_perimeter else {
            panic!("area fit failed");
        };
        let ap = table.column("area_perimeter").unwrap();
        let from = t.partition_point(|&t| t < fit.t0);
        assert!(from > 0 && ap[..from].iter().all(|v| v.is_nan()));
        let curve = fit.curve(&t[from..], &report.k).unwrap();
        for (a, b) in ap[from..].iter().zip(&curve) {
            assert_relative_eq!(*a, *b, max_relative = 1e-12);
        }
        // The plot reads it back.
        let theory = crate::io::plot::load_theory(&dir).unwrap().unwrap();
        assert_eq!(theory.clusters.unwrap().len(), t.len());
        assert_eq!(theory.area_perimeter.unwrap().len(), t.len() - from);
        // A given K window is used and reported.
        let (given, _) = fit_dir_window(&dir, Some((0.0, 100.0))).unwrap();
        assert_eq!(given.k.window, (0.0, 100.0));
        assert_eq!(given.k.window_source, WindowSource::Given);
        fs::remove_dir_all(&dir).unwrap();
    }
}
