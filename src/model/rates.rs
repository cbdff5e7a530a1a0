//! The probabilities of docs/model.md M6 and the event rates of M8, and the n_c
//! rule: plain functions of a cluster's size, with no lattice and no state.
//!
//! Conventions: probabilities are per action (one tick of a cluster's clock,
//! that is one turn in a sweep); rates are per sweep. For a cluster of n
//! cells:
//! - p_move(n) = \[n < n_c\] min(1, mu/n) (M6.1; [`mobile`] is the n_c rule);
//! - P_r(n) = [n >= 2] min(1, beta n), the rolling probability once no move
//!   was drawn (M6.2);
//! - p_roll(n) = (1 - p_move(n)) P_r(n), and the event rate
//!   a(n) = p_move(n) + p_roll(n) (M8): a tick that is not certainly "stay
//!   put".
//!
//! [`decide_sweep`] and [`decide_event`] draw what a cluster does from these
//! numbers; the rules that carry it out are in [`super::rules`]. Every
//! function here is O(1).

use super::params::{CriticalSize, Params};
use rand::{Rng, RngExt};

/// The n_c rule of M6.1: whether a cluster of `n` cells may translate.
#[inline]
pub fn mobile(n_c: CriticalSize, n: usize) -> bool {
    match n_c {
        CriticalSize::Finite(nc) => (n as u64) < nc,
        CriticalSize::Infinite => true,
    }
}

/// The model's action probabilities for one parameter set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    mu: f64,
    beta: f64,
    n_c: CriticalSize,
}

impl Rates {
    /// The probabilities of validated parameters.
    pub fn new(params: &Params) -> Rates {
        Rates {
            mu: params.mu,
            beta: params.beta,
            n_c: params.n_c,
        }
    }

    /// Motility constant mu.
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// Critical size n_c.
    pub fn n_c(&self) -> CriticalSize {
        self.n_c
    }

    /// Motility probability p_move(n) = min(1, mu/n), zero from n_c on.
    #[inline]
    pub fn p_move(&self, n: usize) -> f64 {
        if mobile(self.n_c, n) {
            (self.mu / n as f64).min(1.0)
        } else {
            0.0
        }
    }

    /// Rolling probability once no move was drawn, P_r(n) = min(1, beta n)
    /// for n >= 2 (a single cell never rolls).
    #[inline]
    pub fn p_roll_given_no_move(&self, n: usize) -> f64 {
        if n < 2 {
            0.0
        } else {
            (self.beta * n as f64).min(1.0)
        }
    }
}

/// What a cluster does on one tick of its clock (before it is carried out).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Decision {
    /// M6.3.
    Stay,
    /// M6.1.
    Translate,
    /// M6.2 and M7.
    Roll,
}

/// M6 as written: R1 against the motility probability `p_move`, then R2
/// against the rolling probability `p_roll_given_no_move`.
#[inline]
pub fn decide_sweep<R: Rng + ?Sized>(
    p_move: f64,
    p_roll_given_no_move: f64,
    rng: &mut R,
) -> Decision {
    let r1: f64 = rng.random();
    if r1 < p_move {
        return Decision::Translate;
    }
    let r2: f64 = rng.random();
    if r2 < p_roll_given_no_move {
        Decision::Roll
    } else {
        Decision::Stay
    }
}

/// M6 conditioned on not staying put (M8): a translation with probability
/// p_move / (p_move + p_roll), otherwise a rolling attempt. Draws nothing
/// when one of the two is zero. Requires p_move + p_roll > 0.
#[inline]
pub fn decide_event<R: Rng + ?Sized>(p_move: f64, p_roll: f64, rng: &mut R) -> Decision {
    debug_assert!(p_move + p_roll > 0.0, "a cluster with zero rate cannot act");
    if p_roll == 0.0 {
        Decision::Translate
    } else if p_move == 0.0 {
        Decision::Roll
    } else if rng.random::<f64>() * (p_move + p_roll) < p_move {
        Decision::Translate
    } else {
        Decision::Roll
    }
}

/// Metropolis acceptance min(1, exp(-dE)) of a rolling move (M7).
#[inline]
pub fn acceptance(de: f64) -> f64 {
    if de <= 0.0 { 1.0 } else { (-de).exp() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probabilities_follow_m6_and_the_n_c_rule() {
        let p = Params {
            mu: 0.5,
            beta: 0.3,
            n_c: CriticalSize::Finite(3),
            ..Params::default()
        };
        let r = Rates::new(&p);
        assert_eq!(r.p_move(1), 0.5);
        assert_eq!(r.p_move(2), 0.25);
        assert_eq!(r.p_move(3), 0.0, "n >= n_c never translates");
        assert_eq!(r.p_roll_given_no_move(1), 0.0, "a single cell never rolls");
        assert_eq!(r.p_roll_given_no_move(2), 0.6);
        assert_eq!(r.p_roll_given_no_move(4), 1.0, "capped at 1");
        assert!(mobile(CriticalSize::Infinite, usize::MAX));
        assert!(!mobile(CriticalSize::Finite(1), 1));
        assert_eq!(acceptance(-2.0), 1.0);
        assert_eq!(acceptance(1.0), (-1.0f64).exp());
    }
}
