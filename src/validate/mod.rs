//! The validation suite: statistical proof that the event-driven engine
//! (docs/model.md M8) simulates the model of the faithful sweep engine (M5),
//! and that the same tests reject deliberately wrong engines.
//!
//! # What is compared
//!
//! A [`Case`] is one parameter set. For it the suite runs independent replica
//! ensembles (disjoint replica streams of the case's seed: the reference uses
//! replicas `0..R`, every candidate `R..2R`) of
//! - the sweep engine in each [`Case::orders`] (the references), and
//! - the event-driven engine (the candidate; its trajectory does not depend on
//!   `order`, so one kmc ensemble serves every order of the case),
//! - and, for the positive controls of the case, the event-driven engine with
//!   a deliberately wrong variant ([`Control`]).
//!
//! Every (reference, candidate) pair is one *comparison*: a family of tests
//! ([`compare`]) on per-replica values sampled at log-spaced times and at
//! fixed numbers of accepted actions (moves + rolls). A comparison passes
//! when Holm-Bonferroni rejects none of its tests at level
//! [`Suite::alpha_comparison`] = [`Suite::alpha`] / (number of faithful
//! comparisons), so the whole suite's family-wise error rate is at most
//! [`Suite::alpha`] (Bonferroni across comparisons, Holm within).
//!
//! # What agreement is expected ([`Agreement`])
//!
//! - **Strict** (kmc against the `random`-order sweep): both have the jump
//!   chain of M8, so every observable as a function of the number of
//!   accepted actions has the same law, exactly. In time, the random-order
//!   sweep advances by 1/N per attempt (a deterministic clock) while kmc
//!   draws exponential waiting times; the mean number of events by time t is
//!   the same, and the clock noise changes observables at a fixed time only at
//!   relative order 1/(events so far), far below the resolution of any
//!   ensemble here. So means, distributions of the observables and the
//!   pooled cluster-size distribution must agree at every time t >= 1, and
//!   every event-count comparison must agree. The event counts themselves
//!   (`moves`, `rolls`) have different *distributions* at early times (a
//!   Poisson clock against a deterministic one: their variances differ by
//!   the factor 1 - a(n) of M8), so their distributions are compared only in
//!   cases with every rate a(n) <= [`SLOW_RATE`] ([`Case::clock_test`]), where
//!   that factor is within 10% of 1 and undetectable with the suite's
//!   replicas, and the Poisson clock of kmc is exactly what must be checked.
//! - **Bounded** (kmc against the paper's `cells` order and the `clusters`
//!   order): inside a sweep every cluster acts once, against independent
//!   Poisson clocks in kmc, so the two differ by construction at t ~ 1 (M8)
//!   and agree only at t >> 1. Measured at L = 200 (validation/README.md):
//!   at t = 10 the mean N(t), energy and moves differ by about 1% while the
//!   rolls differ by up to 12% and the size distribution is still
//!   distinguishable;
//!   by t = 100 nothing but the cumulative counts is. So a bounded comparison
//!   requires (i) the relative difference of means to stay under the bound of
//!   its observable ([`BOUNDS`]: 2% for N(t), energy and moves from t = 10
//!   sweeps, ...) at every sample time from the bound's start: a one-sided
//!   test per time and observable that rejects when
//!   |m_kmc - m_sweep| - bound (|m_kmc| + |m_sweep|)/2 exceeds its standard
//!   error by the Holm critical value (the largest measured difference and
//!   its standard error are reported beside it); and (ii) the equality tests
//!   of a strict comparison not to reject from t >= [`EQUAL_FROM`] = 100
//!   sweeps (and from the accepted-action count the reference reaches then),
//!   except for the cumulative counts [`CUMULATIVE`] (`moves`, `rolls`),
//!   which carry the difference of the first sweeps forever and are held to
//!   their bound only.
//!
//! # Positive controls ([`Control`])
//!
//! Five wrong engines run through the strict comparisons of the cases that
//! list them (in the quick suite every strict comparison; in the full suite
//! one case per density plus the slow-clock case): exponential waiting time replaced by 1/R;
//! mobility mu/n^2; beta scaled by 1.2; rolls that ignore the connectivity
//! veto; clusters picked with probability proportional to n a(n). A control
//! is *rejected* when at least one of its comparisons rejects; the report
//! gives the fraction of its tests and of its comparisons that flag it, by
//! kind of test. The fixed waiting time has the right jump chain and the
//! right mean clock, so it is invisible in every mean and every event-count
//! comparison; only the distribution of the event counts in time exposes
//! it, which is what the slow-clock case measures.
//!
//! # Sizes
//!
//! [`quick`] (the integration test `tests/validation.rs`) uses L = 50 at the
//! paper's densities; [`full`] the paper's L = 200. See `validation/README.md`
//! for the matrices, replica numbers and run times.
//!
//! Cost: each replica is one run of the time series ([`driver::run`]) plus
//! one run of the event-count series up to its last threshold (stopping
//! there); the replicas of an ensemble run in parallel and their results do
//! not depend on the number of threads; the statistics cost milliseconds.

pub mod compare;
pub mod controls;
pub mod report;
pub mod stats;

pub use controls::{BETA_FACTOR, CONTROLS, Control};

use crate::engine::{AnyEngine, EngineKind, Simulation};
use crate::model::params::{Boundary, CriticalSize, Neighbourhood, Order, Params};
use crate::model::rules::{Model, Physics};
use crate::model::state::State;
use crate::model::state::StateError;
use crate::observe::schedule::SampleSpec;
use crate::observe::series::Sample;
use crate::run::driver::Observer;
use crate::run::ensemble::{Collect, par_replicas, run_replica};
use controls::BoxedEngine;
use indexmap::IndexMap;
use serde::Serialize;
use std::ops::ControlFlow;
use std::time::Instant;

/// Observables whose means are compared at every sample time (those present
/// in [`crate::observe::series::Sample`]; missing ones are skipped with a
/// note).
pub const MEAN_OBSERVABLES: [&str; 9] = [
    "clusters",
    "largest",
    "energy",
    "area_perimeter",
    "area_gyration",
    "bonds",
    "bonds_normalized",
    "moves",
    "rolls",
];

/// Observables whose per-replica distributions are compared at the
/// distribution times (Anderson-Darling, with Kolmogorov-Smirnov beside it).
pub const DIST_OBSERVABLES: [&str; 7] = [
    "clusters",
    "largest",
    "energy",
    "area_perimeter",
    "area_gyration",
    "bonds",
    "bonds_normalized",
];

/// Event counts, whose distributions are compared only in slow-clock cases.
pub const CLOCK_OBSERVABLES: [&str; 2] = ["moves", "rolls"];

/// Observables recorded at fixed numbers of accepted actions (cheap ones:
/// they are computed inside the per-action callback).
pub const EVENT_OBSERVABLES: [&str; 3] = ["clusters", "largest", "energy"];

/// The bound on one observable's relative difference of means in a bounded
/// comparison, applied at every sample time t >= `from`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bound {
    /// Column name.
    pub observable: &'static str,
    /// Largest allowed |relative difference of means|.
    pub bound: f64,
    /// First sample time (sweeps) it applies to.
    pub from: u64,
}

const fn bound(observable: &'static str, bound: f64, from: u64) -> Bound {
    Bound {
        observable,
        bound,
        from,
    }
}

/// Bounds of the bounded comparisons (kmc against the `cells` or `clusters`
/// order). Measured by the full suite at L = 200, 100 + 100 replicas
/// (validation/README.md), as largest |difference| (its standard error):
/// N(t) 1.03% (0.25%) at t = 10, energy 2.4% (1.0%) but at most 0.35% beyond
/// two standard errors, moves 1.02% (0.26%), all under 1% beyond their
/// noise; the largest cluster, an extreme value, 7.8% (2.4%); the rolls, a
/// cumulative count of a rare early event, 12% (4%) at t = 10 and under 1%
/// beyond their noise from t = 100. The area and bond observables (M9) are
/// not measured yet: their bounds are provisional.
pub const BOUNDS: [Bound; 9] = [
    bound("clusters", 0.02, 10),
    bound("largest", 0.10, 10),
    bound("energy", 0.02, 10),
    bound("area_perimeter", 0.05, 100),
    bound("area_gyration", 0.05, 100),
    bound("bonds", 0.05, 100),
    bound("bonds_normalized", 0.02, 100),
    bound("moves", 0.02, 10),
    bound("rolls", 0.05, 100),
];

/// The bound of observable `name`, if it has one.
pub fn bound_of(name: &str) -> Option<&'static Bound> {
    BOUNDS.iter().find(|b| b.observable == name)
}

/// Cumulative counts: they keep the by-construction difference of the first
/// sweeps forever, so bounded comparisons hold them to their bound only,
/// without an equality test.
pub const CUMULATIVE: [&str; 2] = ["moves", "rolls"];

/// Largest event rate a(n) for which a case may compare the distributions of
/// event counts (see the module docs).
pub const SLOW_RATE: f64 = 0.1;

/// Fewest non-NaN replica values (in each ensemble) for a test to be made.
pub const MIN_VALUES: usize = 10;

/// What agreement a comparison expects (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Agreement {
    /// Same law at every time t >= 1 and every event count.
    Strict,
    /// Relative differences of means under [`BOUNDS`] from `t_bound` sweeps
    /// on, and the same law (equality tests) from `t_equal` sweeps on.
    Bounded {
        /// First sample time (sweeps) of the bound tests.
        t_bound: u64,
        /// First sample time (sweeps) of the equality tests.
        t_equal: u64,
    },
}

impl Agreement {
    /// First sample time of the equality tests.
    pub fn t_equal(&self) -> u64 {
        match self {
            Agreement::Strict => 1,
            Agreement::Bounded { t_equal, .. } => *t_equal,
        }
    }

    /// First sample time of the bound tests (`None` for strict).
    pub fn t_bound(&self) -> Option<u64> {
        match self {
            Agreement::Strict => None,
            Agreement::Bounded { t_bound, .. } => Some(*t_bound),
        }
    }
}

/// What an ensemble runs: one of the model's engines, or a control.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Candidate {
    /// The model, with this engine (its sweep order from the parameters).
    Engine(EngineKind),
    /// A deliberately wrong engine.
    Control(Control),
}

impl Candidate {
    /// Replica `k` of `params` at t = 0.
    pub fn simulation(
        &self,
        params: &Params,
        k: u64,
    ) -> Result<Simulation<BoxedEngine>, StateError> {
        match *self {
            Candidate::Engine(kind) => Simulation::replica_with(params, k, |s: &State| {
                Box::new(AnyEngine::new(kind, s, 0.0)) as BoxedEngine
            }),
            Candidate::Control(c) => {
                Simulation::replica_with(&c.params(params), k, |s: &State| c.engine(s))
            }
        }
    }
}

/// One parameter set and what is compared on it.
#[derive(Clone, Debug, Serialize)]
pub struct Case {
    /// Short unique name.
    pub name: String,
    /// Parameters (`order` is replaced by each of `orders`).
    pub params: Params,
    /// Sweep orders used as references, with the agreement expected.
    pub orders: Vec<(Order, Agreement)>,
    /// Replicas per ensemble.
    pub replicas: u64,
    /// Sample times per decade (log-spaced, [`SampleSpec::Log`]).
    pub per_decade: u32,
    /// Times (sweeps) of the distribution and size-distribution tests.
    pub dist_times: Vec<u64>,
    /// Accepted-action counts of the event-count comparisons, as multiples
    /// of n0.
    pub event_multiples: Vec<f64>,
    /// Whether the event counts' distributions are compared (slow clocks).
    pub clock_test: bool,
    /// Controls run through this case (against its strict references).
    pub controls: Vec<Control>,
}

impl Case {
    /// Sample times: log-spaced, plus the distribution times.
    pub fn times(&self) -> Vec<u64> {
        let mut t = SampleSpec::Log(self.per_decade).times(self.params.t_max);
        t.extend(
            self.dist_times
                .iter()
                .copied()
                .filter(|&d| d <= self.params.t_max),
        );
        t.sort_unstable();
        t.dedup();
        t
    }

    /// Accepted-action thresholds (distinct, >= 1).
    pub fn thresholds(&self) -> Vec<u64> {
        let mut k: Vec<u64> = self
            .event_multiples
            .iter()
            .map(|m| (m * self.params.n0 as f64).round().max(1.0) as u64)
            .collect();
        k.sort_unstable();
        k.dedup();
        k
    }

    /// Largest event rate a(n) over sizes 1..=n0 (M8).
    pub fn max_rate(&self) -> f64 {
        let physics = Model::new(&self.params);
        (1..=self.params.n0)
            .map(|n| physics.rate(n))
            .fold(0.0, f64::max)
    }

    /// A one-line description of the parameters.
    pub fn describe(&self) -> String {
        let p = &self.params;
        format!(
            "L={} n0={} (density {}) mu={} beta={} n_c={} {} {} t_max={}",
            p.l,
            p.n0,
            p.density(),
            p.mu,
            p.beta,
            p.n_c,
            neighbourhood_name(p.neighbourhood),
            boundary_name(p.boundary),
            p.t_max
        )
    }
}

/// A whole suite.
#[derive(Clone, Debug, Serialize)]
pub struct Suite {
    /// `quick` or `full`.
    pub name: String,
    /// Family-wise error rate of the whole suite (faithful comparisons).
    pub alpha: f64,
    /// The cases.
    pub cases: Vec<Case>,
}

impl Suite {
    /// Number of faithful (engine against engine) comparisons.
    pub fn faithful_comparisons(&self) -> usize {
        self.cases.iter().map(|c| c.orders.len()).sum()
    }

    /// Holm level inside one comparison: alpha / faithful comparisons.
    pub fn alpha_comparison(&self) -> f64 {
        self.alpha / self.faithful_comparisons().max(1) as f64
    }

    /// Every case with `replicas` replicas per ensemble.
    pub fn with_replicas(mut self, replicas: u64) -> Suite {
        for c in &mut self.cases {
            c.replicas = replicas;
        }
        self
    }
}

/// Family-wise error rate of both suites.
pub const ALPHA: f64 = 0.01;

/// First time (sweeps) of any bound test of bounded comparisons.
pub const BOUND_FROM: u64 = 10;

/// First time (sweeps) of the equality tests of bounded comparisons.
pub const EQUAL_FROM: u64 = 100;

fn params(l: usize, density: f64, beta: f64, n_c: CriticalSize, t_max: u64, seed: u64) -> Params {
    let n0 = (density * (l * l) as f64).round() as usize;
    let p = Params {
        l,
        n0,
        beta,
        n_c,
        t_max,
        seed,
        ..Params::default()
    };
    p.validate().expect("suite parameters are valid");
    p
}

fn bounded() -> Agreement {
    Agreement::Bounded {
        t_bound: BOUND_FROM,
        t_equal: EQUAL_FROM,
    }
}

fn nc_name(n_c: CriticalSize) -> String {
    match n_c {
        CriticalSize::Finite(n) => format!("nc{n}"),
        CriticalSize::Infinite => "ncinf".into(),
    }
}

fn neighbourhood_name(n: Neighbourhood) -> &'static str {
    match n {
        Neighbourhood::Rings => "rings",
        Neighbourhood::Shells => "shells",
    }
}

fn boundary_name(b: Boundary) -> &'static str {
    match b {
        Boundary::Periodic => "periodic",
        Boundary::Walls => "walls",
    }
}

/// Name of a sweep order.
pub fn order_name(o: Order) -> &'static str {
    match o {
        Order::Cells => "cells",
        Order::Clusters => "clusters",
        Order::Random => "random",
    }
}

fn case_name(p: &Params) -> String {
    format!(
        "L{}-rho{}-beta{}-{}-{}-{}",
        p.l,
        p.density(),
        p.beta,
        nc_name(p.n_c),
        neighbourhood_name(p.neighbourhood),
        boundary_name(p.boundary)
    )
}

/// The slow-clock case: mu = 0.05, beta = 0 and n_c = inf, so every rate
/// a(n) = mu/n <= [`SLOW_RATE`]; the event counts' distributions are
/// compared (module docs).
fn slow_clock_case(l: usize, replicas: u64, seed: u64) -> Case {
    let mut p = params(l, 0.05, 0.0, CriticalSize::Infinite, 100, seed);
    p.mu = 0.05;
    let case = Case {
        name: format!("{}-mu0.05-slow-clock", case_name(&p)),
        params: p,
        orders: vec![(Order::Random, Agreement::Strict)],
        replicas,
        per_decade: 5,
        dist_times: vec![3, 10, 30, 100],
        event_multiples: vec![0.25, 0.5, 1.0, 2.0],
        clock_test: true,
        controls: CONTROLS.to_vec(),
    };
    assert!(
        case.max_rate() <= SLOW_RATE,
        "the slow-clock case has slow clocks"
    );
    case
}

/// The quick subset: L = 50 at the paper's three densities, six cases, every
/// control through every strict comparison. A few minutes on 2 cores.
pub fn quick() -> Suite {
    let l = 50;
    let r = 400;
    let strict = || vec![(Order::Random, Agreement::Strict)];
    let mut cases = Vec::new();
    let mut add = |mut p: Params, orders: Vec<(Order, Agreement)>, dist: Vec<u64>, seed: u64| {
        p.seed = seed;
        cases.push(Case {
            name: case_name(&p),
            params: p,
            orders,
            replicas: r,
            per_decade: 5,
            dist_times: dist,
            event_multiples: vec![0.5, 1.0, 2.0, 4.0, 8.0],
            clock_test: false,
            controls: CONTROLS.to_vec(),
        });
    };
    let inf = CriticalSize::Infinite;
    let ten = CriticalSize::Finite(10);
    let mut both = strict();
    both.push((Order::Cells, bounded()));
    add(
        params(l, 0.05, 0.05, ten, 1000, 0),
        both,
        vec![10, 100, 1000],
        101,
    );
    let mut p = params(l, 0.025, 0.005, inf, 1000, 0);
    p.neighbourhood = Neighbourhood::Shells;
    p.boundary = Boundary::Walls;
    let mut both = strict();
    both.push((Order::Clusters, bounded()));
    add(p, both, vec![10, 100, 1000], 102);
    let mut p = params(l, 0.0125, 0.0005, ten, 1000, 0);
    p.boundary = Boundary::Walls;
    add(p, strict(), vec![10, 100, 1000], 103);
    let mut p = params(l, 0.05, 0.005, inf, 1000, 0);
    p.neighbourhood = Neighbourhood::Shells;
    add(p, vec![(Order::Cells, bounded())], vec![10, 100, 1000], 104);
    for c in &mut cases {
        if c.orders.iter().all(|(_, a)| *a != Agreement::Strict) {
            c.controls.clear();
        }
    }
    cases.push(slow_clock_case(l, r, 105));
    Suite {
        name: "quick".into(),
        alpha: ALPHA,
        cases,
    }
}

/// The full suite: the paper's lattice L = 200 and t_max = 4000, the whole
/// density x beta x n_c grid against the `random` and `cells` orders, the
/// `clusters` order, `shells` and `walls` at every density, and the controls.
pub fn full() -> Suite {
    let l = 200;
    let r = 100;
    let mut cases = Vec::new();
    let mut seed = 1000;
    let mut next_seed = || {
        seed += 1;
        seed
    };
    let ten = CriticalSize::Finite(10);
    let inf = CriticalSize::Infinite;
    for density in [0.0125, 0.025, 0.05] {
        for beta in [0.0005, 0.005, 0.05] {
            for n_c in [ten, inf] {
                let p = Params {
                    seed: next_seed(),
                    ..params(l, density, beta, n_c, 4000, 0)
                };
                // Controls where every wrong variant has an effect: rolls
                // matter (beta not tiny) and are not saturated (beta n < 1
                // for the small clusters), clusters of every size move.
                let controls = if beta == 0.005 && n_c == ten {
                    CONTROLS.to_vec()
                } else {
                    Vec::new()
                };
                cases.push(Case {
                    name: case_name(&p),
                    params: p,
                    orders: vec![
                        (Order::Random, Agreement::Strict),
                        (Order::Cells, bounded()),
                    ],
                    replicas: r,
                    per_decade: 5,
                    dist_times: vec![10, 100, 1000, 4000],
                    event_multiples: vec![0.5, 1.0, 2.0, 4.0, 8.0, 16.0],
                    clock_test: false,
                    controls,
                });
            }
        }
        // The other options at this density: shells, walls and the clusters
        // order, each against the random order and one bounded order.
        for (neighbourhood, boundary, order) in [
            (Neighbourhood::Shells, Boundary::Periodic, Order::Clusters),
            (Neighbourhood::Rings, Boundary::Walls, Order::Cells),
            (Neighbourhood::Shells, Boundary::Walls, Order::Clusters),
        ] {
            let p = Params {
                seed: next_seed(),
                neighbourhood,
                boundary,
                ..params(l, density, 0.05, ten, 4000, 0)
            };
            cases.push(Case {
                name: case_name(&p),
                params: p,
                orders: vec![(Order::Random, Agreement::Strict), (order, bounded())],
                replicas: r,
                per_decade: 5,
                dist_times: vec![10, 100, 1000, 4000],
                event_multiples: vec![0.5, 1.0, 2.0, 4.0, 8.0, 16.0],
                clock_test: false,
                controls: Vec::new(),
            });
        }
    }
    cases.push(slow_clock_case(l, 2 * r, next_seed()));
    Suite {
        name: "full".into(),
        alpha: ALPHA,
        cases,
    }
}

/// Per-replica data of one ensemble, laid out for the tests.
#[derive(Clone, Debug)]
pub struct Ensemble {
    /// What ran (for reports).
    pub label: String,
    /// Sample times.
    pub times: Vec<u64>,
    /// Numeric columns of [`crate::observe::series::Sample`] by name:
    /// `columns[name][time index][replica]` (NaN where undefined).
    pub columns: IndexMap<String, Vec<Vec<f64>>>,
    /// Times of the size distributions.
    pub dist_times: Vec<u64>,
    /// `sizes[dist time index][replica]`: every cluster's size.
    pub sizes: Vec<Vec<Vec<u32>>>,
    /// Accepted-action thresholds.
    pub thresholds: Vec<u64>,
    /// `events[name][threshold index][replica]` for [`EVENT_OBSERVABLES`]
    /// (NaN where the replica did not reach the threshold by t_max).
    pub events: IndexMap<String, Vec<Vec<f64>>>,
    /// Wall-clock seconds spent running it.
    pub wall_seconds: f64,
}

impl Ensemble {
    /// Number of replicas.
    pub fn replicas(&self) -> usize {
        self.columns
            .values()
            .next()
            .and_then(|c| c.first())
            .map_or(0, Vec::len)
    }

    /// The values of column `name` at time index `i`, if the column exists.
    pub fn at(&self, name: &str, i: usize) -> Option<&[f64]> {
        self.columns.get(name).map(|c| c[i].as_slice())
    }
}

/// The numeric fields of a serializable row by name (`t` excluded): numbers
/// as f64, booleans as 0/1, `null` (how serde_json writes NaN) as NaN.
pub fn numeric_fields<T: Serialize>(row: &T) -> Vec<(String, f64)> {
    let value = serde_json::to_value(row).expect("samples serialize to JSON");
    let serde_json::Value::Object(map) = value else {
        return Vec::new();
    };
    map.into_iter()
        .filter(|(k, _)| k != "t")
        .filter_map(|(k, v)| {
            let x = match v {
                serde_json::Value::Number(n) => n.as_f64()?,
                serde_json::Value::Bool(b) => f64::from(u8::from(b)),
                serde_json::Value::Null => f64::NAN,
                _ => return None,
            };
            Some((k, x))
        })
        .collect()
}

/// Records every cluster's size at chosen times.
struct Sizes<'a> {
    times: &'a [u64],
    sizes: Vec<Vec<u32>>,
}

impl Observer for Sizes<'_> {
    fn observe(&mut self, t: u64, state: &State) -> std::io::Result<()> {
        if self.times.contains(&t) {
            let c = &state.clusters;
            self.sizes
                .push(c.alive().iter().map(|&id| c.size(id) as u32).collect());
        }
        Ok(())
    }
}

/// Observables at the moments the accepted-action count (moves + rolls)
/// reaches each threshold; the run stops at its next safe point after the
/// last one (or at t_max). NaN rows for thresholds never reached.
fn event_series(
    candidate: &Candidate,
    params: &Params,
    k: u64,
    thresholds: &[u64],
) -> Result<Vec<[f64; 3]>, StateError> {
    let mut sim = candidate.simulation(params, k)?;
    let mut rows = Vec::with_capacity(thresholds.len());
    if !thresholds.is_empty() {
        sim.advance_with(params.t_max as f64, &mut |state, _| {
            let accepted = state.counters.moves + state.counters.rolls;
            while rows.len() < thresholds.len() && accepted >= thresholds[rows.len()] {
                rows.push([
                    state.clusters.count() as f64,
                    state.largest() as f64,
                    state.energy.total(),
                ]);
            }
            if rows.len() == thresholds.len() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
    }
    rows.resize(thresholds.len(), [f64::NAN; 3]);
    Ok(rows)
}

/// One replica's time series (through [`driver::run`], the samples and the
/// size distributions at the distribution times) and its event-count series.
type ReplicaData = (Vec<Sample>, Vec<Vec<u32>>, Vec<[f64; 3]>);

fn replica_data(
    candidate: &Candidate,
    params: &Params,
    k: u64,
    times: &[u64],
    dist_times: &[u64],
    thresholds: &[u64],
) -> Result<ReplicaData, StateError> {
    let mut sim = candidate.simulation(params, k)?;
    let mut collect = Collect::default();
    let mut sizes = Sizes {
        times: dist_times,
        sizes: Vec::new(),
    };
    run_replica(&mut sim, times, &mut [&mut collect, &mut sizes], None)
        .expect("in-memory observers do not fail");
    let events = event_series(candidate, params, k, thresholds)?;
    Ok((collect.0, sizes.sizes, events))
}

/// Runs one ensemble of `case` (with `params`: the case's, with the sweep
/// order of the reference) with `candidate` on replicas `replicas`, in
/// parallel on `threads` threads (0 = rayon's default). Replica k is
/// [`Candidate::simulation`]`(k)`, run by [`run_replica`] as every
/// ensemble is, so the data depend only on (candidate, params, k), never on
/// `threads`.
pub fn run_ensemble(
    label: &str,
    candidate: &Candidate,
    params: &Params,
    case: &Case,
    replicas: std::ops::Range<u64>,
    threads: usize,
) -> Result<Ensemble, StateError> {
    let started = Instant::now();
    let times = case.times();
    let dist_times: Vec<u64> = case
        .dist_times
        .iter()
        .copied()
        .filter(|&d| d <= case.params.t_max)
        .collect();
    let thresholds = case.thresholds();
    let per_replica: Vec<Result<ReplicaData, StateError>> = par_replicas(replicas, threads, |k| {
        replica_data(candidate, params, k, &times, &dist_times, &thresholds)
    });
    let mut columns: IndexMap<String, Vec<Vec<f64>>> = IndexMap::new();
    let mut sizes = vec![Vec::new(); dist_times.len()];
    let mut events: IndexMap<String, Vec<Vec<f64>>> = EVENT_OBSERVABLES
        .iter()
        .map(|&n| (n.to_string(), vec![Vec::new(); thresholds.len()]))
        .collect();
    for r in per_replica {
        let (samples, s, e) = r?;
        assert_eq!(samples.len(), times.len(), "one sample per time");
        for (i, sample) in samples.iter().enumerate() {
            for (name, x) in numeric_fields(sample) {
                columns
                    .entry(name)
                    .or_insert_with(|| vec![Vec::new(); times.len()])[i]
                    .push(x);
            }
        }
        for (i, s) in s.into_iter().enumerate() {
            sizes[i].push(s);
        }
        for (j, row) in e.iter().enumerate() {
            for (o, x) in row.iter().enumerate() {
                events[o][j].push(*x);
            }
        }
    }
    Ok(Ensemble {
        label: label.to_string(),
        times,
        columns,
        dist_times,
        sizes,
        thresholds,
        events,
        wall_seconds: started.elapsed().as_secs_f64(),
    })
}

/// Options of [`run_suite`].
#[derive(Clone, Copy, Debug, Default)]
pub struct RunSuiteOptions {
    /// Worker threads (0 = rayon's default).
    pub threads: usize,
}

/// Everything a suite produced: the comparisons and, per control, its
/// comparisons, plus the ensembles' means for the figures.
#[derive(Clone, Debug)]
pub struct SuiteResult {
    /// The suite that ran.
    pub suite: Suite,
    /// Faithful comparisons.
    pub comparisons: Vec<compare::Comparison>,
    /// Control comparisons, in [`CONTROLS`] order then case order.
    pub controls: Vec<compare::Comparison>,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
}

impl SuiteResult {
    /// Whether every faithful comparison passed and every control was
    /// rejected by at least one of its comparisons.
    pub fn ok(&self) -> bool {
        self.comparisons.iter().all(|c| c.pass)
            && self.control_summaries().iter().all(|c| c.rejected)
    }

    /// Per-control summaries.
    pub fn control_summaries(&self) -> Vec<compare::ControlSummary> {
        CONTROLS
            .iter()
            .filter_map(|c| {
                let comps: Vec<&compare::Comparison> = self
                    .controls
                    .iter()
                    .filter(|x| x.control == Some(*c))
                    .collect();
                (!comps.is_empty()).then(|| compare::ControlSummary::of(*c, &comps))
            })
            .collect()
    }
}

/// Runs `suite`: for each case the kmc ensemble, one sweep ensemble per
/// order, one ensemble per control; then every comparison. `progress` is
/// called with a line of text after each ensemble.
pub fn run_suite(
    suite: &Suite,
    opts: RunSuiteOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<SuiteResult, StateError> {
    let started = Instant::now();
    let alpha = suite.alpha_comparison();
    let mut comparisons = Vec::new();
    let mut controls = Vec::new();
    for case in &suite.cases {
        let r = case.replicas;
        let reference_range = 0..r;
        let candidate_range = r..2 * r;
        let kmc = run_ensemble(
            "kmc",
            &Candidate::Engine(EngineKind::Kmc),
            &case.params,
            case,
            candidate_range.clone(),
            opts.threads,
        )?;
        progress(&format!("{}: kmc ({:.1} s)", case.name, kmc.wall_seconds));
        let mut strict_refs = Vec::new();
        for &(order, agreement) in &case.orders {
            let mut p = case.params.clone();
            p.order = order;
            let label = format!("sweep-{}", order_name(order));
            let sweep = run_ensemble(
                &label,
                &Candidate::Engine(EngineKind::Sweep),
                &p,
                case,
                reference_range.clone(),
                opts.threads,
            )?;
            progress(&format!(
                "{}: {} ({:.1} s)",
                case.name, label, sweep.wall_seconds
            ));
            comparisons.push(compare::compare(case, agreement, &sweep, &kmc, None, alpha));
            if agreement == Agreement::Strict {
                strict_refs.push((sweep, agreement));
            }
        }
        for control in &case.controls {
            if strict_refs.is_empty() {
                break;
            }
            let wrong = run_ensemble(
                control.name(),
                &Candidate::Control(*control),
                &case.params,
                case,
                candidate_range.clone(),
                opts.threads,
            )?;
            progress(&format!(
                "{}: control {} ({:.1} s)",
                case.name,
                control.name(),
                wrong.wall_seconds
            ));
            for (sweep, agreement) in &strict_refs {
                controls.push(compare::compare(
                    case,
                    *agreement,
                    sweep,
                    &wrong,
                    Some(*control),
                    alpha,
                ));
            }
        }
    }
    Ok(SuiteResult {
        suite: suite.clone(),
        comparisons,
        controls,
        wall_seconds: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_fields_reads_every_number_and_nan() {
        #[derive(Serialize)]
        struct Row {
            t: u64,
            a: usize,
            b: f64,
            c: f64,
            d: bool,
            e: String,
        }
        let f = numeric_fields(&Row {
            t: 3,
            a: 2,
            b: 1.5,
            c: f64::NAN,
            d: true,
            e: "x".into(),
        });
        let names: Vec<&str> = f.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(names, ["a", "b", "c", "d"]);
        assert_eq!(f[0].1, 2.0);
        assert!(f[2].1.is_nan());
        assert_eq!(f[3].1, 1.0);
    }

    fn tiny_case() -> Case {
        let mut p = params(20, 0.05, 0.05, CriticalSize::Finite(10), 50, 9);
        p.order = Order::Random;
        Case {
            name: "tiny".into(),
            params: p,
            orders: vec![(Order::Random, Agreement::Strict)],
            replicas: 6,
            per_decade: 3,
            dist_times: vec![10, 50],
            event_multiples: vec![0.5, 1.0, 2.0, 1e6],
            clock_test: false,
            controls: Vec::new(),
        }
    }

    #[test]
    fn ensembles_do_not_depend_on_threads_and_events_come_in_order() {
        let case = tiny_case();
        for engine in [EngineKind::Kmc, EngineKind::Sweep] {
            let c = Candidate::Engine(engine);
            let one = run_ensemble("x", &c, &case.params, &case, 0..6, 1).unwrap();
            let two = run_ensemble("x", &c, &case.params, &case, 0..6, 2).unwrap();
            assert_eq!(format!("{:?}", one.columns), format!("{:?}", two.columns));
            assert_eq!(one.sizes, two.sizes);
            assert_eq!(one.replicas(), 6);
            assert_eq!(one.sizes.len(), 2);
            // Sizes add up to n0; clusters never increase with events; the
            // last threshold (10^6 n0) is never reached.
            for s in one.sizes.iter().flatten() {
                assert_eq!(s.iter().sum::<u32>() as usize, case.params.n0);
            }
            let n = &one.events["clusters"];
            for r in 0..6 {
                assert!(n[0][r] >= n[1][r] && n[1][r] >= n[2][r], "{engine}: {n:?}");
                assert!(n[3][r].is_nan());
            }
        }
    }

    #[test]
    fn suites_are_well_formed() {
        for suite in [quick(), full()] {
            let mut names: Vec<&str> = suite.cases.iter().map(|c| c.name.as_str()).collect();
            names.sort_unstable();
            let n = names.len();
            names.dedup();
            assert_eq!(names.len(), n, "case names are unique");
            for c in &suite.cases {
                c.params.validate().unwrap();
                let t = c.times();
                assert_eq!(t[0], 0);
                assert!(c.dist_times.iter().all(|d| t.contains(d)));
                assert!(!c.orders.is_empty());
                if !c.controls.is_empty() {
                    assert!(c.orders.iter().any(|(_, a)| *a == Agreement::Strict));
                }
                if c.clock_test {
                    assert!(c.max_rate() <= SLOW_RATE);
                }
            }
            // Every control runs somewhere.
            for control in CONTROLS {
                assert!(suite.cases.iter().any(|c| c.controls.contains(&control)));
            }
        }
    }
}
