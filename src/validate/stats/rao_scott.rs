//! Chi-square homogeneity of counts that come in clusters, with the
//! Rao-Scott (1981) first-order correction.
//!
//! H0: the groups (e.g. two ensembles) share one distribution over integer
//! categories (e.g. cluster sizes). Each group is a list of *clusters* of
//! observations (the clusters of one replica, whose sizes sum to n0): the
//! observations of one cluster are not independent, so the pooled counts
//! vary more than multinomial ones and the plain chi-square statistic
//! ([`super::chi2_homogeneity`]) is too large. It is divided by the design
//! effect: per group and pooled bin, the between-cluster (ratio-estimator,
//! linearised) variance of the bin's proportion over its multinomial
//! variance p(1-p)/m, averaged over bins with weights 1 - p, then over
//! groups, and floored at 1. No crate has it. Cost: O(bins x observations)
//! per group, plus the chi-square test.

use super::chi2::chi2_sf;
use super::{ChiSquare, StatsError, chi2_homogeneity, integer_counts};
use serde::Serialize;

/// Result of [`rao_scott_homogeneity`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RaoScott {
    /// The uncorrected test on the pooled counts (its bins and df are used).
    pub uncorrected: ChiSquare,
    /// The design effect the statistic was divided by (>= 1).
    pub design_effect: f64,
    /// Corrected statistic, `uncorrected.statistic / design_effect`.
    pub statistic: f64,
    /// P(χ²_df >= statistic).
    pub p_value: f64,
}

/// Design effect of one group of clusters over the pooled `bins`
/// (inclusive ranges of categories): 1 when no bin has 0 < p < 1.
fn design_effect(group: &[Vec<u32>], bins: &[(usize, usize)]) -> f64 {
    let m_total: f64 = group.iter().map(|s| s.len() as f64).sum();
    let n_rep = group.len() as f64;
    let mut weighted = 0.0;
    let mut weights = 0.0;
    for &(lo, hi) in bins {
        let counts: Vec<f64> = group
            .iter()
            .map(|s| {
                s.iter()
                    .filter(|&&x| (lo..=hi).contains(&(x as usize)))
                    .count() as f64
            })
            .collect();
        let p = counts.iter().sum::<f64>() / m_total;
        if p <= 0.0 || p >= 1.0 {
            continue;
        }
        let var_hat = n_rep / (n_rep - 1.0)
            * group
                .iter()
                .zip(&counts)
                .map(|(s, &k)| (k - p * s.len() as f64).powi(2))
                .sum::<f64>()
            / (m_total * m_total);
        let d = var_hat / (p * (1.0 - p) / m_total);
        weighted += (1.0 - p) * d;
        weights += 1.0 - p;
    }
    if weights > 0.0 {
        weighted / weights
    } else {
        1.0
    }
}

/// Rao-Scott corrected chi-square homogeneity of `groups`, each a list of
/// clusters of integer observations (module docs), pooled to expected
/// counts >= `min_expected`. Errors: those of [`chi2_homogeneity`] on the
/// pooled counts.
pub fn rao_scott_homogeneity(
    groups: &[&[Vec<u32>]],
    min_expected: f64,
) -> Result<RaoScott, StatsError> {
    let pooled: Vec<Vec<usize>> = groups
        .iter()
        .map(|g| g.iter().flatten().map(|&s| s as usize).collect())
        .collect();
    let rows: Vec<&[usize]> = pooled.iter().map(Vec::as_slice).collect();
    let uncorrected = chi2_homogeneity(&integer_counts(&rows), min_expected)?;
    let mean = groups
        .iter()
        .map(|g| design_effect(g, &uncorrected.bins))
        .sum::<f64>()
        / groups.len() as f64;
    let design_effect = mean.max(1.0);
    let statistic = uncorrected.statistic / design_effect;
    Ok(RaoScott {
        p_value: chi2_sf(statistic, uncorrected.df),
        design_effect,
        statistic,
        uncorrected,
    })
}

#[cfg(test)]
mod tests {
    use super::super::MIN_EXPECTED;
    use super::*;
    use rand::{Rng, RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// `n` clusters of `m` observations drawn by `draw`.
    fn clusters(
        rng: &mut impl Rng,
        n: usize,
        m: usize,
        draw: fn(&mut dyn Rng) -> u32,
    ) -> Vec<Vec<u32>> {
        (0..n)
            .map(|_| (0..m).map(|_| draw(&mut *rng)).collect())
            .collect()
    }

    fn die(rng: &mut dyn Rng) -> u32 {
        1 + rng.random_range(0..6u32)
    }

    #[test]
    fn design_effect_is_one_for_independent_observations_and_large_for_clustered() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let a = clusters(&mut rng, 200, 50, die);
        let b = clusters(&mut rng, 200, 50, die);
        let t = rao_scott_homogeneity(&[&a, &b], MIN_EXPECTED).unwrap();
        assert!(
            (1.0..1.3).contains(&t.design_effect),
            "independent: design effect {}",
            t.design_effect
        );
        assert!(t.p_value > 1e-3, "same law: {t:?}");
        // Every observation of a cluster is the cluster's one draw: the
        // pooled counts are far more variable than multinomial ones.
        let shared = |rng: &mut Xoshiro256PlusPlus| -> Vec<Vec<u32>> {
            (0..200).map(|_| vec![die(rng); 50]).collect()
        };
        let (a, b) = (shared(&mut rng), shared(&mut rng));
        let t = rao_scott_homogeneity(&[&a, &b], MIN_EXPECTED).unwrap();
        assert!(t.design_effect > 20.0, "{t:?}");
        assert!(t.uncorrected.p_value < 1e-6, "uncorrected rejects: {t:?}");
        assert!(
            t.p_value > 1e-3,
            "corrected does not reject equal laws: {t:?}"
        );
        // Different laws are still rejected.
        let c = clusters(&mut rng, 200, 50, |rng| 1 + die(rng));
        let a = clusters(&mut rng, 200, 50, die);
        assert!(
            rao_scott_homogeneity(&[&a, &c], MIN_EXPECTED)
                .unwrap()
                .p_value
                < 1e-10
        );
    }
}
