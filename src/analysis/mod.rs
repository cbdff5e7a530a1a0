//! Theory fits of docs/model.md M10 (paper Eqs. 3 and 4) to sampled series:
//! maths only, no files (the files of a fit, its input `ensemble.csv`,
//! `timeseries.csv` or `scan.csv`, `fit.json` and `theory.csv`, are in
//! [`crate::io::fits`]).
//!
//! Given N(t) (number of clusters) and a mean aggregate area A(t) sampled at
//! times t, [`k_fit`] fits the rate constant K of Eq. 3,
//! `dN/dt = -K N (N - 1)`, on the early decay, and the plateau model
//! `N_inf + (N0 - N_inf)/(1 + K N0 t)` (an addition to the paper) on the
//! whole decay; [`area_fit`] fits the relaxation time tau_c and the final
//! area A_final of Eq. 4, `dA/dt = kappa N(t) A - (A - A_final) / tau_c`,
//! with N(t) from Eq. 3 (the paper's) or from the simulation, kappa fixed to
//! K or fitted, A0 from the data or fitted; [`joint`] fits several series
//! (one per beta) with one kappa and one tau_c per series, as the paper
//! describes, and the slope of ln tau_c against ln beta. [`report`] runs
//! the fits of one series ([`report::FitReport`], the contents of
//! `fit.json`) and samples the fitted curves ([`report::theory_curves`]).
//! [`series`] checks the input series and windows; [`lsq`] holds the
//! least-squares pieces every fit shares.
//!
//! Conventions:
//! - Time is in sweeps (docs/model.md M5); K and kappa per sweep per
//!   cluster, tau_c in sweeps, areas in lattice sites (docs/model.md M9
//!   `A_P`, `A_g`).
//! - Every fit is least squares on *log residuals*
//!   `ln(model(t_i)) - ln(data_i)`: N falls by two decades and A varies by an
//!   order of magnitude, and the scatter of both is multiplicative, so this
//!   weights every sample by its relative precision. The `_se` columns of
//!   `ensemble.csv` are not used as weights (the spread is zero at t = 0 for
//!   `non-touching` deposition and the log residuals already equalise scales).
//! - Parameters are fitted in log space, which keeps them positive, inside
//!   boxes set by the data (the time range of the samples for tau_c); the
//!   reported standard errors are those of the parameters themselves,
//!   `sqrt(diag(s^2 (J^T J)^-1))` with J the Jacobian of the residuals with
//!   respect to the parameter at the optimum and `s^2 = SSR / (m - p)`
//!   (m residuals, p parameters), conditional on what is held fixed.
//! - The anchor points (N0 at t = 0, A0 at the first finite area unless A0
//!   is fitted) are fixed to the data, so they are not counted among the
//!   fitted points.
//! - Missing data are NaN; they are skipped and counted.
//!
//! Errors: one small `thiserror` enum per concern ([`series::SeriesError`]
//! for the input, [`k_fit::KFitError`], [`area_fit::CurveError`] and
//! [`area_fit::AreaFitError`]); each message starts with the fit or curve
//! it concerns.

pub mod area_fit;
pub mod joint;
pub mod k_fit;
pub mod lsq;
pub mod report;
pub mod series;
#[cfg(test)]
pub(crate) mod synthetic;
