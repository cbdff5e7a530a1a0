//! The tests of one comparison (a reference sweep ensemble against a
//! candidate kmc ensemble) and their Holm-Bonferroni family.
//!
//! Tests, each on per-replica values of two independent ensembles
//! ([`TestKind`]):
//! - `mean`: Welch's z of each observable of [`super::MEAN_OBSERVABLES`] at
//!   every sample time t >= `t_equal` of the [`Agreement`] (two-sided
//!   Student-t p-value; bounded comparisons leave out the cumulative counts
//!   [`super::CUMULATIVE`]);
//! - `distribution`: k = 2 Anderson-Darling (midrank, ties allowed) of each
//!   observable of [`super::DIST_OBSERVABLES`] (and of the event counts in
//!   slow-clock cases) at the distribution times >= `t_equal`; the two-sample
//!   Kolmogorov-Smirnov p-value is reported beside it but not counted;
//! - `size_distribution`: chi-square homogeneity of the pooled cluster-size
//!   distributions at the distribution times, sizes pooled left to right to
//!   expected counts >= 5. Clusters of one replica are not independent draws
//!   (their sizes sum to n0), so the statistic is divided by the Rao-Scott
//!   first-order design effect ([`stats::rao_scott_homogeneity`]);
//! - `event_mean`, `event_distribution`: Welch and Anderson-Darling of
//!   [`super::EVENT_OBSERVABLES`] at fixed numbers of accepted actions
//!   (moves + rolls), only at thresholds that every replica of both
//!   ensembles reached (so no replica is selected by its clock) and, in
//!   bounded comparisons, from the reference's mean count at `t_equal`;
//! - `bound` (bounded comparisons only): for each observable with a bound
//!   ([`super::BOUNDS`]) at every sample time from the bound's start (and
//!   `t_bound`), the one-sided
//!   test of H0: |m_c - m_r| <= bound (|m_c| + |m_r|)/2, with
//!   z = (|m_c - m_r| - bound (|m_c| + |m_r|)/2) / se and p = P(Z >= z)
//!   (normal; se from both standard errors).
//!
//! Effect size: every test reports the relative difference of means
//! (m_c - m_r) / ((|m_c| + |m_r|)/2) (candidate minus reference), and the
//! ratio of standard deviations where distributions are compared. All
//! p-values of a comparison form one Holm family at the level given; the
//! comparison passes when none is rejected.

use super::controls::Control;
use super::ensemble::Ensemble;
use super::observables::{
    CLOCK_OBSERVABLES, CUMULATIVE, DIST_OBSERVABLES, EVENT_OBSERVABLES, MEAN_OBSERVABLES, bound_of,
};
use super::stats::{self, MIN_EXPECTED, Summary};
use super::suite::{Agreement, BOUND_FROM, Case};
use crate::observe::series::Column;
use indexmap::IndexMap;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};
use std::collections::BTreeMap;
use strum::VariantArray;

/// Fewest non-NaN replica values (in each ensemble) for a test to be made.
pub const MIN_VALUES: usize = 10;

/// Kind of a test, in report order ([`TestKind::VARIANTS`]).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    strum::IntoStaticStr,
    strum::VariantArray,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum TestKind {
    /// Welch on means at a time.
    Mean,
    /// Anderson-Darling on per-replica values at a time.
    Distribution,
    /// Chi-square homogeneity of pooled cluster sizes at a time.
    SizeDistribution,
    /// Welch on means at an accepted-action count.
    EventMean,
    /// Anderson-Darling at an accepted-action count.
    EventDistribution,
    /// One-sided test that the relative difference of means exceeds the bound.
    Bound,
}

impl TestKind {
    /// Name used in reports (the serde name).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// Whether the test is at an accepted-action count rather than a time.
    pub fn by_events(&self) -> bool {
        matches!(self, TestKind::EventMean | TestKind::EventDistribution)
    }
}

/// One test and its outcome.
#[derive(Clone, Debug)]
pub struct Test {
    /// Kind.
    pub kind: TestKind,
    /// Observable (a column name, or `cluster_size`).
    pub observable: &'static str,
    /// Sample time in sweeps, or accepted actions for `event_*` tests.
    pub at: u64,
    /// Reference mean and its standard error.
    pub reference_mean: f64,
    /// Standard error of the reference mean.
    pub reference_se: f64,
    /// Candidate mean.
    pub candidate_mean: f64,
    /// Standard error of the candidate mean.
    pub candidate_se: f64,
    /// Effect size: (m_c - m_r) / ((|m_c| + |m_r|)/2).
    pub rel_diff: f64,
    /// Welch z (means), standardised AD statistic T (distributions),
    /// bound z (bound), NaN for chi-square.
    pub z: f64,
    /// Test statistic (Welch z, AD A², corrected chi-square, bound z).
    pub statistic: f64,
    /// Raw p-value.
    pub p_value: f64,
    /// Holm-adjusted p-value within the comparison.
    pub p_holm: f64,
    /// Whether Holm rejects it.
    pub rejected: bool,
    /// Kolmogorov-Smirnov p-value (distributions only; not in the family).
    pub ks_p: Option<f64>,
    /// Ratio of standard deviations, candidate over reference.
    pub sd_ratio: Option<f64>,
    /// Degrees of freedom (chi-square only).
    pub df: Option<usize>,
    /// Rao-Scott design effect used (chi-square only).
    pub design_effect: Option<f64>,
}

/// Tests rejected out of tests made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Count {
    /// Rejected by Holm.
    pub rejected: usize,
    /// Made.
    pub tests: usize,
}

/// Means and standard errors of both ensembles for the figures:
/// (x, reference mean, reference se, candidate mean, candidate se).
pub type Band = Vec<(f64, f64, f64, f64, f64)>;

/// The largest |relative difference of means| of a comparison.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MaxRelDiff {
    /// Column name.
    pub observable: &'static str,
    /// Sample time.
    pub t: u64,
    /// Relative difference of means, candidate minus reference.
    pub rel_diff: f64,
    /// Its standard error.
    pub se: f64,
}

/// One comparison: its tests, outcome and the data for its figures.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// `<case>: <candidate> vs <reference>`.
    pub name: String,
    /// Case name.
    pub case: String,
    /// Case parameters in words.
    pub description: String,
    /// Reference ensemble label.
    pub reference: String,
    /// Candidate ensemble label.
    pub candidate: String,
    /// The control, when the candidate is a wrong engine.
    pub control: Option<Control>,
    /// Agreement expected.
    pub agreement: Agreement,
    /// Replicas (reference, candidate).
    pub replicas: (usize, usize),
    /// Holm level of the family.
    pub alpha: f64,
    /// Whether no test was rejected.
    pub pass: bool,
    /// Number of tests.
    pub n_tests: usize,
    /// Number rejected.
    pub n_rejected: usize,
    /// Tests rejected out of tests made, by kind.
    pub by_kind: BTreeMap<TestKind, Count>,
    /// Largest |relative difference of means| at t >= [`BOUND_FROM`] over
    /// all observables.
    pub max_rel_diff: Option<MaxRelDiff>,
    /// Smallest Holm-adjusted p-value.
    pub min_p_holm: f64,
    /// Skipped tests and other notes.
    pub notes: Vec<String>,
    /// Wall-clock seconds of both ensembles.
    pub wall_seconds: f64,
    /// All tests.
    pub tests: Vec<Test>,
    /// Means against time per observable (figures).
    pub series: IndexMap<Column, Band>,
    /// Means against accepted actions per observable (figures).
    pub event_series: IndexMap<Column, Band>,
}

/// One comparison of a control, in its [`ControlSummary`].
#[derive(Clone, Debug, Serialize)]
pub struct ControlCase {
    /// Comparison name.
    pub name: String,
    /// Whether the comparison rejected the control.
    pub rejected: bool,
    /// Tests rejected.
    pub tests_rejected: usize,
    /// Tests made.
    pub tests: usize,
    /// Smallest Holm-adjusted p-value.
    pub min_p_holm: f64,
    /// The most significant test in words.
    pub most_significant: String,
}

/// Summary of one control over its comparisons.
#[derive(Clone, Debug, Serialize)]
pub struct ControlSummary {
    /// Control name.
    pub name: String,
    /// What it gets wrong.
    pub description: String,
    /// Whether at least one comparison rejected it.
    pub rejected: bool,
    /// Fraction of all its tests that were rejected.
    pub fraction_flagged: f64,
    /// Comparisons that rejected it, and how many it ran through.
    pub comparisons_rejected: usize,
    /// Comparisons it ran through.
    pub comparisons: usize,
    /// Fraction of its comparisons that rejected it.
    pub fraction_comparisons_flagged: f64,
    /// Tests rejected out of tests made, by kind.
    pub by_kind: BTreeMap<TestKind, Count>,
    /// Its comparisons.
    pub cases: Vec<ControlCase>,
}

impl ControlSummary {
    /// Summarises the comparisons of `control`.
    pub fn of(control: Control, comps: &[&Comparison]) -> ControlSummary {
        let n_tests: usize = comps.iter().map(|c| c.n_tests).sum();
        let n_rej: usize = comps.iter().map(|c| c.n_rejected).sum();
        let mut by_kind: BTreeMap<TestKind, Count> = BTreeMap::new();
        for c in comps {
            for (k, n) in &c.by_kind {
                let e = by_kind.entry(*k).or_default();
                e.rejected += n.rejected;
                e.tests += n.tests;
            }
        }
        let rejected_comps = comps.iter().filter(|c| !c.pass).count();
        ControlSummary {
            name: control.name().into(),
            description: control.description().into(),
            rejected: rejected_comps > 0,
            fraction_flagged: if n_tests > 0 {
                n_rej as f64 / n_tests as f64
            } else {
                0.0
            },
            comparisons_rejected: rejected_comps,
            comparisons: comps.len(),
            fraction_comparisons_flagged: rejected_comps as f64 / comps.len().max(1) as f64,
            by_kind,
            cases: comps
                .iter()
                .map(|c| ControlCase {
                    name: c.name.clone(),
                    rejected: !c.pass,
                    tests_rejected: c.n_rejected,
                    tests: c.n_tests,
                    min_p_holm: c.min_p_holm,
                    most_significant: c.most_significant(),
                })
                .collect(),
        }
    }
}

impl Comparison {
    /// The largest |relative difference of means| of `column` at
    /// t >= [`BOUND_FROM`], as (t, relative difference, its standard error).
    pub fn largest_rel_diff(&self, column: Column) -> Option<(f64, f64, f64)> {
        self.series
            .get(&column)?
            .iter()
            .filter(|p| p.0 >= BOUND_FROM as f64)
            .map(|&(t, rm, rs, cm, cs)| {
                let scale = 0.5 * (rm.abs() + cm.abs());
                let se = if scale > 0.0 {
                    rs.hypot(cs) / scale
                } else {
                    0.0
                };
                (t, rel(cm, rm), se)
            })
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    }

    /// The most significant test in words.
    pub fn most_significant(&self) -> String {
        self.tests
            .iter()
            .min_by(|a, b| a.p_value.total_cmp(&b.p_value))
            .map(|t| {
                format!(
                    "{} {} at {} {}: rel. diff {:+.2}%, p = {:.2e}",
                    t.kind.name(),
                    t.observable,
                    if t.kind.by_events() { "K =" } else { "t =" },
                    t.at,
                    100.0 * t.rel_diff,
                    t.p_value
                )
            })
            .unwrap_or_default()
    }
}

fn finite(xs: &[f64]) -> Vec<f64> {
    xs.iter().copied().filter(|x| !x.is_nan()).collect()
}

fn rel(c: f64, r: f64) -> f64 {
    let scale = 0.5 * (c.abs() + r.abs());
    if scale > 0.0 { (c - r) / scale } else { 0.0 }
}

/// A test without its family outcome.
fn test(kind: TestKind, observable: &'static str, at: u64, r: &Summary, c: &Summary) -> Test {
    Test {
        kind,
        observable,
        at,
        reference_mean: r.mean,
        reference_se: r.se,
        candidate_mean: c.mean,
        candidate_se: c.se,
        rel_diff: rel(c.mean, r.mean),
        z: f64::NAN,
        statistic: f64::NAN,
        p_value: 1.0,
        p_holm: 1.0,
        rejected: false,
        ks_p: None,
        sd_ratio: None,
        df: None,
        design_effect: None,
    }
}

/// Welch test of the means of `r` and `c`; `None` with too few values.
fn mean_test(
    kind: TestKind,
    observable: &'static str,
    at: u64,
    r: &[f64],
    c: &[f64],
) -> Option<Test> {
    let (r, c) = (finite(r), finite(c));
    if r.len() < MIN_VALUES || c.len() < MIN_VALUES {
        return None;
    }
    let (sr, sc) = (Summary::of(&r).ok()?, Summary::of(&c).ok()?);
    let w = stats::welch(&sc, &sr);
    let mut t = test(kind, observable, at, &sr, &sc);
    t.z = w.z;
    t.statistic = w.z;
    t.p_value = w.p_value;
    Some(t)
}

/// Anderson-Darling (and KS) of `r` against `c`; `Err` says why not.
fn dist_test(
    kind: TestKind,
    observable: &'static str,
    at: u64,
    r: &[f64],
    c: &[f64],
) -> Result<Test, String> {
    let (r, c) = (finite(r), finite(c));
    if r.len() < MIN_VALUES || c.len() < MIN_VALUES {
        return Err("too few values".into());
    }
    let (sr, sc) = (
        Summary::of(&r).map_err(|e| e.to_string())?,
        Summary::of(&c).map_err(|e| e.to_string())?,
    );
    let ad = stats::anderson_darling(&[&r, &c]).map_err(|e| e.to_string())?;
    let ks = stats::ks_two_sample(&r, &c).map_err(|e| e.to_string())?;
    let mut t = test(kind, observable, at, &sr, &sc);
    t.z = ad.t;
    t.statistic = ad.a2;
    t.p_value = ad.p_value;
    t.ks_p = Some(ks.p_value);
    t.sd_ratio = Some(if sr.sd() > 0.0 {
        sc.sd() / sr.sd()
    } else {
        f64::NAN
    });
    Ok(t)
}

/// Chi-square homogeneity of the pooled size distributions of the replicas
/// `r` and `c` (each a list of cluster sizes), Rao-Scott corrected.
fn size_test(at: u64, r: &[Vec<u32>], c: &[Vec<u32>]) -> Result<Test, String> {
    let chi = stats::rao_scott_homogeneity(&[r, c], MIN_EXPECTED).map_err(|e| e.to_string())?;
    let mean_size = |e: &[Vec<u32>]| -> Result<Summary, String> {
        // Per replica: mean cluster size n0 / N.
        let per: Vec<f64> = e
            .iter()
            .map(|s| s.iter().map(|&x| x as f64).sum::<f64>() / s.len() as f64)
            .collect();
        Summary::of(&per).map_err(|e| e.to_string())
    };
    let mut t = test(
        TestKind::SizeDistribution,
        "cluster_size",
        at,
        &mean_size(r)?,
        &mean_size(c)?,
    );
    t.statistic = chi.statistic;
    t.p_value = chi.p_value;
    t.df = Some(chi.uncorrected.df);
    t.design_effect = Some(chi.design_effect);
    Ok(t)
}

/// One-sided test that |relative difference| exceeds `bound` (module docs).
fn bound_test(mean: &Test, bound: f64) -> Test {
    let diff = (mean.candidate_mean - mean.reference_mean).abs();
    let scale = 0.5 * (mean.candidate_mean.abs() + mean.reference_mean.abs());
    let se = mean.candidate_se.hypot(mean.reference_se);
    let excess = diff - bound * scale;
    let (z, p) = if se > 0.0 {
        let z = excess / se;
        (z, Normal::standard().sf(z))
    } else {
        let z = if excess > 0.0 {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        };
        (z, if excess > 0.0 { 0.0 } else { 1.0 })
    };
    Test {
        kind: TestKind::Bound,
        z,
        statistic: z,
        p_value: p.clamp(0.0, 1.0),
        ks_p: None,
        sd_ratio: None,
        ..mean.clone()
    }
}

/// Standard error of the relative difference of a mean test.
pub fn rel_se(t: &Test) -> f64 {
    let scale = 0.5 * (t.candidate_mean.abs() + t.reference_mean.abs());
    t.candidate_se.hypot(t.reference_se) / scale
}

fn band(r: &[f64], c: &[f64]) -> Option<(f64, f64, f64, f64)> {
    let (sr, sc) = (Summary::of(&finite(r)).ok()?, Summary::of(&finite(c)).ok()?);
    Some((sr.mean, sr.se, sc.mean, sc.se))
}

/// Runs every test of `case` on `reference` against `candidate`, with the
/// Holm family at level `alpha`.
pub fn compare(
    case: &Case,
    agreement: Agreement,
    reference: &Ensemble,
    candidate: &Ensemble,
    control: Option<Control>,
    alpha: f64,
) -> Comparison {
    let mut tests = Vec::new();
    let mut notes = Vec::new();
    let t_equal = agreement.t_equal();
    let t_bound = agreement.t_bound();
    let bounded = t_bound.is_some();
    assert_eq!(
        reference.times, candidate.times,
        "both ensembles share sample times"
    );

    // Means at every sample time; bounds in bounded comparisons. `summaries`
    // keeps every mean difference from BOUND_FROM on for `max_rel_diff`.
    let mut series = IndexMap::new();
    let mut summaries = Vec::new();
    let t_first = t_bound.map_or(t_equal, |b| b.min(t_equal));
    for column in MEAN_OBSERVABLES {
        let (rc, cc) = (&reference.columns[&column], &candidate.columns[&column]);
        let equality = !(bounded && CUMULATIVE.contains(&column));
        let mut skipped = Vec::new();
        let mut points = Vec::new();
        for (i, &t) in reference.times.iter().enumerate() {
            if let Some((a, b, c, d)) = band(&rc[i], &cc[i]) {
                points.push((t as f64, a, b, c, d));
            }
            if t < t_first.min(BOUND_FROM) {
                continue;
            }
            let Some(m) = mean_test(TestKind::Mean, column.name(), t, &rc[i], &cc[i]) else {
                skipped.push(t);
                continue;
            };
            if t >= BOUND_FROM {
                summaries.push(m.clone());
            }
            if let (Some(tb), Some(b)) = (t_bound, bound_of(column))
                && t >= tb.max(b.from)
            {
                tests.push(bound_test(&m, b.bound));
            }
            if equality && t >= t_equal {
                tests.push(m);
            }
        }
        series.insert(column, points);
        if !skipped.is_empty() {
            notes.push(format!(
                "mean of `{column}`: fewer than {MIN_VALUES} defined values at t = {skipped:?}: skipped"
            ));
        }
    }

    // Distributions at the distribution times.
    let mut dist_columns: Vec<Column> = DIST_OBSERVABLES.to_vec();
    if case.clock_test {
        dist_columns.extend(CLOCK_OBSERVABLES);
    }
    for (j, &t) in reference.dist_times.iter().enumerate() {
        if t < t_equal {
            continue;
        }
        let i = reference
            .times
            .iter()
            .position(|&x| x == t)
            .expect("distribution times are sample times");
        for &column in &dist_columns {
            let (r, c) = (reference.at(column, i), candidate.at(column, i));
            match dist_test(TestKind::Distribution, column.name(), t, r, c) {
                Ok(x) => tests.push(x),
                Err(e) => notes.push(format!(
                    "distribution of `{column}` at t = {t}: {e}: skipped"
                )),
            }
        }
        match size_test(t, &reference.sizes[j], &candidate.sizes[j]) {
            Ok(x) => tests.push(x),
            Err(e) => notes.push(format!("size distribution at t = {t}: {e}: skipped")),
        }
    }

    // By event count: thresholds reached by every replica of both, and (for
    // bounded comparisons) at least the reference's mean count at t_equal.
    let k_from = match agreement {
        Agreement::Strict => 0.0,
        Agreement::Bounded { .. } => reference
            .times
            .iter()
            .position(|&x| x >= t_equal)
            .map(|i| {
                let m = reference.at(Column::Moves, i);
                let r = reference.at(Column::Rolls, i);
                m.iter().zip(r).map(|(a, b)| a + b).sum::<f64>() / m.len() as f64
            })
            .unwrap_or(0.0),
    };
    let mut event_series = IndexMap::new();
    let mut unreached = Vec::new();
    for column in EVENT_OBSERVABLES {
        let (r, c) = (&reference.events[&column], &candidate.events[&column]);
        let name = column.name();
        let mut points = Vec::new();
        for (j, &k) in reference.thresholds.iter().enumerate() {
            if r[j].iter().chain(&c[j]).any(|x| x.is_nan()) {
                if column == EVENT_OBSERVABLES[0] {
                    unreached.push(k);
                }
                continue;
            }
            if let Some((a, b, cm, d)) = band(&r[j], &c[j]) {
                points.push((k as f64, a, b, cm, d));
            }
            if (k as f64) < k_from {
                continue;
            }
            if let Some(m) = mean_test(TestKind::EventMean, name, k, &r[j], &c[j]) {
                tests.push(m);
            }
            match dist_test(TestKind::EventDistribution, name, k, &r[j], &c[j]) {
                Ok(x) => tests.push(x),
                Err(e) => notes.push(format!("distribution of `{name}` at K = {k}: {e}: skipped")),
            }
        }
        event_series.insert(column, points);
    }
    if !unreached.is_empty() {
        notes.push(format!(
            "accepted-action thresholds {unreached:?} not reached by every replica before t_max: not compared"
        ));
    }

    // The Holm family.
    let p: Vec<f64> = tests.iter().map(|t| t.p_value).collect();
    let adjusted = if p.is_empty() {
        Vec::new()
    } else {
        stats::holm_adjusted(&p).expect("p-values are in [0, 1]")
    };
    for (t, a) in tests.iter_mut().zip(adjusted) {
        t.p_holm = a;
        t.rejected = a <= alpha;
    }
    let mut by_kind: BTreeMap<TestKind, Count> = BTreeMap::new();
    for &kind in TestKind::VARIANTS {
        let of: Vec<&Test> = tests.iter().filter(|t| t.kind == kind).collect();
        if !of.is_empty() {
            let rejected = of.iter().filter(|t| t.rejected).count();
            by_kind.insert(
                kind,
                Count {
                    rejected,
                    tests: of.len(),
                },
            );
        }
    }
    let n_rejected = tests.iter().filter(|t| t.rejected).count();
    let max_rel_diff = summaries
        .iter()
        .max_by(|a, b| a.rel_diff.abs().total_cmp(&b.rel_diff.abs()))
        .map(|t| MaxRelDiff {
            observable: t.observable,
            t: t.at,
            rel_diff: t.rel_diff,
            se: rel_se(t),
        });
    let min_p_holm = tests.iter().map(|t| t.p_holm).fold(1.0, f64::min);
    if tests.is_empty() {
        notes.push("no test could be made".into());
    }
    Comparison {
        name: format!("{}: {} vs {}", case.name, candidate.label, reference.label),
        case: case.name.clone(),
        description: case.describe(),
        reference: reference.label.clone(),
        candidate: candidate.label.clone(),
        control,
        agreement,
        replicas: (reference.replicas(), candidate.replicas()),
        alpha,
        pass: n_rejected == 0 && !tests.is_empty(),
        n_tests: tests.len(),
        n_rejected,
        by_kind,
        max_rel_diff,
        min_p_holm,
        notes,
        wall_seconds: reference.wall_seconds + candidate.wall_seconds,
        tests,
        series,
        event_series,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn mean(m_r: f64, se_r: f64, m_c: f64, se_c: f64) -> Test {
        let s = |m, se| Summary {
            n: 100,
            n_nan: 0,
            mean: m,
            var: se * se * 100.0,
            se,
        };
        test(TestKind::Mean, "x", 10, &s(m_r, se_r), &s(m_c, se_c))
    }

    #[test]
    fn bound_test_rejects_only_a_significant_excess() {
        // 3% apart with 0.1% errors: far over a 1% bound.
        let t = bound_test(&mean(100.0, 0.1, 103.0, 0.1), 0.01);
        assert!(t.p_value < 1e-10, "{t:?}");
        // 0.5% apart: under the bound, p > 1/2.
        let t = bound_test(&mean(100.0, 0.1, 100.5, 0.1), 0.01);
        assert!(t.p_value > 0.5, "{t:?}");
        // 3% apart but errors of 2%: not significant.
        let t = bound_test(&mean(100.0, 2.0, 103.0, 2.0), 0.01);
        assert!(t.p_value > 0.1, "{t:?}");
        assert!((t.rel_diff - 3.0 / 101.5).abs() < 1e-12);
    }

    #[test]
    fn distribution_test_sees_a_change_of_spread_at_equal_means() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let normal = |rng: &mut Xoshiro256PlusPlus, sd: f64| -> Vec<f64> {
            (0..300)
                .map(|_| {
                    let (u, v): (f64, f64) = (rng.random(), rng.random());
                    100.0 + sd * (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
                })
                .collect()
        };
        let (a, b) = (normal(&mut rng, 5.0), normal(&mut rng, 1.0));
        let t = dist_test(TestKind::Distribution, "x", 1, &a, &b).unwrap();
        assert!(t.p_value < 1e-6, "{t:?}");
        assert!(t.sd_ratio.unwrap() < 0.3);
        let m = mean_test(TestKind::Mean, "x", 1, &a, &b).unwrap();
        assert!(m.p_value > 1e-3, "means agree: {m:?}");
    }
}
