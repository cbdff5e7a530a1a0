//! Per-cluster geometric observables of MODEL.md M9: perimeter, radius of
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
//! - Positions are unwrapped across the periodic boundary by a breadth-first
//!   walk through Moore contacts ([`unwrap`]). A cluster that wraps around the
//!   whole torus in some direction is *spanning*: its unwrapped positions are
//!   not a consistent embedding, so its position-based quantities (`rg2`, `rg`,
//!   `centroid`, `d_mr`) are NaN and `spanning` is set. Its perimeter and bonds
//!   are computed from the site set with wrapping and stay exact.
//! - Moments are computed in exact integer arithmetic (i128) relative to the
//!   first cell and divided once at the end, so `rg2`, the centroid and the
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
//! Costs (n cells): a site-to-index hash map of n entries is built once per
//! call; [`unwrap`], [`perimeter`] and [`bonds`] are O(n); [`cluster_shape`]
//! is O(n log n) (a sort of squared distances for the mass-radius counts);
//! [`fractal_dimension_ensemble`] is O(number of clusters). Nothing allocates
//! O(L^2).

use std::collections::HashMap;
use std::f64::consts::PI;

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

/// The four von Neumann offsets (cell edges).
const EDGES: [(i32, i32); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];

/// One offset of each pair `{d, -d}` of Moore offsets: visiting these from
/// every cell counts each unordered contact exactly once (for L >= 3).
const HALF_MOORE: [(i32, i32); 4] = [(1, 0), (1, 1), (0, 1), (-1, 1)];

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
        Geometry { l, periodic }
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
    pub fn xy(&self, s: u32) -> (i64, i64) {
        let s = s as usize;
        ((s % self.l) as i64, (s / self.l) as i64)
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

    fn contains(&self, s: u32) -> bool {
        self.index.contains_key(&s)
    }
}

/// Positions relative to the first cell, and the spanning flag.
///
/// # Panics
/// If the sites are not one Moore-connected set.
fn unwrap_relative(geom: &Geometry, sites: &[u32], set: &SiteSet) -> (Vec<(i64, i64)>, bool) {
    let n = sites.len();
    let mut rel = vec![(0i64, 0i64); n];
    if n == 0 {
        return (rel, false);
    }
    let mut seen = vec![false; n];
    let mut queue = Vec::with_capacity(n);
    seen[0] = true;
    queue.push(0usize);
    let mut head = 0;
    let mut spanning = false;
    while head < queue.len() {
        let i = queue[head];
        head += 1;
        let (x, y) = rel[i];
        for &(dx, dy) in &MOORE {
            let Some(t) = geom.offset(sites[i], dx, dy) else {
                continue;
            };
            let Some(j) = set.get(t) else {
                continue;
            };
            let c = (x + dx as i64, y + dy as i64);
            if seen[j] {
                spanning |= rel[j] != c;
            } else {
                seen[j] = true;
                rel[j] = c;
                queue.push(j);
            }
        }
    }
    assert!(
        queue.len() == n,
        "cluster of {n} sites is not Moore-connected ({} reached)",
        queue.len()
    );
    (rel, spanning)
}

/// Unwrapped positions of a cluster by breadth-first search through Moore
/// contacts from its first cell, and whether it spans the torus. O(n).
///
/// # Panics
/// If `sites` holds a site outside the lattice, a repeated site, or is not
/// Moore-connected (a cluster is, by M4).
pub fn unwrap(geom: &Geometry, sites: &[u32]) -> Unwrapped {
    let set = SiteSet::new(geom, sites);
    let (rel, spanning) = unwrap_relative(geom, sites, &set);
    let (x0, y0) = sites.first().map_or((0, 0), |&s| geom.xy(s));
    Unwrapped {
        coords: rel.into_iter().map(|(x, y)| (x0 + x, y0 + y)).collect(),
        spanning,
    }
}

fn perimeter_in(geom: &Geometry, sites: &[u32], set: &SiteSet) -> usize {
    sites
        .iter()
        .flat_map(|&s| EDGES.iter().map(move |&(dx, dy)| geom.offset(s, dx, dy)))
        .filter(|t| !t.is_some_and(|t| set.contains(t)))
        .count()
}

fn bonds_in(geom: &Geometry, sites: &[u32], set: &SiteSet) -> usize {
    sites
        .iter()
        .flat_map(|&s| {
            HALF_MOORE
                .iter()
                .map(move |&(dx, dy)| geom.offset(s, dx, dy))
        })
        .filter(|t| t.is_some_and(|t| set.contains(t)))
        .count()
}

/// Perimeter P: the number of cell edges (4-neighbour sides) that face a site
/// which is not a cell of the cluster; under walls, edges on the lattice border
/// count. Wrapping is applied on the torus, so it is exact for spanning
/// clusters too. O(n).
///
/// # Panics
/// If `sites` holds a site outside the lattice or a repeated site.
pub fn perimeter(geom: &Geometry, sites: &[u32]) -> usize {
    perimeter_in(geom, sites, &SiteSet::new(geom, sites))
}

/// Compactness C_r: the number of unordered cell pairs of the cluster at
/// Chebyshev distance 1 (Moore contacts), with wrapping on the torus. O(n).
///
/// # Panics
/// If `sites` holds a site outside the lattice or a repeated site.
pub fn bonds(geom: &Geometry, sites: &[u32]) -> usize {
    bonds_in(geom, sites, &SiteSet::new(geom, sites))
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

/// The geometric observables of one cluster (MODEL.md M9).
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
    /// Mass-radius dimension: slope of ln m(r) against ln r on the grid of the
    /// module docs. NaN when spanning or with fewer than
    /// [`MASS_RADIUS_MIN_POINTS`] grid radii.
    pub d_mr: f64,
}

impl ClusterShape {
    /// A_P = P^2 / (4 pi), see [`area_from_perimeter`].
    pub fn area_perimeter(&self) -> f64 {
        area_from_perimeter(self.perimeter)
    }

    /// A_g = 2 pi Rg^2, see [`area_from_gyration`]; NaN when spanning.
    pub fn area_gyration(&self) -> f64 {
        area_from_gyration(self.rg)
    }
}

/// Exact integer moments of positions relative to the first cell.
struct Moments {
    n: i128,
    sx: i128,
    sy: i128,
    /// n^2 * Rg^2 = n * sum(x^2 + y^2) - sx^2 - sy^2, exact and >= 0.
    g: i128,
}

impl Moments {
    fn new(rel: &[(i64, i64)]) -> Self {
        let n = rel.len() as i128;
        let (mut sx, mut sy, mut sq) = (0i128, 0i128, 0i128);
        for &(x, y) in rel {
            let (x, y) = (x as i128, y as i128);
            sx += x;
            sy += y;
            sq += x * x + y * y;
        }
        Moments {
            n,
            sx,
            sy,
            g: n * sq - sx * sx - sy * sy,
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

/// D_mr from relative positions and their exact moments (see module docs).
fn mass_radius_dimension(rel: &[(i64, i64)], mo: &Moments) -> f64 {
    let n2 = mo.n * mo.n;
    // n^2 |p_i - centroid|^2, exact.
    let mut d2: Vec<i128> = rel
        .iter()
        .map(|&(x, y)| {
            let ex = mo.n * x as i128 - mo.sx;
            let ey = mo.n * y as i128 - mo.sy;
            ex * ex + ey * ey
        })
        .collect();
    d2.sort_unstable();
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    // Grid r = 1..=floor(sqrt(2) Rg): r^2 n^2 <= 2 n^2 Rg^2 = 2 g.
    let mut r: i128 = 1;
    while r * r * n2 <= 2 * mo.g {
        let m = d2.partition_point(|&v| v <= r * r * n2);
        if m > 0 {
            xs.push((r as f64).ln());
            ys.push((m as f64).ln());
        }
        r += 1;
    }
    if xs.len() < MASS_RADIUS_MIN_POINTS {
        return f64::NAN;
    }
    ls_slope(&xs, &ys).map_or(f64::NAN, |(b, _)| b)
}

/// All geometric observables of one cluster. O(n log n).
///
/// # Panics
/// If `sites` is empty, holds a site outside the lattice or a repeated site, or
/// is not Moore-connected (a cluster has at least one cell and is connected,
/// by M4).
pub fn cluster_shape(geom: &Geometry, sites: &[u32]) -> ClusterShape {
    assert!(!sites.is_empty(), "a cluster has at least one cell");
    let set = SiteSet::new(geom, sites);
    let (rel, spanning) = unwrap_relative(geom, sites, &set);
    let n = sites.len();
    let perimeter = perimeter_in(geom, sites, &set);
    let bonds = bonds_in(geom, sites, &set);
    let bonds_normalized = if n >= 2 {
        bonds as f64 / (n - 1) as f64
    } else {
        f64::NAN
    };
    let (rg2, centroid, d_mr) = if spanning {
        (f64::NAN, (f64::NAN, f64::NAN), f64::NAN)
    } else {
        let mo = Moments::new(&rel);
        let rg2 = mo.g as f64 / (mo.n * mo.n) as f64;
        let (x0, y0) = geom.xy(sites[0]);
        let wrap = |num: i128| {
            if geom.periodic {
                num.rem_euclid(mo.n * geom.l as i128)
            } else {
                num
            }
        };
        let cx = wrap(mo.n * x0 as i128 + mo.sx) as f64 / mo.n as f64;
        let cy = wrap(mo.n * y0 as i128 + mo.sy) as f64 / mo.n as f64;
        (rg2, (cx, cy), mass_radius_dimension(&rel, &mo))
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
        d_mr,
    }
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

/// D_ens (MODEL.md M9): least-squares slope of ln Rg against ln n over the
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
    #[should_panic(expected = "not Moore-connected")]
    fn disconnected_sites_panic() {
        let g = walls(10);
        cluster_shape(&g, &[g.site(0, 0), g.site(2, 0)]);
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
