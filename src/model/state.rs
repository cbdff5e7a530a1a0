//! The whole simulated system: parameters, lattice, cells and clusters, the
//! energy field and the action counters. Engine-independent: either engine
//! can continue a state produced by the other.
//!
//! [`State::check_invariants`] recomputes everything from scratch (O(L^2 +
//! n0^2) worst case through the energy rebuild) and reports the first
//! mismatch; property tests and `--check-invariants` use it.

use super::clusters::{Clusters, MooreFlood, NONE};
use super::deposit::{DepositError, deposit};
use super::energy::EnergyField;
use super::lattice::{Lattice, NO_SITE};
use super::params::{ParamError, Params};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Cumulative counts of actions by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    /// Actions that were simulated (stay-puts of the sweep included).
    pub actions: u64,
    /// Stay-put outcomes drawn by the sweep engine (M6.3).
    pub stays: u64,
    /// Accepted translations (the `moves` column).
    pub moves: u64,
    /// Translations drawn with no allowed direction (walls).
    pub moves_blocked: u64,
    /// Rolling attempts (M6.2).
    pub roll_attempts: u64,
    /// Rolling attempts of a cell with no empty neighbour.
    pub roll_no_site: u64,
    /// Rolls rejected by the Metropolis test.
    pub roll_rejected: u64,
    /// Rolls vetoed because they would split the cluster.
    pub roll_vetoed: u64,
    /// Accepted rolls (the `rolls` column).
    pub rolls: u64,
    /// Clusters absorbed by merges.
    pub merges: u64,
}

/// The simulated system.
#[derive(Clone, Debug)]
pub struct State {
    /// Validated parameters.
    pub params: Params,
    /// Geometry.
    pub lattice: Lattice,
    /// Occupancy and membership.
    pub clusters: Clusters,
    /// Energy field (M3).
    pub energy: EnergyField,
    /// Action counts.
    pub counters: Counters,
}

/// Error building the initial state.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    /// Parameters out of range.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// Deposition impossible.
    #[error(transparent)]
    Deposit(#[from] DepositError),
}

/// First mismatch found by [`State::check_invariants`].
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("invariant violated: {0}")]
pub struct InvariantError(pub String);

impl State {
    /// Deposits the cells (M2) with `rng` and builds clusters and energy.
    pub fn new<R: Rng + ?Sized>(params: &Params, rng: &mut R) -> Result<State, StateError> {
        params.validate()?;
        let lattice = Lattice::new(params.l, params.boundary);
        let sites = deposit(&lattice, params.n0, params.deposition, rng)?;
        Ok(State::from_sites(params.clone(), lattice, &sites))
    }

    /// A state with cells at the given distinct sites (hand-built cases).
    pub fn from_sites(params: Params, lattice: Lattice, sites: &[u32]) -> State {
        let clusters = Clusters::new(&lattice, sites);
        let energy = EnergyField::from_occupied(
            &lattice,
            params.neighbourhood,
            params.eps,
            clusters.occupied_sites(),
        );
        State {
            params,
            lattice,
            clusters,
            energy,
            counters: Counters::default(),
        }
    }

    /// Size of the largest cluster.
    pub fn largest(&self) -> usize {
        self.clusters
            .alive()
            .iter()
            .map(|&c| self.clusters.size(c))
            .max()
            .unwrap_or(0)
    }

    /// Recomputes occupancy, clusters and the energy field from the cell
    /// positions alone and compares them with the incremental state.
    pub fn check_invariants(&self) -> Result<(), InvariantError> {
        self.check_clusters()?;
        self.check_energy()
    }

    /// [`State::check_invariants`] without the energy field: occupancy,
    /// membership, labels and connectivity. For a state whose field was
    /// just rebuilt from its cells (a restored checkpoint), where comparing
    /// it with a second rebuild could not fail.
    pub fn check_clusters(&self) -> Result<(), InvariantError> {
        let fail = |m: String| Err(InvariantError(m));
        let c = &self.clusters;
        let lat = &self.lattice;
        let sites = c.cell_sites();
        if sites.len() != self.params.n0 {
            return fail(format!(
                "{} cells, expected n0 = {}",
                sites.len(),
                self.params.n0
            ));
        }
        // Occupancy is a bijection between cells and occupied sites.
        let mut occupied = 0;
        for s in 0..lat.sites() as u32 {
            if let Some(cell) = c.cell_at(s) {
                occupied += 1;
                if c.site_of(cell) != s {
                    return fail(format!(
                        "site {s} holds cell {cell} which sits at {}",
                        c.site_of(cell)
                    ));
                }
            }
        }
        if occupied != sites.len() {
            return fail(format!(
                "{occupied} occupied sites for {} cells",
                sites.len()
            ));
        }
        // Membership lists agree with labels; sizes add up.
        let mut total = 0;
        for &id in c.alive() {
            let members = c.members(id);
            if members.is_empty() {
                return fail(format!("alive cluster {id} is empty"));
            }
            for &cell in members {
                if c.cluster_of(cell) != id {
                    return fail(format!(
                        "cell {cell} listed in {id} but labelled {}",
                        c.cluster_of(cell)
                    ));
                }
            }
            total += members.len();
        }
        if total != sites.len() {
            return fail(format!(
                "clusters hold {total} cells, expected {}",
                sites.len()
            ));
        }
        // Labels equal the Moore-connected components: every contact joins
        // cells of one cluster (no two clusters touch), and each cluster is
        // connected.
        for (cell, &s) in sites.iter().enumerate() {
            let id = c.cluster_of(cell as u32);
            if !c.is_alive(id) {
                return fail(format!("cell {cell} labelled with retired cluster {id}"));
            }
            for nb in lat.moore_row(s) {
                if nb != NO_SITE {
                    let other = c.cluster_at(nb);
                    if other != NONE && other != id {
                        return fail(format!(
                            "clusters {id} and {other} touch at sites {s}, {nb}"
                        ));
                    }
                }
            }
        }
        let mut seen = vec![false; sites.len()];
        let mut flood = MooreFlood::default();
        for &id in c.alive() {
            let start = c.members(id)[0];
            seen[start as usize] = true;
            let mut reached = 1;
            flood.fill(
                c.site_of(start),
                |s| lat.moore(s),
                |_, _, s| match c.cell_at(s) {
                    Some(o) if !seen[o as usize] => {
                        seen[o as usize] = true;
                        reached += 1;
                        true
                    }
                    _ => false,
                },
            );
            if reached != c.size(id) {
                return fail(format!(
                    "cluster {id} of size {} is not connected ({reached} reachable)",
                    c.size(id)
                ));
            }
        }
        Ok(())
    }

    /// The energy field against a rebuild from the cell positions.
    fn check_energy(&self) -> Result<(), InvariantError> {
        let fail = |m: String| Err(InvariantError(m));
        let lat = &self.lattice;
        let sites = self.clusters.cell_sites();
        let fresh = self.energy.rebuilt(lat, sites.iter().copied());
        if fresh.keys() != self.energy.keys() {
            let s = (0..lat.sites())
                .find(|&s| fresh.keys()[s] != self.energy.keys()[s])
                .unwrap_or(0) as u32;
            return fail(format!(
                "energy field at site {s}: {:?}, recomputed {:?}",
                self.energy.counts_at(s),
                fresh.counts_at(s)
            ));
        }
        if fresh.pairs() != self.energy.pairs() {
            return fail(format!(
                "pair counts {:?}, recomputed {:?}",
                self.energy.pairs(),
                fresh.pairs()
            ));
        }
        Ok(())
    }
}
