//! Eq. 4 of docs/model.md M10, `dA/dt = kappa N(t) A - (A - A_final) / tau_c`,
//! for a mean aggregate area A(t): its solution for a given N(t)
//! ([`area_curve`]) and the least-squares fit of tau_c and A_final to a
//! sampled area series ([`fit_area`]).
//!
//! The paper takes N(t) from Eq. 3 and kappa = K, the rate constant of the
//! Eq. 3 fit. With that N(t) the growth term makes A grow like
//! `A0 (1 + K N0 t)` and the curve cannot peak late and low, so the fit also
//! offers ([`AreaSpec`]):
//! - N(t) from the simulation itself ([`Forcing::Sampled`]: the sampled
//!   mean N, linear between samples and constant after the last one), or
//!   from Eq. 3 ([`Forcing::Eq3`]);
//! - kappa fitted ([`Rate::Free`]) or fixed ([`Rate::Fixed`], e.g. K);
//! - A0 fitted ([`A0::Free`]) or the first finite area of the window
//!   ([`A0::Anchor`]).
//!
//! Conventions are those of [`crate::analysis`]: time in sweeps, tau_c in
//! sweeps, areas in lattice sites, log residuals `ln A_model - ln A_data`,
//! parameters fitted in log space. The search box follows the data: tau_c in
//! `[dt, 10 span]` (dt the smallest gap between the times fitted, span the
//! time from the anchor to the last fitted time: a faster relaxation is not
//! resolved by the samples, a slower one does not show in them), A_final in
//! `[max A / 1000, 1000 max A]`, kappa in `[K / 1000, 1000 K]` around the
//! rate given, A0 in `[min A / 100, 10 max A]`. A parameter ending at a bound
//! is named in [`AreaFit::at_bound`]; the data do not pin it down.
//!
//! Solver: Eq. 4 is linear in A, `A' = a(t) A + b` with
//! `a = kappa N(t) - 1/tau_c` and `b = A_final / tau_c`, so it is integrated
//! exactly over steps on which `a` is replaced by its mean (the exact
//! integral of N over the step divided by its length):
//! `A(q) = A(p) e^{a h} + b (e^{a h} - 1)/a`. This exponential integrator
//! is stable for any
//! `tau_c` (an explicit Runge-Kutta needs steps shorter than ~tau_c, which
//! over 10^7 sweeps with tau_c ~ 10 is millions of steps). The steps
//! between two output times (and knots of a sampled N) are split so that
//! the change of `kappa N` across a step times its length stays below
//! 10^-6, which makes the curve agree with a Dormand-Prince solution to
//! 10^-6 (tested).
//!
//! Cost: a curve is O(output times + steps), a few hundred to a few
//! thousand exponentials; the fit is Levenberg-Marquardt with a central
//! finite-difference Jacobian, started from the best point of a grid, a few
//! hundred curves in all.

use serde::{Deserialize, Serialize};

use super::k_fit::{KFit, n_integral, n_theory};
use super::lsq::{Convergence, FitData, PENALTY, fit_in_box, rms};
use super::series::{SeriesError, WindowSource, check_series, check_times, choose_window};

/// Largest change of `kappa N` over a step times the step's length.
const STEP_VARIATION: f64 = 1e-6;

/// Most steps between two output times.
const MAX_STEPS: f64 = 20_000.0;

/// Half-width, as a factor, of the box around a given rate or data scale.
const BOX_FACTOR: f64 = 1e3;

/// Fewest fitted points (after the anchor A0) for an area fit.
pub const MIN_AREA_POINTS: usize = 3;

/// The N(t) of the growth term.
#[derive(Debug, Clone, PartialEq)]
pub enum Forcing {
    /// Eq. 3 with this K and N0 ([`n_theory`]).
    Eq3 {
        /// Rate constant of Eq. 3.
        k: f64,
        /// N at t = 0.
        n0: f64,
    },
    /// A sampled N(t): linear between the samples, constant before the
    /// first and after the last.
    Sampled {
        /// Sample times, strictly increasing.
        t: Vec<f64>,
        /// N at those times, finite and >= 0.
        n: Vec<f64>,
        /// `prefix[i]`: the integral of N from `t[0]` to `t[i]`.
        prefix: Vec<f64>,
    },
}

impl Forcing {
    /// Eq. 3's N(t) of a K fit.
    pub fn eq3(kfit: &KFit) -> Forcing {
        Forcing::Eq3 {
            k: kfit.k,
            n0: kfit.n0,
        }
    }

    /// The sampled N(t) of `(t, n)`, skipping samples whose N is not finite;
    /// an error if fewer than two remain or the times are not valid.
    pub fn sampled(t: &[f64], n: &[f64]) -> Result<Forcing, SeriesError> {
        check_series(t, n)?;
        let (t, n): (Vec<f64>, Vec<f64>) = t
            .iter()
            .zip(n)
            .filter(|(_, n)| n.is_finite() && **n >= 0.0)
            .map(|(&t, &n)| (t, n))
            .unzip();
        if t.len() < 2 {
            return Err(SeriesError::TooFewPoints {
                have: t.len(),
                need: 2,
                lo: t.first().copied().unwrap_or(f64::NAN),
                hi: t.last().copied().unwrap_or(f64::NAN),
            });
        }
        let mut prefix = vec![0.0];
        for i in 1..t.len() {
            prefix.push(prefix[i - 1] + 0.5 * (n[i] + n[i - 1]) * (t[i] - t[i - 1]));
        }
        Ok(Forcing::Sampled { t, n, prefix })
    }

    /// Which N(t) this is, as the report names it.
    pub fn source(&self) -> NSource {
        match self {
            Forcing::Eq3 { .. } => NSource::Eq3,
            Forcing::Sampled { .. } => NSource::Simulated,
        }
    }

    /// N at time `t`.
    pub fn n_at(&self, time: f64) -> f64 {
        match self {
            Forcing::Eq3 { k, n0 } => n_theory(time, *k, *n0),
            Forcing::Sampled { t, n, .. } => {
                let i = t.partition_point(|&x| x <= time);
                if i == 0 {
                    n[0]
                } else if i == t.len() {
                    n[t.len() - 1]
                } else {
                    let f = (time - t[i - 1]) / (t[i] - t[i - 1]);
                    n[i - 1] + f * (n[i] - n[i - 1])
                }
            }
        }
    }

    /// The integral of N from the start of its time axis (0 for Eq. 3, the
    /// first sample for a sampled N) to `time`.
    fn primitive(&self, time: f64) -> f64 {
        match self {
            Forcing::Eq3 { k, n0 } => n_integral(time, *k, *n0),
            Forcing::Sampled { t, n, prefix } => {
                let i = t.partition_point(|&x| x <= time);
                if i == 0 {
                    n[0] * (time - t[0])
                } else {
                    let a = t[i - 1];
                    prefix[i - 1] + 0.5 * (n[i - 1] + self.n_at(time)) * (time - a)
                }
            }
        }
    }

    /// The times strictly between `p` and `q` where a sampled N has a knot.
    fn knots(&self, p: f64, q: f64) -> &[f64] {
        match self {
            Forcing::Eq3 { .. } => &[],
            Forcing::Sampled { t, .. } => {
                let from = t.partition_point(|&x| x <= p);
                let to = t.partition_point(|&x| x < q);
                &t[from..to.max(from)]
            }
        }
    }
}

/// Which N(t) an area fit used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NSource {
    /// Eq. 3 with the fitted K (the paper's procedure).
    Eq3,
    /// The simulated mean N(t).
    Simulated,
}

/// The rate constant kappa of the growth term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rate", content = "value", rename_all = "snake_case")]
pub enum Rate {
    /// Fixed (e.g. K of the Eq. 3 fit, as the paper does).
    Fixed(f64),
    /// Fitted, its box centred on this scale (e.g. K).
    Free(f64),
}

/// How the initial area A0 is chosen.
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
pub enum A0 {
    /// The first finite, positive area in the window (not fitted).
    #[default]
    Anchor,
    /// Fitted; the integration still starts at the first finite area.
    Free,
}

/// What an area fit fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaSpec {
    /// kappa, fixed or fitted.
    pub rate: Rate,
    /// A0 from the data or fitted.
    pub a0: A0,
    /// Window `(lo, hi)` of the fit, inclusive; `None`: every sample.
    pub window: Option<(f64, f64)>,
}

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
}

/// Why an area fit could not be made.
#[derive(Debug, thiserror::Error)]
pub enum AreaFitError {
    /// A malformed series or window.
    #[error("area fit: {0}")]
    Series(#[from] SeriesError),
    /// The model could not be evaluated (an invalid rate, the times).
    #[error(transparent)]
    Curve(#[from] CurveError),
}

/// The model of an area fit, as its report names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct AreaModel {
    /// Which N(t).
    pub n_source: NSource,
    /// Whether kappa was fitted.
    pub rate_fitted: bool,
    /// Whether A0 was fitted.
    pub a0_fitted: bool,
}

/// Result of an area fit (Eq. 4) for one area series.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AreaFit {
    /// What was fitted.
    pub model: AreaModel,
    /// Relaxation (compaction) time tau_c, sweeps.
    pub tau_c: f64,
    /// Its standard error (NaN at a bound; conditional on the parameters
    /// not fitted).
    #[serde(with = "super::lsq::nan_as_null")]
    pub tau_c_se: f64,
    /// Final area A_final, sites.
    pub a_final: f64,
    /// Its standard error.
    #[serde(with = "super::lsq::nan_as_null")]
    pub a_final_se: f64,
    /// Rate constant kappa of the growth term, per sweep per cluster.
    pub rate: f64,
    /// Its standard error (NaN when fixed).
    #[serde(with = "super::lsq::nan_as_null")]
    pub rate_se: f64,
    /// Initial area A(t0).
    pub a0: f64,
    /// Its standard error (NaN when taken from the data).
    #[serde(with = "super::lsq::nan_as_null")]
    pub a0_se: f64,
    /// Start of the integration: the first finite, positive area in the
    /// window.
    pub t0: f64,
    /// The box of tau_c, sweeps (module docs).
    pub tau_bounds: (f64, f64),
    /// The data fitted (after t0, finite and > 0) and the residuals.
    #[serde(flatten)]
    pub data: FitData,
    /// The parameters that ended at a bound of their box (`tau_c`,
    /// `a_final`, `rate`, `a0`): their values are only bounds.
    pub at_bound: Vec<String>,
    /// What the optimiser reported.
    #[serde(flatten)]
    pub convergence: Convergence,
}

impl AreaFit {
    /// The fitted A(t) at the times `t` (strictly increasing, from
    /// [`AreaFit::t0`] on) for the N(t) `forcing` it was fitted with.
    pub fn curve(&self, t: &[f64], forcing: &Forcing) -> Result<Vec<f64>, CurveError> {
        curve_from(
            (self.t0, self.a0),
            t,
            forcing,
            self.rate,
            self.tau_c,
            self.a_final,
        )
    }
}

/// Eq. 4 started from `A(t0) = a0` at the times `t` (strictly increasing,
/// from t0 on).
pub(super) fn curve_from(
    (t0, a0): (f64, f64),
    t: &[f64],
    forcing: &Forcing,
    rate: f64,
    tau_c: f64,
    a_final: f64,
) -> Result<Vec<f64>, CurveError> {
    let from_t0 = t.first() == Some(&t0);
    let mut times = Vec::with_capacity(t.len() + 1);
    if !from_t0 {
        times.push(t0);
    }
    times.extend_from_slice(t);
    let mut a = area_curve(&times, forcing, rate, tau_c, a_final, a0)?;
    if !from_t0 {
        a.remove(0);
    }
    Ok(a)
}

/// A at every time of `times` (finite, >= 0, strictly increasing) from
/// `A(times[0]) = a0`, without checks (the callers check).
fn solve(forcing: &Forcing, rate: f64, tau: f64, a_final: f64, times: &[f64], a0: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(times.len());
    let Some(&first) = times.first() else {
        return out;
    };
    out.push(a0);
    let mut a = a0;
    let mut p = first;
    let mut base = forcing.primitive(p);
    let b = a_final / tau;
    let step = |p: f64, q: f64, base: &mut f64, a: &mut f64| {
        let h = q - p;
        let next = forcing.primitive(q);
        let c = rate * (next - *base) / h - 1.0 / tau;
        *base = next;
        let ch = c * h;
        let phi = if ch.abs() < 1e-9 {
            h * (1.0 + 0.5 * ch)
        } else {
            ch.exp_m1() / c
        };
        *a = *a * ch.exp() + b * phi;
    };
    for &q in &times[1..] {
        let mut edges: Vec<f64> = forcing.knots(p, q).to_vec();
        edges.push(q);
        for &e in &edges {
            let variation = rate * (forcing.n_at(p) - forcing.n_at(e)).abs() * (e - p);
            let pieces = (variation / STEP_VARIATION)
                .sqrt()
                .ceil()
                .clamp(1.0, MAX_STEPS) as usize;
            let h = (e - p) / pieces as f64;
            for k in 1..=pieces {
                let s = if k == pieces { e } else { p + h * k as f64 };
                let start = if k == 1 { p } else { p + h * (k - 1) as f64 };
                step(start, s, &mut base, &mut a);
            }
            p = e;
        }
        out.push(a);
    }
    out
}

/// Eq. 4 with the N(t) `forcing`, integrated from `t[0]` with
/// `A(t[0]) = a0` (the exponential integrator of the module docs); returns
/// A at every `t`.
///
/// `t` must be finite, >= 0 and strictly increasing (an empty `t` gives an
/// empty curve); `rate >= 0`, `tau_c > 0`, `a_final >= 0`, `a0 >= 0`, all
/// finite.
pub fn area_curve(
    t: &[f64],
    forcing: &Forcing,
    rate: f64,
    tau_c: f64,
    a_final: f64,
    a0: f64,
) -> Result<Vec<f64>, CurveError> {
    check_times(t).map_err(CurveError::Times)?;
    let checks: [(&'static str, f64, bool, &'static str); 4] = [
        ("rate", rate, rate >= 0.0, "finite and >= 0"),
        ("tau_c", tau_c, tau_c > 0.0, "finite and > 0"),
        ("a_final", a_final, a_final >= 0.0, "finite and >= 0"),
        ("a0", a0, a0 >= 0.0, "finite and >= 0"),
    ];
    for (name, value, ok, valid) in checks {
        if !(ok && value.is_finite()) {
            return Err(CurveError::BadParameter { name, value, valid });
        }
    }
    Ok(solve(forcing, rate, tau_c, a_final, t, a0))
}

/// The data of an area fit inside its window: the anchor and the points
/// after it.
pub(super) struct Windowed {
    pub window: (f64, f64),
    pub window_source: WindowSource,
    /// t0 followed by the fitted times.
    pub times: Vec<f64>,
    /// The first finite positive area (at t0).
    pub a0: f64,
    /// The fitted areas (one per time after t0).
    pub data: Vec<f64>,
    pub skipped: usize,
}

/// Checks an area series and cuts out its window (see [`fit_area`]).
pub(super) fn windowed(
    t: &[f64],
    a: &[f64],
    window: Option<(f64, f64)>,
) -> Result<Windowed, SeriesError> {
    check_series(t, a)?;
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
        return Err(too_few(0, MIN_AREA_POINTS + 1));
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
        return Err(too_few(data.len(), MIN_AREA_POINTS));
    }
    Ok(Windowed {
        window,
        window_source,
        times,
        a0,
        data,
        skipped,
    })
}

impl Windowed {
    /// The box of tau_c: the smallest gap between fitted times to ten times
    /// the span.
    pub fn tau_bounds(&self) -> (f64, f64) {
        let gap = self
            .times
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let span = self.times[self.times.len() - 1] - self.times[0];
        (gap, 10.0 * span)
    }

    /// The largest area seen (the anchor included).
    pub fn a_max(&self) -> f64 {
        self.data.iter().copied().fold(self.a0, f64::max)
    }

    /// Log residuals of a model curve (one value per time, the anchor's
    /// first).
    pub fn log_residuals(&self, model: &[f64]) -> Vec<f64> {
        model[1..]
            .iter()
            .zip(&self.data)
            .map(|(m, d)| {
                if *m > 0.0 && m.is_finite() {
                    m.ln() - d.ln()
                } else {
                    PENALTY
                }
            })
            .collect()
    }

    /// Log-spaced start values of tau_c inside its box.
    pub fn tau_starts(&self) -> Vec<f64> {
        let (lo, hi) = self.tau_bounds();
        (0..10)
            .map(|i| lo * (hi / lo).powf((f64::from(i) + 0.5) / 10.0))
            .collect()
    }
}

/// Least-squares fit of Eq. 4 to a mean aggregate area series `a` sampled at
/// `t`, with the N(t) `forcing` and what `spec` fits.
///
/// `t` must be finite, >= 0 and strictly increasing. Entries of `a` that are
/// NaN or <= 0 are missing (the mean aggregate area is NaN before any
/// aggregate exists). Within the window (`None`: every sample,
/// [`WindowSource::DefaultAll`]), the first finite positive area is the
/// anchor at `t0`, where the integration starts (and A0 unless it is
/// fitted); the later finite positive areas are fitted (at least
/// [`MIN_AREA_POINTS`]) with residuals `ln A(t_i) - ln a_i`. The boxes are
/// those of the module docs; the optimiser starts from the best point of a
/// grid over tau_c (10 values log-spaced in its box), A_final (0.5, 1, 1.5
/// times the last area) and, when fitted, kappa (0.1, 1, 10 times its
/// scale).
pub fn fit_area(
    t: &[f64],
    a: &[f64],
    forcing: &Forcing,
    spec: &AreaSpec,
) -> Result<AreaFit, AreaFitError> {
    let w = windowed(t, a, spec.window)?;
    let scale = match spec.rate {
        Rate::Fixed(k) | Rate::Free(k) => k,
    };
    if !(scale.is_finite() && scale >= 0.0) || matches!(spec.rate, Rate::Free(k) if k <= 0.0) {
        return Err(CurveError::BadParameter {
            name: "rate",
            value: scale,
            valid: "finite and >= 0 (> 0 when fitted)",
        }
        .into());
    }
    let (tau_lo, tau_hi) = w.tau_bounds();
    let a_max = w.a_max();
    let a_min = w.data.iter().copied().fold(w.a0, f64::min);
    let a_last = w.data[w.data.len() - 1];
    // Parameter order: tau_c, A_final, [kappa], [A0].
    let rate_free = matches!(spec.rate, Rate::Free(_));
    let a0_free = spec.a0 == A0::Free;
    let mut lo = vec![tau_lo, a_max / BOX_FACTOR];
    let mut hi = vec![tau_hi, a_max * BOX_FACTOR];
    if rate_free {
        lo.push(scale / BOX_FACTOR);
        hi.push(scale * BOX_FACTOR);
    }
    if a0_free {
        lo.push(a_min / 100.0);
        hi.push(a_max * 10.0);
    }
    let unpack = |p: &[f64]| {
        let mut i = 2;
        let rate = if rate_free {
            i += 1;
            p[2]
        } else {
            scale
        };
        let a0 = if a0_free { p[i] } else { w.a0 };
        (p[0], p[1], rate, a0)
    };
    let residuals = |p: &[f64]| {
        let (tau, af, rate, a0) = unpack(p);
        w.log_residuals(&solve(forcing, rate, tau, af, &w.times, a0))
    };
    let mut starts = Vec::new();
    for tau in w.tau_starts() {
        for af in [0.5, 1.0, 1.5] {
            let rates: &[f64] = if rate_free { &[0.1, 1.0, 10.0] } else { &[1.0] };
            for &r in rates {
                let mut p = vec![tau, (af * a_last).clamp(lo[1], hi[1])];
                if rate_free {
                    p.push(r * scale);
                }
                if a0_free {
                    p.push(w.a0.clamp(a_min / 100.0, a_max * 10.0));
                }
                starts.push(p);
            }
        }
    }
    let fit = fit_in_box(&residuals, &lo, &hi, &starts);
    let (tau_c, a_final, rate, a0) = unpack(&fit.params);
    let model = solve(forcing, rate, tau_c, a_final, &w.times, a0);
    let names = ["tau_c", "a_final"]
        .into_iter()
        .chain(rate_free.then_some("rate"))
        .chain(a0_free.then_some("a0"));
    let at_bound = names
        .zip(&fit.at_bound)
        .filter(|(_, b)| **b)
        .map(|(n, _)| n.to_owned())
        .collect();
    let se = |i: usize| fit.se[i];
    Ok(AreaFit {
        model: AreaModel {
            n_source: forcing.source(),
            rate_fitted: rate_free,
            a0_fitted: a0_free,
        },
        tau_c,
        tau_c_se: se(0),
        a_final,
        a_final_se: se(1),
        rate,
        rate_se: if rate_free { se(2) } else { f64::NAN },
        a0,
        a0_se: if a0_free {
            se(fit.params.len() - 1)
        } else {
            f64::NAN
        },
        t0: w.times[0],
        tau_bounds: (tau_lo, tau_hi),
        data: FitData {
            window: w.window,
            window_source: w.window_source,
            points: w.data.len(),
            skipped: w.skipped,
            rms_log_residual: rms(fit.residuals.iter().copied()),
            rms_residual: rms(model[1..].iter().zip(&w.data).map(|(m, d)| m - d)),
        },
        at_bound,
        convergence: fit.convergence,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::k_fit::fit_k;
    use crate::analysis::synthetic::{
        AF_G, AF_P, K_TRUE, N0_TRUE, TAU_G, TAU_P, first_area, synthetic,
    };
    use approx::assert_relative_eq;
    use nalgebra::Vector1;
    use ode_solvers::{Dopri5, System};

    /// Eq. 4 as an ODE system, for the Dormand-Prince reference.
    struct Reference<'a> {
        forcing: &'a Forcing,
        rate: f64,
        tau: f64,
        af: f64,
    }

    impl System<f64, Vector1<f64>> for Reference<'_> {
        fn system(&self, t: f64, a: &Vector1<f64>, da: &mut Vector1<f64>) {
            da[0] = self.rate * self.forcing.n_at(t) * a[0] - (a[0] - self.af) / self.tau;
        }
    }

    fn reference(forcing: &Forcing, rate: f64, tau: f64, af: f64, t: &[f64], a0: f64) -> Vec<f64> {
        let mut stepper = Dopri5::new(
            Reference {
                forcing,
                rate,
                tau,
                af,
            },
            t[0],
            t[t.len() - 1],
            0.0,
            Vector1::new(a0),
            1e-12,
            1e-12,
        );
        let mut dense = ode_solvers::continuous_output_model::ContinuousOutputModel::default();
        stepper
            .integrate_with_continuous_output_model(&mut dense)
            .unwrap();
        let end = dense.bounds().1;
        t.iter()
            .map(|&x| dense.evaluate(x.min(end)).unwrap()[0])
            .collect()
    }

    #[test]
    fn curves_match_dormand_prince_and_analytic_cases() {
        let t: Vec<f64> = crate::analysis::synthetic::log_times()[1..].to_vec();
        for forcing in [
            Forcing::Eq3 {
                k: K_TRUE,
                n0: N0_TRUE,
            },
            Forcing::sampled(
                &[0.0, 5.0, 50.0, 500.0, 5000.0],
                &[1500.0, 1200.0, 400.0, 120.0, 100.0],
            )
            .unwrap(),
        ] {
            for (rate, tau, af, a0) in [(K_TRUE, 500.0, 60.0, 12.0), (3e-5, 50.0, 30.0, 4.0)] {
                let ours = area_curve(&t, &forcing, rate, tau, af, a0).unwrap();
                let want = reference(&forcing, rate, tau, af, &t, a0);
                for (o, w) in ours.iter().zip(&want) {
                    assert_relative_eq!(o, w, max_relative = 1e-6);
                }
            }
        }
        // No growth: exponential relaxation to A_final, exact.
        let (tau, af, a0) = (700.0, 50.0, 200.0);
        let a = area_curve(&t, &Forcing::Eq3 { k: 0.0, n0: 100.0 }, 0.0, tau, af, a0).unwrap();
        for (&ti, &ai) in t.iter().zip(&a) {
            let exact = af + (a0 - af) * (-(ti - t[0]) / tau).exp();
            assert_relative_eq!(ai, exact, max_relative = 1e-12);
        }
        // No relaxation: A grows as exp(K int N) = (e^{Kt} - c)/(e^{K t0} - c).
        let (k, n0) = (1e-5, 1500.0);
        let a = area_curve(&t, &Forcing::Eq3 { k, n0 }, k, 1e15, 0.0, 3.0).unwrap();
        let c = 1.0 - 1.0 / n0;
        let g = |t: f64| (k * t).exp() - c;
        for (&ti, &ai) in t.iter().zip(&a) {
            assert_relative_eq!(ai, 3.0 * g(ti) / g(t[0]), max_relative = 1e-9);
        }
        // Stiff: tau_c = 1 sweep over 10^7 sweeps stays finite and relaxed.
        let long = [1.0, 10.0, 1e4, 1e7];
        let a = area_curve(
            &long,
            &Forcing::Eq3 {
                k: 1e-5,
                n0: 2000.0,
            },
            1e-5,
            1.0,
            30.0,
            5.0,
        )
        .unwrap();
        assert_relative_eq!(a[3], 30.0, max_relative = 0.01);
        let eq3 = Forcing::Eq3 { k: 1e-5, n0: 100.0 };
        assert!(matches!(
            area_curve(&t, &eq3, 1e-5, 0.0, 1.0, 1.0),
            Err(CurveError::BadParameter { name: "tau_c", .. })
        ));
        assert!(matches!(
            area_curve(&[2.0, 1.0], &eq3, 1e-5, 1.0, 1.0, 1.0),
            Err(CurveError::Times(SeriesError::BadTimes { index: 1, .. }))
        ));
        assert_eq!(
            area_curve(&[], &eq3, 0.0, 1.0, 1.0, 1.0).unwrap(),
            Vec::<f64>::new()
        );
        assert_eq!(
            area_curve(&[5.0], &eq3, 0.0, 1.0, 1.0, 7.0).unwrap(),
            vec![7.0]
        );
    }

    /// Tolerances, with K fitted from the noisy N (3 % noise on N and A):
    /// tau_c and A_final within 20 % (the anchor's noise shifts the whole
    /// curve and is not part of the standard errors); with the rate fitted
    /// as well, within 30 %.
    #[test]
    fn fit_area_recovers_tau_and_final_area() {
        let s = synthetic(3);
        let kfit = fit_k(&s.t, &s.n, None).unwrap();
        let first = first_area(&s.t);
        let forcing = Forcing::eq3(&kfit);
        for (a, tau, af) in [(&s.ap, TAU_P, AF_P), (&s.ag, TAU_G, AF_G)] {
            for (rate, tol) in [(Rate::Fixed(kfit.k), 0.2), (Rate::Free(kfit.k), 0.3)] {
                let spec = AreaSpec {
                    rate,
                    a0: A0::Anchor,
                    window: None,
                };
                let fit = fit_area(&s.t, a, &forcing, &spec).unwrap();
                assert!(
                    fit.convergence.converged && fit.at_bound.is_empty(),
                    "{fit:?}"
                );
                assert_eq!(fit.t0, s.t[first]);
                assert_eq!(fit.a0, a[first]);
                assert_eq!(fit.data.points, s.t.len() - first - 1);
                assert_relative_eq!(fit.tau_c, tau, max_relative = tol);
                assert_relative_eq!(fit.a_final, af, max_relative = tol);
                assert!(fit.tau_c_se > 0.0 && fit.tau_c_se < 0.2 * tau, "{fit:?}");
                assert!(fit.data.rms_log_residual > 0.015 && fit.data.rms_log_residual < 0.05);
                let curve = fit.curve(&[fit.t0, 4000.0], &forcing).unwrap();
                assert_eq!(curve[0], fit.a0);
            }
        }
        // A0 fitted: close to the true 12.
        let spec = AreaSpec {
            rate: Rate::Fixed(kfit.k),
            a0: A0::Free,
            window: None,
        };
        let fit = fit_area(&s.t, &s.ap, &forcing, &spec).unwrap();
        assert!(fit.model.a0_fitted && fit.a0_se.is_finite(), "{fit:?}");
        assert_relative_eq!(fit.a0, 12.0, max_relative = 0.1);
        assert_relative_eq!(fit.tau_c, TAU_P, max_relative = 0.2);
    }

    #[test]
    fn tau_bounds_follow_the_data() {
        let s = synthetic(3);
        let w = windowed(&s.t, &s.ap, None).unwrap();
        let (lo, hi) = w.tau_bounds();
        let first = first_area(&s.t);
        let gap = s.t[first + 1..]
            .iter()
            .zip(&s.t[first..])
            .map(|(b, a)| b - a)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(lo, gap);
        assert_eq!(hi, 10.0 * (4000.0 - s.t[first]));
    }

    #[test]
    fn error_cases() {
        let forcing = Forcing::Eq3 { k: 1e-3, n0: 100.0 };
        let spec = AreaSpec {
            rate: Rate::Fixed(1e-3),
            a0: A0::Anchor,
            window: None,
        };
        let a = [f64::NAN, 10.0, 12.0, 11.0];
        let t = [0.0, 1.0, 2.0, 3.0];
        let err = fit_area(&t, &a, &forcing, &spec).unwrap_err();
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
            fit_area(&t, &[f64::NAN; 4], &forcing, &spec),
            Err(AreaFitError::Series(SeriesError::TooFewPoints {
                have: 0,
                need: 4,
                ..
            }))
        ));
        assert!(matches!(
            fit_area(&t, &a[..3], &forcing, &spec),
            Err(AreaFitError::Series(SeriesError::LengthMismatch { .. }))
        ));
        let bad = AreaSpec {
            rate: Rate::Free(-1.0),
            ..spec
        };
        let a = [1.0, 10.0, 12.0, 11.0];
        assert!(matches!(
            fit_area(&t, &a, &forcing, &bad),
            Err(AreaFitError::Curve(CurveError::BadParameter {
                name: "rate",
                ..
            }))
        ));
        let windowed = AreaSpec {
            window: Some((f64::NAN, 1.0)),
            ..spec
        };
        assert!(matches!(
            fit_area(&t, &a, &forcing, &windowed),
            Err(AreaFitError::Series(SeriesError::BadWindow { .. }))
        ));
        assert!(Forcing::sampled(&[0.0], &[3.0]).is_err());
        let f = Forcing::sampled(&[0.0, 10.0, 20.0], &[10.0, f64::NAN, 30.0]).unwrap();
        assert_eq!(f.n_at(10.0), 20.0);
        assert_eq!(f.n_at(99.0), 30.0);
        assert_relative_eq!(f.primitive(20.0), 400.0);
    }
}
