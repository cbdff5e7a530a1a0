//! Holm's (1979) step-down procedure for a family of tests.
//!
//! H0 of the family: every hypothesis holds. Rejecting each hypothesis whose
//! adjusted p-value is <= alpha keeps the family-wise error rate (the
//! probability of any false rejection) at most alpha, under any dependence
//! between the tests. Cost: a sort, O(m log m).

use super::{StatsError, invalid};

/// Holm step-down adjusted p-values, in input order.
///
/// With p_(1) <= ... <= p_(m) sorted, the adjusted value of p_(i) is
/// max_{j<=i} min(1, (m - j + 1) p_(j)). H_i is rejected at family-wise level
/// alpha exactly when its adjusted p-value is <= alpha. Errors: a value
/// outside [0, 1] (NaN included). O(m log m).
pub fn holm_adjusted(p_values: &[f64]) -> Result<Vec<f64>, StatsError> {
    if let Some(i) = p_values.iter().position(|p| !(0.0..=1.0).contains(p)) {
        return Err(invalid(
            "holm_adjusted",
            "p_values",
            i,
            p_values[i],
            "not in [0, 1]",
        ));
    }
    let m = p_values.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| p_values[i].total_cmp(&p_values[j]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0_f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p_values[i]).min(1.0));
        adjusted[i] = running;
    }
    Ok(adjusted)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn holm_hand_example() {
        // Sorted: 0.005 (x4 = 0.02), 0.01 (x3 = 0.03), 0.03 (x2 = 0.06),
        // 0.04 (x1 = 0.04 -> 0.06 by monotonicity). At 0.05 the step-down stops
        // at 0.03 > 0.05/2, so 0.04 is not rejected although 0.04 < 0.05.
        let p = [0.01, 0.04, 0.03, 0.005];
        let adj = holm_adjusted(&p).unwrap();
        for (a, e) in adj.iter().zip([0.03, 0.06, 0.06, 0.02]) {
            assert_relative_eq!(*a, e, max_relative = 1e-12);
        }
        let rejected = |alpha: f64| -> Vec<bool> { adj.iter().map(|&a| a <= alpha).collect() };
        assert_eq!(rejected(0.05), vec![true, false, false, true]);
        assert_eq!(rejected(0.01), vec![false; 4]);
        assert_eq!(holm_adjusted(&[0.5, 0.9]).unwrap(), vec![1.0, 1.0]);
        assert!(holm_adjusted(&[0.1, f64::NAN]).is_err());
        assert!(holm_adjusted(&[0.1, 1.5]).is_err());
        assert!(holm_adjusted(&[]).unwrap().is_empty());
    }
}
