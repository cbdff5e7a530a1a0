//! Synthetic series for the tests of the fits (here and in
//! [`crate::io::fits`]): Eq. 3 and Eq. 4 (with Eq. 3's N(t), as the paper
//! does) curves with known parameters and 3 % multiplicative noise, on
//! `log:20`-like sample times.

use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::area_fit::{Forcing, area_curve};
use super::k_fit::n_theory;

pub(crate) const K_TRUE: f64 = 1e-5;
pub(crate) const N0_TRUE: f64 = 1500.0;
pub(crate) const TAU_P: f64 = 500.0;
pub(crate) const AF_P: f64 = 60.0;
pub(crate) const TAU_G: f64 = 1200.0;
pub(crate) const AF_G: f64 = 35.0;

/// Sample times like `--samples log:20` up to 4000: 0, 10^(j/20), 4000.
pub(crate) fn log_times() -> Vec<f64> {
    let mut t = vec![0.0];
    t.extend((0..=72).map(|j| 10f64.powf(j as f64 / 20.0)));
    t.push(4000.0);
    t
}

/// `values` with multiplicative log-normal noise of width `sigma`.
pub(crate) fn noisy(values: &[f64], sigma: f64, rng: &mut Xoshiro256PlusPlus) -> Vec<f64> {
    values
        .iter()
        .map(|&v| {
            let z: f64 = rng.sample(StandardNormal);
            v * (sigma * z).exp()
        })
        .collect()
}

/// N(t) of Eq. 3 at `t` with 3 % noise, N0 exact.
pub(crate) fn noisy_n(t: &[f64], k: f64, n0: f64, rng: &mut Xoshiro256PlusPlus) -> Vec<f64> {
    let exact: Vec<f64> = t.iter().map(|&t| n_theory(t, k, n0)).collect();
    let mut n = noisy(&exact, 0.03, rng);
    n[0] = n0;
    n
}

/// Synthetic run: N with 3 % multiplicative noise (N0 exact), areas from
/// Eq. 4 (NaN before t = 20) with 3 % noise: `ap` with
/// ([`TAU_P`], [`AF_P`], A0 = 12), `ag` with ([`TAU_G`], [`AF_G`], A0 = 8).
pub(crate) struct Synthetic {
    pub t: Vec<f64>,
    pub n: Vec<f64>,
    pub ap: Vec<f64>,
    pub ag: Vec<f64>,
}

/// The index of the first sample with an area (t >= 20).
pub(crate) fn first_area(t: &[f64]) -> usize {
    t.iter()
        .position(|&t| t >= 20.0)
        .expect("a sample at t >= 20")
}

pub(crate) fn synthetic(seed: u64) -> Synthetic {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let t = log_times();
    let n = noisy_n(&t, K_TRUE, N0_TRUE, &mut rng);
    let first = first_area(&t);
    let forcing = Forcing::Eq3 {
        k: K_TRUE,
        n0: N0_TRUE,
    };
    let mut area = |tau: f64, af: f64, a0: f64| {
        let curve = area_curve(&t[first..], &forcing, K_TRUE, tau, af, a0).unwrap();
        let mut v = vec![f64::NAN; first];
        v.extend(noisy(&curve, 0.03, &mut rng));
        v
    };
    let ap = area(TAU_P, AF_P, 12.0);
    let ag = area(TAU_G, AF_G, 8.0);
    Synthetic { t, n, ap, ag }
}
