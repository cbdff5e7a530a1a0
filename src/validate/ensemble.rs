//! Running one ensemble: the replicas of one candidate (an engine of the
//! model, or a control) on one parameter set, laid out per observable for
//! the tests.
//!
//! Replica k is [`Candidate::simulation`]`(k)`, run by the crate's one
//! replica runner ([`run_replica`], in parallel by [`par_replicas`]), so the
//! data depend only on (candidate, parameters, k), never on the number of
//! threads. Cost: per replica, one run of the time series up to t_max plus
//! one run up to the last accepted-action threshold (stopping there).

use super::controls::{BoxedEngine, Control};
use super::observables::{EVENT_OBSERVABLES, event_values};
use super::suite::Case;
use crate::engine::{AnyEngine, EngineKind, Simulation};
use crate::model::params::Params;
use crate::model::state::{State, StateError};
use crate::observe::series::{Column, Sample};
use crate::run::driver::Observer;
use crate::run::ensemble::{Collect, par_replicas, run_replica};
use indexmap::IndexMap;
use std::ops::{ControlFlow, Range};
use std::time::Instant;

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

/// Per-replica data of one ensemble, laid out for the tests.
#[derive(Clone, Debug)]
pub struct Ensemble {
    /// What ran (for reports).
    pub label: String,
    /// Sample times.
    pub times: Vec<u64>,
    /// Every column of [`Sample`], in file order:
    /// `columns[column][time index][replica]` (NaN where undefined).
    pub columns: IndexMap<Column, Vec<Vec<f64>>>,
    /// Times of the size distributions.
    pub dist_times: Vec<u64>,
    /// `sizes[dist time index][replica]`: every cluster's size.
    pub sizes: Vec<Vec<Vec<u32>>>,
    /// Accepted-action thresholds.
    pub thresholds: Vec<u64>,
    /// `events[column][threshold index][replica]` for [`EVENT_OBSERVABLES`]
    /// (NaN where the replica did not reach the threshold by t_max).
    pub events: IndexMap<Column, Vec<Vec<f64>>>,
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

    /// The values of `column` at time index `i`.
    pub fn at(&self, column: Column, i: usize) -> &[f64] {
        &self.columns[&column][i]
    }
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

/// [`event_values`] at the moments the accepted-action count (moves +
/// rolls) reaches each threshold; the run stops at its next safe point after
/// the last one (or at t_max). NaN rows for thresholds never reached.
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
                rows.push(event_values(state));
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

/// One replica's time series (the samples, and the size distributions at
/// the distribution times) and its event-count series.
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
/// parallel on `threads` threads (0 = rayon's default).
pub fn run_ensemble(
    label: &str,
    candidate: &Candidate,
    params: &Params,
    case: &Case,
    replicas: Range<u64>,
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
    let mut columns: IndexMap<Column, Vec<Vec<f64>>> = Column::ALL
        .iter()
        .map(|&c| (c, vec![Vec::new(); times.len()]))
        .collect();
    let mut sizes = vec![Vec::new(); dist_times.len()];
    let mut events: IndexMap<Column, Vec<Vec<f64>>> = EVENT_OBSERVABLES
        .iter()
        .map(|&c| (c, vec![Vec::new(); thresholds.len()]))
        .collect();
    for r in per_replica {
        let (samples, s, e) = r?;
        assert_eq!(samples.len(), times.len(), "one sample per time");
        for (i, sample) in samples.iter().enumerate() {
            for (column, x) in sample.values() {
                columns[&column][i].push(x);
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

#[cfg(test)]
pub(super) mod tests {
    use super::super::suite::Agreement;
    use super::*;
    use crate::model::params::{CriticalSize, Order};

    /// A case small enough for unit tests (L = 20, 12 replicas, t_max = 50).
    pub fn tiny_case() -> Case {
        let params = Params {
            l: 20,
            n0: 20,
            beta: 0.05,
            n_c: CriticalSize::Finite(10),
            t_max: 50,
            seed: 9,
            order: Order::Random,
            ..Params::default()
        };
        Case {
            name: "tiny".into(),
            params,
            orders: vec![(Order::Random, Agreement::Strict)],
            replicas: 12,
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
            assert_eq!(one.columns.len(), Column::ALL.len());
            // Sizes add up to n0; clusters never increase with events; the
            // last threshold (10^6 n0) is never reached.
            for s in one.sizes.iter().flatten() {
                assert_eq!(s.iter().sum::<u32>() as usize, case.params.n0);
            }
            let n = &one.events[&Column::Clusters];
            for r in 0..6 {
                assert!(n[0][r] >= n[1][r] && n[1][r] >= n[2][r], "{engine}: {n:?}");
                assert!(n[3][r].is_nan());
            }
        }
    }
}
