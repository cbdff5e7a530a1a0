//! `summary.json`: the suite's verdict, levels and bounds, each case, each
//! faithful comparison with its most significant tests, and each control.
//!
//! Written from the serde views below. The text has its keys in
//! alphabetical order (the views become a `serde_json::Value`, whose maps
//! are sorted), so that it does not depend on field order; NaN and
//! infinities are `null`. Cost: linear in the number of comparisons (and a
//! sort of each comparison's tests).

use super::super::compare::{Comparison, ControlSummary, Count, MaxRelDiff, Test, TestKind};
use super::super::observables::{BOUNDS, Bound, CUMULATIVE};
use super::super::result::SuiteResult;
use super::super::suite::{Agreement, Case, EQUAL_FROM};
use super::RunInfo;
use crate::model::params::Order;
use crate::observe::series::Column;
use serde::Serialize;
use std::collections::BTreeMap;

/// The whole file.
#[derive(Serialize)]
struct SummaryJson<'a> {
    suite: &'a str,
    ok: bool,
    alpha_suite: f64,
    alpha_per_comparison: f64,
    bounds: &'a [Bound],
    equality_from_t_bounded: u64,
    #[serde(serialize_with = "column_names")]
    cumulative_bound_only: &'a [Column],
    cases: Vec<CaseJson<'a>>,
    run: &'a RunInfo,
    wall_seconds: f64,
    comparisons: Vec<ComparisonJson<'a>>,
    controls: Vec<ControlSummary>,
}

fn column_names<S: serde::Serializer>(columns: &&[Column], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(columns.iter().map(|c| c.name()))
}

/// One case.
#[derive(Serialize)]
struct CaseJson<'a> {
    name: &'a str,
    description: String,
    replicas: u64,
    orders: Vec<Order>,
    dist_times: &'a [u64],
    accepted_action_thresholds: Vec<u64>,
    clock_test: bool,
    controls: Vec<&'static str>,
}

impl<'a> CaseJson<'a> {
    fn of(c: &'a Case) -> Self {
        CaseJson {
            name: &c.name,
            description: c.describe(),
            replicas: c.replicas,
            orders: c.orders.iter().map(|(o, _)| *o).collect(),
            dist_times: &c.dist_times,
            accepted_action_thresholds: c.thresholds(),
            clock_test: c.clock_test,
            controls: c.controls.iter().map(|x| x.name()).collect(),
        }
    }
}

/// One faithful comparison.
#[derive(Serialize)]
struct ComparisonJson<'a> {
    name: &'a str,
    pass: bool,
    case: &'a str,
    description: &'a str,
    reference: &'a str,
    candidate: &'a str,
    agreement: Agreement,
    replicas: (usize, usize),
    alpha: f64,
    tests: usize,
    rejected: usize,
    by_kind: &'a BTreeMap<TestKind, Count>,
    min_p_holm: f64,
    max_rel_diff: Option<MaxRelDiff>,
    max_rel_diff_by_observable: BTreeMap<&'static str, LargestJson>,
    most_significant: Vec<TestJson<'a>>,
    notes: &'a [String],
    wall_seconds: f64,
}

/// The largest relative difference of one observable's means.
#[derive(Serialize)]
struct LargestJson {
    t: f64,
    rel_diff: f64,
    se: f64,
}

/// How many of a comparison's most significant tests are listed.
const MOST_SIGNIFICANT: usize = 3;

impl<'a> ComparisonJson<'a> {
    fn of(c: &'a Comparison) -> Self {
        let mut top: Vec<&Test> = c.tests.iter().collect();
        top.sort_by(|a, b| a.p_value.total_cmp(&b.p_value));
        top.truncate(MOST_SIGNIFICANT);
        ComparisonJson {
            name: &c.name,
            pass: c.pass,
            case: &c.case,
            description: &c.description,
            reference: &c.reference,
            candidate: &c.candidate,
            agreement: c.agreement,
            replicas: c.replicas,
            alpha: c.alpha,
            tests: c.n_tests,
            rejected: c.n_rejected,
            by_kind: &c.by_kind,
            min_p_holm: c.min_p_holm,
            max_rel_diff: c.max_rel_diff,
            max_rel_diff_by_observable: c
                .series
                .keys()
                .filter_map(|&column| {
                    let (t, rel_diff, se) = c.largest_rel_diff(column)?;
                    Some((column.name(), LargestJson { t, rel_diff, se }))
                })
                .collect(),
            most_significant: top.into_iter().map(TestJson::of).collect(),
            notes: &c.notes,
            wall_seconds: c.wall_seconds,
        }
    }
}

/// One test, briefly.
#[derive(Serialize)]
struct TestJson<'a> {
    kind: TestKind,
    observable: &'a str,
    at: u64,
    axis: &'static str,
    reference_mean: f64,
    candidate_mean: f64,
    rel_diff: f64,
    z: f64,
    p_value: f64,
    p_holm: f64,
    rejected: bool,
}

impl<'a> TestJson<'a> {
    fn of(t: &'a Test) -> Self {
        TestJson {
            kind: t.kind,
            observable: t.observable,
            at: t.at,
            axis: if t.kind.by_events() {
                "accepted_actions"
            } else {
                "t"
            },
            reference_mean: t.reference_mean,
            candidate_mean: t.candidate_mean,
            rel_diff: t.rel_diff,
            z: t.z,
            p_value: t.p_value,
            p_holm: t.p_holm,
            rejected: t.rejected,
        }
    }
}

/// The contents of `summary.json` (keys sorted, module docs).
pub fn summary(result: &SuiteResult, info: &RunInfo) -> serde_json::Value {
    let suite = &result.suite;
    let view = SummaryJson {
        suite: &suite.name,
        ok: result.ok(),
        alpha_suite: suite.alpha,
        alpha_per_comparison: suite.alpha_comparison(),
        bounds: &BOUNDS,
        equality_from_t_bounded: EQUAL_FROM,
        cumulative_bound_only: &CUMULATIVE,
        cases: suite.cases.iter().map(CaseJson::of).collect(),
        run: info,
        wall_seconds: result.wall_seconds,
        comparisons: result.comparisons.iter().map(ComparisonJson::of).collect(),
        controls: result.control_summaries(),
    };
    serde_json::to_value(view).expect("the summary serializes")
}
