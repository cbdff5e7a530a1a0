//! The faithful sweep engine (docs/model.md M5): the paper's algorithm, step by
//! step, with the three visiting orders.
//!
//! Cost of one sweep: `cells` shuffles all n0 cells (O(n0)) and lets each
//! cluster act once; `clusters` shuffles the N clusters (O(N)); `random`
//! makes about N attempts. Each action is one call into [`crate::model::rules`].
//! When no cluster can change any more (zero total rate) the engine jumps to
//! the requested time instead of drawing stay-puts forever.

use super::clock::{attempt_duration, snap};
use super::{Engine, OnAction, Reached, SimRng, is_absorbing};
use crate::model::params::Order;
use crate::model::rates::Decision;
use crate::model::rules::{Model, Physics, perform};
use crate::model::state::{InvariantError, State};
use rand::RngExt;
use rand::distr::uniform::{UniformSampler, UniformUsize};
use std::ops::ControlFlow;

/// Sweep engine state: the clock and reusable buffers.
#[derive(Clone, Debug)]
pub struct Sweep<P = Model> {
    physics: P,
    order: Order,
    time: f64,
    /// Sweep stamp per cluster id: equal to `stamp` once it acted.
    acted: Vec<u64>,
    stamp: u64,
    perm: Vec<u32>,
}

impl Sweep {
    /// The model's sweep engine for `state`, starting at `time` (an integer
    /// except for the `random` order).
    pub fn new(state: &State, time: f64) -> Sweep {
        Sweep::with_physics(state, time, Model::new(&state.params))
    }
}

impl<P: Physics> Sweep<P> {
    /// A sweep engine acting through `physics`.
    pub fn with_physics(state: &State, time: f64, physics: P) -> Sweep<P> {
        Sweep {
            physics,
            order: state.params.order,
            time,
            acted: vec![0; state.clusters.id_bound()],
            stamp: 0,
            perm: Vec::new(),
        }
    }

    /// Shuffles `self.perm` uniformly (Fisher-Yates).
    fn shuffle(&mut self, rng: &mut SimRng) {
        for i in (1..self.perm.len()).rev() {
            // `rng.random_range(0..=i)` by the sampler it calls, so the same
            // numbers: called directly, the draw is inlined into this loop,
            // which the generic call was not always (the sweep of the
            // `cells` order spends a third of its time here late in a run).
            let j = UniformUsize::sample_single_inclusive(0, i, rng).expect("0 <= i");
            self.perm.swap(i, j);
        }
    }

    /// One sweep in `cells` or `clusters` order. Returns false when the
    /// callback asked to stop (the sweep is still completed).
    fn sweep(&mut self, state: &mut State, rng: &mut SimRng, on_action: &mut OnAction<'_>) -> bool {
        self.stamp += 1;
        let mut go_on = true;
        self.perm.clear();
        let by_cells = self.order == Order::Cells;
        if by_cells {
            self.perm.extend(0..state.clusters.cells() as u32);
        } else {
            self.perm.extend(state.clusters.alive().iter().copied());
        }
        self.shuffle(rng);
        for i in 0..self.perm.len() {
            let (id, chosen) = if by_cells {
                let cell = self.perm[i];
                (state.clusters.cluster_of(cell), Some(cell))
            } else {
                let id = self.perm[i];
                if !state.clusters.is_alive(id) {
                    continue;
                }
                (id, None)
            };
            if self.acted[id as usize] == self.stamp {
                continue;
            }
            self.acted[id as usize] = self.stamp;
            let decision = self.physics.decide_sweep(state.clusters.size(id), rng);
            let action = perform(state, &self.physics, id, chosen, decision, rng);
            // A merged cluster counts as acted: one of its parts just did.
            self.acted[action.merge.survivor as usize] = self.stamp;
            go_on &= on_action(state, &action).is_continue();
        }
        go_on
    }

    /// Random sequential attempts until the clock reaches `until` or the
    /// callback asks to stop.
    fn random(
        &mut self,
        state: &mut State,
        rng: &mut SimRng,
        until: f64,
        on_action: &mut OnAction<'_>,
    ) -> Reached {
        while self.time < until {
            let alive = state.clusters.alive();
            let n_clusters = alive.len();
            let id = alive[rng.random_range(0..n_clusters)];
            let decision = self.physics.decide_sweep(state.clusters.size(id), rng);
            let action = perform(state, &self.physics, id, None, decision, rng);
            self.time = snap(self.time + attempt_duration(n_clusters));
            if decision != Decision::Stay && on_action(state, &action) == ControlFlow::Break(()) {
                return Reached::Stopped;
            }
            if action.changed() && is_absorbing(state, &self.physics) {
                self.time = until;
            }
        }
        Reached::Target
    }
}

impl<P: Physics> Engine for Sweep<P> {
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
        if is_absorbing(state, &self.physics) {
            self.time = self.time.max(until);
            return Reached::Target;
        }
        if self.order == Order::Random {
            return self.random(state, rng, until, on_action);
        }
        while self.time < until {
            let go_on = self.sweep(state, rng, on_action);
            self.time += 1.0;
            if !go_on {
                return Reached::Stopped;
            }
            if is_absorbing(state, &self.physics) {
                self.time = self.time.max(until);
            }
        }
        Reached::Target
    }

    /// The sweep engine keeps nothing between sweeps but its clock.
    fn check_invariants(&self, _state: &State) -> Result<(), InvariantError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::engine::{EngineKind, Simulation};
    use crate::model::params::Params;

    /// N clusters that never merge within the sweep: exactly N attempts per
    /// sweep, for an N whose float sum of 1/N falls short of 1 (29).
    #[test]
    fn random_order_makes_exactly_n_attempts_per_sweep() {
        assert!((0..29).map(|_| 1.0 / 29.0).sum::<f64>() < 1.0);
        let sets = ["L=400", "n0=29", "order=random", "deposition=non-touching"].map(String::from);
        let params = Params::from_sources(None, &sets).unwrap();
        let mut sim = Simulation::new(&params, EngineKind::Sweep).unwrap();
        for sweep in 1..=3u64 {
            sim.advance(sweep as f64);
            assert_eq!(sim.time(), sweep as f64);
            assert_eq!(sim.state.counters.merges, 0, "precondition: no merge");
            assert_eq!(sim.state.counters.actions, 29 * sweep);
        }
    }
}
