//! The event-driven engine (docs/model.md M8): per-cluster rates, Gillespie
//! selection, continuous time in sweeps.
//!
//! Every cluster carries a Poisson clock of rate 1 per sweep, and only ticks
//! that are not certainly "stay put" are simulated: cluster k fires at rate
//! a(n_k) = p_move + p_roll ([`Physics::rate`]). The clusters are filed in a
//! [`Selection`] under their size, with weight a(n) (all clusters of one size
//! share one rate); waiting times come from a [`Clock`] with the total rate
//! R. The chosen cluster acts through [`crate::model::rules`], conditioned
//! on not staying put.
//!
//! The engine is generic over its physics, selection and clock; the
//! production engine is [`Kmc`] with the defaults (the model,
//! [`SizeClasses`], [`Poisson`]), and the validation suite's controls swap
//! one of the three.
//!
//! Only merges change sizes, so an event without a merge costs no selection
//! update at all.
//!
//! Sampling: the pending next event is kept between calls to
//! [`Engine::advance`], so stopping at a sample time (or at t_max) and
//! continuing gives exactly the uninterrupted trajectory. With R = 0 the
//! clock jumps to the requested time.

use super::catalogue::{PartsError, SizeClasses};
use super::clock::{Clock, Poisson};
use super::select::Selection;
use super::{Engine, OnAction, Reached, SimRng};
use crate::model::rules::{Action, Model, Physics, perform};
use crate::model::state::{InvariantError, State};
use std::ops::ControlFlow;

/// Event-driven engine state: the selection, the clock and the pending
/// next event.
#[derive(Clone, Debug)]
pub struct Kmc<P = Model, S = SizeClasses, C = Poisson> {
    physics: P,
    selection: S,
    clock: C,
    time: f64,
    /// Absolute time of the next event, once drawn (infinite when R = 0).
    next_event: Option<f64>,
}

/// Why [`Kmc::restore`] refused saved engine data.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum RestoreError {
    /// The saved classes are not self-consistent.
    #[error(transparent)]
    Parts(#[from] PartsError),
    /// The saved classes do not describe the state.
    #[error("{0}")]
    State(String),
}

/// Files every living cluster of `state` under its size with weight a(n).
fn file_all<P: Physics, S: Selection>(state: &State, physics: &P) -> S {
    let c = &state.clusters;
    let mut sel = S::with_capacity(c.id_bound(), c.cells());
    for &id in c.alive() {
        let n = c.size(id);
        sel.update(id, n, physics.rate(n));
    }
    sel
}

impl Kmc {
    /// The model's engine for `state` at `time`; the first waiting time is
    /// drawn on the first call to `advance`.
    pub fn new(state: &State, time: f64) -> Kmc {
        Kmc::with_parts(state, time, Model::new(&state.params), Poisson)
    }

    /// Like [`Kmc::new`], with a pending next event carried over (exact
    /// continuation from a checkpoint).
    pub fn with_pending(state: &State, time: f64, next_event: Option<f64>) -> Kmc {
        Kmc {
            next_event,
            ..Kmc::new(state, time)
        }
    }

    /// An engine continuing exactly from saved parts: the selection in its
    /// saved order ([`SizeClasses::to_parts`]), the clock and the pending
    /// event. Fails when the saved classes do not fit `state`.
    pub fn restore(
        state: &State,
        time: f64,
        next_event: Option<f64>,
        parts: Vec<(usize, Vec<u32>)>,
    ) -> Result<Kmc, RestoreError> {
        let physics = Model::new(&state.params);
        let c = &state.clusters;
        let selection =
            SizeClasses::from_parts(parts, c.id_bound(), c.cells(), |n| physics.rate(n))?;
        let kmc = Kmc {
            physics,
            selection,
            clock: Poisson,
            time,
            next_event,
        };
        kmc.check_filing(state)
            .map_err(|e| RestoreError::State(e.0))?;
        Ok(kmc)
    }

    /// The selection (read-only; checkpoints save its orders).
    pub fn selection(&self) -> &SizeClasses {
        &self.selection
    }
}

impl<P: Physics, S: Selection, C: Clock> Kmc<P, S, C> {
    /// An engine with the given physics, selection type and clock (the
    /// validation suite's controls), for `state` at `time`.
    pub fn with_parts(state: &State, time: f64, physics: P, clock: C) -> Kmc<P, S, C> {
        Kmc {
            selection: file_all(state, &physics),
            physics,
            clock,
            time,
            next_event: None,
        }
    }

    /// The pending next event time, if drawn.
    pub fn next_event(&self) -> Option<f64> {
        self.next_event
    }

    /// Total event rate R per sweep.
    pub fn total_rate(&self) -> f64 {
        self.selection.total()
    }

    /// Whether the selection files exactly the living clusters of positive
    /// rate, each under its size with weight a(n), bit for bit.
    fn check_filing(&self, state: &State) -> Result<(), InvariantError> {
        let c = &state.clusters;
        let filed = self.selection.filed();
        for &(id, key, weight) in &filed {
            if id as usize >= c.id_bound() || !c.is_alive(id) {
                return Err(InvariantError(format!(
                    "cluster {id} is filed but not alive"
                )));
            }
            let n = c.size(id);
            if key != n {
                return Err(InvariantError(format!(
                    "cluster {id} of size {n} filed under size {key}"
                )));
            }
            let rate = self.physics.rate(n);
            if weight.to_bits() != rate.to_bits() {
                return Err(InvariantError(format!(
                    "size class {n} has rate {weight}, recomputed {rate}"
                )));
            }
        }
        let expected = c
            .alive()
            .iter()
            .filter(|&&id| self.physics.rate(c.size(id)) > 0.0)
            .count();
        if expected != filed.len() {
            let missing = c
                .alive()
                .iter()
                .find(|&&id| {
                    self.physics.rate(c.size(id)) > 0.0
                        && filed.binary_search_by_key(&id, |e| e.0).is_err()
                })
                .copied();
            return Err(InvariantError(match missing {
                Some(id) => format!(
                    "cluster {id} of size {} and positive rate is not filed",
                    c.size(id)
                ),
                None => format!("{} clusters filed, {expected} expected", filed.len()),
            }));
        }
        Ok(())
    }

    /// Performs one event at the current time (the cluster is picked by
    /// rate); `None` when the total rate is zero.
    pub fn step(&mut self, state: &mut State, rng: &mut SimRng) -> Option<Action> {
        let id = self.selection.pick(rng)?;
        let n = state.clusters.size(id);
        let decision = self.physics.decide_event(n, rng);
        let action = perform(state, &self.physics, id, None, decision, rng);
        // Only merges change sizes, hence rates.
        if !action.merge.absorbed.is_empty() {
            for &gone in &action.merge.absorbed {
                self.selection.update(gone, 0, 0.0);
            }
            let survivor = action.merge.survivor;
            let n = state.clusters.size(survivor);
            self.selection.update(survivor, n, self.physics.rate(n));
        }
        Some(action)
    }
}

impl<P: Physics, S: Selection, C: Clock> Engine for Kmc<P, S, C> {
    fn time(&self) -> f64 {
        self.time
    }

    fn advance(
        &mut self,
        state: &mut State,
        rng: &mut SimRng,
        until: f64,
        on_action: &mut OnAction<'_>,
    ) -> Reached {
        loop {
            let next = match self.next_event {
                Some(t) => t,
                None => {
                    let t = self.time + self.clock.waiting_time(self.selection.total(), rng);
                    self.next_event = Some(t);
                    t
                }
            };
            if next > until {
                self.time = self.time.max(until);
                return Reached::Target;
            }
            self.time = next;
            self.next_event = None;
            let Some(action) = self.step(state, rng) else {
                continue;
            };
            if on_action(state, &action) == ControlFlow::Break(()) {
                return Reached::Stopped;
            }
        }
    }

    /// Compares the incrementally kept selection with `state`: every living
    /// cluster of positive rate filed once, under its current size, with the
    /// rate of that size, and nothing else; then the selection's own links.
    /// O(N + id bound).
    fn check_invariants(&self, state: &State) -> Result<(), InvariantError> {
        self.check_filing(state)?;
        self.selection.check()
    }
}
