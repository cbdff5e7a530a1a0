//! The ensemble fractal dimension D_ens of docs/model.md M9, from the scaling
//! Rg ~ n^(1/D) across the clusters of one sample: a least-squares line of
//! ln Rg against ln n. Cost: O(number of clusters).

use super::ls_slope;

/// Fewest usable clusters for [`fractal_dimension_ensemble`].
pub const ENSEMBLE_MIN_CLUSTERS: usize = 3;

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

/// D_ens (docs/model.md M9): least-squares slope of ln Rg against ln n over the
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
    use super::super::cluster_shape;
    use super::super::fixtures::{chain, place, square, walls};
    use super::*;
    use approx::assert_relative_eq;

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
}
