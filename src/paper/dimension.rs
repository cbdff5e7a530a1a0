//! The fractal dimension from the clusters of all replicas pooled: D from
//! the slope of ln Rg against ln n over the clusters in one size band
//! ([`pooled_dimension`]), the bands of one ensemble ([`bands`]) and the
//! mean Rg per size ([`rg_by_size`], the scatter that shows why D_ens dips).
//!
//! Why: D_ens of one time is a slope across the clusters of that time. When
//! clusters of one size differ in age and compaction, and the larger ones
//! are the more recently merged and branched, Rg grows faster with n across
//! the population than within any one cluster, and the slope measures that
//! mixture, not a shape. A narrow band of sizes mixes less (the report shows
//! how much is left).
//!
//! Conventions: ordinary least squares of ln Rg on ln n; D = 1/slope, its
//! standard error by the delta method, `se(slope) / slope^2`. A point needs
//! [`MIN_POOLED`] clusters and two distinct sizes, or it is left out.
//!
//! Cost: O(clusters) per point.

use super::runs::Shapes;

/// Fewest pooled clusters behind a point.
pub const MIN_POOLED: usize = 30;

/// D from the clusters of `shapes` with `lo <= n < hi`: `(D, se, clusters)`,
/// or `None` when too few (module docs).
pub fn pooled_dimension(
    shapes: &[(usize, f64)],
    lo: usize,
    hi: usize,
) -> Option<(f64, f64, usize)> {
    let pts: Vec<(f64, f64)> = shapes
        .iter()
        .filter(|&&(n, rg)| n >= lo && n < hi && rg.is_finite() && rg > 0.0)
        .map(|&(n, rg)| ((n as f64).ln(), rg.ln()))
        .collect();
    let m = pts.len();
    if m < MIN_POOLED {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / m as f64;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / m as f64;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    let ssr: f64 = pts
        .iter()
        .map(|p| (p.1 - my - slope * (p.0 - mx)).powi(2))
        .sum();
    let slope_se = (ssr / (m - 2) as f64 / sxx).sqrt();
    (slope > 0.0).then(|| (1.0 / slope, slope_se / (slope * slope), m))
}

/// A size band `[lo, hi)` of cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Band {
    /// Smallest size.
    pub lo: usize,
    /// One past the largest size (`usize::MAX`: no bound).
    pub hi: usize,
}

impl Band {
    /// `n in [10, 20)` or `n >= 80`.
    pub fn label(&self) -> String {
        if self.hi == usize::MAX {
            format!("n ≥ {}", self.lo)
        } else {
            format!("n in [{}, {})", self.lo, self.hi)
        }
    }
}

/// The bands of an ensemble with `n_min`: `[n_min, 2 n_min)`,
/// `[2 n_min, 4 n_min)`, `[4 n_min, 8 n_min)`, `n >= 8 n_min`.
pub fn bands_of(n_min: usize) -> Vec<Band> {
    let mut v: Vec<Band> = (0..3)
        .map(|k| Band {
            lo: n_min << k,
            hi: n_min << (k + 1),
        })
        .collect();
    v.push(Band {
        lo: n_min << 3,
        hi: usize::MAX,
    });
    v
}

/// D of one band over time: `(t, D, se)` where defined.
pub type BandCurve = Vec<(f64, f64, f64)>;

/// D of every band of `bands_of(n_min)`, and of all clusters
/// `n >= n_min` pooled (last), at every time of `shapes`.
pub fn bands(shapes: &[(u64, Shapes)], n_min: usize) -> Vec<(String, BandCurve)> {
    let mut all: Vec<Band> = bands_of(n_min);
    all.push(Band {
        lo: n_min,
        hi: usize::MAX,
    });
    all.iter()
        .enumerate()
        .map(|(i, band)| {
            let label = if i == all.len() - 1 {
                format!("all n ≥ {n_min}, pooled")
            } else {
                band.label()
            };
            let curve = shapes
                .iter()
                .filter_map(|(t, s)| {
                    pooled_dimension(s, band.lo, band.hi).map(|(d, se, _)| (*t as f64, d, se))
                })
                .collect();
            (label, curve)
        })
        .collect()
}

/// The mean Rg of the clusters of each size in `shapes` with at least
/// `min_count` clusters of that size: `(n, mean Rg)`, increasing n.
pub fn rg_by_size(shapes: &[(usize, f64)], min_count: usize) -> Vec<(f64, f64)> {
    let mut by: std::collections::BTreeMap<usize, (f64, usize)> = Default::default();
    for &(n, rg) in shapes {
        let e = by.entry(n).or_insert((0.0, 0));
        e.0 += rg;
        e.1 += 1;
    }
    by.into_iter()
        .filter(|(_, (_, c))| *c >= min_count)
        .map(|(n, (sum, c))| (n as f64, sum / c as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn pooled_dimension_of_exact_power_laws() {
        // Rg = 0.5 n^(1/1.6) for n = 10..200: D = 1.6 exactly.
        let shapes: Vec<(usize, f64)> = (10..200)
            .map(|n| (n, 0.5 * (n as f64).powf(1.0 / 1.6)))
            .collect();
        let (d, se, m) = pooled_dimension(&shapes, 10, usize::MAX).unwrap();
        assert_relative_eq!(d, 1.6, max_relative = 1e-9);
        assert!(se < 1e-6 && m == 190);
        // A band with too few clusters is left out.
        assert_eq!(pooled_dimension(&shapes, 10, 20), None);
        // Differential compaction: compact small clusters (D = 2), branched
        // large ones (D = 1.5): the slope across both is steeper than either.
        let mut mixed: Vec<(usize, f64)> = (10..40).map(|n| (n, (n as f64).powf(0.5))).collect();
        mixed.extend(
            (40..200).map(|n| (n, 40f64.powf(0.5) * (n as f64 / 40.0).powf(1.0 / 1.5) * 1.3)),
        );
        let (d_all, ..) = pooled_dimension(&mixed, 10, usize::MAX).unwrap();
        let (d_small, ..) = pooled_dimension(&mixed, 10, 40).unwrap();
        assert!(d_all < 1.5 && d_small > 1.99, "{d_all} {d_small}");
        assert_eq!(
            bands_of(10)[3],
            Band {
                lo: 80,
                hi: usize::MAX
            }
        );
        assert_eq!(bands_of(10)[1].label(), "n in [20, 40)");
        assert_eq!(
            rg_by_size(&[(10, 1.0), (10, 3.0), (11, 2.0)], 2),
            vec![(10.0, 2.0)]
        );
    }
}
