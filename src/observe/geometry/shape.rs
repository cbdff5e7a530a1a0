//! [`ClusterShape`]: all geometric observables of one cluster (docs/model.md
//! M9), from one walk of its contacts (perimeter, bonds, unwrapped
//! positions; see `unwrap`) and the exact moments of those positions
//! (radius of gyration, centroid, mass-radius dimension).
//!
//! Cost: O(n log n) for n cells (the mass-radius sort), O(1) for a single
//! cell; the buffers of the walk and of the mass-radius counts are reused
//! per thread.

use super::mass_radius::{self, mass_radius_dimension};
use super::unwrap::{self, Lookup, Walk, walk};
use super::{Moments, to_f64};
use crate::model::lattice::Lattice;
use crate::model::params::Boundary;
use std::cell::RefCell;
use std::f64::consts::PI;

/// The geometric observables of one cluster (docs/model.md M9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClusterShape {
    /// Number of cells.
    pub n: usize,
    /// Perimeter P: the number of cell edges (4-neighbour sides) that face a
    /// site which is not a cell of the cluster; under walls, edges on the
    /// lattice border count. Wrapping is applied on the torus, so it is exact
    /// for spanning clusters too.
    pub perimeter: usize,
    /// Squared radius of gyration: mean squared distance of the unwrapped cell
    /// centres from their centroid. NaN when spanning.
    pub rg2: f64,
    /// Radius of gyration, `rg2.sqrt()`. NaN when spanning.
    pub rg: f64,
    /// Compactness C_r: the number of unordered cell pairs of the cluster at
    /// Chebyshev distance 1 (Moore contacts), with wrapping on the torus.
    pub bonds: usize,
    /// C_nr = C_r / (n - 1); 1 for a straight chain. NaN for n = 1.
    pub bonds_normalized: f64,
    /// Centroid `(x, y)` of the unwrapped cells, wrapped back into `[0, L)` on
    /// the torus. NaN when spanning.
    pub centroid: (f64, f64),
    /// The cluster wraps around the torus; see the module docs.
    pub spanning: bool,
    /// The cells are not one Moore-connected set (never for a cluster of the
    /// model, M4; possible under the `IgnoreVeto` positive control, which
    /// does not relabel). Treated like `spanning`: position-based values are
    /// NaN; perimeter and bonds are still those of the site set.
    pub disconnected: bool,
    /// Mass-radius dimension: slope of ln m(r) against ln r on the grid of
    /// `mass_radius`. NaN when spanning or with fewer than
    /// [`MASS_RADIUS_MIN_POINTS`](super::MASS_RADIUS_MIN_POINTS) grid radii.
    pub d_mr: f64,
}

impl ClusterShape {
    /// Whether the position-based values (`rg`, `centroid`, `d_mr`, the
    /// gyration area) are defined: neither spanning nor disconnected. Only
    /// such clusters enter geometric averages.
    pub fn embedded(&self) -> bool {
        !self.spanning && !self.disconnected
    }

    /// A_P = P^2 / (4 pi), the area of the circle with perimeter P.
    pub fn area_perimeter(&self) -> f64 {
        let p = self.perimeter as f64;
        p * p / (4.0 * PI)
    }

    /// A_g = 2 pi Rg^2, the area of the uniform disc with radius of gyration
    /// Rg (a disc of radius R has Rg^2 = R^2 / 2); NaN when spanning.
    pub fn area_gyration(&self) -> f64 {
        2.0 * PI * self.rg * self.rg
    }
}

/// Working memory of [`cluster_shape`], one per thread.
#[derive(Default)]
struct Buffers {
    walk: unwrap::Scratch,
    mass_radius: mass_radius::Scratch,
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

/// All geometric observables of one cluster. O(n log n), O(1) for a single
/// cell.
///
/// A site set that is not Moore-connected (which no cluster of the model is,
/// M4) does not panic: it is flagged `disconnected` and its position-based
/// values are NaN, like a spanning cluster's.
///
/// # Panics
/// If `sites` is empty, holds a site outside the lattice or a repeated site.
pub fn cluster_shape(lattice: &Lattice, sites: &[u32]) -> ClusterShape {
    shape_by(lattice, sites, Lookup::Auto)
}

fn shape_by(lattice: &Lattice, sites: &[u32], lookup: Lookup) -> ClusterShape {
    assert!(!sites.is_empty(), "a cluster has at least one cell");
    let n = sites.len();
    let l = lattice.side();
    if n == 1 {
        assert!(
            (sites[0] as usize) < lattice.sites(),
            "site {} outside a {l}x{l} lattice",
            sites[0],
        );
        // L >= 3: the four edge neighbours are other sites (or off-lattice).
        let (x, y) = lattice.xy(sites[0]);
        return ClusterShape {
            n,
            perimeter: 4,
            rg2: 0.0,
            rg: 0.0,
            bonds: 0,
            bonds_normalized: f64::NAN,
            centroid: (x.into(), y.into()),
            spanning: false,
            disconnected: false,
            d_mr: f64::NAN,
        };
    }
    with_buffers(|buf| {
        let Walk {
            spanning,
            disconnected,
            perimeter,
            bonds,
        } = walk(lattice, sites, &mut buf.walk, lookup);
        let bonds_normalized = bonds as f64 / (n - 1) as f64;
        let (rg2, centroid, d_mr) = if spanning || disconnected {
            (f64::NAN, (f64::NAN, f64::NAN), f64::NAN)
        } else {
            let rel = &buf.walk.rel;
            let mo = Moments::new(rel);
            let (x0, y0) = lattice.xy(sites[0]);
            let wrap = |num: i128| {
                if lattice.boundary() == Boundary::Walls {
                    return num;
                }
                let modulus = mo.n * l as i128;
                if (0..modulus).contains(&num) {
                    return num; // the cluster does not cross the lattice edge
                }
                // A 64-bit remainder when the operands fit (always, in practice).
                match (i64::try_from(num), i64::try_from(modulus)) {
                    (Ok(a), Ok(m)) => i128::from(a.rem_euclid(m)),
                    _ => num.rem_euclid(modulus),
                }
            };
            let cx = to_f64(wrap(mo.n * i128::from(x0) + mo.sx)) / to_f64(mo.n);
            let cy = to_f64(wrap(mo.n * i128::from(y0) + mo.sy)) / to_f64(mo.n);
            let d_mr = mass_radius_dimension(rel, &mo, &mut buf.mass_radius);
            (mo.rg2(), (cx, cy), d_mr)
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

#[cfg(test)]
mod tests {
    use super::super::fixtures::{chain, diagonal, ell, place, square, torus, walls};
    use super::*;
    use crate::model::lattice::DIRS;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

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
        assert_eq!(cluster_shape(&g, &[g.site(0, 0)]).perimeter, 4);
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
    fn spanning_clusters() {
        let l = 10;
        let g = torus(l);
        let li = l as i64;
        // Horizontal ring of L cells: spanning; P and bonds still exact.
        let s = cluster_shape(&g, &place(&g, &chain(li), 3, 4));
        assert!(s.spanning && cluster_shape(&g, &place(&g, &chain(li), 0, 0)).spanning);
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
        }
        // A connected cluster is not flagged.
        let g = torus(10);
        let s = cluster_shape(&g, &place(&g, &ell(), 8, 8));
        assert!(!s.disconnected && s.embedded());
    }

    #[test]
    fn areas() {
        let g = walls(20);
        let s = cluster_shape(&g, &place(&g, &square(4), 1, 1));
        assert_relative_eq!(s.area_perimeter(), 256.0 / (4.0 * PI));
        assert_relative_eq!(
            s.area_gyration(),
            2.0 * PI * 15.0 / 6.0,
            max_relative = 1e-14
        );
        let chain = cluster_shape(&g, &place(&g, &chain(4), 1, 1));
        assert_relative_eq!(chain.area_perimeter(), 100.0 / (4.0 * PI));
    }

    /// Random Moore-connected shape of up to `steps + 1` cells, grown from the
    /// origin by adding a Moore neighbour of a random existing cell.
    fn grow(steps: &[(usize, usize)]) -> Vec<(i64, i64)> {
        let mut cells = vec![(0i64, 0i64)];
        for &(pick, dir) in steps {
            let (x, y) = cells[pick % cells.len()];
            let (dx, dy) = DIRS[dir % 8];
            let c = (x + dx as i64, y + dy as i64);
            if !cells.contains(&c) {
                cells.push(c);
            }
        }
        cells
    }

    proptest! {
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
            let hashed = shape_by(&t, &place(&t, &cells, ox, oy), Lookup::Hashed);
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
            // The unwrapped positions are the shape's own, from the first cell.
            let mut scratch = unwrap::Scratch::default();
            walk(&t, &place(&t, &cells, ox, oy), &mut scratch, Lookup::Auto);
            for (r, c) in scratch.rel.iter().zip(&cells) {
                prop_assert_eq!(*r, (c.0 - cells[0].0, c.1 - cells[0].1));
            }
        }
    }
}
