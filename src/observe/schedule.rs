//! Sample times (INTERFACE.md `--samples`): `lin:K` every K sweeps, `log:K`
//! K per decade. Times are integer sweeps, always include 0 and t_max, and
//! are the same for both engines.
//!
//! Limits, checked the same way for a fresh run and for the settings a
//! checkpoint carries ([`SampleSpec::validate`], [`check_schedule`]):
//! `lin:K` needs K >= 1 and at most [`MAX_SAMPLES`] rows up to t_max,
//! `log:K` needs 1 <= K <= [`MAX_LOG_PER_DECADE`] (at most 16 000 rows, as
//! t_max <= 2^53), and periodic checkpoints need an interval of at least
//! one sweep and at most [`MAX_CHECKPOINTS`] files. [`SampleSpec::times`]
//! costs O(number of samples).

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

/// Most sample rows a `lin:K` schedule may ask for (a huge t_max would
/// otherwise allocate forever).
pub const MAX_SAMPLES: u64 = 10_000_000;

/// Largest K of `log:K`.
pub const MAX_LOG_PER_DECADE: u32 = 1000;

/// Most periodic checkpoints a run may be asked for.
pub const MAX_CHECKPOINTS: u64 = 1_000_000;

/// A `--samples` value that could not be read, or is out of range.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error(
    "--samples {0:?}: expected lin:K (K >= 1 sweeps) or log:K (1 <= K <= {MAX_LOG_PER_DECADE} per decade)"
)]
pub struct SampleSpecError(pub String);

impl FromStr for SampleSpec {
    type Err = SampleSpecError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || SampleSpecError(s.to_string());
        let (kind, k) = s.split_once(':').ok_or_else(err)?;
        let spec = match kind {
            "lin" => SampleSpec::Lin(k.parse().map_err(|_| err())?),
            "log" => SampleSpec::Log(k.parse().map_err(|_| err())?),
            _ => return Err(err()),
        };
        spec.validate().map_err(|_| err())?;
        Ok(spec)
    }
}

/// A schedule that would write an unreasonable number of rows or files.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ScheduleError {
    /// The sample specification itself is out of range.
    #[error(transparent)]
    Samples(#[from] SampleSpecError),
    /// Too many sample rows.
    #[error(
        "--samples {samples} with t_max = {t_max} asks for {rows} sample rows; at most \
         {MAX_SAMPLES} are allowed (use a larger K or log:K)"
    )]
    TooManySamples {
        /// The specification.
        samples: SampleSpec,
        /// The run's end.
        t_max: u64,
        /// Rows it asks for.
        rows: u64,
    },
    /// A periodic checkpoint interval of zero sweeps.
    #[error("--checkpoint-every 0: the interval must be at least 1 sweep")]
    ZeroInterval,
    /// Too many periodic checkpoints.
    #[error(
        "--checkpoint-every {every} with t_max = {t_max} asks for {files} checkpoint files; \
         at most {MAX_CHECKPOINTS} are allowed"
    )]
    TooManyCheckpoints {
        /// The interval in sweeps.
        every: u64,
        /// The run's end.
        t_max: u64,
        /// Files it asks for.
        files: u64,
    },
}

/// Checks a run's sample schedule and periodic checkpoint interval against
/// the limits of the module docs: the rules of a fresh run, also applied to
/// the settings a checkpoint carries. O(1).
pub fn check_schedule(
    samples: SampleSpec,
    t_max: u64,
    checkpoint_every: Option<u64>,
) -> Result<(), ScheduleError> {
    samples.validate()?;
    if let SampleSpec::Lin(k) = samples
        && t_max / k > MAX_SAMPLES
    {
        return Err(ScheduleError::TooManySamples {
            samples,
            t_max,
            rows: t_max / k,
        });
    }
    match checkpoint_every {
        Some(0) => Err(ScheduleError::ZeroInterval),
        Some(every) if t_max / every > MAX_CHECKPOINTS => Err(ScheduleError::TooManyCheckpoints {
            every,
            t_max,
            files: t_max / every,
        }),
        _ => Ok(()),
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
    /// Checks K: `lin:K` needs K >= 1, `log:K` needs
    /// 1 <= K <= [`MAX_LOG_PER_DECADE`] (a larger K would take forever to
    /// list its times).
    pub fn validate(&self) -> Result<(), SampleSpecError> {
        let ok = match *self {
            SampleSpec::Lin(k) => k >= 1,
            SampleSpec::Log(k) => (1..=MAX_LOG_PER_DECADE).contains(&k),
        };
        if ok {
            Ok(())
        } else {
            Err(SampleSpecError(self.to_string()))
        }
    }

    /// Sorted, distinct sample times in [0, t_max], including both ends.
    /// The specification must be valid ([`SampleSpec::validate`]).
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
        for s in [
            "lin:0", "log:0", "exp:3", "log", "lin:-1", "log:x", "log:1001",
        ] {
            assert!(s.parse::<SampleSpec>().is_err(), "{s}");
        }
        assert!(SampleSpec::Lin(0).validate().is_err());
        assert!(SampleSpec::Log(u32::MAX).validate().is_err());
        assert!(SampleSpec::Log(1000).validate().is_ok());
    }

    #[test]
    fn schedules_within_the_limits_pass_and_others_say_why() {
        check_schedule(SampleSpec::Log(20), 1 << 53, Some(1 << 40)).unwrap();
        check_schedule(SampleSpec::Lin(1), MAX_SAMPLES, Some(1)).unwrap_err();
        check_schedule(SampleSpec::Lin(1), MAX_SAMPLES, None).unwrap();
        let e = check_schedule(SampleSpec::Lin(1), MAX_SAMPLES + 1, None).unwrap_err();
        assert!(e.to_string().contains("sample rows"), "{e}");
        let e = check_schedule(SampleSpec::Lin(0), 100, None).unwrap_err();
        assert!(e.to_string().contains("lin:0"), "{e}");
        let e = check_schedule(SampleSpec::Log(20), 100, Some(0)).unwrap_err();
        assert_eq!(e, ScheduleError::ZeroInterval);
        let e = check_schedule(SampleSpec::Log(20), 1 << 53, Some(1)).unwrap_err();
        assert!(e.to_string().contains("checkpoint files"), "{e}");
    }
}
