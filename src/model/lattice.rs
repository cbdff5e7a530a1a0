//! The L x L square lattice of docs/model.md M1: site indexing, Moore neighbour
//! arithmetic and displacement arithmetic for both boundaries.
//!
//! Sites are numbered `s = y * L + x`. The eight Moore directions are
//! [`DIRS`]; `neighbour(s, d)` and `moore_row(s)` are computed from the index
//! (O(1), no table) and give `None` / `NO_SITE` for a site outside a walled
//! lattice. [`Lattice::offset`] moves a site by an
//! arbitrary small displacement (used by the energy kernel), and
//! [`Lattice::delta`] gives the minimal-image displacement between two sites.

use super::params::Boundary;
use strength_reduce::StrengthReducedU32;

/// Marker for "no site" in a Moore row ([`Lattice::moore_row`]) outside a walled lattice.
pub const NO_SITE: u32 = u32::MAX;

/// The eight Moore directions (dx, dy), in a fixed order.
pub const DIRS: [(i32, i32); 8] = [
    (-1, -1),
    (0, -1),
    (1, -1),
    (-1, 0),
    (1, 0),
    (-1, 1),
    (0, 1),
    (1, 1),
];

/// Lattice geometry: sizes, the boundary and neighbour arithmetic. Holds no
/// per-site data (an L = 8000 lattice costs the same few bytes as a small
/// one): a neighbour is computed from the site index, with a fast path for
/// sites away from the edges.
#[derive(Clone, Debug)]
pub struct Lattice {
    l: usize,
    boundary: Boundary,
    /// L, for division by multiplication (`s / L` and `s % L` in a few cycles).
    by_l: StrengthReducedU32,
    /// Index step of each direction of [`DIRS`] at an interior site: dy * L + dx.
    steps: [i32; 8],
}

impl Lattice {
    /// The geometry of an L x L lattice (O(1)). Requires 1 <= L and L * L < 2^32.
    pub fn new(l: usize, boundary: Boundary) -> Lattice {
        assert!(
            l >= 1 && (l as u64) * (l as u64) < u64::from(u32::MAX),
            "L = {l} is outside 1..=65535"
        );
        let steps = DIRS.map(|(dx, dy)| dy * l as i32 + dx);
        Lattice {
            l,
            boundary,
            by_l: StrengthReducedU32::new(l as u32),
            steps,
        }
    }

    /// Side length L.
    #[inline]
    pub fn side(&self) -> usize {
        self.l
    }

    /// Number of sites L*L.
    #[inline]
    pub fn sites(&self) -> usize {
        self.l * self.l
    }

    /// The boundary condition.
    #[inline]
    pub fn boundary(&self) -> Boundary {
        self.boundary
    }

    /// Coordinates (x, y) of a site.
    #[inline]
    pub fn xy(&self, s: u32) -> (i32, i32) {
        let (y, x) = StrengthReducedU32::div_rem(s, self.by_l);
        (x as i32, y as i32)
    }

    /// Site at coordinates inside the lattice.
    #[inline]
    pub fn site(&self, x: i32, y: i32) -> u32 {
        (y as usize * self.l + x as usize) as u32
    }

    /// The site displaced by (dx, dy) from `s`, wrapping on the torus; `None`
    /// when it leaves a walled lattice. Requires |dx|, |dy| < L.
    #[inline]
    pub fn offset(&self, s: u32, dx: i32, dy: i32) -> Option<u32> {
        let l = self.l as i32;
        let (x, y) = self.xy(s);
        let (mut nx, mut ny) = (x + dx, y + dy);
        match self.boundary {
            Boundary::Periodic => {
                nx = nx.rem_euclid(l);
                ny = ny.rem_euclid(l);
            }
            Boundary::Walls => {
                if nx < 0 || ny < 0 || nx >= l || ny >= l {
                    return None;
                }
            }
        }
        Some(self.site(nx, ny))
    }

    /// The Moore neighbour of `s` in direction `d` (index into [`DIRS`]).
    #[inline]
    pub fn neighbour(&self, s: u32, d: usize) -> Option<u32> {
        if self.interior(s) {
            Some((s as i32 + self.steps[d]) as u32)
        } else {
            let (dx, dy) = DIRS[d];
            self.offset(s, dx, dy)
        }
    }

    /// [`Lattice::neighbour`] of site `s` at coordinates (`x`, `y`), known
    /// to the caller (no division).
    #[inline]
    pub fn neighbour_xy(&self, s: u32, x: i32, y: i32, d: usize) -> Option<u32> {
        if self.interior_xy(x, y) {
            Some((s as i32 + self.steps[d]) as u32)
        } else {
            let (dx, dy) = DIRS[d];
            Some(self.site(self.fold(x + dx)?, self.fold(y + dy)?))
        }
    }

    /// The eight Moore neighbours of `s` in the order of [`DIRS`] (`NO_SITE`
    /// outside a walled lattice). Away from the edges each is `s` plus a
    /// fixed step.
    #[inline]
    pub fn moore_row(&self, s: u32) -> [u32; 8] {
        let (x, y) = self.xy(s);
        self.moore_row_xy(s, x, y)
    }

    /// [`Lattice::moore_row`] of site `s` at coordinates (`x`, `y`), known
    /// to the caller (no division).
    #[inline]
    pub fn moore_row_xy(&self, s: u32, x: i32, y: i32) -> [u32; 8] {
        if self.interior_xy(x, y) {
            self.steps.map(|step| (s as i32 + step) as u32)
        } else {
            self.edge_row(x, y)
        }
    }

    /// Whether `s` is off every edge, so that its Moore neighbours are `s`
    /// plus the fixed steps (on either boundary).
    #[inline]
    fn interior(&self, s: u32) -> bool {
        let (x, y) = self.xy(s);
        self.interior_xy(x, y)
    }

    /// Whether the site at (`x`, `y`) is off every edge (see
    /// [`Lattice::interior`]).
    #[inline]
    pub fn interior_xy(&self, x: i32, y: i32) -> bool {
        let l = self.l as i32;
        x > 0 && y > 0 && x < l - 1 && y < l - 1
    }

    /// [`Lattice::moore_row`] as options (`None` outside a walled lattice).
    #[inline]
    pub fn moore(&self, s: u32) -> [Option<u32>; 8] {
        self.moore_row(s).map(|n| (n != NO_SITE).then_some(n))
    }

    /// A coordinate at most one side off the lattice (-L <= v < 2L), back
    /// on it: wrapped by one step on the torus, `None` past a wall. No
    /// division, for paths that walk a few sites around a known one (the
    /// kernel's reach of 3 around a site of a side-3 lattice, in tests,
    /// reaches -L exactly).
    #[inline]
    pub fn fold(&self, v: i32) -> Option<i32> {
        let l = self.l as i32;
        debug_assert!(-l <= v && v < 2 * l, "coordinate {v} on a side of {l}");
        if (0..l).contains(&v) {
            Some(v)
        } else if self.boundary == Boundary::Periodic {
            Some(if v < 0 { v + l } else { v - l })
        } else {
            None
        }
    }

    /// [`Lattice::moore_row`] of the site at (`x`, `y`) on an edge: the
    /// three columns and three rows around it by one step of wrapping (or a
    /// wall test) each, not a division and two remainders per direction as
    /// [`Lattice::offset`].
    #[inline(never)]
    fn edge_row(&self, x: i32, y: i32) -> [u32; 8] {
        let columns = [x - 1, x, x + 1].map(|v| self.fold(v));
        let rows = [y - 1, y, y + 1].map(|v| self.fold(v));
        // A loop, not `DIRS.map`, which the compiler left as a call.
        let mut ring = [NO_SITE; 8];
        for (n, &(dx, dy)) in ring.iter_mut().zip(&DIRS) {
            if let (Some(nx), Some(ny)) = (columns[(dx + 1) as usize], rows[(dy + 1) as usize]) {
                *n = self.site(nx, ny);
            }
        }
        ring
    }

    /// Minimal-image displacement from `a` to `b` (plain difference on walls).
    #[inline]
    pub fn delta(&self, a: u32, b: u32) -> (i32, i32) {
        self.delta_xy(self.xy(a), self.xy(b))
    }

    /// [`Lattice::delta`] between the sites at coordinates `a` and `b`. On
    /// the torus the result lies in (-L/2, L/2], and the coordinates differ
    /// by less than L, so one step of wrapping suffices (no division).
    #[inline]
    pub fn delta_xy(&self, (ax, ay): (i32, i32), (bx, by): (i32, i32)) -> (i32, i32) {
        let (dx, dy) = (bx - ax, by - ay);
        if self.boundary == Boundary::Walls {
            return (dx, dy);
        }
        let l = self.l as i32;
        let wrap = |d: i32| {
            if 2 * d > l {
                d - l
            } else if 2 * d <= -l {
                d + l
            } else {
                d
            }
        };
        (wrap(dx), wrap(dy))
    }

    /// Whether two distinct sites are Moore neighbours.
    #[inline]
    pub fn touching(&self, a: u32, b: u32) -> bool {
        let (dx, dy) = self.delta(a, b);
        a != b && dx.abs() <= 1 && dy.abs() <= 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_neighbour_from_its_coordinates_is_the_neighbour() {
        for boundary in [Boundary::Periodic, Boundary::Walls] {
            for l in [1usize, 2, 3, 7] {
                let lattice = Lattice::new(l, boundary);
                for s in 0..(l * l) as u32 {
                    let (x, y) = lattice.xy(s);
                    for d in 0..8 {
                        assert_eq!(
                            lattice.neighbour_xy(s, x, y, d),
                            lattice.neighbour(s, d),
                            "{boundary:?} L = {l}, site {s}, direction {d}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn fold_wraps_or_clips_every_coordinate_at_most_one_side_off() {
        for l in [1usize, 3, 4, 7] {
            let li = l as i32;
            let torus = Lattice::new(l, Boundary::Periodic);
            let walls = Lattice::new(l, Boundary::Walls);
            for v in -li..2 * li {
                assert_eq!(torus.fold(v), Some(v.rem_euclid(li)), "v = {v}, L = {l}");
                let inside = (0..li).contains(&v);
                assert_eq!(walls.fold(v), inside.then_some(v), "v = {v}, L = {l}");
            }
        }
    }

    #[test]
    fn delta_is_the_minimal_image_of_the_plain_difference() {
        for l in [2usize, 3, 4, 7, 10] {
            let lat = Lattice::new(l, Boundary::Periodic);
            let li = l as i32;
            let wrap = |d: i32| {
                let d = d.rem_euclid(li);
                if 2 * d > li { d - li } else { d }
            };
            for a in 0..lat.sites() as u32 {
                for b in 0..lat.sites() as u32 {
                    let ((ax, ay), (bx, by)) = (lat.xy(a), lat.xy(b));
                    assert_eq!(
                        lat.delta(a, b),
                        (wrap(bx - ax), wrap(by - ay)),
                        "L = {l}, {a} -> {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn moore_rows_are_the_offsets_at_every_site() {
        for l in [1usize, 2, 3, 4, 7] {
            for boundary in [Boundary::Periodic, Boundary::Walls] {
                let lat = Lattice::new(l, boundary);
                for s in 0..lat.sites() as u32 {
                    let want = DIRS.map(|(dx, dy)| lat.offset(s, dx, dy).unwrap_or(NO_SITE));
                    assert_eq!(lat.moore_row(s), want, "L = {l}, {boundary:?}, site {s}");
                    for (d, &w) in want.iter().enumerate() {
                        assert_eq!(lat.neighbour(s, d), (w != NO_SITE).then_some(w));
                    }
                }
            }
        }
    }

    #[test]
    fn periodic_neighbours_wrap_and_are_symmetric() {
        let lat = Lattice::new(7, Boundary::Periodic);
        let corner = lat.site(0, 0);
        assert_eq!(lat.neighbour(corner, 0), Some(lat.site(6, 6)));
        for s in 0..49 {
            for d in 0..8 {
                let n = lat.neighbour(s, d).unwrap();
                assert_eq!(lat.neighbour(n, 7 - d), Some(s), "DIRS[7-d] = -DIRS[d]");
                assert!(lat.touching(s, n));
            }
        }
    }

    #[test]
    fn walls_have_no_outside_sites() {
        let lat = Lattice::new(7, Boundary::Walls);
        let corner = lat.site(0, 0);
        let present: Vec<_> = (0..8).filter_map(|d| lat.neighbour(corner, d)).collect();
        assert_eq!(present.len(), 3);
        assert_eq!(lat.offset(corner, -1, 0), None);
        assert_eq!(lat.delta(lat.site(0, 0), lat.site(6, 0)), (6, 0));
    }

    #[test]
    fn periodic_delta_is_minimal_image() {
        let lat = Lattice::new(10, Boundary::Periodic);
        assert_eq!(lat.delta(lat.site(9, 0), lat.site(0, 0)), (1, 0));
        assert_eq!(lat.delta(lat.site(0, 0), lat.site(9, 9)), (-1, -1));
    }
}
