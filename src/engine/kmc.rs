//! The event-driven engine (MODEL.md M8): per-cluster rates, Gillespie
//! selection, continuous time in sweeps.
//!
//! Every cluster carries a Poisson clock of rate 1 per sweep, and only ticks
//! that are not certainly "stay put" are simulated: cluster k fires at rate
//! a(n_k) = p_move + p_roll ([`crate::rules::Physics::rate`]). The
//! [`Catalogue`] groups clusters by size (all clusters of one size share one
//! rate), a swap-remove `Vec` per size class with each id's position kept
//! beside it, giving O(1) insert, remove and uniform pick without hashing
//! (the same orders as an `IndexSet`, so the same trajectories); the class
//! is chosen by a linear pass over the non-empty classes,
//! O(number of distinct sizes), which stays small (at most about sqrt(2 n0)).
//! Waiting times are exponential with the total rate R. The chosen cluster
//! acts through [`crate::rules`], conditioned on not staying put.
//!
//! Only merges change sizes, so an event without a merge costs no catalogue
//! update at all.
//!
//! Sampling: the pending next event is kept between calls to
//! [`Engine::advance`], so stopping at a sample time (or at t_max) and
//! continuing gives exactly the uninterrupted trajectory. With R = 0 the
//! clock jumps to the requested time.

use super::{Engine, EngineKind, OnAction, Reached, SimRng};
use crate::rules::{Action, Physics, perform};
use crate::state::{InvariantError, State};
use rand::RngExt;
use rand_distr::Exp1;
use std::ops::ControlFlow;

/// Deliberately wrong selection or clock, for positive controls only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KmcVariant {
    /// M8 as written.
    #[default]
    Faithful,
    /// Control: deterministic waiting time 1/R instead of Exp(R).
    FixedWaitingTime,
    /// Control: clusters picked with probability proportional to n*a(n).
    SizeBiasedPick,
}

/// One size class: every cluster of size `n` with a(n) > 0.
#[derive(Clone, Debug)]
struct Class {
    n: usize,
    rate: f64,
    /// Member ids; `Catalogue::slot` holds each one's position.
    members: Vec<u32>,
}

/// Marker for "no class" in `Catalogue::class_of_size`.
const NO_CLASS: u32 = u32::MAX;

/// The rate catalogue: clusters grouped by size. Knows no physics beyond the
/// rate function it is given.
///
/// Layout: the classes sit in a `Vec` with swap-remove semantics (an
/// insertion-ordered map), found by size through `class_of_size`; each
/// class's members sit in a `Vec`, each id's position in `slot`. So insert,
/// remove and lookup are plain array accesses, no hashing.
#[derive(Clone, Debug, Default)]
pub struct Catalogue {
    classes: Vec<Class>,
    /// Index into `classes` of the class of each size, or [`NO_CLASS`].
    class_of_size: Vec<u32>,
    /// Size under which each cluster id is filed (0 = not filed).
    filed: Vec<usize>,
    /// Position of each filed id in its class's `members`.
    slot: Vec<u32>,
    /// R = sum over classes, in class order, of rate * members; recomputed
    /// (the same sum, so bit for bit what a fresh pass gives) whenever a
    /// class changes, which only merges cause.
    total: f64,
}

impl Catalogue {
    /// Files every living cluster with a positive rate.
    pub fn build(state: &State) -> Catalogue {
        let ids = state.clusters.id_bound();
        let mut cat = Catalogue {
            classes: Vec::new(),
            class_of_size: vec![NO_CLASS; state.clusters.cells() + 1],
            filed: vec![0; ids],
            slot: vec![0; ids],
            total: 0.0,
        };
        for &id in state.clusters.alive() {
            cat.update(&state.physics, id, state.clusters.size(id));
        }
        cat
    }

    /// Files cluster `id` under size `n` (0 = remove it).
    pub fn update(&mut self, physics: &Physics, id: u32, n: usize) {
        let old = self.filed[id as usize];
        if old == n {
            return;
        }
        if old != 0 {
            let c = self.class_of_size[old] as usize;
            let members = &mut self.classes[c].members;
            let at = self.slot[id as usize] as usize;
            members.swap_remove(at);
            if let Some(&moved) = members.get(at) {
                self.slot[moved as usize] = at as u32;
            }
            if members.is_empty() {
                self.classes.swap_remove(c);
                self.class_of_size[old] = NO_CLASS;
                if let Some(moved) = self.classes.get(c) {
                    self.class_of_size[moved.n] = c as u32;
                }
            }
        }
        let rate = if n == 0 { 0.0 } else { physics.rate(n) };
        if rate > 0.0 {
            let mut c = self.class_of_size[n] as usize;
            if c == NO_CLASS as usize {
                c = self.classes.len();
                self.class_of_size[n] = c as u32;
                self.classes.push(Class {
                    n,
                    rate,
                    members: Vec::new(),
                });
            }
            let members = &mut self.classes[c].members;
            self.slot[id as usize] = members.len() as u32;
            members.push(id);
            self.filed[id as usize] = n;
        } else {
            self.filed[id as usize] = 0;
        }
        self.total = self.fresh_total();
    }

    /// R summed afresh over the classes, in class order. O(classes).
    fn fresh_total(&self) -> f64 {
        self.classes
            .iter()
            .map(|c| c.rate * c.members.len() as f64)
            .sum()
    }

    /// Total rate R = sum over filed clusters of a(n), per sweep. O(1).
    pub fn total_rate(&self) -> f64 {
        self.total
    }

    /// Picks a cluster with probability a(n_k)/R (or, for the
    /// size-biased control, n_k a(n_k) / sum). `None` when R = 0.
    fn pick(&self, rng: &mut SimRng, size_biased: bool) -> Option<u32> {
        let weight = |c: &Class| {
            let w = c.rate * c.members.len() as f64;
            if size_biased { w * c.n as f64 } else { w }
        };
        let total: f64 = if size_biased {
            self.classes.iter().map(weight).sum()
        } else {
            self.total
        };
        if total <= 0.0 {
            return None;
        }
        let mut u = rng.random::<f64>() * total;
        let mut chosen = None;
        for c in &self.classes {
            chosen = Some(c);
            let w = weight(c);
            if u < w {
                break;
            }
            u -= w;
        }
        let members = &chosen?.members;
        members.get(rng.random_range(0..members.len())).copied()
    }

    /// The filed size of each cluster id (0 = not filed), for checks.
    pub fn filed(&self) -> &[usize] {
        &self.filed
    }

    /// Checks the catalogue's internal links (classes found by size, each
    /// member filed under its class's size at its recorded position, the
    /// cached total equal to a fresh sum) and reports the first mismatch.
    /// O(number of filed clusters); for tests.
    pub fn check_invariants(&self) -> Result<(), InvariantError> {
        let fail = |m: String| Err(InvariantError(m));
        let mut members = 0;
        for (c, class) in self.classes.iter().enumerate() {
            if self.class_of_size.get(class.n) != Some(&(c as u32)) {
                return fail(format!(
                    "class {c} of size {} not found by its size",
                    class.n
                ));
            }
            if class.members.is_empty() {
                return fail(format!("class of size {} is empty", class.n));
            }
            for (i, &id) in class.members.iter().enumerate() {
                if self.filed[id as usize] != class.n || self.slot[id as usize] != i as u32 {
                    return fail(format!(
                        "cluster {id} at position {i} of class {}: filed {} at slot {}",
                        class.n, self.filed[id as usize], self.slot[id as usize]
                    ));
                }
            }
            members += class.members.len();
        }
        let filed = self.filed.iter().filter(|&&n| n != 0).count();
        if filed != members {
            return fail(format!("{filed} clusters filed, {members} class members"));
        }
        let fresh = self.fresh_total();
        if fresh.to_bits() != self.total.to_bits() {
            return fail(format!(
                "cached total rate {}, fresh sum {fresh}",
                self.total
            ));
        }
        Ok(())
    }

    /// The size classes in catalogue order, each with its members in order
    /// (checkpoints). Both orders decide which cluster a given random number
    /// picks, so an exact continuation needs them; a fresh
    /// [`Catalogue::build`] would in general order them differently.
    pub fn to_parts(&self) -> Vec<(usize, Vec<u32>)> {
        self.classes
            .iter()
            .map(|c| (c.n, c.members.clone()))
            .collect()
    }

    /// Rebuilds a catalogue from [`Catalogue::to_parts`] for `state`, and
    /// checks that it files exactly the living clusters of positive rate,
    /// each under its size (rates are recomputed from `state.physics`).
    /// O(N + id bound).
    pub fn from_parts(state: &State, parts: Vec<(usize, Vec<u32>)>) -> Result<Catalogue, String> {
        let clusters = &state.clusters;
        let ids = clusters.id_bound();
        let mut cat = Catalogue {
            classes: Vec::with_capacity(parts.len()),
            class_of_size: vec![NO_CLASS; clusters.cells() + 1],
            filed: vec![0; ids],
            slot: vec![0; ids],
            total: 0.0,
        };
        for (n, members) in parts {
            if members.is_empty() {
                return Err(format!("size class {n} is empty"));
            }
            if n == 0 || n > clusters.cells() {
                return Err(format!(
                    "size class {n} is outside 1..={}",
                    clusters.cells()
                ));
            }
            let rate = state.physics.rate(n);
            if rate <= 0.0 {
                return Err(format!(
                    "size class {n} has rate {rate}, so it cannot be filed"
                ));
            }
            if cat.class_of_size[n] != NO_CLASS {
                return Err(format!("size class {n} appears twice"));
            }
            for (i, &id) in members.iter().enumerate() {
                if id as usize >= ids || !clusters.is_alive(id) {
                    return Err(format!(
                        "size class {n} lists cluster {id}, which is not alive"
                    ));
                }
                if clusters.size(id) != n {
                    return Err(format!(
                        "cluster {id} of size {} filed under size {n}",
                        clusters.size(id)
                    ));
                }
                if cat.filed[id as usize] != 0 {
                    return Err(format!("cluster {id} filed twice"));
                }
                cat.filed[id as usize] = n;
                cat.slot[id as usize] = i as u32;
            }
            cat.class_of_size[n] = cat.classes.len() as u32;
            cat.classes.push(Class { n, rate, members });
        }
        for &id in clusters.alive() {
            let n = clusters.size(id);
            if state.physics.rate(n) > 0.0 && cat.filed[id as usize] != n {
                return Err(format!(
                    "cluster {id} of size {n} and positive rate is not filed"
                ));
            }
        }
        cat.total = cat.fresh_total();
        Ok(cat)
    }
}

/// Event-driven engine state: the catalogue, the clock and the pending
/// next event.
#[derive(Clone, Debug)]
pub struct Kmc {
    catalogue: Catalogue,
    time: f64,
    /// Absolute time of the next event, once drawn (infinite when R = 0).
    next_event: Option<f64>,
    variant: KmcVariant,
}

impl Kmc {
    /// An engine for `state` at `time`; the first waiting time is drawn on
    /// the first call to `advance`.
    pub fn new(state: &State, time: f64) -> Kmc {
        Kmc {
            catalogue: Catalogue::build(state),
            time,
            next_event: None,
            variant: KmcVariant::Faithful,
        }
    }

    /// Like [`Kmc::new`], with a pending next event carried over (exact
    /// continuation from a checkpoint).
    pub fn with_pending(state: &State, time: f64, next_event: Option<f64>) -> Kmc {
        Kmc {
            next_event,
            ..Kmc::new(state, time)
        }
    }

    /// Replaces selection or clock by a deliberately wrong variant.
    pub fn set_variant(&mut self, variant: KmcVariant) {
        self.variant = variant;
    }

    /// An engine continuing exactly from saved parts: the catalogue in its
    /// saved order ([`Catalogue::to_parts`]), the clock, the pending event
    /// and the variant. Fails when the catalogue does not fit `state`.
    pub fn restore(
        state: &State,
        time: f64,
        next_event: Option<f64>,
        catalogue: Vec<(usize, Vec<u32>)>,
        variant: KmcVariant,
    ) -> Result<Kmc, String> {
        Ok(Kmc {
            catalogue: Catalogue::from_parts(state, catalogue)?,
            time,
            next_event,
            variant,
        })
    }

    /// The selection/clock variant in force.
    pub fn variant(&self) -> KmcVariant {
        self.variant
    }

    /// Compares the incrementally kept catalogue with `state`: every living
    /// cluster of positive rate filed once, under its current size, with the
    /// rate of that size, and nothing else. O(N + id bound).
    pub fn check_invariants(&self, state: &State) -> Result<(), String> {
        let fresh = Catalogue::from_parts(state, self.catalogue.to_parts())?;
        if fresh.filed != self.catalogue.filed {
            let id = (0..fresh.filed.len().max(self.catalogue.filed.len()))
                .find(|&i| fresh.filed.get(i) != self.catalogue.filed.get(i))
                .unwrap_or(0);
            return Err(format!(
                "catalogue files cluster {id} under size {:?}, recomputed {:?}",
                self.catalogue.filed.get(id),
                fresh.filed.get(id)
            ));
        }
        for c in &self.catalogue.classes {
            if c.rate != state.physics.rate(c.n) {
                return Err(format!(
                    "size class {} has rate {}, recomputed {}",
                    c.n,
                    c.rate,
                    state.physics.rate(c.n)
                ));
            }
        }
        self.catalogue.check_invariants().map_err(|e| e.0)
    }

    /// The pending next event time, if drawn.
    pub fn next_event(&self) -> Option<f64> {
        self.next_event
    }

    /// The rate catalogue (read-only).
    pub fn catalogue(&self) -> &Catalogue {
        &self.catalogue
    }

    /// Waiting time to the next event with total rate `r`, in sweeps.
    fn waiting_time(&self, r: f64, rng: &mut SimRng) -> f64 {
        if r <= 0.0 {
            return f64::INFINITY;
        }
        let units = match self.variant {
            KmcVariant::FixedWaitingTime => 1.0 / r,
            _ => rng.sample::<f64, _>(Exp1) / r,
        };
        units * super::SWEEPS_PER_TIME_UNIT
    }

    /// Performs one event at the current time (the cluster is picked
    /// by rate); `None` when the total rate is zero.
    pub fn step(&mut self, state: &mut State, rng: &mut SimRng) -> Option<Action> {
        let id = self
            .catalogue
            .pick(rng, self.variant == KmcVariant::SizeBiasedPick)?;
        let n = state.clusters.size(id);
        let decision = state.physics.decide_event(n, rng);
        let action = perform(state, id, None, decision, rng);
        // Only merges change sizes, hence rates.
        if !action.merge.absorbed.is_empty() {
            for &gone in &action.merge.absorbed {
                self.catalogue.update(&state.physics, gone, 0);
            }
            let survivor = action.merge.survivor;
            self.catalogue
                .update(&state.physics, survivor, state.clusters.size(survivor));
        }
        Some(action)
    }
}

impl Engine for Kmc {
    fn kind(&self) -> EngineKind {
        EngineKind::Kmc
    }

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
                    let t = self.time + self.waiting_time(self.catalogue.total_rate(), rng);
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
}
