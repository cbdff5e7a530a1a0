//! Cells and clusters (docs/model.md M4): occupancy, membership, merging and
//! the connectivity veto of M7.
//!
//! Cells have stable ids `0..n0`; `site_cell` maps a site to its cell and
//! `cell_site` back. Cluster ids are the ids of the initial clusters: a merge
//! keeps the id of its largest part and retires the others, and clusters
//! never split, so no id is ever reused. `alive` lists the living cluster ids
//! (an [`IdSet`]: O(1) insert, remove and uniform pick by position); member
//! lists share one arena ([`Lists`]), so that a small cluster costs a few
//! bytes, not a vector of its own.
//!
//! Costs: lookups O(1); a merge moves the cells of the smaller parts only;
//! the connectivity veto decides most moves from the 8 sites around the
//! moving cell in O(1) (a 256-entry table) and searches, from both sides at
//! once, only when that local test cannot decide, so a search costs about the
//! size of the smaller of the pieces it separates. [`MooreFlood`] is the
//! flood fill behind every other Moore-connectivity search (labelling here,
//! the invariant check, the observables' walk): O(8) per node reached.

use super::lattice::{Lattice, NO_SITE};
use super::lists::{IdSet, Lists};
use std::collections::VecDeque;

/// Marker for "no cell" / "no cluster".
pub const NONE: u32 = u32::MAX;

/// The 8 sites around a cell in cyclic order (clockwise), as (dx, dy).
const RING: [(i32, i32); 8] = [
    (-1, -1),
    (0, -1),
    (1, -1),
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
];

/// The index in [`DIRS`](super::lattice::DIRS) of each position of [`RING`].
const RING_DIRS: [usize; 8] = [0, 1, 2, 4, 7, 6, 5, 3];

/// Number of Moore-connected groups formed by the occupied ring positions of
/// an 8-bit mask (bit i = `RING[i]`), computed at compile time.
const RING_GROUPS: [u8; 256] = ring_groups_table();

/// [`RING_GROUPS`] of a mask in [`DIRS`](super::lattice::DIRS) order (bit d
/// = direction d), computed at compile time.
const DIR_GROUPS: [u8; 256] = {
    let mut table = [0u8; 256];
    let mut mask = 0;
    while mask < 256 {
        let mut ring = 0;
        let mut i = 0;
        while i < 8 {
            if mask & (1 << RING_DIRS[i]) != 0 {
                ring |= 1 << i;
            }
            i += 1;
        }
        table[mask] = RING_GROUPS[ring];
        mask += 1;
    }
    table
};

/// For each Moore direction of a step, the directions (indices into
/// [`DIRS`](super::lattice::DIRS), ascending) from the new site to the
/// sites that were not next to the old one (nor the old site itself), and
/// how many there are.
const NEW_AFTER_STEP: [([u8; 5], u8); 8] = {
    use super::lattice::DIRS;
    let mut table = [([0u8; 5], 0u8); 8];
    let mut step = 0;
    while step < 8 {
        let mut d = 0;
        while d < 8 {
            let (x, y) = (DIRS[d].0 + DIRS[step].0, DIRS[d].1 + DIRS[step].1);
            if x.abs() > 1 || y.abs() > 1 {
                let (dirs, n) = &mut table[step];
                dirs[*n as usize] = d as u8;
                *n += 1;
            }
            d += 1;
        }
        step += 1;
    }
    table
};

const fn ring_groups_table() -> [u8; 256] {
    let mut table = [0u8; 256];
    let mut mask = 0;
    while mask < 256 {
        // Union-find over 8 positions, adjacency = Chebyshev distance 1.
        let mut parent = [0usize; 8];
        let mut i = 0;
        while i < 8 {
            parent[i] = i;
            i += 1;
        }
        let mut a = 0;
        while a < 8 {
            let mut b = a + 1;
            while b < 8 {
                let on = (mask >> a) & 1 == 1 && (mask >> b) & 1 == 1;
                let dx = RING[a].0 - RING[b].0;
                let dy = RING[a].1 - RING[b].1;
                if on && dx * dx <= 1 && dy * dy <= 1 {
                    let mut ra = a;
                    while parent[ra] != ra {
                        ra = parent[ra];
                    }
                    let mut rb = b;
                    while parent[rb] != rb {
                        rb = parent[rb];
                    }
                    parent[ra] = rb;
                }
                b += 1;
            }
            a += 1;
        }
        let mut groups = 0;
        let mut i = 0;
        while i < 8 {
            if (mask >> i) & 1 == 1 && parent[i] == i {
                groups += 1;
            }
            i += 1;
        }
        table[mask] = groups;
        mask += 1;
    }
    table
}

/// Which merges a move caused.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Merge {
    /// The id that survives (the largest part; the mover if nothing merged).
    pub survivor: u32,
    /// Ids retired by this merge, in the order they were absorbed.
    pub absorbed: Vec<u32>,
}

/// Everything that defines a [`Clusters`] value, in a plain serialisable
/// form (checkpoints). Orders matter: `alive` is the order of uniform cluster
/// picks and each member list the order of uniform cell picks, so both are
/// kept as they are, not sorted.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClustersParts {
    /// Site of each cell, by cell id.
    pub cell_site: Vec<u32>,
    /// Cells of each cluster id, in member order (empty once retired);
    /// written as a list of lists.
    pub members: Lists,
    /// Living cluster ids in the order of `Clusters::alive`.
    pub alive: Vec<u32>,
}

/// A borrowed [`Clusters`] that serialises exactly as its [`ClustersParts`]
/// would (the same fields, in the same order), without copying them.
#[derive(Clone, Copy, Debug)]
pub struct ClustersView<'a>(&'a Clusters);

impl ClustersView<'_> {
    /// The parts, copied.
    pub fn to_parts(&self) -> ClustersParts {
        self.0.to_parts()
    }
}

impl serde::Serialize for ClustersView<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = serializer.serialize_struct("ClustersParts", 3)?;
        st.serialize_field("cell_site", &self.0.cell_site)?;
        st.serialize_field("members", &self.0.members)?;
        st.serialize_field("alive", self.0.alive.as_slice())?;
        st.end()
    }
}

/// Why [`Clusters::from_parts`] refused its input.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("inconsistent cluster data: {0}")]
pub struct PartsError(pub String);

/// Occupancy and cluster membership.
#[derive(Clone, Debug)]
pub struct Clusters {
    site_cell: Vec<u32>,
    cell_site: Vec<u32>,
    cell_cluster: Vec<u32>,
    members: Lists,
    alive: IdSet,
    // Scratch for the connectivity search: a 16-bit stamp per cell (2
    // bytes, not 4), the marks cleared once every 32 767 searches.
    mark: Vec<u16>,
    stamp: u16,
    queues: [VecDeque<u32>; 2],
}

impl Clusters {
    /// Places cells at the given distinct sites (cell i at `sites[i]`) and
    /// groups them into their Moore-connected components (M2, M4).
    pub fn new(lattice: &Lattice, sites: &[u32]) -> Clusters {
        let mut site_cell = super::pages::filled(lattice.sites(), NONE);
        for (i, &s) in sites.iter().enumerate() {
            assert_eq!(
                site_cell[s as usize], NONE,
                "deposition sites must be distinct"
            );
            site_cell[s as usize] = i as u32;
        }
        let n = sites.len();
        let mut c = Clusters {
            site_cell,
            cell_site: sites.to_vec(),
            cell_cluster: vec![NONE; n],
            members: Lists::with_capacity(n, n),
            alive: IdSet::with_capacity(n),
            mark: vec![0; n],
            stamp: 0,
            queues: [VecDeque::new(), VecDeque::new()],
        };
        // The occupied Moore directions of every cell, found in one pass in
        // site order (the rows it reads stay in the cache): most cells at a
        // low density touch nothing, and the flood below reads the lattice
        // only in the directions that hold a cell.
        let mut around = vec![0u8; n];
        for s in c.occupied_sites() {
            let mut mask = 0u8;
            for (d, q) in lattice.moore_row(s).into_iter().enumerate() {
                if q != NO_SITE && c.site_cell[q as usize] != NONE {
                    mask |= 1 << d;
                }
            }
            around[c.site_cell[s as usize] as usize] = mask;
        }
        // Member lists in the order the flood claims the cells: the order of
        // uniform cell picks, so it must not change. (Skipping the empty
        // directions skips only sites the flood would not claim.)
        let mut flood = MooreFlood::default();
        let mut cells = Vec::new();
        for start in 0..n as u32 {
            if c.cell_cluster[start as usize] != NONE {
                continue;
            }
            let id = c.members.ids() as u32;
            cells.clear();
            cells.push(start);
            c.cell_cluster[start as usize] = id;
            if around[start as usize] == 0 {
                c.members.push(&cells);
                c.alive.insert(id);
                continue;
            }
            let (site_cell, cell_cluster) = (&c.site_cell, &mut c.cell_cluster);
            flood.fill(
                sites[start as usize],
                |s| {
                    let mask = around[site_cell[s as usize] as usize];
                    let row = lattice.moore_row(s);
                    std::array::from_fn(|d| (mask >> d & 1 == 1).then_some(row[d]))
                },
                |_, _, s| {
                    let other = site_cell[s as usize];
                    let join = other != NONE && cell_cluster[other as usize] == NONE;
                    if join {
                        cell_cluster[other as usize] = id;
                        cells.push(other);
                    }
                    join
                },
            );
            c.members.push(&cells);
            c.alive.insert(id);
        }
        // About 0.75 clusters per cell at density 0.05: return the rest.
        c.members.shrink_to_fit();
        c.alive.shrink_to_fit();
        c
    }

    /// Number of cells.
    #[inline]
    pub fn cells(&self) -> usize {
        self.cell_site.len()
    }

    /// Number of living clusters, N(t).
    #[inline]
    pub fn count(&self) -> usize {
        self.alive.len()
    }

    /// Living cluster ids, in the order used for uniform picks.
    #[inline]
    pub fn alive(&self) -> &[u32] {
        self.alive.as_slice()
    }

    /// Whether cluster `id` is alive.
    #[inline]
    pub fn is_alive(&self, id: u32) -> bool {
        self.members.len(id) > 0
    }

    /// Total number of cluster ids ever used (alive or retired).
    #[inline]
    pub fn id_bound(&self) -> usize {
        self.members.ids()
    }

    /// Cell ids of cluster `id` (empty when retired).
    #[inline]
    pub fn members(&self, id: u32) -> &[u32] {
        self.members.get(id)
    }

    /// Prefetch hints, for an engine that knows a few events ahead which
    /// cluster or cell it will probably use (`engine::kmc::ahead`); any
    /// argument is safe, a stale one only prefetches in vain. The member
    /// record of cluster `id`.
    #[inline]
    pub fn hint_cluster(&self, id: u32) {
        self.members.hint_span(id);
    }

    /// The arena position and size of cluster `id` (for
    /// [`Clusters::hint_cells`]), its first `up_to` cells prefetched.
    #[inline]
    pub fn hint_members(&self, id: u32, up_to: usize) -> Option<(u32, u32)> {
        self.members.hint_list(id, up_to)
    }

    /// The cells at arena positions `start..start + len` (from
    /// [`Clusters::hint_members`]; fewer where the arena ends).
    #[inline]
    pub fn cells_at(&self, start: u32, len: u32) -> &[u32] {
        self.members.arena_from(start, len)
    }

    /// Prefetches the sites of the cells at arena positions `start..start +
    /// len` ([`Clusters::cells_at`]).
    #[inline]
    pub fn hint_cells(&self, start: u32, len: u32) {
        for &c in self.cells_at(start, len) {
            self.hint_cell(c);
        }
    }

    /// Prefetches the site of `cell` (any id).
    #[inline]
    pub fn hint_cell(&self, cell: u32) {
        super::pages::prefetch(self.cell_site.as_ptr().wrapping_add(cell as usize));
    }

    /// The site of `cell` (any id: `None` past the cells).
    #[inline]
    pub fn hint_site(&self, cell: u32) -> Option<u32> {
        self.cell_site.get(cell as usize).copied()
    }

    /// Prefetches the occupancy of the sites `margin` around the box of
    /// columns `x0..=x1` and rows `y0..=y1` (unwrapped at the edges: a hint).
    #[inline]
    pub fn hint_box(&self, side: usize, [x0, x1, y0, y1]: [i32; 4], margin: i32) {
        super::pages::prefetch_box(&self.site_cell, side, [x0, x1, y0, y1], margin);
    }

    /// Size of cluster `id`.
    #[inline]
    pub fn size(&self, id: u32) -> usize {
        self.members.len(id)
    }

    /// Site of a cell.
    #[inline]
    pub fn site_of(&self, cell: u32) -> u32 {
        self.cell_site[cell as usize]
    }

    /// Cluster of a cell.
    #[inline]
    pub fn cluster_of(&self, cell: u32) -> u32 {
        self.cell_cluster[cell as usize]
    }

    /// Cell at a site, if any.
    #[inline]
    pub fn cell_at(&self, s: u32) -> Option<u32> {
        let c = self.site_cell[s as usize];
        (c != NONE).then_some(c)
    }

    /// Cluster at a site, or [`NONE`].
    #[inline]
    pub fn cluster_at(&self, s: u32) -> u32 {
        match self.site_cell[s as usize] {
            NONE => NONE,
            c => self.cell_cluster[c as usize],
        }
    }

    /// The cell at every site, by site ([`NONE`] where empty).
    #[inline]
    pub fn site_cells(&self) -> &[u32] {
        &self.site_cell
    }

    /// The occupied sites in increasing order (one pass over the lattice).
    pub fn occupied_sites(&self) -> impl Iterator<Item = u32> + '_ {
        self.site_cell
            .iter()
            .enumerate()
            .filter(|&(_, &c)| c != NONE)
            .map(|(s, _)| s as u32)
    }

    /// All cell sites, by cell id.
    pub fn cell_sites(&self) -> &[u32] {
        &self.cell_site
    }

    /// A borrowed view that serialises as [`Clusters::to_parts`].
    pub fn view(&self) -> ClustersView<'_> {
        ClustersView(self)
    }

    /// The data that defines this value, orders included (see
    /// [`ClustersParts`]); the inverse of [`Clusters::from_parts`].
    pub fn to_parts(&self) -> ClustersParts {
        ClustersParts {
            cell_site: self.cell_site.clone(),
            members: self.members.clone(),
            alive: self.alive.as_slice().to_vec(),
        }
    }

    /// Rebuilds the occupancy and membership tables from [`ClustersParts`],
    /// keeping the order of `alive` and of every member list, so that a
    /// continuation draws exactly what the original would have drawn.
    ///
    /// Checks that the parts are self-consistent (sites on the lattice and
    /// distinct, every cell in exactly one member list, `alive` listing the
    /// non-empty lists once each); whether clusters are Moore-connected
    /// components is left to [`super::state::State::check_clusters`].
    /// O(L^2 + n0).
    pub fn from_parts(lattice: &Lattice, parts: ClustersParts) -> Result<Clusters, PartsError> {
        let fail = |m: String| Err(PartsError(m));
        let ClustersParts {
            cell_site,
            members,
            alive: alive_list,
        } = parts;
        let n = cell_site.len();
        if n > u32::MAX as usize / 2 || members.ids() > n {
            return fail(format!(
                "{} cluster ids for {n} cells (at most one id per cell)",
                members.ids()
            ));
        }
        let mut site_cell = super::pages::filled(lattice.sites(), NONE);
        for (cell, &s) in cell_site.iter().enumerate() {
            if s as usize >= site_cell.len() {
                return fail(format!(
                    "cell {cell} at site {s}, outside the {} sites of the lattice",
                    site_cell.len()
                ));
            }
            if site_cell[s as usize] != NONE {
                return fail(format!(
                    "cells {} and {cell} share site {s}",
                    site_cell[s as usize]
                ));
            }
            site_cell[s as usize] = cell as u32;
        }
        let mut cell_cluster = vec![NONE; n];
        for id in 0..members.ids() {
            for &cell in members.get(id as u32) {
                let Some(label) = cell_cluster.get_mut(cell as usize) else {
                    return fail(format!(
                        "cluster {id} lists cell {cell}, but there are {n} cells"
                    ));
                };
                if *label != NONE {
                    return fail(format!(
                        "cell {cell} listed in clusters {} and {id}",
                        *label
                    ));
                }
                *label = id as u32;
            }
        }
        if let Some(cell) = cell_cluster.iter().position(|&c| c == NONE) {
            return fail(format!("cell {cell} belongs to no cluster"));
        }
        let mut alive = IdSet::with_capacity(members.ids());
        for &id in &alive_list {
            if id as usize >= members.ids() {
                return fail(format!("alive cluster {id} does not exist"));
            }
            if members.len(id) == 0 {
                return fail(format!("alive cluster {id} has no cells"));
            }
            if !alive.insert(id) {
                return fail(format!("cluster {id} listed twice as alive"));
            }
        }
        let non_empty = (0..members.ids() as u32)
            .filter(|&id| members.len(id) > 0)
            .count();
        if non_empty != alive.len() {
            return fail(format!(
                "{non_empty} clusters have cells but {} are listed as alive",
                alive.len()
            ));
        }
        Ok(Clusters {
            site_cell,
            cell_site,
            cell_cluster,
            members,
            alive,
            mark: vec![0; n],
            stamp: 0,
            queues: [VecDeque::new(), VecDeque::new()],
        })
    }

    /// Takes `cell` off its site (the site becomes empty).
    #[inline]
    pub fn lift(&mut self, cell: u32) {
        let s = self.cell_site[cell as usize];
        self.site_cell[s as usize] = NONE;
    }

    /// Puts a lifted `cell` on the empty site `s`.
    #[inline]
    pub fn put(&mut self, cell: u32, s: u32) {
        debug_assert_eq!(self.site_cell[s as usize], NONE);
        self.site_cell[s as usize] = cell;
        self.cell_site[cell as usize] = s;
    }

    /// Merges `id` with every other cluster touching one of `sites` (sites of
    /// `id`'s cells that just moved), M4. All parts go into the largest one.
    pub fn merge_touching(&mut self, lattice: &Lattice, id: u32, sites: &[u32]) -> Merge {
        let mut parts: Vec<u32> = Vec::new();
        for &s in sites {
            self.touching(lattice, id, s, &mut parts);
        }
        self.merge_parts(id, parts)
    }

    /// [`Clusters::merge_touching`] of the one cell of `id` that just rolled
    /// to `target` in direction `dir` (an index into
    /// [`DIRS`](super::lattice::DIRS)). Distinct clusters never touched
    /// before the roll (M4), so a site next to both the old site and
    /// `target` holds no other cluster: only the others (3 after a step
    /// along an axis, 5 after a diagonal one) are looked at, in the same
    /// order, which finds the same parts in the same order. (On a torus
    /// narrower than 5 sites those could wrap onto the old ones: then every
    /// site is looked at.)
    pub fn merge_rolled(&mut self, lattice: &Lattice, id: u32, target: u32, dir: usize) -> Merge {
        let mut parts: Vec<u32> = Vec::new();
        if lattice.side() < 5 {
            self.touching(lattice, id, target, &mut parts);
        } else {
            let row = lattice.moore_row(target);
            let (dirs, n) = NEW_AFTER_STEP[dir];
            // Which entries hold a cell of another cluster, all five tested
            // without a branch on the data (most rolls touch none). The
            // entries past n, the direction 0, name a site that is new too
            // (one of the first n again) or next to the old one, which holds
            // no other cluster (M4): their bits are dropped.
            let last = self.cell_cluster.len() - 1;
            let mut foreign = dirs.iter().enumerate().fold(0u8, |bits, (i, &d)| {
                let c = (self.site_cell.get(row[usize::from(d)] as usize))
                    .copied()
                    .unwrap_or(NONE);
                let other = (c != NONE) & (self.cell_cluster[(c as usize).min(last)] != id);
                bits | (u8::from(other) << i)
            });
            foreign &= (1u8 << n) - 1;
            // Then, rarely, their clusters in the order of the entries.
            while foreign != 0 {
                let i = foreign.trailing_zeros() as usize;
                foreign &= foreign - 1;
                let other = self.cluster_at(row[usize::from(dirs[i])]);
                if !parts.contains(&other) {
                    parts.push(other);
                }
            }
        }
        self.merge_parts(id, parts)
    }

    /// [`Clusters::merge_touching`] with every cell of `id` (a cluster that
    /// just translated), in member order.
    pub fn merge_touching_all(&mut self, lattice: &Lattice, id: u32) -> Merge {
        let mut parts: Vec<u32> = Vec::new();
        for i in 0..self.members.len(id) {
            let s = self.cell_site[self.members.get(id)[i] as usize];
            self.touching(lattice, id, s, &mut parts);
        }
        self.merge_parts(id, parts)
    }

    /// Adds to `parts` (once each) the clusters other than `id` that touch
    /// site `s`.
    #[inline]
    fn touching(&self, lattice: &Lattice, id: u32, s: u32, parts: &mut Vec<u32>) {
        for nb in lattice.moore_row(s) {
            if nb == NO_SITE {
                continue;
            }
            let other = self.cluster_at(nb);
            if other != NONE && other != id && !parts.contains(&other) {
                parts.push(other);
            }
        }
    }

    /// Merges `id` with `parts` (distinct, in the order they were found):
    /// everything goes into the largest part.
    fn merge_parts(&mut self, id: u32, mut parts: Vec<u32>) -> Merge {
        if parts.is_empty() {
            return Merge {
                survivor: id,
                absorbed: parts,
            };
        }
        parts.push(id);
        // The largest part survives; ties go to the smallest id.
        let survivor = *parts
            .iter()
            .max_by(|&&a, &&b| self.size(a).cmp(&self.size(b)).then(b.cmp(&a)))
            .expect("non-empty");
        parts.retain(|&p| p != survivor);
        for &p in &parts {
            for &cell in self.members.get(p) {
                self.cell_cluster[cell as usize] = survivor;
            }
            self.members.absorb(survivor, p);
            self.alive.swap_remove(p);
        }
        Merge {
            survivor,
            absorbed: parts,
        }
    }

    /// The connectivity veto of M7: whether the cells of cluster `id` stay
    /// one Moore-connected set when its cell at `from` moves to the empty
    /// neighbouring site `to`.
    pub fn stays_connected(&mut self, lattice: &Lattice, id: u32, from: u32, to: u32) -> bool {
        // Local test: the cluster's cells around `from`, plus `to` (which is
        // one of those 8 sites), form a single group without `from`. Distinct
        // clusters never touch (M4), so every cell next to `from` is one of
        // the cluster's: occupancy decides, without the cells' clusters.
        let row = lattice.moore_row(from);
        let mut occupied = 0usize;
        for (d, &q) in row.iter().enumerate() {
            let here = q != NO_SITE && (q == to || self.site_cell[q as usize] != NONE);
            occupied |= usize::from(here) << d;
        }
        debug_assert!(
            row.iter()
                .all(|&q| q == NO_SITE || [NONE, id].contains(&self.cluster_at(q))),
            "a cell of another cluster next to {from}"
        );
        if DIR_GROUPS[occupied] <= 1 {
            return true;
        }
        self.stays_connected_beyond(lattice, id, from, to, &row, occupied)
    }

    /// [`Clusters::stays_connected`] of a move to the neighbour `to` of
    /// `from` in direction `dir` (an index into
    /// [`DIRS`](super::lattice::DIRS)), when the caller knows which of the
    /// eight neighbours of `from` hold a cell (`occupied`, bit d for
    /// direction d; all eight are sites of the lattice): the same answer,
    /// without reading the neighbours when the ring decides.
    pub fn stays_connected_knowing(
        &mut self,
        lattice: &Lattice,
        id: u32,
        from: u32,
        to: u32,
        dir: usize,
        occupied: u8,
    ) -> bool {
        debug_assert_eq!(
            lattice.neighbour(from, dir),
            Some(to),
            "a move to DIRS[dir]"
        );
        debug_assert!(
            lattice
                .moore_row(from)
                .iter()
                .enumerate()
                .all(|(d, &q)| q != NO_SITE
                    && (occupied & (1 << d) != 0) == (self.site_cell[q as usize] != NONE)),
            "the occupancy around {from} is {occupied:#010b}"
        );
        let occupied = usize::from(occupied) | (1 << dir);
        if DIR_GROUPS[occupied] <= 1 {
            return true;
        }
        let row = lattice.moore_row(from);
        self.stays_connected_beyond(lattice, id, from, to, &row, occupied)
    }

    /// [`Clusters::stays_connected`] once the ring around `from` holds
    /// several groups (`occupied`: their sites in `row`, by direction): the
    /// groups must be joined through the rest of the cluster.
    #[cold]
    fn stays_connected_beyond(
        &mut self,
        lattice: &Lattice,
        id: u32,
        from: u32,
        to: u32,
        row: &[u32; 8],
        occupied: usize,
    ) -> bool {
        let mut mask = 0u32;
        let mut reps = [NO_SITE; 8];
        for (i, &d) in RING_DIRS.iter().enumerate() {
            if occupied & (1 << d) != 0 {
                mask |= 1 << i;
                reps[i] = row[d];
            }
        }
        // One representative per local group (at most 4 on a ring of 8).
        let mut groups = [NO_SITE; 4];
        let mut count = 0;
        let mut seen = 0u32;
        for (i, &rep) in reps.iter().enumerate() {
            if mask & (1 << i) == 0 || seen & (1 << i) != 0 {
                continue;
            }
            groups[count] = rep;
            count += 1;
            // Flood the ring group of i.
            let mut todo = 1u32 << i;
            while todo != 0 {
                let j = todo.trailing_zeros() as usize;
                todo &= todo - 1;
                seen |= 1 << j;
                for (k, ring_k) in RING.iter().enumerate() {
                    let (dx, dy) = (RING[j].0 - ring_k.0, RING[j].1 - ring_k.1);
                    if mask & (1 << k) != 0
                        && seen & (1 << k) == 0
                        && dx.abs() <= 1
                        && dy.abs() <= 1
                    {
                        seen |= 1 << k;
                        todo |= 1 << k;
                    }
                }
            }
        }
        groups[1..count]
            .iter()
            .all(|&g| self.linked(lattice, id, from, to, groups[0], g))
    }

    /// Whether sites `a` and `b` are joined inside cluster `id` after its
    /// cell moved from `from` to `to`. Two searches grow in turn from both
    /// ends; the first to run out proves a split, so the cost is about the
    /// smaller piece.
    fn linked(&mut self, lattice: &Lattice, id: u32, from: u32, to: u32, a: u32, b: u32) -> bool {
        if self.stamp >= u16::MAX - 2 {
            self.mark.fill(0);
            self.stamp = 0;
        }
        let marks = [self.stamp + 1, self.stamp + 2];
        self.stamp += 2;
        for q in &mut self.queues {
            q.clear();
        }
        // Marks are kept per cell (O(cells) memory, not O(sites)); the site
        // `to` stands for the moving cell, still at `from`.
        let moving = self.site_cell[from as usize];
        let cell_of = |site_cell: &[u32], y: u32| {
            if y == to {
                moving
            } else {
                site_cell[y as usize]
            }
        };
        self.mark[cell_of(&self.site_cell, a) as usize] = marks[0];
        self.mark[cell_of(&self.site_cell, b) as usize] = marks[1];
        self.queues[0].push_back(a);
        self.queues[1].push_back(b);
        loop {
            for side in 0..2 {
                let Some(x) = self.queues[side].pop_front() else {
                    return false;
                };
                for y in lattice.moore_row(x) {
                    if y == NO_SITE || y == from {
                        continue;
                    }
                    let cell = cell_of(&self.site_cell, y);
                    if y != to && (cell == NONE || self.cell_cluster[cell as usize] != id) {
                        continue;
                    }
                    let m = &mut self.mark[cell as usize];
                    if *m == marks[1 - side] {
                        return true;
                    }
                    if *m != marks[side] {
                        *m = marks[side];
                        self.queues[side].push_back(y);
                    }
                }
            }
        }
    }
}

/// Depth-first flood fill over the eight Moore directions of [`super::lattice::DIRS`]: the
/// one search for Moore-connected sets, whatever the nodes stand for
/// (lattice sites in the cluster labelling of [`Clusters::new`] and in
/// [`super::state::State::check_invariants`]; the cells of one cluster, in a
/// local grid or a hash map, in the walk of the geometric observables).
/// Keeps its stack between fills.
///
/// The veto's search (`Clusters::linked`) is not a fill: it grows two
/// frontiers in turn, one node at a time, and stops as soon as they meet or
/// one runs out, so that it costs about the smaller piece.
#[derive(Clone, Debug, Default)]
pub struct MooreFlood {
    stack: Vec<u32>,
}

impl MooreFlood {
    /// Floods from `start`, which the caller has already claimed (marked as
    /// reached). Each claimed node, last claimed first, offers each neighbour
    /// `to = neighbour(from, d)` that exists, for `d` in the order of
    /// [`super::lattice::DIRS`], to `claim(from, d, to)`, which returns whether `to` joins;
    /// it must mark `to` when it does, so that no node is claimed twice.
    /// O(8 x claimed nodes) calls of `neighbour` and `claim`.
    #[inline]
    pub fn fill(
        &mut self,
        start: u32,
        neighbours: impl Fn(u32) -> [Option<u32>; 8],
        mut claim: impl FnMut(u32, usize, u32) -> bool,
    ) {
        self.stack.clear();
        self.stack.push(start);
        while let Some(from) = self.stack.pop() {
            for (d, to) in neighbours(from).into_iter().enumerate() {
                if let Some(to) = to
                    && claim(from, d, to)
                {
                    self.stack.push(to);
                }
            }
        }
    }
}

/// Moore-connected components of a set of sites, by brute force: every pair
/// is compared through [`Lattice::touching`], without neighbour arithmetic or
/// [`MooreFlood`], so tests use it as an independent reference. O(n^2).
/// Returns a component label per input site.
pub fn brute_components(lattice: &Lattice, sites: &[u32]) -> Vec<usize> {
    let n = sites.len();
    let mut label = vec![usize::MAX; n];
    let mut next = 0;
    for i in 0..n {
        if label[i] != usize::MAX {
            continue;
        }
        label[i] = next;
        let mut stack = vec![i];
        while let Some(j) = stack.pop() {
            for k in 0..n {
                if label[k] == usize::MAX && lattice.touching(sites[j], sites[k]) {
                    label[k] = next;
                    stack.push(k);
                }
            }
        }
        next += 1;
    }
    label
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ring_in_moore_directions_and_its_groups_fit_the_veto() {
        for (i, &d) in RING_DIRS.iter().enumerate() {
            assert_eq!(crate::model::lattice::DIRS[d], RING[i], "ring position {i}");
        }
        // `stays_connected` keeps one representative per group in 4 slots.
        assert_eq!(RING_GROUPS.iter().max(), Some(&4));
        // A step along an axis meets 3 new sites, a diagonal one 5.
        for (step, &(dx, dy)) in crate::model::lattice::DIRS.iter().enumerate() {
            let new = if dx != 0 && dy != 0 { 5 } else { 3 };
            assert_eq!(NEW_AFTER_STEP[step].1, new, "step {step}");
        }
        // The table by directions is the ring's, its bits permuted.
        for (mask, &groups) in DIR_GROUPS.iter().enumerate() {
            let ring = (0..8)
                .filter(|&i| mask & (1 << RING_DIRS[i]) != 0)
                .fold(0, |m, i| m | (1 << i));
            assert_eq!(groups, RING_GROUPS[ring], "mask {mask:#010b}");
        }
    }
    use crate::model::params::Boundary;
    use proptest::prelude::*;

    #[test]
    fn ring_table_counts_groups() {
        assert_eq!(RING_GROUPS[0], 0);
        assert_eq!(RING_GROUPS[0xff], 1);
        // Opposite edge midpoints (0,-1) and (0,1): two groups.
        assert_eq!(RING_GROUPS[(1 << 1) | (1 << 5)], 2);
        // Adjacent edge midpoints (0,-1), (1,0) touch diagonally: one group.
        assert_eq!(RING_GROUPS[(1 << 1) | (1 << 3)], 1);
        // Four corners: four groups.
        assert_eq!(RING_GROUPS[0b0101_0101], 4);
    }

    fn brute_connected_after(lattice: &Lattice, cells: &[u32], from: u32, to: u32) -> bool {
        let moved: Vec<u32> = cells
            .iter()
            .map(|&s| if s == from { to } else { s })
            .collect();
        brute_components(lattice, &moved).iter().all(|&c| c == 0)
    }

    /// A 9 x 9 lattice, walled or periodic, and the sites of `cells`, in
    /// order, each once.
    fn small_lattice(cells: &[(i32, i32)], walls: bool) -> (Lattice, Vec<u32>) {
        let boundary = if walls {
            Boundary::Walls
        } else {
            Boundary::Periodic
        };
        let lattice = Lattice::new(9, boundary);
        let mut sites: Vec<u32> = cells.iter().map(|&(x, y)| lattice.site(x, y)).collect();
        sites.sort();
        sites.dedup();
        (lattice, sites)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        /// The veto against a brute-force component count on random shapes.
        #[test]
        fn veto_matches_brute_force(
            seed_cells in proptest::collection::vec((0i32..9, 0i32..9), 2..30),
            pick in 0usize..1000,
            dir in 0usize..8,
            walls in any::<bool>(),
        ) {
            let (lattice, sites) = small_lattice(&seed_cells, walls);
            // Keep the component of the first cell so it is one cluster.
            let labels = brute_components(&lattice, &sites);
            let cluster: Vec<u32> = sites.iter().zip(&labels).filter(|(_, l)| **l == labels[0]).map(|(s, _)| *s).collect();
            prop_assume!(cluster.len() >= 2);
            let mut c = Clusters::new(&lattice, &cluster);
            prop_assert_eq!(c.count(), 1);
            let from = cluster[pick % cluster.len()];
            let Some(to) = lattice.neighbour(from, dir) else { return Ok(()) };
            prop_assume!(c.cell_at(to).is_none());
            let fast = c.stays_connected(&lattice, 0, from, to);
            prop_assert_eq!(fast, brute_connected_after(&lattice, &cluster, from, to));
        }

        /// A roll's merge looks only at the sites new to the rolled cell
        /// and finds what looking at all eight finds: the same parts, the
        /// same survivor, the same order of everything, members included.
        #[test]
        fn a_rolls_merge_is_the_merge_of_all_its_neighbours(
            cells in proptest::collection::vec((0i32..9, 0i32..9), 2..40),
            pick in 0usize..1000,
            dir in 0usize..8,
            walls in any::<bool>(),
        ) {
            let (lattice, sites) = small_lattice(&cells, walls);
            // Clusters::new makes the Moore components clusters (M4).
            let mut c = Clusters::new(&lattice, &sites);
            let cell = (pick % sites.len()) as u32;
            let from = c.site_of(cell);
            let Some(to) = lattice.neighbour(from, dir) else { return Ok(()) };
            prop_assume!(c.cell_at(to).is_none());
            let id = c.cluster_of(cell);
            c.lift(cell);
            c.put(cell, to);
            let mut all = c.clone();
            let merge = c.merge_rolled(&lattice, id, to, dir);
            prop_assert_eq!(&merge, &all.merge_touching(&lattice, id, &[to]));
            for &k in c.alive() {
                prop_assert_eq!(c.members(k), all.members(k));
            }
            prop_assert_eq!(c.alive(), all.alive());
        }
    }

    #[test]
    fn veto_forbids_splitting_an_l_shape_and_a_ring() {
        let lat = Lattice::new(12, Boundary::Periodic);
        let at = |cells: &[(i32, i32)]| -> Vec<u32> {
            cells.iter().map(|&(x, y)| lat.site(x, y)).collect()
        };
        // Straight chain: a middle cell stepping aside still touches both
        // of its neighbours diagonally.
        let mut c = Clusters::new(&lat, &at(&[(2, 5), (3, 5), (4, 5), (5, 5), (6, 5)]));
        assert!(c.stays_connected(&lat, 0, lat.site(4, 5), lat.site(4, 4)));
        // L-shape (2,2),(2,3),(2,4),(3,4),(4,4).
        let mut c = Clusters::new(&lat, &at(&[(2, 2), (2, 3), (2, 4), (3, 4), (4, 4)]));
        // The arm cell (2,3) to (3,2) leaves {(2,2),(3,2)} apart from
        // {(2,4),(3,4),(4,4)}: vetoed (the local test sees two groups and
        // the search proves the split).
        assert!(!c.stays_connected(&lat, 0, lat.site(2, 3), lat.site(3, 2)));
        // The corner (2,4) to (1,5) would touch no cell of the cluster.
        assert!(!c.stays_connected(&lat, 0, lat.site(2, 4), lat.site(1, 5)));
        // (2,3) to (1,3) still touches (2,2) and (2,4): allowed.
        assert!(c.stays_connected(&lat, 0, lat.site(2, 3), lat.site(1, 3)));
        // A ring of side 4 (12 cells around a 2x2 hole).
        let mut ring = Vec::new();
        for x in 0..4 {
            for y in 0..4 {
                if x == 0 || y == 0 || x == 3 || y == 3 {
                    ring.push((2 + x, 2 + y));
                }
            }
        }
        let mut c = Clusters::new(&lat, &at(&ring));
        // A corner stepping outward breaks off: vetoed.
        assert!(!c.stays_connected(&lat, 0, lat.site(2, 2), lat.site(1, 1)));
        // A side cell stepping outward keeps touching both neighbours.
        assert!(c.stays_connected(&lat, 0, lat.site(3, 2), lat.site(3, 1)));
        // A side cell stepping into the hole: still joined.
        assert!(c.stays_connected(&lat, 0, lat.site(3, 2), lat.site(3, 3)));
    }

    #[test]
    fn merge_keeps_the_largest_and_moves_the_smaller() {
        let lat = Lattice::new(12, Boundary::Periodic);
        let sites = [
            lat.site(1, 1),
            lat.site(2, 1),
            lat.site(3, 1),
            lat.site(6, 6),
        ];
        let mut c = Clusters::new(&lat, &sites);
        assert_eq!(c.count(), 2);
        let small = c.cluster_of(3);
        c.lift(3);
        c.put(3, lat.site(4, 2));
        let m = c.merge_touching(&lat, small, &[lat.site(4, 2)]);
        assert_eq!(m.survivor, c.cluster_of(0));
        assert_eq!(m.absorbed, vec![small]);
        assert_eq!(c.count(), 1);
        assert_eq!(c.size(m.survivor), 4);
        assert!(!c.is_alive(small));
    }
}
