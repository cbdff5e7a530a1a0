//! Rejection-free rolling (docs/model.md M8.1): the rate of every rolling
//! move of a cluster that rolls without attempts, kept per cell.
//!
//! In an attempt of cluster k (n cells) the chosen cell c is uniform among
//! the n cells, its target s uniform among its k_c empty Moore neighbours,
//! and the move is accepted with A(c -> s) = min(1, exp(-dE)) and the
//! connectivity veto V(c, s) (M7). So c -> s happens at rate
//! p_roll(n) (1/n) (1/k_c) A(c -> s) V(c, s). A cell's weight is the sum over
//! its targets of that rate without V:
//!
//!   w_c = p_roll(n)/n * (1/k_c) sum_s A(c -> s)   ([`Physics::roll_weight`])
//!
//! and the engine picks a cell with probability w_c / sum, then its target
//! with probability A(c -> s) / sum_s A. The veto is non-local: a move the
//! ring test of M7 proves connected carries its true weight, an undecided
//! one its weight as an upper bound, and the veto is decided when the move
//! is picked; a vetoed pick changes nothing. This is thinning of a Poisson
//! process: the moves picked at rate w are kept with probability V (0 or 1,
//! a function of the current state), so the kept ones happen at rate w V,
//! exactly; the waiting time is drawn with the total including the vetoed
//! moves' weights, and a vetoed pick only spends that time.
//!
//! **What a weight reads.** w_c reads the occupancy of c's 8 neighbours and
//! the energy field (`model::energy`) at c and at its empty neighbours; the
//! field at x changes when a cell arrives or leaves within the kernel's reach
//! of x (3 for `rings`, 2 for `shells`). So when a cell leaves or reaches a
//! site, the weights of the cells within reach + 1 of it may change, and only
//! those (any cluster): [`RollWeights::update_pair`] recomputes them in the
//! window of a roll (only those that the roll may change, by its direction
//! and their empty neighbours: `Affected`),
//! [`RollWeights::update_translated`] in the bounding box of a translated
//! cluster, each cell once. A merge changes n, hence
//! p_roll(n)/n, for every cell of the merged cluster:
//! [`RollWeights::refile_cluster`] marks them and [`RollWeights::flush`]
//! recomputes each marked weight once (marks come in a list, sorted and
//! deduplicated, so there is no mark per cell).
//!
//! **Determinism.** A weight is a pure function of the state (the targets
//! are summed in direction order, the acceptances come from a table of
//! `rates::acceptance` at every possible energy difference), and the
//! [`SumTree`] recomputes its sums from their parts, so the weights and
//! every pick are the same whether the tree was kept up to date or rebuilt
//! from a checkpoint.
//!
//! **The ring of a cell** (its 8 neighbours' occupancy and keys, and the
//! acceptances of the moves to the empty ones) is read by `super::lanes`
//! in a few AVX2 instructions where the processor has them, one neighbour
//! at a time elsewhere, with the same bits either way.
//!
//! Costs: a weight is O(1) (8 neighbours, one table lookup per empty one);
//! touching a site scans (2 (reach + 1) + 1)^2 sites; a pick is O(log n0).

use super::super::SimRng;
use super::super::tree::SumTree;
use super::lanes::{self, Lanes};
use crate::model::clusters::{Clusters, NONE};
use crate::model::energy::{DIFF_REACH, DIFF_ZERO, EnergyField, KEY_STRIDES, key_of};
use crate::model::lattice::{DIRS, Lattice, NO_SITE};
use crate::model::params::Boundary;
use crate::model::params::Neighbourhood;
use crate::model::rates::acceptance;
use crate::model::rules::Physics;
use crate::model::state::{InvariantError, State};
use rand::RngExt;
use std::sync::{Arc, Mutex, OnceLock};

/// Which clusters roll rejection-free (their cells carry weights) and which
/// keep attempt-based rolling (M8 allows both; only the speed differs).
pub trait Rolling: Clone + Copy + std::fmt::Debug + Default + Send + Sync {
    /// Whether a cluster of `n` cells rolls rejection-free, once the policy
    /// is [settled](Rolling::settled).
    fn weighted<P: Physics>(physics: &P, n: usize) -> bool;

    /// Whether the engine draws its picks [`super::ahead::AHEAD`] events
    /// ahead, to prefetch what they read (`super::ahead`: the same law,
    /// other trajectories). [`Attempts`] does not: it keeps the random
    /// numbers of the engine before M8.1, which golden files pin.
    const DRAWS_AHEAD: bool = true;

    /// Whether [`Rolling::weighted`] applies yet, when `mobile` of the
    /// `cells` cells are in clusters that can translate; before, every
    /// cluster rolls by attempts. `mobile` never grows (clusters only grow,
    /// by merges, and never split), so a condition that holds for every
    /// smaller `mobile` once it holds keeps holding: the engine settles
    /// once, at a merge, and whether it has is a function of the state.
    fn settled(mobile: usize, cells: usize) -> bool {
        let _ = (mobile, cells);
        true
    }
}

/// Every cluster rolls by attempts, as the event-driven engine did before
/// M8.1 (`--engine kmc-attempts`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Attempts;

impl Rolling for Attempts {
    const DRAWS_AHEAD: bool = false;

    #[inline]
    fn weighted<P: Physics>(_: &P, _: usize) -> bool {
        false
    }
}

/// Clusters that cannot translate (n >= n_c) and can roll roll
/// rejection-free; translating clusters keep attempt-based rolling, so a
/// translation, which moves every cell of a cluster, costs no weights of its
/// own (chosen by measurement: see the README's benchmarks).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Immobile;

impl Rolling for Immobile {
    #[inline]
    fn weighted<P: Physics>(physics: &P, n: usize) -> bool {
        physics.p_move(n) == 0.0 && physics.p_roll(n) > 0.0
    }
}

/// The fraction of the cells in clusters that can translate at or below
/// which [`Settling`] settles, as numerator and denominator.
pub const SETTLED_MOBILE: (usize, usize) = (1, 4);

/// [`Immobile`] once at most [`SETTLED_MOBILE`] of the cells are in
/// clusters that can translate; before, every cluster rolls by attempts
/// (the default). While most cells still translate, the few immobile
/// clusters' weights would be recomputed at every translation near them
/// and at every merge into them, for few rolls; attempts are cheaper then
/// (chosen by measurement: see the README's benchmarks).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Settling;

impl Rolling for Settling {
    #[inline]
    fn weighted<P: Physics>(physics: &P, n: usize) -> bool {
        Immobile::weighted(physics, n)
    }

    fn settled(mobile: usize, cells: usize) -> bool {
        let (num, den) = SETTLED_MOBILE;
        mobile * den <= cells * num
    }
}

/// Every cluster that can roll rolls rejection-free, translating ones too
/// (their translations then fire from a channel of their own).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AllRolling;

impl Rolling for AllRolling {
    #[inline]
    fn weighted<P: Physics>(physics: &P, n: usize) -> bool {
        physics.p_roll(n) > 0.0
    }
}

/// min(1, exp(-dE)) at every energy difference a roll can have: dE depends
/// on the state only through the integers d_k of
/// [`EnergyField::roll_diff`], each within the size of its class. The table
/// is indexed by the key of d + [`DIFF_REACH`] in the field's mixed radix
/// ([`KEY_STRIDES`]): d_k runs one past its class size on either side, so
/// the key of the cell's site minus the key of any neighbour plus the key of
/// the cell's own contribution is an index, and a weight reads it from the
/// two sites' keys and the direction without unpacking counts. One more
/// entry at the end, +0.0, is what the vector path reads for an occupied
/// neighbour.
#[derive(Clone, Debug)]
struct AcceptanceTable {
    /// Index of d = 0.
    zero: i32,
    values: Vec<f64>,
}

impl AcceptanceTable {
    fn new(energy: &EnergyField) -> AcceptanceTable {
        let [r0, r1, r2] = DIFF_REACH;
        let zero = DIFF_ZERO;
        let mut values = Vec::with_capacity((2 * r0 as usize + 1) * KEY_STRIDES[0] as usize);
        for d0 in -r0..=r0 {
            for d1 in -r1..=r1 {
                for d2 in -r2..=r2 {
                    values.push(acceptance(energy.de_of([d0, d1, d2])));
                }
            }
        }
        // The entry the vector path's occupied lanes read (`super::lanes`).
        values.push(0.0);
        AcceptanceTable { zero, values }
    }

    /// The table of `energy`'s weights and neighbourhood, built once per
    /// process and shared (a pure function of them, so every engine with
    /// the same parameters gets the same numbers; building one costs ~30 000
    /// exponentials).
    fn shared(energy: &EnergyField) -> Arc<AcceptanceTable> {
        type Cache = Mutex<Vec<(([u64; 3], Neighbourhood), Arc<AcceptanceTable>)>>;
        static CACHE: OnceLock<Cache> = OnceLock::new();
        let key = (energy.eps().map(f64::to_bits), energy.neighbourhood());
        let cache = CACHE.get_or_init(|| Mutex::new(Vec::new()));
        let mut cache = cache.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, table)) = cache.iter().find(|(k, _)| *k == key) {
            return Arc::clone(table);
        }
        let table = Arc::new(AcceptanceTable::new(energy));
        // A long-lived process with ever new weights keeps a bounded cache.
        if cache.len() >= 64 {
            cache.remove(0);
        }
        cache.push((key, Arc::clone(&table)));
        table
    }

    /// The acceptance of d = cell - target + own, given their keys.
    #[inline]
    fn get(&self, cell: i32, target: i32, own: i32) -> f64 {
        self.values[(self.zero + cell - target + own) as usize]
    }
}

/// One bit per site, in tiles of 8 x 8 sites, one 64-bit word per tile
/// (bit 8 r + c for row r and column c of the tile; the last tiles of a row
/// or column are partial when L is not a multiple of 8). A window of the
/// weights' reach is covered by at most 3 x 3 tiles, so a window with no
/// marked site, the common case of a translation far from every
/// rejection-free cluster, costs a few word loads.
#[derive(Clone, Debug)]
struct TileBits {
    /// The lattice's geometry (a few bytes: its site arithmetic).
    lattice: Lattice,
    side: usize,
    tiles_per_row: usize,
    words: Vec<u64>,
}

impl TileBits {
    fn new(lattice: &Lattice) -> TileBits {
        let side = lattice.side();
        let tiles_per_row = side.div_ceil(8);
        TileBits {
            lattice: lattice.clone(),
            side,
            tiles_per_row,
            words: vec![0; tiles_per_row * tiles_per_row],
        }
    }

    #[inline]
    fn index(&self, s: u32) -> (usize, u64) {
        let (x, y) = self.lattice.xy(s);
        let (x, y) = (x as usize, y as usize);
        (
            (y / 8) * self.tiles_per_row + x / 8,
            1 << ((y % 8) * 8 + x % 8),
        )
    }

    #[inline]
    fn set(&mut self, s: u32, on: bool) {
        let (w, bit) = self.index(s);
        if on {
            self.words[w] |= bit;
        } else {
            self.words[w] &= !bit;
        }
    }

    #[inline]
    fn get(&self, s: u32) -> bool {
        let (w, bit) = self.index(s);
        self.words[w] & bit != 0
    }

    /// The ranges of `0..side` that the unwrapped coordinates `lo..=hi`
    /// cover: wrapped on the torus (two ranges across the seam, the whole
    /// side when the window is as wide), clipped by walls.
    fn ranges(&self, lo: i32, hi: i32, periodic: bool) -> [(usize, usize); 2] {
        let l = self.side as i32;
        let none = (1, 0);
        if hi - lo + 1 >= l {
            return [(0, self.side - 1), none];
        }
        if !periodic {
            let (lo, hi) = (lo.max(0), hi.min(l - 1));
            return if lo > hi {
                [none, none]
            } else {
                [(lo as usize, hi as usize), none]
            };
        }
        // A window narrower than the lattice that holds a site of it lies
        // within (-l, 2l): one step of wrapping suffices (no division).
        let wrap = |v: i32| {
            let w = if v < 0 {
                v + l
            } else if v >= l {
                v - l
            } else {
                v
            };
            debug_assert!((0..l).contains(&w), "window bound {v} on a side of {l}");
            w
        };
        let (lo, hi) = (wrap(lo) as usize, wrap(hi) as usize);
        if lo <= hi {
            [(lo, hi), none]
        } else {
            [(lo, self.side - 1), (0, hi)]
        }
    }

    /// Calls `f(site, x, y)` for every marked site in the window of
    /// unwrapped columns `x_lo..=x_hi` and rows `y_lo..=y_hi`, each site
    /// once, with its (wrapped) coordinates.
    #[inline(always)]
    fn for_each_in(
        &self,
        [x_lo, x_hi, y_lo, y_hi]: [i32; 4],
        periodic: bool,
        mut f: impl FnMut(u32, i32, i32),
    ) {
        let xs = self.ranges(x_lo, x_hi, periodic);
        let ys = self.ranges(y_lo, y_hi, periodic);
        for &(y0, y1) in &ys {
            for &(x0, x1) in &xs {
                if y0 <= y1 && x0 <= x1 {
                    self.for_each_in_range([x0, x1, y0, y1], &mut f);
                }
            }
        }
    }

    /// [`TileBits::for_each_in_range`] of a window at most 16 sites wide
    /// and high, calling `f(site, index)` with the site's index in the
    /// window, 16 (row) + column from its low corner, instead of its
    /// coordinates: per site a few additions, no multiplication.
    #[inline(always)]
    fn for_each_in_window(&self, [x0, x1, y0, y1]: [usize; 4], mut f: impl FnMut(u32, usize)) {
        debug_assert!(x0 <= x1 && x1 < self.side && y0 <= y1 && y1 < self.side);
        debug_assert!(x1 - x0 < 16 && y1 - y0 < 16);
        // Row r of a tile starts r L sites after its first.
        let rows: [usize; 8] = std::array::from_fn(|r| r * self.side);
        let corner = 16 * y0 + x0;
        self.tiles_in([x0, x1, y0, y1], |ty, tx, mut bits| {
            // The tile's first site, and its index in the window (the tile
            // may start before the window: wrapping arithmetic, the sites'
            // own indices lie in 0..256).
            let first = ty * 8 * self.side + tx * 8;
            let first_index = (16 * ty * 8 + tx * 8).wrapping_sub(corner);
            while bits != 0 {
                let b = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                // Bit b is row b / 8, column b % 8: 16 (b / 8) + b % 8 =
                // b + 8 (b / 8) in the window.
                let (r, c) = (b / 8, b % 8);
                f(
                    (first + rows[r] + c) as u32,
                    first_index.wrapping_add(b + (b & 56)),
                );
            }
        });
    }

    /// Calls `f(ty, tx, bits)` for each tile of a window that lies on the
    /// lattice, in rows of tiles, with the tile's bits inside the window.
    #[inline(always)]
    fn tiles_in(&self, [x0, x1, y0, y1]: [usize; 4], mut f: impl FnMut(usize, usize, u64)) {
        for ty in y0 / 8..=y1 / 8 {
            // Rows of this tile inside y0..=y1, as a mask of whole bytes.
            let r0 = y0.max(ty * 8) - ty * 8;
            let r1 = y1.min(ty * 8 + 7) - ty * 8;
            let rows = (u64::MAX << (8 * r0)) & (u64::MAX >> (8 * (7 - r1)));
            for tx in x0 / 8..=x1 / 8 {
                let c0 = x0.max(tx * 8) - tx * 8;
                let c1 = x1.min(tx * 8 + 7) - tx * 8;
                let columns = ((0xFFu64 << c0) & (0xFFu64 >> (7 - c1))) * 0x0101_0101_0101_0101;
                f(
                    ty,
                    tx,
                    self.words[ty * self.tiles_per_row + tx] & rows & columns,
                );
            }
        }
    }

    /// [`TileBits::for_each_in`] of a window that lies on the lattice
    /// (`x_lo..=x_hi` and `y_lo..=y_hi` within `0..side`, nothing to wrap or
    /// clip), such as one that `Lanes::fits_window` accepted.
    #[inline(always)]
    fn for_each_in_range(&self, [x0, x1, y0, y1]: [usize; 4], mut f: impl FnMut(u32, i32, i32)) {
        debug_assert!(x0 <= x1 && x1 < self.side && y0 <= y1 && y1 < self.side);
        self.tiles_in([x0, x1, y0, y1], |ty, tx, mut bits| {
            while bits != 0 {
                let b = bits.trailing_zeros() as usize;
                let (y, x) = (ty * 8 + b / 8, tx * 8 + b % 8);
                f((y * self.side + x) as u32, x as i32, y as i32);
                bits &= bits - 1;
            }
        });
    }
}

/// A site of a window and its cell's ring ([`RollWeights::ring`]): the
/// acceptances of the moves in direction order (+0.0 for occupied
/// neighbours) and the mask of the empty neighbours.
#[derive(Clone, Copy, Debug, Default)]
struct Ring {
    acceptances: [f64; 8],
    empty: u8,
    site: u32,
}

/// The weight of a cell of a rejection-free cluster whose factor
/// p_roll(n)/n is `factor`, from its ring ([`RollWeights::ring`]): `factor`
/// times [`Physics::roll_weight`] of its empty neighbours and the sum of all
/// eight lanes in direction order, which is the sum over the empty ones bit
/// for bit (`super::lanes`). Without an empty neighbour every lane is +0.0,
/// so the sum is +0.0 and so is the weight (1/k is 0 at k = 0).
#[inline(always)]
fn ring_weight<P: Physics>(physics: &P, factor: f64, empty: u8, acceptances: &[f64; 8]) -> f64 {
    factor * physics.roll_weight(empty.count_ones() as usize, lanes::sum(acceptances))
}

/// A rolling move picked by [`RollWeights::pick`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Picked {
    /// The cell.
    pub cell: u32,
    /// Its target, the neighbour of its site in direction `dir`.
    pub target: u32,
    /// An index into [`DIRS`].
    pub dir: usize,
    /// Which of the cell's eight neighbours hold a cell (bit d for
    /// direction d), when all eight are sites of the lattice.
    pub occupied: Option<u8>,
}

/// The most rings [`RollWeights::update_window`] reads ahead of their
/// weights (a roll's window has at most 100 sites; a ring is 72 bytes).
const RING_WINDOW: usize = 256;

/// For each Moore direction of a roll, which cells of its window the roll
/// may change the weight of. A weight reads the key of its cell's site,
/// the occupancy of the cell's eight neighbours and the keys of the empty
/// ones, and its cluster's factor p_roll(n)/n. A roll from a to b changes
/// the occupancy of a and b and the key of exactly the sites x whose class
/// from a differs from their class from b (the moving cell's contribution
/// leaves the one and joins the other; `model::energy`): call them K. So
/// the weight of a cell at x can change only when x is next to a or b, or
/// x is in K and has an empty neighbour, or an empty neighbour of x is in
/// K; a factor changes only by a merge, whose cells `refile_cluster` marks
/// for `flush`. A cell in K without an empty neighbour, and not next to a
/// or b, had none before the roll either (its neighbours' occupancy did
/// not change): its weight is +0.0 before and after. Every other weight of
/// the window is the tree's already, bit for bit, and is not recomputed:
/// about a third of a window's cells in a compaction run (32% at beta =
/// 0.05; 27% when the cells in K were kept without an empty neighbour
/// too). (For both
/// kernels a site next to a or b is in K or has a, empty and in K, as a
/// neighbour; the masks name it anyway, so that the argument needs no look
/// at the kernels.)
#[derive(Clone, Debug)]
struct Affected {
    /// For each direction d, an entry per site of the window from its low
    /// corner, at 16 (row) + column: [`Affected::NEAR`] when the site is
    /// next to a or b, bit e when its neighbour in direction e is in K, and
    /// every one of the eight bits when the site itself is in K (so that a
    /// cell is kept when `mask & (NEAR | empty)` is not 0: one test for all
    /// three cases). A power-of-two row, so that an index is a shift and two
    /// additions, and every index masked to 8 bits lies in the table.
    masks: [[u16; 256]; 8],
}

impl Affected {
    /// The bit of a site next to a or b, whose weight may change whatever
    /// its neighbours.
    const NEAR: u32 = 1 << 8;

    /// The bits of a site in K, whose weight may change when it has an
    /// empty neighbour (any of them).
    const IN_K: u16 = 0xFF;

    /// The masks of rolls under `neighbourhood`, in windows of `radius`
    /// (reach + 1) around both sites; `None` for a window wider than a row
    /// of the masks.
    fn new(neighbourhood: Neighbourhood, radius: i32) -> Option<Affected> {
        if 2 * radius + 2 > 16 {
            return None;
        }
        let class = |dx: i32, dy: i32| crate::model::energy::class_of(neighbourhood, dx, dy);
        let mut masks = [[0; 256]; 8];
        for (masks, (dx, dy)) in masks.iter_mut().zip(DIRS) {
            // From a = (0, 0) to b = (dx, dy): K, and a site next to either.
            let in_k = |x: i32, y: i32| class(x, y) != class(x - dx, y - dy);
            let near = |x: i32, y: i32| {
                (x.abs() <= 1 && y.abs() <= 1) || ((x - dx).abs() <= 1 && (y - dy).abs() <= 1)
            };
            let (x_lo, y_lo) = (dx.min(0) - radius, dy.min(0) - radius);
            for (i, mask) in masks.iter_mut().enumerate() {
                let (x, y) = (x_lo + (i % 16) as i32, y_lo + (i / 16) as i32);
                if near(x, y) {
                    *mask = Self::NEAR as u16;
                }
                if in_k(x, y) {
                    *mask |= Self::IN_K;
                }
                for (e, (ex, ey)) in DIRS.iter().enumerate() {
                    if in_k(x + ex, y + ey) {
                        *mask |= 1 << e;
                    }
                }
            }
        }
        Some(Affected { masks })
    }
}

/// Up to this many changed weights are written leaf by leaf (each with its
/// own path to the root); larger batches (merges) share their ancestors.
const SMALL_BATCH: usize = 64;

/// The per-cell weights of rejection-free rolling (see the module docs).
#[derive(Clone, Debug)]
pub struct RollWeights {
    /// Leaf c: the weight w_c of cell c (0 for cells of clusters that roll
    /// by attempts).
    tree: SumTree,
    /// Shared by clones (an engine copied from a prototype).
    table: Arc<AcceptanceTable>,
    /// For each Moore direction, the table key of the moving cell's own
    /// contribution to the field at that neighbour (1 in its class).
    own: [i32; 8],
    /// How far from a changed site weights may change: reach + 1.
    radius: i32,
    /// The sites of the cells of rejection-free clusters.
    sites: TileBits,
    /// Marked cells, some more than once ([`Self::flush`] sorts them and
    /// drops repeats: no per-cell mark).
    dirty: Vec<u32>,
    batch: Vec<(usize, f64)>,
    /// Scratch of [`Self::update_window`]: the window's marked sites with
    /// their rings ([`RING_WINDOW`] entries).
    rings: Vec<Ring>,
    /// The vector path for a cell's ring, when the processor has it
    /// ([`Lanes`]: same bits as the path one neighbour at a time).
    lanes: Option<Lanes>,
    /// Which cells of a roll's window the roll may change the weight of
    /// (`None`: every cell of the window is recomputed).
    affected: Option<Arc<Affected>>,
    /// Whether the policy is settled ([`Rolling::settled`]): before, no
    /// cluster rolls rejection-free and every weight is 0.
    settled: bool,
    /// The last cluster whose factor the window pass asked for, and that
    /// factor ([`RollWeights::factor_of`]), kept from window to window:
    /// the windows of a compaction run are mostly one cluster's. A factor
    /// changes only when its cluster's size or mode does, which
    /// [`RollWeights::refile_cluster`] and [`RollWeights::settle`] are told
    /// of (they forget it). Not state: a restored engine starts without it
    /// and computes the same factors.
    window_factor: (u32, f64),
    /// [`RollWeights::factor`] of the sizes below [`FACTOR_SIZES`], once
    /// settled (empty before): a factor computed afresh is a chain of
    /// tests that the processor mispredicts, the windows of consecutive
    /// events being mostly of different clusters. Not state: a restored
    /// engine builds it again.
    factors: Vec<f64>,
}

/// The sizes whose factor [`RollWeights`] keeps in a table (32 KiB);
/// larger clusters' factors are computed when asked for.
const FACTOR_SIZES: usize = 4096;

impl RollWeights {
    /// The weights of every cell of `state` under `R`, `settled` or not.
    pub fn build<P: Physics, R: Rolling>(state: &State, physics: &P, settled: bool) -> RollWeights {
        let energy = &state.energy;
        let table = AcceptanceTable::shared(energy);
        let table_len = table.values.len();
        let zero = table.zero;
        let own = DIRS.map(|(dx, dy)| {
            let mut o = [0; 3];
            if let Some(k) = crate::model::energy::class_of(state.params.neighbourhood, dx, dy) {
                o[k] = 1;
            }
            i32::from(key_of(o))
        });
        // Unsettled, every weight is 0.
        let mut w = RollWeights {
            tree: SumTree::new(state.clusters.cells()),
            table,
            own,
            radius: energy.reach() + 1,
            sites: TileBits::new(&state.lattice),
            dirty: Vec::new(),
            batch: Vec::new(),
            rings: Vec::new(),
            lanes: Lanes::detect(&state.lattice, own, zero, table_len),
            affected: Affected::new(state.params.neighbourhood, energy.reach() + 1).map(Arc::new),
            settled: false,
            window_factor: (NONE, 0.0),
            factors: Vec::new(),
        };
        if settled {
            w.settle::<P, R>(state, physics);
        }
        w
    }

    /// Settles the policy ([`Rolling::settled`]): every weight from scratch
    /// and the sites of the rejection-free cells marked. The old tree (all
    /// zeros) is freed before the new one is built, so settling a large
    /// lattice does not hold two.
    pub fn settle<P: Physics, R: Rolling>(&mut self, state: &State, physics: &P) {
        debug_assert!(!self.settled, "the policy settles once");
        self.settled = true;
        self.window_factor = (NONE, 0.0);
        let sizes = FACTOR_SIZES.min(state.clusters.cells() + 1);
        self.factors = (0..sizes)
            .map(|n| self.factor::<P, R>(physics, n).unwrap_or(0.0))
            .collect();
        self.tree = SumTree::new(0);
        self.dirty.clear();
        let tree = SumTree::from_fn(state.clusters.cells(), |c| {
            let weight = self.weight::<P, R>(state, physics, c as u32);
            debug_assert!(weight.is_finite() && weight >= 0.0);
            weight
        });
        self.tree = tree;
        for &id in state.clusters.alive() {
            if self.weighted::<P, R>(physics, state.clusters.size(id)) {
                for &c in state.clusters.members(id) {
                    self.sites.set(state.clusters.site_of(c), true);
                }
            }
        }
    }

    /// Whether the policy is settled ([`Rolling::settled`]).
    #[inline]
    pub fn settled(&self) -> bool {
        self.settled
    }

    /// Whether a cluster of `n` cells rolls rejection-free now.
    #[inline]
    pub fn weighted<P: Physics, R: Rolling>(&self, physics: &P, n: usize) -> bool {
        self.settled && R::weighted(physics, n)
    }

    /// p_roll(n)/n for a cluster of `n` cells that rolls rejection-free
    /// now, `None` for one that rolls by attempts.
    #[inline]
    fn factor<P: Physics, R: Rolling>(&self, physics: &P, n: usize) -> Option<f64> {
        self.weighted::<P, R>(physics, n)
            .then(|| physics.p_roll(n) / n as f64)
    }

    /// [`Self::factor`] of cluster `id`, 0 for a cluster that rolls by
    /// attempts (a rejection-free one's is positive), kept in `last` (the
    /// cluster and factor of the previous call; start from `(NONE, 0.0)`)
    /// for the next: the window pass and `flush` ask cell by cell, and
    /// neighbouring cells often share a cluster.
    #[inline(always)]
    fn factor_of<P: Physics, R: Rolling>(
        &self,
        physics: &P,
        clusters: &Clusters,
        id: u32,
        last: &mut (u32, f64),
    ) -> f64 {
        if last.0 != id {
            let n = clusters.size(id);
            let f = match self.factors.get(n) {
                Some(&f) => f,
                None => self.factor::<P, R>(physics, n).unwrap_or(0.0),
            };
            *last = (id, f);
        }
        last.1
    }

    /// Sum of all weights.
    #[inline]
    pub fn total(&self) -> f64 {
        self.tree.total()
    }

    /// The weight of cell `c`, from scratch.
    fn weight<P: Physics, R: Rolling>(&self, state: &State, physics: &P, c: u32) -> f64 {
        let clusters = &state.clusters;
        let n = clusters.size(clusters.cluster_of(c));
        match self.factor::<P, R>(physics, n) {
            Some(f) => self.site_weight(state, physics, f, clusters.site_of(c)),
            None => 0.0,
        }
    }

    /// The weight of the cell at site `a`, of a rejection-free cluster whose
    /// factor p_roll(n)/n is `factor`.
    #[inline]
    fn site_weight<P: Physics>(&self, state: &State, physics: &P, factor: f64, a: u32) -> f64 {
        let (x, y) = state.lattice.xy(a);
        self.site_weight_xy(state, physics, factor, a, x, y)
    }

    /// [`Self::site_weight`] of site `a` at coordinates (`x`, `y`).
    #[inline(always)]
    fn site_weight_xy<P: Physics>(
        &self,
        state: &State,
        physics: &P,
        factor: f64,
        a: u32,
        x: i32,
        y: i32,
    ) -> f64 {
        let mut acceptances = [0.0; 8];
        let empty = self.ring(state, a, x, y, &mut acceptances);
        ring_weight(physics, factor, empty, &acceptances)
    }

    /// The ring of the cell at site `a` = (`x`, `y`): the acceptance of its
    /// move to each Moore neighbour in [`DIRS`] order into `out` (+0.0 for
    /// an occupied neighbour or a wall), the mask of the empty neighbours
    /// returned (bit d for direction d). By the vector path where it takes
    /// the site, else one neighbour at a time, with the same bits.
    ///
    /// Every lane is read, with no exit for a cell without an empty
    /// neighbour: its lanes all hold +0.0 and its weight comes out +0.0
    /// ([`ring_weight`]), and a cell of a compact cluster is interior about
    /// as often as not, a branch the processor would often mispredict in
    /// the window pass.
    #[inline(always)]
    fn ring(&self, state: &State, a: u32, x: i32, y: i32, out: &mut [f64; 8]) -> u8 {
        let table = &self.table.values;
        match self.lanes.as_ref() {
            Some(lanes) => lanes.ring_into(state, table, a, x, y, out),
            None => None,
        }
        .unwrap_or_else(|| self.ring_scalar(state, a, x, y, out))
    }

    /// [`Self::ring`] one neighbour at a time.
    #[inline(never)]
    fn ring_scalar(&self, state: &State, a: u32, x: i32, y: i32, out: &mut [f64; 8]) -> u8 {
        let (cells, keys) = (state.clusters.site_cells(), state.energy.keys());
        let at_cell = i32::from(keys[a as usize]);
        let ring = state.lattice.moore_row_xy(a, x, y);
        let mut empty = 0;
        for (d, ((&s, &own), out)) in ring.iter().zip(&self.own).zip(out).enumerate() {
            *out = 0.0;
            if s != NO_SITE && cells[s as usize] == NONE {
                *out = self.table.get(at_cell, i32::from(keys[s as usize]), own);
                empty |= 1 << d;
            }
        }
        empty
    }

    /// The cell that [`RollWeights::pick`] would choose at `u` now (a hint
    /// for a pick a few events later: `super::ahead`).
    #[inline]
    pub fn hint(&self, u: f64) -> Option<u32> {
        self.tree.find(u).map(|c| c as u32)
    }

    /// Picks a rolling move at cumulative weight `u` (0 <= u < total): the
    /// cell by its weight, then its target by acceptance (one more draw).
    /// Returns the cell, its target and the direction to it (an index into
    /// [`DIRS`]), and which of the cell's neighbours hold a cell (bit d for
    /// direction d) when all eight are sites (off the edges of a walled
    /// lattice).
    pub fn pick(&self, state: &State, u: f64, rng: &mut SimRng) -> Option<Picked> {
        if self.lanes.is_some() {
            // SAFETY: a `Lanes` exists only where the processor has AVX2.
            unsafe { self.pick_avx2(state, u, rng) }
        } else {
            self.pick_in(state, u, rng)
        }
    }

    /// [`Self::pick`] compiled for AVX2, so that the vector ring is inlined
    /// into it; only called where the processor has it.
    #[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2,popcnt"))]
    unsafe fn pick_avx2(&self, state: &State, u: f64, rng: &mut SimRng) -> Option<Picked> {
        self.pick_in(state, u, rng)
    }

    /// The body of [`Self::pick`].
    #[inline(always)]
    fn pick_in(&self, state: &State, u: f64, rng: &mut SimRng) -> Option<Picked> {
        let c = self.tree.find(u)? as u32;
        let a = state.clusters.site_of(c);
        let (x, y) = state.lattice.xy(a);
        let mut acceptances = [0.0; 8];
        let empty = self.ring(state, a, x, y, &mut acceptances);
        // The running sums of the acceptances in direction order (the last
        // is `lanes::sum`, bit for bit): the target is the first direction
        // whose running sum exceeds v, the number of running sums at most
        // v, counted without a branch (which target it is, is a draw the
        // processor cannot predict). An occupied neighbour adds +0.0 and
        // is passed over. Rounding can leave v at or past the last sum:
        // the last target with a positive acceptance takes it.
        let mut running = [0.0; 8];
        let mut sum = 0.0;
        for (r, &acc) in running.iter_mut().zip(&acceptances) {
            sum += acc;
            *r = sum;
        }
        let v = rng.random::<f64>() * sum;
        let mut d = running.iter().map(|&r| usize::from(r <= v)).sum::<usize>();
        if d == 8 || acceptances[d] <= 0.0 {
            d = (0..8)
                .rev()
                .find(|&e| empty & (1 << e) != 0 && acceptances[e] > 0.0)?;
        }
        let target = state
            .lattice
            .neighbour_xy(a, x, y, d)
            .expect("an empty neighbour is a site of the lattice");
        // Every neighbour is a site on the torus and off the edges; then
        // the neighbours that are not empty hold cells.
        let all_sites =
            state.lattice.boundary() == Boundary::Periodic || state.lattice.interior_xy(x, y);
        Some(Picked {
            cell: c,
            target,
            dir: d,
            occupied: all_sites.then_some(!empty),
        })
    }

    /// The window of sites within reach + 1 of site `a` or of site `b`
    /// (neighbours or equal): its corners, unwrapped, as (x_lo, x_hi, y_lo,
    /// y_hi).
    fn window(&self, lattice: &Lattice, a: u32, b: u32) -> [i32; 4] {
        // Displacement of b from a, minimal image (|d| <= 1 across a
        // periodic seam too).
        let step = lattice.delta_xy(lattice.xy(a), lattice.xy(b));
        self.step_window(lattice, a, step)
    }

    /// [`Self::window`] of `a` and the site one step from it by `(dx, dy)`
    /// (each -1, 0 or 1).
    #[inline]
    fn step_window(&self, lattice: &Lattice, a: u32, (dx, dy): (i32, i32)) -> [i32; 4] {
        let r = self.radius;
        let (ax, ay) = lattice.xy(a);
        [
            ax + dx.min(0) - r,
            ax + dx.max(0) + r,
            ay + dy.min(0) - r,
            ay + dy.max(0) + r,
        ]
    }

    /// Recomputes now the weight of every cell of a rejection-free cluster
    /// within reach + 1 of site `a` or of its neighbour `b` in direction
    /// `dir` (an index into [`DIRS`]: a rolling move from `a` to `b`):
    /// [`RollWeights::touch`] and [`RollWeights::flush`] in one pass, since
    /// a window met once holds each cell once. On a lattice narrower than
    /// the window, which would meet cells twice, it marks them instead, for
    /// `flush`.
    pub fn update_pair<P: Physics, R: Rolling>(
        &mut self,
        state: &State,
        physics: &P,
        a: u32,
        dir: usize,
    ) {
        let window = self.step_window(&state.lattice, a, DIRS[dir]);
        self.update_window::<P, R>(state, physics, window, Some(dir));
    }

    /// Recomputes now the weight of every cell of a rejection-free cluster
    /// in the window of unwrapped columns `x_lo..=x_hi` and rows
    /// `y_lo..=y_hi`, each met once; on a lattice narrower than the window,
    /// which would meet cells twice, it marks them instead, for `flush`.
    /// `roll`: the direction of the roll whose window it is, if it is one
    /// (then only the cells whose weight it may change: [`Affected`]).
    fn update_window<P: Physics, R: Rolling>(
        &mut self,
        state: &State,
        physics: &P,
        window: [i32; 4],
        roll: Option<usize>,
    ) {
        if self.lanes.is_some() {
            // SAFETY: a `Lanes` exists only where the processor has AVX2.
            unsafe { self.update_window_avx2::<P, R>(state, physics, window, roll) }
        } else {
            self.update_window_in::<P, R>(state, physics, window, roll)
        }
    }

    /// [`Self::update_window`] compiled for AVX2, so that the whole pass is
    /// one body: the window's weights, the rings' table reads (the vector
    /// path of `super::lanes` is inlined into it) and the tree's updates.
    /// Compiled without AVX2, the vector ring was a call of its own, and so
    /// was each site's weight, a closure (11 % fewer instructions and about
    /// 5 % less time in a compaction run, measured); only called where the
    /// processor has it.
    #[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2,popcnt"))]
    unsafe fn update_window_avx2<P: Physics, R: Rolling>(
        &mut self,
        state: &State,
        physics: &P,
        window: [i32; 4],
        roll: Option<usize>,
    ) {
        self.update_window_in::<P, R>(state, physics, window, roll)
    }

    /// The body of [`Self::update_window`].
    #[inline(always)]
    fn update_window_in<P: Physics, R: Rolling>(
        &mut self,
        state: &State,
        physics: &P,
        window: [i32; 4],
        roll: Option<usize>,
    ) {
        let l = state.lattice.side() as i32;
        if window[1] - window[0] + 1 >= l || window[3] - window[2] + 1 >= l {
            self.touch_rect(state, window);
            return;
        }
        // Grown in `weigh`, never cleared (no fill per window).
        let mut changed = std::mem::take(&mut self.batch);
        let mut rings = std::mem::take(&mut self.rings);
        let mut last = self.window_factor;
        if rings.len() < RING_WINDOW {
            rings.resize(RING_WINDOW, Ring::default());
        }
        // In parts of at most `RING_WINDOW` sites (one for a roll's window;
        // the boxes of large translated clusters take several), each cell
        // in one of them.
        let [x_lo, x_hi, y_lo, y_hi] = window;
        let area = ((x_hi - x_lo + 1) * (y_hi - y_lo + 1)) as usize;
        let table = &self.table.values;
        // A roll's window off the edges (most events): the masks, and the
        // vector ring of each site with no test per site.
        let fitted_roll = roll.and_then(|dir| {
            let masks = &self.affected.as_ref()?.masks[dir];
            let lanes = self
                .lanes
                .filter(|lanes| lanes.fits_window(state, table, window))?;
            Some((lanes, masks))
        });
        let k = if let Some((lanes, masks)) = fitted_roll {
            let n = self.kept_sites(state, window, lanes, masks, &mut rings);
            self.weigh_kept::<P, R>(state, physics, lanes, &rings[..n], &mut changed, &mut last)
        } else if area <= RING_WINDOW {
            // One part, without the loop's set-up.
            let n = self.read_rings(state, window, &mut rings);
            self.weigh::<P, R>(state, physics, &rings[..n], &mut changed, 0, &mut last)
        } else {
            let columns = (x_hi - x_lo + 1).min(RING_WINDOW as i32);
            let rows = (RING_WINDOW as i32 / columns).max(1);
            let mut k = 0;
            for y0 in (y_lo..=y_hi).step_by(rows as usize) {
                for x0 in (x_lo..=x_hi).step_by(columns as usize) {
                    let part = [
                        x0,
                        (x0 + columns - 1).min(x_hi),
                        y0,
                        (y0 + rows - 1).min(y_hi),
                    ];
                    let n = self.read_rings(state, part, &mut rings);
                    k = self.weigh::<P, R>(state, physics, &rings[..n], &mut changed, k, &mut last);
                }
            }
            k
        };
        self.rings = rings;
        self.window_factor = last;
        // The top of the tree once for the window, not once per weight.
        for &(c, w) in &changed[..k] {
            self.tree.set_below_top(c, w);
        }
        if k > 0 {
            self.tree.close_top();
        }
        self.batch = changed;
    }

    /// The first pass of a roll's window off the edges in
    /// [`Self::update_window`]: the marked sites of the cells whose weight
    /// the roll may change (by `masks`, [`Affected`]), each kept or not by
    /// its mask of empty neighbours without a branch, into `rings` (site
    /// and mask of empty neighbours; not the acceptances, which
    /// [`Self::weigh_kept`] reads); returns how many.
    #[inline(always)]
    fn kept_sites(
        &self,
        state: &State,
        window: [i32; 4],
        lanes: Lanes,
        masks: &[u16; 256],
        rings: &mut [Ring],
    ) -> usize {
        // Off every edge the coordinates are unwrapped: the window's low
        // corner is the masks' origin. Every site of the window at most
        // once: one bounds check for all of them.
        let area = ((window[1] - window[0] + 1) * (window[3] - window[2] + 1)) as usize;
        let rings = &mut rings[..area];
        let mut n = 0;
        self.sites
            .for_each_in_window(window.map(|v| v as usize), |s, index| {
                // SAFETY: `s` is a site of the window `fits_window`
                // accepted.
                let empty = unsafe { lanes.empty_fitted(state, s) };
                let mask = masks[index & 255];
                debug_assert!(n < rings.len());
                // SAFETY: each of the window's `area` sites is met once,
                // and n counts some of those met before this one, so
                // n < area = rings.len().
                let ring = unsafe { rings.get_unchecked_mut(n) };
                ring.site = s;
                ring.empty = empty;
                n += usize::from(u32::from(mask) & (Affected::NEAR | u32::from(empty)) != 0);
            });
        n
    }

    /// The first pass of [`Self::update_window`] for any other window, over
    /// a part of it of at most `rings.len()` sites: the rings of all its
    /// marked sites into `rings`; returns how many. A part off every edge
    /// reads each ring by the vector path with no test per cell; any other
    /// part tests each cell ([`Self::ring`]).
    #[inline(always)]
    fn read_rings(&self, state: &State, part: [i32; 4], rings: &mut [Ring]) -> usize {
        let periodic = state.lattice.boundary() == Boundary::Periodic;
        let table = &self.table.values;
        let mut n = 0;
        match self
            .lanes
            .filter(|lanes| lanes.fits_window(state, table, part))
        {
            // A window off the edges lies on the lattice (its corners fit).
            Some(lanes) => self
                .sites
                .for_each_in_range(part.map(|v| v as usize), |s, _, _| {
                    let ring = &mut rings[n];
                    ring.site = s;
                    // SAFETY: `s` is a site of the window `fits_window`
                    // accepted, with this table.
                    ring.empty =
                        unsafe { lanes.ring_fitted(state, table, s, &mut ring.acceptances) };
                    n += 1;
                }),
            None => self.sites.for_each_in(part, periodic, |s, x, y| {
                let ring = &mut rings[n];
                ring.site = s;
                ring.empty = self.ring(state, s, x, y, &mut ring.acceptances);
                n += 1;
            }),
        }
        n
    }

    /// The second pass of [`Self::update_window`]: the weight of the cell
    /// at each of `rings` (of a rejection-free cluster, from its ring; 0 for
    /// others) into `changed` from entry `start` on, in order; returns
    /// `start` plus the number of them that differ from the tree's, which
    /// come first. `last`: the cache of [`Self::factor_of`].
    #[inline(always)]
    fn weigh<P: Physics, R: Rolling>(
        &self,
        state: &State,
        physics: &P,
        rings: &[Ring],
        changed: &mut Vec<(usize, f64)>,
        start: usize,
        last: &mut (u32, f64),
    ) -> usize {
        // Grown, never cleared: every entry read is written first.
        if changed.len() < start + rings.len() {
            changed.resize(start + rings.len(), (0, 0.0));
        }
        let clusters = &state.clusters;
        // Entries start.. of `changed`, one per ring at most: one bounds
        // check for all of them.
        let out = &mut changed[start..start + rings.len()];
        let mut k = 0;
        for ring in rings {
            self.weigh_site::<P, R>(
                physics,
                clusters,
                ring.site,
                ring.empty,
                &ring.acceptances,
                out,
                &mut k,
                last,
            );
        }
        start + k
    }

    /// The weight of the cell at `site` (of a rejection-free cluster, from
    /// its ring; 0 for others) into `out[*k]`, and `*k` one more when it
    /// differs from the tree's: one site of [`Self::weigh`] and
    /// [`Self::weigh_kept`].
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn weigh_site<P: Physics, R: Rolling>(
        &self,
        physics: &P,
        clusters: &Clusters,
        site: u32,
        empty: u8,
        acceptances: &[f64; 8],
        out: &mut [(usize, f64)],
        k: &mut usize,
        last: &mut (u32, f64),
    ) {
        let c = clusters.site_cells()[site as usize];
        // 0 for a cluster that rolls by attempts, whose weights are then
        // 0 * a finite non-negative number, +0.0, as they must be: no
        // branch.
        let f = self.factor_of::<P, R>(physics, clusters, clusters.cluster_of(c), last);
        let w = ring_weight(physics, f, empty, acceptances);
        // Written always, kept when it changed: no branch.
        debug_assert!(*k < out.len());
        // SAFETY: the callers' k counts some of their sites before this
        // one, one entry of `out` each, so k < out.len().
        unsafe { *out.get_unchecked_mut(*k) = (c as usize, w) };
        *k += usize::from(w.to_bits() != self.tree.get(c as usize).to_bits());
    }

    /// [`Self::weigh`] of the sites [`Self::kept_sites`] kept, reading each
    /// one's acceptances as it weighs it, into `changed` from its start;
    /// returns how many differ from the tree's. Each site's acceptances
    /// are summed where they are read, not stored in its ring for a pass
    /// of their own: that pass, and the 64 bytes per site written and read
    /// back, made the whole compaction run 10% slower (measured: 1.10x in
    /// cpu time, 21 pairs; which part of it the memory traffic was is not
    /// known).
    #[inline(always)]
    fn weigh_kept<P: Physics, R: Rolling>(
        &self,
        state: &State,
        physics: &P,
        lanes: Lanes,
        kept: &[Ring],
        changed: &mut Vec<(usize, f64)>,
        last: &mut (u32, f64),
    ) -> usize {
        // Grown, never cleared: every entry read is written first.
        if changed.len() < kept.len() {
            changed.resize(kept.len(), (0, 0.0));
        }
        let table = &self.table.values;
        let clusters = &state.clusters;
        // One entry per kept site at most: one bounds check for all.
        let out = &mut changed[..kept.len()];
        let mut k = 0;
        for ring in kept {
            let mut acceptances = [0.0; 8];
            // SAFETY: a site of the window `fits_window` accepted with
            // this table (`kept_sites`).
            unsafe {
                lanes.acceptances_fitted(state, table, ring.site, ring.empty, &mut acceptances)
            };
            self.weigh_site::<P, R>(
                physics,
                clusters,
                ring.site,
                ring.empty,
                &acceptances,
                out,
                &mut k,
                last,
            );
        }
        k
    }

    /// Marks every cell of a rejection-free cluster within reach + 1 of site
    /// `a` or of site `b` (the sites a cell just left and reached, or `a ==
    /// b`), for [`RollWeights::flush`]. Those cells are found in the bitmap
    /// of their sites, a word per 64 sites of a row, so empty sites and
    /// cells of attempt-rolling clusters cost nothing.
    pub fn touch(&mut self, state: &State, a: u32, b: u32) {
        let window = self.window(&state.lattice, a, b);
        self.touch_rect(state, window);
    }

    /// Marks every cell of a rejection-free cluster in the window of
    /// unwrapped columns `x_lo..=x_hi` and rows `y_lo..=y_hi` (wrapped on
    /// the torus, clipped by walls).
    fn touch_rect(&mut self, state: &State, window: [i32; 4]) {
        let periodic = state.lattice.boundary() == Boundary::Periodic;
        let cells = state.clusters.site_cells();
        let (sites, dirty) = (&self.sites, &mut self.dirty);
        sites.for_each_in(window, periodic, |s, _, _| dirty.push(cells[s as usize]));
    }

    /// Recomputes the weight of every cell of a rejection-free cluster
    /// within reach + 1 of a site left or reached by the cells `moved` of a
    /// cluster just translated by one site (`from(site)` gives a cell's
    /// former site): at once in their bounding box, or by marks for `flush`
    /// when the cluster lies across a periodic seam. The common case, a
    /// small cluster far from every rejection-free one, is dismissed from
    /// the box's tile words.
    pub fn update_translated<P: Physics, R: Rolling>(
        &mut self,
        state: &State,
        physics: &P,
        moved: &[u32],
        from: impl Fn(u32) -> u32,
    ) {
        // No cells recorded: the engine had no rejection-free cluster when
        // the cluster moved (one may exist now, made by the move's merge,
        // and its weights are computed whole), so no weight can change.
        if moved.is_empty() {
            return;
        }
        let (lattice, clusters) = (&state.lattice, &state.clusters);
        let l = lattice.side() as i32;
        let (mut x0, mut x1, mut y0, mut y1) = (i32::MAX, i32::MIN, i32::MAX, i32::MIN);
        for &c in moved {
            let (x, y) = lattice.xy(clusters.site_of(c));
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        // The box of the new sites, grown by one for the old ones and by
        // reach + 1 for the weights they change, covers every window (and a
        // few sites more: recomputing a weight that did not change is
        // harmless). A cluster across a periodic seam has a box as wide as
        // the lattice: then the per-cell windows decide.
        let r = self.radius + 1;
        if 2 * (x1 - x0) < l && 2 * (y1 - y0) < l {
            self.update_window::<P, R>(state, physics, [x0 - r, x1 + r, y0 - r, y1 + r], None);
            return;
        }
        for &c in moved {
            let to = clusters.site_of(c);
            self.touch(state, from(to), to);
        }
    }

    /// Records that a cell of a rejection-free cluster left site `s`.
    #[inline]
    pub fn leave(&mut self, s: u32) {
        self.sites.set(s, false);
    }

    /// Records that a cell of a rejection-free cluster reached site `s`.
    #[inline]
    pub fn reach(&mut self, s: u32) {
        self.sites.set(s, true);
    }

    /// Records the sites of every cell of cluster `id`, which rolls
    /// rejection-free when `weighted`, and marks all of them (its size or
    /// mode changed).
    pub fn refile_cluster(&mut self, state: &State, id: u32, weighted: bool) {
        self.window_factor = (NONE, 0.0);
        for &c in state.clusters.members(id) {
            self.sites.set(state.clusters.site_of(c), weighted);
        }
        self.dirty.extend_from_slice(state.clusters.members(id));
    }

    /// Recomputes every marked weight and updates the tree.
    pub fn flush<P: Physics, R: Rolling>(&mut self, state: &State, physics: &P) {
        if self.dirty.is_empty() {
            return;
        }
        let mut batch = std::mem::take(&mut self.batch);
        batch.clear();
        // Each marked cell once (the tree is a function of the weights, so
        // the order of the updates does not matter).
        self.dirty.sort_unstable();
        self.dirty.dedup();
        let clusters = &state.clusters;
        let mut last = (NONE, 0.0);
        for i in 0..self.dirty.len() {
            let c = self.dirty[i];
            let f = self.factor_of::<P, R>(physics, clusters, clusters.cluster_of(c), &mut last);
            // No ring read for a cell of a cluster that rolls by attempts.
            let w = if f > 0.0 {
                self.site_weight(state, physics, f, clusters.site_of(c))
            } else {
                0.0
            };
            if w.to_bits() != self.tree.get(c as usize).to_bits() {
                batch.push((c as usize, w));
            }
        }
        if batch.len() <= SMALL_BATCH {
            for &(i, w) in &batch {
                self.tree.set(i, w);
            }
            batch.clear();
        } else {
            self.tree.set_many(batch.drain(..));
        }
        self.batch = batch;
        self.dirty.clear();
    }

    /// Every weight against a recomputation from scratch, bit for bit, and
    /// the tree's sums.
    pub fn check<P: Physics, R: Rolling>(
        &self,
        state: &State,
        physics: &P,
    ) -> Result<(), InvariantError> {
        for c in 0..state.clusters.cells() as u32 {
            let fresh = self.weight::<P, R>(state, physics, c);
            let kept = self.tree.get(c as usize);
            if fresh.to_bits() != kept.to_bits() {
                return Err(InvariantError(format!(
                    "rolling weight of cell {c} is {kept}, recomputed {fresh}"
                )));
            }
        }
        let c = &state.clusters;
        for s in 0..state.lattice.sites() as u32 {
            let want = c
                .cell_at(s)
                .is_some_and(|cell| self.weighted::<P, R>(physics, c.size(c.cluster_of(cell))));
            if self.sites.get(s) != want {
                return Err(InvariantError(format!(
                    "site {s} is {}marked as a rejection-free cell's site",
                    if want { "not " } else { "" }
                )));
            }
        }
        if let Some(node) = self.tree.first_stale_node() {
            return Err(InvariantError(format!(
                "sum tree node {node} differs from the sum of its children or block"
            )));
        }
        if !self.dirty.is_empty() {
            return Err(InvariantError(format!(
                "{} marked weights not recomputed",
                self.dirty.len()
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
impl RollWeights {
    /// The same weights read one neighbour at a time (no vector path).
    pub(super) fn without_lanes(mut self) -> RollWeights {
        self.lanes = None;
        self
    }

    /// Whether the vector path is in use.
    pub(super) fn has_lanes(&self) -> bool {
        self.lanes.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{CriticalSize, Params};
    use crate::model::rules::Model;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Random states over both boundaries and neighbourhoods, several sides
    /// (down to lattices with one interior site or none) and densities, and
    /// bindings with zero and negative entries.
    fn for_each_state(mut f: impl FnMut(&State)) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(29);
        for boundary in [Boundary::Periodic, Boundary::Walls] {
            for neighbourhood in [Neighbourhood::Rings, Neighbourhood::Shells] {
                for eps in [[3.0, 2.0, 1.0], [0.0, 1.5, -0.7], [-1.0, 0.0, 2.0]] {
                    for l in [3, 4, 6, 11] {
                        for density in [0.3, 0.6] {
                            let lattice = Lattice::new(l, boundary);
                            let sites: Vec<u32> = (0..(l * l) as u32)
                                .filter(|_| rng.random_bool(density))
                                .collect();
                            let params = Params {
                                l,
                                n0: sites.len(),
                                eps,
                                neighbourhood,
                                boundary,
                                n_c: CriticalSize::Infinite,
                                ..Params::default()
                            };
                            f(&State::from_sites(params, lattice, &sites));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_vector_ring_is_the_ring_read_one_neighbour_at_a_time() {
        let mut compared = 0;
        for_each_state(|state| {
            let physics = Model::new(&state.params);
            let w = RollWeights::build::<Model, AllRolling>(state, &physics, true);
            let (cells, keys) = (state.clusters.site_cells(), state.energy.keys());
            for a in 0..state.lattice.sites() as u32 {
                let (x, y) = state.lattice.xy(a);
                let mut acc = [0.0; 8];
                let Some(mask) = w
                    .lanes
                    .and_then(|lanes| lanes.ring_into(state, &w.table.values, a, x, y, &mut acc))
                else {
                    continue;
                };
                compared += 1;
                let ring = state.lattice.moore_row(a);
                for (d, &s) in ring.iter().enumerate() {
                    let empty = s != NO_SITE && cells[s as usize] == NONE;
                    assert_eq!(mask & (1 << d) != 0, empty, "site {a} direction {d}");
                    let want = if empty {
                        w.table.get(
                            i32::from(keys[a as usize]),
                            i32::from(keys[s as usize]),
                            w.own[d],
                        )
                    } else {
                        0.0
                    };
                    assert_eq!(acc[d].to_bits(), want.to_bits(), "site {a} direction {d}");
                }
                let mut one_at_a_time = [f64::NAN; 8];
                assert_eq!(w.ring_scalar(state, a, x, y, &mut one_at_a_time), mask);
                assert_eq!(one_at_a_time.map(f64::to_bits), acc.map(f64::to_bits));
                // The sum of all eight lanes is the sum over the empty
                // neighbours in direction order.
                let sum = (0..8)
                    .filter(|d| mask & (1 << d) != 0)
                    .fold(0.0, |sum, d| sum + acc[d]);
                assert_eq!(lanes::sum(&acc).to_bits(), sum.to_bits(), "site {a}");
            }
        });
        // Without AVX2 there is nothing to compare; with it, every interior
        // site but the last of every lattice with one.
        if Lanes::available() {
            assert!(compared > 1000, "{compared} rings compared");
        }
    }

    /// The acceptance table itself (not a length worked out beside it)
    /// passes the bounds that `Lanes::new` checks, for both neighbourhoods:
    /// wherever the processor has AVX2 the weights get the vector path.
    #[test]
    fn the_acceptance_table_admits_the_vector_path() {
        for_each_state(|state| {
            let physics = Model::new(&state.params);
            let w = RollWeights::build::<Model, AllRolling>(state, &physics, true);
            assert_eq!(
                w.has_lanes(),
                Lanes::available(),
                "{:?}",
                state.params.neighbourhood
            );
            // The entry of occupied lanes: +0.0, all bits clear.
            assert_eq!(w.table.values.last().map(|v| v.to_bits()), Some(0));
        });
    }

    #[test]
    fn weights_and_picks_are_the_same_bits_with_and_without_the_vector_path() {
        for_each_state(|state| {
            let physics = Model::new(&state.params);
            let with = RollWeights::build::<Model, AllRolling>(state, &physics, true);
            let without = with.clone().without_lanes();
            for c in 0..state.clusters.cells() as u32 {
                let (a, b) = (
                    with.weight::<Model, AllRolling>(state, &physics, c),
                    without.weight::<Model, AllRolling>(state, &physics, c),
                );
                assert_eq!(a.to_bits(), b.to_bits(), "cell {c}: {a} against {b}");
            }
            let total = with.total();
            for i in 0..64 {
                let u = total * f64::from(i) / 64.0;
                let seed = 1000 + i as u64;
                let (mut r1, mut r2) = (SimRng::seed_from_u64(seed), SimRng::seed_from_u64(seed));
                assert_eq!(
                    with.pick(state, u, &mut r1),
                    without.pick(state, u, &mut r2)
                );
            }
        });
    }

    /// Rolls on `boundary` and `neighbourhood`, on a lattice wide enough
    /// for windows off the edges, each followed by the window pass of the
    /// engine (`leave`, `reach`, `update_pair`), and the weights checked
    /// against a recomputation after each; `corrupt` edits the masks of
    /// [`Affected`] first. Rolls that merge rebuild the weights (the engine
    /// recomputes a merged cluster whole, by `flush`). Returns the check's
    /// first failure, and the number of rolls checked.
    fn rolls_checked(
        neighbourhood: Neighbourhood,
        boundary: Boundary,
        corrupt: impl Fn(&mut Affected),
    ) -> (Result<(), InvariantError>, usize) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(31);
        let l = 24;
        let lattice = Lattice::new(l, boundary);
        let sites: Vec<u32> = (0..(l * l) as u32)
            .filter(|_| rng.random_bool(0.3))
            .collect();
        let params = Params {
            l,
            n0: sites.len(),
            eps: [3.0, 1.5, -0.7],
            neighbourhood,
            boundary,
            n_c: CriticalSize::Infinite,
            ..Params::default()
        };
        let mut state = State::from_sites(params, lattice, &sites);
        let physics = Model::new(&state.params);
        let build = |state: &State| {
            let mut w = RollWeights::build::<Model, AllRolling>(state, &physics, true);
            corrupt(Arc::make_mut(
                w.affected.as_mut().expect("masks for this reach"),
            ));
            w
        };
        let mut w = build(&state);
        let mut checked = 0;
        for _ in 0..2000 {
            let cell = rng.random_range(0..state.clusters.cells() as u32);
            let from = state.clusters.site_of(cell);
            let dir = rng.random_range(0..8);
            let Some(to) = state.lattice.neighbour(from, dir) else {
                continue;
            };
            if state.clusters.cell_at(to).is_some() {
                continue;
            }
            let id = state.clusters.cluster_of(cell);
            // Only clusters that roll (a roll of one that cannot is no
            // event of the model).
            if !w.weighted::<Model, AllRolling>(&physics, state.clusters.size(id)) {
                continue;
            }
            let action = crate::model::rules::perform_roll_to(
                &mut state,
                &physics,
                id,
                cell,
                (to, dir),
                None,
            );
            if !action.changed() {
                continue;
            }
            if !action.merge.absorbed.is_empty() {
                w = build(&state);
                continue;
            }
            w.leave(from);
            w.reach(to);
            w.update_pair::<Model, AllRolling>(&state, &physics, from, dir);
            checked += 1;
            if let Err(e) = w.check::<Model, AllRolling>(&state, &physics) {
                return (Err(e), checked);
            }
        }
        (Ok(()), checked)
    }

    /// The window pass of a roll recomputes only the cells that its masks
    /// name ([`Affected`]), and every weight stays exact, bit for bit, on
    /// both boundaries and neighbourhoods. Two controls, each of which
    /// leaves some weight stale that the same check finds: masks that
    /// forget the cells that see the roll only through an empty
    /// neighbour's key, and masks that forget the cells in K (those whose
    /// own key changes).
    #[test]
    fn a_roll_recomputes_every_weight_it_changes() {
        for neighbourhood in [Neighbourhood::Rings, Neighbourhood::Shells] {
            for boundary in [Boundary::Periodic, Boundary::Walls] {
                let (exact, checked) = rolls_checked(neighbourhood, boundary, |_| {});
                assert_eq!(exact, Ok(()), "{neighbourhood:?} {boundary:?}");
                assert!(checked > 300, "{checked} rolls checked");
                if Lanes::available() {
                    let in_k = |mask: u16| mask & Affected::IN_K == Affected::IN_K;
                    let near = Affected::NEAR as u16;
                    let forget_neighbours = |a: &mut Affected| {
                        for mask in a.masks.iter_mut().flatten() {
                            *mask &= if in_k(*mask) { u16::MAX } else { near };
                        }
                    };
                    let forget_k = |a: &mut Affected| {
                        for mask in a.masks.iter_mut().flatten() {
                            if in_k(*mask) {
                                *mask &= near;
                            }
                        }
                    };
                    for (name, forget) in [
                        ("neighbours", &forget_neighbours as &dyn Fn(&mut Affected)),
                        ("K", &forget_k),
                    ] {
                        let (stale, _) = rolls_checked(neighbourhood, boundary, forget);
                        assert!(
                            stale.is_err(),
                            "{neighbourhood:?} {boundary:?}, masks without {name}: no stale weight"
                        );
                    }
                }
            }
        }
    }
}
