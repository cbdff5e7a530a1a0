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
//! # Files
//!
//! `suite` (the cases and the two matrices), `observables` (what is
//! compared, and the bounds), `ensemble` (running one ensemble), `result`
//! ([`run_suite`] and [`SuiteResult`]), [`compare`] (the tests of one
//! comparison), [`stats`] (the statistical tests), [`report`] (the files
//! written) and [`controls`] (the wrong engines).
//!
//! Cost: each replica is one run of the time series
//! ([`crate::run::ensemble::run_replica`]) plus one run of the event-count
//! series up to its last threshold (stopping there); the replicas of an
//! ensemble run in parallel and their results do not depend on the number
//! of threads; the statistics cost milliseconds.

pub mod compare;
pub mod controls;
mod ensemble;
mod observables;
pub mod report;
mod result;
pub mod stats;
mod suite;

pub use controls::{BETA_FACTOR, CONTROLS, Control};
pub use ensemble::{Candidate, Ensemble, run_ensemble};
pub use observables::{
    BOUNDS, Bound, CLOCK_OBSERVABLES, CUMULATIVE, DIST_OBSERVABLES, EVENT_OBSERVABLES,
    MEAN_OBSERVABLES, bound_of, event_values,
};
pub use result::{RunSuiteOptions, SuiteResult, run_suite};
pub use suite::CANDIDATES;
pub use suite::{ALPHA, Agreement, BOUND_FROM, Case, EQUAL_FROM, SLOW_RATE, Suite, full, quick};
