//! MODEL.md M6 and M7: what happens when a cluster acts. This is the only
//! place where an action's physics lives; both engines call it.
//!
//! An action has two halves. *Deciding* draws what the cluster does:
//! [`Physics::decide_sweep`] is M6 as written (R1 for motility, then R2 for
//! rolling, else stay put); [`Physics::decide_event`] is the same choice
//! conditioned on not staying put, for the event-driven engine (M8): a move
//! with probability p_move/a, otherwise a rolling attempt. *Performing*
//! ([`perform`]) then carries out a translation (M6.1) or a rolling attempt
//! (M7), including stickiness (M4), and returns an [`Action`] record.
//!
//! Conventions: probabilities per action; dE = En - E0 (negative is
//! favourable). Cost: a rolling attempt is O(1) apart from a rare
//! connectivity search (see `clusters`); a translation costs O(n) for a
//! cluster of n cells (energy updates of 2n cells).

use crate::clusters::Merge;
use crate::params::{Boundary, CriticalSize, Params};
use crate::state::State;
use rand::{Rng, RngExt};

/// Deliberately wrong physics, for the validation suite's positive controls.
/// Only [`Variant::Faithful`] is the model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// MODEL.md as written.
    #[default]
    Faithful,
    /// Control: mobility mu/n^2 instead of mu/n.
    MobilityInverseSquare,
    /// Control: rolls ignore the connectivity veto of M7.
    IgnoreVeto,
}

/// The action probabilities of M6 and M8 for one parameter set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physics {
    mu: f64,
    beta: f64,
    n_c: CriticalSize,
    variant: Variant,
}

/// What a cluster does (before it is carried out).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Decision {
    /// M6.3.
    Stay,
    /// M6.1.
    Translate,
    /// M6.2 and M7.
    Roll,
}

impl Physics {
    /// Probabilities from validated parameters.
    pub fn new(params: &Params, variant: Variant) -> Physics {
        Physics {
            mu: params.mu,
            beta: params.beta,
            n_c: params.n_c,
            variant,
        }
    }

    /// The variant in force.
    pub fn variant(&self) -> Variant {
        self.variant
    }

    /// Motility probability P_m(n) = mu/n, zero from n_c on (M6.1).
    #[inline]
    pub fn p_move(&self, n: usize) -> f64 {
        if !self.n_c.allows(n) {
            return 0.0;
        }
        let n = n as f64;
        match self.variant {
            Variant::MobilityInverseSquare => (self.mu / (n * n)).min(1.0),
            _ => (self.mu / n).min(1.0),
        }
    }

    /// Rolling probability given no move, min(1, beta*n) for n >= 2 (M6.2).
    #[inline]
    pub fn p_roll_given_no_move(&self, n: usize) -> f64 {
        if n < 2 {
            0.0
        } else {
            (self.beta * n as f64).min(1.0)
        }
    }

    /// Unconditional rolling probability p_roll(n) = (1 - p_move) P_r (M8).
    #[inline]
    pub fn p_roll(&self, n: usize) -> f64 {
        (1.0 - self.p_move(n)) * self.p_roll_given_no_move(n)
    }

    /// Event rate a(n) = p_move + p_roll per sweep (M8).
    #[inline]
    pub fn rate(&self, n: usize) -> f64 {
        self.p_move(n) + self.p_roll(n)
    }

    /// M6 as written: R1 for motility, then R2 for rolling.
    #[inline]
    pub fn decide_sweep<R: Rng + ?Sized>(&self, n: usize, rng: &mut R) -> Decision {
        let r1: f64 = rng.random();
        if r1 < self.p_move(n) {
            return Decision::Translate;
        }
        let r2: f64 = rng.random();
        if r2 < self.p_roll_given_no_move(n) {
            Decision::Roll
        } else {
            Decision::Stay
        }
    }

    /// M6 conditioned on not staying put (M8): a translation with
    /// probability p_move/a, otherwise a rolling attempt. Requires a(n) > 0.
    #[inline]
    pub fn decide_event<R: Rng + ?Sized>(&self, n: usize, rng: &mut R) -> Decision {
        let (pm, pr) = (self.p_move(n), self.p_roll(n));
        debug_assert!(pm + pr > 0.0, "a cluster with zero rate cannot act");
        if pr == 0.0 {
            Decision::Translate
        } else if pm == 0.0 {
            Decision::Roll
        } else if rng.random::<f64>() * (pm + pr) < pm {
            Decision::Translate
        } else {
            Decision::Roll
        }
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
        /// New site.
        target: u32,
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
pub fn perform<R: Rng + ?Sized>(
    state: &mut State,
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
            roll(state, id, cell, rng)
        }
    };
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
    let cells = clusters.members(id).to_vec();
    let dir = match lattice.boundary() {
        Boundary::Periodic => rng.random_range(0..8u8),
        Boundary::Walls => {
            let l = lattice.side() as i32;
            let (mut x0, mut x1, mut y0, mut y1) = (i32::MAX, i32::MIN, i32::MAX, i32::MIN);
            for &cell in &cells {
                let (x, y) = lattice.xy(clusters.site_of(cell));
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
            let mut allowed = [0u8; 8];
            let mut k = 0;
            for (d, &(dx, dy)) in crate::lattice::DIRS.iter().enumerate() {
                if x0 + dx >= 0 && x1 + dx < l && y0 + dy >= 0 && y1 + dy < l {
                    allowed[k] = d as u8;
                    k += 1;
                }
            }
            if k == 0 {
                counters.moves_blocked += 1;
                return (Outcome::Blocked, no_merge(id));
            }
            allowed[rng.random_range(0..k)]
        }
    };
    for &cell in &cells {
        energy.remove(lattice, clusters.site_of(cell));
        clusters.lift(cell);
    }
    let mut new_sites = Vec::with_capacity(cells.len());
    for &cell in &cells {
        let to = lattice
            .neighbour(clusters.site_of(cell), dir as usize)
            .expect("direction checked against the walls");
        clusters.put(cell, to);
        energy.add(lattice, to);
        new_sites.push(to);
    }
    counters.moves += 1;
    let merge = clusters.merge_touching(lattice, id, &new_sites);
    (Outcome::Moved { dir }, merge)
}

/// M7: a rolling attempt of `cell` of cluster `id`.
fn roll<R: Rng + ?Sized>(state: &mut State, id: u32, cell: u32, rng: &mut R) -> (Outcome, Merge) {
    let ignore_veto = state.physics.variant() == Variant::IgnoreVeto;
    let State {
        lattice,
        clusters,
        energy,
        counters,
        ..
    } = state;
    counters.roll_attempts += 1;
    let from = clusters.site_of(cell);
    let mut empty = [0u32; 8];
    let mut k = 0;
    for &nb in lattice.moore_row(from) {
        if nb != crate::lattice::NO_SITE && clusters.cell_at(nb).is_none() {
            empty[k] = nb;
            k += 1;
        }
    }
    if k == 0 {
        counters.roll_no_site += 1;
        return (Outcome::NoSite { cell }, no_merge(id));
    }
    let target = empty[rng.random_range(0..k)];
    let de = energy.roll_de(lattice, from, target);
    if de > 0.0 && rng.random::<f64>() >= (-de).exp() {
        counters.roll_rejected += 1;
        return (Outcome::Rejected { cell, target }, no_merge(id));
    }
    if !ignore_veto && !clusters.stays_connected(lattice, id, from, target) {
        counters.roll_vetoed += 1;
        return (Outcome::Vetoed { cell, target }, no_merge(id));
    }
    energy.remove(lattice, from);
    clusters.lift(cell);
    clusters.put(cell, target);
    energy.add(lattice, target);
    counters.rolls += 1;
    let merge = clusters.merge_touching(lattice, id, &[target]);
    (Outcome::Rolled { cell, target }, merge)
}
