//! The input of the M10 fits: checks of a sampled series and of a fit
//! window, and how a window was chosen ([`WindowSource`]), shared by the K fit
//! ([`super::k_fit`]) and the area fit ([`super::area_fit`]).
//!
//! Conventions: sample times are in sweeps, finite, >= 0 and strictly
//! increasing; a window `(lo, hi)` is inclusive and needs finite `lo <= hi`.
//! Every check is O(number of samples).

use serde::{Deserialize, Serialize};

/// A malformed series or window. The message does not say which fit it
/// concerns: the fits' errors wrap it and add that (`K fit: ...`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SeriesError {
    /// The time and value slices differ in length.
    #[error("{t_len} sample times but {values_len} values")]
    LengthMismatch {
        /// Length of the time slice.
        t_len: usize,
        /// Length of the value slice.
        values_len: usize,
    },
    /// No samples at all.
    #[error("no samples")]
    Empty,
    /// Sample times must be finite, >= 0 and strictly increasing.
    #[error(
        "sample times must be finite, >= 0 and strictly increasing; t[{index}] = {value} (previous {previous})"
    )]
    BadTimes {
        /// Index of the offending time.
        index: usize,
        /// The offending time.
        value: f64,
        /// The time before it (NaN for the first one).
        previous: f64,
    },
    /// A fit window with non-finite bounds or `lo > hi`.
    #[error("invalid window ({lo}, {hi}): need finite lo <= hi")]
    BadWindow {
        /// Lower bound given.
        lo: f64,
        /// Upper bound given.
        hi: f64,
    },
    /// Not enough usable points in the window.
    #[error("{have} usable points in the window t in [{lo}, {hi}], need at least {need}")]
    TooFewPoints {
        /// Usable points found.
        have: usize,
        /// Points needed.
        need: usize,
        /// Window lower bound.
        lo: f64,
        /// Window upper bound.
        hi: f64,
    },
}

/// How a fit window was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum WindowSource {
    /// Given by the caller.
    Given,
    /// K fit default: t = 0 up to the first sample with N <= fraction * N0.
    DefaultKFraction {
        /// The fraction used ([`super::k_fit::DEFAULT_K_FRACTION`]).
        fraction: f64,
    },
    /// Area fit default: every sample from the first finite area on.
    DefaultAll,
}

/// Checks that `t` is finite, >= 0 and strictly increasing.
pub(super) fn check_times(t: &[f64]) -> Result<(), SeriesError> {
    let mut previous = f64::NAN;
    for (index, &value) in t.iter().enumerate() {
        let ok = value.is_finite() && value >= 0.0 && (index == 0 || value > previous);
        if !ok {
            return Err(SeriesError::BadTimes {
                index,
                value,
                previous,
            });
        }
        previous = value;
    }
    Ok(())
}

/// Checks a series to fit: as many values as times, at least one sample,
/// and valid times ([`check_times`]).
pub(super) fn check_series(t: &[f64], values: &[f64]) -> Result<(), SeriesError> {
    if t.len() != values.len() {
        return Err(SeriesError::LengthMismatch {
            t_len: t.len(),
            values_len: values.len(),
        });
    }
    if t.is_empty() {
        return Err(SeriesError::Empty);
    }
    check_times(t)
}

/// The window of a fit: `given` (checked) as [`WindowSource::Given`], else
/// the fit's `default`.
pub(super) fn choose_window(
    given: Option<(f64, f64)>,
    default: impl FnOnce() -> ((f64, f64), WindowSource),
) -> Result<((f64, f64), WindowSource), SeriesError> {
    match given {
        Some((lo, hi)) if lo.is_finite() && hi.is_finite() && lo <= hi => {
            Ok(((lo, hi), WindowSource::Given))
        }
        Some((lo, hi)) => Err(SeriesError::BadWindow { lo, hi }),
        None => Ok(default()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_offending_sample() {
        assert_eq!(check_series(&[0.0, 1.0], &[1.0, 2.0]), Ok(()));
        assert_eq!(
            check_series(&[0.0, 1.0], &[1.0]),
            Err(SeriesError::LengthMismatch {
                t_len: 2,
                values_len: 1
            })
        );
        assert_eq!(check_series(&[], &[]), Err(SeriesError::Empty));
        assert!(matches!(
            check_times(&[0.0, 2.0, 2.0]),
            Err(SeriesError::BadTimes { index: 2, .. })
        ));
        assert!(matches!(
            check_times(&[-1.0]),
            Err(SeriesError::BadTimes { index: 0, .. })
        ));
        assert!(matches!(
            check_times(&[0.0, f64::NAN]),
            Err(SeriesError::BadTimes { index: 1, .. })
        ));
        let default = || ((0.0, 9.0), WindowSource::DefaultAll);
        assert_eq!(
            choose_window(None, default),
            Ok(((0.0, 9.0), WindowSource::DefaultAll))
        );
        assert_eq!(
            choose_window(Some((1.0, 2.0)), default),
            Ok(((1.0, 2.0), WindowSource::Given))
        );
        assert_eq!(
            choose_window(Some((5.0, 1.0)), default),
            Err(SeriesError::BadWindow { lo: 5.0, hi: 1.0 })
        );
    }
}
