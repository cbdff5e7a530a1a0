//! The L x L square lattice of docs/model.md M1: site indexing, Moore neighbour
//! tables and displacement arithmetic for both boundaries.
//!
//! Sites are numbered `s = y * L + x`. The eight Moore directions are
//! [`DIRS`]; `neighbour(s, d)` is a table lookup (O(1)) and returns `None`
//! for a site outside a walled lattice. [`Lattice::offset`] moves a site by an
//! arbitrary small displacement (used by the energy kernel), and
//! [`Lattice::delta`] gives the minimal-image displacement between two sites.

use super::params::Boundary;

/// Marker for "no site" in neighbour tables.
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

/// Lattice geometry and the Moore neighbour table.
#[derive(Clone, Debug)]
pub struct Lattice {
    l: usize,
    boundary: Boundary,
    /// `moore[8*s + d]`: the site in direction `DIRS[d]` from `s`, or `NO_SITE`.
    moore: Vec<u32>,
}

impl Lattice {
    /// Builds the geometry and its neighbour table (O(L^2)).
    pub fn new(l: usize, boundary: Boundary) -> Lattice {
        let mut moore = vec![NO_SITE; 8 * l * l];
        // The neighbouring coordinates of v (v - 1, v, v + 1) in 0..l:
        // wrapped on the torus, u32::MAX past a wall.
        let around = |v: usize| -> [u32; 3] {
            let wrap = boundary == Boundary::Periodic;
            let below = if v > 0 {
                v as u32 - 1
            } else if wrap {
                l as u32 - 1
            } else {
                u32::MAX
            };
            let above = if v + 1 < l {
                v as u32 + 1
            } else if wrap {
                0
            } else {
                u32::MAX
            };
            [below, v as u32, above]
        };
        let offsets = DIRS.map(|(dx, dy)| ((dx + 1) as usize, (dy + 1) as usize));
        for y in 0..l {
            let ys = around(y);
            for x in 0..l {
                let xs = around(x);
                let row = &mut moore[8 * (y * l + x)..8 * (y * l + x) + 8];
                for (slot, &(i, j)) in row.iter_mut().zip(&offsets) {
                    if xs[i] != u32::MAX && ys[j] != u32::MAX {
                        *slot = ys[j] * l as u32 + xs[i];
                    }
                }
            }
        }
        Lattice { l, boundary, moore }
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
        let s = s as usize;
        ((s % self.l) as i32, (s / self.l) as i32)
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
        let n = self.moore[8 * s as usize + d];
        (n != NO_SITE).then_some(n)
    }

    /// All eight table entries of `s` (`NO_SITE` where none).
    #[inline]
    pub fn moore_row(&self, s: u32) -> &[u32] {
        let i = 8 * s as usize;
        &self.moore[i..i + 8]
    }

    /// Minimal-image displacement from `a` to `b` (plain difference on walls).
    #[inline]
    pub fn delta(&self, a: u32, b: u32) -> (i32, i32) {
        let (ax, ay) = self.xy(a);
        let (bx, by) = self.xy(b);
        let (mut dx, mut dy) = (bx - ax, by - ay);
        if self.boundary == Boundary::Periodic {
            let l = self.l as i32;
            let wrap = |d: i32| {
                let d = d.rem_euclid(l);
                if 2 * d > l { d - l } else { d }
            };
            dx = wrap(dx);
            dy = wrap(dy);
        }
        (dx, dy)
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
