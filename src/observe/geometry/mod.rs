//! Per-cluster geometric observables of docs/model.md M9: perimeter, radius of
//! gyration, Moore bonds (compactness), centroid, mass-radius dimension, the
//! two area estimates, and the ensemble fractal dimension from ln Rg vs ln n.
//!
//! Role: pure functions of one cluster's site set on the simulation's
//! [`Lattice`](crate::model::lattice::Lattice). Distinct clusters never touch
//! (M4: Chebyshev distance >= 2), so every quantity here depends only on the
//! cells of the cluster being measured, never on the rest of the lattice.
//! By topic: `unwrap` walks a cluster's Moore contacts (positions across the
//! periodic boundary, spanning, connectivity, contact counts), `shape`
//! assembles [`ClusterShape`], `mass_radius` fits D_mr, `ensemble` fits
//! D_ens; the exact moments and the least-squares line they share are here.
//!
//! Conventions:
//! - Sites are indexed `s = y * L + x` as on the lattice (M1: torus or
//!   walls). Off-lattice sites under walls do not exist: a cell edge on the
//!   lattice border faces a non-cell and counts towards the perimeter.
//! - Positions are unwrapped across the periodic boundary: each cell's
//!   position is its displacement from the first cell along Moore contacts.
//!   A cluster that wraps around the whole torus in some direction is
//!   *spanning*: its unwrapped positions are not a consistent embedding, so
//!   its position-based quantities (`rg2`, `rg`, `centroid`, `d_mr`) are NaN
//!   and `spanning` is set. Its perimeter and bonds are computed from the
//!   site set with wrapping and stay exact.
//! - A site set that is not Moore-connected (impossible for a cluster of the
//!   model; the `IgnoreVeto` positive control can produce one because it does
//!   not relabel) is flagged `disconnected` and treated like a spanning one.
//! - Moments are computed in exact integer arithmetic (64-bit where it
//!   cannot overflow, else 128-bit) relative to the first cell and divided
//!   once at the end, so `rg2`, the centroid and the mass-radius counts are
//!   bit-for-bit invariant under translation of the cluster and under
//!   reordering of its sites.
//! - NaN marks "undefined", never "missing": `bonds_normalized` for n = 1,
//!   position-based values of spanning clusters, and `d_mr` when its grid has
//!   fewer than [`MASS_RADIUS_MIN_POINTS`] usable radii.
//!
//! Costs (n cells): O(n log n) for [`cluster_shape`] (one O(n) walk of the
//! contacts, then a sort of squared distances for the mass-radius counts;
//! O(1) for a single cell); [`fractal_dimension_ensemble`] is O(number of
//! clusters). Working buffers are reused per thread; nothing allocates
//! O(L^2).

mod ensemble;
mod mass_radius;
mod shape;
mod unwrap;

pub use ensemble::{ENSEMBLE_MIN_CLUSTERS, EnsembleDim, fractal_dimension_ensemble};
pub use mass_radius::MASS_RADIUS_MIN_POINTS;
pub use shape::{ClusterShape, cluster_shape};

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

    /// Rg^2 = g / n^2, divided once.
    fn rg2(&self) -> f64 {
        to_f64(self.g) / to_f64(self.n * self.n)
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

/// Shapes on the plane and their sites on a lattice, for the tests of the
/// submodules.
#[cfg(test)]
mod fixtures {
    use crate::model::lattice::Lattice;
    use crate::model::params::Boundary;

    /// Sites of the cells at plane positions `cells` translated by `(ox, oy)`,
    /// wrapped on the torus (walls: must stay on the lattice).
    pub(super) fn place(lattice: &Lattice, cells: &[(i64, i64)], ox: i64, oy: i64) -> Vec<u32> {
        let l = lattice.side() as i64;
        cells
            .iter()
            .map(|&(x, y)| {
                let (x, y) = (x + ox, y + oy);
                let (x, y) = match lattice.boundary() {
                    Boundary::Periodic => (x.rem_euclid(l), y.rem_euclid(l)),
                    Boundary::Walls => {
                        assert!((0..l).contains(&x) && (0..l).contains(&y));
                        (x, y)
                    }
                };
                lattice.site(x as i32, y as i32)
            })
            .collect()
    }

    pub(super) fn square(k: i64) -> Vec<(i64, i64)> {
        (0..k).flat_map(|y| (0..k).map(move |x| (x, y))).collect()
    }

    pub(super) fn chain(n: i64) -> Vec<(i64, i64)> {
        (0..n).map(|x| (x, 0)).collect()
    }

    pub(super) fn diagonal(n: i64) -> Vec<(i64, i64)> {
        (0..n).map(|i| (i, i)).collect()
    }

    /// An L with two arms of 3 cells sharing the corner (0, 0).
    pub(super) fn ell() -> Vec<(i64, i64)> {
        vec![(0, 0), (1, 0), (2, 0), (0, 1), (0, 2)]
    }

    pub(super) fn walls(l: usize) -> Lattice {
        Lattice::new(l, Boundary::Walls)
    }

    pub(super) fn torus(l: usize) -> Lattice {
        Lattice::new(l, Boundary::Periodic)
    }
}
