//! The mass-radius dimension D_mr of one cluster (docs/model.md M9).
//!
//! Grid: integer radii r = 1, 2, ..., r_hi with r_hi = floor(sqrt(2) * Rg)
//! (the radius of the uniform disc with the same Rg); m(r) = number of cells
//! at Euclidean distance <= r from the centroid; radii with m(r) = 0 (hollow
//! clusters) are left out. Stopping at sqrt(2) Rg keeps the grid inside the
//! body of the cluster, where m(r) has not started to saturate at n. D_mr is
//! the least-squares slope of ln m against ln r; NaN with fewer than
//! [`MASS_RADIUS_MIN_POINTS`] grid radii.
//!
//! The distances are compared exactly, as n^2 |p - centroid|^2 against
//! r^2 n^2 in integers (64-bit when it cannot overflow, else 128-bit), so
//! the counts do not depend on rounding. Cost: O(n log n) for n cells (one
//! sort of the squared distances, then a binary search per radius).

use super::{Moments, ls_slope};

/// Fewest grid radii with m(r) > 0 for which
/// [`ClusterShape::d_mr`](super::ClusterShape::d_mr) is fitted; with fewer it
/// is NaN.
pub const MASS_RADIUS_MIN_POINTS: usize = 3;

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

/// D_mr from positions relative to the first cell and their exact moments.
pub(super) fn mass_radius_dimension(rel: &[(i64, i64)], mo: &Moments, buf: &mut Scratch) -> f64 {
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

/// Buffers of [`mass_radius_dimension`], reused between clusters.
#[derive(Default)]
pub(super) struct Scratch {
    d2_64: Vec<i64>,
    d2: Vec<i128>,
    xs: Vec<f64>,
    ys: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::super::cluster_shape;
    use super::super::fixtures::{chain, place, square, walls};
    use super::*;
    use approx::assert_relative_eq;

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
    /// a shorter one computed in 64 bits: both give D_mr = 1. (Positions
    /// directly: a lattice wide enough for the long chain would not fit in
    /// memory with its per-site tables.)
    #[test]
    fn wide_mass_radius_arithmetic() {
        let dimension = |rel: &[(i64, i64)]| {
            let mo = Moments::new(rel);
            let d = mass_radius_dimension(rel, &mo, &mut Scratch::default());
            (d, mo)
        };
        let (long, mo) = dimension(&chain(40_000));
        assert!(mo.n * (mo.max_abs as i128 + 1) >= 1 << 30, "128-bit path");
        let (short, _) = dimension(&chain(4_000));
        assert!((long - 1.0).abs() < 0.01, "D_mr = {long}");
        assert!((short - 1.0).abs() < 0.01, "D_mr = {short}");
        assert_relative_eq!(
            mo.rg2(),
            (40_000f64.powi(2) - 1.0) / 12.0,
            max_relative = 1e-12
        );
    }
}
