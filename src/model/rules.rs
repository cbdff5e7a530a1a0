//! docs/model.md M6 and M7: what happens when a cluster acts. This is the only
//! place where an action's physics lives; every engine calls it.
//!
//! [`Physics`] is what an engine acts through: the probabilities of
//! [`super::rates`] and the connectivity veto of M7. [`Model`] is the paper's
//! model and the only implementation outside the validation suite, whose
//! positive controls are other implementations of the same trait.
//!
//! An action has two halves. *Deciding* draws what the cluster does:
//! [`Physics::decide_sweep`] is M6 as written (R1 for motility, then R2 for
//! rolling, else stay put); [`Physics::decide_event`] is the same choice
//! conditioned on not staying put, for the event-driven engine (M8).
//! *Performing* ([`perform`]) then carries out a translation (M6.1) or a
//! rolling attempt (M7), including stickiness (M4), and returns an
//! [`Action`] record.
//!
//! Conventions: probabilities per action; dE = En - E0 (negative is
//! favourable). Cost: a rolling attempt is O(1) apart from a rare
//! connectivity search (see [`super::clusters`]); a translation costs O(n)
//! for a cluster of n cells (energy updates of 2n cells).

use super::clusters::{Clusters, Merge};
use super::lattice::{self, Lattice};
use super::params::{Boundary, Params};
use super::rates::{self, Decision, Rates};
use super::state::State;
use rand::{Rng, RngExt};

/// The physics an engine acts through (M6, M7). Implementations other than
/// [`Model`] exist only as the validation suite's positive controls.
pub trait Physics: Clone + std::fmt::Debug + Send + Sync {
    /// Motility probability of a cluster of `n` cells (M6.1).
    fn p_move(&self, n: usize) -> f64;

    /// Rolling probability of a cluster of `n` cells once no move was drawn
    /// (M6.2).
    fn p_roll_given_no_move(&self, n: usize) -> f64;

    /// The veto of M7: whether cluster `id` stays one Moore-connected set
    /// when its cell at `from` moves to the empty neighbouring site `to`.
    fn stays_connected(
        &self,
        clusters: &mut Clusters,
        lattice: &Lattice,
        id: u32,
        from: u32,
        to: u32,
    ) -> bool;

    /// [`Physics::stays_connected`] of a move to the neighbour `to` of
    /// `from` in direction `dir`, when the caller knows which of the eight
    /// neighbours of `from` hold a cell (`occupied`, bit d for direction d;
    /// all eight are sites of the lattice). The same answer; by default
    /// [`Physics::stays_connected`] itself.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn stays_connected_knowing(
        &self,
        clusters: &mut Clusters,
        lattice: &Lattice,
        id: u32,
        from: u32,
        to: u32,
        dir: usize,
        occupied: u8,
    ) -> bool {
        let _ = (dir, occupied);
        self.stays_connected(clusters, lattice, id, from, to)
    }

    /// The weight of one cell's rolling moves in M8.1, given the number
    /// `empty` (>= 1) of its empty neighbour sites and the sum of the
    /// Metropolis acceptances of the moves to them: the uniform choice of a
    /// target makes it `acceptances / empty`.
    #[inline]
    fn roll_weight(&self, empty: usize, acceptances: f64) -> f64 {
        /// 1/k for k = 0..=8 (a multiplication instead of a division).
        const INVERSE: [f64; 9] = [
            0.0,
            1.0,
            1.0 / 2.0,
            1.0 / 3.0,
            1.0 / 4.0,
            1.0 / 5.0,
            1.0 / 6.0,
            1.0 / 7.0,
            1.0 / 8.0,
        ];
        acceptances * INVERSE[empty]
    }

    /// Unconditional rolling probability p_roll(n) = (1 - p_move) P_r (M8).
    #[inline]
    fn p_roll(&self, n: usize) -> f64 {
        (1.0 - self.p_move(n)) * self.p_roll_given_no_move(n)
    }

    /// Event rate a(n) = p_move + p_roll per sweep (M8).
    #[inline]
    fn rate(&self, n: usize) -> f64 {
        self.p_move(n) + self.p_roll(n)
    }

    /// M6 as written: R1 for motility, then R2 for rolling.
    #[inline]
    fn decide_sweep<R: Rng + ?Sized>(&self, n: usize, rng: &mut R) -> Decision {
        rates::decide_sweep(self.p_move(n), self.p_roll_given_no_move(n), rng)
    }

    /// M6 conditioned on not staying put (M8). Requires a(n) > 0.
    #[inline]
    fn decide_event<R: Rng + ?Sized>(&self, n: usize, rng: &mut R) -> Decision {
        rates::decide_event(self.p_move(n), self.p_roll(n), rng)
    }
}

/// The model of docs/model.md: the probabilities of [`Rates`] and the
/// connectivity veto of [`Clusters::stays_connected`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model {
    rates: Rates,
}

impl Model {
    /// The model for validated parameters.
    pub fn new(params: &Params) -> Model {
        Model {
            rates: Rates::new(params),
        }
    }

    /// Its probabilities.
    pub fn rates(&self) -> &Rates {
        &self.rates
    }
}

impl Physics for Model {
    #[inline]
    fn p_move(&self, n: usize) -> f64 {
        self.rates.p_move(n)
    }

    #[inline]
    fn p_roll_given_no_move(&self, n: usize) -> f64 {
        self.rates.p_roll_given_no_move(n)
    }

    #[inline]
    fn stays_connected(
        &self,
        clusters: &mut Clusters,
        lattice: &Lattice,
        id: u32,
        from: u32,
        to: u32,
    ) -> bool {
        clusters.stays_connected(lattice, id, from, to)
    }

    #[inline]
    fn stays_connected_knowing(
        &self,
        clusters: &mut Clusters,
        lattice: &Lattice,
        id: u32,
        from: u32,
        to: u32,
        dir: usize,
        occupied: u8,
    ) -> bool {
        clusters.stays_connected_knowing(lattice, id, from, to, dir, occupied)
    }
}

/// How an action ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// Stayed put (M6.3).
    Stay,
    /// Translated by `DIRS[dir]`.
    Moved {
        /// Direction index into `lattice::DIRS`.
        dir: u8,
    },
    /// Drew a translation but no direction was allowed (walls).
    Blocked,
    /// The chosen cell had no empty neighbour.
    NoSite {
        /// Chosen cell.
        cell: u32,
    },
    /// Metropolis rejected the roll.
    Rejected {
        /// Chosen cell.
        cell: u32,
        /// Proposed site.
        target: u32,
    },
    /// The roll would have split the cluster.
    Vetoed {
        /// Chosen cell.
        cell: u32,
        /// Proposed site.
        target: u32,
    },
    /// The roll was carried out.
    Rolled {
        /// Chosen cell.
        cell: u32,
        /// Its former site.
        from: u32,
        /// New site.
        target: u32,
        /// Direction from `from` to `target`: index into `lattice::DIRS`.
        dir: u8,
    },
}

/// Record of one action.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Action {
    /// The acting cluster.
    pub cluster: u32,
    /// Its size when it acted.
    pub size: usize,
    /// What happened.
    pub outcome: Outcome,
    /// Merges caused (survivor = `cluster` and nothing absorbed if none).
    pub merge: Merge,
}

impl Action {
    /// Whether the action changed the lattice.
    pub fn changed(&self) -> bool {
        matches!(self.outcome, Outcome::Moved { .. } | Outcome::Rolled { .. })
    }
}

/// Carries out `decision` for cluster `id`. `chosen` is the chosen cell of
/// M5's `cells` order; `None` draws it uniformly among the cluster's cells
/// when a roll needs one.
pub fn perform<P: Physics, R: Rng + ?Sized>(
    state: &mut State,
    physics: &P,
    id: u32,
    chosen: Option<u32>,
    decision: Decision,
    rng: &mut R,
) -> Action {
    let size = state.clusters.size(id);
    state.counters.actions += 1;
    let (outcome, merge) = match decision {
        Decision::Stay => {
            state.counters.stays += 1;
            (Outcome::Stay, no_merge(id))
        }
        Decision::Translate => translate(state, id, rng),
        Decision::Roll => {
            let cell = chosen.unwrap_or_else(|| {
                let m = state.clusters.members(id);
                m[rng.random_range(0..m.len())]
            });
            roll(state, physics, id, cell, rng)
        }
    };
    finish(state, id, size, outcome, merge)
}

/// Carries out the rolling move of `cell` of cluster `id` to the empty
/// neighbouring site `target`, in direction `dir` (an index into
/// [`lattice::DIRS`]), drawn directly from the rates of M8.1 by an engine
/// that has already applied the Metropolis factor: only the veto of M7 is
/// left to decide, and a vetoed move is an action that changes nothing.
/// `occupied`: which of the cell's eight neighbours hold a cell (bit d for
/// direction d), when the engine knows and all eight are sites.
pub fn perform_roll_to<P: Physics>(
    state: &mut State,
    physics: &P,
    id: u32,
    cell: u32,
    (target, dir): (u32, usize),
    occupied: Option<u8>,
) -> Action {
    let size = state.clusters.size(id);
    state.counters.actions += 1;
    state.counters.roll_attempts += 1;
    let (outcome, merge) = roll_to(state, physics, id, cell, (target, dir), occupied);
    finish(state, id, size, outcome, merge)
}

fn finish(state: &mut State, id: u32, size: usize, outcome: Outcome, merge: Merge) -> Action {
    state.counters.merges += merge.absorbed.len() as u64;
    Action {
        cluster: id,
        size,
        outcome,
        merge,
    }
}

fn no_merge(id: u32) -> Merge {
    Merge {
        survivor: id,
        absorbed: Vec::new(),
    }
}

/// The directions in which a cluster with cells `cells` may translate
/// under walls (M6.1): those that keep every cell on the lattice. Returns the
/// count k and the first k entries of the array (indices into
/// [`lattice::DIRS`]).
fn directions_inside_walls(
    lattice: &Lattice,
    clusters: &Clusters,
    cells: &[u32],
) -> (usize, [u8; 8]) {
    let l = lattice.side() as i32;
    let (mut x0, mut x1, mut y0, mut y1) = (i32::MAX, i32::MIN, i32::MAX, i32::MIN);
    for &cell in cells {
        let (x, y) = lattice.xy(clusters.site_of(cell));
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let mut allowed = [0u8; 8];
    let mut k = 0;
    for (d, &(dx, dy)) in lattice::DIRS.iter().enumerate() {
        if x0 + dx >= 0 && x1 + dx < l && y0 + dy >= 0 && y1 + dy < l {
            allowed[k] = d as u8;
            k += 1;
        }
    }
    (k, allowed)
}

/// M6.1: translate the whole cluster one site in a uniformly chosen allowed
/// direction, then merge with everything it touches.
fn translate<R: Rng + ?Sized>(state: &mut State, id: u32, rng: &mut R) -> (Outcome, Merge) {
    let State {
        lattice,
        clusters,
        energy,
        counters,
        ..
    } = state;
    // On the torus every direction is free (distinct clusters never touch).
    let dir = match lattice.boundary() {
        Boundary::Periodic => rng.random_range(0..8u8),
        Boundary::Walls => {
            let (k, allowed) = directions_inside_walls(lattice, clusters, clusters.members(id));
            if k == 0 {
                counters.moves_blocked += 1;
                return (Outcome::Blocked, no_merge(id));
            }
            allowed[rng.random_range(0..k)]
        }
    };
    // The field moves cell by cell (exact in any order: see
    // `EnergyField::shift`); every cell leaves the site array before any
    // arrives (a cell may move onto the old site of another); membership
    // does not change meanwhile.
    let n = clusters.size(id);
    let mut before = 0u32;
    for i in 0..n {
        let s = clusters.site_of(clusters.members(id)[i]);
        before += energy.moore_count(s);
    }
    for i in 0..n {
        let cell = clusters.members(id)[i];
        let s = clusters.site_of(cell);
        let to = lattice
            .neighbour(s, dir as usize)
            .expect("direction checked against the walls");
        energy.shift(lattice, s, to, dir as usize);
        clusters.lift(cell);
    }
    let mut after = 0u32;
    for i in 0..n {
        let cell = clusters.members(id)[i];
        let to = lattice
            .neighbour(clusters.site_of(cell), dir as usize)
            .expect("direction checked against the walls");
        clusters.put(cell, to);
        after += energy.moore_count(to);
    }
    counters.moves += 1;
    // Before the move every Moore neighbour of a cell of `id` was a cell of
    // `id` (distinct clusters never touch, M4), and a rigid translation
    // keeps those pairs. So the summed Moore counts grow exactly by the
    // contacts with other clusters: equal sums prove there is nothing to
    // merge, without looking at the 8 neighbours of every cell.
    let merge = if after == before {
        no_merge(id)
    } else {
        clusters.merge_touching_all(lattice, id)
    };
    (Outcome::Moved { dir }, merge)
}

/// The empty Moore neighbours of site `s`: their count k and the first k
/// entries of the array, each with its direction (an index into
/// [`lattice::DIRS`]).
#[inline]
pub fn empty_neighbours(lattice: &Lattice, clusters: &Clusters, s: u32) -> (usize, [(u32, u8); 8]) {
    let mut empty = [(0u32, 0u8); 8];
    let mut k = 0;
    for (d, nb) in lattice.moore_row(s).into_iter().enumerate() {
        if nb != lattice::NO_SITE && clusters.cell_at(nb).is_none() {
            empty[k] = (nb, d as u8);
            k += 1;
        }
    }
    (k, empty)
}

/// M7: a rolling attempt of `cell` of cluster `id`: a uniform empty
/// neighbour, the Metropolis test, then the veto.
fn roll<P: Physics, R: Rng + ?Sized>(
    state: &mut State,
    physics: &P,
    id: u32,
    cell: u32,
    rng: &mut R,
) -> (Outcome, Merge) {
    state.counters.roll_attempts += 1;
    let from = state.clusters.site_of(cell);
    let (k, empty) = empty_neighbours(&state.lattice, &state.clusters, from);
    if k == 0 {
        state.counters.roll_no_site += 1;
        return (Outcome::NoSite { cell }, no_merge(id));
    }
    let (target, dir) = empty[rng.random_range(0..k)];
    let de = state.energy.roll_de_towards(from, target, dir as usize);
    if de > 0.0 && rng.random::<f64>() >= (-de).exp() {
        state.counters.roll_rejected += 1;
        return (Outcome::Rejected { cell, target }, no_merge(id));
    }
    roll_to(state, physics, id, cell, (target, dir as usize), None)
}

/// The end of M7 once a target is accepted: the veto, then the move and the
/// merges it causes. `target` is the neighbour of the cell's site in
/// direction `dir`; `occupied` as for [`perform_roll_to`].
fn roll_to<P: Physics>(
    state: &mut State,
    physics: &P,
    id: u32,
    cell: u32,
    (target, dir): (u32, usize),
    occupied: Option<u8>,
) -> (Outcome, Merge) {
    let State {
        lattice,
        clusters,
        energy,
        counters,
        ..
    } = state;
    let from = clusters.site_of(cell);
    let connected = match occupied {
        Some(occupied) => {
            physics.stays_connected_knowing(clusters, lattice, id, from, target, dir, occupied)
        }
        None => physics.stays_connected(clusters, lattice, id, from, target),
    };
    if !connected {
        counters.roll_vetoed += 1;
        return (Outcome::Vetoed { cell, target }, no_merge(id));
    }
    debug_assert_eq!(
        lattice.neighbour(from, dir),
        Some(target),
        "a roll to DIRS[dir]"
    );
    energy.shift(lattice, from, target, dir);
    clusters.lift(cell);
    clusters.put(cell, target);
    counters.rolls += 1;
    let merge = clusters.merge_rolled(lattice, id, target, dir);
    let dir = dir as u8;
    (
        Outcome::Rolled {
            cell,
            from,
            target,
            dir,
        },
        merge,
    )
}
