//! The clusters of a [`State`] measured at one sample time: each cluster's
//! [`ClusterShape`] (docs/model.md M9), whether it is an aggregate and
//! whether it can still translate, and the size distribution.
//!
//! Role: the bridge between the simulation state and the pure per-cluster
//! functions of [`super::geometry`]. It reads the state only; it is called by
//! observers at sample times, never by an engine.
//!
//! Conventions:
//! - An *aggregate* is a cluster with n >= n_c, or n >= n_min when n_c is
//!   `inf` (docs/model.md M9); see [`is_aggregate`].
//! - A cluster is *mobile* when it may still translate (n < n_c, M6), the
//!   convention of the snapshot pictures.
//! - Clusters are listed in increasing id order (ids are stable, M4), so
//!   every table derived from a census is deterministic.
//!
//! Cost: O(n0 log n0) per census in the worst case: the cells are visited
//! once (a cluster of n cells costs O(n log n), a single cell O(1); see
//! [`super::geometry`]).

use super::geometry::{ClusterShape, cluster_shape};
use crate::model::lattice::Lattice;
use crate::model::params::{CriticalSize, Params};
use crate::model::state::State;

/// One cluster at a sample time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Cluster id (stable across the run).
    pub id: u32,
    /// n >= n_c (or n >= n_min when n_c is `inf`).
    pub aggregate: bool,
    /// The cluster may still translate (n < n_c).
    pub mobile: bool,
    /// Its geometric observables.
    pub shape: ClusterShape,
}

/// Whether a cluster of `n` cells is an aggregate under `params`
/// (docs/model.md M9).
pub fn is_aggregate(params: &Params, n: usize) -> bool {
    match params.n_c {
        CriticalSize::Finite(nc) => n as u64 >= nc,
        CriticalSize::Infinite => n >= params.n_min,
    }
}

/// Every living cluster of `state`, measured, in increasing id order.
pub fn census(state: &State) -> Vec<Measured> {
    let mut all = Vec::with_capacity(state.clusters.count());
    for_each_cluster(state, |m| all.push(m));
    all
}

/// Measures every living cluster of `state` in increasing id order and hands
/// each to `f`, without collecting them.
///
/// The sites of all clusters are first gathered cluster by cluster in one
/// sequential pass over the cells ([`Grouped`]), so the state is read in
/// order rather than through each cluster's member list; the sites of a
/// cluster then come in increasing cell id, and every observable is
/// independent of that order (see [`super::geometry`]).
pub fn for_each_cluster(state: &State, f: impl FnMut(Measured)) {
    Grouped::of(state).for_each_cluster(&state.lattice, &state.params, f);
}

/// The sites of a state's cells grouped by cluster id: all that a census
/// reads, detached from the state, so that the clusters can be measured
/// while the simulation goes on (see `run::observers::Timeseries`).
#[derive(Debug)]
pub struct Grouped {
    /// The sites of cluster id in `sites[end[id - 1]..end[id]]` (from 0 for
    /// id = 0), in increasing cell id.
    sites: Vec<u32>,
    end: Vec<u32>,
}

impl Grouped {
    /// The cells of `state`, grouped (a counting sort by cluster id,
    /// O(cells + ids)).
    pub fn of(state: &State) -> Grouped {
        let c = &state.clusters;
        let ids = c.id_bound();
        // A counting sort: first end[id + 1] = the number of cells of id,
        // then end[id] = the first slot of id, which filling advances to
        // the first slot of id + 1; so afterwards cluster id holds
        // end[id - 1]..end[id], without a second array of cursors.
        let mut end = vec![0u32; ids + 1];
        for cell in 0..c.cells() as u32 {
            end[c.cluster_of(cell) as usize + 1] += 1;
        }
        for id in 0..ids {
            end[id + 1] += end[id];
        }
        let mut sites = vec![0u32; c.cells()];
        for (cell, &site) in c.cell_sites().iter().enumerate() {
            let id = c.cluster_of(cell as u32) as usize;
            sites[end[id] as usize] = site;
            end[id] += 1;
        }
        end.pop();
        Grouped { sites, end }
    }

    /// The sites, in the same order, with `mark` or-ed into the first site
    /// of each cluster (the grouping's only trace; `mark` must be a bit no
    /// site has).
    pub fn into_marked(self, mark: u32) -> Vec<u32> {
        let mut sites = self.sites;
        let mut begin = 0;
        for &end in &self.end {
            if end > begin {
                debug_assert_eq!(sites[begin as usize] & mark, 0);
                sites[begin as usize] |= mark;
            }
            begin = end;
        }
        sites
    }

    /// Measures every cluster of the grouped cells (on `lattice`, under
    /// `params`) in increasing id order and hands each to `f`.
    pub fn for_each_cluster(
        &self,
        lattice: &Lattice,
        params: &Params,
        mut f: impl FnMut(Measured),
    ) {
        let mut begin = 0;
        for (id, &end) in self.end.iter().enumerate() {
            let range = begin as usize..end as usize;
            begin = end;
            if range.is_empty() {
                continue; // retired by a merge
            }
            let n = range.len();
            f(Measured {
                id: id as u32,
                aggregate: is_aggregate(params, n),
                mobile: crate::model::rates::mobile(params.n_c, n),
                shape: cluster_shape(lattice, &self.sites[range]),
            });
        }
    }
}

/// The size distribution: `(size, number of clusters of that size)` for
/// every size present, in increasing size. O(N + largest size) for N
/// clusters.
pub fn size_histogram(state: &State) -> Vec<(usize, usize)> {
    let c = &state.clusters;
    let mut counts = vec![0usize; state.largest() + 1];
    for &id in c.alive() {
        counts[c.size(id)] += 1;
    }
    counts
        .into_iter()
        .enumerate()
        .filter(|&(_, k)| k > 0)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::lattice::Lattice;
    use crate::model::params::Boundary;
    use crate::observe::geometry::cluster_shape;

    fn state(l: usize, boundary: Boundary, cells: &[(i32, i32)], n_c: CriticalSize) -> State {
        let params = Params {
            l,
            n0: cells.len(),
            n_c,
            boundary,
            ..Params::default()
        };
        let lattice = Lattice::new(l, boundary);
        let sites: Vec<u32> = cells.iter().map(|&(x, y)| lattice.site(x, y)).collect();
        State::from_sites(params, lattice, &sites)
    }

    #[test]
    fn census_matches_hand_built_shapes() {
        // A 4x4 square across the periodic corner, a chain of 3, a single cell.
        let mut cells = Vec::new();
        for dy in 0..4 {
            for dx in 0..4 {
                cells.push(((18 + dx) % 20, (19 + dy) % 20));
            }
        }
        cells.extend([(5, 5), (6, 5), (7, 5), (10, 12)]);
        let st = state(20, Boundary::Periodic, &cells, CriticalSize::Finite(10));
        let got = census(&st);
        assert_eq!(got.len(), 3);
        for m in &got {
            let sites: Vec<u32> = st
                .clusters
                .members(m.id)
                .iter()
                .map(|&c| st.clusters.site_of(c))
                .collect();
            assert_eq!(
                format!("{:?}", m.shape),
                format!("{:?}", cluster_shape(&st.lattice, &sites))
            );
            assert_eq!(m.aggregate, m.shape.n >= 10);
            assert_eq!(m.mobile, m.shape.n < 10);
        }
        let square = got.iter().find(|m| m.shape.n == 16).unwrap();
        assert_eq!((square.shape.perimeter, square.shape.bonds), (16, 42));
        assert!(!square.shape.spanning);
        assert_eq!(size_histogram(&st), vec![(1, 1), (3, 1), (16, 1)]);
        // Ids increase.
        assert!(got.windows(2).all(|w| w[0].id < w[1].id));
    }

    #[test]
    fn aggregates_with_infinite_critical_size_use_n_min() {
        let st = state(10, Boundary::Walls, &[(1, 1)], CriticalSize::Infinite);
        assert!(!is_aggregate(&st.params, 9));
        assert!(is_aggregate(&st.params, 10));
        let m = census(&st)[0];
        assert!(m.mobile && !m.aggregate);
    }
}
