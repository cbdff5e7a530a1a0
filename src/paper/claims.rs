//! The paper's statements, one [`Claim`] each, checked against the
//! ensembles: the statement (paraphrased, with the paper's numbers), the
//! numbers measured, the criterion, and a [`Verdict`] computed from the
//! data by that criterion ([`claims`]).
//!
//! Conventions (stated once, used by every criterion):
//! - Significance level [`ALPHA`] = 0.01, one-sided where the paper states
//!   a direction. "a > b" holds when Welch's test of the per-replica values
//!   gives p < ALPHA in that direction; an ordering of several holds when
//!   every adjacent pair does.
//! - A mean over aggregates is used only where the replicas hold at least
//!   [`MIN_AGGREGATES`] aggregates together (before, a mean over a few
//!   fresh aggregates is noise; see [`well_measured`]); a peak time is that of the running mean over
//!   [`SMOOTH`] consecutive samples (a quarter of a decade at `log:20`),
//!   and its uncertainty comes from [`BOOTSTRAP`] resamples of the replicas
//!   (fixed seed): an ordering of peak times holds when it holds in at least
//!   99 % of the resamples.
//! - A "steady value" is one whose mean changed by less than [`STEADY`]
//!   (5 %) over the last decade of the run.
//! - A value is "undetermined" when the data cannot decide (too few
//!   replicas or clusters, a failed fit); never a guess.
//!
//! Cost: milliseconds, plus the bootstraps (a thousand mean curves each).

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use super::Analysis;
use super::runs::Ensemble;
use crate::observe::series::Column;
use crate::validate::stats::{Summary, welch};

/// Significance level of every test.
pub const ALPHA: f64 = 0.01;

/// Fewest aggregates, all replicas together, behind a mean over aggregates
/// that the claims and figures use.
pub const MIN_AGGREGATES: f64 = 50.0;

/// Whether a mean over aggregates rests on at least [`MIN_AGGREGATES`]
/// aggregates: `mean_aggregates` per replica over `replicas` replicas.
pub fn well_measured(mean_aggregates: f64, replicas: u64) -> bool {
    mean_aggregates * replicas as f64 >= MIN_AGGREGATES
}

/// Samples in the running mean that locates a peak.
pub const SMOOTH: usize = 5;

/// Bootstrap resamples of the replicas for peak times.
pub const BOOTSTRAP: usize = 1000;

/// Largest relative change over the last decade of a "steady" value.
pub const STEADY: f64 = 0.05;

/// The fractal dimension of diffusion-limited aggregation in two
/// dimensions (Witten & Sander; Meakin), the paper's reference.
pub const D_DLA: f64 = 1.71;

/// The fractal dimension of diffusion-limited cluster-cluster aggregation
/// in two dimensions (Meakin; Kolb et al.), the lower end of "branched".
pub const D_CCA: f64 = 1.44;

/// How close to [`D_DLA`] "similar to DLA" is.
pub const D_DLA_TOLERANCE: f64 = 0.15;

/// The standard error below which a D_ens point counts as measured (for
/// "the initial stage").
pub const D_START_SE: f64 = 0.05;

/// The outcome of a check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The data satisfy the criterion.
    Holds,
    /// The data contradict it.
    Fails,
    /// The data cannot decide (too few replicas or clusters, a failed fit).
    Undetermined,
    /// Not a statement about the model (the paper's experimental
    /// comparisons).
    NotCheckable,
}

impl Verdict {
    /// The word in the report.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "fails",
            Verdict::Undetermined => "undetermined",
            Verdict::NotCheckable => "not checkable",
        }
    }

    fn of(ok: bool) -> Verdict {
        if ok { Verdict::Holds } else { Verdict::Fails }
    }

    /// All of several verdicts: fails if one fails, else undetermined if
    /// one is, else holds.
    fn all(vs: impl IntoIterator<Item = Verdict>) -> Verdict {
        vs.into_iter()
            .fold(Verdict::Holds, |acc, v| match (acc, v) {
                (Verdict::Fails, _) | (_, Verdict::Fails) => Verdict::Fails,
                (Verdict::Undetermined, _) | (_, Verdict::Undetermined) => Verdict::Undetermined,
                _ => Verdict::Holds,
            })
    }
}

/// One statement of the paper, checked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// A short id (`4b-density-order`).
    pub id: String,
    /// Where the paper says it (`Fig. 4b`).
    pub figure: String,
    /// What the paper says, paraphrased, with its numbers.
    pub statement: String,
    /// What was measured.
    pub measured: String,
    /// The criterion of the verdict.
    pub criterion: String,
    /// The verdict.
    pub verdict: Verdict,
}

fn claim(
    id: &str,
    figure: &str,
    statement: &str,
    criterion: &str,
    (measured, verdict): (String, Verdict),
) -> Claim {
    Claim {
        id: id.to_owned(),
        figure: figure.to_owned(),
        statement: statement.to_owned(),
        measured,
        criterion: criterion.to_owned(),
        verdict,
    }
}

/// `mean ± se` with `digits` significant digits of the mean.
pub fn pm(mean: f64, se: f64) -> String {
    if !mean.is_finite() {
        return "n/a".to_owned();
    }
    let digits = if mean == 0.0 {
        1
    } else {
        (3 - mean.abs().log10().floor() as i32).clamp(0, 6) as usize
    };
    if se.is_finite() {
        format!("{mean:.digits$} ± {se:.digits$}")
    } else {
        format!("{mean:.digits$}")
    }
}

fn summary(xs: &[f64]) -> Option<Summary> {
    let finite: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    Summary::of(&finite).ok()
}

fn pm_of(xs: &[f64]) -> String {
    summary(xs).map_or("n/a".to_owned(), |s| pm(s.mean, s.se))
}

/// One-sided p of "mean(a) > mean(b)" (Welch); `None` with fewer than two
/// finite values on a side.
fn p_greater(a: &[f64], b: &[f64]) -> Option<f64> {
    let w = welch(&summary(a)?, &summary(b)?);
    Some(if w.z > 0.0 {
        w.p_value / 2.0
    } else {
        1.0 - w.p_value / 2.0
    })
}

/// The p-value as the report writes it.
fn p_text(p: f64) -> String {
    if p < 1e-4 {
        format!("p = {p:.1e}")
    } else {
        format!("p = {p:.4}")
    }
}

/// Checks that the groups' means decrease along the list (each adjacent
/// pair at p < ALPHA); returns the text and the verdict.
fn decreasing(groups: &[(String, Vec<f64>)]) -> (String, Verdict) {
    let mut parts: Vec<String> = groups
        .iter()
        .map(|(l, v)| format!("{l}: {}", pm_of(v)))
        .collect();
    let mut verdicts = Vec::new();
    for w in groups.windows(2) {
        match p_greater(&w[0].1, &w[1].1) {
            Some(p) => {
                parts.push(format!("{} > {}: {}", w[0].0, w[1].0, p_text(p)));
                verdicts.push(Verdict::of(p < ALPHA));
            }
            None => verdicts.push(Verdict::Undetermined),
        }
    }
    (parts.join("; "), Verdict::all(verdicts))
}

/// A curve `(t, value, standard error)`.
pub type Curve = Vec<(f64, f64, f64)>;

/// The mean curve of `c` over replicas, with standard errors, at every
/// sample time where it is [`well_measured`]: `(t, mean, se)`.
pub fn masked_curve(e: &Ensemble, c: Column) -> Vec<(f64, f64, f64)> {
    let aggregates = e.moments(Column::Aggregates);
    e.t()
        .iter()
        .zip(e.moments(c))
        .zip(aggregates)
        .filter(|((_, m), a)| well_measured(a.mean, e.spec.replicas) && m.mean.is_finite())
        .map(|((&t, m), _)| (t, m.mean, m.se))
        .collect()
}

/// The running mean over [`SMOOTH`] consecutive points, centred.
fn smoothed(v: &[f64]) -> Vec<f64> {
    let h = SMOOTH / 2;
    (0..v.len())
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(h), (i + h + 1).min(v.len()));
            v[lo..hi].iter().sum::<f64>() / (hi - lo) as f64
        })
        .collect()
}

/// The peak of a curve and how long it takes to relax: the time of the
/// maximum of the smoothed mean, and the time from there until the
/// smoothed mean first falls halfway from its peak to its last value (NaN
/// if it never does).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakShape {
    /// Time of the peak, sweeps.
    pub peak: f64,
    /// Half-relaxation time after the peak, sweeps.
    pub relax: f64,
}

/// The [`PeakShape`] of the mean of `c` over the replicas `chosen`
/// (indices, repeats allowed) at the masked sample indices `mask`.
fn peak_shape(e: &Ensemble, c: Column, chosen: &[usize], mask: &[usize]) -> PeakShape {
    let means: Vec<f64> = mask
        .iter()
        .map(|&i| {
            let vals: Vec<f64> = chosen
                .iter()
                .map(|&k| e.replicas[k].get(c)[i])
                .filter(|v| v.is_finite())
                .collect();
            vals.iter().sum::<f64>() / vals.len().max(1) as f64
        })
        .collect();
    let s = smoothed(&means);
    let Some(top) = (0..s.len()).max_by(|&a, &b| s[a].total_cmp(&s[b])) else {
        return PeakShape {
            peak: f64::NAN,
            relax: f64::NAN,
        };
    };
    let t = |k: usize| e.t()[mask[k]];
    let half = s[s.len() - 1] + 0.5 * (s[top] - s[s.len() - 1]);
    let relax = (top..s.len())
        .find(|&k| s[k] <= half && k > top)
        .map_or(f64::NAN, |k| t(k) - t(top));
    PeakShape {
        peak: t(top),
        relax,
    }
}

/// The sample indices of [`masked_curve`].
fn mask_of(e: &Ensemble) -> Vec<usize> {
    let aggregates = e.moments(Column::Aggregates);
    (0..e.t().len())
        .filter(|&i| well_measured(aggregates[i].mean, e.spec.replicas))
        .collect()
}

/// The [`PeakShape`] of `c`, and that of [`BOOTSTRAP`] resamples of the
/// replicas (fixed `seed`).
pub fn peak_shapes(e: &Ensemble, c: Column, seed: u64) -> (PeakShape, Vec<PeakShape>) {
    let mask = mask_of(e);
    let r = e.replicas.len();
    let all: Vec<usize> = (0..r).collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let resampled = (0..BOOTSTRAP)
        .map(|_| {
            let chosen: Vec<usize> = (0..r).map(|_| rng.random_range(0..r)).collect();
            peak_shape(e, c, &chosen, &mask)
        })
        .collect();
    (peak_shape(e, c, &all, &mask), resampled)
}

/// The 2.5 % and 97.5 % quantiles.
fn interval(v: &[f64]) -> (f64, f64) {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let q = |p: f64| s[((s.len() - 1) as f64 * p).round() as usize];
    (q(0.025), q(0.975))
}

/// The time at which N first falls to `n0 / 2` in one replica (log-linear
/// between samples; NaN if it never does).
fn t_half(times: &[f64], n: &[f64], n0: f64) -> f64 {
    let target = n0 / 2.0;
    for i in 1..n.len() {
        if n[i] <= target {
            let (t0, t1, a, b) = (times[i - 1], times[i], n[i - 1], n[i]);
            let f = if a > b {
                ((a - target) / (a - b)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            return if t0 > 0.0 {
                (t0.ln() + f * (t1.ln() - t0.ln())).exp()
            } else {
                t0 + f * (t1 - t0)
            };
        }
    }
    f64::NAN
}

/// Per-replica times to N0/2 (N0 the cells deposited).
pub fn t_halves(e: &Ensemble) -> Vec<f64> {
    let n0 = e.spec.params.n0 as f64;
    e.replicas
        .iter()
        .map(|r| t_half(&r.t, r.get(Column::Clusters), n0))
        .collect()
}

/// The relative change of the mean of `c` over the last decade of `e`:
/// `(m(t_end) - m(t_end / 10)) / m(t_end)`.
fn last_decade_change(e: &Ensemble, c: Column) -> f64 {
    let end = *e.t().last().expect("samples");
    let a = Summary::of(&e.at(c, end / 10.0)).map_or(f64::NAN, |s| s.mean);
    let b = Summary::of(&e.at(c, end)).map_or(f64::NAN, |s| s.mean);
    (b - a) / b
}

/// The label of an ensemble by its density or beta.
fn rho(e: &Ensemble) -> String {
    format!("ρ = {}", e.spec.params.density())
}

fn beta(e: &Ensemble) -> String {
    format!("β = {}", e.spec.params.beta)
}

/// Non-monotonic: the smoothed peak of the masked mean exceeds its first
/// and its last value by more than 3 combined standard errors.
fn peaked(e: &Ensemble, c: Column) -> (String, Verdict) {
    let curve = masked_curve(e, c);
    if curve.len() < SMOOTH + 2 {
        return (
            "too few well-measured samples".to_owned(),
            Verdict::Undetermined,
        );
    }
    let means: Vec<f64> = curve.iter().map(|p| p.1).collect();
    let s = smoothed(&means);
    let i = (0..s.len())
        .max_by(|&a, &b| s[a].total_cmp(&s[b]))
        .expect("non-empty");
    let (first, peak, last) = (curve[0], curve[i], curve[curve.len() - 1]);
    let z =
        |a: (f64, f64, f64), b: (f64, f64, f64)| (a.1 - b.1) / (a.2.powi(2) + b.2.powi(2)).sqrt();
    let ok = z(peak, first) > 3.0 && z(peak, last) > 3.0;
    (
        format!(
            "{}: {} at t = {} → peak {} at t = {} → {} at t = {}",
            match c {
                Column::AreaPerimeter => "A_P",
                _ => c.name(),
            },
            pm(first.1, first.2),
            first.0,
            pm(peak.1, peak.2),
            peak.0,
            pm(last.1, last.2),
            last.0
        ),
        Verdict::of(ok),
    )
}

/// The biggest significant decrease of a curve `(t, value, se)`: the
/// largest `(v(t1) - v(t2)) / se` over t1 < t2, and where.
fn largest_drop(curve: &[(f64, f64, f64)]) -> Option<(f64, f64, f64, f64, f64)> {
    let mut best: Option<(f64, f64, f64, f64, f64)> = None;
    for (i, a) in curve.iter().enumerate() {
        for b in &curve[i + 1..] {
            let z = (a.1 - b.1) / (a.2.powi(2) + b.2.powi(2)).sqrt();
            if z.is_finite() && best.is_none_or(|x| z > x.0) {
                best = Some((z, a.0, a.1, b.0, b.1));
            }
        }
    }
    best
}

/// "Increases slowly" of a D curve: no decrease larger than 3 standard
/// errors anywhere.
fn never_decreases(name: &str, curve: &[(f64, f64, f64)]) -> (String, Verdict) {
    match largest_drop(curve) {
        None => (format!("{name}: too few points"), Verdict::Undetermined),
        Some((z, t1, v1, t2, v2)) => (
            format!("{name}: largest drop {v1:.3} (t = {t1}) → {v2:.3} (t = {t2}), {z:.1} s.e."),
            Verdict::of(z < 3.0),
        ),
    }
}

/// The D_ens curve of an ensemble with the cuts of the D figure: the mean
/// over replicas whose fit used at least `min_clusters` clusters, at times
/// where at least half the replicas qualify.
pub fn d_ens_curve(e: &Ensemble, min_clusters: f64) -> Vec<(f64, f64, f64)> {
    let half = e.replicas.len().div_ceil(2).max(2);
    (0..e.t().len())
        .filter_map(|i| {
            let vals: Vec<f64> = e
                .replicas
                .iter()
                .filter(|r| r.get(Column::FractalDimensionClusters)[i] >= min_clusters)
                .map(|r| r.get(Column::FractalDimension)[i])
                .filter(|v| v.is_finite())
                .collect();
            (vals.len() >= half).then(|| {
                let s = Summary::of(&vals).expect("two values at least");
                (e.t()[i], s.mean, s.se)
            })
        })
        .collect()
}

/// Fewest clusters behind a replica's D_ens in the report's D curves (a
/// slope through a handful of the first aggregates can be anything).
pub const D_MIN_CLUSTERS: f64 = 20.0;

/// Every claim, in the order of the paper.
pub fn claims(a: &Analysis) -> Vec<Claim> {
    let e = |name: &str| a.ensemble(name);
    let mut out = Vec::new();

    // Fig. 2 and the text on n_c.
    let diff = e("diffusion-nc10");
    let b05 = e("beta-0.05");
    let t2 = *diff.t().last().expect("samples");
    let d_end = d_ens_curve(diff, D_MIN_CLUSTERS).last().copied();
    let cnr0 = diff.last(Column::BondsNormalized);
    let cnr_b = b05.at(Column::BondsNormalized, t2);
    out.push(claim(
        "2-branched",
        "Fig. 2",
        "With diffusion alone (no rolling), the aggregates at T = 5000 are irregular and branched, as in diffusion-limited aggregation.",
        &format!(
            "D_ens at the end between {:.2} and {:.2} (2D cluster–cluster aggregation {D_CCA} and DLA {D_DLA}, ± 0.1), and C_nr below that of the β = 0.05 run at the same time (Welch, one-sided p < {ALPHA})",
            D_CCA - 0.1,
            D_DLA + 0.1
        ),
        match (d_end, p_greater(&cnr_b, &cnr0)) {
            (Some((t, d, se)), Some(p)) => (
                format!(
                    "D_ens({t}) = {}; C_nr = {} vs {} at β = 0.05 ({})",
                    pm(d, se),
                    pm_of(&cnr0),
                    pm_of(&cnr_b),
                    p_text(p)
                ),
                Verdict::of((D_CCA - 0.1..=D_DLA + 0.1).contains(&d) && p < ALPHA),
            ),
            _ => ("D_ens or C_nr undefined".to_owned(), Verdict::Undetermined),
        },
    ));
    let ncs: Vec<&Ensemble> = ["diffusion-nc30", "diffusion-nc20", "diffusion-nc10"]
        .iter()
        .map(|n| e(n))
        .collect();
    let by_nc = |c: Column| -> Vec<(String, Vec<f64>)> {
        ncs.iter()
            .map(|x| (format!("n_c = {}", x.spec.params.n_c), x.last(c)))
            .collect()
    };
    out.push(claim(
        "2-nc-size",
        "Sec. 3.1 (text)",
        "With n_c = 20 and 30 (instead of 10) the aggregates become bigger.",
        &format!("mean aggregate size at the end (T = {t2}) decreases from n_c = 30 to 20 to 10 (each step one-sided p < {ALPHA})"),
        decreasing(&by_nc(Column::Size)),
    ));
    let nc_cnr: Vec<(String, Vec<f64>)> =
        by_nc(Column::BondsNormalized).into_iter().rev().collect();
    out.push(claim(
        "2-nc-branched",
        "Sec. 3.1 (text)",
        "... and more branched, the qualitative nature staying the same.",
        &format!("C_nr at T = {t2} decreases from n_c = 10 to 20 to 30 (each step p < {ALPHA}), and N(t) reaches a steady value for every n_c (change < {}% over the last decade)", STEADY * 100.0),
        {
            let (text, v) = decreasing(&nc_cnr);
            let steady: Vec<(String, f64)> = ncs.iter().map(|x| (format!("n_c = {}", x.spec.params.n_c), last_decade_change(x, Column::Clusters))).collect();
            let ok = steady.iter().all(|(_, c)| c.abs() < STEADY);
            let s: Vec<String> = steady.iter().map(|(l, c)| format!("{l}: {:+.1}%", 100.0 * c)).collect();
            (format!("{text}; N change over the last decade: {}", s.join(", ")), Verdict::all([v, Verdict::of(ok)]))
        },
    ));

    // Fig. 3.
    let t3 = b05.spec.snapshots.last().copied().unwrap_or(4000) as f64;
    let cnr3 = b05.at(Column::BondsNormalized, t3);
    let dmr3 = b05.at(Column::DMr, t3);
    out.push(claim(
        "3-compact",
        "Fig. 3",
        "With rolling (β = 0.05, n_c = 10) the aggregates are compact after a long time, T = 4000.",
        &format!("C_nr at T = {t3} above that of diffusion alone at its end (p < {ALPHA}), and the mean mass-radius dimension D_mr ≥ 1.8"),
        match (p_greater(&cnr3, &cnr0), summary(&dmr3)) {
            (Some(p), Some(d)) => (
                format!("C_nr = {} vs {} without rolling ({}); D_mr = {}", pm_of(&cnr3), pm_of(&cnr0), p_text(p), pm(d.mean, d.se)),
                Verdict::of(p < ALPHA && d.mean >= 1.8),
            ),
            _ => ("undefined".to_owned(), Verdict::Undetermined),
        },
    ));
    out.push(engines_claim(a));

    // Fig. 4.
    let d500 = e("density-500");
    let t_dens = d500.t().last().copied().unwrap_or(f64::NAN);
    for (suffix, dep) in [("", "uniform"), ("-nt", "non-touching")] {
        let name = format!("density-500{suffix}");
        let (text, v) = match a.fit(&name).report.as_ref() {
            Some(r) => (
                format!(
                    "N(0) = {:.1}; K = {:.3e} ± {:.1e} on t in [0, {}] (until N ≤ N(0)/4), rms {:.3} in ln N",
                    r.k.n0, r.k.k, r.k.k_se, r.k.data.window.1, r.k.data.rms_log_residual
                ),
                Verdict::of(r.k.data.rms_log_residual <= 0.05),
            ),
            None => ("K fit failed".to_owned(), Verdict::Undetermined),
        };
        out.push(claim(
            &format!("4a-eq3{suffix}"),
            "Fig. 4a",
            &format!("Eq. 3, dN/dt = −K N (N − 1), agrees quite well with the simulated N(t) (ρ = 0.0125, β = 0.05; {dep} deposition), with one fitted parameter K."),
            "rms of ln N_Eq.3 − ln N ≤ 0.05 inside the fit window (from t = 0 until N ≤ N(0)/4)",
            (text, v),
        ));
    }
    out.push(claim(
        "4a-steady",
        "Fig. 4a",
        "Since aggregates stop moving at n_c, the number of clusters eventually reaches a steady value.",
        &format!("mean N changes by less than {}% over the last decade (to t = {}); Eq. 3 cannot level off, and its value at the end is reported beside the plateau model's", STEADY * 100.0, d500.t().last().copied().unwrap_or(f64::NAN)),
        {
            let c = last_decade_change(d500, Column::Clusters);
            let end = *d500.t().last().expect("samples");
            let n_end = pm_of(&d500.last(Column::Clusters));
            let extra = a.fit("density-500").report.as_ref().map_or(String::new(), |r| {
                let plateau = r.plateau.fitted().map_or("n/a".to_owned(), |p| pm(p.n_inf, p.n_inf_se));
                format!("; Eq. 3 at t = {end}: {:.1}; plateau model N_inf = {plateau}", r.k.n_at(end))
            });
            (format!("N(t_end) = {n_end}, change over the last decade {:+.1}%{extra}", 100.0 * c), Verdict::of(c.abs() < STEADY))
        },
    ));
    for (suffix, dep) in [("", "uniform"), ("-nt", "non-touching")] {
        let list: Vec<&Ensemble> = ["density-500", "density-1000", "density-2000"]
            .iter()
            .map(|n| e(&format!("{n}{suffix}")))
            .collect();
        let groups: Vec<(String, Vec<f64>)> = list.iter().map(|x| (rho(x), t_halves(x))).collect();
        out.push(claim(
            &format!("4b-density-order{suffix}"),
            "Fig. 4b",
            &format!("For higher density the number of clusters decreases faster (ρ = 0.0125, 0.025, 0.05; {dep} deposition)."),
            &format!("time for N to fall to N0/2 decreases from ρ = 0.0125 to 0.025 to 0.05 (each step p < {ALPHA})"),
            decreasing(&groups),
        ));
    }
    out.push(deposition_claim(a, ""));
    out.push(deposition_claim(a, "-nt"));

    // Fig. 5a.
    let dens: Vec<&Ensemble> = ["density-500", "density-1000", "density-2000"]
        .iter()
        .map(|n| e(n))
        .collect();
    out.push(claim(
        "5a-nonmonotonic",
        "Fig. 5a",
        "The aggregate area first grows fast by collisions, then decreases by compaction to a steady value (every density).",
        &format!("for each density, the smoothed peak of mean A_P exceeds its first and last well-measured values by > 3 s.e., and A_P changes by < {}% over the last decade", STEADY * 100.0),
        {
            let parts: Vec<(String, Verdict)> = dens
                .iter()
                .map(|x| {
                    let (t, v) = peaked(x, Column::AreaPerimeter);
                    let c = last_decade_change(x, Column::AreaPerimeter);
                    (format!("{}: {t}, last decade {:+.1}%", rho(x), 100.0 * c), Verdict::all([v, Verdict::of(c.abs() < STEADY)]))
                })
                .collect();
            join(parts)
        },
    ));
    out.push(claim(
        "5a-density-size",
        "Sec. 3.2 (text)",
        "For higher densities the aggregates get bigger.",
        &format!("mean aggregate size at the end (t = {t_dens}) decreases from ρ = 0.05 to 0.025 to 0.0125 (each step p < {ALPHA})"),
        decreasing(&dens.iter().rev().map(|x| (rho(x), x.last(Column::Size))).collect::<Vec<_>>()),
    ));
    out.push(order_claim(
        (
            "5a-density-slower",
            "Sec. 3.2 (text)",
            "Larger aggregates take longer to rearrange: compaction is slower at higher density.",
        ),
        &dens,
        rho,
        Feature::Relax,
        10,
    ));
    let big = e("density-10000");
    let d2000 = e("density-2000");
    out.push(claim(
        "text-n0-10000",
        "Sec. 3.2 (text)",
        "N0 = 10000 on L = 200 (ρ = 0.25): growth is faster and the aggregates bigger than at N0 = 2000.",
        &format!("time to N0/2 shorter and mean aggregate size at the end (t = {t_dens}) larger than at N0 = 2000 (each p < {ALPHA}); aggregates that wrap around the torus are counted"),
        {
            let p1 = p_greater(&t_halves(d2000), &t_halves(big));
            let p2 = p_greater(&big.last(Column::Size), &d2000.last(Column::Size));
            let spanning = pm_of(&big.last(Column::Spanning));
            let n0_ratio: Vec<f64> = big.at(Column::Clusters, 0.0).iter().map(|v| v / big.spec.params.n0 as f64).collect();
            match (p1, p2) {
                (Some(p1), Some(p2)) => (
                    format!(
                        "t(N0/2) = {} vs {} ({}; at ρ = 0.25 touching cells make N(0)/N0 = {}); size = {} vs {} ({}); spanning aggregates at the end: {spanning}",
                        pm_of(&t_halves(big)),
                        pm_of(&t_halves(d2000)),
                        p_text(p1),
                        pm_of(&n0_ratio),
                        pm_of(&big.last(Column::Size)),
                        pm_of(&d2000.last(Column::Size)),
                        p_text(p2)
                    ),
                    Verdict::of(p1 < ALPHA && p2 < ALPHA),
                ),
                _ => ("undefined".to_owned(), Verdict::Undetermined),
            }
        },
    ));

    // Fig. 5b.
    let betas: Vec<&Ensemble> = ["beta-0.0005", "beta-0.005", "beta-0.05"]
        .iter()
        .map(|n| e(n))
        .collect();
    out.push(claim(
        "5b-nonmonotonic",
        "Fig. 5b",
        "For every β (0.0005, 0.005, 0.05) the area peaks, then compacts to a steady value.",
        &format!(
            "as for Fig. 5a, over the long runs (to t = {})",
            betas
                .iter()
                .map(|x| x.spec.params.t_max.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        {
            let parts: Vec<(String, Verdict)> = betas
                .iter()
                .map(|x| {
                    let (t, v) = peaked(x, Column::AreaPerimeter);
                    let c = last_decade_change(x, Column::AreaPerimeter);
                    (
                        format!("{}: {t}, last decade {:+.1}%", beta(x), 100.0 * c),
                        Verdict::all([v, Verdict::of(c.abs() < STEADY)]),
                    )
                })
                .collect();
            join(parts)
        },
    ));
    let fast_first: Vec<&Ensemble> = betas.iter().rev().copied().collect();
    out.push(order_claim(
        (
            "5b-peak-order",
            "Fig. 5b",
            "For low β, sparse branched structures last longer: the area peaks later.",
        ),
        &fast_first,
        beta,
        Feature::Peak,
        20,
    ));
    out.push(order_claim(
        (
            "5b-relax-order",
            "Fig. 5b",
            "Increasing β increases the rate of coalescence: the aggregates compact faster.",
        ),
        &fast_first,
        beta,
        Feature::Relax,
        25,
    ));
    out.push(relaxation_slope(&betas));
    out.extend(tau_claims(a));
    out.push(claim(
        "5b-same-final",
        "Fig. 5b",
        "Every β finally reaches the most compact structure, of area A_final.",
        &format!("A_P at the end of the long runs agrees between β (largest relative difference < {}%, or no pair differs at p < {ALPHA}, two-sided)", STEADY * 100.0),
        {
            let vals: Vec<(String, Vec<f64>)> = betas.iter().map(|x| (format!("{} (t = {})", beta(x), x.t().last().unwrap_or(&f64::NAN)), x.last(Column::AreaPerimeter))).collect();
            let means: Vec<f64> = vals.iter().filter_map(|(_, v)| summary(v).map(|s| s.mean)).collect();
            if means.len() < vals.len() {
                ("undefined".to_owned(), Verdict::Undetermined)
            } else {
                let hi = means.iter().copied().fold(f64::MIN, f64::max);
                let lo = means.iter().copied().fold(f64::MAX, f64::min);
                let rel = (hi - lo) / lo;
                let mut min_p = 1.0f64;
                for i in 0..vals.len() {
                    for j in i + 1..vals.len() {
                        if let Some(p) = p_greater(&vals[i].1, &vals[j].1) {
                            min_p = min_p.min(2.0 * p.min(1.0 - p));
                        }
                    }
                }
                let parts: Vec<String> = vals.iter().map(|(l, v)| format!("{l}: {}", pm_of(v))).collect();
                (
                    format!("{}; largest difference {:.1}%, smallest pairwise {}", parts.join("; "), 100.0 * rel, p_text(min_p)),
                    Verdict::of(rel < STEADY || min_p >= ALPHA),
                )
            }
        },
    ));
    out.push(claim(
        "two-time-scales",
        "Sec. 1, 4",
        "Two time scales: a fast one of diffusion and a much slower one of compaction.",
        "tau_c (joint fit, simulated N) exceeds the diffusion time 1/(K N0) of the Eq. 3 fit by more than a factor 10 for every β",
        {
            let k = a.fit("beta-0.05").report.as_ref().map(|r| 1.0 / (r.k.k * r.k.n0));
            match (k, a.beta.methods.get(1)) {
                (Some(t_diff), Some(Ok(j))) => {
                    let ratios: Vec<String> = j.beta.iter().zip(&j.tau_c).map(|(b, t)| format!("β = {b}: {:.0}×", t / t_diff)).collect();
                    (
                        format!("1/(K N0) = {t_diff:.1} sweeps; tau_c / (1/(K N0)): {}", ratios.join(", ")),
                        Verdict::of(j.tau_c.iter().all(|t| t / t_diff > 10.0)),
                    )
                }
                _ => ("a fit failed".to_owned(), Verdict::Undetermined),
            }
        },
    ));

    // Fig. 6.
    out.push(claim(
        "6a-increase",
        "Fig. 6a",
        "The compactness C_r (bonds per aggregate) increases with time: fast by joining, then slowly by rearrangement.",
        &format!("for each density, C_r at the end (t = {t_dens}) above its value at t = 100 (p < {ALPHA})"),
        join(
            dens.iter()
                .map(|x| {
                    let (late, early) = (x.last(Column::Bonds), x.at(Column::Bonds, 100.0));
                    match p_greater(&late, &early) {
                        Some(p) => (format!("{}: {} → {} ({})", rho(x), pm_of(&early), pm_of(&late), p_text(p)), Verdict::of(p < ALPHA)),
                        None => (format!("{}: undefined", rho(x)), Verdict::Undetermined),
                    }
                })
                .collect(),
        ),
    ));
    out.push(claim(
        "6a-density",
        "Fig. 6a",
        "As density increases the aggregates hold more cells, so C_r is higher.",
        &format!("C_r at the end (t = {t_dens}) decreases from ρ = 0.05 to 0.025 to 0.0125 (each step p < {ALPHA})"),
        decreasing(&dens.iter().rev().map(|x| (rho(x), x.last(Column::Bonds))).collect::<Vec<_>>()),
    ));
    out.push(claim(
        "6a-collapse",
        "Fig. 6a (inset)",
        "C_nr, normalised by the cluster size, collapses onto one curve for all densities.",
        "at every sample time from t = 100 on, the spread (max − min) of mean C_nr across densities is below 10 % of its mean",
        {
            let curves: Vec<Vec<(f64, f64, f64)>> = dens.iter().map(|x| masked_curve(x, Column::BondsNormalized)).collect();
            let mut worst: Option<(f64, f64)> = None;
            for &(t, _, _) in &curves[0] {
                if t < 100.0 {
                    continue;
                }
                let vals: Option<Vec<f64>> = curves.iter().map(|c| c.iter().find(|p| p.0 == t).map(|p| p.1)).collect();
                if let Some(v) = vals {
                    let hi = v.iter().copied().fold(f64::MIN, f64::max);
                    let lo = v.iter().copied().fold(f64::MAX, f64::min);
                    let spread = (hi - lo) / (v.iter().sum::<f64>() / v.len() as f64);
                    if worst.is_none_or(|w| spread > w.1) {
                        worst = Some((t, spread));
                    }
                }
            }
            match worst {
                Some((t, s)) => (format!("largest spread {:.1}% (at t = {t})", 100.0 * s), Verdict::of(s < 0.10)),
                None => ("no common times".to_owned(), Verdict::Undetermined),
            }
        },
    ));
    for (tag, t) in [("t1e3", 1000), ("t1e4", 10000)] {
        let t = a.plan.size.time(t) as f64;
        out.push(claim(
            &format!("6b-beta-{tag}"),
            "Fig. 6b",
            "The compactness depends on the rolling coefficient: higher β, more compact aggregates.",
            &format!("C_nr at t = {t} decreases from β = 0.05 to 0.005 to 0.0005 (each step p < {ALPHA})"),
            decreasing(&fast_first.iter().map(|x| (beta(x), x.at(Column::BondsNormalized, t))).collect::<Vec<_>>()),
        ));
    }

    // Fig. 7.
    out.extend(dimension_claims(a, &fast_first));

    out.push(claim(
        "supplement-experiments",
        "Supplement",
        "N(t), the area and the aggregates agree with the experiments of Douezan & Brochard-Wyart (supplementary figures).",
        "a comparison with experimental data, not a property of the model",
        ("not checked: the experimental data are not part of the paper's text".to_owned(), Verdict::NotCheckable),
    ));
    out
}

/// Joins parts `(text, verdict)` into one row.
fn join(parts: Vec<(String, Verdict)>) -> (String, Verdict) {
    let text = parts
        .iter()
        .map(|(t, _)| t.as_str())
        .collect::<Vec<_>>()
        .join("; ");
    (text, Verdict::all(parts.into_iter().map(|(_, v)| v)))
}

/// Which feature of the A_P curve an ordering claim compares.
#[derive(Clone, Copy)]
enum Feature {
    /// The peak time.
    Peak,
    /// The half-relaxation time after the peak.
    Relax,
}

impl Feature {
    fn of(self, s: &PeakShape) -> f64 {
        match self {
            Feature::Peak => s.peak,
            Feature::Relax => s.relax,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Feature::Peak => "t_peak",
            Feature::Relax => "t_relax",
        }
    }
}

/// A feature of the A_P curves increasing along `list`, by bootstrap.
fn order_claim(
    (id, figure, statement): (&str, &str, &str),
    list: &[&Ensemble],
    label: fn(&Ensemble) -> String,
    feature: Feature,
    seed: u64,
) -> Claim {
    let shapes: Vec<(f64, Vec<f64>)> = list
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let (s, boot) = peak_shapes(x, Column::AreaPerimeter, seed + i as u64);
            (feature.of(&s), boot.iter().map(|b| feature.of(b)).collect())
        })
        .collect();
    let mut parts: Vec<String> = list
        .iter()
        .zip(&shapes)
        .map(|(x, (t, boot))| {
            let (lo, hi) = interval(boot);
            format!("{}: {} = {t} (95% {lo}–{hi})", label(x), feature.name())
        })
        .collect();
    let mut verdicts = Vec::new();
    for w in shapes.windows(2) {
        let later =
            w[0].1.iter().zip(&w[1].1).filter(|(a, b)| b > a).count() as f64 / BOOTSTRAP as f64;
        parts.push(format!("ordered in {:.1}% of resamples", 100.0 * later));
        verdicts.push(if w[0].0.is_nan() || w[1].0.is_nan() {
            Verdict::Undetermined
        } else {
            Verdict::of(later >= 1.0 - ALPHA)
        });
    }
    let what = match feature {
        Feature::Peak => "the peak time of mean A_P (running mean over 5 samples)",
        Feature::Relax => {
            "the half-relaxation time of mean A_P (from its peak until it has fallen halfway to its last value)"
        }
    };
    claim(
        id,
        figure,
        statement,
        &format!(
            "{what} increases along the list in ≥ {}% of {BOOTSTRAP} bootstrap resamples of the replicas, for each adjacent pair",
            100.0 * (1.0 - ALPHA)
        ),
        (parts.join("; "), Verdict::all(verdicts)),
    )
}

/// The slope of ln t_relax against ln beta, errors from the bootstrap.
fn relaxation_slope(betas: &[&Ensemble]) -> Claim {
    let mut x = Vec::new();
    let mut y = Vec::new();
    let mut se = Vec::new();
    let mut parts = Vec::new();
    for (i, e) in betas.iter().enumerate() {
        let (s, boot) = peak_shapes(e, Column::AreaPerimeter, 30 + i as u64);
        let finite: Vec<f64> = boot
            .iter()
            .map(|b| b.relax)
            .filter(|v| v.is_finite())
            .collect();
        let sd = summary(&finite).map_or(f64::NAN, |s| s.var.sqrt());
        parts.push(format!(
            "β = {}: t_relax = {} ± {sd:.0}",
            e.spec.params.beta, s.relax
        ));
        x.push(e.spec.params.beta);
        y.push(s.relax);
        se.push(sd);
    }
    let (text, v) = match crate::analysis::joint::log_slope(&x, &y, &se) {
        Some(s) => {
            let err = if s.slope_se_scaled.is_finite() {
                s.slope_se_scaled
            } else {
                s.slope_se
            };
            (
                format!(
                    "d ln t_relax / d ln β = {:.3} ± {:.3}; {}",
                    s.slope,
                    err,
                    parts.join(", ")
                ),
                Verdict::of((s.slope + 1.0).abs() <= 2.0 * err),
            )
        }
        None => (parts.join(", "), Verdict::Undetermined),
    };
    claim(
        "5b-beta-inverse-data",
        "Fig. 5b (our analysis)",
        "β plays the role of 1/tau_c: measured on the data, without Eq. 4.",
        "the slope of ln t_relax (half-relaxation time of mean A_P after its peak) against ln β is −1 within 2 standard errors (bootstrap errors of t_relax; scaled by √(χ²/dof) when that exceeds 1)",
        (text, v),
    )
}

/// Sweep engine beside kmc (Figs. 3 and 5b).
fn engines_claim(a: &Analysis) -> Claim {
    let mut parts = Vec::new();
    let mut verdicts = Vec::new();
    for b in ["0.05", "0.005", "0.0005"] {
        let (k, s) = (
            a.ensemble(&format!("beta-{b}")),
            a.ensemble(&format!("sweep-beta-{b}")),
        );
        let t_end = *s.t().last().expect("samples");
        for t in [100.0, t_end] {
            for c in [
                Column::Clusters,
                Column::AreaPerimeter,
                Column::BondsNormalized,
            ] {
                let (x, y) = (k.at(c, t), s.at(c, t));
                let p = p_greater(&x, &y).map(|p| 2.0 * p.min(1.0 - p));
                let (mx, my) = (summary(&x).map(|s| s.mean), summary(&y).map(|s| s.mean));
                match (p, mx, my) {
                    (Some(p), Some(mx), Some(my)) => {
                        let rel = (mx - my) / my;
                        // Bonferroni over the 18 tests.
                        let ok = p >= ALPHA / 18.0 || rel.abs() < 0.02;
                        if !ok {
                            parts.push(format!(
                                "β = {b}, {} at t = {t}: kmc {mx:.3} vs sweep {my:.3} ({})",
                                c.name(),
                                p_text(p)
                            ));
                        }
                        verdicts.push(Verdict::of(ok));
                    }
                    _ => verdicts.push(Verdict::Undetermined),
                }
            }
        }
    }
    let n = verdicts.len();
    let agree = verdicts.iter().filter(|v| **v == Verdict::Holds).count();
    let mut text = format!("{agree} of {n} comparisons agree");
    if !parts.is_empty() {
        text.push_str(&format!("; differ: {}", parts.join("; ")));
    }
    claim(
        "3-5b-engines",
        "Figs. 3, 5b",
        "(Our check, not the paper's.) The paper's sweep algorithm and the event-driven engine give the same Figs. 3 and 5b.",
        &format!(
            "for β = 0.05, 0.005, 0.0005 and N, A_P, C_nr at t = 100 and at the end of the sweep runs: two-sided Welch p ≥ {ALPHA}/18 (Bonferroni over the 18 tests) or a relative difference below 2 %"
        ),
        (text, Verdict::all(verdicts)),
    )
}

/// N(0) against N0 for one deposition.
fn deposition_claim(a: &Analysis, suffix: &str) -> Claim {
    let list: Vec<&Ensemble> = ["density-500", "density-1000", "density-2000"]
        .iter()
        .map(|n| a.ensemble(&format!("{n}{suffix}")))
        .collect();
    let dep = super::plan::deposition_name(list[0].spec.params.deposition);
    let parts: Vec<(String, Verdict)> = list
        .iter()
        .map(|x| {
            let n0 = x.spec.params.n0 as f64;
            let ratio: Vec<f64> = x.at(Column::Clusters, 0.0).iter().map(|v| v / n0).collect();
            let m = summary(&ratio).map_or(f64::NAN, |s| s.mean);
            (
                format!("{}: N(0)/N0 = {}", rho(x), pm_of(&ratio)),
                Verdict::of((m - 1.0).abs() < 0.005),
            )
        })
        .collect();
    claim(
        &format!("n0-{dep}"),
        "Sec. 2 (step i)",
        &format!("Initially N(t) = N0: every cell is its own cluster ({dep} deposition)."),
        "mean N(0)/N0 within 0.5 % of 1 at every density",
        join(parts),
    )
}

/// tau_c against beta: ordered, and slope -1.
fn tau_claims(a: &Analysis) -> Vec<Claim> {
    let mut out = Vec::new();
    let methods = &a.beta.methods;
    let describe = |m: &super::fits::AcrossBeta| -> String {
        let rows: Vec<String> = m
            .beta
            .iter()
            .zip(m.tau_c.iter().zip(&m.tau_c_se))
            .map(|(b, (t, s))| format!("β = {b}: tau_c = {}", pm(*t, *s)))
            .collect();
        rows.join(", ")
    };
    let ordered = |m: &super::fits::AcrossBeta| -> Verdict {
        // beta increasing: tau_c must decrease, each step z > 2.33 (p < 0.01).
        let steps: Vec<Verdict> = m
            .tau_c
            .windows(2)
            .zip(m.tau_c_se.windows(2))
            .map(|(t, s)| {
                let z = (t[0] - t[1]) / (s[0].powi(2) + s[1].powi(2)).sqrt();
                if z.is_nan() {
                    Verdict::Undetermined
                } else {
                    Verdict::of(z > 2.326)
                }
            })
            .collect();
        Verdict::all(steps)
    };
    match methods.get(1) {
        Some(Ok(j)) => {
            out.push(claim(
                "5b-tau-order",
                "Fig. 5b",
                "For low β reorganisation is slower: the coalescence time tau_c is higher.",
                "joint fit of Eq. 4 (simulated N(t), one rate constant): tau_c decreases with β, each step by more than 2.33 combined standard errors (one-sided p < 0.01)",
                (describe(j), ordered(j)),
            ));
        }
        Some(Err(e)) => out.push(claim(
            "5b-tau-order",
            "Fig. 5b",
            "For low β the coalescence time tau_c is higher.",
            "joint fit",
            (format!("joint fit failed: {e}"), Verdict::Undetermined),
        )),
        None => {}
    }
    for (i, m) in methods.iter().enumerate() {
        let (id, which) = match i {
            0 => ("5b-beta-inverse-per-beta", "fits per β (simulated N(t))"),
            1 => (
                "5b-beta-inverse",
                "the joint fit (simulated N(t), one rate constant)",
            ),
            _ => (
                "5b-beta-inverse-paper",
                "the paper's procedure (Eq. 3's N(t), K fixed)",
            ),
        };
        let text = match m {
            Ok(m) => match &m.slope {
                Some(s) => {
                    let se = if s.slope_se_scaled.is_finite() {
                        s.slope_se_scaled
                    } else {
                        s.slope_se
                    };
                    (
                        format!(
                            "d ln tau_c / d ln β = {:.3} ± {:.3} (χ²/dof = {:.1}); {}",
                            s.slope,
                            se,
                            s.chi2 / s.dof.max(1) as f64,
                            describe(m)
                        ),
                        Verdict::of((s.slope + 1.0).abs() <= 2.0 * se),
                    )
                }
                None => ("slope undefined".to_owned(), Verdict::Undetermined),
            },
            Err(e) => (format!("fit failed: {e}"), Verdict::Undetermined),
        };
        out.push(claim(
            id,
            "Fig. 5b",
            "β plays the role of 1/tau_c in Eq. 4.",
            &format!("the slope of ln tau_c against ln β, from {which}, is −1 within 2 standard errors (errors scaled by √(χ²/dof) when that exceeds 1)"),
            text,
        ));
    }
    for (i, m) in methods.iter().enumerate().skip(1) {
        let (id, which) = if i == 1 {
            (
                "5b-eq4-simulated-n",
                "Eq. 4 with the simulated N(t) and one fitted rate constant (the joint fit)",
            )
        } else {
            (
                "5b-eq4-paper",
                "Eq. 4 with Eq. 3's N(t) and K fixed (the paper's procedure)",
            )
        };
        let text = match m {
            Ok(m) => {
                let rows: Vec<String> = m
                    .beta
                    .iter()
                    .zip(&m.rms_log_residual)
                    .map(|(b, r)| format!("β = {b}: rms {r:.3}"))
                    .collect();
                (
                    rows.join(", "),
                    Verdict::of(m.rms_log_residual.iter().all(|r| *r <= 0.05)),
                )
            }
            Err(e) => (format!("fit failed: {e}"), Verdict::Undetermined),
        };
        out.push(claim(
            id,
            "Fig. 5b",
            "The solution of Eq. 4 (K constant, tau_c varied per β) describes the simulated area.",
            &format!("{which}: rms of ln A_model − ln A_P ≤ 0.05 for every β"),
            text,
        ));
    }
    out
}

/// The claims of Fig. 7.
fn dimension_claims(a: &Analysis, fast_first: &[&Ensemble]) -> Vec<Claim> {
    let mut out = Vec::new();
    let curves: Vec<(String, Curve)> = fast_first
        .iter()
        .map(|x| (beta(x), d_ens_curve(x, D_MIN_CLUSTERS)))
        .collect();
    out.push(claim(
        "7-dla-start",
        "Fig. 7",
        "At the initial stage the fractal dimension is similar to that of diffusion-limited aggregates.",
        &format!("the first D_ens point measured to ± {D_START_SE} (≥ {D_MIN_CLUSTERS} clusters per replica in at least half the replicas) lies within {D_DLA} ± {D_DLA_TOLERANCE}"),
        join(
            curves
                .iter()
                .map(|(l, c)| match c.iter().find(|p| p.2 <= D_START_SE) {
                    Some(&(t, d, se)) => (format!("{l}: D_ens({t}) = {}", pm(d, se)), Verdict::of((d - D_DLA).abs() <= D_DLA_TOLERANCE)),
                    None => (format!("{l}: no point"), Verdict::Undetermined),
                })
                .collect(),
        ),
    ));
    out.push(claim(
        "7-increase-ens",
        "Fig. 7",
        "D then slowly increases as cells relocate to favourable sites (D_ens, the slope across clusters).",
        "D_ens never decreases by more than 3 combined standard errors between two times",
        join(curves.iter().map(|(l, c)| never_decreases(l, c)).collect()),
    ));
    let dmr: Vec<(String, Curve)> = fast_first
        .iter()
        .map(|x| (beta(x), masked_curve(x, Column::DMr)))
        .collect();
    out.push(claim(
        "7-increase-mr",
        "Fig. 7",
        "... the same with D_mr, the mass-radius dimension of each aggregate (mean over aggregates).",
        "mean D_mr never decreases by more than 3 combined standard errors between two times",
        join(dmr.iter().map(|(l, c)| never_decreases(l, c)).collect()),
    ));
    let mut band_parts = Vec::new();
    for x in fast_first {
        if let Some(bands) = a.bands.get(&x.spec.name) {
            for (label, curve) in bands.iter().take(bands.len() - 1) {
                if curve.len() >= 3 {
                    let (t, v) = never_decreases(&format!("{}, {label}", beta(x)), curve);
                    band_parts.push((t, v));
                }
            }
        }
    }
    out.push(claim(
        "7-increase-bands",
        "Fig. 7 (our analysis)",
        "... within one band of sizes (clusters pooled over replicas), where the slope mixes fewer kinds of cluster.",
        &format!("D of every size band with ≥ {} pooled clusters at ≥ 3 times never decreases by more than 3 standard errors", super::dimension::MIN_POOLED),
        if band_parts.is_empty() { ("no band has enough clusters".to_owned(), Verdict::Undetermined) } else { join(band_parts) },
    ));
    out.push(claim(
        "7-two",
        "Fig. 7",
        "Eventually D approaches two, the most compact structure on a 2D surface.",
        "the last D_ens point of each long run lies within 0.1 of 2",
        join(
            curves
                .iter()
                .map(|(l, c)| match c.last() {
                    Some(&(t, d, se)) => (
                        format!("{l}: D_ens({t}) = {}", pm(d, se)),
                        Verdict::of((d - 2.0).abs() <= 0.1),
                    ),
                    None => (format!("{l}: no point"), Verdict::Undetermined),
                })
                .collect(),
        ),
    ));
    for (tag, t) in [("t1e3", 1000), ("t1e4", 10000)] {
        let t = a.plan.size.time(t) as f64;
        let groups: Vec<(String, Vec<f64>)> = fast_first
            .iter()
            .map(|x| {
                let i = x.t().partition_point(|&s| s <= t).saturating_sub(1);
                let vals = x
                    .replicas
                    .iter()
                    .map(|r| {
                        if r.get(Column::FractalDimensionClusters)[i] >= D_MIN_CLUSTERS {
                            r.get(Column::FractalDimension)[i]
                        } else {
                            f64::NAN
                        }
                    })
                    .collect();
                (beta(x), vals)
            })
            .collect();
        out.push(claim(
            &format!("7-beta-order-{tag}"),
            "Fig. 7",
            "With higher β the fractal dimension increases faster.",
            &format!("D_ens at t = {t} decreases from β = 0.05 to 0.005 to 0.0005 (each step p < {ALPHA}; replicas whose fit used < {D_MIN_CLUSTERS} clusters left out)"),
            decreasing(&groups),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers_compute_what_they_say() {
        assert_eq!(
            Verdict::all([Verdict::Holds, Verdict::Undetermined]),
            Verdict::Undetermined
        );
        assert_eq!(
            Verdict::all([Verdict::Undetermined, Verdict::Fails]),
            Verdict::Fails
        );
        assert_eq!(Verdict::all([]), Verdict::Holds);
        assert_eq!(pm(63.71, 1.234), "63.71 ± 1.23");
        assert_eq!(pm(f64::NAN, 1.0), "n/a");
        // t_half: N from 100 to 40 between t = 10 and t = 20 crosses 50 at
        // 5/6 of the way in log t.
        let t = t_half(&[0.0, 10.0, 20.0], &[100.0, 100.0, 40.0], 100.0);
        assert!(
            (t - (10f64.ln() + 5.0 / 6.0 * 2f64.ln()).exp()).abs() < 1e-9,
            "{t}"
        );
        assert!(t_half(&[0.0, 1.0], &[100.0, 90.0], 100.0).is_nan());
        assert_eq!(
            smoothed(&[0.0, 0.0, 5.0, 0.0, 0.0]),
            vec![5.0 / 3.0, 1.25, 1.0, 1.25, 5.0 / 3.0]
        );
        let (text, v) = decreasing(&[
            ("a".into(), vec![10.0, 11.0, 12.0]),
            ("b".into(), vec![1.0, 2.0, 1.5]),
        ]);
        assert_eq!(v, Verdict::Holds, "{text}");
        let (_, v) = decreasing(&[
            ("a".into(), vec![1.0, 2.0, 1.5]),
            ("b".into(), vec![10.0, 11.0, 12.0]),
        ]);
        assert_eq!(v, Verdict::Fails);
        let (_, v) = decreasing(&[("a".into(), vec![1.0]), ("b".into(), vec![0.0, 0.5])]);
        assert_eq!(v, Verdict::Undetermined);
        // A dip of 10 standard errors is found.
        let curve = [(1.0, 1.5, 0.01), (10.0, 1.4, 0.01), (100.0, 1.9, 0.01)];
        let (z, t1, _, t2, _) = largest_drop(&curve).unwrap();
        assert!((z - 0.1 / 2e-4f64.sqrt()).abs() < 1e-9, "{z}");
        assert_eq!((t1, t2), (1.0, 10.0));
        assert_eq!(never_decreases("x", &curve).1, Verdict::Fails);
        assert_eq!(
            interval(&(0..1001).map(f64::from).collect::<Vec<_>>()),
            (25.0, 975.0)
        );
    }
}
