//! The one clock: how continuous event time and sweeps map onto each other
//! (docs/model.md M5, M8). Every engine measures time in sweeps.
//!
//! - Event-driven engines: every cluster carries a Poisson clock of rate 1
//!   per sweep, so one unit of continuous time is one sweep
//!   ([`SWEEPS_PER_TIME_UNIT`]); a process whose events fire at total rate R
//!   per sweep waits an Exp(R) time between them ([`Poisson`]).
//! - The sweep engine's `cells` and `clusters` orders: time is the number of
//!   completed sweeps.
//! - Its `random` order: one attempt among N clusters lasts 1/N sweep
//!   ([`attempt_duration`]), and the sum of N such terms lands on the next
//!   integer ([`snap`]).
//!
//! [`Clock`] is the interface an event-driven engine draws its waiting times
//! through; [`Poisson`] is the model's, the validation suite's controls hold
//! the wrong ones.

use super::SimRng;
use rand::RngExt;
use rand_distr::Exp1;

/// Sweeps per unit of continuous event time (M8).
pub const SWEEPS_PER_TIME_UNIT: f64 = 1.0;

/// Waiting times between the events of a process.
pub trait Clock: Clone + std::fmt::Debug + Send + Sync {
    /// The waiting time, in sweeps, to the next event of a process whose
    /// events fire at total rate `rate` per sweep; infinite when `rate` is 0.
    fn waiting_time(&self, rate: f64, rng: &mut SimRng) -> f64;
}

/// The model's clock: exponential waiting times of mean 1/R (M8).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Poisson;

impl Clock for Poisson {
    #[inline]
    fn waiting_time(&self, rate: f64, rng: &mut SimRng) -> f64 {
        if rate <= 0.0 {
            return f64::INFINITY;
        }
        let units = rng.sample::<f64, _>(Exp1) / rate;
        units * SWEEPS_PER_TIME_UNIT
    }
}

/// Duration in sweeps of one attempt of the sweep engine's `random` order
/// when `clusters` clusters are present (M5): 1/N.
#[inline]
pub fn attempt_duration(clusters: usize) -> f64 {
    1.0 / clusters as f64
}

/// Rounding of the `random` order's clock: a float sum of N terms 1/N lands
/// a few ulps off the integer (below it for about half of all N), which
/// would give an extra attempt before the sweep ends. A time within `SNAP`
/// of an integer is taken to be that integer, where exact arithmetic would
/// land; the rounding accumulated over one sweep stays far below `SNAP`.
const SNAP: f64 = 1e-9;

/// `t` rounded to the nearest integer when it lies within 1e-9 of it.
#[inline]
pub fn snap(t: f64) -> f64 {
    let r = t.round();
    if (t - r).abs() < SNAP { r } else { t }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn n_attempts_of_one_over_n_make_one_sweep() {
        for n in 1..2000 {
            let mut t = 0.0;
            for _ in 0..n {
                t = snap(t + attempt_duration(n));
            }
            assert_eq!(t, 1.0, "N = {n}");
        }
    }

    #[test]
    fn poisson_waiting_times_have_mean_one_over_r_in_sweeps() {
        // Mean of 20000 Exp(R) draws: standard error 1/(R sqrt(20000)),
        // checked at 5 standard errors.
        let mut rng = SimRng::seed_from_u64(3);
        for r in [0.5, 4.0] {
            let n = 20_000;
            let mean = (0..n)
                .map(|_| Poisson.waiting_time(r, &mut rng))
                .sum::<f64>()
                / n as f64;
            let se = 1.0 / (r * (n as f64).sqrt());
            assert!(
                (mean - SWEEPS_PER_TIME_UNIT / r).abs() < 5.0 * se,
                "R = {r}: {mean}"
            );
        }
        assert_eq!(Poisson.waiting_time(0.0, &mut rng), f64::INFINITY);
    }
}
