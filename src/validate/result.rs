//! Running a whole suite, and what it produced: every faithful comparison
//! and every control comparison, with the verdict of the suite.
//!
//! For each case: one ensemble of each event-driven engine (the candidates:
//! `kmc`, with rejection-free rolling, and `kmc-attempts`, see
//! [`super::suite::CANDIDATES`]), one sweep ensemble per reference order, one ensemble per
//! control of the case; then every (reference, candidate) comparison
//! ([`compare::compare`]). Cost: that of the ensembles (see
//! [`super::ensemble`]); the tests take milliseconds.

use super::compare::{self, Comparison, ControlSummary};
use super::controls::CONTROLS;
use super::ensemble::{Candidate, run_ensemble};
use super::suite::{Agreement, CANDIDATES, Suite};
use crate::engine::EngineKind;
use crate::model::state::StateError;
use std::time::Instant;

/// Options of [`run_suite`].
#[derive(Clone, Copy, Debug, Default)]
pub struct RunSuiteOptions {
    /// Worker threads (0 = rayon's default).
    pub threads: usize,
}

/// Everything a suite produced: the comparisons and, per control, its
/// comparisons (which hold the ensembles' means for the figures).
#[derive(Clone, Debug)]
pub struct SuiteResult {
    /// The suite that ran.
    pub suite: Suite,
    /// Faithful comparisons.
    pub comparisons: Vec<Comparison>,
    /// Control comparisons, in case order then [`CONTROLS`] order within a
    /// case.
    pub controls: Vec<Comparison>,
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

    /// Per-control summaries, in [`CONTROLS`] order (controls that ran).
    pub fn control_summaries(&self) -> Vec<ControlSummary> {
        CONTROLS
            .iter()
            .filter_map(|c| {
                let comps: Vec<&Comparison> = self
                    .controls
                    .iter()
                    .filter(|x| x.control == Some(*c))
                    .collect();
                (!comps.is_empty()).then(|| ControlSummary::of(*c, &comps))
            })
            .collect()
    }
}

/// Runs `suite` (module docs). `progress` is called with a line of text
/// after each ensemble.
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
        let mut candidates = Vec::new();
        for kind in CANDIDATES {
            let ensemble = run_ensemble(
                kind.name(),
                &Candidate::Engine(kind),
                &case.params,
                case,
                candidate_range.clone(),
                opts.threads,
            )?;
            progress(&format!(
                "{}: {kind} ({:.1} s)",
                case.name, ensemble.wall_seconds
            ));
            candidates.push(ensemble);
        }
        let mut strict_refs = Vec::new();
        for &(order, agreement) in &case.orders {
            let mut p = case.params.clone();
            p.order = order;
            let label = format!("sweep-{order}");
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
            for candidate in &candidates {
                comparisons.push(compare::compare(
                    case, agreement, &sweep, candidate, None, alpha,
                ));
            }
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
