//! The driver owns the time loop: it advances the engine from stop to stop
//! (sample times, progress ticks, checkpoint times), calls the observers at
//! sample times, saves periodic checkpoints, checks invariants when asked and
//! honours a stop request. Engines only advance the state to a requested time.
//!
//! Advancing to an intermediate time never changes a trajectory: the sweep
//! engine stops between sweeps and the event-driven engine keeps its pending
//! event, so progress ticks, samples and checkpoints are free of side effects.
//! A stop requested through [`RunOptions::stop`] (a signal) or an invariant
//! check takes effect at the engine's next safe point: after the current
//! event for `kmc`, at the end of the current sweep for `sweep` (after the
//! current attempt in its `random` order); a simulation stopped there
//! continues exactly as if it had never stopped.

use crate::engine::{Engine, Simulation};
use crate::model::state::{InvariantError, State};
use std::collections::BTreeSet;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

/// Something that records the state at sample times.
pub trait Observer {
    /// Called once per sample time, with the state after the last action at
    /// or before `t`.
    fn observe(&mut self, t: u64, state: &State) -> std::io::Result<()>;

    /// Writes out whatever `observe` left pending (an observer may finish a
    /// record after `observe` returned, see `run::observers::Timeseries`).
    /// [`run`] calls it before every checkpoint and before it returns, so a
    /// checkpoint at time t always follows every record up to t on disk.
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The one time filter: an observer that fires only at its own subset of
/// the run's stop times (for example the `--samples` schedule, when
/// snapshots add other stops).
pub struct AtTimes<O> {
    times: BTreeSet<u64>,
    inner: O,
}

impl<O: Observer> AtTimes<O> {
    /// `inner`, called only at `times`.
    pub fn new(times: impl IntoIterator<Item = u64>, inner: O) -> Self {
        AtTimes {
            times: times.into_iter().collect(),
            inner,
        }
    }
}

impl<O: Observer> Observer for AtTimes<O> {
    fn observe(&mut self, t: u64, state: &State) -> std::io::Result<()> {
        if self.times.contains(&t) {
            self.inner.observe(t, state)
        } else {
            Ok(())
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<O> AtTimes<O> {
    /// The wrapped observer.
    pub fn into_inner(self) -> O {
        self.inner
    }

    /// The wrapped observer (read-only).
    pub fn inner(&self) -> &O {
        &self.inner
    }
}

/// The sorted union of sample times and extra stop times (snapshots,
/// per-cluster tables), for [`run`].
pub fn stop_times(samples: &[u64], extra: &[u64]) -> Vec<u64> {
    let mut all: Vec<u64> = samples.iter().chain(extra).copied().collect();
    all.sort_unstable();
    all.dedup();
    all
}

/// How [`run`] behaves besides sampling.
pub struct RunOptions<'a, E = crate::engine::AnyEngine> {
    /// Recompute the whole state every K simulated actions.
    pub check_invariants: Option<u64>,
    /// Set (by a signal handler) to stop at the next safe point.
    pub stop: Option<&'a AtomicBool>,
    /// Progress reporting, called with the current time after each stop.
    pub progress: Option<&'a dyn Fn(f64)>,
    /// Number of intermediate stops between samples for progress reports
    /// (time-based; 0 = only at samples).
    pub progress_ticks: u64,
    /// Periodic checkpoints (`--checkpoint-every`); `None` = none.
    pub checkpoints: Option<Checkpoints<'a, E>>,
}

impl<E> Default for RunOptions<'_, E> {
    fn default() -> Self {
        RunOptions {
            check_invariants: None,
            stop: None,
            progress: None,
            progress_ticks: 0,
            checkpoints: None,
        }
    }
}

/// Periodic checkpoints requested from [`run`]. The driver decides when;
/// `save` decides how (see [`crate::io::checkpoint`]).
pub struct Checkpoints<'a, E> {
    /// Interval in sweeps (>= 1): a checkpoint at every multiple of it.
    pub every: u64,
    /// Saves the simulation as the checkpoint of sweep time `t`.
    pub save: &'a dyn Fn(u64, &Simulation<E>) -> std::io::Result<()>,
}

impl<E> Clone for Checkpoints<'_, E> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<E> Copy for Checkpoints<'_, E> {}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunEnd {
    /// Every sample time was reached.
    Finished,
    /// A stop was requested; the simulation is at a safe point at this time.
    Interrupted(f64),
}

/// Errors of [`run`].
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// `--check-invariants` found a mismatch.
    #[error("after action {action} at t = {time} sweeps: {error}")]
    Invariant {
        /// Index of the action (1-based) after which it was found.
        action: u64,
        /// Time in sweeps.
        time: f64,
        /// What differed.
        error: InvariantError,
    },
    /// An observer failed to write.
    #[error("writing output: {0}")]
    Io(#[from] std::io::Error),
}

/// Runs `sim` through the sample times `times` (sorted). Samples at or before
/// the current time are skipped, except that a sample at exactly the current
/// time is taken when `sample_now` is set (a fresh run's t = 0).
///
/// Periodic checkpoints ([`RunOptions::checkpoints`]) are saved at every
/// multiple of their interval after the current time, after that time's
/// sample when it is one: a checkpoint at time t therefore always follows
/// every sample at or before t, which is what a resume relies on. A stop
/// request is honoured at the engine's next safe point (see
/// [`crate::engine::OnAction`]).
pub fn run<E: Engine>(
    sim: &mut Simulation<E>,
    times: &[u64],
    sample_now: bool,
    observers: &mut [&mut dyn Observer],
    opts: &RunOptions<'_, E>,
) -> Result<RunEnd, RunError> {
    let start = sim.time();
    let t_end = times.last().copied().unwrap_or(0) as f64;
    let tick = if opts.progress_ticks > 0 {
        ((t_end - start) / opts.progress_ticks as f64)
            .max(1.0)
            .floor()
    } else {
        f64::INFINITY
    };
    let every = opts.checkpoints.map(|c| c.every.max(1) as f64);
    // The first checkpoint time strictly after `t`.
    let next_checkpoint = |t: f64| every.map_or(f64::INFINITY, |e| ((t / e).floor() + 1.0) * e);
    let save = |t: f64, sim: &Simulation<E>, observers: &mut [&mut dyn Observer]| {
        if let Some(c) = opts.checkpoints {
            flush_all(observers)?;
            (c.save)(t as u64, sim)?;
        }
        Ok::<(), RunError>(())
    };
    let stop_requested = || opts.stop.is_some_and(|f| f.load(Ordering::Relaxed));
    let mut actions: u64 = 0;
    if opts.check_invariants.is_some() {
        check_everything(sim, actions)?;
    }
    for &t in times {
        let tf = t as f64;
        if tf < start || (tf == start && !sample_now) {
            continue;
        }
        while sim.time() < tf {
            // tick >= 1 and checkpoints lie after now: the stop is ahead.
            let checkpoint = next_checkpoint(sim.time());
            let stop_at = (sim.time() + tick).floor().min(tf).min(checkpoint);
            let mut failure: Option<(u64, InvariantError)> = None;
            let mut engine_check_due = false;
            sim.advance_with(stop_at, &mut |state, _| {
                if failure.is_some() {
                    return ControlFlow::Break(());
                }
                actions += 1;
                if let Some(k) = opts.check_invariants
                    && actions.is_multiple_of(k)
                {
                    if let Err(error) = state.check_invariants() {
                        failure = Some((actions, error));
                        return ControlFlow::Break(());
                    }
                    // The engine's own tables are checked by the driver,
                    // once the engine has stopped at its next safe point.
                    engine_check_due = true;
                    return ControlFlow::Break(());
                }
                if stop_requested() {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            });
            if let Some((action, error)) = failure {
                // The records so far are valid: written out, best effort
                // (the mismatch is the error to report).
                let _ = flush_all(observers);
                return Err(RunError::Invariant {
                    action,
                    time: sim.time(),
                    error,
                });
            }
            if engine_check_due && let Err(e) = check_everything(sim, actions) {
                let _ = flush_all(observers);
                return Err(e);
            }
            if let Some(p) = opts.progress {
                p(sim.time());
            }
            // Reached, or passed by the sweep that a stop request (or an
            // invariant check) let finish: the state is the one an
            // uninterrupted run has at this checkpoint either way.
            if sim.time() >= checkpoint && checkpoint < tf {
                save(checkpoint, sim, observers)?;
            }
            if stop_requested() && sim.time() < tf {
                flush_all(observers)?;
                return Ok(RunEnd::Interrupted(sim.time()));
            }
        }
        for obs in observers.iter_mut() {
            obs.observe(t, &sim.state)?;
        }
        if tf > start && every.is_some_and(|e| tf % e == 0.0) {
            save(tf, sim, observers)?;
        }
        if stop_requested() && tf < t_end {
            flush_all(observers)?;
            return Ok(RunEnd::Interrupted(sim.time()));
        }
    }
    flush_all(observers)?;
    Ok(RunEnd::Finished)
}

/// [`Observer::flush`] of every observer, in order; the first error.
fn flush_all(observers: &mut [&mut dyn Observer]) -> std::io::Result<()> {
    observers.iter_mut().try_for_each(|o| o.flush())
}

/// The full recomputation of `--check-invariants`: the state and the
/// engine's tables ([`Simulation::check_invariants`]).
fn check_everything<E: Engine>(sim: &Simulation<E>, action: u64) -> Result<(), RunError> {
    sim.check_invariants().map_err(|error| RunError::Invariant {
        action,
        time: sim.time(),
        error,
    })
}
