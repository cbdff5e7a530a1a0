//! The binding energy of docs/model.md M3, kept as an incremental field.
//!
//! For every site `x` the field knows `count[x][k]`: how many cells lie in
//! neighbour class k (k = 0, 1, 2 for eps1, eps2, eps3) of `x`, the cell at
//! `x` itself excluded. A cell at `x` then has energy
//! `E(x) = -(eps1*n1 + eps2*n2 + eps3*n3)` read in O(1), and the dE of a
//! rolling move (M7) is an O(1) lookup too. Counts are integers, so the field
//! never drifts. The total pair energy is kept as integer pair counts per
//! class (`pairs[k]`), so `total()` is exact as well.
//!
//! The three counts of a site are stored as one 16-bit *key*, the digits of
//! a mixed-radix number: `key = sum_k KEY_STRIDES[k] * count[k]`
//! ([`KEY_STRIDES`]). A cell arriving adds the stride of its class to the
//! key of every kernel site, so the field is a sum like the counts it
//! packs; it takes 2 bytes per site instead of 3, and the difference of two
//! keys is the key of the difference of the counts (each digit in -25..=25),
//! which the event-driven engine uses as an index into a table of
//! acceptances without unpacking.
//!
//! Sign convention: energies are negative for bound cells; dE = En - E0 and a
//! move with dE <= 0 is always accepted.
//!
//! Cost: adding or removing one cell touches the kernel's sites: 48 for
//! `rings`, 12 for `shells`.

use super::lattice::{DIRS, Lattice};
use super::params::Neighbourhood;

/// Place values of the three counts in a key. The radices of the two lower
/// digits, 35 and 51, hold a difference of two counts plus or minus one in
/// every class (-17..=17 for class 1, at most 16 cells; -25..=25 for class
/// 2, at most 24); the largest key, 8 * 1785 + 16 * 51 + 24 = 15 120, fits
/// 16 bits.
pub const KEY_STRIDES: [i32; 3] = [35 * 51, 51, 1];

/// One past the largest class sizes (8, 16, 24 of `rings`): every d_k of
/// [`EnergyField::roll_diff`] lies within this of 0, so `d_k +
/// DIFF_REACH[k]` is a digit of the mixed radix [`KEY_STRIDES`] (below 19,
/// 35 and 51).
pub const DIFF_REACH: [i32; 3] = [9, 17, 25];

/// The largest key of any state: the counts of full classes (8, 16, 24),
/// one below [`DIFF_REACH`] in every digit.
pub const KEY_MAX: i32 = KEY_STRIDES[0] * (DIFF_REACH[0] - 1)
    + KEY_STRIDES[1] * (DIFF_REACH[1] - 1)
    + (DIFF_REACH[2] - 1);

/// The key of the digits `DIFF_REACH`: the key of d = 0.
pub const DIFF_ZERO: i32 =
    KEY_STRIDES[0] * DIFF_REACH[0] + KEY_STRIDES[1] * DIFF_REACH[1] + DIFF_REACH[2];

/// The key of counts `c` (see the module docs).
#[inline]
pub fn key_of(c: [u8; 3]) -> u16 {
    (KEY_STRIDES[0] * i32::from(c[0]) + KEY_STRIDES[1] * i32::from(c[1]) + i32::from(c[2])) as u16
}

/// The counts of key `key` (see the module docs).
#[inline]
pub fn counts_of(key: u16) -> [u8; 3] {
    let k = u32::from(key);
    let (s0, s1) = (KEY_STRIDES[0] as u32, KEY_STRIDES[1] as u32);
    [(k / s0) as u8, (k % s0 / s1) as u8, (k % s1) as u8]
}

/// Neighbour class of a displacement, or `None` beyond the third class.
pub fn class_of(neighbourhood: Neighbourhood, dx: i32, dy: i32) -> Option<usize> {
    let (ax, ay) = (dx.abs(), dy.abs());
    match neighbourhood {
        Neighbourhood::Rings => match ax.max(ay) {
            1..=3 => Some(ax.max(ay) as usize - 1),
            _ => None,
        },
        Neighbourhood::Shells => match (ax.min(ay), ax.max(ay)) {
            (0, 1) => Some(0),
            (1, 1) => Some(1),
            (0, 2) => Some(2),
            _ => None,
        },
    }
}

/// The incremental energy field (see the module docs).
#[derive(Clone, Debug)]
pub struct EnergyField {
    eps: [f64; 3],
    neighbourhood: Neighbourhood,
    /// (dx, dy, class) of every kernel site.
    kernel: Vec<(i32, i32, u8)>,
    /// The kernel as rows of key increments for the fast path: entry dx +
    /// REACH of row dy + REACH is the stride of the class of (dx, dy) (0
    /// outside the kernel), so a cell arriving at an interior site (x, y)
    /// adds row dy + REACH to the keys of the 7 sites from (x - REACH, y +
    /// dy) on.
    rows: [[u16; ROWS]; ROWS],
    /// For each Moore direction d, the key increments of a cell moving one
    /// site along d, as rows of [`SHIFT_COLS`] keys: entry (c, r) is added
    /// to the key of the site at (c - REACH - 1, r - REACH - 1) from the
    /// cell's old site (wrapping: a decrement is the two's complement).
    shifts: [[[u16; SHIFT_COLS]; SHIFT_ROWS]; 8],
    /// For each Moore direction, [`DIFF_ZERO`] plus the key of the moving
    /// cell's own contribution to the counts at its target (1 in the class
    /// of the direction): see [`EnergyField::roll_de_towards`].
    own_offsets: [i32; 8],
    /// For each Moore direction, the counts of the moving cell's own
    /// contribution at its target (1 in the class of the direction).
    own_counts: [[u64; 3]; 8],
    /// The key of every site.
    keys: Vec<u16>,
    pairs: [u64; 3],
}

impl EnergyField {
    /// An empty field for the lattice.
    pub fn new(lattice: &Lattice, neighbourhood: Neighbourhood, eps: [f64; 3]) -> EnergyField {
        let mut kernel = Vec::new();
        for dy in -3..=3 {
            for dx in -3..=3 {
                if let Some(k) = class_of(neighbourhood, dx, dy) {
                    kernel.push((dx, dy, k as u8));
                }
            }
        }
        let mut rows = [[0u16; ROWS]; ROWS];
        for &(dx, dy, k) in &kernel {
            let (c, r) = ((dx + REACH) as usize, (dy + REACH) as usize);
            rows[r][c] = KEY_STRIDES[k as usize] as u16;
        }
        let mut shifts = [[[0u16; SHIFT_COLS]; SHIFT_ROWS]; 8];
        for (shift, &(mx, my)) in shifts.iter_mut().zip(&DIRS) {
            for &(dx, dy, k) in &kernel {
                let stride = KEY_STRIDES[k as usize] as u16;
                let at = |x: i32, y: i32| ((y + REACH + 1) as usize, (x + REACH + 1) as usize);
                let (r, c) = at(dx + mx, dy + my);
                shift[r][c] = shift[r][c].wrapping_add(stride);
                let (r, c) = at(dx, dy);
                shift[r][c] = shift[r][c].wrapping_sub(stride);
            }
        }
        let own_counts = DIRS.map(|(dx, dy)| {
            let mut own = [0; 3];
            if let Some(k) = class_of(neighbourhood, dx, dy) {
                own[k] = 1;
            }
            own
        });
        let own_offsets = own_counts.map(|own| DIFF_ZERO + i32::from(key_of(own.map(|c| c as u8))));
        EnergyField {
            eps,
            neighbourhood,
            kernel,
            rows,
            shifts,
            own_offsets,
            own_counts,
            keys: super::pages::filled(lattice.sites(), 0),
            pairs: [0; 3],
        }
    }

    /// Records a cell arriving at the (empty) site `s`.
    pub fn add(&mut self, lattice: &Lattice, s: u32) {
        let c = counts_of(self.keys[s as usize]);
        for (pairs, &count) in self.pairs.iter_mut().zip(&c) {
            *pairs += count as u64;
        }
        if !self.interior_rows(lattice, s, u16::wrapping_add) {
            for_kernel(&self.kernel, lattice, s, |site, k| {
                self.keys[site] += KEY_STRIDES[k] as u16
            });
        }
    }

    /// Records the cell at `s` leaving it.
    pub fn remove(&mut self, lattice: &Lattice, s: u32) {
        if !self.interior_rows(lattice, s, u16::wrapping_sub) {
            for_kernel(&self.kernel, lattice, s, |site, k| {
                self.keys[site] -= KEY_STRIDES[k] as u16
            });
        }
        let c = counts_of(self.keys[s as usize]);
        for (pairs, &count) in self.pairs.iter_mut().zip(&c) {
            *pairs -= count as u64;
        }
    }

    /// Records the cell at `s` moving to its neighbour `to` in direction
    /// `dir` (an index into [`DIRS`]): `remove(s)` then `add(to)`, in one
    /// pass over the difference of the two kernels (9 rows of 9 keys instead
    /// of 14 rows of 7; wrapped or clipped near an edge,
    /// `shift_near_edges`). Exact in any
    /// configuration, even with `to` occupied (a translation moves its
    /// cells one by one): counts and pairs are sums over pairs of cells, and
    /// a cell contributes nothing at its own site.
    pub fn shift(&mut self, lattice: &Lattice, s: u32, to: u32, dir: usize) {
        let far = REACH + 1;
        let l = lattice.side() as i32;
        // The pairs of the moving cell: with the cells around `to` (its own
        // contribution there, in the class of the step, excluded) instead of
        // those around `s`.
        let (before, after) = (
            counts_of(self.keys[s as usize]),
            counts_of(self.keys[to as usize]),
        );
        let own = self.own_counts[dir];
        for (k, pairs) in self.pairs.iter_mut().enumerate() {
            *pairs = *pairs + u64::from(after[k]) - own[k] - u64::from(before[k]);
        }
        let Some((x, y)) = away_from_edges(lattice, s, far) else {
            self.shift_near_edges(lattice, s, dir);
            return;
        };
        // The pattern's rows, each at its row of the lattice: the region
        // from the first row's first key to the last row's last lies on the
        // lattice (one bounds check for all of them), and row r starts r L
        // keys after the first.
        let (l, first) = (l as usize, ((y - far) * l + x - far) as usize);
        let region = &mut self.keys[first..first + (SHIFT_ROWS - 1) * l + SHIFT_COLS];
        let base = region.as_mut_ptr();
        // A copy, which the rows (behind a raw pointer) cannot alias: read
        // in place, even through a function of two reference arguments,
        // the pattern made a compaction run take a third more time
        // (measured, 21 pairs each).
        let shift = self.shifts[dir];
        for (r, pattern) in shift.iter().enumerate() {
            // SAFETY: r < SHIFT_ROWS, so the row's SHIFT_COLS keys from
            // r L on lie in `region`; a row is a plain array of u16 (any
            // alignment of 2 holds it).
            let row = unsafe { &mut *base.add(r * l).cast::<[u16; SHIFT_COLS]>() };
            add_pattern(row, pattern);
        }
    }

    /// Adds one row of a shift pattern to the keys from site `first` on.
    #[inline]
    fn add_row(&mut self, first: usize, pattern: &[u16; SHIFT_COLS]) {
        let row: &mut [u16; SHIFT_COLS] = (&mut self.keys[first..first + SHIFT_COLS])
            .try_into()
            .expect("a row has SHIFT_COLS keys");
        add_pattern(row, pattern);
    }

    /// The keys' part of [`EnergyField::shift`] for a cell at `s` within
    /// reach + 1 of an edge: the same pattern, its rows and columns wrapped
    /// on the torus or clipped at walls (a row that lies inside the lattice
    /// is still added whole). The pattern is the kernel around the target
    /// less the kernel around `s`, so adding each entry at its wrapped site,
    /// or only at the sites that exist, is what `remove` then `add` do
    /// (entries that wrap onto one site on a small torus add up there, as
    /// the two kernels' strides would).
    #[inline(never)]
    fn shift_near_edges(&mut self, lattice: &Lattice, s: u32, dir: usize) {
        let shift = self.shifts[dir];
        let far = REACH + 1;
        let l = lattice.side() as i32;
        let (x, y) = lattice.xy(s);
        // Every coordinate below is within `far` (< L) of the lattice, as
        // `Lattice::fold` requires.
        let x0 = x - far;
        let whole = x0 >= 0 && x0 + SHIFT_COLS as i32 <= l;
        for (r, pattern) in shift.iter().enumerate() {
            let Some(row_y) = lattice.fold(y + r as i32 - far) else {
                continue;
            };
            let row = (row_y * l) as usize;
            if whole {
                self.add_row(row + x0 as usize, pattern);
                continue;
            }
            for (c, &p) in pattern.iter().enumerate() {
                if let Some(column) = lattice.fold(x0 + c as i32) {
                    let key = &mut self.keys[row + column as usize];
                    *key = key.wrapping_add(p);
                }
            }
        }
    }

    /// The fast path of `add` and `remove`: for a site at least `REACH` from
    /// every edge, applies `op` (wrapping add or subtract) to the kernel's
    /// keys one row at a time (no wrapping or edge test per site; the
    /// compiler vectorises each row of 7 keys). Returns false, doing
    /// nothing, for other sites. Counts never leave their classes' sizes,
    /// so a key never wraps.
    #[inline]
    fn interior_rows(&mut self, lattice: &Lattice, s: u32, op: impl Fn(u16, u16) -> u16) -> bool {
        let Some((x, y)) = away_from_edges(lattice, s, REACH) else {
            return false;
        };
        let l = lattice.side() as i32;
        // A local copy, so the compiler sees that patterns and counts
        // cannot overlap and vectorises the byte loop.
        let rows = self.rows;
        for (r, pattern) in rows.iter().enumerate() {
            let first = ((y + r as i32 - REACH) * l + x - REACH) as usize;
            let row: &mut [u16; ROWS] = (&mut self.keys[first..first + ROWS])
                .try_into()
                .expect("a row has ROWS keys");
            for (b, &p) in row.iter_mut().zip(pattern) {
                *b = op(*b, p);
            }
        }
        true
    }

    /// Prefetches the keys `margin` around the box of columns `x0..=x1`
    /// and rows `y0..=y1` (a hint: see `Clusters::hint_cluster`).
    #[inline]
    pub fn hint_box(&self, side: usize, [x0, x1, y0, y1]: [i32; 4], margin: i32) {
        super::pages::prefetch_box(&self.keys, side, [x0, x1, y0, y1], margin);
    }

    /// Energy E(x) of a cell at `s` (the cell itself not counted).
    #[inline]
    pub fn site_energy(&self, s: u32) -> f64 {
        let c = counts_of(self.keys[s as usize]);
        -(self.eps[0] * c[0] as f64 + self.eps[1] * c[1] as f64 + self.eps[2] * c[2] as f64)
    }

    /// dE = En - E0 of moving the cell at `a` to its empty Moore neighbour
    /// `s`, with `a` counted empty for En (M7). O(1).
    #[inline]
    pub fn roll_de(&self, lattice: &Lattice, a: u32, s: u32) -> f64 {
        self.de_of(self.roll_diff(lattice, a, s))
    }

    /// [`EnergyField::roll_de`] of the move from `a` to its neighbour `s`
    /// in direction `dir` (an index into `DIRS`), bit for bit, from the two
    /// sites' keys: their difference plus the moving cell's own
    /// contribution is the key of the d_k of [`EnergyField::roll_diff`],
    /// offset by [`DIFF_REACH`] in each digit so that it is non-negative,
    /// and one decode gives them back (no geometry, no decoding of the
    /// two keys).
    #[inline]
    pub fn roll_de_towards(&self, a: u32, s: u32, dir: usize) -> f64 {
        let v = i32::from(self.keys[a as usize]) - i32::from(self.keys[s as usize])
            + self.own_offsets[dir];
        let (high, low) = (v / KEY_STRIDES[0], v % KEY_STRIDES[0]);
        let d = [
            high - DIFF_REACH[0],
            low / KEY_STRIDES[1] - DIFF_REACH[1],
            low % KEY_STRIDES[1] - DIFF_REACH[2],
        ];
        debug_assert_eq!(d, self.diff_towards(a, s, DIRS[dir]));
        self.de_of(d)
    }

    /// The integers behind [`EnergyField::roll_de`]: for each class k,
    /// d_k = (cells of class k around `a`) - (cells of class k around `s`
    /// once the cell at `a` has left), so that dE = sum_k eps_k d_k.
    /// |d_k| never exceeds the size of class k ([`EnergyField::class_sizes`]).
    #[inline]
    pub fn roll_diff(&self, lattice: &Lattice, a: u32, s: u32) -> [i32; 3] {
        self.diff_towards(a, s, lattice.delta(a, s))
    }

    /// [`EnergyField::roll_diff`] of the move from `a` to `s`, its
    /// neighbour at offset (`dx`, `dy`), from the counts.
    #[inline]
    fn diff_towards(&self, a: u32, s: u32, (dx, dy): (i32, i32)) -> [i32; 3] {
        let own = class_of(self.neighbourhood, dx, dy);
        let (ca, cs) = (self.counts_at(a), self.counts_at(s));
        std::array::from_fn(|k| ca[k] as i32 - (cs[k] as i32 - (own == Some(k)) as i32))
    }

    /// dE = sum_k eps_k d_k of a [`EnergyField::roll_diff`], summed in class
    /// order (the same floating-point operations every time).
    #[inline]
    pub fn de_of(&self, d: [i32; 3]) -> f64 {
        let mut de = 0.0;
        for (eps, d) in self.eps.iter().zip(d) {
            de += eps * d as f64;
        }
        de
    }

    /// How many cells are Moore neighbours of site `s` (the cell at `s`
    /// excluded): class 1 of `rings`, classes 1 and 2 of `shells`. O(1).
    #[inline]
    pub fn moore_count(&self, s: u32) -> u32 {
        let key = self.keys[s as usize];
        match self.neighbourhood {
            // The top digit, without unpacking the other two.
            Neighbourhood::Rings => u32::from(key) / KEY_STRIDES[0] as u32,
            Neighbourhood::Shells => {
                let c = counts_of(key);
                u32::from(c[0]) + u32::from(c[1])
            }
        }
    }

    /// The binding weights (eps1, eps2, eps3).
    pub fn eps(&self) -> [f64; 3] {
        self.eps
    }

    /// The neighbourhood of the kernel (M3).
    pub fn neighbourhood(&self) -> Neighbourhood {
        self.neighbourhood
    }

    /// The number of kernel sites of each class (8, 16, 24 for `rings`;
    /// 4, 4, 4 for `shells`).
    pub fn class_sizes(&self) -> [usize; 3] {
        let mut sizes = [0; 3];
        for &(_, _, k) in &self.kernel {
            sizes[k as usize] += 1;
        }
        sizes
    }

    /// Largest |dx| or |dy| of a kernel site: how far a cell's arrival or
    /// departure changes the field (3 for `rings`, 2 for `shells`).
    pub fn reach(&self) -> i32 {
        self.kernel
            .iter()
            .map(|&(dx, dy, _)| dx.abs().max(dy.abs()))
            .max()
            .unwrap_or(0)
    }

    /// The energy-class counts (n1, n2, n3) around site `s`.
    #[inline]
    pub fn counts_at(&self, s: u32) -> [u8; 3] {
        counts_of(self.keys[s as usize])
    }

    /// Total pair energy -sum_k eps_k * pairs_k. O(1).
    pub fn total(&self) -> f64 {
        -(0..3)
            .map(|k| self.eps[k] * self.pairs[k] as f64)
            .sum::<f64>()
    }

    /// Number of cell pairs in each neighbour class.
    pub fn pairs(&self) -> [u64; 3] {
        self.pairs
    }

    /// The key of every site's class counts ([`KEY_STRIDES`]).
    pub fn keys(&self) -> &[u16] {
        &self.keys
    }

    /// The field of cells at the sites `occupied` (distinct). Given in
    /// increasing order (as [`super::clusters::Clusters::occupied_sites`]
    /// gives them), each addition touches rows that the previous ones
    /// brought into the cache, so building the field of a large lattice
    /// costs about a pass over it rather than a cache miss per kernel row.
    /// Counts and pairs are sums: the order does not change them.
    pub fn from_occupied(
        lattice: &Lattice,
        neighbourhood: Neighbourhood,
        eps: [f64; 3],
        occupied: impl IntoIterator<Item = u32>,
    ) -> EnergyField {
        let mut field = EnergyField::new(lattice, neighbourhood, eps);
        for s in occupied {
            field.add(lattice, s);
        }
        field
    }

    /// The field rebuilt from scratch from the occupied sites.
    pub fn rebuilt(
        &self,
        lattice: &Lattice,
        occupied: impl IntoIterator<Item = u32>,
    ) -> EnergyField {
        EnergyField::from_occupied(lattice, self.neighbourhood, self.eps, occupied)
    }
}

/// Largest |dx| or |dy| of a kernel site (3, for `rings`).
const REACH: i32 = 3;
/// Rows (and columns) of the kernel's bounding square.
const ROWS: usize = 2 * REACH as usize + 1;
/// Rows and columns of the union of a kernel and its copy one step away.
const SHIFT_ROWS: usize = ROWS + 2;
const SHIFT_COLS: usize = ROWS + 2;

/// Adds one row of a shift pattern to a row of keys (the compiler
/// vectorises it).
#[inline(always)]
fn add_pattern(row: &mut [u16; SHIFT_COLS], pattern: &[u16; SHIFT_COLS]) {
    for (key, &p) in row.iter_mut().zip(pattern) {
        *key = key.wrapping_add(p);
    }
}

/// The coordinates of site `s` when it is at least `margin` sites from
/// every edge (so a window of that reach around it needs no wrapping or
/// clipping), else `None`.
#[inline]
fn away_from_edges(lattice: &Lattice, s: u32, margin: i32) -> Option<(i32, i32)> {
    let l = lattice.side() as i32;
    let (x, y) = lattice.xy(s);
    (x >= margin && y >= margin && x < l - margin && y < l - margin).then_some((x, y))
}

/// Calls `f(site, class)` for every kernel site around `s` that exists.
#[inline]
fn for_kernel(
    kernel: &[(i32, i32, u8)],
    lattice: &Lattice,
    s: u32,
    mut f: impl FnMut(usize, usize),
) {
    let l = lattice.side() as i32;
    let (x, y) = lattice.xy(s);
    for &(dx, dy, k) in kernel {
        if let (Some(nx), Some(ny)) = (lattice.fold(x + dx), lattice.fold(y + dy)) {
            f((ny * l + nx) as usize, k as usize);
        }
    }
}

/// Total pair energy by brute force over all unordered cell pairs (tests and
/// invariant checks; O(n^2)).
pub fn brute_total_energy(
    lattice: &Lattice,
    neighbourhood: Neighbourhood,
    eps: [f64; 3],
    occupied: &[u32],
) -> f64 {
    let mut pairs = [0u64; 3];
    for (i, &a) in occupied.iter().enumerate() {
        for &b in &occupied[i + 1..] {
            let (dx, dy) = lattice.delta(a, b);
            if let Some(k) = class_of(neighbourhood, dx, dy) {
                pairs[k] += 1;
            }
        }
    }
    -(0..3).map(|k| eps[k] * pairs[k] as f64).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::lattice::NO_SITE;
    use crate::model::params::Boundary;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn kernel_sizes_match_m3() {
        let lat = Lattice::new(9, Boundary::Periodic);
        let rings = EnergyField::new(&lat, Neighbourhood::Rings, [1.0; 3]);
        let shells = EnergyField::new(&lat, Neighbourhood::Shells, [1.0; 3]);
        let by_class = |f: &EnergyField| {
            let mut c = [0; 3];
            f.kernel.iter().for_each(|&(_, _, k)| c[k as usize] += 1);
            c
        };
        assert_eq!(by_class(&rings), [8, 16, 24]);
        assert_eq!(by_class(&shells), [4, 4, 4]);
    }

    #[test]
    fn keys_pack_every_possible_count_and_difference() {
        for nb in [Neighbourhood::Rings, Neighbourhood::Shells] {
            let lat = Lattice::new(9, Boundary::Periodic);
            let sizes = EnergyField::new(&lat, nb, [1.0; 3]).class_sizes();
            for c0 in 0..=sizes[0] as u8 {
                for c1 in 0..=sizes[1] as u8 {
                    for c2 in 0..=sizes[2] as u8 {
                        assert_eq!(counts_of(key_of([c0, c1, c2])), [c0, c1, c2]);
                    }
                }
            }
            // A difference of counts plus one in any class stays within the
            // radix of the two lower digits, so key differences are unique.
            assert!(2 * (sizes[1] as i32 + 1) < KEY_STRIDES[0] / KEY_STRIDES[1]);
            assert!(2 * (sizes[2] as i32 + 1) < KEY_STRIDES[1]);
        }
        assert!(key_of([8, 16, 24]) as i32 == 8 * KEY_STRIDES[0] + 16 * 51 + 24);
    }

    /// Runs `f` on every boundary and neighbourhood.
    fn for_each_case(mut f: impl FnMut(Boundary, Neighbourhood)) {
        for boundary in [Boundary::Periodic, Boundary::Walls] {
            for nb in [Neighbourhood::Rings, Neighbourhood::Shells] {
                f(boundary, nb);
            }
        }
    }

    /// The field of a cell at every site where `occupied` says so.
    fn field_of(lat: &Lattice, nb: Neighbourhood, eps: [f64; 3], occupied: &[bool]) -> EnergyField {
        let mut f = EnergyField::new(lat, nb, eps);
        (0..occupied.len() as u32)
            .filter(|&s| occupied[s as usize])
            .for_each(|s| f.add(lat, s));
        f
    }

    #[test]
    fn moore_count_counts_the_occupied_moore_neighbours() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        for_each_case(|boundary, nb| {
            let lat = Lattice::new(9, boundary);
            let occupied: Vec<bool> = (0..81).map(|_| rng.random_bool(0.4)).collect();
            let f = field_of(&lat, nb, [1.0; 3], &occupied);
            for s in 0..81u32 {
                let brute = lat
                    .moore_row(s)
                    .iter()
                    .filter(|&&q| q != NO_SITE && occupied[q as usize])
                    .count();
                assert_eq!(
                    f.moore_count(s) as usize,
                    brute,
                    "{nb:?} {boundary:?} site {s}"
                );
            }
        });
    }

    #[test]
    fn interior_rows_equal_the_kernel_loop() {
        for_each_case(|boundary, nb| {
            let lat = Lattice::new(9, boundary);
            for s in 0..81 {
                let mut fast = EnergyField::new(&lat, nb, [1.0; 3]);
                fast.add(&lat, s);
                let mut slow = EnergyField::new(&lat, nb, [1.0; 3]);
                for_kernel(&slow.kernel, &lat, s, |site, k| {
                    slow.keys[site] += KEY_STRIDES[k] as u16
                });
                assert_eq!(fast.keys, slow.keys, "{nb:?} {boundary:?} site {s}");
                fast.remove(&lat, s);
                assert!(fast.keys.iter().all(|&c| c == 0));
            }
        });
    }

    #[test]
    fn a_shift_equals_a_remove_then_an_add() {
        // Random configurations, every site and direction, both
        // neighbourhoods and boundaries, onto empty and occupied sites (a
        // translation moves its cells one at a time).
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        // Sides from the smallest lattice (7, where the shift's 9 columns
        // wrap onto themselves) to one with an interior.
        for_each_case(|boundary, nb| {
            for side in [7, 8, 9, 13] {
                let lat = Lattice::new(side, boundary);
                let occupied: Vec<u32> = (0..lat.sites() as u32)
                    .filter(|_| rng.random_bool(0.3))
                    .collect();
                let mut field = EnergyField::new(&lat, nb, [3.0, 2.0, 1.0]);
                occupied.iter().for_each(|&s| field.add(&lat, s));
                for &s in &occupied {
                    for (dir, _) in DIRS.iter().enumerate() {
                        let Some(to) = lat.neighbour(s, dir) else {
                            continue;
                        };
                        let mut shifted = field.clone();
                        shifted.shift(&lat, s, to, dir);
                        let mut slow = field.clone();
                        slow.remove(&lat, s);
                        slow.add(&lat, to);
                        let case = format!("{nb:?} {boundary:?} L = {side} {s} {dir}");
                        assert_eq!(shifted.keys, slow.keys, "{case}");
                        assert_eq!(shifted.pairs, slow.pairs, "{case}");
                    }
                }
            }
        });
    }

    #[test]
    fn roll_de_towards_is_roll_de_bit_for_bit() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(19);
        for_each_case(|boundary, nb| {
            let lat = Lattice::new(9, boundary);
            for _ in 0..40 {
                let occupied: Vec<bool> = (0..81).map(|_| rng.random_bool(0.5)).collect();
                let f = field_of(&lat, nb, [3.0, -2.0, 0.7], &occupied);
                for a in (0..81u32).filter(|&a| occupied[a as usize]) {
                    for d in 0..8 {
                        let Some(s) = lat.neighbour(a, d).filter(|&s| !occupied[s as usize]) else {
                            continue;
                        };
                        assert_eq!(
                            f.roll_de_towards(a, s, d).to_bits(),
                            f.roll_de(&lat, a, s).to_bits(),
                            "{nb:?} {boundary:?} {a} -> {s}"
                        );
                    }
                }
            }
        });
    }

    #[test]
    fn roll_de_equals_change_of_brute_force_pair_energy() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        for_each_case(|boundary, nb| {
            let lat = Lattice::new(8, boundary);
            let eps = [3.0, 2.0, 0.5];
            for _ in 0..200 {
                let mut occ: Vec<u32> = (0..64).filter(|_| rng.random_bool(0.3)).collect();
                if occ.is_empty() {
                    continue;
                }
                let mut field = EnergyField::new(&lat, nb, eps);
                occ.iter().for_each(|&s| field.add(&lat, s));
                let i = rng.random_range(0..occ.len());
                let a = occ[i];
                let empty: Vec<u32> = (0..8)
                    .filter_map(|d| lat.neighbour(a, d))
                    .filter(|s| !occ.contains(s))
                    .collect();
                let Some(&s) = empty.first() else { continue };
                let before = brute_total_energy(&lat, nb, eps, &occ);
                assert_eq!(field.total(), before);
                let de = field.roll_de(&lat, a, s);
                occ[i] = s;
                let after = brute_total_energy(&lat, nb, eps, &occ);
                assert!((after - before - de).abs() < 1e-9, "{nb:?} {boundary:?}");
                field.remove(&lat, a);
                field.add(&lat, s);
                assert_eq!(field.total(), after);
            }
        });
    }
}
