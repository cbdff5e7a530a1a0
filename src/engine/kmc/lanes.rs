//! The eight acceptances of a cell's rolling moves at once (docs/model.md
//! M8.1), on x86-64 processors with AVX2 (and POPCNT, which every AVX2
//! processor has): the occupancy and the field keys of the cell's Moore ring
//! are read as three rows of four sites each (plain loads, shuffled into
//! direction order), the eight table indices are made at once, and the
//! acceptances are read by eight plain loads, the lanes of occupied
//! neighbours from the table's last entry, +0.0. Whether the processor has
//! AVX2 is detected when the weights are built; without it, on other
//! processors, and for sites on an edge (whose neighbours are not the site
//! plus fixed steps), [`super::weights`] reads the ring one neighbour at a
//! time.
//!
//! **Same bits on either path.** A lane of an occupied neighbour holds +0.0,
//! and a weight sums all eight lanes in direction order. Acceptances are
//! non-negative, so every partial sum is too, and adding +0.0 to a
//! non-negative number returns it unchanged: the sum is the one-at-a-time
//! path's sum over the empty neighbours in direction order, bit for bit. So
//! the weights, the picks and every trajectory are the same on every
//! processor (a test compares the two paths at every site of random states,
//! and whole runs with the vector path switched off).
//!
//! Cost: the ring of a cell costs a few instructions instead of eight
//! branches and loads; the gain is about a tenth of a compaction run (see
//! the README's benchmarks).

use crate::model::energy::KEY_MAX;
use crate::model::lattice::Lattice;
use crate::model::state::State;

/// What the vector path needs to know of the lattice and the acceptance
/// table: the side, and how a move's table index is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Lanes {
    /// The move in direction d of the cell at site a, to site s, reads the
    /// table at `zero + key(a) + own[d] - key(s)`.
    own: [i32; 8],
    zero: i32,
    side: i32,
    /// The table's length: with keys at most [`KEY_MAX`], every index
    /// `zero + key(a) + own[d] - key(s)` lies below its last entry
    /// (checked when the path is made), which is +0.0 and which the lanes
    /// of occupied neighbours read.
    table_len: usize,
}

impl Lanes {
    /// The vector path for `lattice` and a table of `table_len` entries
    /// indexed by `zero` and `own` (see [`Lanes::own`]), the last one +0.0,
    /// when this processor has AVX2 and every key up to [`KEY_MAX`] gives
    /// an index inside the table, below its last entry.
    pub(super) fn detect(
        lattice: &Lattice,
        own: [i32; 8],
        zero: i32,
        table_len: usize,
    ) -> Option<Lanes> {
        Self::available()
            .then(|| Self::new(lattice, own, zero, table_len))
            .flatten()
    }

    /// The vector path, without asking the processor (tests); `None` when
    /// some pair of keys at most [`KEY_MAX`] would index outside the table
    /// or its last entry (the +0.0 of the occupied lanes).
    /// The keys read are clamped to [`KEY_MAX`] (the keys of a valid state
    /// are at most that, so nothing changes for them), so this check once
    /// is what keeps every table read of the path inside the table.
    fn new(lattice: &Lattice, own: [i32; 8], zero: i32, table_len: usize) -> Option<Lanes> {
        let side = lattice.side() as i32;
        let (low, high) = (own.iter().min()?, own.iter().max()?);
        let first = i64::from(zero) + i64::from(*low) - i64::from(KEY_MAX);
        let last = i64::from(zero) + i64::from(*high) + i64::from(KEY_MAX);
        (first >= 0 && last + 1 < table_len as i64).then_some(Lanes {
            own,
            zero,
            side,
            table_len,
        })
    }

    /// AVX2, and POPCNT for the count of empty neighbours in the same body
    /// (every processor with AVX2 has it).
    #[cfg(target_arch = "x86_64")]
    pub(super) fn available() -> bool {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("popcnt")
    }

    #[cfg(not(target_arch = "x86_64"))]
    pub(super) fn available() -> bool {
        false
    }

    /// For the cell at site `a` = (`x`, `y`) of `state`: the acceptance of
    /// its move to each Moore neighbour in the order of
    /// [`DIRS`](crate::model::lattice::DIRS), read from `table`, into `out`
    /// (+0.0 for an occupied neighbour), and the mask of the empty
    /// neighbours (bit d for direction d). `None` for a site on an
    /// edge, for the last interior site (its row below can not be read four
    /// sites wide), or for a table shorter than the one the path was made
    /// for (then the caller reads the ring one neighbour at a time).
    // Always inlined (with `fits`), so that in a caller compiled for AVX2
    // `read_empty` and `read_acceptances` are inlined too.
    #[inline(always)]
    pub(super) fn ring_into(
        &self,
        state: &State,
        table: &[f64],
        a: u32,
        x: i32,
        y: i32,
        out: &mut [f64; 8],
    ) -> Option<u8> {
        if !self.fits(state, a, x, y) || table.len() < self.table_len {
            return None;
        }
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: `a` fits and the table is long enough, checked above:
            // a window of one site that `fits_window` would accept.
            Some(unsafe { self.ring_fitted(state, table, a, out) })
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = (table, out);
            None
        }
    }

    /// Whether every site of the window of unwrapped columns `x_lo..=x_hi`
    /// and rows `y_lo..=y_hi` passes [`Lanes::fits`], and `table` is as
    /// long as the path was made for: then [`Lanes::ring_fitted`] reads
    /// the ring of each, with no test per site. The sites that fit are the
    /// interior less its last site, the interior's far corner, and the
    /// largest index of a window is its far corner's: so a window fits
    /// when its two corners do.
    #[inline(always)]
    pub(super) fn fits_window(&self, state: &State, table: &[f64], window: [i32; 4]) -> bool {
        let [x_lo, x_hi, y_lo, y_hi] = window;
        // (In i64: an unwrapped corner may lie past the last row; `fits`
        // refuses it by its coordinates whatever the site index says.)
        let corner = |x: i32, y: i32| {
            let a = i64::from(y) * i64::from(self.side) + i64::from(x);
            self.fits(state, a as u32, x, y)
        };
        table.len() >= self.table_len && corner(x_lo, y_lo) && corner(x_hi, y_hi)
    }

    /// [`Lanes::ring_into`] of site `a` of a window that [`Lanes::fits_window`]
    /// accepted, without the test per site: the acceptances into `out`,
    /// the mask of the empty neighbours returned.
    ///
    /// # Safety
    ///
    /// `a` must be a site of such a window, and `table` the one given to
    /// `fits_window`.
    #[inline(always)]
    pub(super) unsafe fn ring_fitted(
        &self,
        state: &State,
        table: &[f64],
        a: u32,
        out: &mut [f64; 8],
    ) -> u8 {
        // SAFETY: the caller's (the same conditions).
        unsafe {
            let empty = self.empty_fitted(state, a);
            self.acceptances_fitted(state, table, a, empty, out);
            empty
        }
    }

    /// The mask of the empty Moore neighbours of site `a` (bit d for
    /// direction d), the first half of [`Lanes::ring_fitted`].
    ///
    /// # Safety
    ///
    /// `a` must be a site of a window that [`Lanes::fits_window`] accepted.
    #[inline(always)]
    pub(super) unsafe fn empty_fitted(&self, state: &State, a: u32) -> u8 {
        debug_assert!({
            let (x, y) = state.lattice.xy(a);
            self.fits(state, a, x, y)
        });
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: `fits` holds for `a` (the caller's window), and a
            // `Lanes` exists only where the processor has AVX2.
            unsafe { read_empty(self, state, a) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = (state, a);
            unreachable!("a `Lanes` exists only on x86-64")
        }
    }

    /// The acceptances of the moves of the cell at site `a` into `out`
    /// (+0.0 in the lanes not in `empty`), the second half of
    /// [`Lanes::ring_fitted`], given its first.
    ///
    /// # Safety
    ///
    /// `a` must be a site of a window that [`Lanes::fits_window`] accepted
    /// with `table` (`empty` may be any mask).
    #[inline(always)]
    pub(super) unsafe fn acceptances_fitted(
        &self,
        state: &State,
        table: &[f64],
        a: u32,
        empty: u8,
        out: &mut [f64; 8],
    ) {
        debug_assert!({
            let (x, y) = state.lattice.xy(a);
            self.fits(state, a, x, y) && table.len() >= self.table_len
        });
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: `fits` holds for `a` (the caller's window), the table
            // is as long as `new` checked, and a `Lanes` exists only where
            // the processor has AVX2.
            unsafe { read_acceptances(self, state, table, a, empty, out) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = (state, table, a, empty, out);
            unreachable!("a `Lanes` exists only on x86-64")
        }
    }

    /// Whether the vector path may read the ring of site `a` = (`x`, `y`):
    /// off every edge the ring's rows span `a - l - 1 ..= a + l + 1`, and
    /// they are read four entries wide, so the last read entry, `a + l + 2`,
    /// must lie inside both site arrays (it does when they hold the whole
    /// lattice and the site is not the last interior one). This (and AVX2,
    /// which a `Lanes` exists only with) is what the loads' safety rests on;
    /// the table reads' safety rests on the clamped keys and the bounds
    /// checked by [`Lanes::new`].
    #[inline(always)]
    fn fits(&self, state: &State, a: u32, x: i32, y: i32) -> bool {
        let l = self.side as usize;
        // 1 <= x, y <= side - 2, one unsigned comparison each (which also
        // gives a > l).
        let inner = (self.side - 2) as u32;
        let interior = ((x - 1) as u32) < inner && ((y - 1) as u32) < inner;
        let last = a as usize + l + 2;
        interior && last < state.energy.keys().len() && last < state.clusters.site_cells().len()
    }
}

/// [`Lanes::empty_fitted`] once [`Lanes::fits`] holds: the mask of the
/// empty Moore neighbours of site `a`, bit d for direction d.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn read_empty(lanes: &Lanes, state: &State, a: u32) -> u8 {
    use std::arch::x86_64::*;
    let cells = state.clusters.site_cells();
    let l = lanes.side as usize;
    let a = a as usize;
    // The ring's three rows, four sites each from column x - 1 on: the
    // directions of [`DIRS`](crate::model::lattice::DIRS) are sites 0, 1, 2
    // of the row above, 0 and 2 of the cell's row, 0, 1, 2 of the row below
    // (site 1 of the cell's row is the cell). Plain loads of whole rows.
    // (Each row by name: `map` over the three is left as a call.)
    let none = _mm_set1_epi32(-1);
    // SAFETY: `fits` checked that each row's four entries lie inside the
    // slice (three loads of four u32).
    let empty_in = |first: usize| unsafe {
        _mm_cmpeq_epi32(_mm_loadu_si128(cells.as_ptr().add(first).cast()), none)
    };
    let (up, mid, down) = (empty_in(a - l - 1), empty_in(a - 1), empty_in(a + l - 1));
    // The twelve empty flags as bytes (up, mid, down, four each), the eight
    // of the ring picked in direction order, then their signs as bits.
    let flags = _mm_packs_epi16(_mm_packs_epi32(up, mid), _mm_packs_epi32(down, down));
    let ring = _mm_shuffle_epi8(
        flags,
        _mm_setr_epi8(0, 1, 2, 4, 6, 8, 9, 10, -1, -1, -1, -1, -1, -1, -1, -1),
    );
    // The eight bytes past the ring are 0: the mask fits in a byte.
    _mm_movemask_epi8(ring) as u8
}

/// [`Lanes::acceptances_fitted`] once [`Lanes::fits`] holds and `table` is
/// at least `lanes.table_len` long: the acceptances of the ring of site `a`
/// into `out`, the lanes not in `empty` +0.0.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn read_acceptances(
    lanes: &Lanes,
    state: &State,
    table: &[f64],
    a: u32,
    empty: u8,
    out: &mut [f64; 8],
) {
    use std::arch::x86_64::*;
    let keys = state.energy.keys();
    let l = lanes.side as usize;
    let a = a as usize;
    // The rows of `read_empty`.
    // SAFETY: `fits` checked that each row's four entries lie inside the
    // slice (three loads of four u16).
    let row = |first: usize| unsafe { keys.as_ptr().add(first).cast::<i64>().read_unaligned() };
    let key_rows = [row(a - l - 1), row(a - 1), row(a + l - 1)];
    // The eight keys in direction order, as u16 lanes: words 0..3 of the
    // row above, 0 and 2 of the cell's, 0..3 of the row below.
    let above_mid = _mm_set_epi64x(key_rows[1], key_rows[0]);
    let picked = _mm_or_si128(
        _mm_shuffle_epi8(
            above_mid,
            _mm_setr_epi8(0, 1, 2, 3, 4, 5, 8, 9, 12, 13, -1, -1, -1, -1, -1, -1),
        ),
        _mm_shuffle_epi8(
            _mm_cvtsi64_si128(key_rows[2]),
            _mm_setr_epi8(-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 0, 1, 2, 3, 4, 5),
        ),
    );
    // Keys clamped to KEY_MAX (no change for a valid state), so that every
    // index below lies inside the table (`Lanes::new`).
    let key = _mm256_min_epi32(_mm256_cvtepu16_epi32(picked), _mm256_set1_epi32(KEY_MAX));
    let centre = i32::from((key_rows[1] >> 16) as u16).min(KEY_MAX);
    let base = lanes.zero + centre;
    // The lanes of the empty neighbours: bit d of the mask, spread.
    let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    let empty = _mm256_cmpeq_epi32(
        _mm256_and_si256(_mm256_set1_epi32(i32::from(empty)), bits),
        bits,
    );
    // SAFETY (loads of eight i32 from an array of eight).
    let own = unsafe { _mm256_loadu_si256(lanes.own.as_ptr().cast()) };
    // An occupied neighbour's lane reads the table's last entry, +0.0 (all
    // bits clear, what a masked gather gave): no masking after the loads,
    // and one line of the table for all of them.
    let nought = _mm256_set1_epi32((lanes.table_len - 1) as i32);
    let index = _mm256_blendv_epi8(
        nought,
        _mm256_sub_epi32(_mm256_add_epi32(_mm256_set1_epi32(base), own), key),
        empty,
    );
    // Eight plain loads, every lane's (the index of an empty neighbour's
    // lane lies inside the table: the keys are clamped), what two masked
    // gathers gave. On AMD's Zen 3 a gather is a long microcoded
    // sequence that the processor issues one at a time: the plain loads
    // made a compaction run about 4 % faster there (same bits); on the
    // Intel machine of 2026-12-15 the two ways were even.
    // As u32 (every index is non-negative, `Lanes::new`), which widens to
    // an address for free; an i32 costs a sign extension per load.
    let mut at = [0u32; 8];
    // SAFETY: a store of eight 32-bit lanes into an array of eight.
    unsafe { _mm256_storeu_si256(at.as_mut_ptr().cast(), index) };
    let p = table.as_ptr();
    // SAFETY: every index lies inside the table (clamped keys, and the
    // bounds of `Lanes::new`).
    let load = |j: usize| unsafe { *p.add(at[j] as usize) };
    let low = _mm256_setr_pd(load(0), load(1), load(2), load(3));
    let high = _mm256_setr_pd(load(4), load(5), load(6), load(7));
    // SAFETY: two stores of four doubles into an array of eight.
    unsafe {
        _mm256_storeu_pd(out.as_mut_ptr(), low);
        _mm256_storeu_pd(out.as_mut_ptr().add(4), high);
    }
}

/// The sum of a ring's eight acceptances in direction order (see the module
/// docs for why it is the sum over the empty neighbours, bit for bit).
#[inline]
pub(super) fn sum(acceptances: &[f64; 8]) -> f64 {
    acceptances.iter().fold(0.0, |sum, a| sum + a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{Boundary, Params};

    /// One cell in the corner of a walled 9 x 9 lattice: the field is zero
    /// around the centre.
    fn corner_cell() -> State {
        let lattice = Lattice::new(9, Boundary::Walls);
        let params = Params {
            l: 9,
            n0: 1,
            boundary: Boundary::Walls,
            ..Params::default()
        };
        State::from_sites(params, lattice, &[0])
    }

    #[test]
    fn edges_and_the_last_interior_site_are_refused() {
        let state = corner_cell();
        // Any difference of two keys is an index of this table.
        let table = vec![1.0; 1 << 17];
        let lanes = Lanes::new(&state.lattice, [0; 8], 1 << 16, table.len()).expect("bounds hold");
        for s in 0..81u32 {
            let (x, y) = state.lattice.xy(s);
            let refused = lanes
                .ring_into(&state, &table, s, x, y, &mut [0.0; 8])
                .is_none();
            let edge = x == 0 || y == 0 || x == 8 || y == 8;
            // Site (7, 7) is interior, but its row below, read four sites
            // wide from (6, 8), would end one past the last site.
            if edge || s == 70 {
                assert!(refused, "site {s}");
            } else if Lanes::available() {
                assert!(!refused, "site {s}");
            }
        }
    }

    /// A window is accepted exactly when every one of its sites is: every
    /// window of the 9 x 9 lattice within -1..=9 both ways (the last
    /// interior site (7, 7) in it or not), and a table one entry short.
    #[test]
    fn a_window_is_accepted_when_each_of_its_sites_is() {
        let state = corner_cell();
        let table = vec![1.0; 1 << 17];
        let lanes = Lanes::new(&state.lattice, [0; 8], 1 << 16, table.len()).expect("bounds hold");
        let mut accepted = 0;
        for x_lo in -1..=9 {
            for x_hi in x_lo..=9 {
                for y_lo in -1..=9 {
                    for y_hi in y_lo..=9 {
                        let window = [x_lo, x_hi, y_lo, y_hi];
                        let each = (x_lo..=x_hi).all(|x| {
                            (y_lo..=y_hi).all(|y| {
                                let inside = (0..9).contains(&x) && (0..9).contains(&y);
                                inside && lanes.fits(&state, (y * 9 + x) as u32, x, y)
                            })
                        });
                        let whole = lanes.fits_window(&state, &table, window);
                        assert_eq!(whole, each, "window {window:?}");
                        accepted += usize::from(whole);
                        assert!(!lanes.fits_window(&state, &table[1..], window));
                    }
                }
            }
        }
        assert!(accepted > 0);
    }

    #[test]
    fn a_table_that_some_pair_of_keys_would_leave_is_refused() {
        let lattice = Lattice::new(9, Boundary::Walls);
        let made = |zero: i32, own: [i32; 8], len: usize| Lanes::new(&lattice, own, zero, len);
        let k = KEY_MAX as usize;
        // Indices run from zero + min(own) - KEY_MAX to zero + max(own) +
        // KEY_MAX.
        // KEY_MAX, and one entry past them for the +0.0 of occupied lanes.
        assert!(made(KEY_MAX, [0; 8], 2 * k + 2).is_some());
        assert!(made(KEY_MAX, [0; 8], 2 * k + 1).is_none());
        assert!(made(KEY_MAX - 1, [0; 8], 4 * k).is_none());
        let mut own = [0; 8];
        own[5] = 3;
        assert!(made(KEY_MAX, own, 2 * k + 2).is_none());
        assert!(made(KEY_MAX, own, 2 * k + 5).is_some());
        own[2] = -1;
        assert!(made(KEY_MAX, own, 2 * k + 5).is_none());
        // And a table shorter than the one the path was made for is not
        // read.
        let state = corner_cell();
        let lanes = Lanes::new(&state.lattice, [0; 8], KEY_MAX, 2 * k + 2).expect("bounds hold");
        if Lanes::available() {
            assert!(
                lanes
                    .ring_into(&state, &vec![1.0; 2 * k + 2], 40, 4, 4, &mut [0.0; 8])
                    .is_some()
            );
        }
        assert!(
            lanes
                .ring_into(&state, &vec![1.0; 2 * k + 1], 40, 4, 4, &mut [0.0; 8])
                .is_none()
        );
    }
}
