//! The paper's procedure for Fig. 5b as one fit: Eq. 4 fitted to several
//! area series at once (one per beta) with one rate constant kappa shared by
//! all and one tau_c and one A_final per series ([`fit_joint`]); and the
//! test of "beta plays the role of 1/tau_c": the slope of ln tau_c against
//! ln beta with its error ([`log_slope`]).
//!
//! Conventions are those of [`super::area_fit`]: each series has its own
//! N(t) ([`Forcing`]) and its own anchor A0 (the first finite area of its
//! window), its own box for tau_c and A_final; kappa is fixed (the paper:
//! K of the Eq. 3 fit) or fitted in `[K / 1000, 1000 K]` around its scale.
//! Residuals are the log residuals of every series, concatenated.
//!
//! Cost: one Levenberg-Marquardt over 2 S (+ 1) parameters for S series,
//! each evaluation S curves.

use serde::{Deserialize, Serialize};

use super::area_fit::{
    AreaFitError, CurveError, Forcing, Rate, Windowed, area_curve, curve_from, windowed,
};
use super::lsq::{Convergence, fit_in_box, rms};

/// One series of a joint fit.
#[derive(Debug, Clone)]
pub struct JointSeries<'a> {
    /// Its name in the report (e.g. `beta = 0.005`).
    pub name: String,
    /// Sample times.
    pub t: &'a [f64],
    /// Mean aggregate area at those times (NaN where missing).
    pub a: &'a [f64],
    /// Its N(t).
    pub forcing: Forcing,
}

/// One series' parameters in a joint fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointMember {
    /// Its name.
    pub name: String,
    /// tau_c, sweeps.
    pub tau_c: f64,
    /// Its standard error (NaN at a bound).
    #[serde(with = "super::lsq::nan_as_null")]
    pub tau_c_se: f64,
    /// A_final, sites.
    pub a_final: f64,
    /// Its standard error.
    #[serde(with = "super::lsq::nan_as_null")]
    pub a_final_se: f64,
    /// The anchor A0 at t0.
    pub a0: f64,
    /// Start of its integration.
    pub t0: f64,
    /// Points fitted.
    pub points: usize,
    /// RMS of its log residuals.
    pub rms_log_residual: f64,
    /// Its parameters that ended at a bound (`tau_c`, `a_final`).
    pub at_bound: Vec<String>,
}

/// Result of a joint fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointFit {
    /// The shared rate constant kappa.
    pub rate: f64,
    /// Its standard error (NaN when fixed or at a bound).
    #[serde(with = "super::lsq::nan_as_null")]
    pub rate_se: f64,
    /// Whether kappa was fitted.
    pub rate_fitted: bool,
    /// The series.
    pub members: Vec<JointMember>,
    /// RMS of all log residuals.
    pub rms_log_residual: f64,
    /// What the optimiser reported.
    #[serde(flatten)]
    pub convergence: Convergence,
}

impl JointFit {
    /// The fitted curve of member `i` at `t` (strictly increasing, from its
    /// t0 on) with its N(t).
    pub fn curve(&self, i: usize, t: &[f64], forcing: &Forcing) -> Result<Vec<f64>, CurveError> {
        let m = &self.members[i];
        curve_from((m.t0, m.a0), t, forcing, self.rate, m.tau_c, m.a_final)
    }
}

/// Fits Eq. 4 to every series at once: kappa per `rate` (shared), tau_c and
/// A_final per series, each series' A0 its anchor, windows `None` (every
/// sample). Starts from the best of a grid that moves every tau_c together
/// over its box (10 values) and kappa over 0.1, 1, 10 times its scale.
pub fn fit_joint(series: &[JointSeries<'_>], rate: Rate) -> Result<JointFit, AreaFitError> {
    let windows: Vec<Windowed> = series
        .iter()
        .map(|s| windowed(s.t, s.a, None))
        .collect::<Result<_, _>>()?;
    let (scale, free) = match rate {
        Rate::Fixed(k) => (k, false),
        Rate::Free(k) => (k, true),
    };
    let offset = usize::from(free);
    let mut lo = Vec::new();
    let mut hi = Vec::new();
    if free {
        lo.push(scale / 1e3);
        hi.push(scale * 1e3);
    }
    for w in &windows {
        let (tl, th) = w.tau_bounds();
        lo.extend([tl, w.a_max() / 1e3]);
        hi.extend([th, w.a_max() * 1e3]);
    }
    let kappa = |p: &[f64]| if free { p[0] } else { scale };
    let residuals = |p: &[f64]| -> Vec<f64> {
        windows
            .iter()
            .zip(series)
            .enumerate()
            .flat_map(|(i, (w, s))| {
                let (tau, af) = (p[offset + 2 * i], p[offset + 2 * i + 1]);
                let model = area_curve(&w.times, &s.forcing, kappa(p), tau, af, w.a0)
                    .unwrap_or_else(|_| vec![f64::NAN; w.times.len()]);
                w.log_residuals(&model)
            })
            .collect()
    };
    let mut starts = Vec::new();
    for step in 0..10 {
        let rates: &[f64] = if free { &[0.1, 1.0, 10.0] } else { &[1.0] };
        for &r in rates {
            let mut p = Vec::new();
            if free {
                p.push(r * scale);
            }
            for w in &windows {
                let taus = w.tau_starts();
                p.extend([taus[step], w.data[w.data.len() - 1]]);
            }
            starts.push(p);
        }
    }
    let fit = fit_in_box(&residuals, &lo, &hi, &starts);
    let mut at = 0;
    let members = windows
        .iter()
        .zip(series)
        .enumerate()
        .map(|(i, (w, s))| {
            let j = offset + 2 * i;
            let r = &fit.residuals[at..at + w.data.len()];
            at += w.data.len();
            JointMember {
                name: s.name.clone(),
                tau_c: fit.params[j],
                tau_c_se: fit.se[j],
                a_final: fit.params[j + 1],
                a_final_se: fit.se[j + 1],
                a0: w.a0,
                t0: w.times[0],
                points: w.data.len(),
                rms_log_residual: rms(r.iter().copied()),
                at_bound: [("tau_c", fit.at_bound[j]), ("a_final", fit.at_bound[j + 1])]
                    .into_iter()
                    .filter(|(_, b)| *b)
                    .map(|(n, _)| n.to_owned())
                    .collect(),
            }
        })
        .collect();
    Ok(JointFit {
        rate: kappa(&fit.params),
        rate_se: if free { fit.se[0] } else { f64::NAN },
        rate_fitted: free,
        members,
        rms_log_residual: rms(fit.residuals.iter().copied()),
        convergence: fit.convergence,
    })
}

/// A straight line fitted to `(ln x, ln y)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Slope {
    /// d ln y / d ln x.
    pub slope: f64,
    /// Its standard error from the errors of y alone.
    pub slope_se: f64,
    /// Its standard error scaled by sqrt(chi^2 / dof) when that exceeds 1
    /// (the scatter is larger than the errors say); NaN without a degree of
    /// freedom.
    #[serde(with = "super::lsq::nan_as_null")]
    pub slope_se_scaled: f64,
    /// ln y at ln x = 0.
    pub intercept: f64,
    /// Chi-square of the residuals.
    pub chi2: f64,
    /// Degrees of freedom (points - 2).
    pub dof: usize,
}

/// Weighted least squares of `ln y` against `ln x`, the weight of a point
/// `(y / y_se)^2` (the error of ln y is y_se / y); points with a non-finite
/// or non-positive x, y or y_se are left out. `None` with fewer than two
/// points or a single x.
pub fn log_slope(x: &[f64], y: &[f64], y_se: &[f64]) -> Option<Slope> {
    let pts: Vec<(f64, f64, f64)> = x
        .iter()
        .zip(y)
        .zip(y_se)
        .filter(|((x, y), s)| [**x, **y, **s].iter().all(|v| v.is_finite() && *v > 0.0))
        .map(|((x, y), s)| (x.ln(), y.ln(), (y / s).powi(2)))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let sw: f64 = pts.iter().map(|p| p.2).sum();
    let mx = pts.iter().map(|p| p.2 * p.0).sum::<f64>() / sw;
    let my = pts.iter().map(|p| p.2 * p.1).sum::<f64>() / sw;
    let sxx: f64 = pts.iter().map(|p| p.2 * (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = pts.iter().map(|p| p.2 * (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let chi2: f64 = pts
        .iter()
        .map(|p| p.2 * (p.1 - intercept - slope * p.0).powi(2))
        .sum();
    let dof = pts.len() - 2;
    let slope_se = (1.0 / sxx).sqrt();
    let slope_se_scaled = if dof > 0 {
        slope_se * (chi2 / dof as f64).sqrt().max(1.0)
    } else {
        f64::NAN
    };
    Some(Slope {
        slope,
        slope_se,
        slope_se_scaled,
        intercept,
        chi2,
        dof,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::synthetic::{log_times, noisy};
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn joint_fit_recovers_one_rate_and_a_tau_per_series() {
        let t = log_times();
        let first = t.iter().position(|&t| t >= 10.0).unwrap();
        let forcing = Forcing::sampled(
            &[0.0, 10.0, 100.0, 1000.0, 4000.0],
            &[2000.0, 900.0, 250.0, 120.0, 110.0],
        )
        .unwrap();
        let kappa = 2e-5;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let truths = [(40.0, 30.0), (200.0, 32.0)];
        let areas: Vec<Vec<f64>> = truths
            .iter()
            .map(|&(tau, af)| {
                let curve = area_curve(&t[first..], &forcing, kappa, tau, af, 5.0).unwrap();
                let mut a = vec![f64::NAN; first];
                a.extend(noisy(&curve, 0.02, &mut rng));
                a[first] = 5.0;
                a
            })
            .collect();
        let series: Vec<JointSeries<'_>> = areas
            .iter()
            .enumerate()
            .map(|(i, a)| JointSeries {
                name: format!("s{i}"),
                t: &t,
                a,
                forcing: forcing.clone(),
            })
            .collect();
        let fit = fit_joint(&series, Rate::Free(1e-5)).unwrap();
        assert_relative_eq!(fit.rate, kappa, max_relative = 0.1);
        for (m, &(tau, af)) in fit.members.iter().zip(&truths) {
            assert_relative_eq!(m.tau_c, tau, max_relative = 0.15);
            assert_relative_eq!(m.a_final, af, max_relative = 0.15);
            assert!(m.at_bound.is_empty() && m.tau_c_se > 0.0, "{m:?}");
        }
        let curve = fit.curve(1, &[t[first], 4000.0], &forcing).unwrap();
        assert_eq!(curve[0], 5.0);
        assert!(fit.rms_log_residual < 0.03);
    }

    #[test]
    fn slope_of_a_power_law() {
        let x = [0.0005, 0.005, 0.05];
        let y: Vec<f64> = x.iter().map(|x| 2.0 / x).collect();
        let se: Vec<f64> = y.iter().map(|y| 0.1 * y).collect();
        let s = log_slope(&x, &y, &se).unwrap();
        assert_relative_eq!(s.slope, -1.0, max_relative = 1e-12);
        assert_relative_eq!(s.intercept, 2f64.ln(), max_relative = 1e-9);
        // Errors of 10 % in y over two decades of x: se = 0.1 / (ln 10 sqrt(2)).
        assert_relative_eq!(
            s.slope_se,
            0.1 / (10f64.ln() * 2f64.sqrt()),
            max_relative = 1e-9
        );
        assert_eq!(s.dof, 1);
        assert!(log_slope(&[1.0], &[1.0], &[0.1]).is_none());
        assert!(log_slope(&[1.0, 1.0], &[1.0, 2.0], &[0.1, 0.1]).is_none());
    }
}
