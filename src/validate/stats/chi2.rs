//! Chi-square test of homogeneity of counts over ordered categories
//! (Pearson), with sparse categories pooled.
//!
//! H0: the rows of a contingency table (samples) share one distribution over
//! its columns (ordered categories, e.g. cluster sizes). Adjacent columns are
//! pooled left to right until every expected count reaches a threshold
//! ([`MIN_EXPECTED`]), which keeps the chi-square law of the statistic valid;
//! `statrs`'s `chisquare` is a goodness-of-fit test with neither the margins
//! nor the pooling, hence this file (the chi-square law is `statrs`'s).
//! Cost: O(r c) for r rows and c columns.

use super::{StatsError, too_few};
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Conventional pooling threshold: every pooled cell has expected count >= 5.
pub const MIN_EXPECTED: f64 = 5.0;

/// Result of a chi-square test on (pooled) counts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChiSquare {
    /// Pearson statistic Σ (O - E)² / E over the pooled cells.
    pub statistic: f64,
    /// Degrees of freedom after pooling.
    pub df: usize,
    /// P(χ²_df >= statistic), `statrs` chi-square survival function.
    pub p_value: f64,
    /// The pooled bins as inclusive ranges of original column indices.
    pub bins: Vec<(usize, usize)>,
}

/// Pool adjacent columns: scan left to right, closing a bin as soon as its
/// accumulated weight (the smallest expected count in it) reaches
/// `min_expected`; a leftover tail that never reaches it joins the last bin.
fn pool_columns(weights: &[f64], min_expected: f64) -> Vec<(usize, usize)> {
    let mut bins = Vec::new();
    let (mut start, mut acc) = (0, 0.0);
    for (j, &w) in weights.iter().enumerate() {
        acc += w;
        if acc >= min_expected {
            bins.push((start, j));
            start = j + 1;
            acc = 0.0;
        }
    }
    if start < weights.len() {
        match bins.last_mut() {
            Some(last) => last.1 = weights.len() - 1,
            None => bins.push((start, weights.len() - 1)),
        }
    }
    bins
}

fn check_min_expected(test: &'static str, min_expected: f64) -> Result<(), StatsError> {
    if min_expected.is_finite() && min_expected > 0.0 {
        Ok(())
    } else {
        Err(StatsError::InvalidParameter {
            test,
            name: "min_expected",
            value: min_expected,
            expected: "finite and > 0",
        })
    }
}

pub(super) fn chi2_sf(statistic: f64, df: usize) -> f64 {
    ChiSquared::new(df as f64)
        .expect("df >= 1")
        .sf(statistic)
        .clamp(0.0, 1.0)
}

/// Chi-square test of homogeneity: do the rows (samples) of `table` share one
/// distribution over the columns (ordered categories, e.g. cluster sizes)?
///
/// Pooling rule: the expected count of cell (i, j) is R_i C_j / N, smallest in
/// the row with the smallest total; adjacent columns are merged left to right
/// until that smallest expected count reaches `min_expected`
/// ([`MIN_EXPECTED`] = 5 is the usual choice), and a sparse right tail joins
/// the last bin. Empty columns thus disappear. df = (r - 1)(bins - 1).
/// Errors: fewer than 2 rows, ragged rows, an empty row, a bad
/// `min_expected`, or fewer than 2 bins after pooling. O(r c).
pub fn chi2_homogeneity(table: &[Vec<u64>], min_expected: f64) -> Result<ChiSquare, StatsError> {
    const TEST: &str = "chi2_homogeneity";
    check_min_expected(TEST, min_expected)?;
    if table.len() < 2 {
        return Err(too_few(TEST, "rows (samples)", 2, table.len()));
    }
    let cols = table[0].len();
    if let Some(row) = table.iter().position(|r| r.len() != cols) {
        return Err(StatsError::RaggedTable {
            test: TEST,
            row,
            got: table[row].len(),
            expected: cols,
        });
    }
    let row_totals: Vec<f64> = table
        .iter()
        .map(|r| r.iter().map(|&x| x as f64).sum())
        .collect();
    if let Some(row) = row_totals.iter().position(|&t| t == 0.0) {
        return Err(StatsError::EmptyRow { test: TEST, row });
    }
    let col_totals: Vec<f64> = (0..cols)
        .map(|j| table.iter().map(|r| r[j] as f64).sum())
        .collect();
    let total: f64 = row_totals.iter().sum();
    let r_min = row_totals.iter().copied().fold(f64::INFINITY, f64::min);
    let weights: Vec<f64> = col_totals.iter().map(|&c| r_min * c / total).collect();
    let bins = pool_columns(&weights, min_expected);
    if bins.len() < 2 {
        return Err(StatsError::TooFewBins {
            test: TEST,
            bins: bins.len(),
            min_expected,
            needed: 2,
        });
    }
    let mut statistic = 0.0;
    for &(lo, hi) in &bins {
        let c_bin: f64 = col_totals[lo..=hi].iter().sum();
        for (row, &r_tot) in table.iter().zip(&row_totals) {
            let observed: f64 = row[lo..=hi].iter().map(|&x| x as f64).sum();
            let expected = r_tot * c_bin / total;
            statistic += (observed - expected).powi(2) / expected;
        }
    }
    let df = (table.len() - 1) * (bins.len() - 1);
    Ok(ChiSquare {
        statistic,
        df,
        p_value: chi2_sf(statistic, df),
        bins,
    })
}

/// Contingency table of integer-valued samples: row i counts how often each
/// value 0..=max (max over all samples) occurs in `samples[i]`. Feed it to
/// [`chi2_homogeneity`]. O(total + rows * max).
pub fn integer_counts(samples: &[&[usize]]) -> Vec<Vec<u64>> {
    let width = samples
        .iter()
        .flat_map(|s| s.iter())
        .max()
        .map_or(0, |&m| m + 1);
    samples
        .iter()
        .map(|s| {
            let mut row = vec![0u64; width];
            for &v in s.iter() {
                row[v] += 1;
            }
            row
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::testing::{assert_calibrated, multinomial, rng};
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn chi2_hand_examples() {
        // 2x2 with all expected 15: X² = 4 * 25/15 = 20/3, df = 1,
        // p = erfc(sqrt(10/3)) = 0.0098232.
        let c = chi2_homogeneity(&[vec![10, 20], vec![20, 10]], MIN_EXPECTED).unwrap();
        assert_relative_eq!(c.statistic, 20.0 / 3.0, max_relative = 1e-12);
        assert_eq!(c.df, 1);
        assert_relative_eq!(
            c.p_value,
            statrs::function::erf::erfc((10.0_f64 / 3.0).sqrt()),
            max_relative = 1e-9
        );
        assert_relative_eq!(c.p_value, 0.0098232, max_relative = 1e-4);
    }

    #[test]
    fn chi2_pooling_rule() {
        // Row totals 50 and 50, N = 100: smallest expected count in column j is
        // C_j / 2. C = [40, 20, 6, 4, 0, 2, 28] -> weights [20, 10, 3, 2, 0, 1, 14]:
        // bins {0}, {1}, {2, 3}, {4, 5, 6}.
        let t = vec![vec![20, 10, 3, 2, 0, 1, 14], vec![20, 10, 3, 2, 0, 1, 14]];
        let c = chi2_homogeneity(&t, MIN_EXPECTED).unwrap();
        assert_eq!(c.bins, vec![(0, 0), (1, 1), (2, 3), (4, 6)]);
        assert_eq!(c.df, 3);
        assert_eq!(c.statistic, 0.0);
        assert_eq!(c.p_value, 1.0);
        // A sparse right tail joins the last bin.
        let t = vec![vec![30, 20, 1, 1], vec![30, 20, 0, 1]];
        let c = chi2_homogeneity(&t, MIN_EXPECTED).unwrap();
        assert_eq!(c.bins, vec![(0, 0), (1, 3)]);
        // Everything in one category: no degrees of freedom.
        assert!(matches!(
            chi2_homogeneity(&[vec![5, 0], vec![7, 0]], MIN_EXPECTED),
            Err(StatsError::TooFewBins { bins: 1, .. })
        ));
        assert!(matches!(
            chi2_homogeneity(&[vec![5, 1], vec![7]], MIN_EXPECTED),
            Err(StatsError::RaggedTable { row: 1, .. })
        ));
        assert!(matches!(
            chi2_homogeneity(&[vec![5, 1], vec![0, 0]], MIN_EXPECTED),
            Err(StatsError::EmptyRow { row: 1, .. })
        ));
        assert!(chi2_homogeneity(&[vec![5, 1]], MIN_EXPECTED).is_err());
        assert!(chi2_homogeneity(&[vec![5, 1], vec![7, 1]], 0.0).is_err());
    }

    #[test]
    fn chi2_homogeneity_rejects_different_multinomials() {
        // Positive control: [0.2, 0.3, 0.5] vs [0.25, 0.3, 0.45], n = 3000
        // each (expected X² ~ 20 on 2 df), rejected at 1e-3; the negative
        // control (same probabilities) is not rejected at 1e-3.
        let mut r = rng(51);
        let p1 = [0.2, 0.3, 0.5];
        let a = multinomial(&mut r, &p1, 3000);
        let b = multinomial(&mut r, &[0.25, 0.3, 0.45], 3000);
        let c = multinomial(&mut r, &p1, 3000);
        let alt = chi2_homogeneity(&[a.clone(), b], MIN_EXPECTED).unwrap();
        assert!(alt.p_value < 1e-3, "p = {}", alt.p_value);
        let null = chi2_homogeneity(&[a, c], MIN_EXPECTED).unwrap();
        assert!(null.p_value > 1e-3, "p = {}", null.p_value);
    }

    #[test]
    fn integer_counts_builds_a_common_width_table() {
        let t = integer_counts(&[&[0, 2, 2, 3], &[1, 1, 5]]);
        assert_eq!(t, vec![vec![1, 0, 2, 1, 0, 0], vec![0, 2, 0, 0, 0, 1]]);
        assert_eq!(integer_counts(&[&[], &[]]), vec![Vec::<u64>::new(); 2]);
    }

    #[test]
    fn chi2_calibrated_under_h0() {
        // Sparse tail categories exercise the pooling rule.
        let probs = [0.3, 0.25, 0.2, 0.12, 0.08, 0.03, 0.015, 0.005];
        let mut r = rng(52);
        assert_calibrated("chi2 homogeneity", |_| {
            let a = multinomial(&mut r, &probs, 150);
            let b = multinomial(&mut r, &probs, 100);
            chi2_homogeneity(&[a, b], MIN_EXPECTED).unwrap().p_value
        });
    }
}
