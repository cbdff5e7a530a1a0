//! Engines advance a [`State`] in time; they differ only in *who acts when*.
//!
//! The physics of an action lives in [`crate::rules`]; an engine chooses the
//! acting cluster and advances the clock. Both engines implement
//! [`Engine::advance`], which moves the state from the engine's current time
//! to a requested sweep time and reports every simulated action to a
//! callback. The driver ([`crate::driver`]) owns the time loop.
//!
//! **The clock.** Time is measured in sweeps everywhere (MODEL.md M5, M8):
//! one unit of the event-driven engine's continuous time is one sweep
//! ([`SWEEPS_PER_TIME_UNIT`]), because each cluster carries a Poisson clock
//! of rate 1 per sweep. The sweep engine's time is the number of completed
//! sweeps (fractional inside a sweep of the `random` order, which advances by
//! 1/N per attempt).

pub mod kmc;
pub mod sweep;

use crate::rules::Action;
use crate::state::State;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// The one mapping between continuous event time and sweeps (M8).
pub const SWEEPS_PER_TIME_UNIT: f64 = 1.0;

/// The random number generator used everywhere.
pub type SimRng = Xoshiro256PlusPlus;

/// Which engine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum EngineKind {
    /// Event-driven kinetic Monte Carlo (M8), the default.
    Kmc,
    /// The paper's sweeps (M5), the ground truth.
    Sweep,
}

impl std::fmt::Display for EngineKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            EngineKind::Kmc => "kmc",
            EngineKind::Sweep => "sweep",
        })
    }
}

/// Callback after each simulated action; `Break` asks the engine to stop at
/// its next safe point (after this event for `kmc`, at the end of the current
/// sweep for `sweep`), from where it can be continued exactly.
pub type OnAction<'a> = dyn FnMut(&State, &Action) -> ControlFlow<()> + 'a;

/// Where [`Engine::advance`] stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reached {
    /// The requested time.
    Target,
    /// The callback asked to stop; the engine's time is where it stopped.
    Stopped,
}

/// Common interface of both engines.
pub trait Engine {
    /// Which engine this is.
    fn kind(&self) -> EngineKind;
    /// Current time in sweeps.
    fn time(&self) -> f64;
    /// Advances `state` until time `until` (sweeps, >= `time()`), calling
    /// `on_action` after every simulated action.
    fn advance(
        &mut self,
        state: &mut State,
        rng: &mut SimRng,
        until: f64,
        on_action: &mut OnAction<'_>,
    ) -> Reached;
}

/// Either engine, chosen at run time.
#[derive(Clone, Debug)]
pub enum AnyEngine {
    /// See [`kmc::Kmc`].
    Kmc(kmc::Kmc),
    /// See [`sweep::Sweep`].
    Sweep(sweep::Sweep),
}

impl AnyEngine {
    /// A fresh engine of `kind` for `state` at time `time`.
    pub fn new(kind: EngineKind, state: &State, time: f64) -> AnyEngine {
        match kind {
            EngineKind::Kmc => AnyEngine::Kmc(kmc::Kmc::new(state, time)),
            EngineKind::Sweep => AnyEngine::Sweep(sweep::Sweep::new(state, time)),
        }
    }

    /// Compares the engine's incremental bookkeeping with a recomputation
    /// from `state` (the event-driven engine's rate catalogue; the sweep
    /// engine keeps nothing between sweeps). Used by `--check-invariants`.
    pub fn check_invariants(&self, state: &State) -> Result<(), String> {
        match self {
            AnyEngine::Kmc(e) => e.check_invariants(state),
            AnyEngine::Sweep(_) => Ok(()),
        }
    }

    fn inner(&mut self) -> &mut dyn Engine {
        match self {
            AnyEngine::Kmc(e) => e,
            AnyEngine::Sweep(e) => e,
        }
    }
}

impl Engine for AnyEngine {
    fn kind(&self) -> EngineKind {
        match self {
            AnyEngine::Kmc(_) => EngineKind::Kmc,
            AnyEngine::Sweep(_) => EngineKind::Sweep,
        }
    }
    fn time(&self) -> f64 {
        match self {
            AnyEngine::Kmc(e) => e.time(),
            AnyEngine::Sweep(e) => e.time(),
        }
    }
    fn advance(
        &mut self,
        state: &mut State,
        rng: &mut SimRng,
        until: f64,
        on_action: &mut OnAction<'_>,
    ) -> Reached {
        self.inner().advance(state, rng, until, on_action)
    }
}

/// Whether no action can change the state any more: every cluster has zero
/// rate (M8's absorbing case). O(N).
pub fn is_absorbing(state: &State) -> bool {
    let c = &state.clusters;
    c.alive()
        .iter()
        .all(|&id| state.physics.rate(c.size(id)) == 0.0)
}
