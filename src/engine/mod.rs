//! Engines advance a [`State`] in time; they differ only in *who acts when*
//! and *how time advances*.
//!
//! The physics of an action lives in [`crate::model::rules`]; an engine
//! chooses the acting cluster ([`select`]) and advances the clock
//! ([`clock`], the one place that maps event time to sweeps). Every engine
//! implements [`Engine::advance`], which moves the state from the engine's
//! current time to a requested sweep time and reports every simulated action
//! to a callback. The time loop belongs to the driver
//! ([`crate::run::driver`]).
//!
//! - [`sweep`]: the paper's algorithm, sweep by sweep (M5), the ground truth;
//! - [`kmc`]: the event-driven engine (M8), the default, with rejection-free
//!   rolling (M8.1); `kmc-attempts` is the same engine rolling every cluster
//!   by attempts.
//!
//! A [`Simulation`] is a state, its one random stream and the engine that
//! advances it; [`AnyEngine`] is the engine chosen at run time.
//!
//! Adding an engine: implement [`Engine`] over a [`crate::model::rules::Physics`],
//! add a variant to [`EngineKind`] and [`AnyEngine`], and its saved state to
//! `io::checkpoint`.

pub mod catalogue;
pub mod clock;
pub mod kmc;
pub mod select;
pub mod sweep;
pub mod tree;

use crate::model::params::Params;
use crate::model::rules::{Action, Physics};
use crate::model::state::{InvariantError, State, StateError};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// The random number generator used everywhere.
pub type SimRng = Xoshiro256PlusPlus;

/// The random stream of replica `replica` of `seed`: Xoshiro256++ seeded
/// from `seed`, advanced by `replica` calls of `jump()` (2^128 steps each),
/// so replicas never overlap.
pub fn replica_stream(seed: u64, replica: u64) -> SimRng {
    let mut rng = SimRng::seed_from_u64(seed);
    for _ in 0..replica {
        rng.jump();
    }
    rng
}

/// Which engine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum EngineKind {
    /// Event-driven kinetic Monte Carlo (M8) with rejection-free rolling
    /// (M8.1), the default.
    Kmc,
    /// Event-driven kinetic Monte Carlo (M8) whose clusters all roll by
    /// attempts (the engine before M8.1).
    KmcAttempts,
    /// The paper's sweeps (M5), the ground truth.
    Sweep,
}

impl EngineKind {
    /// Every engine.
    pub const ALL: [EngineKind; 3] = [EngineKind::Kmc, EngineKind::KmcAttempts, EngineKind::Sweep];

    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::Kmc => "kmc",
            EngineKind::KmcAttempts => "kmc-attempts",
            EngineKind::Sweep => "sweep",
        }
    }
}

impl std::fmt::Display for EngineKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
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

/// What every engine does.
pub trait Engine {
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

    /// Compares the engine's incremental bookkeeping with a recomputation
    /// from `state` (`--check-invariants`).
    fn check_invariants(&self, state: &State) -> Result<(), InvariantError>;
}

impl<E: Engine + ?Sized> Engine for Box<E> {
    fn time(&self) -> f64 {
        (**self).time()
    }

    fn advance(
        &mut self,
        state: &mut State,
        rng: &mut SimRng,
        until: f64,
        on_action: &mut OnAction<'_>,
    ) -> Reached {
        (**self).advance(state, rng, until, on_action)
    }

    fn check_invariants(&self, state: &State) -> Result<(), InvariantError> {
        (**self).check_invariants(state)
    }
}

/// The model's engines, chosen at run time.
#[derive(Clone, Debug)]
pub enum AnyEngine {
    /// See [`kmc::Kmc`].
    Kmc(kmc::Kmc),
    /// See [`kmc::KmcAttempts`].
    KmcAttempts(kmc::KmcAttempts),
    /// See [`sweep::Sweep`].
    Sweep(sweep::Sweep),
}

impl AnyEngine {
    /// A fresh engine of `kind` for `state` at time `time`.
    pub fn new(kind: EngineKind, state: &State, time: f64) -> AnyEngine {
        match kind {
            EngineKind::Kmc => AnyEngine::Kmc(kmc::Kmc::new(state, time)),
            EngineKind::KmcAttempts => AnyEngine::KmcAttempts(kmc::KmcAttempts::new(state, time)),
            EngineKind::Sweep => AnyEngine::Sweep(sweep::Sweep::new(state, time)),
        }
    }

    /// Which engine this is.
    pub fn kind(&self) -> EngineKind {
        match self {
            AnyEngine::Kmc(_) => EngineKind::Kmc,
            AnyEngine::KmcAttempts(_) => EngineKind::KmcAttempts,
            AnyEngine::Sweep(_) => EngineKind::Sweep,
        }
    }

    fn inner(&self) -> &dyn Engine {
        match self {
            AnyEngine::Kmc(e) => e,
            AnyEngine::KmcAttempts(e) => e,
            AnyEngine::Sweep(e) => e,
        }
    }

    fn inner_mut(&mut self) -> &mut dyn Engine {
        match self {
            AnyEngine::Kmc(e) => e,
            AnyEngine::KmcAttempts(e) => e,
            AnyEngine::Sweep(e) => e,
        }
    }
}

impl Engine for AnyEngine {
    fn time(&self) -> f64 {
        self.inner().time()
    }

    fn advance(
        &mut self,
        state: &mut State,
        rng: &mut SimRng,
        until: f64,
        on_action: &mut OnAction<'_>,
    ) -> Reached {
        self.inner_mut().advance(state, rng, until, on_action)
    }

    fn check_invariants(&self, state: &State) -> Result<(), InvariantError> {
        self.inner()
            .check_invariants(state)
            .map_err(|e| InvariantError(format!("{} engine: {}", self.kind(), e.0)))
    }
}

/// Whether no action can change the state any more: every cluster has zero
/// rate (M8's absorbing case). O(N).
pub fn is_absorbing<P: Physics>(state: &State, physics: &P) -> bool {
    let c = &state.clusters;
    c.alive().iter().all(|&id| physics.rate(c.size(id)) == 0.0)
}

/// A state, its random stream and the engine that advances it.
#[derive(Clone, Debug)]
pub struct Simulation<E = AnyEngine> {
    /// The system.
    pub state: State,
    /// The one random stream of this trajectory.
    pub rng: SimRng,
    /// The engine.
    pub engine: E,
}

impl Simulation {
    /// Deposits a fresh system (replica 0 of `params.seed`) at t = 0.
    pub fn new(params: &Params, kind: EngineKind) -> Result<Simulation, StateError> {
        Simulation::replica(params, kind, 0)
    }

    /// Replica `k` of `params.seed`: the k-th jump of the seed's stream.
    pub fn replica(params: &Params, kind: EngineKind, k: u64) -> Result<Simulation, StateError> {
        Simulation::replica_with(params, k, |state| AnyEngine::new(kind, state, 0.0))
    }

    /// Hands the state over to a fresh engine of `kind` at the current time.
    /// The event-driven engine's pending event is dropped: by the memoryless
    /// clocks of M8 the continuation has the same law.
    pub fn switch_engine(&mut self, kind: EngineKind) {
        if kind != self.engine.kind() {
            self.engine = AnyEngine::new(kind, &self.state, self.time());
        }
    }
}

impl<E: Engine> Simulation<E> {
    /// Replica `k` of `params.seed` at t = 0, advanced by the engine that
    /// `engine` builds for the deposited state.
    pub fn replica_with(
        params: &Params,
        k: u64,
        engine: impl FnOnce(&State) -> E,
    ) -> Result<Simulation<E>, StateError> {
        let mut rng = replica_stream(params.seed, k);
        let state = State::new(params, &mut rng)?;
        let engine = engine(&state);
        Ok(Simulation { state, rng, engine })
    }

    /// Current time in sweeps.
    pub fn time(&self) -> f64 {
        self.engine.time()
    }

    /// Advances to `until` with a per-action callback.
    pub fn advance_with(&mut self, until: f64, on_action: &mut OnAction<'_>) -> Reached {
        self.engine
            .advance(&mut self.state, &mut self.rng, until, on_action)
    }

    /// Advances to `until`.
    pub fn advance(&mut self, until: f64) {
        self.advance_with(until, &mut |_, _| ControlFlow::Continue(()));
    }

    /// The state's and the engine's invariants (`--check-invariants`).
    pub fn check_invariants(&self) -> Result<(), InvariantError> {
        self.state.check_invariants()?;
        self.engine.check_invariants(&self.state)
    }
}
