//! Picks drawn ahead: the random numbers that choose an event's cluster or
//! cell are drawn [`AHEAD`] events before it, so that the engine can
//! prefetch the memory that event will read while earlier events run.
//!
//! **Why.** On a large lattice an event is a chain of dependent cache
//! misses: the class slot gives the cluster, the cluster its member list,
//! a member its site, the site the lattice rows that the energy field and
//! the occupancy keep there. Each waits for the one before, so the
//! processor idles through most of them. Once the numbers that pick the
//! event are known a few events early, one link of the chain can be
//! loaded per event ([`Stage`]), each load from a line prefetched by the
//! event before, and the event itself finds its data in the cache.
//!
//! **The law is unchanged.** A pick is made from a [`Draw`]: `u`, uniform
//! in [0, 1), places it among the groups and classes by their rates, as
//! one uniform draw did before; `bits`, 64 uniform bits, gives the
//! position within the class, exactly uniform
//! ([`super::super::select::uniform_index`]). Each draw is taken from the
//! engine's random stream when it enters the ring and used, unchanged, when
//! it leaves. Between the two nothing reads it except the hints, which
//! only prefetch memory and change no state. So the events that happen
//! meanwhile do not depend on it, and when it is used it is still uniform
//! and independent of everything that has happened: the same law as a
//! draw made at that moment. Only which random number serves which
//! purpose changes, hence the trajectories of a seed.
//!
//! **Exactness.** The engine's state includes the pending draws, oldest
//! first: a checkpoint saves them and a restored engine continues with the
//! same picks ([`Ahead::draws`], [`Ahead::from_draws`]). Hints are not
//! state: a restored ring starts with none, and an engine without hints
//! takes the same actions (a test). Small lattices get none
//! ([`HINTED_SITES`]).
//!
//! Costs: two numbers drawn and one link loaded per ticket per event;
//! the hints follow the selection as it is when they are made, so a
//! merge or a class that changed size since only wastes a prefetch.

use super::super::SimRng;
use super::super::select::{Hint, Selection};
use super::weights::RollWeights;
use crate::model::state::State;
use rand::{Rng, RngExt};

/// How many events ahead a pick is drawn: one stage of [`Stage`] per event
/// from the slot to the lattice around the cells, then the event.
pub const AHEAD: usize = 5;

/// Lattices of this many sites or more (L = 1000 and up) get hints. On a
/// smaller one the data of an event mostly sits in the caches already and
/// the hints only cost instructions. Measured in the early phase at
/// density 0.05 (the same binary and trajectory, hints on and off): 20
/// to 40% more time with them at L = 400 and 700, even at L = 1000 run
/// alone (10 to 20% less when two runs share the machine), 35 to 40% less
/// at L = 2000 and 4000; in the long compaction of the default run (L =
/// 200) they would take about 14% more.
pub const HINTED_SITES: usize = 1_000_000;

/// At most this many cells of a cluster are prefetched.
const CELLS: u32 = 16;

/// A larger box of cells (a cluster across a periodic seam, or a large
/// one) gets no lattice hint.
const BOX: i32 = 24;

/// The random numbers of one pick (see the module docs); equal when their
/// bits are.
#[derive(Clone, Copy, Debug, Default)]
pub struct Draw {
    /// Uniform in [0, 1): the pick's place among the groups' total rate.
    pub u: f64,
    /// Uniform bits: the position within the picked class.
    pub bits: u64,
}

impl PartialEq for Draw {
    fn eq(&self, other: &Draw) -> bool {
        self.to_bits() == other.to_bits()
    }
}

impl Eq for Draw {}

impl Draw {
    /// The draw as two words (checkpoints): the bits of `u`, then `bits`.
    pub fn to_bits(self) -> [u64; 2] {
        [self.u.to_bits(), self.bits]
    }

    /// The draw of [`Draw::to_bits`].
    pub fn from_bits([u, bits]: [u64; 2]) -> Draw {
        Draw {
            u: f64::from_bits(u),
            bits,
        }
    }

    fn from(rng: &mut SimRng) -> Draw {
        let u = rng.random::<f64>();
        Draw {
            u,
            bits: rng.next_u64(),
        }
    }
}

/// What a pending pick's hint will load next.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Stage {
    /// Nothing more to prefetch.
    #[default]
    Done,
    /// A slot of the attempt group (or of the movers): the cluster id.
    Slot { movers: bool, hint: Hint },
    /// A cluster: its member list.
    Cluster(u32),
    /// A cluster's cells, at arena positions: their sites.
    Cells { start: u32, len: u32 },
    /// The same cells, their sites prefetched: the lattice around them.
    Sites { start: u32, len: u32 },
    /// A cell of a rejection-free roll: its site, then the lattice.
    Cell(u32),
}

/// What the hints read: the engine's groups as they are now.
pub(super) struct Look<'a, S> {
    pub attempts: &'a S,
    pub movers: &'a S,
    pub rolls: &'a RollWeights,
    pub state: &'a State,
    /// The attempt group's total rate, and the movers'.
    pub a: f64,
    pub m: f64,
    /// The three groups' total rate.
    pub total: f64,
}

/// The pending picks, oldest first from `head` (see the module docs).
#[derive(Clone, Debug)]
pub(super) struct Ahead {
    ring: [(Draw, Stage); AHEAD],
    head: usize,
    /// Whether the ring holds its draws (it fills at the first pick).
    full: bool,
    hints: bool,
}

impl Ahead {
    /// An empty ring for a lattice of `sites` sites: with hints where the
    /// lattice is too large for the caches ([`HINTED_SITES`]).
    pub fn for_lattice(sites: usize) -> Ahead {
        Ahead {
            ring: [(Draw::default(), Stage::Done); AHEAD],
            head: 0,
            full: false,
            hints: sites >= HINTED_SITES,
        }
    }

    /// A ring holding the saved `draws`, oldest first: none (nothing drawn
    /// yet) or [`AHEAD`] of them, for a lattice of `sites` sites; the
    /// hints start anew.
    pub fn from_draws(draws: &[Draw], sites: usize) -> Result<Ahead, String> {
        let mut ahead = Ahead::for_lattice(sites);
        match draws.len() {
            0 => {}
            AHEAD => {
                for (slot, &d) in ahead.ring.iter_mut().zip(draws) {
                    slot.0 = d;
                }
                ahead.full = true;
            }
            n => return Err(format!("{n} pending picks saved, expected 0 or {AHEAD}")),
        }
        if let Some(d) = draws.iter().find(|d| !(0.0..1.0).contains(&d.u)) {
            // (NaN included.)
            return Err(format!("a pending pick's u = {} is outside [0, 1)", d.u));
        }
        Ok(ahead)
    }

    /// The pending draws, oldest first (empty before the first pick).
    pub fn draws(&self) -> Vec<Draw> {
        if !self.full {
            return Vec::new();
        }
        (0..AHEAD)
            .map(|k| self.ring[(self.head + k) % AHEAD].0)
            .collect()
    }

    /// The same ring with hints or without (the same picks either way).
    #[cfg(test)]
    pub fn with_hints(mut self, on: bool) -> Ahead {
        self.hints = on;
        self.ring.iter_mut().for_each(|e| e.1 = Stage::Done);
        self
    }

    /// The oldest pending draw, for the event about to happen; a new one
    /// from `rng` takes its place, and every pending hint moves one stage.
    #[inline]
    pub fn take<S: Selection>(&mut self, rng: &mut SimRng, look: &Look<'_, S>) -> Draw {
        if !self.full {
            self.fill(rng, look);
        }
        let taken = self.ring[self.head].0;
        let fresh = Draw::from(rng);
        if self.hints {
            self.ring[self.head] = (fresh, self.first_stage(fresh, look));
            self.head = (self.head + 1) % AHEAD;
            // The newest entry (just written, behind the new head) is
            // already at its first stage.
            for k in 0..AHEAD - 1 {
                let i = (self.head + k) % AHEAD;
                self.ring[i].1 = next_stage(self.ring[i].1, look);
            }
        } else {
            self.ring[self.head].0 = fresh;
            self.head = (self.head + 1) % AHEAD;
        }
        taken
    }

    /// Draws the ring's first [`AHEAD`] picks.
    #[cold]
    fn fill<S: Selection>(&mut self, rng: &mut SimRng, look: &Look<'_, S>) {
        for k in 0..AHEAD {
            let d = Draw::from(rng);
            self.ring[k] = (d, self.first_stage(d, look));
        }
        self.head = 0;
        self.full = true;
    }

    /// Where draw `d` would pick now, its first link prefetched.
    fn first_stage<S: Selection>(&self, d: Draw, look: &Look<'_, S>) -> Stage {
        if !self.hints {
            return Stage::Done;
        }
        let u = d.u * look.total;
        let (a, m) = (look.a, look.m);
        let slot = |movers: bool, hint: Option<Hint>| {
            hint.map_or(Stage::Done, |hint| Stage::Slot { movers, hint })
        };
        if u < a {
            slot(false, look.attempts.hint(u, d.bits))
        } else if u - a < m {
            slot(true, look.movers.hint(u - a, d.bits))
        } else {
            let cell = look.rolls.hint(u - a - m);
            cell.map_or(Stage::Done, |c| {
                look.state.clusters.hint_cell(c);
                Stage::Cell(c)
            })
        }
    }
}

/// One more link of a hint's chain: read what the last stage prefetched,
/// prefetch what it points to.
#[inline]
fn next_stage<S: Selection>(stage: Stage, look: &Look<'_, S>) -> Stage {
    let clusters = &look.state.clusters;
    match stage {
        Stage::Done => Stage::Done,
        Stage::Slot { movers, hint } => {
            let group = if movers { look.movers } else { look.attempts };
            match group.hinted(hint) {
                Some(id) => {
                    clusters.hint_cluster(id);
                    Stage::Cluster(id)
                }
                None => Stage::Done,
            }
        }
        Stage::Cluster(id) => match clusters.hint_members(id, CELLS as usize) {
            Some((start, len)) if len > 0 => Stage::Cells {
                start,
                len: len.min(CELLS),
            },
            _ => Stage::Done,
        },
        Stage::Cells { start, len } => {
            clusters.hint_cells(start, len);
            Stage::Sites { start, len }
        }
        Stage::Sites { start, len } => {
            let lattice = &look.state.lattice;
            let mut bbox = [i32::MAX, i32::MIN, i32::MAX, i32::MIN];
            for &c in clusters.cells_at(start, len) {
                let Some(s) = clusters.hint_site(c) else {
                    return Stage::Done;
                };
                let (x, y) = lattice.xy(s);
                bbox = [
                    bbox[0].min(x),
                    bbox[1].max(x),
                    bbox[2].min(y),
                    bbox[3].max(y),
                ];
            }
            hint_lattice(look.state, bbox);
            Stage::Done
        }
        Stage::Cell(c) => {
            if let Some(s) = clusters.hint_site(c) {
                let lattice = &look.state.lattice;
                let (x, y) = lattice.xy(s);
                hint_lattice(look.state, [x, x, y, y]);
            }
            Stage::Done
        }
    }
}

/// Prefetches what an event of cells in the box reads of the lattice: the
/// field's keys within the reach of a shift (reach + 1), the occupancy of
/// the Moore neighbours.
fn hint_lattice(state: &State, bbox: [i32; 4]) {
    if bbox[1] - bbox[0] > BOX || bbox[3] - bbox[2] > BOX {
        return;
    }
    let side = state.lattice.side();
    state.energy.hint_box(side, bbox, 4);
    state.clusters.hint_box(side, bbox, 1);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Saved draws are refused unless there are none or [`AHEAD`] of them,
    /// each with u in [0, 1); accepted ones come back oldest first.
    #[test]
    fn saved_draws_are_checked_and_kept_in_order() {
        let draws: Vec<Draw> = (0..AHEAD)
            .map(|k| Draw {
                u: k as f64 / 8.0,
                bits: k as u64,
            })
            .collect();
        let ring = Ahead::from_draws(&draws, 1).expect("a full ring");
        assert_eq!(ring.draws(), draws);
        assert!(
            Ahead::from_draws(&[], 1)
                .expect("an empty ring")
                .draws()
                .is_empty()
        );
        let e = Ahead::from_draws(&draws[..3], 1).unwrap_err();
        assert!(e.contains("3 pending picks"), "{e}");
        for bad in [1.0, -0.5, f64::NAN] {
            let mut d = draws.clone();
            d[2].u = bad;
            let e = Ahead::from_draws(&d, 1).unwrap_err();
            assert!(e.contains("outside [0, 1)"), "{e}");
        }
        let [u, bits] = draws[3].to_bits();
        assert_eq!(Draw::from_bits([u, bits]), draws[3]);
    }
}
