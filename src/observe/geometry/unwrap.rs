//! The walk over one cluster's Moore contacts: cell positions unwrapped
//! across the periodic boundary, whether the cluster spans the torus or is
//! not connected, and the contact counts behind the perimeter and the bonds.
//!
//! One walk serves every cluster: a [`MooreFlood`] from the first cell,
//! restarted from each cell not reached yet (then the set is
//! *disconnected*). It sees every contact from both ends (a contact is a
//! pair at Chebyshev distance 1; an edge contact shares a side) and leaves
//! each cell's position relative to the first cell.
//!
//! Only the membership lookup, "which cell is at direction d from this
//! one", has two forms:
//! - A local grid over the cluster's bounding box, with a margin of one
//!   site, holding each cell's index: one array lookup per query, in cache.
//!   On the torus the frame is first shifted so that no cell lies on its
//!   last column or row; then no contact crosses the frame's edge, the set
//!   cannot span (winding needs a cell in every column or every row) and the
//!   frame coordinates are the unwrapped positions.
//! - A set that occupies every column or every row of the torus, or whose
//!   bounding box is much larger than the set, uses a hash map of its sites
//!   and the lattice's neighbour arithmetic instead. Positions are then carried
//!   along the contacts, and the set is *spanning* when a cell is reached
//!   again at another position (it winds around the torus).
//!
//!
//! A set of at most [`PAIRWISE`] cells on a lattice wider than twice that
//! (most clusters of the early phase) skips both: every pair is tested for
//! contact from the cells' coordinates ([`walk_pairwise`]).
//!
//! All give the same counts, flags and, for a connected set that does not
//! span, the same positions (property-tested); otherwise the positions are
//! not an embedding and are not used.
//!
//! Cost: O(n) for n cells (eight lookups per cell); the grid holds at most
//! 16 n + 256 entries; buffers are reused between clusters.

use crate::model::clusters::MooreFlood;
use crate::model::lattice::{DIRS, Lattice};
use crate::model::params::Boundary;
use std::collections::HashMap;

/// What a walk finds besides the positions it leaves in [`Scratch::rel`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Walk {
    /// Some cell was reached with two different positions: the set wraps
    /// around the torus (never on walls).
    pub(super) spanning: bool,
    /// Some cells cannot be reached from the first through Moore contacts
    /// (never for a cluster of the model, M4).
    pub(super) disconnected: bool,
    /// Cell edges that do not face a cell of the set: `4 n - 2 x` edge
    /// contacts (off-lattice sites under walls are not cells).
    pub(super) perimeter: usize,
    /// Unordered pairs of cells at Chebyshev distance 1.
    pub(super) bonds: usize,
}

/// Which membership lookup [`walk`] uses.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Lookup {
    /// The local grid when it applies, else the hash map.
    Auto,
    /// Always the hash map (tests compare the two).
    #[cfg(test)]
    Hashed,
}

/// Working memory of the walk, reused from one cluster to the next (every
/// buffer is reset before use, so nothing carries over between calls).
#[derive(Default)]
pub(super) struct Scratch {
    /// Position of each cell relative to the first, in the order of the
    /// sites; an embedding only when the set is connected and does not span.
    pub(super) rel: Vec<(i64, i64)>,
    /// Cells reached by the walk.
    seen: Vec<bool>,
    flood: MooreFlood,
    grid: Grid,
}

/// "No cell" in the local grid.
const EMPTY: u32 = u32::MAX;

/// The local grid may hold at most this many entries per cell (plus
/// [`GRID_SLACK`]) before a sparse site set goes to the hash map.
const GRID_CELLS_PER_SITE: usize = 16;
const GRID_SLACK: usize = 256;

/// The local grid: the cells' indices over their bounding box (with a margin
/// of one site), in a frame shifted on the torus so that no contact crosses
/// its edge.
#[derive(Default)]
struct Grid {
    /// Lattice coordinates of the sites, then shifted ones.
    xy: Vec<(i64, i64)>,
    /// Column and row occupancy marks (length L) for the shift search.
    marks: Vec<bool>,
    /// Row-major, one row per lattice row of the bounding box.
    cells: Vec<u32>,
    /// Entry offset of each direction of [`DIRS`].
    step: [isize; 8],
    /// Grid entry of each cell.
    at: Vec<u32>,
}

impl Grid {
    /// Fills the grid with `sites`, or returns `false` (use the hash map)
    /// when every column or every row of the torus is occupied, or when the
    /// bounding box is much larger than the set.
    ///
    /// # Panics
    /// On a site outside the lattice or a repeated site.
    fn fill(&mut self, lattice: &Lattice, sites: &[u32]) -> bool {
        let n = sites.len();
        let l = lattice.side() as i64;
        self.xy.clear();
        for &s in sites {
            assert!(
                (s as usize) < lattice.sites(),
                "site {s} outside a {l}x{l} lattice"
            );
            let (x, y) = lattice.xy(s);
            self.xy.push((x.into(), y.into()));
        }
        let bbox = |xy: &[(i64, i64)]| {
            xy.iter().fold(
                (i64::MAX, i64::MIN, i64::MAX, i64::MIN),
                |(a, b, c, d), &(x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
            )
        };
        let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = bbox(&self.xy);
        // A contact crosses the periodic edge in x only if cells lie in both
        // the first and the last column: only then shift (likewise in y).
        let (cross_x, cross_y) = (x_lo == 0 && x_hi == l - 1, y_lo == 0 && y_hi == l - 1);
        if lattice.boundary() == Boundary::Periodic && (cross_x || cross_y) {
            let mut shift = |cross: bool, coord: fn(&(i64, i64)) -> i64| {
                if cross {
                    free_line(self.xy.iter().map(coord), l, &mut self.marks)
                } else {
                    Some(0)
                }
            };
            let (Some(cx), Some(cy)) = (shift(cross_x, |p| p.0), shift(cross_y, |p| p.1)) else {
                return false;
            };
            let wrap = |v: i64| if v < 0 { v + l } else { v };
            for p in self.xy.iter_mut() {
                *p = (wrap(p.0 - cx), wrap(p.1 - cy));
            }
            (x_lo, x_hi, y_lo, y_hi) = bbox(&self.xy);
        }
        let w = (x_hi - x_lo + 3) as usize;
        let h = (y_hi - y_lo + 3) as usize;
        if w * h > GRID_CELLS_PER_SITE * n + GRID_SLACK {
            return false;
        }
        self.step = DIRS.map(|(dx, dy)| dy as isize * w as isize + dx as isize);
        self.cells.clear();
        self.cells.resize(w * h, EMPTY);
        self.at.clear();
        for (i, &(x, y)) in self.xy.iter().enumerate() {
            let at = (y - y_lo + 1) as usize * w + (x - x_lo + 1) as usize;
            assert!(
                self.cells[at] == EMPTY,
                "site {} repeated in cluster",
                sites[i]
            );
            self.cells[at] = i as u32;
            self.at.push(at as u32);
        }
        true
    }

    /// The entry at direction `DIRS[d]` from entry `p` if it holds a cell.
    #[inline]
    fn neighbour(&self, p: u32, d: usize) -> Option<u32> {
        // The margin keeps every neighbour of a cell inside the grid.
        let q = (p as isize + self.step[d]) as u32;
        (self.cells[q as usize] != EMPTY).then_some(q)
    }
}

/// A shift `c` such that no coordinate in `coords` (all in `0..l`) equals
/// `c - 1 (mod l)`, so `(v - c) mod l` lies in `0..l-1` for all of them, or
/// `None` when every line is occupied. Looks at most `coords.len() + 1` lines
/// from the first coordinate on. O(n): `marks` (all false between calls) is
/// set and cleared at the coordinates only.
fn free_line(
    coords: impl Iterator<Item = i64> + Clone,
    l: i64,
    marks: &mut Vec<bool>,
) -> Option<i64> {
    if marks.len() != l as usize {
        marks.clear();
        marks.resize(l as usize, false);
    }
    let mut first = None;
    let mut count = 0i64;
    for v in coords.clone() {
        first.get_or_insert(v);
        marks[v as usize] = true;
        count += 1;
    }
    let free = first.and_then(|first| {
        (1..=(count + 1).min(l))
            .map(|k| (first + k) % l)
            .find(|&c| !marks[c as usize])
    });
    for v in coords {
        marks[v as usize] = false;
    }
    free.map(|c| (c + 1) % l)
}

/// Walks the contacts of a non-empty site set (see the module docs) and
/// leaves the positions relative to the first cell in `scratch.rel`. O(n).
///
/// # Panics
/// On an empty set, a site outside the lattice or a repeated site.
pub(super) fn walk(
    lattice: &Lattice,
    sites: &[u32],
    scratch: &mut Scratch,
    lookup: Lookup,
) -> Walk {
    let Scratch {
        rel,
        seen,
        flood,
        grid,
    } = scratch;
    if lookup == Lookup::Auto && sites.len() <= PAIRWISE && lattice.side() > 2 * PAIRWISE {
        return walk_pairwise(lattice, sites, rel);
    }
    if lookup == Lookup::Auto && grid.fill(lattice, sites) {
        // The grid's frame embeds the set: positions are frame coordinates.
        let (x0, y0) = grid.xy[0];
        rel.clear();
        rel.extend(grid.xy.iter().map(|&(x, y)| (x - x0, y - y0)));
        return walk_with::<false>(
            lattice,
            sites,
            (rel, seen, flood),
            |i| grid.at[i],
            |p| std::array::from_fn(|d| grid.neighbour(p, d)),
            |p| grid.cells[p as usize] as usize,
        );
    }
    let l = lattice.side();
    let mut index = HashMap::with_capacity(sites.len());
    for (i, &s) in sites.iter().enumerate() {
        assert!(
            (s as usize) < lattice.sites(),
            "site {s} outside a {l}x{l} lattice"
        );
        assert!(
            index.insert(s, i as u32).is_none(),
            "site {s} repeated in cluster"
        );
    }
    walk_with::<true>(
        lattice,
        sites,
        (rel, seen, flood),
        |i| i as u32,
        |i| {
            lattice
                .moore(sites[i as usize])
                .map(|s| s.and_then(|s| index.get(&s).copied()))
        },
        |i| i as usize,
    )
}

/// Largest set that [`walk_pairwise`] takes.
const PAIRWISE: usize = 6;

/// [`walk`] of at most [`PAIRWISE`] cells on a lattice more than twice as
/// wide: every pair is a contact when its minimal-image offset (the plain
/// one on walls) is at Chebyshev distance 1, and the set is connected when
/// a flood over the pairs' contact masks reaches every cell. A connected set
/// this small spans less than half the lattice, so the minimal-image offsets
/// from the first cell are its unwrapped positions and it cannot wind
/// around the torus. O(n^2) with no grid and no hash map.
///
/// # Panics
/// On a site outside the lattice or a repeated site.
fn walk_pairwise(lattice: &Lattice, sites: &[u32], rel: &mut Vec<(i64, i64)>) -> Walk {
    let n = sites.len();
    let l = lattice.side();
    let mut xy = [(0i32, 0i32); PAIRWISE];
    for (p, &s) in xy.iter_mut().zip(sites) {
        assert!(
            (s as usize) < lattice.sites(),
            "site {s} outside a {l}x{l} lattice"
        );
        *p = lattice.xy(s);
    }
    let (mut bonds, mut edge_contacts) = (0, 0);
    let mut links = [0u8; PAIRWISE];
    for i in 0..n {
        for j in i + 1..n {
            let (dx, dy) = lattice.delta_xy(xy[i], xy[j]);
            assert!((dx, dy) != (0, 0), "site {} repeated in cluster", sites[j]);
            if dx.abs() <= 1 && dy.abs() <= 1 {
                bonds += 1;
                edge_contacts += usize::from(dx == 0 || dy == 0);
                links[i] |= 1 << j;
                links[j] |= 1 << i;
            }
        }
    }
    let mut reached = 1u8;
    loop {
        let next = (0..n)
            .filter(|&i| reached & (1 << i) != 0)
            .fold(reached, |m, i| m | links[i]);
        if next == reached {
            break;
        }
        reached = next;
    }
    rel.clear();
    rel.extend(xy[..n].iter().map(|&p| {
        let (dx, dy) = lattice.delta_xy(xy[0], p);
        (i64::from(dx), i64::from(dy))
    }));
    Walk {
        spanning: false,
        disconnected: reached.count_ones() as usize != n,
        perimeter: 4 * n - 2 * edge_contacts,
        bonds,
    }
}

/// The walk itself: a [`MooreFlood`] over nodes (`node(i)` of cell `i`,
/// `neighbour(p, d)` the node of the cell at direction `DIRS[d]` from node
/// `p`, `index(p)` its cell), restarted from each cell not reached yet.
/// `CARRY`: positions are carried along the contacts into `rel` and checked
/// for winding (a lookup on the lattice, where the set may wrap); otherwise
/// `rel` already holds them (a frame that embeds the set).
fn walk_with<const CARRY: bool>(
    lattice: &Lattice,
    sites: &[u32],
    (rel, seen, flood): (&mut Vec<(i64, i64)>, &mut Vec<bool>, &mut MooreFlood),
    node: impl Fn(usize) -> u32,
    neighbour: impl Fn(u32) -> [Option<u32>; 8],
    index: impl Fn(u32) -> usize,
) -> Walk {
    let n = sites.len();
    seen.clear();
    seen.resize(n, false);
    if CARRY {
        rel.clear();
        rel.resize(n, (0, 0));
    }
    // Both counts see every contact twice, once from each end.
    let (mut contacts, mut edge_contacts) = (0usize, 0usize);
    let (mut spanning, mut disconnected) = (false, false);
    let (x0, y0) = lattice.xy(sites[0]);
    for root in 0..n {
        if seen[root] {
            continue;
        }
        seen[root] = true;
        disconnected |= root > 0;
        if CARRY {
            let (x, y) = lattice.xy(sites[root]);
            rel[root] = ((x - x0).into(), (y - y0).into());
        }
        flood.fill(node(root), &neighbour, |from, d, to| {
            let (dx, dy) = DIRS[d];
            contacts += 1;
            edge_contacts += usize::from(dx == 0 || dy == 0);
            let to = index(to);
            if !CARRY {
                return !std::mem::replace(&mut seen[to], true);
            }
            let (fx, fy) = rel[index(from)];
            let p = (fx + i64::from(dx), fy + i64::from(dy));
            if seen[to] {
                spanning |= rel[to] != p;
                false
            } else {
                seen[to] = true;
                rel[to] = p;
                true
            }
        });
    }
    Walk {
        spanning,
        disconnected,
        perimeter: 4 * n - edge_contacts,
        bonds: contacts / 2,
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{chain, diagonal, ell, place, square, torus, walls};
    use super::*;
    use proptest::prelude::*;

    /// The walk by `lookup`, with the absolute unwrapped positions.
    fn walked(lattice: &Lattice, sites: &[u32], lookup: Lookup) -> (Walk, Vec<(i64, i64)>) {
        let mut scratch = Scratch::default();
        let w = walk(lattice, sites, &mut scratch, lookup);
        let (x0, y0) = lattice.xy(sites[0]);
        let (x0, y0) = (i64::from(x0), i64::from(y0));
        let coords = scratch.rel.iter().map(|&(x, y)| (x0 + x, y0 + y)).collect();
        (w, coords)
    }

    /// The two lookups agree: the same counts and flags, and the same
    /// positions where they are an embedding.
    fn agree(lattice: &Lattice, sites: &[u32]) -> (Walk, Vec<(i64, i64)>) {
        let (auto, coords) = walked(lattice, sites, Lookup::Auto);
        let (hashed, hashed_coords) = walked(lattice, sites, Lookup::Hashed);
        assert_eq!(auto, hashed, "{sites:?}");
        if !auto.spanning && !auto.disconnected {
            assert_eq!(coords, hashed_coords, "{sites:?}");
        }
        (auto, coords)
    }

    #[test]
    fn unwrap_across_edge() {
        let g = torus(10);
        let (w, coords) = agree(&g, &place(&g, &chain(4), 8, 5));
        assert!(!w.spanning && !w.disconnected);
        assert_eq!(coords, vec![(8, 5), (9, 5), (10, 5), (11, 5)]);
    }

    #[test]
    fn disconnected_pairs_are_flagged() {
        for g in [walls(10), torus(10)] {
            for pair in [[g.site(0, 0), g.site(2, 0)], [g.site(9, 9), g.site(1, 1)]] {
                let (w, _) = agree(&g, &pair);
                assert!(w.disconnected && !w.spanning);
                assert_eq!((w.perimeter, w.bonds), (8, 0));
            }
        }
    }

    /// The grid and hash-map lookups agree on shapes across the periodic
    /// edges, on walls, and on sets whose bounding box is too sparse for the
    /// grid; sets occupying every column take the hash map.
    #[test]
    fn grid_and_hashed_lookups_agree() {
        let shapes = [
            square(4),
            chain(7),
            ell(),
            vec![(0, 0), (3, 0)],
            diagonal(5),
        ];
        for (g, offsets) in [
            (walls(16), vec![(3, 2), (0, 0)]),
            (torus(16), vec![(13, 2), (15, 15), (0, 14), (3, 3)]),
        ] {
            for cells in &shapes {
                for &(ox, oy) in &offsets {
                    agree(&g, &place(&g, cells, ox, oy));
                }
            }
        }
        // Sparse: two far-apart cells (disconnected); a ring (every column).
        let g = torus(40);
        agree(&g, &[g.site(0, 0), g.site(20, 20)]);
        let mut grid = Grid::default();
        assert!(!grid.fill(&g, &place(&g, &chain(40), 0, 3)));
        assert!(grid.fill(&g, &place(&g, &chain(39), 5, 3)));
        let (ring, _) = agree(&g, &place(&g, &chain(40), 0, 3));
        assert!(ring.spanning);
    }

    /// A lattice of side `l` and distinct cells from `raw`: either the
    /// positions themselves (mod l), or, with `cluster`, a random walk of
    /// Moore steps chosen by them (a connected set, possibly across the
    /// periodic edges; clamped at walls).
    fn few_cells(
        raw: &[(i64, i64)],
        l: usize,
        cluster: bool,
        periodic: bool,
    ) -> (Lattice, Vec<(i64, i64)>) {
        let g = if periodic { torus(l) } else { walls(l) };
        let li = l as i64;
        let mut cells: Vec<(i64, i64)> = Vec::new();
        let mut at = (raw[0].0 % li, raw[0].1 % li);
        for &(a, b) in raw {
            let p = if cluster {
                let (dx, dy) = DIRS[(a + b) as usize % 8];
                let next = (at.0 + i64::from(dx), at.1 + i64::from(dy));
                if periodic {
                    (next.0.rem_euclid(li), next.1.rem_euclid(li))
                } else {
                    (next.0.clamp(0, li - 1), next.1.clamp(0, li - 1))
                }
            } else {
                (a % li, b % li)
            };
            at = p;
            if !cells.contains(&p) {
                cells.push(p);
            }
        }
        (g, cells)
    }

    proptest! {
        /// Arbitrary site sets (any number of components, holes, diagonal
        /// links), on walls and across the periodic edges: the grid's walk
        /// agrees with the hash map's.
        #[test]
        fn lookups_agree_on_arbitrary_sets(
            bits in prop::collection::vec(any::<bool>(), 64),
            ox in 0i64..20,
            oy in 0i64..20,
            periodic in any::<bool>(),
        ) {
            let g = if periodic { torus(20) } else { walls(30) };
            let cells: Vec<(i64, i64)> = (0..64)
                .filter(|&k| bits[k])
                .map(|k| ((k % 8) as i64, (k / 8) as i64))
                .collect();
            prop_assume!(!cells.is_empty());
            agree(&g, &place(&g, &cells, ox, oy));
        }

        /// A few cells anywhere on a small lattice (minimal images close to
        /// half the side) give the same walk by both lookups.
        #[test]
        fn few_cells_anywhere_agree(
            raw in prop::collection::vec((0i64..12, 0i64..12), 1..=6),
            l in 7usize..13,
            cluster in any::<bool>(),
            periodic in any::<bool>(),
        ) {
            let (g, cells) = few_cells(&raw, l, cluster, periodic);
            agree(&g, &place(&g, &cells, 0, 0));
        }

        /// Sets of up to `PAIRWISE` cells on lattices wide enough for the
        /// pairwise walk, anywhere (across the periodic edges too), connected
        /// or not: the same walk as the flood over the hash map.
        #[test]
        fn pairwise_agrees_with_the_flood(
            raw in prop::collection::vec((0i64..40, 0i64..40), 1..=PAIRWISE),
            l in (2 * PAIRWISE + 1)..40,
            cluster in any::<bool>(),
            periodic in any::<bool>(),
        ) {
            let (g, cells) = few_cells(&raw, l, cluster, periodic);
            agree(&g, &place(&g, &cells, 0, 0));
        }
    }
}
