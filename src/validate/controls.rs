//! The positive controls: every deliberately wrong rate, veto, selection or
//! clock of the validation suite, and nowhere else.
//!
//! Each wrong piece implements the same interface as the model's piece it
//! replaces ([`Physics`], [`Selection`], [`Clock`]), so a control engine is
//! the production engine with one part swapped; no production type carries
//! a flag for them. The suite must reject every [`Control`] (see
//! `validation/README.md`); `tests/kmc.rs` feeds the same pieces to its own
//! statistical tests.

use crate::engine::catalogue::SizeClasses;
use crate::engine::clock::{Clock, Poisson, SWEEPS_PER_TIME_UNIT};
use crate::engine::kmc::Kmc;
use crate::engine::select::Selection;
use crate::engine::{Engine, SimRng};
use crate::model::clusters::Clusters;
use crate::model::lattice::Lattice;
use crate::model::params::Params;
use crate::model::rates::{Rates, mobile};
use crate::model::rules::{Model, Physics};
use crate::model::state::{InvariantError, State};
use rand::RngExt;
use serde::Serialize;

/// Mobility mu/n^2 instead of mu/n (M6.1).
#[derive(Clone, Copy, Debug)]
pub struct MobilityInverseSquare(pub Rates);

impl Physics for MobilityInverseSquare {
    fn p_move(&self, n: usize) -> f64 {
        if !mobile(self.0.n_c(), n) {
            return 0.0;
        }
        let n = n as f64;
        (self.0.mu() / (n * n)).min(1.0)
    }

    fn p_roll_given_no_move(&self, n: usize) -> f64 {
        self.0.p_roll_given_no_move(n)
    }

    fn stays_connected(&self, c: &mut Clusters, l: &Lattice, id: u32, from: u32, to: u32) -> bool {
        c.stays_connected(l, id, from, to)
    }
}

/// Rolls that ignore the connectivity veto of M7.
#[derive(Clone, Copy, Debug)]
pub struct IgnoreVeto(pub Model);

impl Physics for IgnoreVeto {
    fn p_move(&self, n: usize) -> f64 {
        self.0.p_move(n)
    }

    fn p_roll_given_no_move(&self, n: usize) -> f64 {
        self.0.p_roll_given_no_move(n)
    }

    fn stays_connected(&self, _: &mut Clusters, _: &Lattice, _: u32, _: u32, _: u32) -> bool {
        true
    }
}

/// Rejection-free roll weights without the factor 1/k_c of the uniform
/// target choice (M8.1): a cell with many empty neighbours rolls too often.
#[derive(Clone, Copy, Debug)]
pub struct DropEmptySiteFactor(pub Model);

impl Physics for DropEmptySiteFactor {
    fn p_move(&self, n: usize) -> f64 {
        self.0.p_move(n)
    }

    fn p_roll_given_no_move(&self, n: usize) -> f64 {
        self.0.p_roll_given_no_move(n)
    }

    fn stays_connected(&self, c: &mut Clusters, l: &Lattice, id: u32, from: u32, to: u32) -> bool {
        c.stays_connected(l, id, from, to)
    }

    fn roll_weight(&self, _empty: usize, acceptances: f64) -> f64 {
        acceptances
    }
}

/// A deterministic waiting time 1/R instead of Exp(R) (M8).
#[derive(Clone, Copy, Debug, Default)]
pub struct FixedWaitingTime;

impl Clock for FixedWaitingTime {
    fn waiting_time(&self, rate: f64, _rng: &mut SimRng) -> f64 {
        if rate <= 0.0 {
            return f64::INFINITY;
        }
        1.0 / rate * SWEEPS_PER_TIME_UNIT
    }
}

/// Items picked with probability proportional to key * weight: with the
/// engine's filing (key = size n, weight = a(n)), clusters are picked by
/// n a(n) instead of a(n).
#[derive(Clone, Debug)]
pub struct SizeBiasedPick(SizeClasses);

impl SizeBiasedPick {
    /// The members of the class at `u`, a position in the unbiased total
    /// mapped onto the biased weights (so the control is picked among the
    /// other groups of an engine as often as the model's selection, but
    /// biased inside).
    fn members_at(&self, u: f64) -> Option<&[u32]> {
        let biased = |c: &crate::engine::catalogue::Class| {
            c.weight() * c.members().len() as f64 * c.key() as f64
        };
        let total: f64 = self.0.classes().iter().map(biased).sum();
        if total <= 0.0 {
            return None;
        }
        let mut u = u / self.0.total() * total;
        let mut chosen = None;
        for c in self.0.classes() {
            chosen = Some(c);
            let w = biased(c);
            if u < w {
                break;
            }
            u -= w;
        }
        Some(chosen?.members())
    }
}

impl Selection for SizeBiasedPick {
    fn with_capacity(ids: usize, keys: usize) -> Self {
        SizeBiasedPick(SizeClasses::with_capacity(ids, keys))
    }

    fn update(&mut self, id: u32, key: usize, weight: f64) {
        self.0.update(id, key, weight);
    }

    fn total(&self) -> f64 {
        self.0.total()
    }

    fn pick_at(&self, u: f64, rng: &mut SimRng) -> Option<u32> {
        let members = self.members_at(u)?;
        members.get(rng.random_range(0..members.len())).copied()
    }

    fn pick_with(&self, u: f64, bits: u64, rng: &mut SimRng) -> Option<u32> {
        let members = self.members_at(u)?;
        let i = crate::engine::select::uniform_index(bits, members.len(), rng);
        members.get(i).copied()
    }

    fn key_of(&self, id: u32) -> Option<usize> {
        self.0.key_of(id)
    }

    fn filed(&self) -> Vec<(u32, usize, f64)> {
        self.0.filed()
    }

    fn check(&self) -> Result<(), InvariantError> {
        self.0.check()
    }
}

/// A deliberately wrong engine that the suite must reject.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Control {
    /// Waiting time 1/R instead of Exp(R).
    FixedWaitingTime,
    /// Mobility mu/n^2 instead of mu/n.
    MobilityInverseSquare,
    /// beta multiplied by 1.2.
    BetaScaled,
    /// Rolls that ignore the connectivity veto.
    IgnoreVeto,
    /// Clusters picked with probability proportional to n a(n).
    SizeBiasedPick,
    /// Rejection-free roll weights without the factor 1/k_c.
    DropEmptySiteFactor,
}

/// Every control, in report order.
pub const CONTROLS: [Control; 6] = [
    Control::FixedWaitingTime,
    Control::MobilityInverseSquare,
    Control::BetaScaled,
    Control::IgnoreVeto,
    Control::SizeBiasedPick,
    Control::DropEmptySiteFactor,
];

/// Factor applied to beta by [`Control::BetaScaled`].
pub const BETA_FACTOR: f64 = 1.2;

/// An engine of any kind, as the suite runs it.
pub type BoxedEngine = Box<dyn Engine + Send>;

impl Control {
    /// Name used in reports.
    pub fn name(&self) -> &'static str {
        match self {
            Control::FixedWaitingTime => "fixed-waiting-time",
            Control::MobilityInverseSquare => "mobility-inverse-square",
            Control::BetaScaled => "beta-scaled-1.2",
            Control::IgnoreVeto => "ignore-veto",
            Control::SizeBiasedPick => "size-biased-pick",
            Control::DropEmptySiteFactor => "drop-empty-site-factor",
        }
    }

    /// What is wrong, in words.
    pub fn description(&self) -> &'static str {
        match self {
            Control::FixedWaitingTime => "kmc with waiting time 1/R instead of Exp(R)",
            Control::MobilityInverseSquare => "kmc with mobility mu/n^2 instead of mu/n",
            Control::BetaScaled => "kmc with beta multiplied by 1.2",
            Control::IgnoreVeto => "kmc whose rolls ignore the connectivity veto (M7)",
            Control::SizeBiasedPick => {
                "kmc picking clusters with probability proportional to n a(n)"
            }
            Control::DropEmptySiteFactor => {
                "kmc whose rejection-free roll weights lack the factor 1/k_c (M8.1)"
            }
        }
    }

    /// The parameters the wrong engine runs with (those of the case, but
    /// for [`Control::BetaScaled`]).
    pub fn params(&self, params: &Params) -> Params {
        let mut p = params.clone();
        if *self == Control::BetaScaled {
            p.beta *= BETA_FACTOR;
        }
        p
    }

    /// The wrong engine for `state` (deposited with [`Control::params`]) at
    /// t = 0.
    pub fn engine(&self, state: &State) -> BoxedEngine {
        let model = Model::new(&state.params);
        match self {
            Control::FixedWaitingTime => Box::new(Kmc::<Model, SizeClasses, _>::with_parts(
                state,
                0.0,
                model,
                FixedWaitingTime,
            )),
            Control::MobilityInverseSquare => Box::new(Kmc::<_, SizeClasses, _>::with_parts(
                state,
                0.0,
                MobilityInverseSquare(*model.rates()),
                Poisson,
            )),
            Control::BetaScaled => Box::new(Kmc::new(state, 0.0)),
            Control::IgnoreVeto => Box::new(Kmc::<_, SizeClasses, _>::with_parts(
                state,
                0.0,
                IgnoreVeto(model),
                Poisson,
            )),
            Control::SizeBiasedPick => Box::new(Kmc::<_, SizeBiasedPick, _>::with_parts(
                state, 0.0, model, Poisson,
            )),
            Control::DropEmptySiteFactor => Box::new(Kmc::<_, SizeClasses, _>::with_parts(
                state,
                0.0,
                DropEmptySiteFactor(model),
                Poisson,
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::sweep::Sweep;
    use crate::engine::{Simulation, replica_stream};
    use crate::observe::census::census;
    use crate::run::ensemble::{Collect, run_replica};

    /// The control that ignores the connectivity veto leaves clusters
    /// disconnected without relabelling; sampling must flag them (and leave
    /// them out of geometric means), not panic.
    #[test]
    fn ignore_veto_leaves_disconnected_clusters_that_sampling_survives() {
        let params = Params {
            l: 24,
            n0: 150,
            beta: 0.5,
            t_max: 300,
            ..Params::default()
        };
        let mut rng = replica_stream(params.seed, 0);
        let state = State::new(&params, &mut rng).unwrap();
        let engine = Sweep::with_physics(&state, 0.0, IgnoreVeto(Model::new(&params)));
        let mut sim = Simulation { state, rng, engine };
        let mut collect = Collect::default();
        let times: Vec<u64> = (0..=300).step_by(10).collect();
        run_replica(&mut sim, &times, &mut [&mut collect], None).unwrap();
        assert_eq!(collect.0.len(), times.len());
        let disconnected = census(&sim.state)
            .iter()
            .filter(|m| m.shape.disconnected)
            .count();
        assert!(
            disconnected > 0,
            "the control produced no disconnected cluster"
        );
        assert!(collect.0.last().unwrap().spanning_all >= disconnected);
    }
}
