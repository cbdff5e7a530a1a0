//! The M10 fits of the paper's ensembles: every ensemble's own fits (Eq. 3,
//! the plateau model, Eq. 4 with the simulated and with Eq. 3's N(t)) on
//! its mean curves ([`fit_ensemble`]), and the fits of Fig. 5b across beta
//! ([`BetaFits`]): one per beta, the joint fit with one rate constant
//! (simulated N(t)), the paper's procedure (Eq. 3's N(t) with one K, tau_c
//! varied per beta), and for each the slope of ln tau_c against ln beta.
//!
//! Cost: a few seconds in all (each area fit is a few hundred Eq. 4 curves).

use serde::{Deserialize, Serialize};

use super::runs::Ensemble;
use crate::analysis::area_fit::{Forcing, Rate};
use crate::analysis::joint::{JointFit, JointSeries, Slope, fit_joint, log_slope};
use crate::analysis::report::{FitOptions, FitReport, Named, TheoryGrid, theory_curves};
use crate::observe::series::Column;

/// The mean curves of an ensemble: times, N, A_P, A_g.
pub struct Means {
    /// Times.
    pub t: Vec<f64>,
    /// Mean N.
    pub n: Vec<f64>,
    /// Mean A_P.
    pub ap: Vec<f64>,
    /// Mean A_g.
    pub ag: Vec<f64>,
}

impl Means {
    /// The mean curves of `e`.
    pub fn of(e: &Ensemble) -> Means {
        let mean = |c| e.moments(c).iter().map(|m| m.mean).collect();
        Means {
            t: e.t().to_vec(),
            n: mean(Column::Clusters),
            ap: mean(Column::AreaPerimeter),
            ag: mean(Column::AreaGyration),
        }
    }
}

/// One ensemble's fits and their curves.
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleFit {
    /// The fits (`None` when the K fit failed; its reason is in `error`).
    pub report: Option<FitReport>,
    /// Why the K fit failed.
    pub error: Option<String>,
    /// The fitted curves.
    pub theory: Option<TheoryGrid>,
}

/// The fits of `e` with the default options (every sample; A0 the first
/// area; the rate of Eq. 4 with the simulated N(t) fitted).
pub fn fit_ensemble(e: &Ensemble) -> EnsembleFit {
    let m = Means::of(e);
    let named = |name, values| Named { name, values };
    let fitted = FitReport::fit(
        &e.spec.name,
        &m.t,
        named("clusters_mean", &m.n),
        &[
            ("area_perimeter", named("area_perimeter_mean", &m.ap)),
            ("area_gyration", named("area_gyration_mean", &m.ag)),
        ],
        &FitOptions::default(),
    );
    match fitted {
        Ok(report) => {
            let theory = theory_curves(&report, &m.t, &m.n).ok();
            EnsembleFit {
                report: Some(report),
                error: None,
                theory,
            }
        }
        Err(e) => EnsembleFit {
            report: None,
            error: Some(e.to_string()),
            theory: None,
        },
    }
}

/// One way of fitting tau_c across beta, and its slope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AcrossBeta {
    /// What was fitted.
    pub method: String,
    /// beta of each member.
    pub beta: Vec<f64>,
    /// tau_c of each, sweeps.
    pub tau_c: Vec<f64>,
    /// Its standard error.
    pub tau_c_se: Vec<f64>,
    /// A_final of each, sites.
    pub a_final: Vec<f64>,
    /// Its standard error.
    pub a_final_se: Vec<f64>,
    /// RMS of the log residuals of each.
    pub rms_log_residual: Vec<f64>,
    /// Parameters at a bound, per member.
    pub at_bound: Vec<Vec<String>>,
    /// The model's late relaxation time, `tau_c / (1 - kappa N_end tau_c)`
    /// (N_end: the N(t) of the fit at the last sample), sweeps; infinite
    /// when the growth term outweighs the relaxation.
    pub tau_eff: Vec<f64>,
    /// The shared rate constant, when one is.
    pub rate: Option<(f64, f64)>,
    /// d ln tau_c / d ln beta.
    pub slope: Option<Slope>,
}

/// The late relaxation time of Eq. 4 with rate `rate` and N(t) ending at
/// `n_end`: A relaxes as exp(-(1/tau_c - rate N_end) t).
fn tau_eff(tau_c: f64, rate: f64, n_end: f64) -> f64 {
    let r = 1.0 / tau_c - rate * n_end;
    if r > 0.0 { 1.0 / r } else { f64::INFINITY }
}

impl AcrossBeta {
    fn of_joint(method: &str, beta: &[f64], fit: &JointFit, n_end: &[f64]) -> AcrossBeta {
        let tau_c: Vec<f64> = fit.members.iter().map(|m| m.tau_c).collect();
        let tau_c_se: Vec<f64> = fit.members.iter().map(|m| m.tau_c_se).collect();
        AcrossBeta {
            method: method.to_owned(),
            beta: beta.to_vec(),
            slope: log_slope(beta, &tau_c, &tau_c_se),
            tau_c,
            tau_c_se,
            a_final: fit.members.iter().map(|m| m.a_final).collect(),
            a_final_se: fit.members.iter().map(|m| m.a_final_se).collect(),
            rms_log_residual: fit.members.iter().map(|m| m.rms_log_residual).collect(),
            at_bound: fit.members.iter().map(|m| m.at_bound.clone()).collect(),
            tau_eff: fit
                .members
                .iter()
                .zip(n_end)
                .map(|(m, &n)| tau_eff(m.tau_c, fit.rate, n))
                .collect(),
            rate: Some((fit.rate, fit.rate_se)),
        }
    }
}

/// The fits of Fig. 5b.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BetaFits {
    /// One fit per beta (simulated N(t), its own rate), the joint fit
    /// (simulated N(t), one rate), the paper's (Eq. 3's N(t), one K fixed),
    /// in this order; each fails alone.
    pub methods: Vec<Result<AcrossBeta, String>>,
    /// The joint fit's curves (simulated N(t)): per member, (t, A_P).
    #[serde(skip)]
    pub joint_curves: Vec<Vec<(f64, f64)>>,
    /// The paper's fit's curves.
    #[serde(skip)]
    pub paper_curves: Vec<Vec<(f64, f64)>>,
}

/// The curve of member `i` of a joint fit on the sample times after its t0.
fn joint_curve(fit: &JointFit, i: usize, t: &[f64], forcing: &Forcing) -> Vec<(f64, f64)> {
    let t0 = fit.members[i].t0;
    let times: Vec<f64> = t.iter().copied().filter(|&x| x >= t0).collect();
    fit.curve(i, &times, forcing)
        .map(|a| times.into_iter().zip(a).collect())
        .unwrap_or_default()
}

impl BetaFits {
    /// The fits of the ensembles `betas` (increasing beta) with their own
    /// fits `own`.
    pub fn of(betas: &[&Ensemble], own: &[&EnsembleFit]) -> BetaFits {
        let beta: Vec<f64> = betas.iter().map(|e| e.spec.params.beta).collect();
        let means: Vec<Means> = betas.iter().map(|e| Means::of(e)).collect();
        let n_end: Vec<f64> = means
            .iter()
            .map(|m| {
                m.n.iter()
                    .rev()
                    .copied()
                    .find(|v| v.is_finite())
                    .unwrap_or(f64::NAN)
            })
            .collect();
        let per_beta = || -> Result<AcrossBeta, String> {
            let fits = own
                .iter()
                .map(|f| {
                    f.report
                        .as_ref()
                        .and_then(|r| r.area("area_perimeter"))
                        .cloned()
                        .ok_or_else(|| "an A_P fit failed".to_owned())
                })
                .collect::<Result<Vec<_>, _>>()?;
            let tau_c: Vec<f64> = fits.iter().map(|f| f.tau_c).collect();
            let tau_c_se: Vec<f64> = fits.iter().map(|f| f.tau_c_se).collect();
            Ok(AcrossBeta {
                method: "one fit per beta (simulated N(t), own rate constant)".to_owned(),
                beta: beta.clone(),
                slope: log_slope(&beta, &tau_c, &tau_c_se),
                tau_c,
                tau_c_se,
                a_final: fits.iter().map(|f| f.a_final).collect(),
                a_final_se: fits.iter().map(|f| f.a_final_se).collect(),
                rms_log_residual: fits.iter().map(|f| f.data.rms_log_residual).collect(),
                at_bound: fits.iter().map(|f| f.at_bound.clone()).collect(),
                tau_eff: fits
                    .iter()
                    .zip(&n_end)
                    .map(|(f, &n)| tau_eff(f.tau_c, f.rate, n))
                    .collect(),
                rate: None,
            })
        };
        let mut joint_curves = Vec::new();
        let mut paper_curves = Vec::new();
        let k_of = |f: &EnsembleFit| f.report.as_ref().map(|r| (r.k.k, r.k.n0));
        let joint = (|| -> Result<AcrossBeta, String> {
            let forcings = means
                .iter()
                .map(|m| Forcing::sampled(&m.t, &m.n).map_err(|e| e.to_string()))
                .collect::<Result<Vec<_>, _>>()?;
            let k = own
                .iter()
                .filter_map(|f| k_of(f))
                .map(|(k, _)| k)
                .next()
                .ok_or("no K fit")?;
            let series: Vec<JointSeries<'_>> = means
                .iter()
                .zip(&forcings)
                .zip(&beta)
                .map(|((m, f), b)| JointSeries {
                    name: format!("beta = {b}"),
                    t: &m.t,
                    a: &m.ap,
                    forcing: f.clone(),
                })
                .collect();
            let fit = fit_joint(&series, Rate::Free(k)).map_err(|e| e.to_string())?;
            joint_curves = (0..series.len())
                .map(|i| joint_curve(&fit, i, &means[i].t, &forcings[i]))
                .collect();
            Ok(AcrossBeta::of_joint(
                "joint fit (simulated N(t) per beta, one rate constant)",
                &beta,
                &fit,
                &n_end,
            ))
        })();
        let paper = (|| -> Result<AcrossBeta, String> {
            // K fixed: that of the fastest-compacting run's Eq. 3 fit (beta =
            // 0.05; the early decay does not depend on beta).
            let (k, n0) = own
                .iter()
                .rev()
                .filter_map(|f| k_of(f))
                .next()
                .ok_or("no K fit")?;
            let forcing = Forcing::Eq3 { k, n0 };
            let series: Vec<JointSeries<'_>> = means
                .iter()
                .zip(&beta)
                .map(|(m, b)| JointSeries {
                    name: format!("beta = {b}"),
                    t: &m.t,
                    a: &m.ap,
                    forcing: forcing.clone(),
                })
                .collect();
            let fit = fit_joint(&series, Rate::Fixed(k)).map_err(|e| e.to_string())?;
            paper_curves = (0..series.len())
                .map(|i| joint_curve(&fit, i, &means[i].t, &forcing))
                .collect();
            let n_eq3: Vec<f64> = means
                .iter()
                .map(|m| crate::analysis::k_fit::n_theory(m.t[m.t.len() - 1], k, n0))
                .collect();
            Ok(AcrossBeta::of_joint(
                "the paper's: Eq. 3's N(t) and one K fixed, tau_c varied per beta",
                &beta,
                &fit,
                &n_eq3,
            ))
        })();
        BetaFits {
            methods: vec![per_beta(), joint, paper],
            joint_curves,
            paper_curves,
        }
    }
}
