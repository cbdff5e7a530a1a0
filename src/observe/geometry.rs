//! Per-cluster geometric observables of docs/model.md M9: perimeter, radius of
//! gyration, Moore bonds (compactness), centroid, mass-radius dimension, the
//! two area estimates, and the ensemble fractal dimension from ln Rg vs ln n.
//!
//! Role: pure functions of one cluster's site set. Distinct clusters never
//! touch (M4: Chebyshev distance >= 2), so every quantity here depends only on
//! the cells of the cluster being measured, never on the rest of the lattice.
//!
//! Conventions:
//! - Sites are indexed `s = y * L + x`; [`Geometry`] carries `L` and the
//!   boundary (M1: torus or walls). Off-lattice sites under walls do not exist:
//!   a cell edge on the lattice border faces a non-cell and counts towards the
//!   perimeter.
//! - Positions are unwrapped across the periodic boundary: each cell's
//!   position is its displacement from the first cell along Moore contacts
//!   ([`unwrap`]). A cluster that wraps around the
//!   whole torus in some direction is *spanning*: its unwrapped positions are
//!   not a consistent embedding, so its position-based quantities (`rg2`, `rg`,
//!   `centroid`, `d_mr`) are NaN and `spanning` is set. Its perimeter and bonds
//!   are computed from the site set with wrapping and stay exact.
//! - A site set that is not Moore-connected (impossible for a cluster of the
//!   model; the `IgnoreVeto` positive control can produce one because it does
//!   not relabel) is flagged `disconnected` and treated like a spanning one.
//! - Moments are computed in exact integer arithmetic (64-bit where it
//!   cannot overflow, else 128-bit) relative to the first cell and divided
//!   once at the end, so `rg2`, the centroid and the
//!   mass-radius counts are bit-for-bit invariant under translation of the
//!   cluster and under reordering of its sites.
//! - NaN marks "undefined", never "missing": `bonds_normalized` for n = 1,
//!   position-based values of spanning clusters, and `d_mr` when its grid has
//!   fewer than [`MASS_RADIUS_MIN_POINTS`] usable radii.
//! - Mass-radius grid: integer radii r = 1, 2, ..., r_hi with
//!   r_hi = floor(sqrt(2) * Rg) (the radius of the uniform disc with the same
//!   Rg), m(r) = number of cells at Euclidean distance <= r from the centroid;
//!   radii with m(r) = 0 (hollow clusters) are left out. Stopping at sqrt(2) Rg
//!   keeps the grid inside the body of the cluster, where m(r) has not started
//!   to saturate at n. `d_mr` is the least-squares slope of ln m against ln r.
//!
//! Costs (n cells): O(n) for [`unwrap`], [`perimeter`] and [`bonds`], and
//! O(n log n) for [`cluster_shape`] (a sort of squared distances for the
//! mass-radius counts; O(1) for a single cell); [`fractal_dimension_ensemble`]
//! is O(number of clusters). Membership is decided in one of three ways,
//! with identical results (property-tested): up to six cells, pairwise
//! through minimal images; otherwise in a grid over the cluster's bounding
//! box (on the torus in a frame shifted so that no cell lies on the lattice
//! edge), scanned once in raster order, which labels the connected
//! components with a union-find that rarely has to search; a set that
//! occupies every column or every row of the torus, or that is much sparser
//! than its bounding box, uses a hash map of its sites and a breadth-first
//! walk instead. Working buffers are reused per thread. Nothing allocates
//! O(L^2).

use crate::model::lattice::Lattice;
use crate::model::params::Boundary;
use std::cell::RefCell;
use std::collections::HashMap;
use std::f64::consts::PI;

/// Fewest grid radii with m(r) > 0 for which [`ClusterShape::d_mr`] is fitted;
/// with fewer it is NaN.
pub const MASS_RADIUS_MIN_POINTS: usize = 3;

/// Fewest usable clusters for [`fractal_dimension_ensemble`].
pub const ENSEMBLE_MIN_CLUSTERS: usize = 3;

/// The lattice as seen by the geometric observables: side `l` and boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Geometry {
    l: usize,
    periodic: bool,
    /// `u64::MAX / l + 1`: site / L by one multiplication (exact for 32-bit
    /// sites, Lemire et al. 2019, "Faster remainder by direct computation").
    inverse: u64,
}

impl Geometry {
    /// An `l x l` lattice, a torus when `periodic`, otherwise bounded by walls.
    ///
    /// # Panics
    /// If `l < 3` (the eight Moore neighbours of a site must be distinct for
    /// contacts to be counted once; M1 requires L >= 7 anyway) or if `l * l`
    /// does not fit a `u32` site index. Callers pass an `L` already validated
    /// by the parameter layer, so this is an internal invariant.
    pub fn new(l: usize, periodic: bool) -> Self {
        assert!(l >= 3, "lattice side {l} < 3");
        assert!(
            l.checked_mul(l).is_some_and(|s| s <= u32::MAX as usize),
            "lattice side {l}: l*l overflows a u32 site index"
        );
        Geometry {
            l,
            periodic,
            inverse: u64::MAX / l as u64 + 1,
        }
    }

    /// The lattice side L.
    pub fn side(&self) -> usize {
        self.l
    }

    /// Whether the boundary is periodic (torus) rather than walls.
    pub fn periodic(&self) -> bool {
        self.periodic
    }

    /// Coordinates `(x, y)` of site `s`.
    #[inline]
    pub fn xy(&self, s: u32) -> (i64, i64) {
        let y = ((u128::from(self.inverse) * u128::from(s)) >> 64) as u64;
        let x = u64::from(s) - y * self.l as u64;
        (x as i64, y as i64)
    }

    /// Site index of in-lattice coordinates `(x, y)`.
    pub fn site(&self, x: i64, y: i64) -> u32 {
        debug_assert!((0..self.l as i64).contains(&x) && (0..self.l as i64).contains(&y));
        (y as usize * self.l + x as usize) as u32
    }

    /// The site at offset `(dx, dy)` from `s`: wrapped on the torus, `None`
    /// when it falls off the lattice under walls.
    pub fn offset(&self, s: u32, dx: i32, dy: i32) -> Option<u32> {
        let (x, y) = self.xy(s);
        let (mut nx, mut ny) = (x + dx as i64, y + dy as i64);
        let l = self.l as i64;
        if self.periodic {
            nx = nx.rem_euclid(l);
            ny = ny.rem_euclid(l);
        } else if !(0..l).contains(&nx) || !(0..l).contains(&ny) {
            return None;
        }
        Some(self.site(nx, ny))
    }
}

impl From<&Lattice> for Geometry {
    /// The geometry of the simulation's lattice (same side, same site
    /// indexing `s = y * L + x`, torus for `periodic`, walls otherwise).
    fn from(lattice: &Lattice) -> Self {
        Geometry::new(lattice.side(), lattice.boundary() == Boundary::Periodic)
    }
}

/// Unwrapped positions of a cluster's cells, see [`unwrap`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unwrapped {
    /// Integer position of each cell, in the order of the input slice. The
    /// first cell keeps its lattice coordinates; the others are reached from
    /// it through Moore contacts. For a spanning cluster these are the
    /// positions at first visit and do not form a consistent embedding.
    pub coords: Vec<(i64, i64)>,
    /// The cluster wraps around the torus in some direction (some cell is
    /// reached with two different unwrapped positions). Always false on walls.
    pub spanning: bool,
    /// Some cells cannot be reached from the first through Moore contacts
    /// (impossible for a cluster of the model, M4; possible under the
    /// `IgnoreVeto` positive control, which does not relabel). Unreached
    /// cells keep their lattice coordinates.
    pub disconnected: bool,
}

/// Site-to-position lookup for one cluster, built once per call.
struct SiteSet {
    index: HashMap<u32, usize>,
}

impl SiteSet {
    /// # Panics
    /// On a site outside the lattice or a repeated site (internal invariants:
    /// a cluster is a set of lattice sites).
    fn new(geom: &Geometry, sites: &[u32]) -> Self {
        let cap = geom.l * geom.l;
        let mut index = HashMap::with_capacity(sites.len());
        for (i, &s) in sites.iter().enumerate() {
            assert!(
                (s as usize) < cap,
                "site {s} outside a {0}x{0} lattice",
                geom.l
            );
            assert!(index.insert(s, i).is_none(), "site {s} repeated in cluster");
        }
        SiteSet { index }
    }

    fn get(&self, s: u32) -> Option<usize> {
        self.index.get(&s).copied()
    }
}

/// One offset of each pair `{d, -d}` of Moore offsets. For L >= 3 the Moore
/// offset between two sites is unique, so looking in these four directions
/// from every cell finds each contact exactly once.
const HALF_MOORE: [(i32, i32); 4] = [(1, 0), (1, 1), (0, 1), (-1, 1)];

/// "No cell" in the local grid.
const EMPTY: u32 = u32::MAX;

/// The local grid may hold at most this many entries per cell (plus
/// [`GRID_SLACK`]) before a sparse site set goes to the hash-map path.
const GRID_CELLS_PER_SITE: usize = 16;
const GRID_SLACK: usize = 256;

/// What a scan finds besides the positions it leaves in [`Buffers::rel`].
struct Scan {
    spanning: bool,
    disconnected: bool,
    perimeter: usize,
    bonds: usize,
}

/// Working memory of the scans and the mass-radius counts, reused from one
/// cluster to the next on each thread (every buffer is reset before use, so
/// nothing carries over between calls).
#[derive(Default)]
struct Buffers {
    /// Positions relative to the first cell, in the order of the sites.
    rel: Vec<(i64, i64)>,
    /// Lattice coordinates of the sites, then shifted ones.
    xy: Vec<(i64, i64)>,
    /// Column and row occupancy marks (length L) for the shift search.
    marks: Vec<bool>,
    /// The local grid: the cluster's bounding box with a margin of one site,
    /// holding each cell's index in the site slice.
    grid: Vec<u32>,
    /// Breadth-first walk.
    seen: Vec<bool>,
    queue: Vec<u32>,
    /// Hash-map path: contacts `(i, j, k)` (cell j at `HALF_MOORE[k]` from
    /// cell i) and the contact graph in compressed rows.
    contacts: Vec<(u32, u32, u8)>,
    start: Vec<u32>,
    adj: Vec<(u32, i32, i32)>,
    /// Mass-radius counts.
    mass_radius: MassRadius,
}

thread_local! {
    static BUFFERS: RefCell<Buffers> = RefCell::default();
}

/// Runs `f` with this thread's buffers.
fn with_buffers<T>(f: impl FnOnce(&mut Buffers) -> T) -> T {
    BUFFERS.with(|cell| match cell.try_borrow_mut() {
        Ok(mut b) => f(&mut b),
        // Only reachable if `f` itself re-entered this module.
        Err(_) => f(&mut Buffers::default()),
    })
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

/// Fast path: the cells in a local grid over their bounding box.
///
/// On the torus the coordinates are first shifted so that some column and
/// some row hold no cell; then no Moore contact crosses the lattice edge in
/// the shifted frame, the shifted coordinates are a consistent embedding
/// (the set cannot span: winding around the torus needs a cell in every
/// column or every row), and every membership query is a lookup in a small
/// grid that stays in cache. Returns `None` (use [`scan_hashed`]) when every
/// column or every row is occupied, or when the bounding box is much larger
/// than the set.
///
/// # Panics
/// On a site outside the lattice or a repeated site.
fn scan_grid(geom: &Geometry, sites: &[u32], buf: &mut Buffers) -> Option<Scan> {
    let n = sites.len();
    let l = geom.l as i64;
    buf.xy.clear();
    for &s in sites {
        assert!(
            (s as usize) < geom.l * geom.l,
            "site {s} outside a {0}x{0} lattice",
            geom.l
        );
        buf.xy.push(geom.xy(s));
    }
    let bbox = |xy: &[(i64, i64)]| {
        xy.iter().fold(
            (i64::MAX, i64::MIN, i64::MAX, i64::MIN),
            |(a, b, c, d), &(x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
        )
    };
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = bbox(&buf.xy);
    // A contact crosses the periodic edge in x only if cells lie in both the
    // first and the last column: only then shift (likewise in y).
    if geom.periodic && ((x_lo == 0 && x_hi == l - 1) || (y_lo == 0 && y_hi == l - 1)) {
        let cx = if x_lo == 0 && x_hi == l - 1 {
            free_line(buf.xy.iter().map(|p| p.0), l, &mut buf.marks)?
        } else {
            0
        };
        let cy = if y_lo == 0 && y_hi == l - 1 {
            free_line(buf.xy.iter().map(|p| p.1), l, &mut buf.marks)?
        } else {
            0
        };
        let wrap = |v: i64| if v < 0 { v + l } else { v };
        for p in buf.xy.iter_mut() {
            *p = (wrap(p.0 - cx), wrap(p.1 - cy));
        }
        (x_lo, x_hi, y_lo, y_hi) = bbox(&buf.xy);
    }
    let w = (x_hi - x_lo + 3) as usize;
    let h = (y_hi - y_lo + 3) as usize;
    if w * h > GRID_CELLS_PER_SITE * n + GRID_SLACK {
        return None;
    }
    buf.grid.clear();
    buf.grid.resize(w * h, EMPTY);
    for (i, &(x, y)) in buf.xy.iter().enumerate() {
        let at = (y - y_lo + 1) as usize * w + (x - x_lo + 1) as usize;
        assert!(
            buf.grid[at] == EMPTY,
            "site {} repeated in cluster",
            sites[i]
        );
        buf.grid[at] = i as u32;
    }
    // One raster scan of the grid. Each cell looks at its four earlier
    // neighbours (W, NW, N, NE): a cell there is a contact, found exactly
    // once; contacts along edges (W, N) give the perimeter, `4 n - 2 x` edge
    // contacts. Connected components are labelled on the way with a
    // union-find over cell indices, where the scan order makes most cells
    // join a neighbour's set without any search (the decision tree of Wu,
    // Otoo & Suzuki 2009): W, NW and NE are all Moore neighbours of N, and W
    // of NW, so only a cell with NE and (W or NW) but no N joins two sets
    // that may still be apart.
    let grid = &buf.grid[..];
    buf.queue.clear();
    buf.queue.resize(n, 0);
    let parent = &mut buf.queue[..];
    let (mut bonds, mut edge_contacts, mut components) = (0usize, 0usize, 0usize);
    let rows = grid.chunks_exact(w);
    for (above, row) in rows.clone().zip(rows.skip(1)) {
        for (up, here) in above.windows(3).zip(row.windows(3)) {
            let c = here[1];
            if c == EMPTY {
                continue;
            }
            let (west, north_west, north, north_east) = (here[0], up[0], up[1], up[2]);
            let member = |v: u32| usize::from(v != EMPTY);
            bonds += member(west) + member(north_west) + member(north) + member(north_east);
            edge_contacts += member(west) + member(north);
            let left = if west != EMPTY { west } else { north_west };
            parent[c as usize] = if north != EMPTY {
                north
            } else if left != EMPTY {
                if north_east != EMPTY {
                    let (ra, rb) = (find(parent, left), find(parent, north_east));
                    if ra != rb {
                        parent[ra.max(rb) as usize] = ra.min(rb);
                        components -= 1;
                    }
                }
                left
            } else if north_east != EMPTY {
                north_east
            } else {
                components += 1;
                c
            };
        }
    }
    let (x0, y0) = buf.xy[0];
    buf.rel.clear();
    buf.rel
        .extend(buf.xy.iter().map(|&(x, y)| (x - x0, y - y0)));
    Some(Scan {
        spanning: false,
        disconnected: components > 1,
        perimeter: 4 * n - 2 * edge_contacts,
        bonds,
    })
}

/// The root of `x` in the union-find forest `parent`, halving the path.
#[inline]
fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

/// General path: membership from a hash map of the sites; the contacts (four
/// queries per cell) give the bonds and the perimeter (`4 n - 2 x` edge
/// contacts: every edge that does not face a cell of the set is perimeter,
/// off-lattice sites included), and a breadth-first walk through the
/// contacts from the first cell leaves the unwrapped positions relative to it
/// in `buf.rel` and detects spanning (a cell reached with two different
/// positions). When some cells are not reached the set is disconnected; the
/// walk restarts from each unreached cell, which gets lattice coordinates
/// relative to the first cell. O(n).
///
/// # Panics
/// On a site outside the lattice or a repeated site.
fn scan_hashed(geom: &Geometry, sites: &[u32], buf: &mut Buffers) -> Scan {
    let set = SiteSet::new(geom, sites);
    let n = sites.len();
    buf.contacts.clear();
    let mut edge_contacts = 0usize;
    for (i, &s) in sites.iter().enumerate() {
        for (k, &(dx, dy)) in HALF_MOORE.iter().enumerate() {
            if let Some(j) = geom.offset(s, dx, dy).and_then(|t| set.get(t)) {
                buf.contacts.push((i as u32, j as u32, k as u8));
                edge_contacts += usize::from(dx == 0 || dy == 0);
            }
        }
    }
    buf.start.clear();
    buf.start.resize(n + 1, 0);
    for &(i, j, _) in &buf.contacts {
        buf.start[i as usize + 1] += 1;
        buf.start[j as usize + 1] += 1;
    }
    for i in 0..n {
        buf.start[i + 1] += buf.start[i];
    }
    buf.adj.clear();
    buf.adj.resize(2 * buf.contacts.len(), (0, 0, 0));
    // `queue` serves as the fill cursor of each row first.
    buf.queue.clear();
    buf.queue.extend_from_slice(&buf.start[..n]);
    for &(i, j, k) in &buf.contacts {
        let (dx, dy) = HALF_MOORE[k as usize];
        let ci = &mut buf.queue[i as usize];
        buf.adj[*ci as usize] = (j, dx, dy);
        *ci += 1;
        let cj = &mut buf.queue[j as usize];
        buf.adj[*cj as usize] = (i, -dx, -dy);
        *cj += 1;
    }
    buf.rel.clear();
    buf.rel.resize(n, (0, 0));
    buf.seen.clear();
    buf.seen.resize(n, false);
    let (mut spanning, mut disconnected) = (false, false);
    let (x0, y0) = sites.first().map_or((0, 0), |&s| geom.xy(s));
    for (root, &site) in sites.iter().enumerate() {
        if buf.seen[root] {
            continue;
        }
        if root > 0 {
            disconnected = true;
            let (x, y) = geom.xy(site);
            buf.rel[root] = (x - x0, y - y0);
        }
        buf.seen[root] = true;
        buf.queue.clear();
        buf.queue.push(root as u32);
        let mut head = 0;
        while head < buf.queue.len() {
            let i = buf.queue[head] as usize;
            head += 1;
            let (rx, ry) = buf.rel[i];
            for e in buf.start[i]..buf.start[i + 1] {
                let (j, dx, dy) = buf.adj[e as usize];
                let j = j as usize;
                let c = (rx + dx as i64, ry + dy as i64);
                if buf.seen[j] {
                    spanning |= buf.rel[j] != c;
                } else {
                    buf.seen[j] = true;
                    buf.rel[j] = c;
                    buf.queue.push(j as u32);
                }
            }
        }
    }
    Scan {
        spanning,
        disconnected,
        perimeter: 4 * n - 2 * edge_contacts,
        bonds: buf.contacts.len(),
    }
}

/// Which path [`scan`] takes.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Path {
    /// The pairwise path, else the local grid when it applies, else the
    /// hash map.
    Auto,
    /// The local grid when it applies, else the hash map (tests compare
    /// the paths).
    #[cfg(test)]
    Grid,
    /// Always the hash map.
    #[cfg(test)]
    Hashed,
}

/// Largest set measured by [`scan_small`].
const SMALL: usize = 6;

/// Fast path for a few cells (most clusters early in a run): every pair is
/// compared through its minimal-image displacement. Two cells are in
/// contact when it is at most 1 in both directions (the Moore offset of two
/// sites is unique for L >= 3). With `2 (n - 1) < L` a connected set spans
/// less than half the lattice, so the minimal images from the first cell
/// are its unwrapped positions and it cannot span. Returns `None` for larger
/// sets. O(n^2) with n <= [`SMALL`].
///
/// # Panics
/// On a site outside the lattice or a repeated site.
fn scan_small(geom: &Geometry, sites: &[u32], buf: &mut Buffers) -> Option<Scan> {
    let n = sites.len();
    if n > SMALL || 2 * (n - 1) >= geom.l {
        return None;
    }
    let l = geom.l as i64;
    let image = |d: i64| {
        if !geom.periodic {
            d
        } else if 2 * d > l {
            d - l
        } else if 2 * d < -l {
            d + l
        } else {
            d
        }
    };
    let mut xy = [(0i64, 0i64); SMALL];
    for (p, &s) in xy.iter_mut().zip(sites) {
        assert!(
            (s as usize) < geom.l * geom.l,
            "site {s} outside a {0}x{0} lattice",
            geom.l
        );
        *p = geom.xy(s);
    }
    let mut parent = [0u8; SMALL];
    let (mut bonds, mut edge_contacts, mut components) = (0usize, 0usize, n);
    for j in 0..n {
        parent[j] = j as u8;
        for i in 0..j {
            let (dx, dy) = (image(xy[j].0 - xy[i].0), image(xy[j].1 - xy[i].1));
            assert!((dx, dy) != (0, 0), "site {} repeated in cluster", sites[j]);
            if dx.abs() <= 1 && dy.abs() <= 1 {
                bonds += 1;
                edge_contacts += usize::from(dx == 0 || dy == 0);
                let root = |mut k: u8| {
                    while parent[k as usize] != k {
                        k = parent[k as usize];
                    }
                    k
                };
                let (ri, rj) = (root(i as u8), root(j as u8));
                if ri != rj {
                    parent[ri.max(rj) as usize] = ri.min(rj);
                    components -= 1;
                }
            }
        }
    }
    let (x0, y0) = xy[0];
    buf.rel.clear();
    buf.rel
        .extend(xy[..n].iter().map(|&(x, y)| (image(x - x0), image(y - y0))));
    Some(Scan {
        spanning: false,
        disconnected: components > 1,
        perimeter: 4 * n - 2 * edge_contacts,
        bonds,
    })
}

/// The scan of a non-empty site set: pairwise for a few cells, else the
/// local grid when it applies, else the hash map. All give the same results
/// (they find the same positions relative to the first cell whenever the
/// faster one applies).
fn scan(geom: &Geometry, sites: &[u32], buf: &mut Buffers, path: Path) -> Scan {
    let fast = match path {
        Path::Auto => scan_small(geom, sites, buf).or_else(|| scan_grid(geom, sites, buf)),
        #[cfg(test)]
        Path::Grid => scan_grid(geom, sites, buf),
        #[cfg(test)]
        Path::Hashed => None,
    };
    fast.unwrap_or_else(|| scan_hashed(geom, sites, buf))
}

/// Unwrapped positions of a cluster (through Moore contacts from its first
/// cell), whether it spans the torus and whether some cells are not
/// connected to the first (see [`Unwrapped`]). O(n).
///
/// # Panics
/// If `sites` holds a site outside the lattice or a repeated site.
pub fn unwrap(geom: &Geometry, sites: &[u32]) -> Unwrapped {
    if sites.is_empty() {
        return Unwrapped {
            coords: Vec::new(),
            spanning: false,
            disconnected: false,
        };
    }
    with_buffers(|buf| {
        let sc = scan(geom, sites, buf, Path::Auto);
        let (x0, y0) = geom.xy(sites[0]);
        // Disconnected under the grid path: positions in the shifted frame;
        // report the hash-map path's convention (lattice coordinates relative
        // to the first cell for unreached cells) instead.
        let sc = if sc.disconnected {
            scan_hashed(geom, sites, buf)
        } else {
            sc
        };
        Unwrapped {
            coords: buf.rel.iter().map(|&(x, y)| (x0 + x, y0 + y)).collect(),
            spanning: sc.spanning,
            disconnected: sc.disconnected,
        }
    })
}

/// Perimeter P: the number of cell edges (4-neighbour sides) that face a site
/// which is not a cell of the cluster; under walls, edges on the lattice border
/// count. Wrapping is applied on the torus, so it is exact for spanning
/// clusters too. O(n).
///
/// # Panics
/// If `sites` holds a site outside the lattice or a repeated site.
pub fn perimeter(geom: &Geometry, sites: &[u32]) -> usize {
    if sites.is_empty() {
        return 0;
    }
    with_buffers(|buf| scan(geom, sites, buf, Path::Auto).perimeter)
}

/// Compactness C_r: the number of unordered cell pairs of the cluster at
/// Chebyshev distance 1 (Moore contacts), with wrapping on the torus. O(n).
///
/// # Panics
/// If `sites` holds a site outside the lattice or a repeated site.
pub fn bonds(geom: &Geometry, sites: &[u32]) -> usize {
    if sites.is_empty() {
        return 0;
    }
    with_buffers(|buf| scan(geom, sites, buf, Path::Auto).bonds)
}

/// Area of the circle with perimeter `p`: A_P = P^2 / (4 pi).
pub fn area_from_perimeter(p: usize) -> f64 {
    let p = p as f64;
    p * p / (4.0 * PI)
}

/// Area of the uniform disc with radius of gyration `rg`: A_g = 2 pi Rg^2
/// (a disc of radius R has Rg^2 = R^2 / 2). NaN in, NaN out.
pub fn area_from_gyration(rg: f64) -> f64 {
    2.0 * PI * rg * rg
}

/// The geometric observables of one cluster (docs/model.md M9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClusterShape {
    /// Number of cells.
    pub n: usize,
    /// Perimeter P, see [`perimeter`].
    pub perimeter: usize,
    /// Squared radius of gyration: mean squared distance of the unwrapped cell
    /// centres from their centroid. NaN when spanning.
    pub rg2: f64,
    /// Radius of gyration, `rg2.sqrt()`. NaN when spanning.
    pub rg: f64,
    /// Compactness C_r, see [`bonds`].
    pub bonds: usize,
    /// C_nr = C_r / (n - 1); 1 for a straight chain. NaN for n = 1.
    pub bonds_normalized: f64,
    /// Centroid `(x, y)` of the unwrapped cells, wrapped back into `[0, L)` on
    /// the torus. NaN when spanning.
    pub centroid: (f64, f64),
    /// The cluster wraps around the torus; see the module docs.
    pub spanning: bool,
    /// The cells are not one Moore-connected set (never for a cluster of the
    /// model; see [`Unwrapped::disconnected`]). Treated like `spanning`:
    /// position-based values are NaN; perimeter and bonds are still those of
    /// the site set.
    pub disconnected: bool,
    /// Mass-radius dimension: slope of ln m(r) against ln r on the grid of the
    /// module docs. NaN when spanning or with fewer than
    /// [`MASS_RADIUS_MIN_POINTS`] grid radii.
    pub d_mr: f64,
}

impl ClusterShape {
    /// Whether the position-based values (`rg`, `centroid`, `d_mr`, the
    /// gyration area) are defined: neither spanning nor disconnected. Only
    /// such clusters enter geometric averages.
    pub fn embedded(&self) -> bool {
        !self.spanning && !self.disconnected
    }

    /// A_P = P^2 / (4 pi), see [`area_from_perimeter`].
    pub fn area_perimeter(&self) -> f64 {
        area_from_perimeter(self.perimeter)
    }

    /// A_g = 2 pi Rg^2, see [`area_from_gyration`]; NaN when spanning.
    pub fn area_gyration(&self) -> f64 {
        area_from_gyration(self.rg)
    }
}

/// `v as f64` (correctly rounded either way), through the single-instruction
/// 64-bit conversion whenever `v` fits. (`black_box` keeps the compiler from
/// merging the two branches back into the slow 128-bit conversion.)
#[inline]
fn to_f64(v: i128) -> f64 {
    match i64::try_from(v) {
        Ok(v) => v as f64,
        Err(_) => std::hint::black_box(v) as f64,
    }
}

/// Exact integer moments of positions relative to the first cell.
struct Moments {
    n: i128,
    sx: i128,
    sy: i128,
    /// n^2 * Rg^2 = n * sum(x^2 + y^2) - sx^2 - sy^2, exact and >= 0.
    g: i128,
    /// Largest |coordinate| (bounds the mass-radius arithmetic).
    max_abs: i64,
}

impl Moments {
    fn new(rel: &[(i64, i64)]) -> Self {
        let n = rel.len() as i128;
        let (mut sx, mut sy, mut sq) = (0i128, 0i128, 0i128);
        let mut max_abs = 0i64;
        if rel.len() < 1 << 20 {
            // |x|, |y| < 2^20 (a connected set of n cells spans at most n - 1
            // sites; L < 2^16), so the sums fit 64 bits: n * 2 * 2^40 < 2^61.
            let (mut sx64, mut sy64, mut sq64) = (0i64, 0i64, 0i64);
            for &(x, y) in rel {
                sx64 += x;
                sy64 += y;
                sq64 += x * x + y * y;
                max_abs = max_abs.max(x.abs()).max(y.abs());
            }
            (sx, sy, sq) = (sx64.into(), sy64.into(), sq64.into());
        } else {
            for &(x, y) in rel {
                max_abs = max_abs.max(x.abs()).max(y.abs());
                let (x, y) = (x as i128, y as i128);
                sx += x;
                sy += y;
                sq += x * x + y * y;
            }
        }
        Moments {
            n,
            sx,
            sy,
            g: n * sq - sx * sx - sy * sy,
            max_abs,
        }
    }
}

/// Least-squares line `y = a + b x`: returns `(b, se(b))`, or `None` with fewer
/// than two points or when all `x` are equal. `se` is 0 with two points.
fn ls_slope(xs: &[f64], ys: &[f64]) -> Option<(f64, f64)> {
    let m = xs.len();
    if m < 2 || xs.iter().all(|&x| x == xs[0]) {
        return None;
    }
    let mf = m as f64;
    let mx = xs.iter().sum::<f64>() / mf;
    let my = ys.iter().sum::<f64>() / mf;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (&x, &y) in xs.iter().zip(ys) {
        sxx += (x - mx) * (x - mx);
        sxy += (x - mx) * (y - my);
    }
    let b = sxy / sxx;
    let a = my - b * mx;
    let se = if m > 2 {
        let ssr: f64 = xs
            .iter()
            .zip(ys)
            .map(|(&x, &y)| (y - a - b * x).powi(2))
            .sum();
        (ssr / (mf - 2.0) / sxx).sqrt()
    } else {
        0.0
    };
    Some((b, se))
}

/// The grid points `(ln r, ln m(r))` of the mass-radius counts, computed
/// exactly in the integer type `$t` (see [`mass_radius_dimension`]).
macro_rules! mass_radius_points {
    ($t:ty, $rel:expr, $mo:expr, $d2:expr, $xs:expr, $ys:expr) => {{
        let (n, sx, sy) = ($mo.n as $t, $mo.sx as $t, $mo.sy as $t);
        let (n2, g2) = (n * n, 2 * $mo.g as $t);
        // n^2 |p_i - centroid|^2, exact.
        $d2.clear();
        $d2.extend($rel.iter().map(|&(x, y)| {
            let ex = n * x as $t - sx;
            let ey = n * y as $t - sy;
            ex * ex + ey * ey
        }));
        $d2.sort_unstable();
        // Grid r = 1..=floor(sqrt(2) Rg): r^2 n^2 <= 2 n^2 Rg^2 = 2 g.
        let mut r: $t = 1;
        while r * r * n2 <= g2 {
            let m = $d2.partition_point(|&v| v <= r * r * n2);
            if m > 0 {
                $xs.push((r as f64).ln());
                $ys.push((m as f64).ln());
            }
            r += 1;
        }
    }};
}

/// D_mr from relative positions and their exact moments (see module docs).
fn mass_radius_dimension(rel: &[(i64, i64)], mo: &Moments, buf: &mut MassRadius) -> f64 {
    let n2 = mo.n * mo.n;
    // The grid has r_hi = floor(sqrt(2) Rg) radii, at most: too few when
    // r = MASS_RADIUS_MIN_POINTS is already beyond it (no need to count).
    let r_min = MASS_RADIUS_MIN_POINTS as i128;
    if r_min * r_min * n2 > 2 * mo.g {
        return f64::NAN;
    }
    let (xs, ys) = (&mut buf.xs, &mut buf.ys);
    xs.clear();
    ys.clear();
    // |n x - sx| <= 2 n max|x|: below 2^31 everything fits 64 bits.
    if mo.n * (mo.max_abs as i128 + 1) < 1 << 30 {
        mass_radius_points!(i64, rel, mo, buf.d2_64, xs, ys);
    } else {
        mass_radius_points!(i128, rel, mo, buf.d2, xs, ys);
    }
    if xs.len() < MASS_RADIUS_MIN_POINTS {
        return f64::NAN;
    }
    ls_slope(xs, ys).map_or(f64::NAN, |(b, _)| b)
}

/// Buffers of [`mass_radius_dimension`].
#[derive(Default)]
struct MassRadius {
    d2_64: Vec<i64>,
    d2: Vec<i128>,
    xs: Vec<f64>,
    ys: Vec<f64>,
}

/// All geometric observables of one cluster. O(n log n), O(1) for a single
/// cell.
///
/// A site set that is not Moore-connected (which no cluster of the model is,
/// M4) does not panic: it is flagged `disconnected` and its position-based
/// values are NaN, like a spanning cluster's.
///
/// # Panics
/// If `sites` is empty, holds a site outside the lattice or a repeated site.
pub fn cluster_shape(geom: &Geometry, sites: &[u32]) -> ClusterShape {
    shape_by(geom, sites, Path::Auto)
}

fn shape_by(geom: &Geometry, sites: &[u32], path: Path) -> ClusterShape {
    assert!(!sites.is_empty(), "a cluster has at least one cell");
    let n = sites.len();
    if n == 1 {
        assert!(
            (sites[0] as usize) < geom.l * geom.l,
            "site {} outside a {1}x{1} lattice",
            sites[0],
            geom.l
        );
        // L >= 3: the four edge neighbours are other sites (or off-lattice).
        let (x, y) = geom.xy(sites[0]);
        return ClusterShape {
            n,
            perimeter: 4,
            rg2: 0.0,
            rg: 0.0,
            bonds: 0,
            bonds_normalized: f64::NAN,
            centroid: (x as f64, y as f64),
            spanning: false,
            disconnected: false,
            d_mr: f64::NAN,
        };
    }
    with_buffers(|buf| {
        let Scan {
            spanning,
            disconnected,
            perimeter,
            bonds,
        } = scan(geom, sites, buf, path);
        let bonds_normalized = bonds as f64 / (n - 1) as f64;
        let (rg2, centroid, d_mr) = if spanning || disconnected {
            (f64::NAN, (f64::NAN, f64::NAN), f64::NAN)
        } else {
            let mo = Moments::new(&buf.rel);
            let rg2 = to_f64(mo.g) / to_f64(mo.n * mo.n);
            let (x0, y0) = geom.xy(sites[0]);
            let wrap = |num: i128| {
                if !geom.periodic {
                    return num;
                }
                let modulus = mo.n * geom.l as i128;
                if (0..modulus).contains(&num) {
                    return num; // the cluster does not cross the lattice edge
                }
                // A 64-bit remainder when the operands fit (always, in practice).
                match (i64::try_from(num), i64::try_from(modulus)) {
                    (Ok(a), Ok(m)) => i128::from(a.rem_euclid(m)),
                    _ => num.rem_euclid(modulus),
                }
            };
            let cx = to_f64(wrap(mo.n * x0 as i128 + mo.sx)) / to_f64(mo.n);
            let cy = to_f64(wrap(mo.n * y0 as i128 + mo.sy)) / to_f64(mo.n);
            let d_mr = mass_radius_dimension(&buf.rel, &mo, &mut buf.mass_radius);
            (rg2, (cx, cy), d_mr)
        };
        ClusterShape {
            n,
            perimeter,
            rg2,
            rg: rg2.sqrt(),
            bonds,
            bonds_normalized,
            centroid,
            spanning,
            disconnected,
            d_mr,
        }
    })
}

/// Ensemble fractal dimension from the scaling Rg ~ n^(1/D).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnsembleDim {
    /// D = 1 / slope of ln Rg against ln n.
    pub d: f64,
    /// Standard error of D from the slope's standard error s_b by error
    /// propagation: s_b / slope^2. Zero for a perfect fit.
    pub d_se: f64,
    /// Number of clusters in the fit.
    pub clusters_used: usize,
}

/// D_ens (docs/model.md M9): least-squares slope of ln Rg against ln n over the
/// clusters `(n, rg)` with `n >= n_min` and finite `rg > 0` (so spanning
/// clusters, whose `rg` is NaN, and single cells are left out); D = 1/slope.
///
/// Returns `None` with fewer than [`ENSEMBLE_MIN_CLUSTERS`] usable clusters,
/// when all usable clusters have the same n (no variance in ln n), or when the
/// slope is not positive (no finite positive dimension). O(number of clusters).
pub fn fractal_dimension_ensemble(shapes: &[(usize, f64)], n_min: usize) -> Option<EnsembleDim> {
    let (xs, ys): (Vec<f64>, Vec<f64>) = shapes
        .iter()
        .filter(|&&(n, rg)| n >= n_min && rg.is_finite() && rg > 0.0)
        .map(|&(n, rg)| ((n as f64).ln(), rg.ln()))
        .unzip();
    if xs.len() < ENSEMBLE_MIN_CLUSTERS {
        return None;
    }
    let (b, se) = ls_slope(&xs, &ys)?;
    if !(b.is_finite() && b > 0.0) {
        return None;
    }
    Some(EnsembleDim {
        d: 1.0 / b,
        d_se: se / (b * b),
        clusters_used: xs.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// The eight Moore offsets `(dx, dy)`.
    const MOORE: [(i32, i32); 8] = [
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
        (-1, 0),
        (-1, -1),
        (0, -1),
        (1, -1),
    ];

    /// Sites of the cells at plane positions `cells` translated by `(ox, oy)`,
    /// wrapped on the torus (walls: must stay on the lattice).
    fn place(geom: &Geometry, cells: &[(i64, i64)], ox: i64, oy: i64) -> Vec<u32> {
        let l = geom.side() as i64;
        cells
            .iter()
            .map(|&(x, y)| {
                let (x, y) = (x + ox, y + oy);
                if geom.periodic() {
                    geom.site(x.rem_euclid(l), y.rem_euclid(l))
                } else {
                    assert!((0..l).contains(&x) && (0..l).contains(&y));
                    geom.site(x, y)
                }
            })
            .collect()
    }

    fn square(k: i64) -> Vec<(i64, i64)> {
        (0..k).flat_map(|y| (0..k).map(move |x| (x, y))).collect()
    }

    fn chain(n: i64) -> Vec<(i64, i64)> {
        (0..n).map(|x| (x, 0)).collect()
    }

    fn diagonal(n: i64) -> Vec<(i64, i64)> {
        (0..n).map(|i| (i, i)).collect()
    }

    /// An L with two arms of 3 cells sharing the corner (0, 0).
    fn ell() -> Vec<(i64, i64)> {
        vec![(0, 0), (1, 0), (2, 0), (0, 1), (0, 2)]
    }

    fn walls(l: usize) -> Geometry {
        Geometry::new(l, false)
    }

    fn torus(l: usize) -> Geometry {
        Geometry::new(l, true)
    }

    /// Brute-force reference on the plane: O(n^2) contacts, P = 4n - 2 * (edge
    /// contacts), naive floating-point Rg.
    fn reference(cells: &[(i64, i64)]) -> (usize, usize, f64) {
        let mut moore = 0;
        let mut edge = 0;
        for (i, a) in cells.iter().enumerate() {
            for b in &cells[i + 1..] {
                let (dx, dy) = ((a.0 - b.0).abs(), (a.1 - b.1).abs());
                if dx.max(dy) == 1 {
                    moore += 1;
                }
                if dx + dy == 1 {
                    edge += 1;
                }
            }
        }
        let n = cells.len() as f64;
        let cx = cells.iter().map(|c| c.0 as f64).sum::<f64>() / n;
        let cy = cells.iter().map(|c| c.1 as f64).sum::<f64>() / n;
        let rg2 = cells
            .iter()
            .map(|c| (c.0 as f64 - cx).powi(2) + (c.1 as f64 - cy).powi(2))
            .sum::<f64>()
            / n;
        (4 * cells.len() - 2 * edge, moore, rg2)
    }

    #[test]
    fn square_exact_values() {
        let g = walls(64);
        for k in 1..=12i64 {
            let s = cluster_shape(&g, &place(&g, &square(k), 5, 7));
            let ku = k as usize;
            assert_eq!(s.n, ku * ku);
            assert_eq!(s.perimeter, 4 * ku, "k={k}");
            assert_eq!(
                s.bonds,
                2 * ku * (ku - 1) + 2 * (ku - 1) * (ku - 1),
                "k={k}"
            );
            // Exact rational, divided once: equal to the correctly rounded value.
            assert_eq!(s.rg2, ((k * k - 1) as f64) / 6.0, "k={k}");
            let c = 5.0 + (k - 1) as f64 / 2.0;
            assert_eq!(s.centroid, (c, 2.0 + c));
            assert!(!s.spanning);
        }
    }

    /// The division by multiplication is exact at every site of several
    /// lattice sides, including the largest site index.
    #[test]
    fn site_coordinates_are_exact() {
        for l in [3usize, 7, 10, 200, 641, 65535] {
            let g = walls(l);
            let last = (l * l - 1) as u32;
            for s in (0..=last).step_by((l * l / 5000).max(1)).chain([last]) {
                let (x, y) = g.xy(s);
                assert_eq!(
                    (x as usize, y as usize),
                    (s as usize % l, s as usize / l),
                    "l={l} s={s}"
                );
            }
        }
    }

    #[test]
    fn single_cell() {
        let g = torus(10);
        let s = cluster_shape(&g, &[g.site(9, 9)]);
        assert_eq!((s.n, s.perimeter, s.bonds), (1, 4, 0));
        assert!(s.bonds_normalized.is_nan());
        assert_eq!(s.rg2, 0.0);
        assert_eq!(s.centroid, (9.0, 9.0));
        assert!(s.d_mr.is_nan());
    }

    #[test]
    fn chains_and_ell() {
        let g = walls(64);
        for n in 2..=20i64 {
            let nu = n as usize;
            let s = cluster_shape(&g, &place(&g, &chain(n), 3, 3));
            assert_eq!(s.perimeter, 2 * nu + 2);
            assert_eq!(s.bonds, nu - 1);
            assert_eq!(s.bonds_normalized, 1.0);
            assert_relative_eq!(s.rg2, ((n * n - 1) as f64) / 12.0, max_relative = 1e-14);

            let d = cluster_shape(&g, &place(&g, &diagonal(n), 3, 3));
            assert_eq!(d.perimeter, 4 * nu);
            assert_eq!(d.bonds, nu - 1);
            assert_eq!(d.bonds_normalized, 1.0);
            // Twice the chain's Rg^2: both axes spread like the chain.
            assert_relative_eq!(d.rg2, ((n * n - 1) as f64) / 6.0, max_relative = 1e-14);
        }
        // By hand: 4 edge contacts -> P = 20 - 8 = 12; contacts = 4 edges plus
        // the diagonal (1,0)-(0,1); centroid (3/5, 3/5), sum x^2 = sum y^2 = 5,
        // Rg^2 = 10/5 - 2 * 9/25 = 1.28.
        let s = cluster_shape(&g, &place(&g, &ell(), 10, 20));
        assert_eq!((s.n, s.perimeter, s.bonds), (5, 12, 5));
        assert_eq!(s.bonds_normalized, 1.25);
        assert_relative_eq!(s.rg2, 1.28, max_relative = 1e-14);
        assert_relative_eq!(s.centroid.0, 10.6, max_relative = 1e-14);
        assert_relative_eq!(s.centroid.1, 20.6, max_relative = 1e-14);
    }

    #[test]
    fn walls_border_edges_count() {
        let g = walls(8);
        // A corner cell and a full border row: same as in the interior.
        assert_eq!(perimeter(&g, &[g.site(0, 0)]), 4);
        let row = place(&g, &chain(8), 0, 0);
        let s = cluster_shape(&g, &row);
        assert!(!s.spanning);
        assert_eq!((s.perimeter, s.bonds), (18, 7));
        // A square in the lattice corner equals an interior copy.
        let corner = cluster_shape(&g, &place(&g, &square(6), 0, 0));
        let mut inner = cluster_shape(&g, &place(&g, &square(6), 1, 2));
        inner.centroid = (inner.centroid.0 - 1.0, inner.centroid.1 - 2.0);
        assert!(corner.d_mr.is_finite());
        assert_eq!(corner, inner);
    }

    #[test]
    fn across_periodic_edge_equals_interior_copy() {
        let l = 12;
        let (t, w) = (torus(l), walls(l));
        let shapes: Vec<Vec<(i64, i64)>> = vec![square(4), chain(7), diagonal(6), ell()];
        for cells in &shapes {
            let inside = cluster_shape(&w, &place(&w, cells, 2, 3));
            for &(ox, oy) in &[
                (l as i64 - 2, 3),
                (2, l as i64 - 1),
                (l as i64 - 1, l as i64 - 2),
            ] {
                let wrapped = cluster_shape(&t, &place(&t, cells, ox, oy));
                assert!(!wrapped.spanning);
                assert_eq!(wrapped.n, inside.n);
                assert_eq!(wrapped.perimeter, inside.perimeter);
                assert_eq!(wrapped.bonds, inside.bonds);
                assert_eq!(wrapped.rg2.to_bits(), inside.rg2.to_bits());
                assert!(wrapped.d_mr.to_bits() == inside.d_mr.to_bits());
                let lf = l as f64;
                let ex = (inside.centroid.0 - 2.0 + ox as f64).rem_euclid(lf);
                let ey = (inside.centroid.1 - 3.0 + oy as f64).rem_euclid(lf);
                assert_relative_eq!(wrapped.centroid.0, ex, epsilon = 1e-12);
                assert_relative_eq!(wrapped.centroid.1, ey, epsilon = 1e-12);
                assert!((0.0..lf).contains(&wrapped.centroid.0));
                assert!((0.0..lf).contains(&wrapped.centroid.1));
            }
        }
    }

    #[test]
    fn unwrap_across_edge() {
        let g = torus(10);
        let sites = place(&g, &chain(4), 8, 5);
        let u = unwrap(&g, &sites);
        assert!(!u.spanning);
        assert_eq!(u.coords, vec![(8, 5), (9, 5), (10, 5), (11, 5)]);
    }

    #[test]
    fn spanning_clusters() {
        let l = 10;
        let g = torus(l);
        let li = l as i64;
        // Horizontal ring of L cells: spanning; P and bonds still exact.
        let s = cluster_shape(&g, &place(&g, &chain(li), 3, 4));
        assert!(s.spanning && unwrap(&g, &place(&g, &chain(li), 0, 0)).spanning);
        assert_eq!((s.perimeter, s.bonds), (2 * l, l));
        assert!(s.rg.is_nan() && s.rg2.is_nan() && s.d_mr.is_nan());
        assert!(s.centroid.0.is_nan() && s.centroid.1.is_nan());
        assert!(s.area_gyration().is_nan());
        // Vertical and diagonal rings span too.
        let vertical: Vec<_> = (0..li).map(|y| (0, y)).collect();
        assert!(cluster_shape(&g, &place(&g, &vertical, 2, 0)).spanning);
        let d = cluster_shape(&g, &place(&g, &diagonal(li), 0, 0));
        assert!(d.spanning);
        assert_eq!((d.perimeter, d.bonds), (4 * l, l));
        // One cell short of a ring: the ends are two apart, not spanning.
        let s = cluster_shape(&g, &place(&g, &chain(li - 1), 5, 5));
        assert!(!s.spanning);
        assert_eq!((s.perimeter, s.bonds), (2 * (l - 1) + 2, l - 2));
        // The same ring on walls is an ordinary chain.
        let w = walls(l);
        assert!(!cluster_shape(&w, &place(&w, &chain(li), 0, 0)).spanning);
    }

    #[test]
    fn disconnected_sites_are_flagged_not_panicking() {
        for g in [walls(10), torus(10)] {
            // Two cells two apart, and an L with a detached cell.
            let pair = [g.site(0, 0), g.site(2, 0)];
            let s = cluster_shape(&g, &pair);
            assert!(s.disconnected && !s.spanning && !s.embedded());
            assert_eq!((s.n, s.perimeter, s.bonds), (2, 8, 0));
            assert_eq!(s.bonds_normalized, 0.0);
            assert!(s.rg.is_nan() && s.rg2.is_nan() && s.d_mr.is_nan());
            assert!(s.centroid.0.is_nan() && s.area_gyration().is_nan());
            let mut cells = place(&g, &ell(), 3, 3);
            cells.push(g.site(8, 8));
            let s = cluster_shape(&g, &cells);
            assert!(s.disconnected);
            assert_eq!((s.perimeter, s.bonds), (12 + 4, 5));
            let u = unwrap(&g, &pair);
            assert!(u.disconnected && !u.spanning);
            assert_eq!(u.coords, vec![(0, 0), (2, 0)]);
        }
        // A connected cluster is not flagged.
        let g = torus(10);
        let s = cluster_shape(&g, &place(&g, &ell(), 8, 8));
        assert!(!s.disconnected && s.embedded());
    }

    /// The grid and hash-map paths agree on shapes across the periodic
    /// edges, on walls, and on sets whose bounding box is too sparse for the
    /// grid; sets occupying every column take the hash-map path.
    #[test]
    fn grid_and_hashed_paths_agree() {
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
                    let sites = place(&g, cells, ox, oy);
                    let a = shape_by(&g, &sites, Path::Auto);
                    let b = shape_by(&g, &sites, Path::Hashed);
                    assert_eq!(format!("{a:?}"), format!("{b:?}"), "{cells:?} at {ox},{oy}");
                }
            }
        }
        // Sparse: two far-apart cells (disconnected); a ring (every column).
        let g = torus(40);
        let far = [g.site(0, 0), g.site(20, 20)];
        assert_eq!(
            format!("{:?}", shape_by(&g, &far, Path::Auto)),
            format!("{:?}", shape_by(&g, &far, Path::Hashed))
        );
        with_buffers(|buf| assert!(scan_grid(&g, &place(&g, &chain(40), 0, 3), buf).is_none()));
        with_buffers(|buf| assert!(scan_grid(&g, &place(&g, &chain(39), 5, 3), buf).is_some()));
    }

    #[test]
    fn areas() {
        assert_relative_eq!(area_from_perimeter(10), 100.0 / (4.0 * PI));
        assert_relative_eq!(area_from_gyration(2.0), 8.0 * PI);
        let g = walls(20);
        let s = cluster_shape(&g, &place(&g, &square(4), 1, 1));
        assert_relative_eq!(s.area_perimeter(), 256.0 / (4.0 * PI));
        assert_relative_eq!(
            s.area_gyration(),
            2.0 * PI * 15.0 / 6.0,
            max_relative = 1e-14
        );
    }

    #[test]
    fn ensemble_dimension_of_synthetic_families() {
        let g = walls(128);
        let squares: Vec<(usize, f64)> = (4..=30)
            .map(|k| {
                let s = cluster_shape(&g, &place(&g, &square(k), 1, 1));
                (s.n, s.rg)
            })
            .collect();
        let e = fractal_dimension_ensemble(&squares, 10).unwrap();
        assert_eq!(e.clusters_used, 27);
        assert!((e.d - 2.0).abs() < 0.05, "squares: D = {}", e.d);
        assert!(e.d_se < 0.05);

        let chains: Vec<(usize, f64)> = (10..=100)
            .step_by(5)
            .map(|n| {
                let s = cluster_shape(&g, &place(&g, &chain(n), 1, 1));
                (s.n, s.rg)
            })
            .collect();
        let e = fractal_dimension_ensemble(&chains, 10).unwrap();
        assert!((e.d - 1.0).abs() < 0.05, "chains: D = {}", e.d);

        // An exact power law is recovered exactly, with zero error.
        let exact: Vec<(usize, f64)> = [10usize, 20, 40, 80]
            .iter()
            .map(|&n| (n, 0.7 * (n as f64).powf(1.0 / 1.6)))
            .collect();
        let e = fractal_dimension_ensemble(&exact, 10).unwrap();
        assert_relative_eq!(e.d, 1.6, max_relative = 1e-10);
        assert!(e.d_se < 1e-8);
    }

    #[test]
    fn ensemble_filters_and_refusals() {
        let pts = [(10, 1.0), (20, 1.5), (40, 2.2), (5, 100.0), (80, f64::NAN)];
        // n_min and NaN (spanning) filter: three clusters remain.
        assert_eq!(
            fractal_dimension_ensemble(&pts, 10).unwrap().clusters_used,
            3
        );
        assert!(fractal_dimension_ensemble(&pts, 20).is_none());
        // Zero variance in ln n.
        assert!(fractal_dimension_ensemble(&[(10, 1.0), (10, 2.0), (10, 3.0)], 2).is_none());
        // Rg = 0 (single cells) is unusable; negative slope has no dimension.
        assert!(fractal_dimension_ensemble(&[(1, 0.0), (10, 1.0), (20, 2.0)], 1).is_none());
        assert!(fractal_dimension_ensemble(&[(10, 3.0), (20, 2.0), (40, 1.0)], 1).is_none());
        // A noisy fit has a positive standard error.
        let noisy = [(10, 1.0), (20, 1.6), (40, 2.0), (80, 3.1)];
        assert!(fractal_dimension_ensemble(&noisy, 1).unwrap().d_se > 0.0);
    }

    #[test]
    fn mass_radius_dimension_of_square_and_chain() {
        let g = walls(256);
        for k in [40, 41] {
            let s = cluster_shape(&g, &place(&g, &square(k), 3, 3));
            assert!((s.d_mr - 2.0).abs() < 0.1, "square {k}: D_mr = {}", s.d_mr);
        }
        for n in [200, 201] {
            let s = cluster_shape(&g, &place(&g, &chain(n), 3, 3));
            assert!((s.d_mr - 1.0).abs() < 0.06, "chain {n}: D_mr = {}", s.d_mr);
        }
        // Grid r = 1..floor(sqrt(2) Rg): a 5x5 square has Rg = 2, r_hi = 2, too
        // few points; a 6x6 square has r_hi = 3.
        assert!(
            cluster_shape(&g, &place(&g, &square(5), 3, 3))
                .d_mr
                .is_nan()
        );
        assert!(
            cluster_shape(&g, &place(&g, &square(6), 3, 3))
                .d_mr
                .is_finite()
        );
    }

    /// A chain long enough for the 128-bit mass-radius arithmetic agrees with
    /// a shorter one computed in 64 bits: both give D_mr = 1.
    #[test]
    fn wide_mass_radius_arithmetic() {
        let g = walls(40_010);
        let long = cluster_shape(&g, &place(&g, &chain(40_000), 3, 3));
        let short = cluster_shape(&g, &place(&g, &chain(4_000), 3, 3));
        assert!((long.d_mr - 1.0).abs() < 0.01, "D_mr = {}", long.d_mr);
        assert!((short.d_mr - 1.0).abs() < 0.01, "D_mr = {}", short.d_mr);
        assert_relative_eq!(
            long.rg2,
            (40_000f64.powi(2) - 1.0) / 12.0,
            max_relative = 1e-12
        );
    }

    /// Random Moore-connected shape of up to `steps + 1` cells, grown from the
    /// origin by adding a Moore neighbour of a random existing cell.
    fn grow(steps: &[(usize, usize)]) -> Vec<(i64, i64)> {
        let mut cells = vec![(0i64, 0i64)];
        for &(pick, dir) in steps {
            let (x, y) = cells[pick % cells.len()];
            let (dx, dy) = MOORE[dir % 8];
            let c = (x + dx as i64, y + dy as i64);
            if !cells.contains(&c) {
                cells.push(c);
            }
        }
        cells
    }

    proptest! {
        /// Arbitrary site sets (any number of components, holes, diagonal
        /// links), on walls and across the periodic edges: the grid path's
        /// raster labelling agrees with the hash-map path's walk.
        #[test]
        fn paths_agree_on_arbitrary_sets(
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
            let sites = place(&g, &cells, ox, oy);
            let hashed = format!("{:?}", shape_by(&g, &sites, Path::Hashed));
            prop_assert_eq!(format!("{:?}", shape_by(&g, &sites, Path::Grid)), hashed.clone());
            prop_assert_eq!(format!("{:?}", shape_by(&g, &sites, Path::Auto)), hashed.clone());
        }

        /// A few cells anywhere on a small lattice (the pairwise path, with
        /// minimal images close to half the side) agree with the other paths.
        #[test]
        fn few_cells_anywhere_agree(
            raw in prop::collection::vec((0i64..12, 0i64..12), 1..=6),
            l in 7usize..13,
            cluster in any::<bool>(),
            periodic in any::<bool>(),
        ) {
            let g = if periodic { torus(l) } else { walls(l) };
            let li = l as i64;
            // Either random positions, or a random walk of Moore steps (a
            // connected set, possibly across the periodic edges).
            let mut cells: Vec<(i64, i64)> = Vec::new();
            let mut at = (raw[0].0 % li, raw[0].1 % li);
            for &(a, b) in &raw {
                let p = if cluster {
                    let d = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)][(a + b) as usize % 8];
                    let next = (at.0 + d.0, at.1 + d.1);
                    if periodic { (next.0.rem_euclid(li), next.1.rem_euclid(li)) } else { (next.0.clamp(0, li - 1), next.1.clamp(0, li - 1)) }
                } else {
                    (a % li, b % li)
                };
                at = p;
                if !cells.contains(&p) {
                    cells.push(p);
                }
            }
            let sites: Vec<u32> = cells.iter().map(|&(x, y)| g.site(x, y)).collect();
            let hashed = format!("{:?}", shape_by(&g, &sites, Path::Hashed));
            prop_assert_eq!(format!("{:?}", shape_by(&g, &sites, Path::Grid)), hashed.clone());
            prop_assert_eq!(format!("{:?}", shape_by(&g, &sites, Path::Auto)), hashed.clone());
        }

        #[test]
        fn translation_invariance(
            steps in prop::collection::vec((0usize..64, 0usize..8), 0..24),
            l in 27usize..40,
            ox in 0i64..40,
            oy in 0i64..40,
            rev in any::<bool>(),
        ) {
            let mut cells = grow(&steps);
            if rev {
                cells.reverse();
            }
            // At most 24 cells: extent <= 23 <= L - 4, no self-contact across the wrap.
            let t = torus(l);
            let w = walls(64);
            let base = cluster_shape(&w, &place(&w, &cells, 30, 30));
            let moved = cluster_shape(&t, &place(&t, &cells, ox, oy));
            let hashed = shape_by(&t, &place(&t, &cells, ox, oy), Path::Hashed);
            prop_assert_eq!(format!("{:?}", moved), format!("{:?}", hashed));
            let (p, c, rg2) = reference(&cells);
            prop_assert_eq!(base.perimeter, p);
            prop_assert_eq!(base.bonds, c);
            prop_assert!((base.rg2 - rg2).abs() < 1e-9);
            prop_assert!(!moved.spanning);
            prop_assert_eq!(moved.n, base.n);
            prop_assert_eq!(moved.perimeter, base.perimeter);
            prop_assert_eq!(moved.bonds, base.bonds);
            prop_assert_eq!(moved.bonds_normalized.to_bits(), base.bonds_normalized.to_bits());
            prop_assert_eq!(moved.rg2.to_bits(), base.rg2.to_bits());
            prop_assert_eq!(moved.d_mr.to_bits(), base.d_mr.to_bits());
            let lf = l as f64;
            for (got, want) in [
                (moved.centroid.0, base.centroid.0 - 30.0 + ox as f64),
                (moved.centroid.1, base.centroid.1 - 30.0 + oy as f64),
            ] {
                let diff = (got - want).rem_euclid(lf);
                prop_assert!(diff.min(lf - diff) < 1e-9, "centroid {} vs {}", got, want);
                prop_assert!((0.0..lf).contains(&got));
            }
            let u = unwrap(&t, &place(&t, &cells, ox, oy));
            let (x0, y0) = u.coords[0];
            for (uc, cc) in u.coords.iter().zip(&cells) {
                prop_assert_eq!((uc.0 - x0, uc.1 - y0), (cc.0 - cells[0].0, cc.1 - cells[0].1));
            }
        }
    }
}
