//! Sample times (INTERFACE.md `--samples`): `lin:K` every K sweeps, `log:K`
//! K per decade. Times are integer sweeps, always include 0 and t_max, and
//! are the same for both engines.

use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// A sample-time specification.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SampleSpec {
    /// Every K sweeps.
    Lin(u64),
    /// K log-spaced times per decade (rounded to whole sweeps, duplicates
    /// dropped).
    Log(u32),
}

impl Default for SampleSpec {
    fn default() -> Self {
        SampleSpec::Log(20)
    }
}

/// A `--samples` value that could not be read.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("--samples {0:?}: expected lin:K (K >= 1 sweeps) or log:K (1 <= K <= 1000 per decade)")]
pub struct SampleSpecError(pub String);

impl FromStr for SampleSpec {
    type Err = SampleSpecError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || SampleSpecError(s.to_string());
        let (kind, k) = s.split_once(':').ok_or_else(err)?;
        match kind {
            "lin" => match k.parse::<u64>() {
                Ok(k) if k >= 1 => Ok(SampleSpec::Lin(k)),
                _ => Err(err()),
            },
            "log" => match k.parse::<u32>() {
                Ok(k) if (1..=1000).contains(&k) => Ok(SampleSpec::Log(k)),
                _ => Err(err()),
            },
            _ => Err(err()),
        }
    }
}

impl std::fmt::Display for SampleSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SampleSpec::Lin(k) => write!(f, "lin:{k}"),
            SampleSpec::Log(k) => write!(f, "log:{k}"),
        }
    }
}

impl SampleSpec {
    /// Sorted, distinct sample times in [0, t_max], including both ends.
    pub fn times(&self, t_max: u64) -> Vec<u64> {
        let mut times = vec![0];
        match *self {
            SampleSpec::Lin(k) => {
                let mut t = k;
                while t < t_max {
                    times.push(t);
                    t = t.saturating_add(k);
                }
            }
            SampleSpec::Log(k) => {
                let mut j = 0u32;
                loop {
                    let t = 10f64.powf(j as f64 / k as f64).round();
                    if t >= t_max as f64 {
                        break;
                    }
                    let t = t as u64;
                    if t > *times.last().expect("non-empty") {
                        times.push(t);
                    }
                    j += 1;
                }
            }
        }
        if *times.last().expect("non-empty") != t_max {
            times.push(t_max);
        }
        times
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_include_both_ends_and_are_increasing() {
        for spec in ["lin:100", "log:20", "log:1", "lin:7"] {
            let spec: SampleSpec = spec.parse().unwrap();
            for t_max in [1, 5, 4000, 300000] {
                let t = spec.times(t_max);
                assert_eq!(t[0], 0);
                assert_eq!(*t.last().unwrap(), t_max);
                assert!(t.windows(2).all(|w| w[0] < w[1]), "{spec} {t_max}");
            }
        }
        assert_eq!(
            SampleSpec::Lin(1000).times(4000),
            vec![0, 1000, 2000, 3000, 4000]
        );
        assert_eq!(SampleSpec::Log(1).times(1000), vec![0, 1, 10, 100, 1000]);
        // 20 per decade: 1, 2 (1.12 and 1.26 round to 1), ...
        let t = SampleSpec::Log(20).times(4000);
        assert!(t.contains(&10) && t.contains(&100) && t.contains(&1000));
    }

    #[test]
    fn bad_specs_are_refused() {
        for s in ["lin:0", "log:0", "exp:3", "log", "lin:-1", "log:x"] {
            assert!(s.parse::<SampleSpec>().is_err(), "{s}");
        }
    }
}
