//! The event-driven engine (docs/model.md M8): per-cluster rates, Gillespie
//! selection, continuous time in sweeps, and rejection-free rolling (M8.1).
//!
//! Every cluster carries a Poisson clock of rate 1 per sweep, and only ticks
//! that can change the state are simulated. The events come from three
//! groups, picked by their total rates:
//! - clusters that roll by *attempts* fire at rate a(n) = p_move + p_roll
//!   ([`Physics::rate`]) and then act through [`crate::model::rules`],
//!   conditioned on not staying put: a translation, or a rolling attempt
//!   that Metropolis or the veto may still reject;
//! - clusters that roll *rejection-free* (which ones: the [`Rolling`]
//!   policy) translate at rate p_move(n), from a group of their own;
//! - their rolling moves fire directly from per-cell weights, every pick an
//!   accepted Metropolis move ([`weights`]): only a veto, decided when the
//!   move is picked, can leave the state unchanged.
//!
//! The two cluster groups are [`Selection`]s keyed by size (all clusters of
//! one size share one rate); the cell weights sit in a sum tree. Waiting
//! times come from a [`Clock`] with the total rate R of the three groups.
//!
//! The engine is generic over its physics, selection, clock and rolling
//! policy. [`Kmc`] is the default engine (`--engine kmc`: the model,
//! [`SizeClasses`], [`Poisson`], [`Immobile`]); [`KmcAttempts`]
//! (`--engine kmc-attempts`) rolls every cluster by attempts, as before
//! M8.1, and is kept as an exact engine of its own for the validation
//! suite; the suite's controls swap one of the parts.
//!
//! Sampling: the pending next event is kept between calls to
//! [`Engine::advance`], so stopping at a sample time (or at t_max) and
//! continuing gives exactly the uninterrupted trajectory. With R = 0 the
//! clock jumps to the requested time.
//!
//! Costs: an event without a merge costs no selection update; a state
//! change updates the weights within reach + 1 of each site that changed
//! ([`weights`]), a merge the weights of the merged cluster.

pub mod ahead;
mod lanes;
pub mod weights;

use super::catalogue::{PartsError, SizeClasses};
use super::clock::{Clock, Poisson};
use super::select::Selection;
use super::{Engine, OnAction, Reached, SimRng};
use crate::model::rates::Decision;
use crate::model::rules::{Action, Model, Outcome, Physics, perform, perform_roll_to};
use crate::model::state::{InvariantError, State};
use ahead::{Ahead, Draw, Look};
use rand::RngExt;
use std::ops::ControlFlow;
use weights::RollWeights;
pub use weights::{AllRolling, Attempts, Immobile, Rolling, SETTLED_MOBILE, Settling};

/// The event-driven engine (see the module docs).
#[derive(Clone, Debug)]
pub struct EventEngine<P, S, C, R> {
    physics: P,
    clock: C,
    policy: R,
    /// Clusters that roll by attempts: key n, weight a(n).
    attempts: S,
    /// Clusters that roll rejection-free and can translate: key n, weight
    /// p_move(n).
    movers: S,
    /// Per-cell weights of the rejection-free rolling moves.
    rolls: RollWeights,
    /// Whether each cluster id rolls rejection-free, and how many do.
    weighted: Vec<bool>,
    weighted_count: usize,
    /// Cells in clusters that can translate (p_move(n) > 0), which decide
    /// when the rolling policy settles ([`Rolling::settled`]).
    mobile_cells: usize,
    time: f64,
    /// Absolute time of the next event, once drawn (infinite when R = 0).
    next_event: Option<f64>,
    /// Scratch: the cells of a translating cluster.
    moved: Vec<u32>,
    /// The picks drawn ahead ([`Rolling::DRAWS_AHEAD`]).
    ahead: Ahead,
}

/// The default engine: rejection-free rolling for clusters that cannot
/// translate, once most cells are in such clusters ([`Settling`]).
pub type Kmc<P = Model, S = SizeClasses, C = Poisson> = EventEngine<P, S, C, Settling>;

/// The event-driven engine with attempt-based rolling for every cluster.
pub type KmcAttempts<P = Model, S = SizeClasses, C = Poisson> = EventEngine<P, S, C, Attempts>;

/// Why [`EventEngine::restore`] refused saved engine data.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum RestoreError {
    /// The saved classes are not self-consistent.
    #[error(transparent)]
    Parts(#[from] PartsError),
    /// The saved classes do not describe the state.
    #[error("{0}")]
    State(String),
    /// The saved picks drawn ahead are not a valid ring ([`ahead`]).
    #[error("picks drawn ahead: {0}")]
    Drawn(String),
}

/// The saved part of an event engine: the orders of its two cluster
/// selections (they decide which cluster a given random number picks) and
/// the pending event. The cell weights are a function of the state.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct EngineParts {
    /// Size classes of the attempt-rolling clusters, in pick order.
    pub attempts: Vec<(usize, Vec<u32>)>,
    /// Size classes of the rejection-free clusters that can translate.
    pub movers: Vec<(usize, Vec<u32>)>,
    /// The picks drawn ahead, oldest first ([`ahead`]): none before the
    /// first event, or [`ahead::AHEAD`].
    pub drawn: Vec<Draw>,
}

impl<R: Rolling> EventEngine<Model, SizeClasses, Poisson, R> {
    /// The model's engine for `state` at `time`; the first waiting time is
    /// drawn on the first call to `advance`.
    pub fn new(state: &State, time: f64) -> Self {
        Self::with_parts(state, time, Model::new(&state.params), Poisson)
    }

    /// An engine continuing exactly from saved parts (the selections in
    /// their saved orders), the clock and the pending event. Fails when the
    /// saved classes do not fit `state`.
    pub fn restore(
        state: &State,
        time: f64,
        next_event: Option<f64>,
        parts: EngineParts,
    ) -> Result<Self, RestoreError> {
        let physics = Model::new(&state.params);
        let c = &state.clusters;
        let (ids, keys) = (c.id_bound(), c.cells());
        let settled = saved_settled::<R>(state, &physics, &parts.attempts);
        let attempts = SizeClasses::from_parts(parts.attempts, ids, keys, |n| physics.rate(n))?;
        let movers = SizeClasses::from_parts(parts.movers, ids, keys, |n| physics.p_move(n))?;
        let mut kmc = Self::with_mode(state, time, physics, Poisson, settled);
        kmc.attempts = attempts;
        kmc.movers = movers;
        kmc.next_event = next_event;
        if !R::DRAWS_AHEAD && !parts.drawn.is_empty() {
            return Err(RestoreError::Drawn(
                "saved for an engine that draws none".to_string(),
            ));
        }
        kmc.ahead =
            Ahead::from_draws(&parts.drawn, state.lattice.sites()).map_err(RestoreError::Drawn)?;
        kmc.check_filing(state)
            .map_err(|e| RestoreError::State(e.0))?;
        Ok(kmc)
    }

    /// The saved part of the engine (checkpoints).
    pub fn to_parts(&self) -> EngineParts {
        EngineParts {
            attempts: self.attempts.to_parts(),
            movers: self.movers.to_parts(),
            drawn: self.ahead.draws(),
        }
    }
}

impl<P: Physics, S: Selection, C: Clock, R: Rolling> EventEngine<P, S, C, R> {
    /// An engine with the given physics, selection type and clock (the
    /// validation suite's controls), for `state` at `time`.
    pub fn with_parts(state: &State, time: f64, physics: P, clock: C) -> Self {
        Self::with_mode(state, time, physics, clock, None)
    }

    /// [`Self::with_parts`] with the policy settled as `saved` says, or, when
    /// it says nothing, as the policy decides for `state`.
    fn with_mode(state: &State, time: f64, physics: P, clock: C, saved: Option<bool>) -> Self {
        let c = &state.clusters;
        let (ids, keys) = (c.id_bound(), c.cells());
        let mobile = mobile_cells(state, &physics);
        let settled = saved.unwrap_or_else(|| R::settled(mobile, c.cells()));
        let mut kmc = EventEngine {
            attempts: S::with_capacity(ids, keys),
            movers: S::with_capacity(ids, keys),
            rolls: RollWeights::build::<P, R>(state, &physics, settled),
            weighted: vec![false; ids],
            weighted_count: 0,
            mobile_cells: mobile,
            physics,
            clock,
            policy: R::default(),
            time,
            next_event: None,
            moved: Vec::new(),
            ahead: Ahead::for_lattice(state.lattice.sites()),
        };
        for &id in c.alive() {
            kmc.file(state, id);
        }
        kmc
    }

    /// Files living cluster `id` in the group its mode and size call for.
    fn file(&mut self, state: &State, id: u32) {
        let n = state.clusters.size(id);
        let weighted = self.rolls.weighted::<P, R>(&self.physics, n);
        if weighted {
            self.attempts.update(id, 0, 0.0);
            self.movers.update(id, n, self.physics.p_move(n));
        } else {
            self.attempts.update(id, n, self.physics.rate(n));
            self.movers.update(id, 0, 0.0);
        }
        self.set_weighted(id, weighted);
    }

    /// Removes retired cluster `id` from every group.
    fn retire(&mut self, id: u32) {
        self.attempts.update(id, 0, 0.0);
        self.movers.update(id, 0, 0.0);
        self.set_weighted(id, false);
    }

    fn set_weighted(&mut self, id: u32, weighted: bool) {
        let was = std::mem::replace(&mut self.weighted[id as usize], weighted);
        self.weighted_count = self.weighted_count + usize::from(weighted) - usize::from(was);
    }

    /// The pending next event time, if drawn.
    pub fn next_event(&self) -> Option<f64> {
        self.next_event
    }

    /// Total event rate R per sweep: attempt clusters, translations of
    /// rejection-free clusters, and rejection-free rolling moves.
    pub fn total_rate(&self) -> f64 {
        self.attempts.total() + self.movers.total() + self.rolls.total()
    }

    /// The selection of attempt-rolling clusters (read-only).
    pub fn selection(&self) -> &S {
        &self.attempts
    }

    /// The rolling policy in force.
    pub fn policy(&self) -> R {
        self.policy
    }

    /// Whether the rolling policy has settled ([`Rolling::settled`]):
    /// before, every cluster rolls by attempts.
    pub fn settled(&self) -> bool {
        self.rolls.settled()
    }

    /// Whether the two selections file exactly the living clusters, each in
    /// the group of its mode, under its size, with the weight of that size,
    /// bit for bit; and whether the modes are flagged.
    fn check_filing(&self, state: &State) -> Result<(), InvariantError> {
        let c = &state.clusters;
        let physics = &self.physics;
        let weighted = |id: u32| self.rolls.weighted::<P, R>(physics, c.size(id));
        check_group(
            state,
            "attempt",
            &self.attempts,
            |id| !weighted(id),
            |n| physics.rate(n),
        )?;
        check_group(state, "mover", &self.movers, weighted, |n| {
            physics.p_move(n)
        })?;
        for &id in c.alive() {
            if self.weighted[id as usize] != weighted(id) {
                return Err(InvariantError(format!(
                    "cluster {id} has the wrong rolling mode"
                )));
            }
        }
        let mobile = mobile_cells(state, physics);
        if mobile != self.mobile_cells {
            return Err(InvariantError(format!(
                "{} cells counted in clusters that can translate, {mobile} found",
                self.mobile_cells
            )));
        }
        if !self.rolls.settled() && R::settled(mobile, c.cells()) {
            return Err(InvariantError(format!(
                "the rolling policy is not settled with {mobile} of {} cells in clusters that can translate",
                c.cells()
            )));
        }
        let count = self.weighted.iter().filter(|&&w| w).count();
        if count != self.weighted_count {
            return Err(InvariantError(format!(
                "{} rejection-free clusters counted, {count} flagged",
                self.weighted_count
            )));
        }
        Ok(())
    }

    /// Performs one event at the current time; `None` when the total rate
    /// is zero.
    pub fn step(&mut self, state: &mut State, rng: &mut SimRng) -> Option<Action> {
        let (a, m, w) = (
            self.attempts.total(),
            self.movers.total(),
            self.rolls.total(),
        );
        let total = a + m + w;
        if total.is_nan() || total <= 0.0 {
            return None;
        }
        let (u, bits) = if R::DRAWS_AHEAD {
            let look = Look {
                attempts: &self.attempts,
                movers: &self.movers,
                rolls: &self.rolls,
                state,
                a,
                m,
                total,
            };
            let d = self.ahead.take(rng, &look);
            (d.u * total, Some(d.bits))
        } else {
            (rng.random::<f64>() * total, None)
        };
        // Whether the acting cluster rolled rejection-free before the
        // event follows from the group it was picked from: the attempt
        // group files exactly the clusters that do not (the others with
        // weight 0, never picked), the movers and the weights only those
        // that do. (Reading the flag per cluster cost a cache miss per
        // event on a large lattice.)
        let (action, was_weighted) = if u < a || (m <= 0.0 && w <= 0.0) {
            let id = pick_in(&self.attempts, u, bits, rng)?;
            let decision = self.physics.decide_event(state.clusters.size(id), rng);
            (self.act(state, id, decision, rng), false)
        } else if u - a < m || w <= 0.0 {
            let id = pick_in(&self.movers, u - a, bits, rng)?;
            (self.act(state, id, Decision::Translate, rng), true)
        } else {
            let picked = self.rolls.pick(state, u - a - m, rng)?;
            let id = state.clusters.cluster_of(picked.cell);
            (
                perform_roll_to(
                    state,
                    &self.physics,
                    id,
                    picked.cell,
                    (picked.target, picked.dir),
                    picked.occupied,
                ),
                true,
            )
        };
        debug_assert_eq!(was_weighted, self.weighted[action.cluster as usize]);
        self.after(state, &action, was_weighted);
        Some(action)
    }

    /// Carries out `decision` for cluster `id` and remembers, when weights
    /// may need it, which cells a translation moves.
    fn act(&mut self, state: &mut State, id: u32, decision: Decision, rng: &mut SimRng) -> Action {
        self.moved.clear();
        if self.weighted_count > 0 && decision == Decision::Translate {
            self.moved.extend_from_slice(state.clusters.members(id));
        }
        perform(state, &self.physics, id, None, decision, rng)
    }

    /// Brings the groups and the weights up to date after `action`: the
    /// sites of rejection-free cells, then every weight within reach + 1 of
    /// a site that changed, and every weight of a merged cluster.
    /// `was_weighted`: whether the acting cluster rolled rejection-free
    /// before it.
    fn after(&mut self, state: &State, action: &Action, was_weighted: bool) {
        let merged = !action.merge.absorbed.is_empty();
        if merged && self.count_merge(state, action) {
            self.settle(state, action);
            return;
        }
        if merged {
            for &gone in &action.merge.absorbed {
                self.retire(gone);
            }
            self.file(state, action.merge.survivor);
        }
        if self.weighted_count == 0 && !was_weighted {
            return;
        }
        match action.outcome {
            Outcome::Rolled {
                from, target, dir, ..
            } => {
                if was_weighted {
                    self.rolls.leave(from);
                    self.rolls.reach(target);
                }
                self.rolls
                    .update_pair::<P, R>(state, &self.physics, from, dir as usize);
            }
            Outcome::Moved { dir } => {
                let back = crate::model::lattice::DIRS.len() - 1 - dir as usize;
                let from = |to: u32| {
                    state
                        .lattice
                        .neighbour(to, back)
                        .expect("a translated cell came from a site of the lattice")
                };
                if was_weighted {
                    // Every old site is left before any new one is taken:
                    // a cell may move onto the old site of another.
                    for &c in &self.moved {
                        self.rolls.leave(from(state.clusters.site_of(c)));
                    }
                    for &c in &self.moved {
                        self.rolls.reach(state.clusters.site_of(c));
                    }
                }
                self.rolls
                    .update_translated::<P, R>(state, &self.physics, &self.moved, from);
            }
            _ => {}
        }
        if merged {
            let survivor = action.merge.survivor;
            self.rolls
                .refile_cluster(state, survivor, self.weighted[survivor as usize]);
        }
        self.rolls.flush::<P, R>(state, &self.physics);
    }
}

/// The item of `selection` at `u`: by the position bits drawn ahead, when
/// there are some, else by a draw from `rng` now.
#[inline]
fn pick_in<S: Selection>(
    selection: &S,
    u: f64,
    bits: Option<u64>,
    rng: &mut SimRng,
) -> Option<u32> {
    match bits {
        Some(bits) => selection.pick_with(u, bits, rng),
        None => selection.pick_at(u, rng),
    }
}

impl<P: Physics, S: Selection, C: Clock, R: Rolling> EventEngine<P, S, C, R> {
    /// Brings the count of cells in clusters that can translate up to date
    /// after a merge (the parts are still filed under their sizes before
    /// it: a cluster that can translate has a positive rate, so it is filed
    /// in one of the groups); whether the policy settles now.
    fn count_merge(&mut self, state: &State, action: &Action) -> bool {
        let merge = &action.merge;
        for &part in merge.absorbed.iter().chain([&merge.survivor]) {
            let filed = self
                .attempts
                .key_of(part)
                .or_else(|| self.movers.key_of(part));
            if let Some(n) = filed.filter(|&n| self.physics.p_move(n) > 0.0) {
                self.mobile_cells -= n;
            }
        }
        let n = state.clusters.size(merge.survivor);
        if self.physics.p_move(n) > 0.0 {
            self.mobile_cells += n;
        }
        !self.rolls.settled() && R::settled(self.mobile_cells, state.clusters.cells())
    }

    /// Settles the rolling policy after `action`'s merge: the weights of
    /// every cell from scratch, and every living cluster filed anew, in the
    /// order of the living list (a function of the state, so a checkpoint
    /// taken later restores the same order from its saved parts).
    fn settle(&mut self, state: &State, action: &Action) {
        for &gone in &action.merge.absorbed {
            self.retire(gone);
        }
        self.rolls.settle::<P, R>(state, &self.physics);
        for &id in state.clusters.alive() {
            self.file(state, id);
        }
    }
}

/// Cells of `state` in clusters that can translate (p_move(n) > 0).
fn mobile_cells<P: Physics>(state: &State, physics: &P) -> usize {
    let c = &state.clusters;
    c.alive()
        .iter()
        .map(|&id| c.size(id))
        .filter(|&n| physics.p_move(n) > 0.0)
        .sum()
}

/// Whether saved selection parts show the policy settled: `Some` when a
/// living cluster would roll rejection-free once settled (it is then filed
/// among the attempt clusters only while unsettled), `None` when no cluster
/// tells. Checkpoints of engines that settled from the start (before
/// [`Settling`]) restore as settled, as they were written.
fn saved_settled<R: Rolling>(
    state: &State,
    physics: &impl Physics,
    attempts: &[(usize, Vec<u32>)],
) -> Option<bool> {
    let c = &state.clusters;
    let id = *c
        .alive()
        .iter()
        .find(|&&id| R::weighted(physics, c.size(id)))?;
    let n = c.size(id);
    let filed = attempts
        .iter()
        .any(|(key, ids)| *key == n && ids.contains(&id));
    Some(!filed)
}

/// Whether `sel` files exactly the living clusters that `member` selects and
/// that have a positive `weight(n)`, each under its size n with that weight,
/// bit for bit.
fn check_group<S: Selection>(
    state: &State,
    group: &str,
    sel: &S,
    member: impl Fn(u32) -> bool,
    weight: impl Fn(usize) -> f64,
) -> Result<(), InvariantError> {
    let c = &state.clusters;
    let fail = |m: String| Err(InvariantError(m));
    let wants = |id: u32| member(id) && weight(c.size(id)) > 0.0;
    let filed = sel.filed();
    for &(id, key, w) in &filed {
        if id as usize >= c.id_bound() || !c.is_alive(id) {
            return fail(format!("{group} cluster {id} is filed but not alive"));
        }
        let n = c.size(id);
        if key != n || !wants(id) {
            return fail(format!(
                "cluster {id} of size {n} filed as {group} under size {key}"
            ));
        }
        if w.to_bits() != weight(n).to_bits() {
            return fail(format!(
                "{group} size class {n} has rate {w}, recomputed {}",
                weight(n)
            ));
        }
    }
    let expected = c.alive().iter().filter(|&&id| wants(id)).count();
    if expected != filed.len() {
        let missing = c
            .alive()
            .iter()
            .find(|&&id| wants(id) && filed.binary_search_by_key(&id, |e| e.0).is_err());
        return fail(match missing {
            Some(id) => format!(
                "cluster {id} of size {} and positive rate is not filed as {group}",
                c.size(*id)
            ),
            None => format!(
                "{} clusters filed as {group}, {expected} expected",
                filed.len()
            ),
        });
    }
    Ok(())
}

impl<P: Physics, S: Selection, C: Clock, R: Rolling> Engine for EventEngine<P, S, C, R> {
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
                    let t = self.time + self.clock.waiting_time(self.total_rate(), rng);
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

    /// Compares the incrementally kept groups and weights with `state`:
    /// every living cluster filed once, in the group of its mode, under its
    /// current size, with the rate of that size; every cell weight and the
    /// sum tree recomputed from scratch; then the selections' own links.
    /// O(n0 + N + id bound).
    fn check_invariants(&self, state: &State) -> Result<(), InvariantError> {
        self.check_filing(state)?;
        self.rolls.check::<P, R>(state, &self.physics)?;
        self.attempts.check()?;
        self.movers.check()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::Params;
    use rand::SeedableRng;

    /// A run with the vector path of the weights ([`lanes`]) and one without
    /// take the same actions, event by event, to the same state (under
    /// [`Immobile`], settled from the start: settling builds the weights
    /// anew, with the vector path).
    #[test]
    fn runs_with_and_without_the_vector_path_are_the_same() {
        // n_c = 3: most cells soon sit in clusters that roll rejection-free.
        let params = Params {
            l: 40,
            n0: 320,
            n_c: crate::model::params::CriticalSize::Finite(3),
            ..Params::default()
        };
        let start = State::new(&params, &mut SimRng::seed_from_u64(5)).expect("a valid state");
        let run = |lanes: bool| {
            let mut state = start.clone();
            let mut kmc = EventEngine::<Model, SizeClasses, Poisson, Immobile>::new(&state, 0.0);
            if !lanes {
                kmc.rolls = kmc.rolls.clone().without_lanes();
            }
            let mut rng = SimRng::seed_from_u64(6);
            let mut actions = Vec::new();
            let mut rolls = 0;
            while rolls < 4000 {
                let Some(action) = kmc.step(&mut state, &mut rng) else {
                    break;
                };
                rolls += usize::from(matches!(action.outcome, Outcome::Rolled { .. }));
                actions.push(format!("{action:?}"));
            }
            kmc.check_invariants(&state).expect("invariants hold");
            assert!(kmc.weighted_count > 0, "no cluster rolled rejection-free");
            (
                actions,
                state.clusters.occupied_sites().collect::<Vec<_>>(),
                kmc.rolls.has_lanes(),
            )
        };
        let (with, without) = (run(true), run(false));
        assert!(!without.2);
        assert_eq!(with.0.len(), without.0.len());
        assert!(with.0 == without.0, "the two runs' actions differ");
        assert_eq!(with.1, without.1);
    }

    /// Hints only prefetch (`ahead`): an engine without them takes the same
    /// actions as one with them (forced on: the lattice is below
    /// [`ahead::HINTED_SITES`]), event by event, to the same state, with
    /// the default policy (attempts until it settles, which it does on the
    /// way) and with every immobile cluster rolling rejection-free from the
    /// start (the hints of the rolls' group).
    #[test]
    fn hints_change_no_action() {
        fn run<R: Rolling>(params: &Params, hints: bool) -> (Vec<String>, Vec<u32>, usize) {
            let mut state =
                State::new(params, &mut SimRng::seed_from_u64(5)).expect("a valid state");
            let mut kmc = EventEngine::<Model, SizeClasses, Poisson, R>::new(&state, 0.0);
            kmc.ahead = kmc.ahead.clone().with_hints(hints);
            let mut rng = SimRng::seed_from_u64(6);
            let actions: Vec<String> = (0..20_000)
                .map_while(|_| kmc.step(&mut state, &mut rng).map(|a| format!("{a:?}")))
                .collect();
            kmc.check_invariants(&state).expect("invariants hold");
            let sites = state.clusters.occupied_sites().collect();
            (actions, sites, kmc.weighted_count)
        }
        let params = Params {
            l: 40,
            n0: 320,
            ..Params::default()
        };
        let (with, without) = (
            run::<Settling>(&params, true),
            run::<Settling>(&params, false),
        );
        assert!(with == without, "the default engine's runs differ");
        assert!(with.2 > 0, "the default engine never settled");
        let params = Params {
            n_c: crate::model::params::CriticalSize::Finite(3),
            ..params
        };
        let (with, without) = (
            run::<Immobile>(&params, true),
            run::<Immobile>(&params, false),
        );
        assert!(with == without, "the rejection-free runs differ");
        assert!(with.2 > 0, "no cluster rolled rejection-free");
    }

    /// Saved parts in which a cluster that cannot translate rolls
    /// rejection-free while most cells still translate (a checkpoint of the
    /// engine before [`Settling`], which settled from the start) restore as
    /// settled; the same state from scratch is not settled.
    #[test]
    fn parts_saved_settled_restore_settled() {
        let params = Params {
            l: 20,
            n0: 12,
            n_c: crate::model::params::CriticalSize::Finite(3),
            ..Params::default()
        };
        // A triple that cannot translate and nine single cells.
        let lattice = crate::model::lattice::Lattice::new(20, params.boundary);
        let mut sites = vec![lattice.site(2, 2), lattice.site(3, 2), lattice.site(2, 3)];
        sites.extend((0..9).map(|i| lattice.site(8 + 2 * (i % 3), 8 + 3 * (i / 3))));
        let state = State::from_sites(params, lattice, &sites);
        assert!(!Kmc::new(&state, 0.0).settled());
        let old = EventEngine::<Model, SizeClasses, Poisson, Immobile>::new(&state, 0.0);
        assert!(old.weighted_count == 1);
        let restored = Kmc::restore(&state, 0.0, None, old.to_parts()).expect("restores");
        assert!(restored.settled());
        restored.check_invariants(&state).expect("invariants hold");
        let fresh = Kmc::restore(&state, 0.0, None, Kmc::new(&state, 0.0).to_parts());
        assert!(!fresh.expect("restores").settled());
    }

    /// An engine restored from its saved parts, before the rolling policy
    /// settles and after, continues event by event as the original does; the
    /// run starts unsettled and settles on the way.
    #[test]
    fn restored_engines_continue_exactly_before_and_after_settling() {
        let params = Params {
            l: 30,
            n0: 180,
            beta: 0.1,
            ..Params::default()
        };
        let mut state = State::new(&params, &mut SimRng::seed_from_u64(8)).expect("a valid state");
        let mut kmc = Kmc::new(&state, 0.0);
        assert!(!kmc.settled(), "the deposition is already settled");
        let mut rng = SimRng::seed_from_u64(9);
        let continuation = |mut state: State, mut kmc: Kmc, mut rng: SimRng| {
            (0..300)
                .map_while(|_| kmc.step(&mut state, &mut rng).map(|a| format!("{a:?}")))
                .collect::<Vec<_>>()
        };
        let (mut before, mut after) = (0, 0);
        for step in 0..40_000 {
            // A prime period: the ring of picks drawn ahead is met at every
            // position of its head.
            if step % 397 == 0 {
                let restored = Kmc::restore(&state, 0.0, None, kmc.to_parts()).expect("restores");
                assert_eq!(restored.settled(), kmc.settled(), "step {step}");
                let (a, b) = (
                    continuation(state.clone(), kmc.clone(), rng.clone()),
                    continuation(state.clone(), restored, rng.clone()),
                );
                assert!(
                    a == b,
                    "step {step}: the restored engine's continuation differs"
                );
                if kmc.settled() {
                    after += 1;
                } else {
                    before += 1;
                }
            }
            if kmc.step(&mut state, &mut rng).is_none() {
                break;
            }
        }
        kmc.check_invariants(&state).expect("invariants hold");
        assert!(
            before > 0 && after > 0,
            "{before} restores before settling, {after} after"
        );
    }
}
